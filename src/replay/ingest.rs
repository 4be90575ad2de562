//! Phases 1–2: the recording read message by message: images decoded and paired, the pairs
//! counted in batches as they come (so memory stays bounded), and what the later phases need
//! kept (camera infos, odometry, the static transforms, the mission, the recorded count).

use super::counted::{Counted, species_of, thin_thumbnails};
use super::decode::{
    COLOUR, DEPTH, colour_layout, depth_into, rgb_into, rows_of, schema_of, stamp_ns, uncompress,
};
use super::options::ReplayOptions;
use super::pair::Pairer;
use super::pose::{camera_info_for, intrinsics_of_info, isometry, odom_isometry};
use super::report::Stopped;
use crate::count::intrinsics_of;
use crate::recording::{self, nanos};
use crate::{Error, Result};
use fruitcount_ros::msg::{
    CameraInfo, CompressedImage, Image, Int32, Odometry, StringMsg, TfMessage,
};
use fruitcount_ros::{BagReader, RosMessage, bag::decode};
use fruitcount_sim::Camera;
use fruitcount_vision::{self as vision, DepthView, Frame, Fruit, RgbView};
use nalgebra::Isometry3;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Pairs counted together (in parallel) once this many are waiting.
const BATCH: usize = 8;

/// The odometry of one topic as read.
#[derive(Debug, Default)]
pub(super) struct OdometryLog {
    /// Stamp (ns) and pose, in file order.
    pub(super) samples: Vec<(u64, Isometry3<f64>)>,
    /// The first message's child frame (the body the poses are of).
    pub(super) body: String,
}

/// What has been read of a recording so far.
pub(super) struct Ingest<'o> {
    options: std::borrow::Cow<'o, ReplayOptions>,
    pairer: Pairer,
    pub(super) rgb_topic: Option<String>,
    pub(super) depth_topic: Option<String>,
    infos: BTreeMap<String, CameraInfo>,
    /// Per odometry topic: stamp, pose, child frame.
    pub(super) odometry: BTreeMap<String, OdometryLog>,
    /// Static transforms: parent, child, transform.
    pub(super) statics: Vec<(String, String, Isometry3<f64>)>,
    pub(super) mission_text: Option<String>,
    pub(super) recorded_count: Option<i64>,
    pub(super) counted: Vec<Counted>,
    pub(super) stopped: Option<Stopped>,
    per_topic: BTreeMap<String, u64>,
    /// The species, once the mission is known (or at the first batch).
    species: Option<Vec<Fruit>>,
    /// Colour images with their depth partner (None when counting colour only).
    pending: Vec<(Image, Option<Image>)>,
}

/// The topics counted, once every message has been read.
pub(super) struct Topics {
    pub(super) rgb: String,
    /// None when counting colour only.
    pub(super) depth: Option<String>,
}

impl<'o> Ingest<'o> {
    pub(super) fn new(options: impl Into<std::borrow::Cow<'o, ReplayOptions>>) -> Self {
        let options = options.into();
        Self {
            pairer: Pairer::new(nanos(options.pair_tolerance_s)),
            rgb_topic: options.rgb_topic.clone(),
            depth_topic: options.depth_topic.clone(),
            infos: BTreeMap::new(),
            odometry: BTreeMap::new(),
            statics: Vec::new(),
            mission_text: None,
            recorded_count: None,
            counted: Vec::new(),
            stopped: None,
            per_topic: BTreeMap::new(),
            species: options.fruit.map(|f| vec![f]),
            pending: Vec::new(),
            options,
        }
    }

    /// How it reads and counts.
    pub(super) fn options(&self) -> &ReplayOptions {
        &self.options
    }

    /// Colour and depth images that found no partner.
    pub(super) fn unpaired(&self) -> [usize; 2] {
        self.pairer.unpaired
    }

    /// Reads every message, to the end or to the first unreadable byte (then
    /// [`Ingest::stopped`] says where).
    ///
    /// # Errors
    /// A message that does not decode as its type; unsupported image encodings; colour and
    /// depth of different sizes.
    pub(super) fn read(&mut self, reader: &mut BagReader) -> Result<()> {
        loop {
            let m = match reader.next_message() {
                Ok(Some(m)) => m,
                Ok(None) => return Ok(()),
                Err(e) => {
                    // The report names the file once.
                    let text = e.to_string();
                    let named = format!("{}: ", reader.path().display());
                    self.stopped = Some(Stopped {
                        error: text
                            .strip_prefix(&named)
                            .map_or(text.clone(), str::to_string),
                        messages: reader.messages_read(),
                        bytes_read: reader.bytes_read(),
                        file_bytes: reader.size(),
                    });
                    return Ok(());
                }
            };
            self.take(&m)?;
            self.take_pairs(false);
            if self.pending.len() >= BATCH {
                self.count_pending()?;
            }
        }
    }

    /// One message.
    fn take(&mut self, m: &mcap::Message<'_>) -> Result<()> {
        let topic = m.channel.topic.as_str();
        let index = {
            let n = self.per_topic.entry(topic.to_string()).or_insert(0);
            *n += 1;
            *n - 1
        };
        if m.channel.message_encoding != "cdr" {
            return Ok(());
        }
        match schema_of(m) {
            s if s == Image::NAME => self.take_image(decode(m, index)?, topic)?,
            s if s == CompressedImage::NAME => self.take_compressed(&decode(m, index)?, topic)?,
            s if s == CameraInfo::NAME => self.take_camera_info(topic, decode(m, index)?),
            s if s == Odometry::NAME => self.take_odometry(topic, &decode(m, index)?),
            s if s == TfMessage::NAME && topic == "/tf_static" => {
                self.take_tf_static(decode(m, index)?);
            }
            s if s == StringMsg::NAME && topic == recording::MISSION_TOPIC => {
                let text: StringMsg = decode(m, index)?;
                self.mission_text = Some(text.data);
            }
            s if s == Int32::NAME && topic == recording::COUNT_TOPIC => {
                let c: Int32 = decode(m, index)?;
                self.recorded_count = Some(i64::from(c.data));
            }
            _ => {}
        }
        Ok(())
    }

    /// A compressed image (`compressedDepth` for the depth topic, else colour), if it is on a
    /// topic counted.
    pub(crate) fn take_compressed(&mut self, c: &CompressedImage, topic: &str) -> Result<()> {
        let wanted = if c.format.contains("compressedDepth") {
            &self.depth_topic
        } else {
            &self.rgb_topic
        };
        if wanted.as_deref().is_none_or(|t| t == topic) {
            self.take_image(uncompress(c, topic)?, topic)?;
        }
        Ok(())
    }

    /// A camera info, by topic (the last one of a topic is used).
    pub(crate) fn take_camera_info(&mut self, topic: &str, info: CameraInfo) {
        self.infos.insert(topic.to_string(), info);
    }

    /// An odometry sample.
    pub(crate) fn take_odometry(&mut self, topic: &str, o: &Odometry) {
        let log = self.odometry.entry(topic.to_string()).or_default();
        if log.samples.is_empty() {
            log.body = o.child_frame_id.clone();
        }
        log.samples.push((o.header.stamp.nanos(), odom_isometry(o)));
    }

    /// The static transforms of a `/tf_static` message.
    pub(crate) fn take_tf_static(&mut self, tf: TfMessage) {
        for t in tf.transforms {
            self.statics
                .push((t.header.frame_id, t.child_frame_id, isometry(&t.transform)));
        }
    }

    /// An image: the first colour and the first depth topic are the ones counted (unless
    /// named); their images queue for pairing.
    pub(crate) fn take_image(&mut self, img: Image, topic: &str) -> Result<()> {
        let colour = COLOUR.contains(&img.encoding.as_str());
        let depth = DEPTH.contains(&img.encoding.as_str());
        if self.rgb_topic.is_none() && colour && self.depth_topic.as_deref() != Some(topic) {
            self.rgb_topic = Some(topic.to_string());
        }
        if self.depth_topic.is_none() && depth && self.rgb_topic.as_deref() != Some(topic) {
            self.depth_topic = Some(topic.to_string());
        }
        if self.rgb_topic.as_deref() == Some(topic) {
            // Refuse unsupported encodings and short data at once (converted later).
            let _rows = rows_of(&img, topic, colour_layout(&img, topic)?.0)?;
            if self.options.colour_only {
                self.pending.push((img, None));
            } else {
                self.pairer.colour.push_back(img);
            }
        } else if self.depth_topic.as_deref() == Some(topic) && !self.options.colour_only {
            if !depth {
                return Err(Error::Usage(format!(
                    "{topic}: unsupported depth encoding `{}` (expected 32FC1 metres or 16UC1 millimetres)",
                    img.encoding
                )));
            }
            self.pairer.depth.push_back(img);
        }
        Ok(())
    }

    /// The pairs the pairer has decided, to be counted.
    fn take_pairs(&mut self, at_end: bool) {
        let pairs = self.pairer.drain(at_end);
        self.pending
            .extend(pairs.into_iter().map(|(c, d)| (c, Some(d))));
    }

    /// Counts the pairs waiting, each on its own (in parallel), with the species and topics
    /// known so far.
    fn count_waiting(&mut self) -> Vec<Result<Counted>> {
        let species = self
            .species
            .get_or_insert_with(|| species_of(self.mission_text.as_deref()));
        let (r, d) = (
            self.rgb_topic.clone().unwrap_or_default(),
            self.depth_topic.clone().unwrap_or_default(),
        );
        let pairs = std::mem::take(&mut self.pending);
        count_pairs(&pairs, species, &self.infos, &r, &d, &self.options)
    }

    /// Counts the pairs waiting.
    ///
    /// # Errors
    /// The first pair that does not count (a size mismatch, a bad camera info).
    fn count_pending(&mut self) -> Result<()> {
        let counted = self
            .count_waiting()
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        self.counted.extend(counted);
        thin_thumbnails(&mut self.counted);
        Ok(())
    }

    /// Live: counts every pair decided so far (at `at_end`, every image left waiting is
    /// decided), each on its own, appending what counted to [`Ingest::counted`] and
    /// returning the errors of those that did not (a size mismatch, a bad camera info).
    pub(super) fn count_each(&mut self, at_end: bool) -> Vec<Error> {
        self.take_pairs(at_end);
        if self.pending.is_empty() {
            return Vec::new();
        }
        let mut errors = Vec::new();
        for x in self.count_waiting() {
            match x {
                Ok(c) => self.counted.push(c),
                Err(e) => errors.push(e),
            }
        }
        errors
    }

    /// Live: the mission changed; frames from now on count its species.
    pub(super) fn set_mission(&mut self, text: &str) {
        self.mission_text = Some(text.to_string());
        if self.options.fruit.is_none() {
            self.species = None;
        }
    }

    /// The species counted now (the mission's, else every one).
    pub(super) fn species_now(&self) -> Vec<Fruit> {
        self.species
            .clone()
            .unwrap_or_else(|| species_of(self.mission_text.as_deref()))
    }

    /// After the last message: checks that the topics asked for exist and that there were
    /// colour and depth images, counts the last pairs, and sorts the frames by time.
    ///
    /// # Errors
    /// [`Error::Format`] for a file that broke off before its images; [`Error::Usage`] for a
    /// topic asked for that the file lacks, or no colour or no depth images.
    pub(super) fn finish(
        &mut self,
        path: &Path,
        reader: &BagReader,
    ) -> Result<(Topics, Vec<Fruit>)> {
        self.take_pairs(true);
        let species = self
            .species
            .take()
            .unwrap_or_else(|| species_of(self.mission_text.as_deref()));
        let topics = self.check_topics(path, reader)?;
        let pairs = std::mem::take(&mut self.pending);
        let counted = count_pairs(
            &pairs,
            &species,
            &self.infos,
            &topics.rgb,
            topics.depth.as_deref().unwrap_or_default(),
            &self.options,
        )
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
        self.counted.extend(counted);
        thin_thumbnails(&mut self.counted);
        self.counted.sort_by_key(|c| c.t_ns);
        Ok((topics, species))
    }

    fn check_topics(&self, path: &Path, reader: &BagReader) -> Result<Topics> {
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
        let colour_only = self.options.colour_only;
        if let Some(s) = &self.stopped
            && !(seen(&self.rgb_topic) && (colour_only || seen(&self.depth_topic)))
        {
            return Err(Error::Format {
                path: path.to_path_buf(),
                message: format!(
                    "unreadable after {} messages (about byte {} of {}), before any colour and depth images: {}",
                    s.messages, s.bytes_read, s.file_bytes, s.error
                ),
            });
        }
        let o = &*self.options;
        for (what, topic) in [
            ("colour", &o.rgb_topic),
            ("depth", &o.depth_topic),
            ("odometry", &o.odom_topic),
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
        let Some(rgb) = self.rgb_topic.clone() else {
            return Err(Error::Usage(format!(
                "{}: no colour images (sensor_msgs/msg/Image in {}, or CompressedImage) in {} messages; the file has {}",
                path.display(),
                COLOUR.join("/"),
                reader.messages_read(),
                topics_seen()
            )));
        };
        if colour_only {
            return Ok(Topics { rgb, depth: None });
        }
        let Some(depth) = self.depth_topic.clone() else {
            return Err(Error::Usage(format!(
                "{}: colour images on {rgb} but no depth images (sensor_msgs/msg/Image in 32FC1 or 16UC1, or compressedDepth); name the topic with --depth-topic, or count colour only with --no-depth",
                path.display()
            )));
        };
        Ok(Topics {
            rgb,
            depth: Some(depth),
        })
    }
}

/// Counts colour/depth pairs, each on its own: in parallel, but a single pair (the live case)
/// on this thread, as handing it to the pool costs a wake-up.
fn count_pairs(
    pairs: &[(Image, Option<Image>)],
    species: &[Fruit],
    infos: &BTreeMap<String, CameraInfo>,
    rgb_topic: &str,
    depth_topic: &str,
    options: &ReplayOptions,
) -> Vec<Result<Counted>> {
    let one = |(c, d): &(Image, Option<Image>)| {
        // Not `with_borrow_mut`: a pool thread waiting inside the detector's parallel loops
        // steals another pair's job, on this thread, while this one holds the buffers.
        fruitcount_vision::scratch::with_scratch(&FRAME_BUFFERS, |buffers| {
            count_pair(
                c,
                d.as_ref(),
                species,
                infos,
                rgb_topic,
                depth_topic,
                options,
                buffers,
            )
        })
    };
    if pairs.len() == 1 {
        pairs.iter().map(one).collect()
    } else {
        pairs.par_iter().map(one).collect()
    }
}

thread_local! {
    /// Each thread's frame buffers (colour, depth), kept from its last frame: a live stream of
    /// VGA pairs would otherwise fault in 2 MB of fresh pages a frame (about 1.5 ms of a 5 ms
    /// latency, measured on the node).
    static FRAME_BUFFERS: std::cell::RefCell<(Vec<u8>, Vec<f32>)> = const {
        std::cell::RefCell::new((Vec::new(), Vec::new()))
    };
}

/// Counts one pair (or a colour image alone) with the intrinsics of its `camera_info` (else
/// the ICUAS camera's, scaled to the image), the images decoded into `buffers`.
#[allow(clippy::too_many_arguments)]
fn count_pair(
    c: &Image,
    d: Option<&Image>,
    species: &[Fruit],
    infos: &BTreeMap<String, CameraInfo>,
    rgb_topic: &str,
    depth_topic: &str,
    options: &ReplayOptions,
    (rgb, depth_buf): &mut (Vec<u8>, Vec<f32>),
) -> Result<Counted> {
    if let Some(d) = d
        && (c.width, c.height) != (d.width, d.height)
    {
        return Err(Error::Usage(format!(
            "colour {rgb_topic} is {}x{} but depth {depth_topic} is {}x{}: registered (aligned) depth is needed",
            c.width, c.height, d.width, d.height
        )));
    }
    rgb_into(c, rgb_topic, rgb)?;
    let depth = match d {
        Some(d) => {
            depth_into(d, depth_topic, depth_buf)?;
            Some(&depth_buf[..])
        }
        None => None,
    };
    let rgb = &rgb[..];
    let (w, h) = (c.width as usize, c.height as usize);
    let info = camera_info_for(infos, rgb_topic, &c.header.frame_id);
    let camera = info.map(|(_, i)| i).map_or_else(
        || {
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
    if let Some((topic, _)) = info {
        camera
            .validate()
            .map_err(|e| Error::Usage(format!("camera info on {topic}: {e}")))?;
    }
    let depth = depth.map(|z| DepthView::new(w, h, z)).transpose()?;
    let frame = Frame::new(RgbView::new(w, h, rgb)?, depth)?;
    let count = options
        .detector
        .with_camera(camera)
        .count_species(&frame, species)?;
    Ok(Counted {
        camera_info: info.map(|(t, _)| t.clone()),
        thumb: options
            .thumbnails
            .then(|| crate::figure::Thumbnail::shrink(w, h, rgb, 2)),
        t_ns: stamp_ns(c),
        depth_offset_ns: d.map(|d| stamp_ns(d) as i64 - stamp_ns(c) as i64),
        frame_id: c.header.frame_id.clone(),
        count,
    })
}

/// `e`, naming `path` if it does not already (a message's problem, reported by topic): every
/// error of a replay names its file.
pub(super) fn in_file(e: Error, path: &Path) -> Error {
    let message = e.to_string();
    if message.contains(&path.display().to_string()) {
        e
    } else {
        Error::Format {
            path: path.to_path_buf(),
            message,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_counted_while_this_threads_buffers_are_held_gets_its_own() {
        // What a pool thread does when it steals a pair's job inside another's (a race seen
        // as "RefCell already borrowed" in tests/record.rs): here made deterministic.
        let (w, h) = (64u32, 48u32);
        let colour = Image {
            height: h,
            width: w,
            encoding: "rgb8".into(),
            step: 3 * w,
            data: fruitcount_ros::msg::Bytes(vec![40u8; (3 * w * h) as usize]),
            ..Image::default()
        };
        let pairs = [(colour, None)];
        let held = fruitcount_vision::scratch::with_scratch(&FRAME_BUFFERS, |outer| {
            outer.0.push(7);
            count_pairs(
                &pairs,
                &[Fruit::Tomato],
                &BTreeMap::new(),
                "/c",
                "/d",
                &ReplayOptions::default(),
            )
        });
        assert_eq!(held.len(), 1);
        let counted = held.into_iter().next().unwrap().unwrap();
        assert_eq!(counted.count.count(Fruit::Tomato), 0);
    }
}
