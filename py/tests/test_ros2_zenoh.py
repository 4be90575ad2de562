"""Live ROS 2 over Zenoh (`RMW_IMPLEMENTATION=rmw_zenoh_cpp`), proven against an independent
implementation: eclipse-zenoh, the Zenoh project's own Python binding, plays a ROS 2 system on
rmw_zenoh. It runs the Zenoh router (as `ros2 run rmw_zenoh_cpp rmw_zenohd` does) on a free
loopback port, and everything ROS 2 about it is written here from rmw_zenoh's design, not from
fruitcount: the key expressions `<domain>/<topic>/<DDS type>/<RIHS01 type hash>` with the hashes
computed by rosbags from ROS 2 Jazzy's definitions, the CDR payloads encoded and decoded by
Cyclone DDS's IDL types, rmw_zenoh's attachment, advanced publishers and subscribers for
transient-local topics, and the liveliness graph `@ros2_lv/...`."""

import json
import os
import socket
import subprocess
import time

import pytest
import zenoh
import zenoh.ext as zext
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import fruitcount
import ros2_types as R
from test_ros2 import _images, _in_environment, _odometry, _wait  # the Gazebo frames' messages, as for Cyclone

BIN = os.environ.get("FRUITCOUNT_BIN")

# vision_msgs (4.1, Jazzy), which rosbags' Jazzy store does not carry: its .msg files.
VISION_MSGS = {
    "vision_msgs/msg/Point2D": "float64 x\nfloat64 y\n",
    "vision_msgs/msg/Pose2D": "vision_msgs/Point2D position\nfloat64 theta\n",
    "vision_msgs/msg/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose":
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n",
    "vision_msgs/msg/Detection2D": "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
                                   "vision_msgs/BoundingBox2D bbox\nstring id\n",
    "vision_msgs/msg/Detection2DArray": "std_msgs/Header header\nvision_msgs/Detection2D[] detections\n",
}
TYPES = get_typestore(Stores.ROS2_JAZZY)
for _name, _text in VISION_MSGS.items():
    TYPES.register(get_types_from_msg(_text, _name))


def _dds_type(ros_type):
    package, _, short = ros_type.partition("/msg/")
    return f"{package}::msg::dds_::{short}_"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ZenohRos2:
    """A ROS 2 system on rmw_zenoh in one domain: a Zenoh router on loopback, and a session
    (the router's own) that publishes and subscribes as rmw_zenoh does."""

    def __init__(self, domain_id):
        self.domain = domain_id
        self.port = _free_port()
        conf = zenoh.Config()
        conf.insert_json5("mode", '"router"')
        conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{self.port}"]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.gid = os.urandom(16)
        self.sequence = 0
        # What fruitcount needs to join: rmw_zenoh's own variables.
        self.env = dict(os.environ)
        self.env.update(self.variables())

    def variables(self):
        return {
            "RMW_IMPLEMENTATION": "rmw_zenoh_cpp",
            "ROS_DOMAIN_ID": str(self.domain),
            "ZENOH_CONFIG_OVERRIDE": f'connect/endpoints=["tcp/127.0.0.1:{self.port}"];'
                                     'listen/endpoints=["tcp/127.0.0.1:0"]',
        }

    def key(self, topic, ros_type):
        return f"{self.domain}/{topic.strip('/')}/{_dds_type(ros_type)}/{TYPES.hash_rihs01(ros_type)}"

    def publisher(self, topic, ros_type, latched=False):
        key = self.key(topic, ros_type)
        if latched:  # transient local: a cache late subscribers query, as rmw_zenoh declares it
            pub = zext.declare_advanced_publisher(
                self.session, key, cache=zext.CacheConfig(max_samples=1), publisher_detection=True)
        else:
            pub = self.session.declare_publisher(key)

        def put(message):
            self.sequence += 1
            # rmw_zenoh's attachment: sequence number, source time (ns), the publisher's gid.
            attachment = zext.z_serialize((zext.Int64(self.sequence), zext.Int64(time.time_ns()), self.gid))
            pub.put(message.serialize(), attachment=attachment)

        return put, pub

    def subscriber(self, topic, ros_type, kind, latched=False):
        key = self.key(topic, ros_type)
        # A ring (keep last 1000) rather than the default FIFO, which, once full, would hold up
        # the router's delivery of everything else until it is drained.
        ring = zenoh.handlers.RingChannel(1000)
        if latched:
            sub = zext.declare_advanced_subscriber(
                self.session, key, ring,
                history=zext.HistoryConfig(detect_late_publishers=True, max_samples=1),
                subscriber_detection=True)
        else:
            sub = self.session.declare_subscriber(key, ring)
        seen = []

        def take():
            while (s := sub.try_recv()) is not None:
                seen.append((kind.deserialize(s.payload.to_bytes()), s.attachment))
            return seen

        return take, sub

    def graph(self):
        """Every liveliness token in the domain: rmw_zenoh's ROS 2 graph."""
        replies = self.session.liveliness().get(f"@ros2_lv/{self.domain}/**", timeout=2.0)
        return [str(r.ok.key_expr) for r in replies if r.ok is not None]

    def close(self):
        self.session.close()


def test_node_over_zenoh_counts_the_gazebo_frames_an_rmw_zenoh_system_publishes(gazebo):
    """`fruitcount node` with `RMW_IMPLEMENTATION=rmw_zenoh_cpp`: the Zenoh side publishes the
    latched mission `Tomato 2` before the node starts, then the two Gazebo frames of bed 2 with
    their odometry. The node counts them and publishes /fruit_count (3, the truth) and one
    Detection2DArray per frame on the keys rmw_zenoh would use, with its attachment; its
    graph entries name ROS 2's types, hashes and QoS."""
    system = ZenohRos2(40 + os.getpid() % 100)
    node = None
    try:
        mission, _m = system.publisher("/red/plants_beds", "std_msgs/msg/String", latched=True)
        mission(R.String(data="Tomato 2"))  # before the node exists: its history query gets it
        odom, _o = system.publisher("/red/odometry", "nav_msgs/msg/Odometry")
        colour_w, _c = system.publisher("/red/camera/color/image_raw", "sensor_msgs/msg/Image")
        depth_w, _d = system.publisher("/red/camera/depth/image_raw", "sensor_msgs/msg/Image")
        counts, _n = system.subscriber("/fruit_count", "std_msgs/msg/Int32", R.Int32, latched=True)
        detections, _t = system.subscriber("/fruit_detections", "vision_msgs/msg/Detection2DArray",
                                           R.Detection2DArray)
        node = subprocess.Popen([BIN, "node", "--exit-after-count", "--duration", "60", "--json"],
                                env=system.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        # The node's subscriptions appear in the graph: rmw_zenoh's token layout, ROS 2's type
        # hashes, sensor-data QoS (best effort, depth 5) on the cameras.
        def subscribed():
            keys = system.graph()
            wanted = [f"/MS/%/%/{{}}/%red%camera%color%image_raw/sensor_msgs::msg::dds_::Image_/"
                      f"{TYPES.hash_rihs01('sensor_msgs/msg/Image')}/2::,5:,:,:,,",
                      f"/MS/%/%/{{}}/%red%plants_beds/std_msgs::msg::dds_::String_/"
                      f"{TYPES.hash_rihs01('std_msgs/msg/String')}/:1:,1:,:,:,,"]
            nodes = [k.split("/")[8] for k in keys if "/NN/" in k]
            return nodes and all(any(k.endswith(w.format(nodes[0])) for k in keys) for w in wanted) and keys

        keys = _wait(subscribed, 30, "the node's subscriptions in the graph")
        assert any(k.split("/")[8].startswith("fruitcount_") for k in keys if "/NN/" in k), keys
        assert any("/MP/" in k and "%fruit_count/std_msgs::msg::dds_::Int32_/" in k for k in keys), keys
        # The node's subscribers are in the router's routes, not only in the graph.
        _wait(lambda: all(p.matching_status for p in (_o, _c, _d)), 30, "routes to the node")
        poses = {"west": fruitcount.render_bed(2, "west").pose, "east": fruitcount.render_bed(2, "east").pose}
        for k, (side, name) in enumerate([("west", "tomato"), ("east", "eggplant")]):
            t = 1.0 + k
            for j in range(-5, 6):  # 50 Hz odometry around the frame
                odom(_odometry(t + j * 0.02, poses[side]))
            colour, depth = _images(t, *gazebo[name])
            colour_w(colour)
            depth_w(depth)
            _wait(lambda: len(detections()) > k, 20, f"detections of frame {k}")
        got = detections()
        assert [d.header.stamp.sec for d, _ in got] == [1, 2]
        assert sum(1 for d in got[0][0].detections if d.results[0].hypothesis.class_id == "tomato") == 3
        count, attachment = _wait(lambda: counts(), 20, "/fruit_count")[0]
        assert count.data == 3
        # rmw_zenoh's attachment, read with Zenoh's own deserializer.
        seq, stamp, gid = zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], attachment)
        assert seq >= 1 and abs(stamp - time.time_ns()) < 60e9 and len(gid) == 16
        out, err = node.communicate(timeout=20)
        assert node.returncode == 0, err
        summary = json.loads(out)
        assert summary["published"] and summary["count"] == 3 and summary["frames"] == 2, summary
        assert "over Zenoh" in err and "mission: Tomato 2" in err, err
    finally:
        if node is not None and node.poll() is None:
            node.kill()
            print("the node's log:", node.communicate()[1])
        elif node is not None and not node.stderr.closed:
            print("the node's log:", node.stderr.read())
        system.close()


def test_python_sim_and_stack_fly_the_whole_system_over_zenoh():
    """``fruitcount.Sim`` and ``fruitcount.Stack`` on rmw_zenoh: the whole system, `Tomato 2 3
    8` in eval_4, over Zenoh; the Zenoh side decodes the served odometry and camera_info, and
    takes the mission and the referee's report off the wire: the exact count, home."""
    system = ZenohRos2(40 + (os.getpid() + 50) % 100)
    try:
        mission, _m = system.subscriber("/red/plants_beds", "std_msgs/msg/String", R.String, latched=True)
        score, _s = system.subscriber("/referee/score", "std_msgs/msg/String", R.String, latched=True)
        odometry, _o = system.subscriber("/red/odometry", "nav_msgs/msg/Odometry", R.Odometry)
        info, _i = system.subscriber("/red/camera/color/camera_info", "sensor_msgs/msg/CameraInfo",
                                     R.CameraInfo)
        with _in_environment(system.variables()):
            with fruitcount.Sim("Tomato 2 3 8", scenario="eval_4", rate=10, camera_hz=5) as sim:
                assert _wait(lambda: mission(), 30, "the mission")[0][0].data == "Tomato 2 3 8"
                with fruitcount.Stack() as stack:
                    flown = stack.wait(timeout=120)
                served = sim.wait(timeout=30)
        assert flown is not None and served is not None, (stack.log[-5:], sim.log[-5:])
        wire = json.loads(_wait(lambda: score(), 10, "/referee/score")[0][0].data)
        assert flown["node"]["published"] and flown["node"]["count"] == 11, flown["node"]
        assert wire["counted"] == wire["truth"] == 11 and wire["returned"] and wire["collisions"] == 0, wire
        assert wire == flown["score"] == served["score"], (wire, flown["score"])
        o = odometry()
        assert len(o) > 50 and all(m.header.frame_id == "world" for m, _ in o[:5]), len(o)
        assert info() and info()[0][0].width > 0 and len(info()[0][0].k) == 9
        assert any("over Zenoh" in line for line in sim.log), sim.log[:5]
    finally:
        system.close()


def test_a_bad_middleware_or_zenoh_configuration_is_refused_before_joining():
    """An `RMW_IMPLEMENTATION` fruitcount does not speak, and a `ZENOH_CONFIG_OVERRIDE` that is
    not key=value, end the node with a usage error naming the variable; with no router to
    reach, the node runs and warns."""
    env = dict(os.environ, RMW_IMPLEMENTATION="rmw_iceoryx_cpp")
    r = subprocess.run([BIN, "node", "--duration", "1"], env=env, capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "RMW_IMPLEMENTATION=rmw_iceoryx_cpp" in r.stderr, r.stderr
    env = dict(os.environ, RMW_IMPLEMENTATION="rmw_zenoh_cpp", ZENOH_CONFIG_OVERRIDE="listen/endpoints")
    r = subprocess.run([BIN, "node", "--duration", "1"], env=env, capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "ZENOH_CONFIG_OVERRIDE: `listen/endpoints` is not key=value" in r.stderr, r.stderr
    # No router: the node joins, warns as rmw_zenoh does, and stops at its duration.
    env = dict(os.environ, RMW_IMPLEMENTATION="rmw_zenoh_cpp",
               ZENOH_CONFIG_OVERRIDE=f'connect/endpoints=["tcp/127.0.0.1:{_free_port()}"]')
    r = subprocess.run([BIN, "node", "--duration", "1"], env=env, capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "[WARN]" in r.stderr and "no Zenoh router reached at" in r.stderr, r.stderr
    assert r.stdout == "no count (no mission), 0 frames; stopped: its duration is over\n", r.stdout
    with _in_environment({"RMW_IMPLEMENTATION": "rmw_iceoryx_cpp"}):
        with pytest.raises(ValueError, match="RMW_IMPLEMENTATION"):
            fruitcount.Node()
