"""Evaluations and sweeps at scale: missions as tasks on any ``concurrent.futures.Executor`` or a
``dask.distributed.Client``, results appended by the caller's process as they arrive.

How it works:

1. A mission is a pure task, ``fly_scheduled(seed, index, settings)`` → its record line (the
   line ``fruitcount eval`` writes). The task's arguments are two integers and a JSON text, so
   it pickles to any worker that has the same wheel installed.
2. The caller submits tasks in bounded batches (at most ``batch`` in flight), so memory stays
   flat for 10⁵ missions, and appends each line to the results file the moment it arrives
   (``ResultsLog``: the resume rules of ``fruitcount eval``).
3. A task whose worker died is resubmitted (Dask reschedules it itself; a ``KilledWorker`` is
   resubmitted here, up to ``retries`` times); a task that raised is reported in ``failed``
   with its error, and the run goes on.
4. A sweep is the product of a grid of settings, every point on the same missions (the same
   seed), one results file per point, and a table of the points.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import sys
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, Executor
from concurrent.futures import wait as futures_wait
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from . import _fruitcount

__all__ = ["evaluate", "sweep"]


def _fly(seed: int, index: int, settings: str) -> str:
    """The task: one mission's record line (module-level, so that it pickles by reference)."""
    return _fruitcount.fly_scheduled(seed, index, settings)


def _settings_json(strategy: str | None, settings: Mapping[str, Any] | None) -> str:
    merged = dict(settings or {})
    if strategy is not None:
        merged["strategy"] = strategy
    return json.dumps(_fruitcount.check_settings(merged))


class _Adapter:
    """Submission and waiting for a ``concurrent.futures.Executor`` or a Dask ``Client``."""

    def __init__(self, executor: Any):
        self.executor = executor
        module = type(executor).__module__
        self.dask = module.startswith("distributed")
        if not self.dask and not isinstance(executor, Executor):
            raise TypeError(
                "executor: expected a concurrent.futures.Executor or a dask.distributed.Client, "
                f"got {type(executor).__name__}"
            )

    def workers(self) -> int:
        if self.dask:
            info = self.executor.scheduler_info()
            return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        return max(1, getattr(self.executor, "_max_workers", os.cpu_count() or 1))

    def submit(self, seed: int, index: int, settings: str):
        if self.dask:
            return self.executor.submit(_fly, seed, index, settings, pure=False)
        return self.executor.submit(_fly, seed, index, settings)

    def wait_any(self, futures):
        if self.dask:
            from distributed import wait

            return wait(list(futures), return_when="FIRST_COMPLETED").done
        return futures_wait(list(futures), return_when=FIRST_COMPLETED).done

    def is_worker_death(self, error: BaseException) -> bool:
        return type(error).__name__ in ("KilledWorker", "BrokenProcessPool")

    def cancel(self, futures) -> None:
        for f in futures:
            f.cancel()


class _Progress:
    """done/total, rate, ETA and the running mean on one line of stderr."""

    def __init__(self, total: int, show: bool, prior: Sequence[float]):
        self.total, self.show, self.done = total, show, 0
        self.sum, self.count = sum(prior), len(prior)
        self.started = time.monotonic()

    def step(self, total_score: float | None) -> None:
        self.done += 1
        if total_score is not None:
            self.sum += total_score
            self.count += 1
        if not self.show:
            return
        elapsed = max(time.monotonic() - self.started, 1e-9)
        rate = self.done / elapsed
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        mean = self.sum / self.count if self.count else float("nan")
        sys.stderr.write(
            f"\r{self.done}/{self.total} missions, {rate:.2f}/s, ETA {eta:.0f} s, mean score {mean:.2f}  "
        )
        sys.stderr.flush()

    def finish(self) -> None:
        if self.show:
            sys.stderr.write("\n")


def evaluate(
    n: int,
    *,
    seed: int = 0,
    strategy: str | None = None,
    settings: Mapping[str, Any] | None = None,
    jobs: int | None = None,
    out: str | os.PathLike[str] | None = None,
    executor: Any = None,
    batch: int | None = None,
    retries: int = 3,
    progress: bool | None = None,
    on_result: Callable[[int, str], None] | None = None,
    keep_records: bool = True,
) -> dict[str, Any]:
    """Fly missions 0..n of the paper's scheduler for ``seed`` (random species, 1..27 random
    beds, a random plant configuration each), as ``fruitcount eval`` does: in this process on
    all cores, or as tasks on an executor or a Dask cluster.

    Args:
        n: how many missions.
        seed: the evaluation seed: mission i of seed s is always the same mission.
        strategy: ``"default"`` or ``"paper"`` (over ``settings``' own).
        settings: every other knob, by name (``pass_speed``, ``dwell``, ``steady``,
            ``standoff``, ``height_offset``, ``wind``, ``odometry_noise``, ``detector``; see
            ``check_settings``). Unknown keys are an error.
        jobs: without an executor, the threads (default: all cores).
        out: a results file (JSON lines), appended to by this process as missions finish;
            missions already in it are not flown again; a file of another seed or other
            settings is refused, never truncated.
        executor: a ``concurrent.futures.Executor`` or a ``dask.distributed.Client``; None
            flies the missions in this process.
        batch: the most tasks in flight at once (default: 4 per worker thread, at least 8).
        retries: how many times a task whose worker died is resubmitted.
        progress: a progress line on stderr (default: when stderr is a terminal).
        on_result: called with (index, line) for every mission as it arrives (after it is
            appended to ``out``).
        keep_records: return every record; False keeps memory flat over 10⁵ missions (the
            records are then in ``out``, and ``records`` is empty).

    Returns:
        ``{"summary": ..., "records": [...], "failed": [...]}``: the summary of Tables 1 and 2
        (``missions``, ``mean`` with ``fruit``, ``time``, ``distance``, ``collision``,
        ``total``, ``missing_beds``, ``with_collisions``, ``counting_errors``, ``voided``, the
        mean time, distance and bed count; with an executor also ``failed``, the number of
        missions that raised), the record lines of missions 0..n by index (those of ``out``
        included), and the missions that raised, with their errors.

    Raises:
        ValueError: no mission, an unknown strategy or setting, a results file of another run.
        TypeError: an executor that is neither.
        KeyboardInterrupt: passed on; ``out`` then holds every mission finished so far and a
            later call resumes from it.

    Example:
        >>> from concurrent.futures import ProcessPoolExecutor
        >>> with ProcessPoolExecutor(2) as pool:
        ...     r = fruitcount.evaluate(4, seed=1, executor=pool)
        >>> r["summary"]["missions"]
        4
    """
    if n < 1:
        raise ValueError("the number of missions must be at least 1")
    settings_json = _settings_json(strategy, settings)
    if executor is None:
        if on_result is not None or batch is not None:
            raise ValueError("on_result and batch need an executor")
        r = _fruitcount._evaluate(n, seed=seed, settings=settings_json, jobs=jobs, out=out)
        return {"summary": r["summary"], "records": [json.loads(l) for l in r["lines"]], "failed": []}
    if jobs is not None:
        raise ValueError("jobs is for the in-process evaluation: size the executor instead")
    adapter = _Adapter(executor)
    log = _fruitcount.ResultsLog(os.fspath(out), n, seed, settings_json) if out is not None else None
    if log is not None and log.warning is not None:
        warnings.warn(log.warning, RuntimeWarning, stacklevel=2)
    done = set(log.done) if log is not None else set()
    prior_summary = log.summary(n) if log is not None else None
    prior = [prior_summary["mean"]["total"]] * prior_summary["missions"] if prior_summary else []
    todo = iter([i for i in range(n) if i not in done])
    limit = batch or max(8, 4 * adapter.workers())
    show = sys.stderr.isatty() if progress is None else progress
    bar = _Progress(n - len(done), show, prior)
    lines: dict[int, str] = {}
    tally = _fruitcount.Tally() if log is None else None
    failed: dict[int, str] = {}
    attempts: dict[int, int] = {}
    pending: dict[Any, int] = {}

    def fill() -> None:
        while len(pending) < limit:
            i = next(todo, None)
            if i is None:
                return
            pending[adapter.submit(seed, i, settings_json)] = i

    try:
        fill()
        while pending:
            for fut in adapter.wait_any(pending):
                i = pending.pop(fut)
                try:
                    line = fut.result()
                except BaseException as e:  # noqa: BLE001: a task's failure is data here
                    if isinstance(e, KeyboardInterrupt):
                        raise
                    if adapter.is_worker_death(e) and attempts.get(i, 0) < retries:
                        attempts[i] = attempts.get(i, 0) + 1
                        pending[adapter.submit(seed, i, settings_json)] = i
                        continue
                    failed[i] = f"{type(e).__name__}: {e}"
                    bar.step(None)
                    continue
                if log is not None:
                    log.append(line)
                else:
                    tally.add(line)
                    if keep_records:
                        lines[i] = line
                bar.step(json.loads(line)["points"]["total"])
                if on_result is not None:
                    on_result(i, line)
            fill()
    except BaseException:
        adapter.cancel(pending)
        raise
    finally:
        bar.finish()
    summary = log.summary(n) if log is not None else tally.summary()
    if summary is not None:
        summary.pop("text", None)
        # Missions that raised are in no results line: counted here, listed in "failed".
        summary["failed"] = len(failed)
    records: list[dict[str, Any]] = []
    if keep_records:
        by_index = {i: l for i, l in log.lines() if i < n} if log is not None else lines
        records = [json.loads(by_index[i]) for i in sorted(by_index)]
    return {
        "summary": summary,
        "records": records,
        "failed": [{"index": i, "error": failed[i]} for i in sorted(failed)],
    }


def _load_grid(grid: Mapping[str, Sequence[Any]] | str | os.PathLike[str]) -> dict[str, list[Any]]:
    if isinstance(grid, (str, os.PathLike)):
        try:
            import tomllib
        except ImportError:  # Python 3.10
            try:
                import tomli as tomllib
            except ImportError:
                raise ValueError("a TOML grid needs Python 3.11, or `pip install tomli`") from None

        path = Path(grid)
        try:
            grid = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{path}: {e}") from None
    if not isinstance(grid, Mapping):
        raise TypeError(f"grid: expected a dict of setting → list of values, got {type(grid).__name__}")
    out: dict[str, list[Any]] = {}
    for key, values in _flatten(grid):
        if not isinstance(values, (list, tuple)):
            values = [values]
        if len(values) == 0:
            raise ValueError(f"grid: {key} has no value: the grid has no point")
        out[key] = list(values)
    if not out:
        raise ValueError("grid: no setting: the grid has no point")
    return out


def _flatten(grid: Mapping[str, Any], prefix: str = ""):
    """``{"detector": {"fruit_min_area_px": [80, 100]}}`` → ``detector.fruit_min_area_px``."""
    for key, value in grid.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _flatten(value, f"{name}.")
        else:
            yield name, value


def _point_settings(point: Mapping[str, Any]) -> dict[str, Any]:
    settings: dict[str, Any] = {}
    for key, value in point.items():
        head, _, field = key.partition(".")
        if field:
            settings.setdefault(head, {})[field] = value
        else:
            settings[key] = value
    return settings


def _mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """The mean and the half-width of its 95 % interval (normal approximation)."""
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    mean = sum(values) / n
    if n < 2:
        return mean, float("nan")
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return mean, 1.96 * math.sqrt(var / n)


def sweep(
    grid: Mapping[str, Sequence[Any]] | str | os.PathLike[str],
    *,
    missions: int,
    seed: int = 0,
    out_dir: str | os.PathLike[str],
    executor: Any = None,
    jobs: int | None = None,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Run the full product of a grid of settings, every point on the same missions (the same
    seed) so that points compare pair for pair, each point into a results file of its own.

    Args:
        grid: setting → list of values (a dict, or the path of a TOML file); nested tables
            name detector fields (``[detector] fruit_min_area_px = [80, 100]``).
        missions: missions per point (0..missions of ``seed``).
        seed: the evaluation seed of every point.
        out_dir: the folder of the sweep: ``sweep.json`` (the grid, the missions, the seed),
            ``point_NNN.jsonl`` per point, ``summary.txt``, ``summary.csv`` and a figure per
            varied setting (``<setting>.png``: the mean total with its 95 % interval). A folder
            of another sweep is refused; the same sweep resumes.
        executor: as for ``evaluate`` (None: in this process).
        jobs: without an executor, the threads.
        progress: as for ``evaluate``.

    Returns:
        ``{"points": [...], "table": str}``: per point its settings, the summary of its results
        file, the mean total's 95 % half-width, and the missions that failed.

    Raises:
        ValueError: an unknown setting, a value out of range, a grid with no point, a folder
            that holds another sweep.

    Example:
        >>> r = fruitcount.sweep({"pass_speed": [0.3, 0.6]}, missions=4, seed=1, out_dir="sw")
        >>> [p["settings"]["pass_speed"] for p in r["points"]]
        [0.3, 0.6]
    """
    axes = _load_grid(grid)
    keys = list(axes)
    points = [dict(zip(keys, values)) for values in itertools.product(*(axes[k] for k in keys))]
    settings_of = [_point_settings(p) for p in points]
    checked = [json.dumps(_fruitcount.check_settings(s)) for s in settings_of]  # all, before any flight
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"grid": axes, "missions": missions, "seed": seed}
    mpath = out / "sweep.json"
    if mpath.exists():
        old = json.loads(mpath.read_text())
        if old != json.loads(json.dumps(manifest)):
            raise ValueError(
                f"{out}: holds another sweep ({mpath}: {json.dumps(old)}): give another out_dir"
            )
    elif any(out.glob("point_*.jsonl")):
        raise ValueError(f"{out}: holds results files of another sweep (no sweep.json): give another out_dir")
    else:
        _write_atomically(mpath, json.dumps(manifest, indent=1) + "\n")
    rows = []
    for k, (point, s) in enumerate(zip(points, checked)):
        path = out / f"point_{k:03d}.jsonl"
        r = evaluate(missions, seed=seed, settings=json.loads(s), out=path, executor=executor, jobs=jobs, progress=progress, keep_records=executor is None)
        totals = [json.loads(l)["points"]["total"] for i, l in _fruitcount.ResultsLog(str(path), missions, seed, s).lines() if i < missions]
        mean, half = _mean_ci(totals)
        rows.append({"point": k, "settings": point, "file": str(path), "summary": r["summary"], "ci95": half, "mean_total": mean, "failed": r["failed"]})
    table = _write_table(out, keys, rows)
    for key in keys:
        if len(axes[key]) > 1:
            _write_figure(out, key, rows, keys)
    return {"points": rows, "table": table}


COLUMNS = ["fruit", "time", "distance", "collision", "total"]


def _write_table(out: Path, keys: list[str], rows: list[dict[str, Any]]) -> str:
    header = keys + [f"p_{c[0]}" if c != "total" else "p" for c in COLUMNS] + ["±95%", "count errors", "collisions", "voided", "failed"]
    body = []
    for r in rows:
        s = r["summary"] or {}
        mean = s.get("mean", {})
        body.append(
            [str(r["settings"][k]) for k in keys]
            + [f"{mean.get(c, float('nan')):.2f}" for c in COLUMNS]
            + [f"{r['ci95']:.2f}"]
            + [str(s.get(k, {}).get("missions", 0)) for k in ("counting_errors", "with_collisions", "voided")]
            + [str(len(r["failed"]))]
        )
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(header)]
    fmt = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    text = "\n".join([fmt(header), fmt(["-" * w for w in widths])] + [fmt(b) for b in body]) + "\n"
    _write_atomically(out / "summary.txt", text)
    table = io.StringIO(newline="")
    w = csv.writer(table)
    w.writerow(header)
    w.writerows(body)
    _write_atomically(out / "summary.csv", table.getvalue())
    return text


def _write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all: into ``<path>.part``, flushed to disk,
    then renamed over ``path`` (as the Rust writers do), so a killed sweep leaves no torn file."""
    part = path.with_name(path.name + ".part")
    with open(part, "w", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(part, path)


def _write_figure(out: Path, key: str, rows: list[dict[str, Any]], keys: list[str]) -> None:
    """The mean total with its 95 % interval against one setting, one line per combination of
    the others."""
    others = [k for k in keys if k != key]
    series: dict[str, list[tuple[float, float, float]]] = {}
    for r in rows:
        label = ", ".join(f"{k}={r['settings'][k]}" for k in others) or "mean total"
        x = r["settings"][key]
        if not isinstance(x, (int, float)) or isinstance(x, bool):
            return  # a text-valued setting (strategy) has no axis; the table shows it
        series.setdefault(label, []).append((float(x), r["mean_total"], r["ci95"]))
    _fruitcount.sweep_figure(
        str(out / f"{key.replace('.', '_')}.png"),
        f"mean total score against {key} ({rows[0]['summary']['missions'] if rows[0]['summary'] else 0} missions a point)",
        key,
        [(label, sorted(points)) for label, points in series.items()],
    )
