//! Counting fruit in ROS 2 recordings (MCAP) the project did not necessarily make: colour and
//! depth `sensor_msgs/msg/Image` paired by stamp, the detector on every pair, and — where the
//! recording has odometry — every fruit located in the world and the views of one fruit from
//! several frames merged into one.

use crate::count::intrinsics_of;
use crate::fusion;
use crate::mission::FusionParams;
use crate::plan::MissionSpec;
use crate::record::{self, nanos};
use crate::{Error, Result};
use fruitcount_ros::msg::{
    Bytes, CameraInfo, CompressedImage, Image, Int32, Odometry, StringMsg, TfMessage, Transform,
};
use fruitcount_ros::{BagReader, RosMessage, bag::decode};
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::{BedId, Camera, Greenhouse};
use fruitcount_vision::{self as vision, DepthView, Detection, Detector, Frame, Fruit, RgbView};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

/// What to read and how to count.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// The colour topic (default: the first `sensor_msgs/msg/Image` topic with a colour
    /// encoding).
    pub rgb_topic: Option<String>,
    /// The depth topic (default: the first with a depth encoding).
    pub depth_topic: Option<String>,
    /// The odometry topic (default: `/red/odometry`, else the only `nav_msgs/msg/Odometry`
    /// topic that is not ground truth).
    pub odom_topic: Option<String>,
    /// The species to count (default: the recording's `/red/plants_beds` species, else all).
    pub fruit: Option<Fruit>,
    /// The detector (its camera is replaced by the recording's `camera_info`).
    pub detector: Detector,
    /// How views are merged.
    pub fusion: FusionParams,
    /// Largest stamp difference of a colour/depth pair, seconds.
    pub pair_tolerance_s: f64,
    /// Keep half-size thumbnails of (at most about 48, evenly spread) frames for
    /// [`contact_sheet`].
    pub thumbnails: bool,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            rgb_topic: None,
            depth_topic: None,
            odom_topic: None,
            fruit: None,
            detector: Detector::default(),
            fusion: FusionParams::default(),
            pair_tolerance_s: 0.02,
            thumbnails: false,
        }
    }
}

/// One counted colour/depth pair.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayFrame {
    /// The colour image's stamp, seconds.
    pub t_s: f64,
    /// Depth stamp minus colour stamp, milliseconds.
    pub depth_offset_ms: f64,
    /// Fruit per counted species.
    pub counts: BTreeMap<&'static str, usize>,
    /// Every detection (optical-frame positions).
    pub detections: Vec<Detection>,
    /// The bed the camera looks at (with odometry).
    pub bed: Option<u8>,
    /// Its side, `west` or `east`.
    pub side: Option<&'static str>,
    /// Detections located in that bed.
    pub in_bed: usize,
    /// Each detection's position in the world, m (null where not located).
    pub world_m: Vec<Option<[f64; 3]>>,
    /// Whether each detection lies in the bed the frame looks at.
    pub detection_in_bed: Vec<bool>,
}

/// The fused count of one bed.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayBed {
    /// The bed.
    pub bed: u8,
    /// Distinct fruit.
    pub count: usize,
    /// Frames that looked at it.
    pub frames: usize,
    /// Views (detections in the bed over those frames).
    pub views: usize,
}

/// Where a damaged file stopped being readable.
#[derive(Debug, Clone, Serialize)]
pub struct Stopped {
    /// What went wrong.
    pub error: String,
    /// Messages read before.
    pub messages: u64,
    /// Bytes of the file read (the reader reads ahead by up to 1 MiB).
    pub bytes_read: u64,
    /// The file's size.
    pub file_bytes: u64,
}

impl std::fmt::Display for Stopped {
    /// `unreadable after N messages (about byte B of S): why`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unreadable after {} messages (about byte {} of {}): {}",
            self.messages, self.bytes_read, self.file_bytes, self.error
        )
    }
}

/// What `fruitcount replay` reports.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// The file.
    pub file: String,
    /// The colour topic.
    pub rgb_topic: String,
    /// The depth topic.
    pub depth_topic: String,
    /// The odometry topic, if any.
    pub odom_topic: Option<String>,
    /// The recording's mission (`/red/plants_beds`), if any.
    pub mission: Option<String>,
    /// The species counted.
    pub species: Vec<&'static str>,
    /// Where the intrinsics came from: a `camera_info` topic, or `default` (the ICUAS camera).
    pub camera_info: String,
    /// Where the camera mount came from: `/tf_static`, or `default` (the ICUAS airframe).
    pub camera_mount: String,
    /// Every counted pair, in time order.
    pub frames: Vec<ReplayFrame>,
    /// Colour images without a depth partner, and depth images without a colour one.
    pub unpaired: [usize; 2],
    /// Distinct fruit over the whole recording (with odometry).
    pub count: Option<usize>,
    /// Per bed (with odometry).
    pub per_bed: Vec<ReplayBed>,
    /// Frames without a pose or not looking at a bed (of the mission, when it is known).
    pub frames_not_located: usize,
    /// The count the recording itself reported on `/fruit_count`, if any.
    pub recorded_count: Option<i64>,
    /// Messages read.
    pub messages: u64,
    /// Set when the file could not be read to its end.
    pub stopped: Option<Stopped>,
    /// Thumbnails kept (with [`ReplayOptions::thumbnails`]), by frame index.
    #[serde(skip)]
    pub thumbnails: Vec<(usize, crate::figure::Thumbnail)>,
}

const COLOUR: [&str; 4] = ["rgb8", "bgr8", "rgba8", "bgra8"];
const DEPTH: [&str; 2] = ["32FC1", "16UC1"];

/// A colour image as packed RGB.
///
/// # Errors
/// [`Error::Usage`] for other encodings, or data shorter than its rows.
pub fn rgb_of(img: &Image, topic: &str) -> Result<Vec<u8>> {
    let (w, h) = (img.width as usize, img.height as usize);
    let (bpp, order) = colour_layout(img, topic)?;
    let rows = rows_of(img, topic, bpp)?;
    let mut out = Vec::with_capacity(w * h * 3);
    for row in rows {
        for px in row[..w * bpp].chunks_exact(bpp) {
            out.extend_from_slice(&[px[order[0]], px[order[1]], px[order[2]]]);
        }
    }
    Ok(out)
}

/// Bytes per pixel and where red, green and blue are, of a colour encoding.
fn colour_layout(img: &Image, topic: &str) -> Result<(usize, [usize; 3])> {
    Ok(match img.encoding.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        other => {
            return Err(Error::Usage(format!(
                "{topic}: unsupported colour encoding `{other}` (expected one of {})",
                COLOUR.join(", ")
            )));
        }
    })
}

/// A depth image in metres (NaN without a return).
///
/// # Errors
/// [`Error::Usage`] for other encodings, or data shorter than its rows.
pub fn depth_of(img: &Image, topic: &str) -> Result<Vec<f32>> {
    let w = img.width as usize;
    let big = img.is_bigendian != 0;
    let mut out = Vec::with_capacity(w * img.height as usize);
    match img.encoding.as_str() {
        "32FC1" => {
            for row in rows_of(img, topic, 4)? {
                for b in row[..w * 4].chunks_exact(4) {
                    let b = [b[0], b[1], b[2], b[3]];
                    let v = if big {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    };
                    out.push(if v.is_finite() && v > 0.0 {
                        v
                    } else {
                        f32::NAN
                    });
                }
            }
        }
        "16UC1" => {
            for row in rows_of(img, topic, 2)? {
                for b in row[..w * 2].chunks_exact(2) {
                    let b = [b[0], b[1]];
                    let mm = if big {
                        u16::from_be_bytes(b)
                    } else {
                        u16::from_le_bytes(b)
                    };
                    out.push(if mm == 0 {
                        f32::NAN
                    } else {
                        f32::from(mm) * 1e-3
                    });
                }
            }
        }
        other => {
            return Err(Error::Usage(format!(
                "{topic}: unsupported depth encoding `{other}` (expected 32FC1 metres or 16UC1 millimetres)"
            )));
        }
    }
    Ok(out)
}

/// A `sensor_msgs/msg/CompressedImage` as the raw image it encodes: colour (JPEG or PNG, as
/// `image_transport`'s `compressed`) becomes `rgb8`; `compressedDepth` (a 12-byte header, then a
/// 16-bit PNG) becomes `16UC1` millimetres, or for `32FC1` the metres its inverse-depth
/// quantisation (`depth = a / (v - b)`, 0: no return) encodes.
///
/// # Errors
/// [`Error::Usage`] for data that does not decode.
pub fn uncompress(c: &CompressedImage, topic: &str) -> Result<Image> {
    let bad = |what: String| {
        Error::Usage(format!(
            "{topic}: compressed image (`{}`): {what}",
            c.format
        ))
    };
    let raw = |width: u32, height: u32, encoding: &str, bpp: u32, data: Vec<u8>| Image {
        header: c.header.clone(),
        height,
        width,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: width * bpp,
        data: Bytes(data),
    };
    if c.format.contains("compressedDepth") {
        let d = &c.data.0;
        if d.len() < 12 {
            return Err(bad("shorter than its 12-byte header".into()));
        }
        let a = f32::from_le_bytes([d[4], d[5], d[6], d[7]]);
        let b = f32::from_le_bytes([d[8], d[9], d[10], d[11]]);
        let png = image::load_from_memory_with_format(&d[12..], image::ImageFormat::Png)
            .map_err(|e| bad(e.to_string()))?
            .into_luma16();
        let (w, h) = png.dimensions();
        if c.format.starts_with("32FC1") {
            let data = png
                .as_raw()
                .iter()
                .flat_map(|&v| {
                    let m = if v == 0 {
                        f32::NAN
                    } else {
                        a / (f32::from(v) - b)
                    };
                    m.to_le_bytes()
                })
                .collect();
            Ok(raw(w, h, "32FC1", 4, data))
        } else {
            let data = png.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect();
            Ok(raw(w, h, "16UC1", 2, data))
        }
    } else {
        let rgb = image::load_from_memory(&c.data.0)
            .map_err(|e| bad(e.to_string()))?
            .into_rgb8();
        let (w, h) = rgb.dimensions();
        Ok(raw(w, h, "rgb8", 3, rgb.into_raw()))
    }
}

fn rows_of<'a>(img: &'a Image, topic: &str, bpp: usize) -> Result<std::slice::ChunksExact<'a, u8>> {
    let (w, h) = (img.width as usize, img.height as usize);
    let step = img.step as usize;
    if w == 0 || h == 0 || step < w * bpp || img.data.0.len() < step * h {
        return Err(Error::Usage(format!(
            "{topic}: image {w}x{h} {} with step {step} holds {} bytes, expected {}",
            img.encoding,
            img.data.0.len(),
            (w * bpp).max(step) * h
        )));
    }
    Ok(img.data.0[..step * h].chunks_exact(step))
}

fn stamp_ns(img: &Image) -> u64 {
    img.header.stamp.nanos()
}

/// Pairs colour and depth images by stamp as they stream in (each topic in stamp order): a
/// colour image and a depth image are a pair when each is the other's nearest, within the
/// tolerance.
struct Pairer {
    colour: VecDeque<Image>,
    depth: VecDeque<Image>,
    tol_ns: u64,
    unpaired: [usize; 2],
    /// The stamp of the last colour image decided.
    last_colour: Option<u64>,
}

impl Pairer {
    fn drain(&mut self, at_end: bool) -> Vec<(Image, Image)> {
        let mut out = Vec::new();
        // An image still waiting after this many of its own kind has no partner coming
        // (bounds memory on a bag with only one of the two).
        const BACKLOG: usize = 64;
        while self.colour.len() > BACKLOG {
            self.colour.pop_front();
            self.unpaired[0] += 1;
        }
        while self.depth.len() > BACKLOG {
            self.depth.pop_front();
            self.unpaired[1] += 1;
        }
        while let Some(c) = self.colour.front() {
            let t = stamp_ns(c);
            while self
                .depth
                .front()
                .is_some_and(|d| stamp_ns(d) + self.tol_ns < t)
            {
                self.depth.pop_front();
                self.unpaired[1] += 1;
            }
            // c's nearest depth is known once a depth at or after it has arrived; whether a
            // later colour is nearer that depth, once the next colour has.
            let ready = at_end
                || (self.depth.back().is_some_and(|d| stamp_ns(d) >= t) && self.colour.len() >= 2);
            if !ready {
                break;
            }
            let best = self
                .depth
                .iter()
                .enumerate()
                .take_while(|(_, d)| stamp_ns(d) <= t + self.tol_ns)
                .min_by_key(|(_, d)| stamp_ns(d).abs_diff(t))
                .map(|(k, d)| (k, stamp_ns(d)));
            let next = self.colour.get(1).map(stamp_ns);
            // Mutual nearest: the depth is no nearer to the next colour (ties go to the
            // earlier) nor to the previous one.
            let mutual = best.filter(|&(_, d)| {
                let dt = d.abs_diff(t);
                next.is_none_or(|n| n.abs_diff(d) >= dt)
                    && self.last_colour.is_none_or(|p| p.abs_diff(d) > dt)
            });
            let Some(c) = self.colour.pop_front() else {
                break;
            };
            self.last_colour = Some(t);
            match mutual {
                Some((k, _)) => {
                    // Depths before it are nearer to c or earlier colours than to any later
                    // one: they have no partner left.
                    self.unpaired[1] += k;
                    self.depth.drain(..k);
                    if let Some(d) = self.depth.pop_front() {
                        out.push((c, d));
                    }
                }
                None => self.unpaired[0] += 1,
            }
        }
        if at_end {
            self.unpaired[1] += self.depth.len();
            self.depth.clear();
        }
        out
    }
}

fn isometry(t: &Transform) -> Isometry3<f64> {
    let r = &t.rotation;
    Isometry3::from_parts(
        Translation3::new(t.translation.x, t.translation.y, t.translation.z),
        UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn odom_isometry(o: &Odometry) -> Isometry3<f64> {
    let p = &o.pose.pose;
    Isometry3::from_parts(
        Translation3::new(p.position.x, p.position.y, p.position.z),
        UnitQuaternion::from_quaternion(Quaternion::new(
            p.orientation.w,
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
        )),
    )
}

/// A pose at a stamp, ns.
type Stamped = (u64, Isometry3<f64>);

/// The pose at `t` from samples sorted by stamp: the last sample with exactly that stamp, else
/// the interpolation of its neighbours (at most 0.5 s apart).
fn pose_at(samples: &[Stamped], t: u64) -> Option<Isometry3<f64>> {
    let k = samples.partition_point(|s| s.0 <= t);
    if k > 0 && samples[k - 1].0 == t {
        return Some(samples[k - 1].1);
    }
    let (a, b) = (samples.get(k.checked_sub(1)?)?, samples.get(k)?);
    if b.0 - a.0 > 500_000_000 {
        return None;
    }
    let s = (t - a.0) as f64 / (b.0 - a.0) as f64;
    Some(a.1.lerp_slerp(&b.1, s))
}

struct Counted {
    thumb: Option<crate::figure::Thumbnail>,
    /// The `camera_info` topic whose intrinsics were used (None: the default camera).
    camera_info: Option<String>,
    t_ns: u64,
    depth_offset_ns: i64,
    frame_id: String,
    count: vision::FrameCount,
}

/// The `camera_info` of a colour image: the one beside its topic (`…/image_raw` →
/// `…/camera_info`), else one in its optical frame.
fn camera_info_for<'a>(
    infos: &'a BTreeMap<String, CameraInfo>,
    rgb_topic: &str,
    frame_id: &str,
) -> Option<(&'a String, &'a CameraInfo)> {
    let beside = format!(
        "{}/camera_info",
        rgb_topic.rsplit_once('/').map_or("", |(dir, _)| dir)
    );
    infos
        .get_key_value(&beside)
        .or_else(|| infos.iter().find(|(_, i)| i.header.frame_id == frame_id))
}

/// The intrinsics of a `camera_info`, for the detector.
fn intrinsics_of_info(info: &CameraInfo) -> vision::Intrinsics {
    vision::Intrinsics {
        fx: info.k[0],
        fy: info.k[4],
        cx: info.k[2],
        cy: info.k[5],
    }
}

/// The message type of a channel's schema, `""` without one.
fn schema_of<'a>(m: &'a mcap::Message<'_>) -> &'a str {
    m.channel.schema.as_ref().map_or("", |s| s.name.as_str())
}

/// Replays `path`: counts every colour/depth pair, and with odometry the distinct fruit.
///
/// A file that cannot be read to its end yields the report of what was read, with
/// [`ReplayReport::stopped`] set; the caller decides whether that is an error.
///
/// # Errors
/// A missing file or one that is not MCAP; a topic that does not exist; no colour or no depth
/// images; unsupported encodings.
pub fn replay(path: &Path, options: &ReplayOptions) -> Result<ReplayReport> {
    let mut reader = BagReader::open(path)?;
    let tol_ns = nanos(options.pair_tolerance_s);
    let mut pairer = Pairer {
        colour: VecDeque::new(),
        depth: VecDeque::new(),
        tol_ns,
        unpaired: [0, 0],
        last_colour: None,
    };
    let mut rgb_topic = options.rgb_topic.clone();
    let mut depth_topic = options.depth_topic.clone();
    let mut infos: BTreeMap<String, CameraInfo> = BTreeMap::new();
    let mut odometry: BTreeMap<String, Vec<(u64, Isometry3<f64>, String)>> = BTreeMap::new();
    let mut statics: Vec<(String, String, Isometry3<f64>)> = Vec::new();
    let mut mission_text: Option<String> = None;
    let mut recorded_count = None;
    let mut counted: Vec<Counted> = Vec::new();
    let mut stopped = None;
    let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();

    // The species, once the mission is known (or at the first frame).
    let mut species: Option<Vec<Fruit>> = options.fruit.map(|f| vec![f]);
    let mut pending: Vec<(Image, Image)> = Vec::new();

    let count_batch = |pairs: Vec<(Image, Image)>,
                       species: &[Fruit],
                       infos: &BTreeMap<String, CameraInfo>,
                       rgb_topic: &str,
                       depth_topic: &str|
     -> Result<Vec<Counted>> {
        pairs
            .par_iter()
            .map(|(c, d)| -> Result<Counted> {
                if (c.width, c.height) != (d.width, d.height) {
                    return Err(Error::Usage(format!(
                        "colour {rgb_topic} is {}x{} but depth {depth_topic} is {}x{}: registered (aligned) depth is needed",
                        c.width, c.height, d.width, d.height
                    )));
                }
                let rgb = rgb_of(c, rgb_topic)?;
                let depth = depth_of(d, depth_topic)?;
                let (w, h) = (c.width as usize, c.height as usize);
                let info = camera_info_for(infos, rgb_topic, &c.header.frame_id);
                let camera = info.map(|(_, i)| i).map_or_else(
                        || {
                            // The ICUAS camera, scaled to the image.
                            let k = intrinsics_of(&Camera::default().intrinsics);
                            let s = w as f64 / 640.0;
                            vision::Intrinsics {
                                fx: k.fx * s,
                                fy: k.fy * s,
                                cx: k.cx * s,
                                cy: k.cy * h as f64 / 480.0,
                            }
                        },
                        intrinsics_of_info,
                    );
                let frame = Frame::new(RgbView::new(w, h, &rgb)?, Some(DepthView::new(w, h, &depth)?))?;
                let count = options
                    .detector
                    .with_camera(camera)
                    .count_species(&frame, species)?;
                Ok(Counted {
                    camera_info: info.map(|(t, _)| t.clone()),
                    thumb: options
                        .thumbnails
                        .then(|| crate::figure::Thumbnail::shrink(w, h, &rgb, 2)),
                    t_ns: stamp_ns(c),
                    depth_offset_ns: stamp_ns(d) as i64 - stamp_ns(c) as i64,
                    frame_id: c.header.frame_id.clone(),
                    count,
                })
            })
            .collect()
    };

    loop {
        let m = match reader.next_message() {
            Ok(Some(m)) => m,
            Ok(None) => break,
            Err(e) => {
                stopped = Some(Stopped {
                    error: e.to_string(),
                    messages: reader.messages_read(),
                    bytes_read: reader.bytes_read(),
                    file_bytes: reader.size(),
                });
                break;
            }
        };
        let topic = m.channel.topic.as_str();
        let index = {
            let n = per_topic.entry(topic.to_string()).or_insert(0);
            *n += 1;
            *n - 1
        };
        if m.channel.message_encoding != "cdr" {
            continue;
        }
        match schema_of(&m) {
            s if s == Image::NAME || s == CompressedImage::NAME => {
                let img: Image = if s == Image::NAME {
                    decode(&m, index)?
                } else {
                    let c: CompressedImage = decode(&m, index)?;
                    let is_depth = c.format.contains("compressedDepth");
                    let wanted = if is_depth { &depth_topic } else { &rgb_topic };
                    if wanted.as_deref().is_some_and(|t| t != topic) {
                        continue;
                    }
                    uncompress(&c, topic)?
                };
                let colour = COLOUR.contains(&img.encoding.as_str());
                let depth = DEPTH.contains(&img.encoding.as_str());
                if rgb_topic.is_none() && colour && depth_topic.as_deref() != Some(topic) {
                    rgb_topic = Some(topic.to_string());
                }
                if depth_topic.is_none() && depth && rgb_topic.as_deref() != Some(topic) {
                    depth_topic = Some(topic.to_string());
                }
                if rgb_topic.as_deref() == Some(topic) {
                    // Refuse unsupported encodings and short data at once (converted later).
                    let _rows = rows_of(&img, topic, colour_layout(&img, topic)?.0)?;
                    pairer.colour.push_back(img);
                } else if depth_topic.as_deref() == Some(topic) {
                    if !depth {
                        return Err(Error::Usage(format!(
                            "{topic}: unsupported depth encoding `{}` (expected 32FC1 metres or 16UC1 millimetres)",
                            img.encoding
                        )));
                    }
                    pairer.depth.push_back(img);
                }
            }
            s if s == CameraInfo::NAME => {
                infos.insert(topic.to_string(), decode(&m, index)?);
            }
            s if s == Odometry::NAME => {
                let o: Odometry = decode(&m, index)?;
                odometry.entry(topic.to_string()).or_default().push((
                    o.header.stamp.nanos(),
                    odom_isometry(&o),
                    o.child_frame_id,
                ));
            }
            s if s == TfMessage::NAME && topic == "/tf_static" => {
                let tf: TfMessage = decode(&m, index)?;
                for t in tf.transforms {
                    statics.push((t.header.frame_id, t.child_frame_id, isometry(&t.transform)));
                }
            }
            s if s == StringMsg::NAME && topic == record::MISSION_TOPIC => {
                let text: StringMsg = decode(&m, index)?;
                mission_text = Some(text.data);
            }
            s if s == Int32::NAME && topic == record::COUNT_TOPIC => {
                let c: Int32 = decode(&m, index)?;
                recorded_count = Some(i64::from(c.data));
            }
            _ => {}
        }
        pending.extend(pairer.drain(false));
        if pending.len() >= 8 {
            let sp = species.get_or_insert_with(|| species_of(mission_text.as_deref()));
            let (r, d) = (
                rgb_topic.clone().unwrap_or_default(),
                depth_topic.clone().unwrap_or_default(),
            );
            counted.extend(count_batch(
                std::mem::take(&mut pending),
                sp,
                &infos,
                &r,
                &d,
            )?);
            thin_thumbnails(&mut counted);
        }
    }
    pending.extend(pairer.drain(true));
    let species = species.unwrap_or_else(|| species_of(mission_text.as_deref()));
    let topics_seen = || {
        reader
            .channels()
            .map(|c| format!("{} ({})", c.topic, c.schema))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // A file that broke off before the images: that is the error to report.
    let exists = |t: &str| reader.channels().any(|c| c.topic == t);
    let seen = |t: &Option<String>| t.as_deref().is_some_and(exists);
    if let Some(s) = &stopped
        && !(seen(&rgb_topic) && seen(&depth_topic))
    {
        return Err(Error::Format {
            path: path.to_path_buf(),
            message: format!(
                "unreadable after {} messages (about byte {} of {}), before any colour and depth images: {}",
                s.messages, s.bytes_read, s.file_bytes, s.error
            ),
        });
    }
    for (what, topic) in [
        ("colour", &options.rgb_topic),
        ("depth", &options.depth_topic),
        ("odometry", &options.odom_topic),
    ] {
        if let Some(t) = topic
            && !exists(t)
        {
            return Err(Error::Usage(format!(
                "{}: no {what} topic `{t}`; the file has {}",
                path.display(),
                topics_seen()
            )));
        }
    }
    let Some(rgb_name) = rgb_topic.clone() else {
        return Err(Error::Usage(format!(
            "{}: no colour images (sensor_msgs/msg/Image in {}, or CompressedImage) in {} messages; the file has {}",
            path.display(),
            COLOUR.join("/"),
            reader.messages_read(),
            topics_seen()
        )));
    };
    let Some(depth_name) = depth_topic.clone() else {
        return Err(Error::Usage(format!(
            "{}: colour images on {rgb_name} but no depth images (sensor_msgs/msg/Image in 32FC1 or 16UC1, or compressedDepth); name the topic with --depth-topic",
            path.display()
        )));
    };
    counted.extend(count_batch(
        pending,
        &species,
        &infos,
        &rgb_name,
        &depth_name,
    )?);
    thin_thumbnails(&mut counted);
    counted.sort_by_key(|c| c.t_ns);

    // Odometry: the named topic, else the competition's, else the only one that is not truth.
    let odom_name = options.odom_topic.clone().or_else(|| {
        if odometry.contains_key(record::ODOM_TOPIC) {
            return Some(record::ODOM_TOPIC.to_string());
        }
        let mut names = odometry.keys().filter(|k| !k.contains("ground_truth"));
        match (names.next(), names.next()) {
            (Some(only), None) => Some(only.clone()),
            _ => None,
        }
    });
    let mission = mission_text
        .as_deref()
        .and_then(|t| MissionSpec::parse(t).ok());
    let greenhouse = Greenhouse::icuas24()?;
    let default_mount = Camera::default().body_from_camera();
    let mut camera_mount = "default".to_string();
    let mut frames: Vec<ReplayFrame> = Vec::with_capacity(counted.len());
    let mut views: BTreeMap<BedId, Vec<(usize, [f64; 3])>> = BTreeMap::new();
    let mut frames_per_bed: BTreeMap<BedId, usize> = BTreeMap::new();
    let mut not_located = 0;
    let samples: Option<(Vec<Stamped>, String)> =
        odom_name.as_ref().and_then(|n| odometry.get(n)).map(|s| {
            let mut v: Vec<Stamped> = s.iter().map(|x| (x.0, x.1)).collect();
            v.sort_by_key(|x| x.0); // stable: equal stamps keep file order
            (v, s.first().map(|x| x.2.clone()).unwrap_or_default())
        });
    let mut thumbnails = Vec::new();
    for (i, c) in counted.iter_mut().enumerate() {
        if let Some(t) = c.thumb.take() {
            thumbnails.push((i, t));
        }
        let n = c.count.fruits.len();
        let mut frame = ReplayFrame {
            t_s: c.t_ns as f64 * 1e-9,
            depth_offset_ms: c.depth_offset_ns as f64 * 1e-6,
            counts: species
                .iter()
                .map(|f| (f.name(), c.count.count(*f)))
                .collect(),
            detections: Vec::new(), // moved in below, once located
            bed: None,
            side: None,
            in_bed: 0,
            world_m: vec![None; n],
            detection_in_bed: vec![false; n],
        };
        let located = samples.as_ref().and_then(|(s, body)| {
            let world_from_body = pose_at(s, c.t_ns)?;
            let mount = statics
                .iter()
                .find(|(p, ch, _)| p == body && *ch == c.frame_id)
                .map(|(_, _, iso)| {
                    camera_mount = "/tf_static".into();
                    *iso
                })
                .unwrap_or(default_mount);
            let wfc = world_from_body * mount;
            let (bed, side) = fusion::viewed_bed(&greenhouse, &wfc, 1.0)?;
            if mission.as_ref().is_some_and(|m| !m.beds.contains(&bed)) {
                return None;
            }
            Some((wfc, bed, side))
        });
        match located {
            Some((wfc, bed, side)) => {
                frame.bed = Some(bed.get());
                frame.side = Some(match side {
                    AisleSide::West => "west",
                    AisleSide::East => "east",
                });
                *frames_per_bed.entry(bed).or_insert(0) += 1;
                for (k, d) in c.count.fruits.iter().enumerate() {
                    let Some(p) = d.position_m else { continue };
                    let p = wfc * Point3::from(Vector3::from(p));
                    frame.world_m[k] = Some([p.x, p.y, p.z]);
                    if fusion::in_bed(&greenhouse, bed, &p, &options.fusion) {
                        frame.in_bed += 1;
                        frame.detection_in_bed[k] = true;
                        views.entry(bed).or_default().push((i, [p.x, p.y, p.z]));
                    }
                }
            }
            None => not_located += 1,
        }
        frame.detections = std::mem::take(&mut c.count.fruits);
        frames.push(frame);
    }
    let (count, per_bed) = if samples.is_some() {
        let mut beds: Vec<BedId> = frames_per_bed.keys().copied().collect();
        if let Some(m) = &mission {
            beds = m.beds.clone();
        }
        let per_bed: Vec<ReplayBed> = beds
            .iter()
            .map(|b| {
                let v = views.get(b).map_or(&[][..], Vec::as_slice);
                let groups = fusion::group_views(v, options.fusion.merge_radius_m);
                ReplayBed {
                    bed: b.get(),
                    count: groups.iter().copied().max().map_or(0, |m| m + 1),
                    frames: frames_per_bed.get(b).copied().unwrap_or(0),
                    views: v.len(),
                }
            })
            .collect();
        (Some(per_bed.iter().map(|b| b.count).sum()), per_bed)
    } else {
        (None, Vec::new())
    };
    let camera_info = counted
        .first()
        .and_then(|c| c.camera_info.clone())
        .unwrap_or_else(|| "default".into());
    Ok(ReplayReport {
        file: path.display().to_string(),
        rgb_topic: rgb_name,
        depth_topic: depth_name,
        odom_topic: samples.as_ref().and(odom_name),
        mission: mission.map(|m| m.to_string()),
        species: species.iter().map(|f| f.name()).collect(),
        camera_info,
        camera_mount,
        frames,
        unpaired: pairer.unpaired,
        count,
        per_bed,
        frames_not_located: not_located,
        recorded_count,
        messages: reader.messages_read(),
        stopped,
        thumbnails,
    })
}

/// The most thumbnails kept; beyond, every other one is dropped.
const MAX_THUMBNAILS: usize = 48;

/// Keeps at most [`MAX_THUMBNAILS`] thumbnails, evenly spread over the frames so far.
fn thin_thumbnails(counted: &mut [Counted]) {
    loop {
        let kept: Vec<usize> = (0..counted.len())
            .filter(|&i| counted[i].thumb.is_some())
            .collect();
        if kept.len() <= MAX_THUMBNAILS {
            return;
        }
        for &i in kept.iter().skip(1).step_by(2) {
            counted[i].thumb = None;
        }
    }
}

/// The replay as a contact sheet (RGBA, width, height): every kept thumbnail with its
/// detections boxed (solid: in the bed the frame looks at, or every box without odometry;
/// dashed: not located, or outside that bed), a caption per frame and the count as title.
///
/// # Errors
/// [`Error::Usage`] without thumbnails; [`Error::Figure`].
pub fn contact_sheet(r: &ReplayReport) -> Result<(Vec<u8>, u32, u32)> {
    if r.thumbnails.is_empty() {
        return Err(Error::Usage(
            "no frames to draw (replay with thumbnails on, and at least one frame)".into(),
        ));
    }
    let colour = |f: Fruit| match f {
        Fruit::Tomato => "#ff2a2a",
        Fruit::Pepper => "#ffd400",
        Fruit::Eggplant => "#c040ff",
    };
    let tiles: Vec<crate::figure::Tile<'_>> = r
        .thumbnails
        .iter()
        .map(|(i, t)| {
            let f = &r.frames[*i];
            let n: usize = f.counts.values().sum();
            let place = match (f.bed, f.side) {
                (Some(b), Some(s)) => format!(" · bed {b} {s} · {} in bed", f.in_bed),
                _ => String::new(),
            };
            crate::figure::Tile {
                image: t,
                caption: format!("#{i} · {:.2} s · {n} found{place}", f.t_s),
                boxes: f
                    .detections
                    .iter()
                    .zip(&f.detection_in_bed)
                    .map(|(d, &inside)| {
                        let b = &d.bbox;
                        (
                            [b.x0 as f64, b.y0 as f64, b.x1 as f64, b.y1 as f64],
                            colour(d.fruit),
                            inside || r.count.is_none(),
                        )
                    })
                    .collect(),
            }
        })
        .collect();
    let shown = if tiles.len() < r.frames.len() {
        format!(", {} of {} frames shown", tiles.len(), r.frames.len())
    } else {
        String::new()
    };
    let count = match r.count {
        Some(c) => {
            let beds: Vec<String> = r
                .per_bed
                .iter()
                .map(|b| format!("bed {}: {}", b.bed, b.count))
                .collect();
            format!("count {c} ({})", beds.join(", "))
        }
        None => "no odometry: per-frame counts".into(),
    };
    let name = Path::new(&r.file)
        .file_name()
        .map_or(r.file.clone(), |n| n.to_string_lossy().into_owned());
    let mission = r
        .mission
        .as_ref()
        .map_or(String::new(), |m| format!(" · {m}"));
    let title = format!(
        "{name}{mission} · {} · {count}{shown}",
        r.species.join(", ")
    );
    crate::figure::contact_sheet(&title, &tiles, 3)
}

/// Writes [`contact_sheet`] as a PNG file (nothing when no frame was counted).
///
/// # Errors
/// As [`contact_sheet`]; [`Error::Io`] when the file cannot be written.
pub fn write_sheet(r: &ReplayReport, path: &Path) -> Result<()> {
    if r.frames.is_empty() {
        return Ok(());
    }
    let (rgba, w, h) = contact_sheet(r)?;
    crate::figure::write_rgba_png(path, &rgba, w, h)
}

/// The species of a `/red/plants_beds` text, else all.
fn species_of(mission: Option<&str>) -> Vec<Fruit> {
    mission
        .and_then(|t| MissionSpec::parse(t).ok())
        .map_or(Fruit::ALL.to_vec(), |m| {
            vec![crate::count::fruit_of(m.plant)]
        })
}

/// The human report of `fruitcount replay`.
pub fn text_report(r: &ReplayReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} frames ({} colour + {} depth){}",
        r.file,
        r.frames.len(),
        r.rgb_topic,
        r.depth_topic,
        r.mission
            .as_ref()
            .map_or(String::new(), |m| format!(", mission `{m}`"))
    );
    let _ = writeln!(
        s,
        "counting {}; camera from {}, mount from {}",
        r.species.join(", "),
        r.camera_info,
        r.camera_mount
    );
    let _ = writeln!(s, "      t (s)  fruit  bed  side  in bed");
    for f in &r.frames {
        let n: usize = f.counts.values().sum();
        let _ = writeln!(
            s,
            "  {:>9.3}  {:>5}  {:>3}  {:>4}  {:>6}",
            f.t_s,
            n,
            f.bed.map_or("-".into(), |b| b.to_string()),
            f.side.unwrap_or("-"),
            if f.bed.is_some() {
                f.in_bed.to_string()
            } else {
                "-".into()
            }
        );
    }
    if r.unpaired != [0, 0] {
        let _ = writeln!(
            s,
            "unpaired: {} colour, {} depth images",
            r.unpaired[0], r.unpaired[1]
        );
    }
    match (&r.count, &r.odom_topic) {
        (Some(c), Some(o)) => {
            let beds: Vec<String> = r
                .per_bed
                .iter()
                .map(|b| format!("{}: {}", b.bed, b.count))
                .collect();
            let _ = writeln!(
                s,
                "count: {c} distinct fruit (located with {o}; per bed {})",
                beds.join(", ")
            );
            if r.frames_not_located > 0 {
                let _ = writeln!(
                    s,
                    "  {} frames not located (no pose, or not looking at a bed of the mission)",
                    r.frames_not_located
                );
            }
        }
        _ => {
            let _ = writeln!(
                s,
                "count: no odometry, so views of one fruit in several frames cannot be merged; per-frame counts above"
            );
        }
    }
    if let Some(c) = r.recorded_count {
        let _ = writeln!(s, "the recording reported {c} on {}", record::COUNT_TOPIC);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use fruitcount_ros::msg::Header;
    use rand::{Rng, SeedableRng};

    fn img(ns: u64) -> Image {
        Image {
            header: Header::at(ns, "cam"),
            ..Image::default()
        }
    }

    fn pairer() -> Pairer {
        Pairer {
            colour: VecDeque::new(),
            depth: VecDeque::new(),
            tol_ns: 20_000_000,
            unpaired: [0, 0],
            last_colour: None,
        }
    }

    #[test]
    fn streaming_pairs_are_the_offline_pairs_and_mutual_nearest_ones() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200 {
            let mut colour = Vec::new();
            let mut depth = Vec::new();
            let mut t = 1_000_000_000u64;
            for _ in 0..rng.random_range(0..40) {
                t += rng.random_range(25_000_000..40_000_000);
                if rng.random_bool(0.9) {
                    colour.push(t);
                }
                if rng.random_bool(0.8) {
                    depth.push(t + rng.random_range(0..16_000_000) - 8_000_000);
                }
            }
            depth.sort_unstable();
            // Streaming: messages in stamp order, draining after each.
            let mut events: Vec<(u64, bool)> = colour
                .iter()
                .map(|&c| (c, true))
                .chain(depth.iter().map(|&d| (d, false)))
                .collect();
            events.sort_unstable();
            let mut s = pairer();
            let mut streamed = Vec::new();
            for (ns, is_colour) in events {
                if is_colour {
                    s.colour.push_back(img(ns));
                } else {
                    s.depth.push_back(img(ns));
                }
                streamed.extend(s.drain(false));
            }
            streamed.extend(s.drain(true));
            let key = |v: &[(Image, Image)]| -> Vec<(u64, u64)> {
                v.iter().map(|(c, d)| (stamp_ns(c), stamp_ns(d))).collect()
            };
            // Offline: everything first.
            let mut o = pairer();
            o.colour.extend(colour.iter().map(|&c| img(c)));
            o.depth.extend(depth.iter().map(|&d| img(d)));
            let offline = o.drain(true);
            assert_eq!(key(&streamed), key(&offline));
            assert_eq!(s.unpaired, o.unpaired);
            let pairs = key(&streamed);
            assert_eq!(pairs.len() + s.unpaired[0], colour.len());
            assert_eq!(pairs.len() + s.unpaired[1], depth.len());
            // Brute force: mutual nearest neighbours within the tolerance are always paired.
            let nearest = |x: u64, ys: &[u64]| ys.iter().copied().min_by_key(|y| y.abs_diff(x));
            for &c in &colour {
                if let Some(d) = nearest(c, &depth)
                    && d.abs_diff(c) <= 20_000_000
                    && nearest(d, &colour) == Some(c)
                {
                    assert!(pairs.contains(&(c, d)), "{c} {d} not paired: {pairs:?}");
                }
            }
        }
    }

    #[test]
    fn a_bag_with_colour_only_does_not_hold_every_image() {
        let mut p = pairer();
        for i in 0..1000u64 {
            p.colour.push_back(img(i * 33_000_000));
            assert!(p.drain(false).is_empty());
            assert!(p.colour.len() <= 64);
        }
        assert_eq!(p.unpaired[0], 1000 - 64);
    }
}
