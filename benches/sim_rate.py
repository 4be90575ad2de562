"""How fast `fruitcount sim --ros2` runs sim time, with and without a camera subscriber.

    python benches/sim_rate.py [--seconds 15] [--camera-hz 30] [--bin target/release/fruitcount]

For each case the sim is started at --rate 1000 (as fast as it can), a Cyclone DDS participant
(py/tests/ros2_types.py) publishes one far PoseStamped (so the UAV flies the whole time) and,
in the second case, subscribes to the colour and depth images. After --seconds of wall time the
sim is stopped with SIGINT (Ctrl-C) and its JSON summary gives the sim time, frames and the
real-time factor achieved.
"""

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "py" / "tests"))
import ros2_types as R  # noqa: E402
import test_ros2 as T  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--seconds", type=float, default=15.0)
p.add_argument("--camera-hz", type=float, default=30.0)
p.add_argument("--bin", default=str(REPO / "target" / "release" / "fruitcount"))
a = p.parse_args()

rows = []
for k, watched in enumerate([False, True]):
    system = T.Ros2System(160 + k)
    readers = []
    if watched:
        readers = [system.reader(t, R.Image, T.SENSOR)
                   for t in ("/red/camera/color/image_raw", "/red/camera/depth/image_raw")]
    sim = subprocess.Popen(
        [a.bin, "sim", "--ros2", "--scenario", "eval_4", "--rate", "1000",
         "--camera-hz", str(a.camera_hz), "--json"],
        env=system.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pose = system.writer("/red/tracker/input_pose", R.PoseStamped)
    T._wait(lambda: len(pose.get_matched_subscriptions()), 30, "the tracker")
    # Far down the first aisle and up: about 40 s of flight.
    pose.write(T._pose(1.5, 25.0, 3.0))
    end = time.monotonic() + a.seconds
    received = 0
    while time.monotonic() < end:
        for r in readers:
            received += len(r.take(64))
        time.sleep(0.005)
    sim.send_signal(signal.SIGINT)
    out, err = sim.communicate(timeout=30)
    s = json.loads(out)
    rows.append((watched, s, received))
    print(f"camera {'watched' if watched else 'unwatched'}: {s['sim_time_s']:.1f} s sim in "
          f"{s['wall_s']:.1f} s wall = {s['real_time_factor']:.2f}x real time; "
          f"{s['frames']} frames rendered and published, {received} images received; "
          f"stopped: {s['stopped']}")
