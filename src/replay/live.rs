//! Live counting: the replay's phases fed one message at a time, as `fruitcount node` receives
//! them from a running ROS 2 system, and what such a system expects back.
//!
//! The same decoding, pairing ([`super::pair`]), counting, location and fusion as a replay;
//! what differs is when things happen:
//!
//! 1. A colour/depth pair is counted as soon as it is decided (at once when the two stamps are
//!    equal, as registered cameras and Gazebo stamp them), and its detections go out
//!    ([`LiveOutput::detections`]).
//! 2. A counted frame is placed once odometry at or after its stamp has arrived (or, without
//!    it, after [`PLACE_WAIT`]); its located fruit go out as markers, and the running count is
//!    the fusion of every view so far.
//! 3. The count is final when every face (both sides) of every mission bed has been seen and
//!    the camera has moved on (a later frame looks elsewhere, or none came for
//!    [`IDLE_FINAL`]), or when asked ([`LiveInput::Trigger`]).
//!
//! Nothing that arrives stops it: an image that cannot be used, a mission that does not parse
//! or a sample that does not decode is logged ([`LiveOutput::log`], at most once a second per
//! kind) and dropped.

use super::counted::Counted;
use super::ingest::Ingest;
use super::locate::{Located, Odometry};
use super::options::ReplayOptions;
use super::pose::odom_isometry;
use crate::plan::MissionSpec;
use crate::recording::{self, WORLD_FRAME, detections_msg, rgba, species_color};
use crate::{Error, Result};
use fruitcount_ros::msg::{
    self, CameraInfo, CompressedImage, Detection2DArray, Header, Image, Marker, MarkerArray, Pose,
    Quaternion, TfMessage,
};
use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

/// How long a counted frame waits for odometry at or after its stamp before it is placed with
/// what there is.
pub const PLACE_WAIT: Duration = Duration::from_millis(500);
/// How long without a new frame after the last bed face was covered before the count is final.
pub const IDLE_FINAL: Duration = Duration::from_secs(1);
/// How long without a new image before images still waiting for a partner are decided.
const IDLE_FLUSH: Duration = Duration::from_millis(300);
/// The same kind of warning at most this often.
const THROTTLE: Duration = Duration::from_secs(1);

/// Lines of one kind at most once per [`THROTTLE`] (the first at once).
#[derive(Debug, Default)]
pub(crate) struct Throttle(BTreeMap<String, Instant>);

impl Throttle {
    /// Whether a line of `kind` may be said at `now` (if so, it counts as said).
    pub(crate) fn due(&mut self, kind: &str, now: Instant) -> bool {
        let due = self
            .0
            .get(kind)
            .is_none_or(|t| now.duration_since(*t) >= THROTTLE);
        if due {
            self.0.insert(kind.to_string(), now);
        }
        due
    }

    /// Whether a line of `kind` was ever said.
    pub(crate) fn said(&self, kind: &str) -> bool {
        self.0.contains_key(kind)
    }

    /// Says `line` as a warning through `log` if a line of `kind` is due now.
    pub(crate) fn warn(&mut self, kind: &str, line: &str, log: &mut dyn FnMut(Level, &str)) {
        if self.due(kind, Instant::now()) {
            log(Level::Warn, line);
        }
    }
}

/// One message received, with the topic it came on.
#[derive(Debug, Clone)]
pub enum LiveInput {
    /// A raw image (colour or depth, by topic).
    Image(String, Image),
    /// A compressed image (`compressed`, `compressedDepth`).
    Compressed(String, CompressedImage),
    /// A camera's intrinsics.
    CameraInfo(String, Box<CameraInfo>),
    /// Where the UAV is.
    Odometry(Box<msg::Odometry>),
    /// The camera mount and other fixed frames.
    TfStatic(TfMessage),
    /// The mission text, `Tomato 2 3 8`.
    Mission(String),
    /// Publish the count now.
    Trigger,
}

/// How serious a log line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// What happened.
    Info,
    /// Something was dropped.
    Warn,
    /// Something the user must fix.
    Error,
}

impl Level {
    /// ROS 2's word for it in a log line: `INFO`, `WARN`, `ERROR`.
    pub fn word(self) -> &'static str {
        match self {
            Level::Info => "INFO",
            Level::Warn => "WARN",
            Level::Error => "ERROR",
        }
    }
}

/// What to publish after a message.
#[derive(Debug, Default)]
pub struct LiveOutput {
    /// One per frame counted.
    pub detections: Vec<Detection2DArray>,
    /// One per frame placed: its fruit in the world.
    pub markers: Vec<MarkerArray>,
    /// The distinct fruit so far, when it changed or a frame was placed.
    pub running_count: Option<i32>,
    /// The count to report (`/fruit_count`).
    pub fruit_count: Option<i32>,
    /// Lines for the log.
    pub log: Vec<(Level, String)>,
}

/// Counts a live stream.
pub struct LiveCounter {
    ingest: Ingest<'static>,
    odom_topic: String,
    odometry: Option<Odometry>,
    statics: Vec<(String, String, nalgebra::Isometry3<f64>)>,
    located: Located,
    /// The next counted frame to place, and when each waiting one was counted.
    next: usize,
    counted_at: Vec<Instant>,
    mission: Option<MissionSpec>,
    /// The mission was given, not taken from the topic.
    mission_given: bool,
    faces_seen: BTreeSet<(u8, &'static str)>,
    /// The face whose first sight completed the coverage.
    completing: Option<(u8, &'static str)>,
    per_bed: BTreeMap<u8, usize>,
    running: Option<i32>,
    final_sent: bool,
    last_image: Option<Instant>,
    last_placed: Option<Instant>,
    warned: Throttle,
    frames: usize,
    /// Colour images taken that did not count: they did not decode, or their pair did not.
    dropped: usize,
}

impl LiveCounter {
    /// A counter of the colour (and depth) topics of `options` (they must be named), with
    /// odometry on `odom_topic`, and the mission `mission` if given (else the first valid one
    /// received).
    ///
    /// # Errors
    /// Only if the greenhouse layout does not load.
    pub fn new(
        options: ReplayOptions,
        odom_topic: &str,
        mission: Option<MissionSpec>,
    ) -> Result<Self> {
        let mut ingest = Ingest::new(Cow::Owned(options));
        if let Some(m) = &mission {
            ingest.set_mission(&m.to_string());
        }
        Ok(Self {
            ingest,
            odom_topic: odom_topic.to_string(),
            odometry: None,
            statics: Vec::new(),
            located: Located::new()?,
            next: 0,
            counted_at: Vec::new(),
            mission_given: mission.is_some(),
            mission,
            faces_seen: BTreeSet::new(),
            completing: None,
            per_bed: BTreeMap::new(),
            running: None,
            final_sent: false,
            last_image: None,
            last_placed: None,
            warned: Throttle::default(),
            frames: 0,
            dropped: 0,
        })
    }

    /// The mission counted, if known.
    pub fn mission(&self) -> Option<&MissionSpec> {
        self.mission.as_ref()
    }

    /// Frames counted so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Images taken without a partner, colour and depth: a colour image is counted with its
    /// depth, so one whose depth never came (lost on the way, or not yet come at the stop) is
    /// not counted. Every colour image taken is counted, unpaired or dropped.
    pub fn unpaired(&self) -> [usize; 2] {
        self.ingest.unpaired()
    }

    /// Colour images taken that did not count: they did not decode, or their pair did not
    /// (a size mismatch, a bad camera info).
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    /// The running count, if a frame has been placed.
    pub fn running_count(&self) -> Option<i32> {
        self.running
    }

    /// Whether the final count has been published.
    pub fn final_sent(&self) -> bool {
        self.final_sent
    }

    /// What it is still waiting for, in words (empty when nothing).
    pub fn waiting_for(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.mission.is_none() {
            out.push(format!("a mission on {}", recording::MISSION_TOPIC));
        }
        if self.frames == 0 {
            out.push("colour and depth images".into());
        }
        if self.odometry.is_none() {
            out.push(format!("odometry on {}", self.odom_topic));
        }
        if let Some(m) = &self.mission {
            let missing: Vec<String> = m
                .beds
                .iter()
                .flat_map(|b| ["west", "east"].map(|s| (b.get(), s)))
                .filter(|f| !self.faces_seen.contains(f))
                .map(|(b, s)| format!("{b} {s}"))
                .collect();
            if !missing.is_empty() {
                out.push(format!("a sight of bed faces {}", missing.join(", ")));
            }
        }
        out
    }

    /// Whether every face of every mission bed has been seen in a placed frame (with odometry).
    fn covered(&self) -> bool {
        self.odometry.is_some()
            && self.mission.as_ref().is_some_and(|m| {
                m.beds.iter().all(|b| {
                    ["west", "east"]
                        .iter()
                        .all(|s| self.faces_seen.contains(&(b.get(), *s)))
                })
            })
    }

    /// Takes one message at `now`.
    pub fn take(&mut self, input: LiveInput, now: Instant) -> LiveOutput {
        let mut out = LiveOutput::default();
        match input {
            LiveInput::Image(topic, image) => {
                self.last_image = Some(now);
                if let Err(e) = self.ingest.take_image(image, &topic) {
                    self.drop_image(&mut out, &topic, now, &e);
                }
            }
            LiveInput::Compressed(topic, image) => {
                self.last_image = Some(now);
                if let Err(e) = self.ingest.take_compressed(&image, &topic) {
                    self.drop_image(&mut out, &topic, now, &e);
                }
            }
            LiveInput::CameraInfo(topic, info) => self.ingest.take_camera_info(&topic, *info),
            LiveInput::Odometry(o) => {
                let log = self
                    .odometry
                    .get_or_insert_with(|| Odometry::new(&self.odom_topic, &o.child_frame_id));
                log.push(o.header.stamp.nanos(), odom_isometry(&o));
            }
            LiveInput::TfStatic(tf) => {
                for t in tf.transforms {
                    self.statics.push((
                        t.header.frame_id,
                        t.child_frame_id,
                        super::pose::isometry(&t.transform),
                    ));
                }
            }
            LiveInput::Mission(text) => self.take_mission(&text, now, &mut out),
            LiveInput::Trigger => {
                let count = self.running.unwrap_or(0);
                out.log.push((
                    Level::Info,
                    format!(
                        "count requested: {count} (waiting for: {})",
                        self.waiting_list()
                    ),
                ));
                out.fruit_count = Some(count);
            }
        }
        self.step(now, false, &mut out);
        out
    }

    /// Time passing without a message: decides images left waiting, places frames whose
    /// odometry will not come, and finishes a covered mission.
    pub fn tick(&mut self, now: Instant) -> LiveOutput {
        let mut out = LiveOutput::default();
        let idle = self
            .last_image
            .is_some_and(|t| now.duration_since(t) >= IDLE_FLUSH);
        self.step(now, idle, &mut out);
        if self.completing.is_some()
            && !self.final_sent
            && self
                .last_placed
                .is_some_and(|t| now.duration_since(t) >= IDLE_FINAL)
        {
            self.send_final(&mut out, "no frame since");
        }
        out
    }

    /// The stop, at `now`: the images taken and not yet decided (waiting for a later message
    /// to pair them) are decided, and what can be placed is placed, so that what the node
    /// took is what it counted.
    pub fn finish(&mut self, now: Instant) -> LiveOutput {
        let mut out = LiveOutput::default();
        self.step(now, true, &mut out);
        out
    }

    fn waiting_list(&self) -> String {
        let w = self.waiting_for();
        if w.is_empty() {
            "nothing".into()
        } else {
            w.join("; ")
        }
    }

    /// An image of `topic` that did not decode: a colour one is a frame dropped.
    fn drop_image(&mut self, out: &mut LiveOutput, topic: &str, now: Instant, e: &Error) {
        if self.ingest.options().rgb_topic.as_deref() == Some(topic) {
            self.dropped += 1;
        }
        self.warn(out, topic, now, format!("image dropped: {e}"));
    }

    fn warn(&mut self, out: &mut LiveOutput, kind: &str, now: Instant, text: String) {
        if self.warned.due(kind, now) {
            out.log.push((Level::Warn, text));
        }
    }

    fn take_mission(&mut self, text: &str, now: Instant, out: &mut LiveOutput) {
        if self.mission_given {
            return;
        }
        match MissionSpec::parse(text) {
            Ok(m) if self.mission.as_ref() == Some(&m) => {}
            Ok(m) => {
                out.log.push((Level::Info, format!("mission: {m}")));
                self.ingest.set_mission(&m.to_string());
                // Views so far were counted for another mission (or none): start again.
                self.located.forget_views();
                self.faces_seen.clear();
                self.per_bed.clear();
                self.completing = None;
                self.final_sent = false;
                self.mission = Some(m);
            }
            Err(e) => {
                let text = format!(
                    "{}: `{text}` is not a mission ({e}); waiting for a valid one",
                    recording::MISSION_TOPIC
                );
                // The first is an error; repeats are throttled warnings.
                let level = if self.warned.said("mission") {
                    Level::Warn
                } else {
                    Level::Error
                };
                if self.warned.due("mission", now) {
                    out.log.push((level, text));
                }
            }
        }
    }

    /// Counts what is decided, then places what can be placed.
    fn step(&mut self, now: Instant, flush: bool, out: &mut LiveOutput) {
        let before = self.ingest.counted.len();
        for e in self.ingest.count_each(flush) {
            self.dropped += 1;
            self.warn(out, "count", now, format!("frame dropped: {e}"));
        }
        for k in before..self.ingest.counted.len() {
            self.frames += 1;
            self.counted_at.push(now);
            let c = &self.ingest.counted[k];
            let header = Header::at(c.t_ns, &c.frame_id);
            out.detections.push(detections_msg(
                &c.count.fruits,
                &format!("frame {}", self.frames),
                &header,
            ));
        }
        while self.next < self.ingest.counted.len() {
            let t_ns = self.ingest.counted[self.next].t_ns;
            let odometry_after = self
                .odometry
                .as_ref()
                .and_then(Odometry::latest_ns)
                .is_some_and(|t| t >= t_ns);
            let waited = now.duration_since(self.counted_at[self.next]) >= PLACE_WAIT;
            if !(odometry_after || waited) {
                break;
            }
            if !odometry_after {
                let what = format!(
                    "frame at {:.3} s placed without odometry after it on {}",
                    t_ns as f64 * 1e-9,
                    self.odom_topic
                );
                self.warn(out, "odometry", now, what);
            }
            self.place(now, out);
        }
        // What is placed is no longer needed, but its stamp for the odometry's trimming.
        if let (Some(o), Some(c)) = (self.odometry.as_mut(), self.ingest.counted.get(self.next)) {
            o.forget_before(c.t_ns.saturating_sub(1_000_000_000));
        }
    }

    fn place(&mut self, now: Instant, out: &mut LiveOutput) {
        let species = self.ingest.species_now();
        let fusion = self.ingest.options().fusion;
        let index = self.next;
        self.next += 1;
        let mut c: Counted =
            std::mem::replace(&mut self.ingest.counted[index], Counted::placeholder());
        self.located.add(
            &mut c,
            &species,
            self.odometry.as_ref(),
            &self.statics,
            self.mission.as_ref(),
            &fusion,
        );
        self.last_placed = Some(now);
        let Some(frame) = self.located.frames.last_mut() else {
            return;
        };
        out.markers.push(markers_of(frame, index, c.t_ns));
        // Keep the frame's summary, not its detections.
        frame.detections = Vec::new();
        frame.world_m = Vec::new();
        frame.detection_in_bed = Vec::new();
        let face = frame.bed.zip(frame.side);
        if let Some((bed, side)) = face {
            if let Ok(id) = fruitcount_sim::BedId::new(i64::from(bed)) {
                self.per_bed
                    .insert(bed, self.located.bed_count(id, &fusion));
            }
            if self
                .mission
                .as_ref()
                .is_some_and(|m| m.beds.iter().any(|b| b.get() == bed))
                && self.faces_seen.insert((bed, side))
            {
                out.log
                    .push((Level::Info, format!("bed {bed} {side} seen")));
            }
        }
        let count: usize = match &self.mission {
            Some(m) => m
                .beds
                .iter()
                .map(|b| self.per_bed.get(&b.get()).copied().unwrap_or(0))
                .sum(),
            None => self.per_bed.values().sum(),
        };
        let count = i32::try_from(count).unwrap_or(i32::MAX);
        self.running = Some(count);
        out.running_count = Some(count);
        if self.final_sent {
            return;
        }
        match self.completing {
            Some(done) if face != Some(done) => self.send_final(out, "the camera left"),
            Some(_) => {}
            None => {
                if self.covered() {
                    self.completing = face;
                }
            }
        }
    }

    fn send_final(&mut self, out: &mut LiveOutput, why: &str) {
        let count = self.running.unwrap_or(0);
        self.final_sent = true;
        let (bed, side) = self.completing.unwrap_or((0, ""));
        out.log.push((
            Level::Info,
            format!(
                "every mission bed face seen ({why} bed {bed} {side}): {count} fruit on {}",
                recording::COUNT_TOPIC
            ),
        ));
        out.fruit_count = Some(count);
    }
}

/// A placed frame's fruit as markers: in the bed it looks at (species colour) or outside it
/// (small, grey).
fn markers_of(frame: &super::ReplayFrame, index: usize, t_ns: u64) -> MarkerArray {
    let header = Header::at(t_ns, WORLD_FRAME);
    let markers = frame
        .detections
        .iter()
        .zip(&frame.world_m)
        .zip(&frame.detection_in_bed)
        .enumerate()
        .filter_map(|(k, ((d, w), &in_bed))| {
            let w = (*w)?;
            let (ns, size, color) = if in_bed {
                ("in_bed", 0.1, species_color(d.fruit, 1.0))
            } else {
                ("outside_bed", 0.05, rgba(0.5, 0.5, 0.5, 0.6))
            };
            Some(Marker {
                header: header.clone(),
                ns: ns.into(),
                id: i32::try_from(index * 1000 + k).unwrap_or(i32::MAX),
                marker_type: 2,
                pose: Pose {
                    position: msg::Point {
                        x: w[0],
                        y: w[1],
                        z: w[2],
                    },
                    orientation: Quaternion::IDENTITY,
                },
                scale: msg::Vector3 {
                    x: size,
                    y: size,
                    z: size,
                },
                color,
                text: format!("frame {} {}", index + 1, d.fruit.name()),
                ..Default::default()
            })
        })
        .collect();
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fruitcount_ros::msg::{Bytes, Image};

    fn image(t_ns: u64, encoding: &str, (w, h): (u32, u32), bytes_per: u32) -> Image {
        Image {
            header: Header::at(t_ns, "camera"),
            height: h,
            width: w,
            encoding: encoding.into(),
            step: bytes_per * w,
            data: Bytes(vec![40u8; (bytes_per * w * h) as usize]),
            ..Image::default()
        }
    }

    #[test]
    fn every_colour_image_taken_is_counted_unpaired_or_dropped() {
        let options = ReplayOptions {
            rgb_topic: Some("/c".into()),
            depth_topic: Some("/d".into()),
            ..ReplayOptions::default()
        };
        let mut counter = LiveCounter::new(options, "/odom", None).unwrap();
        let now = Instant::now();
        let size = (32, 24);
        let mut colours = 0;
        for k in 0..10u64 {
            let t = 1_000_000_000 + k * 100_000_000;
            counter.take(
                LiveInput::Image("/c".into(), image(t, "rgb8", size, 3)),
                now,
            );
            colours += 1;
            match k {
                // Lost on the way; the last one (9) is still to come at the stop.
                2 | 5 | 9 => {}
                // A depth image of another size: the pair does not count.
                7 => {
                    let d = image(t, "32FC1", (16, 12), 4);
                    counter.take(LiveInput::Image("/d".into(), d), now);
                }
                _ => {
                    let d = image(t, "32FC1", size, 4);
                    counter.take(LiveInput::Image("/d".into(), d), now);
                }
            }
        }
        // Short of its data: refused when taken.
        let mut short = image(2_500_000_000, "rgb8", size, 3);
        short.data.0.truncate(100);
        counter.take(LiveInput::Image("/c".into(), short), now);
        colours += 1;
        // A depth image alone, at the end.
        let d = image(3_000_000_000, "32FC1", size, 4);
        counter.take(LiveInput::Image("/d".into(), d), now);
        counter.finish(now);
        assert_eq!(
            (counter.frames(), counter.unpaired(), counter.dropped()),
            (6, [3, 1], 2)
        );
        assert_eq!(
            counter.frames() + counter.unpaired()[0] + counter.dropped(),
            colours
        );
    }
}
