#!/usr/bin/env python3
"""fruitcount's planner against the reference libraries, on the same inputs, timed the same way.

- Tours: ``fast_tsp.find_tour`` (PyPI) and ``fruitcount.solve_tsp`` on the same integer cost
  matrices (the missions' cost matrices: each leg's estimated flight time plus the default
  strategy's 1.5 s per metre, in 2 ms units), plus the exact optimum
  (Held–Karp) where there are at most 15 viewpoints.
- Time parametrisation: ``toppra`` (PyPI: TOPPRA with ``ParametrizeConstAccel`` on a dense grid)
  and ``fruitcount.parametrize_path`` on the same natural cubic spline through each mission's
  waypoints, under the same limits; durations, run times, and the largest limit violation when
  each result is sampled at 1 kHz.

Run by hand, not in CI:

    python3 -m venv /tmp/cmp && /tmp/cmp/bin/pip install fast_tsp toppra numpy scipy maturin
    /tmp/cmp/bin/maturin build --release -m py/Cargo.toml -o target/wheels
    /tmp/cmp/bin/pip install target/wheels/fruitcount-*.whl
    /tmp/cmp/bin/python benches/compare_planner.py [--missions 100] [--seed 1]
"""

import argparse
import random
import statistics
import time

import numpy as np

import fruitcount

try:
    import fast_tsp
    import toppra
    import toppra.algorithm
    import toppra.constraint
except ImportError as e:  # pragma: no cover - a hand-run script
    raise SystemExit("this script needs fast_tsp and toppra: pip install fast_tsp toppra") from e

VEL = [5.0, 5.0, 5.0, 2.5]
ACC = [1.5, 1.5, 1.0, 1.5]


def random_mission(rng):
    n = rng.randint(1, 27)
    return rng.choice(["Tomato", "Pepper", "Eggplant"]), sorted(rng.sample(range(1, 28), n))


def tour_cost(c, order):
    return sum(c[order[i]][order[(i + 1) % len(order)]] for i in range(len(order)))


def toppra_run(knots, waypoints):
    path = toppra.SplineInterpolator(knots, waypoints, bc_type="natural")
    cons = [toppra.constraint.JointVelocityConstraint(np.array(VEL)), toppra.constraint.JointAccelerationConstraint(np.array(ACC))]
    grid = np.linspace(0, knots[-1], max(200, int(knots[-1] / 0.02)))
    algo = toppra.algorithm.TOPPRA(cons, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    start = time.perf_counter()
    traj = algo.compute_trajectory(0, 0)
    seconds = time.perf_counter() - start
    if traj is None:
        return None
    ts = np.arange(0, traj.duration, 1e-3)
    v = traj(ts, 1)
    a = traj(ts, 2)
    over = max(float(np.max(np.abs(v) / np.array(VEL))), float(np.max(np.abs(a) / np.array(ACC)))) - 1.0
    return traj.duration, seconds, over


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--missions", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    gaps_exact, vs_fast, fast_ms, ours_ms = [], [], [], []
    top = []
    for _ in range(a.missions):
        plant, beds = random_mission(rng)
        plan = fruitcount.plan_mission(plant, beds)
        # fast_tsp takes 16-bit distances: 2 ms units hold the longest leg (about 71 s with the
        # distance's 1.5 s per metre).
        c = (np.array(plan["costs"]) * 500).round().astype(np.int64)
        s = time.perf_counter()
        fast = fast_tsp.find_tour(c.tolist())
        fast_ms.append((time.perf_counter() - s) * 1e3)
        fast = fast[fast.index(0):] + fast[: fast.index(0)]
        s = time.perf_counter()
        order, _ = fruitcount.solve_tsp(c)
        ours_ms.append((time.perf_counter() - s) * 1e3)
        ours, theirs = tour_cost(c, order), tour_cost(c, fast)
        vs_fast.append((ours - theirs) / theirs)
        if ours > theirs:
            print(f"  worse than fast_tsp: {plant} {' '.join(map(str, beds))}: {ours} vs {theirs}")
        if len(beds) * 2 <= 15:
            exact, _ = fruitcount.solve_tsp(c, exact_max=15)
            gaps_exact.append((ours - tour_cost(c, exact)) / tour_cost(c, exact))
        wp = np.array(plan["waypoints"])
        ours_p = fruitcount.parametrize_path(wp, VEL, ACC)
        ours_over = max(
            max(abs(x) / l for row in ours_p["velocity"] for x, l in zip(row, VEL)),
            max(abs(x) / l for row in ours_p["acceleration"] for x, l in zip(row, ACC)),
        ) - 1.0
        theirs_p = toppra_run(np.array(ours_p["knots"]), wp)
        if theirs_p:
            top.append((ours_p["duration_s"], theirs_p[0], ours_p["compute_s"], theirs_p[1], ours_over, theirs_p[2]))
    print(f"{a.missions} random missions (seed {a.seed}), integer cost matrices in 2 ms units")
    print(f"tour vs exact (<= 15 viewpoints, {len(gaps_exact)} missions): mean gap {statistics.mean(gaps_exact) * 100:.3f} %, worst {max(gaps_exact) * 100:.3f} %")
    print(f"tour vs fast_tsp: mean {statistics.mean(vs_fast) * 100:+.3f} %, worst {max(vs_fast) * 100:+.3f} %, better on {sum(g < -1e-12 for g in vs_fast)}, equal on {sum(abs(g) <= 1e-12 for g in vs_fast)}, worse on {sum(g > 1e-12 for g in vs_fast)}")
    print(f"tour time: fruitcount median {statistics.median(ours_ms):.2f} ms, fast_tsp median {statistics.median(fast_ms):.2f} ms")
    if top:
        d = [t[0] / t[1] - 1 for t in top]
        print(f"TOPP-RA on {len(top)} mission paths: duration fruitcount/toppra - 1: mean {statistics.mean(d) * 100:+.2f} %, range {min(d) * 100:+.2f} .. {max(d) * 100:+.2f} %")
        print(f"  run time: fruitcount median {statistics.median(t[2] for t in top) * 1e3:.2f} ms, toppra median {statistics.median(t[3] for t in top) * 1e3:.2f} ms")
        print(f"  largest limit overshoot at 1 kHz: fruitcount {max(t[4] for t in top) * 100:.2f} %, toppra {max(t[5] for t in top) * 100:.2f} % (median {statistics.median(t[5] for t in top) * 100:.2f} %)")


if __name__ == "__main__":
    main()
