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
//!    counted in parallel batches of eight as they come, so memory stays bounded. With
//!    `colour_only` every colour image is counted alone (the plant plane from the cards' width,
//!    [`crate::vision::PlaneSource::Card`]). Camera infos,
//!    odometry, `/tf_static`, the mission (`/red/plants_beds`) and the recorded count are kept.
//!    A damaged file stops the reading, not the replay: what was read is reported.
//! 3. **Locate** (`pose`, `locate`): each frame's camera pose is the odometry interpolated at
//!    its stamp times the mount (from `/tf_static`, else the ICUAS airframe's); the bed it looks
//!    at comes from its optical axis, and every fruit is placed in the world.
//! 4. **Fuse** (`locate`, [`crate::fusion`]): the views of one bed are grouped, frame-exclusive
//!    and nearest first, as the mission does: one group, one fruit.
//! 5. **Report** (`report`, `sheet`): per frame and per bed, as JSON or text, and a contact
//!    sheet of the frames with their detections boxed.
//!
//! Live (`live`, [`LiveCounter`]): the same phases fed one message at a time from a running
//! ROS 2 system (`fruitcount node`), with the count reported once the mission's bed faces are
//! covered.

mod counted;
mod decode;
mod ingest;
pub(crate) mod live;
mod locate;
mod options;
mod pair;
pub(crate) mod pose;
mod report;
mod sheet;

pub use decode::{depth_of, rgb_of, uncompress};
pub use live::{IDLE_FINAL, Level, LiveCounter, LiveInput, LiveOutput, PLACE_WAIT};
pub use options::ReplayOptions;
pub use report::{ReplayBed, ReplayFrame, ReplayReport, Stopped, text_report};
pub use sheet::{contact_sheet, write_sheet};

use crate::Result;
use crate::plan::MissionSpec;
use fruitcount_ros::BagReader;
use std::path::Path;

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
    let mut ingest = ingest::Ingest::new(std::borrow::Cow::Borrowed(options));
    ingest
        .read(&mut reader)
        .map_err(|e| ingest::in_file(e, path))?;
    let (topics, species) = ingest
        .finish(path, &reader)
        .map_err(|e| ingest::in_file(e, path))?;
    let odometry = locate::odometry(options.odom_topic.as_deref(), &mut ingest.odometry);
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
