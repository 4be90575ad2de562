"""Evaluation at scale, measured side by side in one run (by hand; writes a Markdown table):

1. the in-process evaluation of N missions on 2 threads, against the same N missions on a Dask
   LocalCluster of 2 single-threaded worker processes (the overhead);
2. M missions on 1 worker and on 2 (the scaling);
3. the scheduler's cost per task: no-op tasks through the same client.

    target/pyenv/bin/python benches/scale.py --missions 200 --scaling 60
"""

import argparse
import json
import platform
import time

import fruitcount
from distributed import Client, LocalCluster


def noop(i):
    return i


def timed(f):
    t = time.perf_counter()
    r = f()
    return r, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--missions", type=int, default=200)
    ap.add_argument("--scaling", type=int, default=60)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noop", type=int, default=2000)
    a = ap.parse_args()
    rows = []
    local, t_local = timed(lambda: fruitcount.evaluate(a.missions, seed=a.seed, jobs=2))
    rows.append(("in-process, 2 threads", a.missions, t_local))
    for workers, n in ((2, a.missions), (2, a.scaling), (1, a.scaling)):
        (cluster, client), t_up = timed(lambda: (lambda c: (c, Client(c)))(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50)))
        r, t = timed(lambda: fruitcount.evaluate(n, seed=a.seed, executor=client, progress=False))
        assert not r["failed"], r["failed"]
        if n == a.missions:
            same = sorted(json.dumps(x, sort_keys=True) for x in r["records"]) == sorted(json.dumps(x, sort_keys=True) for x in local["records"])
            assert same, "Dask records differ from the in-process ones"
        rows.append((f"LocalCluster, {workers} worker process{'es' if workers > 1 else ''} × 1 thread (start-up {t_up:.1f} s, not counted)", n, t))
        if workers == 2 and n == a.missions:
            futs = None
            _, t0 = timed(lambda: client.gather(client.map(noop, range(a.noop), pure=False)))
            per_task_ms = 1e3 * t0 / a.noop
        client.close()
        cluster.close()
    print(f"machine: {platform.processor() or platform.machine()}, {platform.python_version()}, {time.strftime('%Y-%m-%d')}")
    print("| run | missions | wall s | missions/s |")
    print("|---|---|---|---|")
    for name, n, t in rows:
        print(f"| {name} | {n} | {t:.1f} | {n / t:.3f} |")
    print(f"\noverhead: Dask 2 workers / in-process 2 threads = {rows[1][2] / rows[0][2]:.3f} on {a.missions} missions")
    print(f"scaling: {a.scaling} missions, 1 → 2 workers: {rows[3][2] / rows[2][2]:.2f}x the rate")
    print(f"scheduler cost per task (no-op tasks, client.map of {a.noop}, 2 workers): {per_task_ms:.2f} ms")


if __name__ == "__main__":
    main()
