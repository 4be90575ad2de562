//! Counting fruit in ROS 2 recordings (MCAP) the project did not necessarily make: colour and
//! depth `sensor_msgs/msg/Image` paired by stamp, the detector on every pair, and — where the
//! recording has odometry — every fruit located in the world and the views of one fruit from
//! several frames merged into one.
//!
//! # How it works
//!
//! 1. **Decode** (`decode`): each image message becomes the detector's buffers (raw colour and
//!    depth encodings, JPEG/PNG and `compressedDepth` compressed images); unsupported
//!    encodings are refused at the first image.
//! 2. **Ingest** (`ingest`, `pair`): the file is read message by message; colour and depth
//!    images pair when each is the other's nearest stamp within the tolerance, and the pairs are
//!    counted in parallel batches of eight as they come, so memory stays bounded. Camera infos,
//!    odometry, `/tf_static`, the mission (`/red/plants_beds`) and the recorded count are kept.
//!    A damaged file stops the reading, not the replay: what was read is reported.
//! 3. **Locate** (`pose`, `locate`): each frame's camera pose is the odometry interpolated at
//!    its stamp times the mount (from `/tf_static`, else the ICUAS airframe's); the bed it looks
//!    at comes from its optical axis, and every fruit is placed in the world.
//! 4. **Fuse** (`locate`, [`crate::fusion`]): the views of one bed are grouped, frame-exclusive
//!    and nearest first, as the mission does: one group, one fruit.
//! 5. **Report** (`report`, `sheet`): per frame and per bed, as JSON or text, and a contact
//!    sheet of the frames with their detections boxed.

mod decode;
mod ingest;
mod locate;
mod pair;
mod pose;
mod report;
mod sheet;

pub use decode::{depth_of, rgb_of, uncompress};
pub use report::{ReplayBed, ReplayFrame, ReplayReport, Stopped, text_report};
pub use sheet::{contact_sheet, write_sheet};

use crate::Result;
use crate::fusion::FusionParams;
use crate::plan::MissionSpec;
use fruitcount_ros::BagReader;
use fruitcount_vision::{self as vision, Detector, Fruit};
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

/// One counted pair, before it is placed.
pub(super) struct Counted {
    pub(super) thumb: Option<crate::figure::Thumbnail>,
    /// The `camera_info` topic whose intrinsics were used (None: the default camera).
    pub(super) camera_info: Option<String>,
    pub(super) t_ns: u64,
    pub(super) depth_offset_ns: i64,
    pub(super) frame_id: String,
    pub(super) count: vision::FrameCount,
}

/// The species of a `/red/plants_beds` text, else all.
pub(super) fn species_of(mission: Option<&str>) -> Vec<Fruit> {
    mission
        .and_then(|t| MissionSpec::parse(t).ok())
        .map_or(Fruit::ALL.to_vec(), |m| {
            vec![crate::count::fruit_of(m.plant)]
        })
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
    let mut ingest = ingest::Ingest::new(options);
    ingest.read(&mut reader)?;
    let (topics, species) = ingest.finish(path, &reader)?;
    let odometry = locate::odometry(options.odom_topic.as_deref(), &ingest.odometry);
    let mission = ingest
        .mission_text
        .as_deref()
        .and_then(|t| MissionSpec::parse(t).ok());
    let located = locate::locate(
        &mut ingest.counted,
        &species,
        odometry.as_ref(),
        &ingest.statics,
        mission.as_ref(),
        &options.fusion,
    )?;
    let (count, per_bed) = match odometry {
        Some(_) => {
            let (count, per_bed) = located.fuse(mission.as_ref(), &options.fusion);
            (Some(count), per_bed)
        }
        None => (None, Vec::new()),
    };
    let camera_info = ingest
        .counted
        .first()
        .and_then(|c| c.camera_info.clone())
        .unwrap_or_else(|| "default".into());
    Ok(ReplayReport {
        file: path.display().to_string(),
        rgb_topic: topics.rgb,
        depth_topic: topics.depth,
        odom_topic: odometry.map(|o| o.topic),
        mission: mission.map(|m| m.to_string()),
        species: species.iter().map(|f| f.name()).collect(),
        camera_info,
        camera_mount: located.camera_mount,
        frames: located.frames,
        unpaired: ingest.unpaired(),
        count,
        per_bed,
        frames_not_located: located.not_located,
        recorded_count: ingest.recorded_count,
        messages: reader.messages_read(),
        stopped: ingest.stopped.take(),
        thumbnails: located.thumbnails,
    })
}
