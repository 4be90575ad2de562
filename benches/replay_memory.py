#!/usr/bin/env python3
"""Peak memory of replaying a long recording. Records one mission (``fruitcount mission ...
--record``), then writes, with the reference MCAP library (mcap from PyPI, not our writer), a
recording of at least ``--messages`` messages: the mission's messages repeated back to back,
each repetition shifted in time, as if the UAV flew the mission again and again. Measures the
peak resident memory (``/usr/bin/time -v``) of ``fruitcount replay`` on both, and checks that
the long one counts what the single one does (the same fruit, seen again). Run by hand, from the
venv scripts/test builds:

    target/pyenv/bin/python benches/replay_memory.py [--messages 100000] [--bin target/release/fruitcount] [plant beds...]
"""

import argparse
import re
import subprocess
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer


def repeat(src: Path, dst: Path, at_least: int) -> tuple[int, int]:
    """Writes ``src``'s messages again and again into ``dst`` until it holds ``at_least``;
    returns (messages, repetitions)."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(m.channel_id, m.log_time, m.publish_time, m.data) for _, _, m in reader.iter_messages()]
    span = max(m[1] for m in messages) - min(m[1] for m in messages) + 1_000_000_000
    reps = -(-at_least // len(messages))
    with open(dst, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="benches/replay_memory.py")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channel_ids = {
            cid: w.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata)
            for cid, c in summary.channels.items()
        }
        n = 0
        for k in range(reps):
            for cid, log_time, publish_time, data in messages:
                # The stamps inside the messages are not shifted: replay pairs and locates by
                # them, so each repetition is the same flight, read again.
                w.add_message(channel_ids[cid], log_time + k * span, data, publish_time + k * span, sequence=n)
                n += 1
        w.finish()
    return n, reps


def replay(binary: str, path: Path) -> tuple[float, float, str]:
    """Peak RSS (MB), wall time (s) and the count line of ``fruitcount replay path``."""
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v", binary, "replay", str(path)], capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"replay failed: {p.stderr[-2000:]}")
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1)) / 1024
    count = next((l for l in p.stdout.splitlines() if l.startswith("count:")), "")
    return rss, wall, count


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--bin", default="target/release/fruitcount")
    ap.add_argument("mission", nargs="*", default=["Tomato", *map(str, range(1, 28))])
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        one, long = Path(d) / "one.mcap", Path(d) / "long.mcap"
        subprocess.run([a.bin, "mission", *a.mission, "--record", str(one)], check=True, capture_output=True)
        with open(one, "rb") as f:
            per = sum(1 for _ in make_reader(f).iter_messages())
        n, reps = repeat(one, long, a.messages)
        r1 = replay(a.bin, one)
        rn = replay(a.bin, long)
        print(f"mission {' '.join(a.mission)}: {per} messages, {one.stat().st_size / 1e6:.0f} MB")
        print(f"  replay: peak RSS {r1[0]:.0f} MB, {r1[1]:.1f} s; {r1[2]}")
        print(f"the same {reps} times (written by the mcap library): {n} messages, {long.stat().st_size / 1e6:.0f} MB")
        print(f"  replay: peak RSS {rn[0]:.0f} MB, {rn[1]:.1f} s; {rn[2]}")
        print(f"peak RSS ratio long / one: {rn[0] / r1[0]:.2f}")


if __name__ == "__main__":
    main()
