"""Live ROS 2 against an independent implementation: Eclipse Cyclone DDS (its Python binding,
which carries its own C library) plays a ROS 2 system — a camera, odometry and the mission —
and `fruitcount node` counts what it publishes. The Cyclone side uses the ROS 2 DDS names and
types of `ros2_types.py`, written from the `.msg` files, not from fruitcount's Rust types.
Discovery stays on loopback; every test bounds its time and stops its processes."""

import json
import math
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import fruitcount

os.environ.setdefault("CYCLONEDDS_URI", "")
import ros2_types as R  # noqa: E402
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("FRUITCOUNT_BIN", REPO / "target" / "debug" / "fruitcount"))

RELIABLE = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
)
LATCHED = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
)


def _domain(offset):
    """A domain of this test run's own (two runs on one machine do not meet)."""
    return 20 + (os.getpid() * 7 + offset) % 200


class Ros2System:
    """A Cyclone DDS participant in a domain on loopback."""

    def __init__(self, domain_id):
        env = R.loopback_env(domain_id)
        os.environ["CYCLONEDDS_URI"] = env["CYCLONEDDS_URI"]
        self.env = env
        self.dp = DomainParticipant(domain_id)

    def writer(self, topic, kind, qos=RELIABLE):
        return DataWriter(self.dp, Topic(self.dp, "rt" + topic, kind), qos=qos)

    def reader(self, topic, kind, qos=RELIABLE):
        return DataReader(self.dp, Topic(self.dp, "rt" + topic, kind), qos=qos)

    def node(self, *args):
        """`fruitcount node` in this domain."""
        return subprocess.Popen(
            [str(BIN), "node", *args],
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )


def _wait(cond, limit_s, what):
    start = time.monotonic()
    while time.monotonic() - start < limit_s:
        value = cond()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"no {what} within {limit_s} s")


def _stamp(t):
    return R.Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


def _odometry(t, pose):
    (x, y, z), (_, _, yaw) = pose
    o = R.Odometry(header=R.Header(stamp=_stamp(t), frame_id="world"), child_frame_id="red/base_link")
    o.pose.pose.position = R.Point(x=x, y=y, z=z)
    o.pose.pose.orientation = R.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return o


def _images(t, rgb, depth):
    h, w, _ = rgb.shape
    header = R.Header(stamp=_stamp(t), frame_id="red/camera_optical")
    colour = R.Image(header=header, height=h, width=w, encoding="rgb8", step=w * 3,
                     data=np.ascontiguousarray(rgb).tobytes())
    d = np.ascontiguousarray(depth, dtype="<f4")
    depth_msg = R.Image(header=header, height=h, width=w, encoding="32FC1", step=w * 4,
                        data=d.tobytes())
    return colour, depth_msg


def _finish(proc, limit_s=20):
    try:
        out, err = proc.communicate(timeout=limit_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"the node did not stop within {limit_s} s:\n{err}")
    return out, err


@pytest.mark.parametrize("plant, west, truth", [("Tomato", "tomato", 3), ("Eggplant", "eggplant", 8)])
def test_node_counts_the_gazebo_frames_a_cyclone_system_publishes(gazebo, plant, west, truth):
    """The two Gazebo frames, one from each side of bed 2 with the odometry of those
    viewpoints, and the mission `<plant> 2`: the node reports the frame's truth on
    /fruit_count (latched), and detections for each frame."""
    system = Ros2System(_domain(1 if plant == "Tomato" else 2))
    mission = system.writer("/red/plants_beds", R.String, LATCHED)
    mission.write(R.String(data=f"{plant} 2"))
    odom = system.writer("/red/odometry", R.Odometry)
    colour_w = system.writer("/red/camera/color/image_raw", R.Image)
    depth_w = system.writer("/red/camera/depth/image_raw", R.Image)
    count_r = system.reader("/fruit_count", R.Int32, LATCHED)
    detections_r = system.reader("/fruit_detections", R.Detection2DArray)
    node = system.node("--exit-after-count", "--duration", "60", "--json")
    try:
        _wait(lambda: len(colour_w.get_matched_subscriptions()) and len(depth_w.get_matched_subscriptions())
              and len(odom.get_matched_subscriptions()) and len(detections_r.get_matched_publications()),
              30, "discovery of the node")
        east = "eggplant" if west == "tomato" else "tomato"
        poses = {"west": fruitcount.render_bed(2, "west").pose, "east": fruitcount.render_bed(2, "east").pose}
        sent_at, latencies, got = [], [], []
        for k, (side, name) in enumerate([("west", west), ("east", east)]):
            t = 1.0 + k
            for j in range(-5, 6):  # 50 Hz odometry around the frame
                odom.write(_odometry(t + j * 0.02, poses[side]))
            colour, depth = _images(t, *gazebo[name])
            colour_w.write(colour)
            depth_w.write(depth)
            sent_at.append(time.perf_counter())
            arrived = _wait(lambda: detections_r.take(10), 20, f"detections of frame {k}")
            latencies.append((time.perf_counter() - sent_at[-1]) * 1e3)
            got.extend(arrived)
        # One Detection2DArray per frame, stamped as its image, boxes labelled by species.
        assert [d.header.stamp.sec for d in got] == [1, 2]
        species = plant.lower()
        assert sum(1 for d in got[0].detections if d.results[0].hypothesis.class_id == species) == truth
        counts = _wait(lambda: count_r.take(1), 20, "/fruit_count")
        assert counts[0].data == truth
        out, err = _finish(node)
        assert node.returncode == 0, err
        summary = json.loads(out)
        assert summary["published"] and summary["count"] == truth and summary["frames"] == 2, summary
        assert f"mission: {plant} 2" in err and "bed 2 west seen" in err and "bed 2 east seen" in err, err
        print(f"{plant}: round trip Cyclone → node → Cyclone {statistics.median(latencies):.1f} ms; "
              f"in the node {summary['latency_median_ms']:.2f} ms")
    finally:
        if node.poll() is None:
            node.kill()
            node.communicate()


def test_node_drops_bad_input_and_waits_for_a_valid_mission(gazebo):
    """A mission that does not parse is an error and the node waits; an image whose data is
    short for its step is dropped with a warning naming the topic; odometry never comes, so
    no count is published, and the node says what it waits for."""
    system = Ros2System(_domain(3))
    mission = system.writer("/red/plants_beds", R.String, LATCHED)
    mission.write(R.String(data="Banana 2"))
    colour_w = system.writer("/red/camera/color/image_raw", R.Image)
    depth_w = system.writer("/red/camera/depth/image_raw", R.Image)
    count_r = system.reader("/fruit_count", R.Int32, LATCHED)
    node = system.node("--duration", "6", "--json")
    try:
        _wait(lambda: len(colour_w.get_matched_subscriptions()) and len(depth_w.get_matched_subscriptions()),
              30, "discovery of the node")
        rgb, depth = gazebo["tomato"]
        colour, depth_msg = _images(1.0, rgb, depth)
        colour.data = colour.data[:1000]  # short for its step
        colour_w.write(colour)
        depth_w.write(depth_msg)
        time.sleep(0.5)
        colour, depth_msg = _images(2.0, rgb, depth)
        colour_w.write(colour)
        depth_w.write(depth_msg)
        out, err = _finish(node)
        assert node.returncode == 0, err
        summary = json.loads(out)
        assert not summary["published"] and summary["mission"] is None, summary
        assert "`Banana 2` is not a mission" in err and "waiting for a valid one" in err, err
        assert "[WARN]" in err and "/red/camera/color/image_raw" in err, err
        assert "waiting for a mission on /red/plants_beds" in err and "odometry on /red/odometry" in err, err
        assert count_r.take(1) == []
    finally:
        if node.poll() is None:
            node.kill()
            node.communicate()


def test_node_arguments_are_checked_before_it_joins():
    for args, message in [
        (["--remap", "/red/odometry=/odom"], "expected from:=to"),
        (["--remap", "/nope:=/odom"], "the node has no topic `/nope`"),
        (["--domain-id", "300"], "a domain id is a whole number from 0 to 232"),
        (["--mission", "Banana 2"], "mission `Banana 2`"),
    ]:
        r = subprocess.run([str(BIN), "node", *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="OFF")
    r = subprocess.run([str(BIN), "node"], capture_output=True, text=True, timeout=30, env=env)
    assert r.returncode == 2 and "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF" in r.stderr, r.stderr
