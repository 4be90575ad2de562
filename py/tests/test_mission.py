"""Whole missions from Python: the report, the trace, determinism, the GIL, bad inputs."""

import threading
import time

import numpy as np
import pytest

import fruitcount


def test_run_mission_counts_the_scenario_truth():
    m = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4")
    # eval_4: beds 2, 3 and 8 hold 7, 4 and 0 tomatoes.
    assert (m.plant, m.beds, m.count, m.truth) == ("Tomato", [2, 3, 8], 11, 11)
    assert [b["truth"] for b in m.per_bed] == [7, 4, 0]
    assert m.collisions == 0 and m.void is None
    p = m.points
    assert p["fruit"] == 50.0
    assert p["time"] == pytest.approx(25 * np.exp(1 - m.time_s / 100))
    assert p["distance"] == pytest.approx(25 * np.exp(2 * (1 - m.distance_m / 150)))
    assert p["total"] == pytest.approx(p["fruit"] + p["time"] + p["distance"] - p["collision"])
    d = m.to_dict()
    for key in ("plant", "beds", "count", "truth", "per_bed", "time_s", "distance_m",
                "collisions", "void", "points", "frames", "flight"):
        assert key in d
    assert d["count"] == m.count and d["points"] == p
    assert "counted 11 of 11" in repr(m)
    # The bounds: the flight is no shorter or faster, and the best score is an exact count
    # at them.
    b = m.bound
    assert d["bound"] == b
    for kind in ("views", "anywhere"):
        x = b[kind]
        assert x["distance_m"] <= m.distance_m and x["time_s"] <= m.time_s
        assert x["best"] == pytest.approx(
            50 + 25 * np.exp(1 - x["time_s"] / 100) + 25 * np.exp(2 * (1 - x["distance_m"] / 150)))
        assert x["best"] >= p["total"]


def test_trace_is_the_flight_at_50_hz():
    m = fruitcount.run_mission("Pepper 21", seed=2)
    t = m.trace
    assert t.dtype == np.float64 and t.shape[1] == len(m.trace_columns) == 14
    assert m.trace_columns[:4] == ["t_s", "x_m", "y_m", "z_m"]
    assert np.allclose(np.diff(t[:-1, 0]), 0.02)
    assert t[-1, 0] == pytest.approx(m.time_s, abs=0.03)
    # Flown position against the tracked reference.
    err = np.linalg.norm(t[:, 1:4] - t[:, 10:13], axis=1)
    assert err.max() < 0.15
    # Path length from the trace (50 Hz) close to the referee's (200 Hz).
    length = np.linalg.norm(np.diff(t[:, 1:4], axis=0), axis=1).sum()
    assert length == pytest.approx(m.distance_m, rel=0.01)


def test_same_arguments_same_report_and_the_seed_matters():
    a = fruitcount.run_mission("Eggplant 4 5", seed=3, wind_n=4.0, odometry_noise_m=0.01)
    b = fruitcount.run_mission("Eggplant 4 5", seed=3, wind_n=4.0, odometry_noise_m=0.01)
    c = fruitcount.run_mission("Eggplant 4 5", seed=4, wind_n=4.0, odometry_noise_m=0.01)
    assert a.to_dict() == b.to_dict()
    assert np.array_equal(a.trace, b.trace)
    assert a.distance_m != c.distance_m


def test_run_mission_releases_the_gil():
    ticks = 0
    stop = False

    def count():
        nonlocal ticks
        while not stop:
            ticks += 1
            time.sleep(0.001)

    th = threading.Thread(target=count)
    th.start()
    t0 = time.perf_counter()
    fruitcount.run_mission("Tomato 1 2 3 4", seed=1)
    elapsed = time.perf_counter() - t0
    stop = True
    th.join()
    # The other thread kept running during the mission: with the GIL held it would get no
    # tick at all; free, it ticks about every 1-2 ms.
    assert ticks > 20 * elapsed


@pytest.mark.parametrize(
    "mission, match",
    [
        ("Tomato", "no beds"),
        ("Apple 1 2", "unknown plant `Apple`"),
        ("Tomato 0 28", "bed 0 does not exist"),
        ("Tomato 2 two", "bed `two` is not a number"),
        ("", "no mission: give `<Plant> <bed>...`"),
    ],
)
def test_bad_missions_raise_value_error(mission, match):
    with pytest.raises(ValueError, match=match):
        fruitcount.run_mission(mission)


def test_bad_options_raise_value_error():
    with pytest.raises(ValueError, match="unknown scenario `nope`"):
        fruitcount.run_mission("Tomato 2", scenario="nope")
    with pytest.raises(ValueError, match="the wind must be a finite value ≥ 0, not -1"):
        fruitcount.run_mission("Tomato 2", wind_n=-1.0)
    with pytest.raises(OverflowError):
        fruitcount.run_mission("Tomato 2", seed=-1)
    with pytest.raises(ValueError, match="the stream's rate must be a rate in Hz from 0 .off. to the 50 Hz"):
        fruitcount.run_mission("Tomato 2", stream_hz=100.0)


def test_a_fly_through_mission_counts_from_every_frame():
    """``stream_hz``: the camera's frames along the whole flight besides the views', fused in
    3-D; the same flight, the same exact count, every fruit seen many times."""
    views = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4")
    m = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4", stream_hz=10.0)
    assert (m.count, m.truth) == (11, 11) and (m.time_s, m.distance_m) == (views.time_s, views.distance_m)
    s = m.to_dict()["stream"]
    assert s["hz"] == 10.0 and s["counted"] == s["frames"] > 0 and s["per_face"][0] >= 2, s
    assert s["in_bed"] > 3 * m.truth, s
    assert "stream" not in views.to_dict()


def test_the_default_world_is_made_for_the_mission():
    m = fruitcount.run_mission("Tomato 2 3 8")
    d = m.to_dict()
    assert d["world"] == "organisers seed 0"
    assert m.truth > 0 and m.count == m.truth
    u = fruitcount.run_mission("Tomato 2 3 8", world="uniform").to_dict()
    assert u["world"] == "uniform seed 0" and u["count"] == u["truth"]
    with pytest.raises(ValueError, match="world `flat` is neither a generator"):
        fruitcount.run_mission("Tomato 2", world="flat")
    with pytest.raises(ValueError, match="a scenario has its own plants"):
        fruitcount.run_mission("Tomato 2", scenario="eval_4", world="uniform")
    # A render of a seeded world: the generator draws the world's mission too.
    v = fruitcount.render_bed(2, "west", seed=0, world="organisers")
    w = fruitcount.render_bed(2, "west", seed=0, world="uniform")
    assert (v.truth["scenario"], w.truth["scenario"]) == ("organisers:0", "uniform:0")
    # The world a mission flew in: made for its mission, as run_mission made it.
    # Bed 2 holds 2 tomatoes, one on each face: the west view shows the one the mission's
    # west frame counted.
    f = fruitcount.render_bed(2, "west", seed=0, mission="Tomato 2 3 8")
    bed2 = d["per_bed"][0]
    assert (bed2["truth"], bed2["west"]) == (2, 1)
    assert f.bed_counts["tomato"] == bed2["west"]
    with pytest.raises(ValueError, match="a mission chooses the world of a seed"):
        fruitcount.render_bed(2, "west", mission="Tomato 2")


def test_the_paper_strategy_stops_at_each_viewpoint():
    d = fruitcount.run_mission("Pepper 21", seed=2)
    p = fruitcount.run_mission("Pepper 21", seed=2, strategy="paper")
    # Two viewpoints, each a full stop and a 1 s hover; the default passes them as fast as the
    # ideal camera allows (the tracker's limit), though at the two faces of one aisle it nearly
    # stops too, to turn, so the paper's is slower by less than its hovers here.
    assert p.time_s > d.time_s
    pf, df = p.to_dict()["flight"], d.to_dict()["flight"]
    assert (pf["view_speed_m_s"], pf["view_speed_from"]) == (0.0, "stopping at each")
    assert (df["view_speed_m_s"], df["view_speed_from"]) == (5.0, "the tracker's limit")
    assert all(f["speed_m_s"] < 0.2 for f in p.to_dict()["frames"])
    assert p.count == d.count == p.truth
    with pytest.raises(ValueError, match="unknown strategy"):
        fruitcount.run_mission("Pepper 21", strategy="fast")


def test_faults_from_a_dict_or_the_field_profile_are_noticed_and_recovered():
    m = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4",
                               faults={"frame_drop": 0.15, "odometry_jump": 1.0})
    assert m.count == m.truth == 11 and m.complete and m.incomplete_beds == []
    f = m.faults
    assert [e["kind"] for e in f["injected"]] == ["odometry_jump"]
    seen = {n["what"] for n in f["noticed"]}
    assert seen == {"missing", "odometry_rejected"}, f["noticed"]
    # The same numbers give the same report, whatever spelled them.
    again = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4",
                                   faults={"odometry_jump.rate": 1, "frame_drop.rate": 0.15})
    assert again.to_dict() == m.to_dict()
    none = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4")
    assert none.faults is None and none.complete
    lost = fruitcount.run_mission("Tomato 2", scenario="eval_4", faults={"frame_drop": 1})
    assert not lost.complete and lost.incomplete_beds == [2]


def test_bad_faults_are_python_errors():
    with pytest.raises(ValueError, match="unknown fault kind `frame_drip`"):
        fruitcount.run_mission("Tomato 2", faults={"frame_drip": 0.5})
    with pytest.raises(ValueError, match=r"frame_drop.rate is 1.5: expected 0 to 1"):
        fruitcount.run_mission("Tomato 2", faults={"frame_drop": 1.5})
    with pytest.raises(ValueError, match="`frame_drop` must be a number, got str"):
        fruitcount.run_mission("Tomato 2", faults={"frame_drop": "often"})
    with pytest.raises(FileNotFoundError):
        fruitcount.run_mission("Tomato 2", faults="/nonexistent/faults.toml")
    with pytest.raises(TypeError, match="faults: expected None, a fault profile file"):
        fruitcount.run_mission("Tomato 2", faults=3)
