"""Evaluations at scale on a real ``dask.distributed.LocalCluster`` of worker processes (and a
``concurrent.futures`` pool): the records equal the in-process ones, a killed worker loses no
mission, an interrupted run resumes, a sweep's table is its points' summaries, and the settings
are one structure from the command line, Python and TOML."""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

import fruitcount

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("FRUITCOUNT_BIN", REPO / "target" / "debug" / "fruitcount"))
N = 6
SEED = 11


@pytest.fixture(scope="module")
def client():
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1"
    )
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def local():
    """The in-process evaluation of the same missions: the reference."""
    return fruitcount.evaluate(N, seed=SEED)


def lines_of(result):
    return sorted(json.dumps(r, sort_keys=True) for r in result["records"])


def test_the_task_is_the_line_fruitcount_eval_writes(tmp_path, local):
    out = tmp_path / "e.jsonl"
    subprocess.run([str(BIN), "eval", "--missions", "2", "--seed", str(SEED), "--out", str(out)], check=True, capture_output=True, timeout=300)
    written = {json.loads(l)["index"]: l for l in out.read_text().splitlines()}
    for i in range(2):
        assert fruitcount.fly_scheduled(SEED, i) == written[i]


def test_dask_records_equal_the_in_process_ones(client, local, tmp_path):
    r = fruitcount.evaluate(N, seed=SEED, executor=client, out=tmp_path / "d.jsonl", progress=False)
    assert r["failed"] == [] and r["summary"].pop("failed") == 0
    assert lines_of(r) == lines_of(local)
    assert r["summary"] == local["summary"]
    # The file holds every mission once.
    idx = sorted(json.loads(l)["index"] for l in (tmp_path / "d.jsonl").read_text().splitlines())
    assert idx == list(range(N))


def test_a_killed_worker_loses_no_mission(client, local, tmp_path):
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(i, line):
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    r = fruitcount.evaluate(N, seed=SEED, executor=client, out=tmp_path / "k.jsonl", batch=N, on_result=kill_one, progress=False)
    assert killed
    assert r["failed"] == []
    assert lines_of(r) == lines_of(local)
    client.wait_for_workers(2, timeout=60)


def test_an_interrupted_run_resumes_to_the_same_records(client, local, tmp_path):
    out = tmp_path / "i.jsonl"

    def stop_after_two(i, line):
        if len(out.read_text().splitlines()) >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fruitcount.evaluate(N, seed=SEED, executor=client, out=out, batch=2, on_result=stop_after_two, progress=False)
    kept = out.read_text().splitlines()
    assert 2 <= len(kept) < N
    r = fruitcount.evaluate(N, seed=SEED, executor=client, out=out, progress=False)
    assert lines_of(r) == lines_of(local)
    assert len(out.read_text().splitlines()) == N  # nothing flown twice
    # Another seed's file is refused and left as it was.
    before = out.read_text()
    with pytest.raises(ValueError, match="holds missions of seed 11, not 12"):
        fruitcount.evaluate(N, seed=12, executor=client, out=out, progress=False)
    assert out.read_text() == before


def test_any_executor_and_a_failing_task(local):
    with ThreadPoolExecutor(2) as pool:
        r = fruitcount.evaluate(N, seed=SEED, executor=pool, progress=False)
        assert lines_of(r) == lines_of(local)
        # A standoff that puts column 0's west viewpoints outside the arena: those missions
        # raise, are listed with their error and counted, and the others are recorded.
        bad = fruitcount.evaluate(N, seed=SEED, settings={"standoff": 5.5}, executor=pool, progress=False)
    assert bad["failed"] and all("outside the arena" in f["error"] for f in bad["failed"])
    if bad["records"]:
        assert bad["summary"]["failed"] == len(bad["failed"])
    assert len(bad["records"]) + len(bad["failed"]) == N
    with pytest.raises(TypeError, match="executor: expected a concurrent.futures.Executor"):
        fruitcount.evaluate(1, executor=object())


def test_a_sweep_table_is_its_points_summaries(client, tmp_path):
    grid = {"pass_speed": [0.3, 0.6], "standoff": [2.8, 3.0]}
    r = fruitcount.sweep(grid, missions=2, seed=SEED, out_dir=tmp_path / "sw", executor=client, progress=False)
    assert len(r["points"]) == 4
    rows = (tmp_path / "sw" / "summary.csv").read_text().splitlines()[1:]
    for p, row in zip(r["points"], rows):
        cells = row.split(",")
        assert [float(cells[0]), float(cells[1])] == [p["settings"]["pass_speed"], p["settings"]["standoff"]]
        lines = [l for _, l in fruitcount.ResultsLog(p["file"], 2, SEED, {"pass_speed": p["settings"]["pass_speed"], "standoff": p["settings"]["standoff"]}).lines()]
        s = fruitcount.summarize_lines(lines)
        assert float(cells[6]) == pytest.approx(s["mean"]["total"], abs=0.005)
        assert float(cells[2]) == pytest.approx(s["mean"]["fruit"], abs=0.005)
    assert (tmp_path / "sw" / "pass_speed.png").read_bytes()[:4] == b"\x89PNG"
    # The same sweep resumes (nothing to fly); another one in that folder is refused.
    again = fruitcount.sweep(grid, missions=2, seed=SEED, out_dir=tmp_path / "sw", progress=False)
    assert again["table"] == r["table"]
    with pytest.raises(ValueError, match="holds another sweep"):
        fruitcount.sweep({"pass_speed": [0.5]}, missions=2, seed=SEED, out_dir=tmp_path / "sw")
    with pytest.raises(ValueError, match="no value"):
        fruitcount.sweep({"pass_speed": []}, missions=2, out_dir=tmp_path / "e")
    with pytest.raises(ValueError, match="unknown field `pass_sped`"):
        fruitcount.sweep({"pass_sped": [1.0]}, missions=2, out_dir=tmp_path / "e")
    assert not (tmp_path / "e" / "point_000.jsonl").exists()


def test_settings_are_one_structure_from_cli_python_and_toml(tmp_path):
    settings = {"pass_speed": 0.6, "detector": {"fruit_min_area_px": 90.0}}
    toml = tmp_path / "s.toml"
    toml.write_text("pass_speed = 0.6\n[detector]\nfruit_min_area_px = 90.0\n")
    out = tmp_path / "cli.jsonl"
    subprocess.run([str(BIN), "eval", "--missions", "1", "--seed", "3", "--settings", str(toml), "--out", str(out)], check=True, capture_output=True, timeout=300)
    via_set = tmp_path / "set.jsonl"
    subprocess.run([str(BIN), "eval", "--missions", "1", "--seed", "3", "--set", "pass_speed=0.6", "--set", "detector.fruit_min_area_px=90", "--out", str(via_set)], check=True, capture_output=True, timeout=300)
    line = fruitcount.fly_scheduled(3, 0, settings)
    assert out.read_text() == via_set.read_text() == line + "\n"
    assert json.loads(line)["settings"]["pass_speed"] == 0.6
    assert fruitcount.check_settings(settings)["detector"] == {"fruit_min_area_px": 90.0}
    for bad, match in [({"pass_sped": 1}, "unknown field `pass_sped`"), ({"standoff": 0}, "standoff must be in"), ({"strategy": "fast"}, "unknown strategy `fast`")]:
        with pytest.raises(ValueError, match=match):
            fruitcount.check_settings(bad)
        with pytest.raises(ValueError, match=match):
            fruitcount.evaluate(1, settings=bad)


def test_python_m_fruitcount_sweep_and_an_unreachable_scheduler(tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text("pass_speed = [0.3, 0.6]\n")
    run = lambda *a: subprocess.run([sys.executable, "-m", "fruitcount", "sweep", str(grid), *a], capture_output=True, text=True, timeout=300)  # noqa: E731
    ok = run("--missions", "1", "--seed", "2", "--out", str(tmp_path / "sw"), "--quiet")
    assert ok.returncode == 0, ok.stderr
    assert "pass_speed" in ok.stdout and (tmp_path / "sw" / "summary.txt").exists()
    bad = run("--missions", "1", "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "x"))
    assert bad.returncode != 0
    assert "no Dask scheduler answers at tcp://127.0.0.1:9 within 10 s" in bad.stderr, bad.stderr


def test_faults_in_the_settings_reach_the_dask_workers(client):
    settings = {"faults": {"frame_drop": {"rate": 0.3}, "odometry_freeze": {"rate": 1.0}}}
    local = fruitcount.evaluate(2, seed=SEED, settings=settings)
    r = fruitcount.evaluate(2, seed=SEED, settings=settings, executor=client, progress=False)
    assert lines_of(r) == lines_of(local)
    for rec in r["records"]:
        assert rec["settings"]["faults"]["frame_drop"]["rate"] == 0.3
        kinds = [f["kind"] for f in rec["faults"]["injected"]]
        assert "odometry_freeze" in kinds, rec["faults"]
        # Noticed, and recovered where three frames of a view allowed it: every bed that is
        # miscounted is one the record says is incomplete.
        assert rec["faults"]["noticed"]
        assert rec["complete"] == (not rec["incomplete_beds"])
        wrong = [b["bed"] for b in rec["per_bed"] if b["count"] != b["truth"]]
        assert set(wrong) <= set(rec["incomplete_beds"]), rec["per_bed"]


def _moments(n, seed):
    """n fractions in [0, 1) from a fixed seed (SplitMix64), so that a failure repeats."""
    x, out = seed, []
    for _ in range(n):
        x = (x + 0x9E3779B97F4A7C15) & (2**64 - 1)
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & (2**64 - 1)
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & (2**64 - 1)
        out.append(((z ^ (z >> 31)) >> 11) / 2.0**53)
    return out


def test_a_sweep_killed_at_20_moments_resumes_to_the_files_of_one_run(tmp_path):
    import time

    grid = tmp_path / "grid.toml"
    grid.write_text("pass_speed = [0.3, 0.6]\n")
    cmd = lambda out: [sys.executable, "-m", "fruitcount", "sweep", str(grid), "--missions", "2", "--seed", "2", "--out", str(out), "--quiet"]  # noqa: E731
    t0 = time.monotonic()
    subprocess.run(cmd(tmp_path / "whole"), check=True, capture_output=True, timeout=300)
    span = time.monotonic() - t0

    def files(d):
        return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.suffix != ".png"}

    want = files(tmp_path / "whole")
    assert set(want) == {"sweep.json", "point_000.jsonl", "point_001.jsonl", "summary.txt", "summary.csv"}
    parts = tmp_path / "parts"
    killed, draws = 0, iter(_moments(400, 21))
    for run in range(200):
        if killed == 20:
            break
        p = subprocess.Popen(cmd(parts), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            p.wait(timeout=span * next(draws))
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGKILL)
            killed += 1
        p.wait()
        # No torn file under a final name: sweep.json parses, every whole results line is one
        # of the undisturbed run's, and the tables appear only whole.
        have = files(parts) if parts.exists() else {}
        if "sweep.json" in have:
            assert have["sweep.json"] == want["sweep.json"]
        for name in ("point_000.jsonl", "point_001.jsonl"):
            whole = have.get(name, b"").rpartition(b"\n")[0].splitlines()
            assert set(whole) <= set(want[name].splitlines()), (run, name)
        for name in ("summary.txt", "summary.csv"):
            assert have.get(name, want[name]) == want[name], (run, name)
        if have.keys() >= want.keys() and all(have[k] == want[k] for k in ("point_000.jsonl", "point_001.jsonl")):
            shutil.rmtree(parts)  # a completed round: the next kills start a new one
    assert killed == 20
    subprocess.run(cmd(parts), check=True, capture_output=True, timeout=300)
    have = files(parts)
    assert have.keys() == want.keys()
    for name in want:
        if name.endswith(".jsonl"):
            assert sorted(have[name].splitlines()) == sorted(want[name].splitlines()), name
        else:
            assert have[name] == want[name], name
    assert not list(parts.glob("*.part"))
