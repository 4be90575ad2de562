"""Live ROS 2 against an independent implementation: Eclipse Cyclone DDS (its Python binding,
which carries its own C library) plays a ROS 2 system — a camera, odometry and the mission —
and `fruitcount node` counts what it publishes. The Cyclone side uses the ROS 2 DDS names and
types of `ros2_types.py`, written from the `.msg` files, not from fruitcount's Rust types.
Discovery stays on loopback; every test bounds its time and stops its processes."""

import contextlib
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
import mcap.reader as mcap_reader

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
SENSOR = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5))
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


@contextlib.contextmanager
def _in_environment(variables):
    """`variables` set in this process's environment (for the in-process Node, Sim and Stack),
    restored afterwards."""
    old = {k: os.environ.get(k) for k in variables}
    os.environ.update(variables)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _localhost_only():
    """ROS 2's loopback switches in this process's environment, restored afterwards."""
    return _in_environment(
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_LOCALHOST_ONLY": "1"}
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
def test_node_counts_the_gazebo_frames_a_cyclone_system_publishes(gazebo, plant, west, truth, tmp_path):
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
    bag = tmp_path / "node.mcap"
    node = system.node("--exit-after-count", "--duration", "60", "--json", "--record", str(bag))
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
        assert summary["recording"]["frames"] == 2 and bag.exists(), summary
        assert summary["unpaired"] == [0, 0] and summary["dropped"] == 0, summary
        assert f"recorded {bag}" in err, err
        assert f"mission: {plant} 2" in err and "bed 2 west seen" in err and "bed 2 east seen" in err, err
        print(f"{plant}: round trip Cyclone → node → Cyclone {statistics.median(latencies):.1f} ms; "
              f"in the node {summary['latency_median_ms']:.2f} ms")
    finally:
        if node.poll() is None:
            node.kill()
            node.communicate()


def test_python_node_counts_the_gazebo_frames(gazebo, tmp_path):
    """``fruitcount.Node``: the same node on a thread of the Python process. It joins the
    domain, counts the two Gazebo frames of bed 2 a Cyclone system publishes, and ``wait``
    returns the /fruit_count the Cyclone side reads; ``stop`` gives the summary. Its
    recording, read by the mcap library, holds what it took and published, and replays to the
    same count."""
    domain = _domain(7)
    system = Ros2System(domain)
    odom = system.writer("/red/odometry", R.Odometry)
    colour_w = system.writer("/red/camera/color/image_raw", R.Image)
    depth_w = system.writer("/red/camera/depth/image_raw", R.Image)
    count_r = system.reader("/fruit_count", R.Int32, LATCHED)
    with _localhost_only():
        bag = tmp_path / "node.mcap"
        with fruitcount.Node(domain_id=domain, mission="Tomato 2", record=bag) as node:
            assert node.running and node.count is None and not node.published
            _wait(lambda: len(colour_w.get_matched_subscriptions()) and len(depth_w.get_matched_subscriptions())
                  and len(odom.get_matched_subscriptions()), 30, "discovery of the Python node")
            assert node.wait(timeout=0.05) is None  # nothing yet
            for k, (side, name) in enumerate([("west", "tomato"), ("east", "eggplant")]):
                t = 1.0 + k
                pose = fruitcount.render_bed(2, side).pose
                for j in range(-5, 6):
                    odom.write(_odometry(t + j * 0.02, pose))
                colour, depth = _images(t, *gazebo[name])
                colour_w.write(colour)
                depth_w.write(depth)
                _wait(lambda: node.frames > k, 20, f"frame {k} counted")
            assert node.wait(timeout=20) == 3 and node.published and node.count == 3
            assert _wait(lambda: count_r.take(1), 20, "/fruit_count")[0].data == 3
            assert any("bed 2 east seen" in line for line in node.log), node.log
            assert "published" in repr(node)
            summary = node.stop()
        assert summary["count"] == 3 and summary["frames"] == 2 and summary["stopped"] == "asked to stop"
        assert not node.running and node.stop() == summary
        assert summary["recording"]["frames"] == 2 and bag.exists()
        assert summary["unpaired"] == [0, 0] and summary["dropped"] == 0, summary
        assert not (tmp_path / "node.mcap.part").exists()
        with open(bag, "rb") as f:
            bag_summary = mcap_reader.make_reader(f).get_summary()
        topics = {c.topic: bag_summary.schemas[c.schema_id].name
                  for c in bag_summary.channels.values()}
        for topic, kind in [("/red/camera/color/image_raw", "sensor_msgs/msg/Image"),
                            ("/red/camera/depth/image_raw", "sensor_msgs/msg/Image"),
                            ("/red/odometry", "nav_msgs/msg/Odometry"),
                            ("/fruit_detections", "vision_msgs/msg/Detection2DArray"),
                            ("/fruit_count", "std_msgs/msg/Int32")]:
            assert topics.get(topic) == kind, (topic, topics)
        replayed = fruitcount.replay(bag, fruit="tomato")
        assert replayed["count"] == 3 and replayed["recorded_count"] == 3, replayed
    with pytest.raises(ValueError, match="from:=to"):
        fruitcount.Node(remap=["/red/odometry=/odom"])
    with pytest.raises(ValueError, match="domain id"):
        fruitcount.Node(domain_id=300)
    with pytest.raises(ValueError, match="Banana"):
        fruitcount.Node(mission="Banana 2")


def test_python_sim_and_stack_fly_the_whole_system_a_cyclone_reader_scores():
    """``fruitcount.Sim`` serves eval_4's world with ``Tomato 2 3 8`` and ``fruitcount.Stack``
    flies it, both on threads of the Python process; a Cyclone reader, an independent decoder,
    reads the mission and the referee's report off the wire: the exact count, home, no
    collision, the same report as the world's and the stack's summaries."""
    domain = _domain(8)
    system = Ros2System(domain)
    mission_r = system.reader("/red/plants_beds", R.String, LATCHED)
    score_r = system.reader("/referee/score", R.String, LATCHED)
    with _localhost_only():
        with fruitcount.Sim("Tomato 2 3 8", scenario="eval_4", rate=10, camera_hz=5,
                            domain_id=domain) as sim:
            assert sim.running and "running" in repr(sim)
            assert _wait(lambda: mission_r.take(1), 30, "the mission")[0].data == "Tomato 2 3 8"
            with fruitcount.Stack(domain_id=domain) as stack:
                assert stack.wait(timeout=0.01) is None  # not home yet
                flown = stack.wait(timeout=120)
            served = sim.wait(timeout=30)
        assert flown is not None and served is not None, (stack.log[-5:], sim.log[-5:])
        wire = json.loads(_wait(lambda: score_r.take(1), 10, "/referee/score")[0].data)
    assert flown["mission"] == "Tomato 2 3 8" and flown["legs"] == 7 and flown["stopped"] == "home", flown
    assert flown["node"]["published"] and flown["node"]["count"] == 11, flown["node"]
    assert served["stopped"] == "the run ended" and served["commands"] == 7, served
    assert wire["counted"] == wire["truth"] == 11 and wire["returned"] and wire["collisions"] == 0, wire
    assert wire == flown["score"] == served["score"], (wire, flown["score"], served["score"])
    assert not sim.running and not stack.running and sim.stop() == served
    assert any("challenge started" in line for line in sim.log), sim.log[:5]
    assert any("[fruitcount_node]" in line for line in stack.log), stack.log[:5]
    with pytest.raises(ValueError, match="rate"):
        fruitcount.Sim(scenario="eval_4", rate=0.0)
    with pytest.raises(ValueError, match="unknown fault kind"):
        fruitcount.Sim(scenario="eval_4", faults={"frame_drip": 0.5})
    with pytest.raises(ValueError, match="the stack has no topic"):
        fruitcount.Stack(remap=["/cam:=/x"])
    with pytest.raises(ValueError, match="Banana"):
        fruitcount.Stack(mission="Banana 2")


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
    # A recording into a folder that does not exist is refused before the node joins.
    r = subprocess.run([str(BIN), "node", "--record", "/nonexistent/dir/n.mcap"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode != 0 and "/nonexistent/dir/n.mcap" in r.stderr, r.stderr
    assert "joined" not in r.stderr and "node in" not in r.stderr, r.stderr


def _pose(x, y, z, yaw=0.0):
    m = R.PoseStamped(header=R.Header(frame_id="world"))
    m.pose.position = R.Point(x=x, y=y, z=z)
    m.pose.orientation = R.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return m


def _latest(reader, n=100):
    got = reader.take(n)
    return got[-1] if got else None


def test_a_cyclone_stack_flies_in_the_served_world_and_is_scored():
    """`fruitcount sim --ros2`: a Cyclone participant, as a team's stack, reads the mission,
    the camera (image and camera_info), odometry, tf and /clock; it sends a PoseStamped and a
    MultiDOFJointTrajectory to the tracker and sees the UAV arrive; it reports a count on
    /fruit_count and flies home, and the referee's score comes back on /referee/score."""
    system = Ros2System(_domain(4))
    mission_r = system.reader("/red/plants_beds", R.String, LATCHED)
    started_r = system.reader("/red/challenge_started", R.Bool, LATCHED)
    score_r = system.reader("/referee/score", R.String, LATCHED)
    odom_r = system.reader("/red/odometry", R.Odometry, SENSOR)
    clock_r = system.reader("/clock", R.Clock, SENSOR)
    info_r = system.reader("/red/camera/color/camera_info", R.CameraInfo, SENSOR)
    colour_r = system.reader("/red/camera/color/image_raw", R.Image, SENSOR)
    depth_r = system.reader("/red/camera/depth/image_raw", R.Image, SENSOR)
    status_r = system.reader("/red/tracker/status", R.String)
    tf_r = system.reader("/tf", R.TFMessage)
    sim = subprocess.Popen(
        [str(BIN), "sim", "--ros2", "--scenario", "eval_4", "--rate", "2", "--camera-hz", "4",
         "--duration", "120", "--json"],
        env=system.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        mission = _wait(lambda: mission_r.take(1), 30, "the mission on /red/plants_beds")
        assert mission[0].data == "Tomato 2 6 14 16 18 20 24 26"  # eval_4's own
        # Before a stack publishes on the tracker, sim time stays at 0 and the UAV hovers.
        first = _wait(lambda: _latest(odom_r), 30, "odometry before the start")
        assert first.header.stamp.sec == 0 and abs(first.pose.pose.position.z - 2.0) < 0.05
        pose_w = system.writer("/red/tracker/input_pose", R.PoseStamped)
        trajectory_w = system.writer("/red/tracker/input_trajectory", R.MultiDOFJointTrajectory)
        count_w = system.writer("/fruit_count", R.Int32)
        _wait(lambda: any(s.data for s in started_r.take(5)), 30, "/red/challenge_started true")
        _wait(lambda: len(pose_w.get_matched_subscriptions()) and len(count_w.get_matched_subscriptions()),
              30, "the tracker's subscriptions")
        pose_w.write(_pose(4.0, 1.5, 2.5, 0.5))

        def near(x, y, z):
            o = _latest(odom_r)
            p = o and o.pose.pose.position
            return o if p and math.dist((p.x, p.y, p.z), (x, y, z)) < 0.1 else None

        arrived = _wait(lambda: near(4.0, 1.5, 2.5), 60, "the UAV at (4.0, 1.5, 2.5)")
        q = arrived.pose.pose.orientation
        assert abs(2 * math.atan2(q.z, q.w) - 0.5) < 0.05
        assert arrived.header.frame_id == "world" and arrived.child_frame_id == "red/base_link"
        # The camera: a VGA rgb8 frame and a 32FC1 depth frame of one stamp, with its intrinsics.
        colour = _wait(lambda: _latest(colour_r), 30, "a colour frame")
        depth = _wait(lambda: _latest(depth_r), 30, "a depth frame")
        assert (colour.encoding, colour.width, colour.height, colour.step) == ("rgb8", 640, 480, 1920)
        assert (depth.encoding, depth.step, len(depth.data)) == ("32FC1", 2560, 640 * 480 * 4)
        # Metres along the axis within the sensor's (0.3, 10) m, NaN outside it; how much of
        # the frame has a return depends on where the UAV looks when it is taken.
        d = np.frombuffer(bytes(depth.data), dtype="<f4")
        seen = d[np.isfinite(d)]
        assert seen.size > 10_000 and seen.min() > 0.3 and seen.max() < 10.0
        info = _wait(lambda: _latest(info_r), 30, "camera_info")
        assert info.k[0] == pytest.approx(381.362, abs=0.01) and info.header.frame_id == "red/camera_optical"
        clock = _wait(lambda: _latest(clock_r), 30, "/clock")
        assert clock.clock.sec + clock.clock.nanosec * 1e-9 > 1.0
        tf = _wait(lambda: _latest(tf_r), 30, "/tf")
        assert tf.transforms[0].child_frame_id == "red/base_link"
        assert _wait(lambda: [s for s in status_r.take(50) if s.data == "ACCEPT"], 10, "ACCEPT")
        # Report, and fly home through a waypoint.
        count_w.write(R.Int32(data=42))
        home = R.MultiDOFJointTrajectory(header=R.Header(frame_id="world"))
        for x, y, z in [(3.0, 1.5, 2.2), (1.5, 1.5, 2.0)]:
            home.points.append(R.MultiDOFJointTrajectoryPoint(
                transforms=[R.Transform(translation=R.Vector3(x=x, y=y, z=z))]))
        trajectory_w.write(home)
        score = json.loads(_wait(lambda: score_r.take(1), 60, "/referee/score")[0].data)
        out, err = _finish(sim, 30)
        assert sim.returncode == 0, err
        # 42: the organisers' true value for eval_4 (scenario_organiser_true_values.csv).
        assert score["counted"] == 42 and score["truth"] == 42, score
        assert score["returned"] and score["void"] is None and score["collisions"] == 0, score
        assert score["points"]["fruit"] == 50.0 and 4.0 < score["distance_m"] < 8.0, score
        summary = json.loads(out)
        assert summary["stopped"] == "the run ended" and summary["commands"] == 2 and summary["frames"] > 0
        assert "tracker: to (4.00, 1.50, 2.50)" in err and "count 42 reported" in err, err
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.communicate()


def test_the_served_world_injects_faults_a_cyclone_system_sees():
    """`fruitcount sim --ros2 --fault ...`: a Cyclone participant, the tracker input's publisher,
    reads the camera and the odometry of a world with faults. Frames are missing, some arrive
    black or without depth, and the odometry freezes (the same message, stamp included) when
    and for as long as the world's summary says it drew."""
    system = Ros2System(_domain(6))
    colour_r = system.reader("/red/camera/color/image_raw", R.Image, SENSOR)
    depth_r = system.reader("/red/camera/depth/image_raw", R.Image, SENSOR)
    odom_r = system.reader("/red/odometry", R.Odometry,
                           Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(200)))
    sim = subprocess.Popen(
        [str(BIN), "sim", "--ros2", "Tomato", "2", "--scenario", "eval_4", "--rate", "4",
         "--camera-hz", "4", "--duration", "12", "--json", "--fault", "frame_drop=0.3",
         "--fault", "depth_missing=0.3", "--fault", "frame_black=0.1",
         "--fault", "odometry_freeze=1", "--fault", "odometry_freeze.duration_s=1.5"],
        env=system.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    colours, depths, stamps = [], 0, []
    try:
        pose_w = system.writer("/red/tracker/input_pose", R.PoseStamped)  # a stack: it starts
        start = time.monotonic()
        while sim.poll() is None and time.monotonic() - start < 30:
            # (InvalidSample: the writer's end, not a message.)
            for c in colour_r.take(10):
                if isinstance(c, R.Image):
                    colours.append(np.frombuffer(bytes(c.data), dtype=np.uint8).any())
            depths += sum(isinstance(d, R.Image) for d in depth_r.take(10))
            stamps += [o.header.stamp.sec + o.header.stamp.nanosec * 1e-9
                       for o in odom_r.take(200) if isinstance(o, R.Odometry)]
            time.sleep(0.01)
        out, err = _finish(sim, 30)
        assert sim.returncode == 0, err
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.communicate()
    summary = json.loads(out)
    faults = summary["faults"]
    frames = faults["frames"]
    assert frames.get("frame_drop", 0) > 0 and frames.get("depth_missing", 0) > 0, (summary, err[-2000:])
    assert frames.get("frame_black", 0) > 0, faults
    (freeze,) = [e for e in faults["injected"] if e["kind"] == "odometry_freeze"]
    assert freeze["duration_s"] == 1.5 and summary["sim_time_s"] > freeze["t_s"] + 2.0, (freeze, summary)
    assert "fault: odometry_freeze at" in err, err
    # The camera: dropped frames never arrive, frames without depth come without it, black
    # ones come black (best effort on loopback may lose a few more of each).
    assert 0 < len(colours) <= summary["frames"], (len(colours), summary["frames"])
    assert depths <= summary["frames"] - frames["depth_missing"] and depths < len(colours), depths
    assert not all(colours), "no black frame arrived"
    # The odometry: one stamp repeated through the freeze, rising before and after it.
    repeats = {t: stamps.count(t) for t in set(stamps)}
    frozen = max(repeats, key=repeats.get)
    assert repeats[frozen] >= 20 and abs(frozen - freeze["t_s"]) < 0.05, (frozen, repeats[frozen], freeze)
    rest = [t for t in stamps if t != frozen]
    assert all(b > a for a, b in zip(rest, rest[1:])), "the odometry's stamps go back"
    assert any(t > freeze["t_s"] + freeze["duration_s"] for t in rest)
    print(f"served {summary['frames']} frames in {summary['sim_time_s']:.1f} s of sim time, "
          f"faults {frames}; Cyclone got {len(colours)} colour ({colours.count(False)} black), "
          f"{depths} depth; odometry frozen at {frozen:.3f} s for {repeats[frozen]} messages")


def test_sim_arguments_are_checked_before_it_joins():
    for args, message in [
        (["--scenario", "eval_4"], "give --ros2"),
        (["--ros2", "--scenario", "eval_4", "--rate", "0"], "the rate must be a finite number > 0"),
        (["--ros2", "--scenario", "eval_4", "--camera-hz", "-1"], "the camera rate must be"),
        (["--ros2", "--scenario", "eval_4", "-r", "/red/cam:=/x"], "the world has no topic `/red/cam`"),
        (["--ros2", "--scenario", "eval_4", "--fault", "frame_drip=0.5"], "unknown fault kind `frame_drip`"),
        (["--ros2", "Banana", "2"], "Banana"),
        (["--ros2"], "no mission"),
    ]:
        r = subprocess.run([str(BIN), "sim", *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
    for args, message in [
        (["--ros2", "--scenario", "eval_4"], "--scenario is the world's, not the stack's"),
        (["--ros2", "--trace", "x.csv"], "--trace is the world's"),
        (["--ros2", "Banana", "2"], "Banana"),
        (["--domain-id", "3", "Tomato", "2"], "--ros2"),
        (["-r", "/red/odometry:=/odom", "Tomato", "2"], "--ros2"),
        (["--ros2", "-r", "/red/odometry=/odom"], "expected from:=to"),
        (["--ros2", "-r", "/cam:=/x"], "the stack has no topic `/cam`"),
    ]:
        r = subprocess.run([str(BIN), "mission", *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
    # The stack's recording into a folder that does not exist is refused before it joins.
    r = subprocess.run([str(BIN), "mission", "--ros2", "--record", "/nonexistent/dir/s.mcap"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode != 0 and "/nonexistent/dir/s.mcap" in r.stderr, r.stderr
    assert "node in" not in r.stderr, r.stderr


def test_ctrl_c_stops_the_node_and_the_sim_with_their_summaries():
    import signal

    system = Ros2System(_domain(6))
    for cmd in (["node", "--json"], ["sim", "--ros2", "--scenario", "eval_4", "--json"]):
        p = subprocess.Popen([str(BIN), *cmd], env=system.env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        try:
            time.sleep(1.0)
            p.send_signal(signal.SIGINT)
            out, err = _finish(p, 20)
            assert p.returncode == 0 and json.loads(out)["stopped"] == "asked to stop", (cmd, out, err)
        finally:
            if p.poll() is None:
                p.kill()
                p.communicate()


def test_the_strategy_as_a_ros2_stack_counts_and_scores_as_in_process(tmp_path):
    """`fruitcount mission --ros2` (the project's strategy as a stack, its counter on sim
    time) flies `Tomato 2 3 8` in `fruitcount sim --ros2` at 10x real time: the same exact
    count as the in-process mission, the same path, a few seconds more (the organisers'
    tracker stops at every viewpoint), and so a score within a few points. The sim's
    recording of the run, read by the mcap library, replays to the same count."""
    domain = _domain(5)
    env = R.loopback_env(domain)
    bag = tmp_path / "run.mcap"
    sim = subprocess.Popen(
        [str(BIN), "sim", "--ros2", "Tomato", "2", "3", "8", "--scenario", "eval_4", "--rate", "10",
         "--camera-hz", "5", "--duration", "120", "--record", str(bag), "--json"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stack_bag = tmp_path / "stack.mcap"
    stack = subprocess.Popen([str(BIN), "mission", "--ros2", "--json", "--record", str(stack_bag)],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = _finish(stack, 120)
        assert stack.returncode == 0, err
        sim_out, sim_err = _finish(sim, 30)
        assert sim.returncode == 0, sim_err
    finally:
        for p in (stack, sim):
            if p.poll() is None:
                p.kill()
                p.communicate()
    here = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4")
    summary = json.loads(out)
    score = summary["score"]
    assert summary["mission"] == "Tomato 2 3 8" and summary["legs"] == 7 and not summary["triggered"], summary
    assert summary["node"]["published"] and summary["node"]["count"] == here.count == here.truth == 11
    assert score["counted"] == score["truth"] == 11 and score["returned"] and score["collisions"] == 0, score
    assert abs(score["distance_m"] - here.distance_m) < 0.5, (score, here.distance_m)
    assert 0.0 < score["time_s"] - here.time_s < 10.0, (score, here.time_s)
    assert abs(score["points"]["total"] - here.points["total"]) < 5.0, (score, here.points)
    served = json.loads(sim_out)
    assert served["stopped"] == "the run ended" and served["commands"] == 7, served
    assert "every mission bed face seen" in err and "bed 2 west: on the view" in err, err
    # The recording: the same bag format as a mission's, every topic of the run.
    assert served["recording"]["frames"] == served["frames"] > 0 and bag.exists()
    with open(bag, "rb") as f:
        summary_ = mcap_reader.make_reader(f).get_summary()
    topics = {c.topic: summary_.schemas[c.schema_id].name for c in summary_.channels.values()}
    for topic, kind in [("/red/camera/color/image_raw", "sensor_msgs/msg/Image"),
                        ("/red/odometry", "nav_msgs/msg/Odometry"),
                        ("/red/ground_truth/odometry", "nav_msgs/msg/Odometry"),
                        ("/red/tracker/input_trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory"),
                        ("/fruit_count", "std_msgs/msg/Int32"), ("/clock", "rosgraph_msgs/msg/Clock"),
                        ("/referee/score", "std_msgs/msg/String")]:
        assert topics.get(topic) == kind, (topic, topics)
    replayed = fruitcount.replay(bag)
    assert replayed["count"] == 11 and replayed["recorded_count"] == 11, replayed["per_bed"]
    # The stack's recording: what it and its counter took and sent, on sim time, in the same
    # format; it replays to the count the counter published.
    # Every colour image it took is in the recording, and is counted, or was left without its
    # depth image (best effort on loopback may lose one; the sim sends both of every frame) or
    # dropped.
    node = summary["node"]
    recorded = node["recording"]
    assert node["frames"] > 0 and stack_bag.exists(), recorded
    assert recorded["frames"] == node["frames"] + node["unpaired"][0] + node["dropped"], (recorded, node)
    assert node["dropped"] == 0 and node["unpaired"][0] <= node["frames"] // 20, node
    assert not stack_bag.with_name("stack.mcap.part").exists()
    with open(stack_bag, "rb") as f:
        reader = mcap_reader.make_reader(f)
        s_summary = reader.get_summary()
        legs_sent = sum(1 for _ in reader.iter_messages(topics=["/red/tracker/input_trajectory"]))
    s_topics = {c.topic: s_summary.schemas[c.schema_id].name for c in s_summary.channels.values()}
    for topic, kind in [("/red/camera/color/image_raw", "sensor_msgs/msg/Image"),
                        ("/red/camera/depth/image_raw", "sensor_msgs/msg/Image"),
                        ("/red/odometry", "nav_msgs/msg/Odometry"),
                        ("/red/plants_beds", "std_msgs/msg/String"),
                        ("/red/tracker/input_trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory"),
                        ("/red/tracker/status", "std_msgs/msg/String"),
                        ("/red/challenge_started", "std_msgs/msg/Bool"),
                        ("/fruit_detections", "vision_msgs/msg/Detection2DArray"),
                        ("/fruit_count", "std_msgs/msg/Int32"),
                        ("/referee/score", "std_msgs/msg/String")]:
        assert s_topics.get(topic) == kind, (topic, s_topics)
    assert legs_sent == summary["legs"] == 7
    replayed = fruitcount.replay(stack_bag)
    assert replayed["count"] == 11 and replayed["recorded_count"] == 11, replayed["per_bed"]
    print(f"over ROS 2: {score['time_s']:.1f} s, {score['points']['total']:.2f} points in "
          f"{served['wall_s']:.1f} s of wall time; in process: {here.time_s:.1f} s, "
          f"{here.points['total']:.2f} points")
