"""ROS 2 recordings, checked against the reference MCAP libraries from PyPI (``mcap`` and
``mcap-ros2-support``): they decode every message the project writes, and the project counts
fruit in recordings they write."""

import math
from collections import Counter

import numpy as np
import pytest

import fruitcount

import mcap.reader as mcap_reader  # noqa: E402
import mcap_ros2.decoder as mcap_ros2_decoder  # noqa: E402
import mcap_ros2.writer as mcap_ros2_writer  # noqa: E402

SEP = "=" * 80

# The ROS 2 (Humble) definitions, written out here independently of the project's own.
TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
IMAGE = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
    "uint32 step\nuint8[] data\n"
    f"{SEP}\nMSG: std_msgs/Header\n{HEADER}{SEP}\nMSG: builtin_interfaces/Time\n{TIME}"
)
CAMERA_INFO = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\n"
    "float64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\n"
    "sensor_msgs/RegionOfInterest roi\n"
    f"{SEP}\nMSG: std_msgs/Header\n{HEADER}{SEP}\nMSG: builtin_interfaces/Time\n{TIME}"
    f"{SEP}\nMSG: sensor_msgs/RegionOfInterest\n"
    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"
)
ODOMETRY = (
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n"
    f"{SEP}\nMSG: std_msgs/Header\n{HEADER}{SEP}\nMSG: builtin_interfaces/Time\n{TIME}"
    f"{SEP}\nMSG: geometry_msgs/PoseWithCovariance\ngeometry_msgs/Pose pose\nfloat64[36] covariance\n"
    f"{SEP}\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
    f"{SEP}\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
    f"{SEP}\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
    f"{SEP}\nMSG: geometry_msgs/TwistWithCovariance\ngeometry_msgs/Twist twist\nfloat64[36] covariance\n"
    f"{SEP}\nMSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"
    f"{SEP}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
)
STRING = "string data\n"

RGB = "/red/camera/color/image_raw"
DEPTH = "/red/camera/depth/image_raw"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "m.mcap"
    m = fruitcount.run_mission("Tomato 2 3 8", scenario="eval_4", record=path)
    return path, m


def decoded(path):
    """Every message of the file decoded by mcap-ros2-support, with its schema and channel."""
    out = []
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        for schema, channel, message, ros in reader.iter_decoded_messages():
            out.append((schema, channel, message, ros))
    return header, summary, out


def test_every_message_decodes_with_the_reference_libraries(recorded):
    path, m = recorded
    header, summary, msgs = decoded(path)
    assert header.profile == "ros2"
    # Indexed, zstd-compressed chunks and statistics that match the messages.
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert summary.statistics.message_count == len(msgs)
    by_topic = Counter(c.topic for _, c, _, _ in msgs)
    assert dict(summary.statistics.channel_message_counts) == {
        cid: by_topic[ch.topic] for cid, ch in summary.channels.items()
    }
    for schema, channel, message, ros in msgs:
        assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        assert ros is not None
    assert {c.topic: s.name for s, c, _, _ in msgs} == {
        "/red/plants_beds": "std_msgs/msg/String",
        "/red/planned_path": "nav_msgs/msg/Path",
        "/greenhouse": "visualization_msgs/msg/MarkerArray",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/red/odometry": "nav_msgs/msg/Odometry",
        "/red/ground_truth/odometry": "nav_msgs/msg/Odometry",
        RGB: "sensor_msgs/msg/Image",
        DEPTH: "sensor_msgs/msg/Image",
        "/red/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
        "/red/camera/depth/camera_info": "sensor_msgs/msg/CameraInfo",
        "/fruit_detections": "vision_msgs/msg/Detection2DArray",
        "/fruit_markers": "visualization_msgs/msg/MarkerArray",
        "/fruit_count": "std_msgs/msg/Int32",
        "/fruitcount/report": "std_msgs/msg/String",
    }


def test_messages_have_the_layout_of_the_real_ros2_types(recorded):
    """mcap-ros2-support decodes with the schema in the file; a ROS 2 node (rviz, ros2 bag
    play) uses the installed type instead. rosbags' typestores of Humble and Jazzy are those
    installed types: every message of a type they know must decode with them, to the same
    values."""
    import rosbags.typesys as typesys
    path, _ = recorded
    _, _, msgs = decoded(path)
    for store in (typesys.Stores.ROS2_HUMBLE, typesys.Stores.ROS2_JAZZY):
        ts = typesys.get_typestore(store)
        checked = Counter()
        for schema, channel, message, ros in msgs:
            if schema.name not in ts.fielddefs:
                assert schema.name.startswith("vision_msgs/")  # not a core package
                continue
            ours = ts.deserialize_cdr(message.data, schema.name)
            # Re-encoding with the real type gives back the very bytes.
            assert bytes(ts.serialize_cdr(ours, schema.name)) == bytes(message.data), schema.name
            checked[schema.name] += 1
            if schema.name == "nav_msgs/msg/Odometry":
                assert ours.pose.pose.position.x == ros.pose.pose.position.x
        assert checked["visualization_msgs/msg/MarkerArray"] == 7
        assert checked["sensor_msgs/msg/Image"] == 12 and checked["nav_msgs/msg/Odometry"] > 1000


def test_recording_agrees_with_the_mission_report(recorded):
    path, m = recorded
    _, _, msgs = decoded(path)
    on = lambda topic: [(msg, ros) for _, c, msg, ros in msgs if c.topic == topic]  # noqa: E731
    stamp = lambda h: h.stamp.sec + h.stamp.nanosec * 1e-9  # noqa: E731

    assert [r.data for _, r in on("/red/plants_beds")] == ["Tomato 2 3 8"]
    assert [r.data for _, r in on("/fruit_count")] == [m.count] == [11]
    # One colour and one depth image per frame, at the frame's time, 640x480.
    frames = m.to_dict()["frames"]
    rgb, depth = on(RGB), on(DEPTH)
    assert len(rgb) == len(depth) == len(frames) == 6
    for f, (cm, c), (dm, d) in zip(frames, rgb, depth):
        assert stamp(c.header) == pytest.approx(f["t_s"], abs=1e-9) == stamp(d.header)
        assert cm.log_time == dm.log_time == c.header.stamp.sec * 10**9 + c.header.stamp.nanosec
        assert (c.encoding, c.width, c.height, c.step, len(c.data)) == ("rgb8", 640, 480, 1920, 921600)
        assert (d.encoding, d.step, len(d.data)) == ("32FC1", 2560, 1228800)
        # The detector on the decoded images finds what the mission's frame found.
        img = np.frombuffer(bytes(c.data), np.uint8).reshape(480, 640, 3)
        dep = np.frombuffer(bytes(d.data), "<f4").reshape(480, 640)
        assert np.isnan(dep).any() and np.nanmin(dep) > 0.3
        r = fruitcount.count_fruits(img, dep, fruit="tomato")
        assert len(r.fruits) == f["detections"]
    # Odometry at 50 Hz from take-off to the end, plus one at each frame; at a frame it is
    # where the report says the UAV was (no odometry noise in this mission).
    odom = on("/red/odometry")
    t = np.array([stamp(r.header) for _, r in odom])
    assert np.all(np.diff(t) >= 0)
    assert np.median(np.diff(t)) == pytest.approx(0.02, abs=1e-6)
    assert len(odom) == len(m.trace) + len(frames)
    assert t[-1] == pytest.approx(m.time_s, abs=0.03)
    for f in frames:
        k = int(np.argmin(np.abs(t - f["t_s"])))
        p = odom[k][1].pose.pose.position
        assert [p.x, p.y, p.z] == pytest.approx(f["position"], abs=1e-9)
        q = odom[k][1].pose.pose.orientation
        yaw = math.degrees(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2)))
        assert yaw == pytest.approx(f["attitude_deg"][2], abs=1e-6)
    # The camera's K is the competition camera's.
    info = on("/red/camera/color/camera_info")[0][1]
    assert list(info.k) == pytest.approx([381.362, 0, 320.5, 0, 381.362, 240.5, 0, 0, 1])
    # Detections: as many as the frames found, with species names.
    dets = on("/fruit_detections")
    assert [len(r.detections) for _, r in dets] == [f["detections"] for f in frames]
    assert {d.results[0].hypothesis.class_id for _, r in dets for d in r.detections} == {"tomato"}
    # The report topic holds the mission report.
    import json

    assert json.loads(on("/fruitcount/report")[0][1].data)["count"] == 11


def test_replay_of_the_recording_reproduces_the_count(recorded, tmp_path):
    path, m = recorded
    sheet = tmp_path / "sheet.png"
    r = fruitcount.replay(path, fruit="tomato", sheet=sheet)
    assert sheet.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Every in-bed detection has a world position inside the greenhouse.
    for f in r["frames"]:
        for w, inside in zip(f["world_m"], f["detection_in_bed"]):
            assert w is not None and 0 < w[0] < 20 and 0 < w[1] < 27
        assert sum(f["detection_in_bed"]) == f["in_bed"]
    assert r["count"] == m.count == r["recorded_count"] == 11
    assert [(b["bed"], b["count"]) for b in r["per_bed"]] == [(2, 7), (3, 4), (8, 0)]
    assert r["camera_mount"] == "/tf_static" and r["stopped"] is None
    assert len(r["frames"]) == 6 and r["unpaired"] == [0, 0]
    # Without its depth images: the plane from the cards' width, the same count.
    c = fruitcount.replay(path, fruit="tomato", no_depth=True)
    assert c["depth_topic"] is None and c["count"] == 11
    assert [(b["bed"], b["count"]) for b in c["per_bed"]] == [(2, 7), (3, 4), (8, 0)]


def _quaternion(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return {
        "w": cr * cp * cy + sr * sp * sy,
        "x": sr * cp * cy - cr * sp * sy,
        "y": cr * sp * cy + sr * cp * sy,
        "z": cr * cp * sy - sr * sp * cy,
    }


def _write_bag(path, views, *, mission=None, odometry=True, colour="bgr8", depth="16UC1"):
    """A ROS 2 bag written by mcap-ros2-support alone: bgr8 colour, 16UC1 millimetre depth
    (with a 5 ms offset from the colour), camera_info and odometry."""
    with open(path, "wb") as f:
        w = mcap_ros2_writer.Writer(f)
        s_img = w.register_msgdef("sensor_msgs/msg/Image", IMAGE)
        s_info = w.register_msgdef("sensor_msgs/msg/CameraInfo", CAMERA_INFO)
        s_odom = w.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY)
        s_str = w.register_msgdef("std_msgs/msg/String", STRING)
        if mission:
            w.write_message("/red/plants_beds", s_str, {"data": mission}, log_time=0)
        for i, v in enumerate(views):
            t = (i + 1) * 10**9
            hdr = lambda ns: {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "cam"}  # noqa: E731
            rgb = v.rgb[:, :, ::-1] if colour == "bgr8" else v.rgb
            w.write_message(RGB, s_img, {
                "header": hdr(t), "height": 480, "width": 640, "encoding": colour,
                "is_bigendian": 0, "step": 1920, "data": np.ascontiguousarray(rgb).tobytes(),
            }, log_time=t)
            if depth == "16UC1":
                d = np.nan_to_num(v.depth * 1000.0, nan=0.0).round().astype("<u2")
                step = 1280
            else:
                d = v.depth.astype("<f4")
                step = 2560
            w.write_message(DEPTH, s_img, {
                "header": hdr(t + 5_000_000), "height": 480, "width": 640, "encoding": depth,
                "is_bigendian": 0, "step": step, "data": d.tobytes(),
            }, log_time=t + 5_000_000)
            w.write_message("/red/camera/color/camera_info", s_info, {
                "header": hdr(t), "height": 480, "width": 640, "distortion_model": "plumb_bob",
                "d": [0.0] * 5, "k": [381.362, 0, 320.5, 0, 381.362, 240.5, 0, 0, 1],
                "r": [1, 0, 0, 0, 1, 0, 0, 0, 1], "p": [381.362, 0, 320.5, 0, 0, 381.362, 240.5, 0, 0, 0, 1, 0],
                "binning_x": 0, "binning_y": 0,
                "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
            }, log_time=t)
            if odometry:
                (x, y, z), (roll, pitch, yaw) = v.pose
                for dt in (-20_000_000, 0, 20_000_000):
                    w.write_message("/red/odometry", s_odom, {
                        "header": {**hdr(t + dt), "frame_id": "world"}, "child_frame_id": "red/base_link",
                        "pose": {"pose": {"position": {"x": x, "y": y, "z": z},
                                          "orientation": _quaternion(roll, pitch, yaw)},
                                 "covariance": [0.0] * 36},
                        "twist": {"twist": {"linear": {"x": 0, "y": 0, "z": 0}, "angular": {"x": 0, "y": 0, "z": 0}},
                                  "covariance": [0.0] * 36},
                    }, log_time=t + dt)
        w.finish()


def test_replay_counts_a_recording_written_by_mcap_ros2(tmp_path):
    # Both sides of beds 2 and 3 of eval_4 (7 and 4 tomatoes), rendered by the project's
    # camera but written, as bgr8 and 16UC1, by the reference libraries.
    views = [fruitcount.render_bed(b, s, scenario="eval_4") for b in (2, 3) for s in ("west", "east")]
    path = tmp_path / "py.mcap"
    _write_bag(path, views, mission="Tomato 2 3")
    r = fruitcount.replay(path)
    assert r["species"] == ["tomato"] and r["mission"] == "Tomato 2 3"
    assert r["camera_mount"] == "default" and r["camera_info"] == "/red/camera/color/camera_info"
    assert [(f["bed"], f["side"]) for f in r["frames"]] == [(2, "west"), (2, "east"), (3, "west"), (3, "east")]
    assert [f["depth_offset_ms"] for f in r["frames"]] == pytest.approx([5.0] * 4)
    assert [(b["bed"], b["count"]) for b in r["per_bed"]] == [(2, 7), (3, 4)]
    assert r["count"] == 11 and r["unpaired"] == [0, 0]
    # Per frame, the count is what count_fruits finds on the same images.
    for f, v in zip(r["frames"], views):
        assert f["counts"]["tomato"] == fruitcount.count_fruits(v.rgb, v.depth, fruit="tomato").counts["tomato"]


def test_replay_without_odometry_counts_per_frame(tmp_path):
    views = [fruitcount.render_bed(20, "west", scenario="eval_1")]
    path = tmp_path / "noodom.mcap"
    _write_bag(path, views, odometry=False, colour="rgb8", depth="32FC1")
    r = fruitcount.replay(path)
    assert r["count"] is None and r["odom_topic"] is None and r["per_bed"] == []
    assert r["species"] == ["tomato", "pepper", "eggplant"]
    direct = fruitcount.count_fruits(views[0].rgb, views[0].depth)
    assert r["frames"][0]["counts"] == direct.counts


def test_replay_of_the_gazebo_frames(gazebo, tmp_path):
    """The real competition frames, written as a bag by mcap-ros2-support."""
    class V:
        def __init__(self, rgb, depth):
            self.rgb, self.depth = rgb, depth.astype(np.float32)

    views = [V(*gazebo["tomato"]), V(*gazebo["eggplant"])]
    path = tmp_path / "gazebo.mcap"
    _write_bag(path, views, odometry=False, colour="bgr8", depth="32FC1")
    r = fruitcount.replay(path)
    assert [f["counts"] for f in r["frames"]] == [
        {"tomato": 3, "pepper": 0, "eggplant": 0},
        {"tomato": 0, "pepper": 0, "eggplant": 8},
    ]


def test_bad_recordings_raise(tmp_path, recorded):
    path, _ = recorded
    with pytest.raises(FileNotFoundError):
        fruitcount.replay(tmp_path / "absent.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError, match="not an MCAP file"):
        fruitcount.replay(junk)
    with pytest.raises(ValueError, match="no colour topic `/nope`"):
        fruitcount.replay(path, rgb_topic="/nope")
    with pytest.raises(ValueError, match="fruit"):
        fruitcount.replay(path, fruit="apple")
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="unreadable after"):
        fruitcount.replay(cut)
    partial = fruitcount.replay(cut, partial_ok=True)
    assert partial["stopped"]["messages"] > 0 and 0 < len(partial["frames"]) < 6
    with pytest.raises(OSError):
        fruitcount.run_mission("Tomato 2", record=tmp_path / "no" / "such" / "dir.mcap")
