//! Missions as ROS 2 recordings: MCAP files with CDR messages under the competition's topics,
//! which Foxglove opens and `fruitcount replay` (or any ROS 2 tool) reads back.
//!
//! Topics (simulated time from 0 at take-off; frames `world`, `red/base_link`,
//! `red/camera_optical`):
//!
//! | topic | type | when |
//! |---|---|---|
//! | `/red/plants_beds` | `std_msgs/msg/String` | at 0: the mission, `Tomato 2 3 8` |
//! | `/red/planned_path` | `nav_msgs/msg/Path` | at 0: the planned trajectory at 10 Hz |
//! | `/greenhouse` | `visualization_msgs/msg/MarkerArray` | at 0: trays, posts, pipes, the true fruit of the mission's beds |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | at 0: `red/base_link` → `red/camera_optical` |
//! | `/red/odometry` | `nav_msgs/msg/Odometry` | 50 Hz (what the controller saw), and at each frame the pose the frame is located with |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | 50 Hz: `world` → `red/base_link` from the odometry |
//! | `/red/ground_truth/odometry` | `nav_msgs/msg/Odometry` | 50 Hz: the simulated (true) state |
//! | `/red/camera/color/image_raw` | `sensor_msgs/msg/Image` `rgb8` | each frame |
//! | `/red/camera/depth/image_raw` | `sensor_msgs/msg/Image` `32FC1`, metres, NaN without a return | each frame |
//! | `/red/camera/color/camera_info`, `/red/camera/depth/camera_info` | `sensor_msgs/msg/CameraInfo` | each frame |
//! | `/fruit_detections` | `vision_msgs/msg/Detection2DArray` | each frame: boxes, species, optical-frame position |
//! | `/fruit_markers` | `visualization_msgs/msg/MarkerArray` | each frame: its fruit located in the world (counted, duplicate of the other side, outside the bed) |
//! | `/fruit_count` | `std_msgs/msg/Int32` | when the count is reported (the last frame) |
//! | `/fruitcount/report` | `std_msgs/msg/String` | at the end: the mission report as JSON |

use crate::mission::{Mission, MissionFrame};
use crate::{Error, Result};
use fruitcount_ros::msg::{self, *};
use fruitcount_ros::{BagError, BagWriter, Topic};
use fruitcount_sim::camera::Intrinsics;
use fruitcount_sim::geometry::{Axis, Shape};
use fruitcount_sim::{Camera, Frame, UavState};
use nalgebra::{Isometry3, UnitQuaternion};
use std::path::{Path, PathBuf};

/// The world frame.
pub const WORLD_FRAME: &str = "world";
/// The UAV's body frame.
pub const BODY_FRAME: &str = "red/base_link";
/// The camera's optical frame (x right, y down, z forward).
pub const CAMERA_FRAME: &str = "red/camera_optical";
/// The colour image topic.
pub const RGB_TOPIC: &str = "/red/camera/color/image_raw";
/// The depth image topic.
pub const DEPTH_TOPIC: &str = "/red/camera/depth/image_raw";
/// The odometry topic.
pub const ODOM_TOPIC: &str = "/red/odometry";
/// The mission topic.
pub const MISSION_TOPIC: &str = "/red/plants_beds";
/// The count topic.
pub const COUNT_TOPIC: &str = "/fruit_count";

/// What was written.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RecordingSummary {
    /// The file.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// Messages written.
    pub messages: u64,
    /// Frames (colour + depth pairs).
    pub frames: usize,
}

/// Simulated seconds → nanoseconds.
pub fn nanos(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn point(p: &nalgebra::Point3<f64>) -> Point {
    Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

fn vector(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn transform(iso: &Isometry3<f64>) -> Transform {
    Transform {
        translation: vector(&iso.translation.vector),
        rotation: quaternion(&iso.rotation),
    }
}

/// An odometry message of a state: pose in the world, twist in the body frame (REP 147).
pub fn odometry_msg(s: &UavState) -> Odometry {
    let mut m = Odometry {
        header: Header::at(nanos(s.t_s), WORLD_FRAME),
        child_frame_id: BODY_FRAME.into(),
        ..Default::default()
    };
    m.pose.pose = Pose {
        position: point(&s.position),
        orientation: quaternion(&s.attitude),
    };
    m.twist.twist = Twist {
        linear: vector(&(s.attitude.inverse() * s.velocity)),
        angular: vector(&s.angular_velocity_body),
    };
    m
}

/// The camera's mount on the body, for `/tf_static` (stamped 0).
pub fn mount_tf(camera: &Camera) -> TfMessage {
    TfMessage {
        transforms: vec![TransformStamped {
            header: Header::at(0, BODY_FRAME),
            child_frame_id: CAMERA_FRAME.into(),
            transform: transform(&camera.body_from_camera()),
        }],
    }
}

/// The body's pose in the world of a state, for `/tf`.
pub fn body_tf(s: &UavState) -> TfMessage {
    TfMessage {
        transforms: vec![TransformStamped {
            header: Header::at(nanos(s.t_s), WORLD_FRAME),
            child_frame_id: BODY_FRAME.into(),
            transform: Transform {
                translation: vector(&s.position.coords),
                rotation: quaternion(&s.attitude),
            },
        }],
    }
}

/// The camera model as `sensor_msgs/msg/CameraInfo` (no distortion).
pub fn camera_info(k: &Intrinsics, stamp_ns: u64) -> CameraInfo {
    CameraInfo {
        header: Header::at(stamp_ns, CAMERA_FRAME),
        height: k.height as u32,
        width: k.width as u32,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        ..Default::default()
    }
}

/// The colour and depth images of a rendered frame.
pub fn image_msgs(frame: &Frame, stamp_ns: u64) -> (Image, Image) {
    let header = Header::at(stamp_ns, CAMERA_FRAME);
    let rgb = Image {
        header: header.clone(),
        height: frame.height as u32,
        width: frame.width as u32,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: (frame.width * 3) as u32,
        data: Bytes(frame.rgb.clone()),
    };
    let depth = Image {
        header,
        height: frame.height as u32,
        width: frame.width as u32,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: (frame.width * 4) as u32,
        data: Bytes(frame.depth.iter().flat_map(|d| d.to_le_bytes()).collect()),
    };
    (rgb, depth)
}

pub(crate) fn rgba(r: f32, g: f32, b: f32, a: f32) -> ColorRgba {
    ColorRgba { r, g, b, a }
}

pub(crate) fn species_color(f: fruitcount_vision::Fruit, a: f32) -> ColorRgba {
    match f {
        fruitcount_vision::Fruit::Tomato => rgba(0.9, 0.1, 0.1, a),
        fruitcount_vision::Fruit::Pepper => rgba(1.0, 0.8, 0.0, a),
        fruitcount_vision::Fruit::Eggplant => rgba(0.45, 0.1, 0.55, a),
    }
}

/// The greenhouse (trays, posts, pipes) and the true fruit of the mission's beds.
fn greenhouse_markers(mission: &Mission) -> MarkerArray {
    let mut markers = Vec::new();
    let header = Header::at(0, WORLD_FRAME);
    for (i, o) in mission.world.greenhouse.obstacles.iter().enumerate() {
        let (marker_type, pose, scale, color) = match o.shape {
            Shape::Box(b) => {
                let c = nalgebra::center(&b.min, &b.max);
                let e = b.max - b.min;
                (
                    1,
                    Pose {
                        position: point(&c),
                        orientation: Quaternion::IDENTITY,
                    },
                    vector(&e),
                    rgba(0.55, 0.42, 0.3, 0.9),
                )
            }
            Shape::Cylinder(c) => {
                let d = 2.0 * c.radius;
                let l = 2.0 * c.half_length;
                let orientation = match c.axis {
                    Axis::Z => Quaternion::IDENTITY,
                    // The marker's axis is z: turn it onto y.
                    Axis::Y => quaternion(&UnitQuaternion::from_euler_angles(
                        std::f64::consts::FRAC_PI_2,
                        0.0,
                        0.0,
                    )),
                };
                (
                    3,
                    Pose {
                        position: point(&c.center),
                        orientation,
                    },
                    Vector3 { x: d, y: d, z: l },
                    rgba(0.6, 0.6, 0.62, 0.9),
                )
            }
        };
        markers.push(Marker {
            header: header.clone(),
            ns: "greenhouse".into(),
            id: i as i32,
            marker_type,
            pose,
            scale,
            color,
            ..Default::default()
        });
    }
    let species = crate::count::fruit_of(mission.spec.plant);
    let truth: Vec<Point> = mission
        .world
        .fruits
        .iter()
        .filter(|f| f.species == mission.spec.plant && mission.spec.beds.contains(&f.bed))
        .map(|f| point(&f.position))
        .collect();
    markers.push(Marker {
        header,
        ns: "truth".into(),
        id: 0,
        marker_type: 7, // SPHERE_LIST
        pose: Pose {
            orientation: Quaternion::IDENTITY,
            ..Default::default()
        },
        scale: Vector3 {
            x: 0.12,
            y: 0.12,
            z: 0.12,
        },
        color: species_color(species, 0.35),
        points: truth,
        ..Default::default()
    });
    MarkerArray { markers }
}

/// A frame's detections as `vision_msgs/msg/Detection2DArray`.
pub(crate) fn detections_msg(
    detections: &[fruitcount_vision::Detection],
    label: &str,
    header: &Header,
) -> Detection2DArray {
    Detection2DArray {
        header: header.clone(),
        detections: detections
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let mut hyp = ObjectHypothesisWithPose {
                    hypothesis: ObjectHypothesis {
                        class_id: d.fruit.name().into(),
                        score: 1.0,
                    },
                    ..Default::default()
                };
                hyp.pose.pose.orientation = Quaternion::IDENTITY;
                if let Some(p) = d.position_m {
                    hyp.pose.pose.position = Point {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    };
                }
                let b = &d.bbox;
                Detection2D {
                    header: header.clone(),
                    results: vec![hyp],
                    bbox: BoundingBox2D {
                        center: Pose2D {
                            position: Point2D {
                                x: (b.x0 + b.x1) as f64 * 0.5,
                                y: (b.y0 + b.y1) as f64 * 0.5,
                            },
                            theta: 0.0,
                        },
                        size_x: (b.x1 - b.x0) as f64,
                        size_y: (b.y1 - b.y0) as f64,
                    },
                    id: format!("{label}/{i}"),
                }
            })
            .collect(),
    }
}

/// A frame's located fruit: counted (species colour), the other side's view of a fruit already
/// counted (translucent), outside the bed (small grey).
fn located_markers(f: &MissionFrame, frame_index: usize, counted_here: &[bool]) -> MarkerArray {
    let header = Header::at(nanos(f.truth.t_s), WORLD_FRAME);
    let markers = f
        .located
        .iter()
        .zip(counted_here)
        .map(|(l, &counted)| {
            let d = &f.detections[l.detection];
            let (ns, size, color) = if !l.in_bed {
                ("outside_bed", 0.05, rgba(0.5, 0.5, 0.5, 0.6))
            } else if counted {
                ("counted", 0.1, species_color(d.fruit, 1.0))
            } else {
                ("seen_twice", 0.13, species_color(d.fruit, 0.3))
            };
            Marker {
                header: header.clone(),
                ns: ns.into(),
                id: (frame_index * 1000 + l.detection) as i32,
                marker_type: 2,
                pose: Pose {
                    position: Point {
                        x: l.world[0],
                        y: l.world[1],
                        z: l.world[2],
                    },
                    orientation: Quaternion::IDENTITY,
                },
                scale: Vector3 {
                    x: size,
                    y: size,
                    z: size,
                },
                color,
                text: format!("{} {}", f.label, d.fruit.name()),
                ..Default::default()
            }
        })
        .collect();
    MarkerArray { markers }
}

/// The planned trajectory at 10 Hz.
fn path_msg(mission: &Mission) -> msg::Path {
    let step = 10usize; // the planner samples at 100 Hz
    let mut poses: Vec<PoseStamped> = mission
        .plan
        .samples
        .iter()
        .step_by(step)
        .chain(mission.plan.samples.last())
        .map(|s| PoseStamped {
            header: Header::at(nanos(s.t), WORLD_FRAME),
            pose: Pose {
                position: Point {
                    x: s.position[0],
                    y: s.position[1],
                    z: s.position[2],
                },
                orientation: quaternion(&UnitQuaternion::from_euler_angles(0.0, 0.0, s.yaw)),
            },
        })
        .collect();
    poses.dedup_by(|a, b| a.header.stamp == b.header.stamp);
    msg::Path {
        header: Header::at(0, WORLD_FRAME),
        poses,
    }
}

struct Topics {
    mission: Topic<StringMsg>,
    path: Topic<msg::Path>,
    greenhouse: Topic<MarkerArray>,
    tf_static: Topic<TfMessage>,
    odom: Topic<Odometry>,
    tf: Topic<TfMessage>,
    truth: Topic<Odometry>,
    rgb: Topic<Image>,
    depth: Topic<Image>,
    rgb_info: Topic<CameraInfo>,
    depth_info: Topic<CameraInfo>,
    detections: Topic<Detection2DArray>,
    located: Topic<MarkerArray>,
    count: Topic<Int32>,
    report: Topic<StringMsg>,
}

impl Topics {
    fn new<W: std::io::Write + std::io::Seek>(w: &mut BagWriter<W>) -> Result<Self, BagError> {
        Ok(Self {
            mission: w.topic(MISSION_TOPIC)?,
            path: w.topic("/red/planned_path")?,
            greenhouse: w.topic("/greenhouse")?,
            tf_static: w.topic("/tf_static")?,
            odom: w.topic(ODOM_TOPIC)?,
            tf: w.topic("/tf")?,
            truth: w.topic("/red/ground_truth/odometry")?,
            rgb: w.topic(RGB_TOPIC)?,
            depth: w.topic(DEPTH_TOPIC)?,
            rgb_info: w.topic("/red/camera/color/camera_info")?,
            depth_info: w.topic("/red/camera/depth/camera_info")?,
            detections: w.topic("/fruit_detections")?,
            located: w.topic("/fruit_markers")?,
            count: w.topic(COUNT_TOPIC)?,
            report: w.topic("/fruitcount/report")?,
        })
    }
}

/// Which located fruit of each frame are counted there (in the bed, and not the second view
/// of a west/east pair: a pair is counted in the frame taken first).
fn counted_flags(mission: &Mission) -> Vec<Vec<bool>> {
    let order: Vec<f64> = mission.frames.iter().map(|f| f.truth.t_s).collect();
    mission
        .frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            f.located
                .iter()
                .map(|l| {
                    l.in_bed
                        && match l.merged_with {
                            None => true,
                            // The partner is in the other side's frame of the same bed.
                            Some(_) => !mission.frames.iter().enumerate().any(|(j, g)| {
                                j != i && g.bed == f.bed && g.side != f.side && order[j] < order[i]
                            }),
                        }
                })
                .collect()
        })
        .collect()
}

/// Writes `mission` (flown with `keep_images`) to `w` as a ROS 2 bag; returns the messages
/// and frames written.
///
/// # Errors
/// [`Error::Usage`] if the frames hold no images; write failures.
pub fn write_bag<W: std::io::Write + std::io::Seek>(
    mission: &Mission,
    report_json: &str,
    w: W,
) -> Result<(W, u64)> {
    if mission.frames.iter().any(|f| f.image.is_none()) {
        return Err(Error::Usage(
            "cannot record a mission flown without keeping its images (MissionOptions::keep_images)"
                .into(),
        ));
    }
    let mut bag = BagWriter::new(w)?;
    let topics = Topics::new(&mut bag)?;
    let mut out = Out {
        bag,
        t: topics,
        n: 0,
        mission,
        camera: mission.camera.clone(),
    };
    out.statics()?;
    // Everything else in time order: the 50 Hz stream, the frames, the count.
    let events = events(mission);
    let counted = counted_flags(mission);
    let end_ns = events.last().map_or(0, |e| e.0);
    for (ns, _, ev) in events {
        match ev {
            Ev::Tick(i) => out.tick(i, ns)?,
            Ev::Frame(i) => out.frame(i, ns, &counted[i])?,
            Ev::Count => {
                let data = i32::try_from(mission.report.count).unwrap_or(i32::MAX);
                out.put(|t| &t.count, ns, &Int32 { data })?;
            }
        }
    }
    let data = report_json.to_string();
    out.put(|t| &t.report, end_ns, &StringMsg { data })?;
    let n = out.n;
    Ok((out.bag.finish()?, n))
}

/// A timed event of a mission's recording.
enum Ev {
    /// Tick `i` of the 50 Hz trace.
    Tick(usize),
    /// Frame `i`.
    Frame(usize),
    /// The count reported.
    Count,
}

/// Every event of `mission` by time (ticks before frames before the count at one stamp).
fn events(mission: &Mission) -> Vec<(u64, u8, Ev)> {
    let mut events: Vec<(u64, u8, Ev)> = Vec::new();
    for (i, r) in mission.flight.trace.iter().enumerate() {
        events.push((nanos(r.state.t_s), 0, Ev::Tick(i)));
    }
    for (i, f) in mission.frames.iter().enumerate() {
        events.push((nanos(f.truth.t_s), 1, Ev::Frame(i)));
    }
    if let Some(t_r) = mission.flight.verdict.reported_s {
        events.push((nanos(t_r), 2, Ev::Count));
    }
    events.sort_by_key(|e| (e.0, e.1));
    events
}

/// The bag being written, with its topics and the messages written so far.
struct Out<'m, W: std::io::Write + std::io::Seek> {
    bag: BagWriter<W>,
    t: Topics,
    n: u64,
    mission: &'m Mission,
    camera: Camera,
}

impl<W: std::io::Write + std::io::Seek> Out<'_, W> {
    fn put<M: RosMessage>(
        &mut self,
        topic: impl FnOnce(&Topics) -> &Topic<M>,
        ns: u64,
        msg: &M,
    ) -> Result<()> {
        self.bag.write(topic(&self.t), ns, msg)?;
        self.n += 1;
        Ok(())
    }

    /// At time 0: the mission, the planned path, the greenhouse and the camera mount.
    fn statics(&mut self) -> Result<()> {
        let m = self.mission;
        let data = m.spec.to_string();
        self.put(|t| &t.mission, 0, &StringMsg { data })?;
        self.put(|t| &t.path, 0, &path_msg(m))?;
        self.put(|t| &t.greenhouse, 0, &greenhouse_markers(m))?;
        self.put(|t| &t.tf_static, 0, &mount_tf(&self.camera))
    }

    /// A 50 Hz tick: the odometry as tf and odometry, and the true state.
    fn tick(&mut self, i: usize, ns: u64) -> Result<()> {
        let r = &self.mission.flight.trace[i];
        self.put(|t| &t.tf, ns, &body_tf(&r.odometry))?;
        self.put(|t| &t.odom, ns, &odometry_msg(&r.odometry))?;
        self.put(|t| &t.truth, ns, &odometry_msg(&r.state))
    }

    /// A frame: the pose its fruit are located with, the camera infos, the detections, the
    /// images and the located fruit.
    fn frame(&mut self, i: usize, ns: u64, counted: &[bool]) -> Result<()> {
        let f = &self.mission.frames[i];
        // The pose the frame's fruit are located with, at the frame's own time.
        self.put(|t| &t.odom, ns, &odometry_msg(&f.odometry))?;
        let Some(image) = &f.image else {
            return Ok(());
        };
        let (rgb, depth) = image_msgs(image, ns);
        let info = camera_info(&self.camera.intrinsics, ns);
        self.put(|t| &t.rgb_info, ns, &info)?;
        self.put(|t| &t.depth_info, ns, &info)?;
        self.put(
            |t| &t.detections,
            ns,
            &detections_msg(&f.detections, &f.label, &rgb.header),
        )?;
        self.put(|t| &t.rgb, ns, &rgb)?;
        self.put(|t| &t.depth, ns, &depth)?;
        self.put(|t| &t.located, ns, &located_markers(f, i, counted))
    }
}

/// Writes `mission` to the MCAP file `path`. The file appears only once complete
/// ([`crate::io::write_atomically`]): a failed or killed write leaves no truncated recording
/// under its name.
///
/// # Errors
/// [`Error::Io`] when the file cannot be written; [`Error::Usage`] without images.
pub fn write(mission: &Mission, path: &Path) -> Result<RecordingSummary> {
    let report_json = serde_json::to_string(&mission.report).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let messages = crate::io::write_atomically(path, |w| {
        let (_, n) = write_bag(mission, &report_json, w).map_err(|e| match e {
            Error::Bag(b) => bag_write_error(path, b),
            other => other,
        })?;
        Ok(n)
    })?;
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    Ok(RecordingSummary {
        path: path.to_path_buf(),
        bytes,
        messages,
        frames: mission.frames.len(),
    })
}

fn bag_write_error(path: &Path, e: BagError) -> Error {
    match e {
        BagError::Io { source, .. } => Error::write(path, source),
        BagError::Write(message) => Error::write(path, std::io::Error::other(message)),
        other => Error::Format {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

/// A recording of a live run (`sim --ros2 --record`): each message as it is sent or taken,
/// on its topic, at its sim time, in the same bag format as a mission's recording. The file
/// appears under its name only when [`LiveRecorder::finish`] completes.
pub struct LiveRecorder {
    path: PathBuf,
    bag: BagWriter<std::io::BufWriter<std::fs::File>>,
    topics: std::collections::BTreeMap<String, Box<dyn std::any::Any>>,
    messages: u64,
    frames: usize,
}

/// Publishes `m` on `w`'s topic, and records it at `t_ns` when recording.
///
/// # Errors
/// The recording or the publication fails.
pub(crate) fn send<M: RosMessage + 'static>(
    w: &fruitcount_ros::dds::Writer<M>,
    rec: &mut Option<LiveRecorder>,
    t_ns: u64,
    m: M,
) -> Result<()> {
    if let Some(r) = rec {
        r.put(w.topic(), t_ns, &m)?;
    }
    w.write(m).map_err(crate::error::dds_error)
}

impl RecordingSummary {
    /// The line a live run logs when its recording is done.
    pub fn line(&self) -> String {
        format!(
            "recorded {}: {} messages, {} frames, {:.1} MB",
            self.path.display(),
            self.messages,
            self.frames,
            self.bytes as f64 / 1e6
        )
    }
}

impl LiveRecorder {
    /// Runs `live` with a recording into `path` (none without a path): the recording is
    /// finished when `live` succeeds, and removed when it fails.
    ///
    /// # Errors
    /// The recording cannot be created or finished; `live`'s own errors.
    pub fn around<T>(
        path: Option<&Path>,
        live: impl FnOnce(&mut Option<LiveRecorder>) -> Result<T>,
    ) -> Result<(T, Option<RecordingSummary>)> {
        let mut rec = path.map(LiveRecorder::create).transpose()?;
        match live(&mut rec) {
            Ok(out) => Ok((out, rec.map(LiveRecorder::finish).transpose()?)),
            Err(e) => {
                if let Some(r) = rec {
                    r.discard();
                }
                Err(e)
            }
        }
    }

    /// Starts a recording into `path` (written as `path.part` until finished).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be created.
    pub fn create(path: &Path) -> Result<Self> {
        let w = crate::io::create_part(path)?;
        let bag = BagWriter::new(w).map_err(|e| bag_write_error(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            bag,
            topics: std::collections::BTreeMap::new(),
            messages: 0,
            frames: 0,
        })
    }

    /// Writes `message` on `topic` at `t_ns`.
    ///
    /// # Errors
    /// [`Error::Io`] on a write failure; [`Error::Usage`] for a topic already recorded with
    /// another type.
    pub fn put<M: RosMessage + 'static>(
        &mut self,
        topic: &str,
        t_ns: u64,
        message: &M,
    ) -> Result<()> {
        if !self.topics.contains_key(topic) {
            let t: Topic<M> = self
                .bag
                .topic(topic)
                .map_err(|e| bag_write_error(&self.path, e))?;
            self.topics.insert(topic.to_string(), Box::new(t));
        }
        let Some(t) = self.topics[topic].downcast_ref::<Topic<M>>() else {
            return Err(Error::Usage(format!(
                "recording: {topic} was recorded with another type than {}",
                M::NAME
            )));
        };
        self.bag
            .write(t, t_ns, message)
            .map_err(|e| bag_write_error(&self.path, e))?;
        self.messages += 1;
        Ok(())
    }

    /// Counts one camera frame (for the summary).
    pub fn frame(&mut self) {
        self.frames += 1;
    }

    /// Drops an unfinished recording (the run failed): its part file is removed.
    pub fn discard(self) {
        let path = self.path.clone();
        drop(self.bag);
        let _ = std::fs::remove_file(crate::io::part_of(&path));
    }

    /// Ends the recording: the file appears under its name.
    ///
    /// # Errors
    /// [`Error::Io`] when it cannot be completed.
    pub fn finish(self) -> Result<RecordingSummary> {
        let w = self
            .bag
            .finish()
            .map_err(|e| bag_write_error(&self.path, e))?;
        crate::io::commit_part(&self.path, w)?;
        Ok(RecordingSummary {
            bytes: std::fs::metadata(&self.path).map_or(0, |m| m.len()),
            path: self.path,
            messages: self.messages,
            frames: self.frames,
        })
    }
}
