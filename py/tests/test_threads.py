"""count_fruits and run_mission from 8 Python threads at once give exactly what they give one
after another: both release the GIL, and the detector's scratch buffers are per thread."""

from concurrent.futures import ThreadPoolExecutor

import fruitcount

VIEWS = [(14, "west"), (5, "east"), (20, "west"), (23, "east")]


def fruits_of(r):
    return r.counts, [(f.species, f.center_px, f.bbox, f.area_px, f.depth_m) for f in r.fruits]


def test_count_fruits_from_8_threads_equals_serial():
    views = [fruitcount.render_bed(bed, side, scenario="eval_4") for bed, side in VIEWS]
    # With depth and without (the colour-only path measures the cards): 8 kinds of call.
    calls = [(v.rgb, v.depth) for v in views] + [(v.rgb, None) for v in views]
    serial = [fruits_of(fruitcount.count_fruits(rgb, depth)) for rgb, depth in calls]
    assert all(s[0]["tomato"] + s[0]["pepper"] + s[0]["eggplant"] > 0 for s in serial[:4])
    jobs = [i % len(calls) for i in range(96)]
    with ThreadPoolExecutor(max_workers=8) as pool:
        got = list(pool.map(lambda i: fruits_of(fruitcount.count_fruits(*calls[i])), jobs))
    for i, r in zip(jobs, got):
        assert r == serial[i], i


def test_run_mission_from_8_threads_equals_serial():
    missions = [("Tomato 2", seed) for seed in range(8)]
    serial = [fruitcount.run_mission(m, seed=s).to_dict() for m, s in missions]
    with ThreadPoolExecutor(max_workers=8) as pool:
        got = list(pool.map(lambda ms: fruitcount.run_mission(ms[0], seed=ms[1]).to_dict(), missions))
    assert got == serial
