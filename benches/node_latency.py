"""Latency and load of `fruitcount node` on a 30 Hz VGA RGB-D stream published by Cyclone DDS,
or over Zenoh as rmw_zenoh speaks it (`--zenoh`).

    python benches/node_latency.py [--frames 300] [--rate 30] [--bin target/release/fruitcount] [--zenoh]

A Cyclone DDS participant (py/tests/ros2_types.py) publishes the Gazebo tomato frame (rgb8 and
32FC1, 2.1 MB a pair) with odometry at the rate given; the node counts every pair. With
`--zenoh`, an eclipse-zenoh router session (py/tests/test_ros2_zenoh.py) publishes the same
CDR samples on rmw_zenoh's keys instead, and the node runs with RMW_IMPLEMENTATION=rmw_zenoh_cpp.
Prints the node's own latency (last image taken → detections published), the round trip seen
by the publishing side (pair written → detections received), and the node's CPU use (from /proc).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "py" / "tests"))
import conftest  # noqa: E402
import ros2_types as R  # noqa: E402
import test_ros2 as T  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--frames", type=int, default=300)
p.add_argument("--rate", type=float, default=30.0)
p.add_argument("--bin", default=str(REPO / "target" / "release" / "fruitcount"))
p.add_argument("--zenoh", action="store_true", help="over Zenoh (rmw_zenoh) instead of DDS")
a = p.parse_args()

frames = conftest.gazebo.__wrapped__()
rgb, depth = frames["tomato"]
duration = str(a.frames / a.rate + 15)
if a.zenoh:
    import test_ros2_zenoh as Z  # noqa: E402

    system = Z.ZenohRos2(150)
    put_mission, _keep = system.publisher("/red/plants_beds", "std_msgs/msg/String", latched=True)
    put_mission(R.String(data="Tomato 2"))
    wo, _k1 = system.publisher("/red/odometry", "nav_msgs/msg/Odometry")
    wc, _k2 = system.publisher("/red/camera/color/image_raw", "sensor_msgs/msg/Image")
    wd, _k3 = system.publisher("/red/camera/depth/image_raw", "sensor_msgs/msg/Image")
    take, _k4 = system.subscriber("/fruit_detections", "vision_msgs/msg/Detection2DArray", R.Detection2DArray)
    class Writer:
        def __init__(self, put):
            self.write = put

    class Reader:
        def take(self, n):
            seen = take()
            out = [m for m, _ in seen[:n]]
            del seen[:n]
            return out

    odom, cw, dw, det = Writer(wo), Writer(wc), Writer(wd), Reader()
    node = subprocess.Popen([a.bin, "node", "--duration", duration, "--json"], env=system.env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    T._wait(lambda: _k1.matching_status and _k2.matching_status and _k3.matching_status, 30, "discovery")
else:
    system = T.Ros2System(150)
    mission = system.writer("/red/plants_beds", R.String, T.LATCHED)
    mission.write(R.String(data="Tomato 2"))
    odom = system.writer("/red/odometry", R.Odometry)
    cw = system.writer("/red/camera/color/image_raw", R.Image)
    dw = system.writer("/red/camera/depth/image_raw", R.Image)
    det = system.reader("/fruit_detections", R.Detection2DArray, T.RELIABLE)
    T.BIN = Path(a.bin)
    node = system.node("--duration", duration, "--json")
    T._wait(lambda: len(cw.get_matched_subscriptions()) and len(dw.get_matched_subscriptions())
            and len(det.get_matched_publications()), 30, "discovery")
pose = ((0.8, 6.0, 4.55), (0.0, 0.0, 0.0))
ticks = lambda: sum(int(x) for x in open(f"/proc/{node.pid}/stat").read().split()[13:15])
hz = os.sysconf("SC_CLK_TCK")
sent, round_trip = {}, []
c0, t0 = ticks(), time.perf_counter()
for k in range(a.frames):
    t = 1.0 + k / a.rate
    odom.write(T._odometry(t, pose))
    colour, d = T._images(t, rgb, depth)
    cw.write(colour)
    dw.write(d)
    sent[(colour.header.stamp.sec, colour.header.stamp.nanosec)] = time.perf_counter()
    for x in det.take(16):
        key = (x.header.stamp.sec, x.header.stamp.nanosec)
        if key in sent:
            round_trip.append((time.perf_counter() - sent[key]) * 1e3)
    time.sleep(max(0.0, t0 + (k + 1) / a.rate - time.perf_counter()))
wall = time.perf_counter() - t0
cpu = (ticks() - c0) / hz
node.terminate()
out, err = node.communicate(timeout=30)
print(f"{a.frames} pairs at {a.rate:g} Hz: {len(round_trip)} detections seen back; "
      f"round trip median {statistics.median(round_trip):.2f} ms, p95 "
      f"{sorted(round_trip)[int(0.95 * (len(round_trip) - 1))]:.2f} ms; node CPU {100 * cpu / wall:.0f} % of one core")
if out.strip():
    print(out.strip())
