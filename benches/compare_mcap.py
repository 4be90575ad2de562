#!/usr/bin/env python3
"""Reading a recording: the reference libraries (mcap + mcap-ros2-support from PyPI) decoding
every message, against fruitcount.replay (streaming read, zstd, CDR decoding *and* the detector,
location and fusion on every frame). Run by hand, from the venv scripts/test builds:

    target/pyenv/bin/python benches/compare_mcap.py [mission words] [--repeat N]
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import fruitcount
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def decode_all(path):
    n = 0
    with open(path, "rb") as f:
        for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            n += 1
    return n


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mission", nargs="*", default=["Tomato", "2", "3", "8"])
    ap.add_argument("--scenario", default="eval_4")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.mcap"
        m = fruitcount.run_mission(" ".join(a.mission), scenario=a.scenario, record=path)
        size = path.stat().st_size / 1e6
        py_min, py_med, n = best(lambda: decode_all(path), a.repeat)
        fc_min, fc_med, r = best(lambda: fruitcount.replay(path), a.repeat)
    print(f"recording: {' '.join(a.mission)} ({a.scenario}), {len(m.to_dict()['frames'])} frames, "
          f"{n} messages, {size:.1f} MB")
    print(f"mcap + mcap-ros2-support, decode every message: min {py_min*1e3:.0f} ms, median {py_med*1e3:.0f} ms")
    print(f"fruitcount.replay (decode images + count + fuse): min {fc_min*1e3:.0f} ms, median {fc_med*1e3:.0f} ms")
    print(f"ratio (reference / fruitcount, medians): {py_med / fc_med:.1f}x; counts: mission {m.count}, replay {r['count']}")


if __name__ == "__main__":
    main()
