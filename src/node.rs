//! `fruitcount node`: the live counter ([`crate::replay::LiveCounter`]) as a ROS 2 node over
//! DDS ([`fruitcount_ros::dds`]), with no ROS installation.
//!
//! # How it works
//!
//! 1. **Join.** One DDS participant in the domain (`--domain-id`, else `ROS_DOMAIN_ID`), on
//!    loopback only when `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` or `ROS_LOCALHOST_ONLY=1`.
//!    Its topics are ROS 2's, after `--remap from:=to` ([`NodeTopics`]).
//! 2. **Wait.** A `mio` poll wakes on any subscription's samples, or every 20 ms.
//! 3. **Feed.** Every sample taken goes to the counter: latched and slow topics first (the
//!    mission, `/tf_static`, camera infos, odometry, `/clock`), then images, then the trigger.
//!    A sample that does not decode is a throttled warning.
//! 4. **Publish** what the counter returns: detections per frame, markers per placed frame,
//!    the running count, and `/fruit_count` once the mission's bed faces are covered (or on
//!    `/fruit_count/trigger`).
//! 5. **Say** what it waits for every 5 s while it waits, and stop after `--duration`, once
//!    counted with `--exit-after-count`, or when asked (the stop flag, set by Ctrl-C).

use crate::error::{Error, Result, dds_error};
use crate::recording;
use crate::replay::{Level, LiveCounter, LiveInput, LiveOutput};
use crate::request::NodeJob;
use fruitcount_ros::dds::{Participant, Qos, Reader, Writer, mio1};
use fruitcount_ros::msg::{
    CameraInfo, Clock, CompressedImage, Detection2DArray, Empty, Image, Int32, MarkerArray,
    Odometry, StringMsg, TfMessage,
};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The node's topics, after remapping.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeTopics {
    /// Colour images (`sensor_msgs/msg/Image`); its `/compressed` form is read too.
    pub colour: String,
    /// Depth images registered to the colour camera; its `/compressedDepth` form is read too.
    pub depth: String,
    /// The colour camera's `sensor_msgs/msg/CameraInfo`.
    pub camera_info: String,
    /// `nav_msgs/msg/Odometry` of the UAV.
    pub odometry: String,
    /// The mission, `std_msgs/msg/String` (latched).
    pub mission: String,
    /// The camera mount and other fixed frames.
    pub tf_static: String,
    /// Simulated time (`rosgraph_msgs/msg/Clock`), with `use_sim_time`.
    pub clock: String,
    /// `std_msgs/msg/Empty`: publish the count now.
    pub trigger: String,
    /// Out: `vision_msgs/msg/Detection2DArray`, every frame.
    pub detections: String,
    /// Out: `visualization_msgs/msg/MarkerArray`, every placed frame.
    pub markers: String,
    /// Out: `std_msgs/msg/Int32`, the distinct fruit so far.
    pub running_count: String,
    /// Out: `std_msgs/msg/Int32` (latched), the count.
    pub count: String,
}

/// The names of the node's topics before remapping, in [`NodeTopics`]' order.
pub const TOPIC_NAMES: [&str; 12] = [
    recording::RGB_TOPIC,
    recording::DEPTH_TOPIC,
    "/red/camera/color/camera_info",
    recording::ODOM_TOPIC,
    recording::MISSION_TOPIC,
    "/tf_static",
    "/clock",
    "/fruit_count/trigger",
    "/fruit_detections",
    "/fruit_markers",
    "/fruit_count/running",
    recording::COUNT_TOPIC,
];

impl Default for NodeTopics {
    fn default() -> Self {
        let mut t = Self {
            colour: String::new(),
            depth: String::new(),
            camera_info: String::new(),
            odometry: String::new(),
            mission: String::new(),
            tf_static: String::new(),
            clock: String::new(),
            trigger: String::new(),
            detections: String::new(),
            markers: String::new(),
            running_count: String::new(),
            count: String::new(),
        };
        for (slot, name) in t.slots().into_iter().zip(TOPIC_NAMES) {
            *slot = name.to_string();
        }
        t
    }
}

impl NodeTopics {
    /// Every topic, in [`TOPIC_NAMES`]' order.
    pub(crate) fn slots(&mut self) -> [&mut String; 12] {
        [
            &mut self.colour,
            &mut self.depth,
            &mut self.camera_info,
            &mut self.odometry,
            &mut self.mission,
            &mut self.tf_static,
            &mut self.clock,
            &mut self.trigger,
            &mut self.detections,
            &mut self.markers,
            &mut self.running_count,
            &mut self.count,
        ]
    }
}

/// What a node did, when it stops.
#[derive(Debug, Clone, Serialize)]
pub struct NodeSummary {
    /// The mission counted.
    pub mission: Option<String>,
    /// Frames counted.
    pub frames: usize,
    /// Images taken without a partner, `[colour, depth]` (lost on the way, or not yet come
    /// at the stop): a colour image is counted with its depth.
    pub unpaired: [usize; 2],
    /// Colour images taken that did not count (they did not decode, or their pair did not).
    /// Every colour image taken is in `frames`, `unpaired[0]` or here.
    pub dropped: usize,
    /// The last count (running, or final).
    pub count: Option<i32>,
    /// Whether `/fruit_count` was published.
    pub published: bool,
    /// From taking a frame's last image to its detections published, ms: median.
    pub latency_median_ms: Option<f64>,
    /// The same, 95th percentile.
    pub latency_p95_ms: Option<f64>,
    /// Why it stopped.
    pub stopped: &'static str,
    /// The recording, with `--record`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<recording::RecordingSummary>,
}

/// What a running node has done so far, readable from another thread (Python's
/// `fruitcount.Node`).
#[derive(Debug, Default)]
pub struct NodeStatus {
    frames: AtomicUsize,
    /// The running count, or `i64::MIN` before the first.
    count: AtomicI64,
    published: AtomicBool,
    joined: AtomicBool,
}

impl NodeStatus {
    /// A status with nothing done.
    pub fn new() -> Self {
        Self {
            count: AtomicI64::new(i64::MIN),
            ..Self::default()
        }
    }

    /// Frames counted.
    pub fn frames(&self) -> usize {
        self.frames.load(Ordering::Relaxed)
    }

    /// The count so far (running, or final).
    pub fn count(&self) -> Option<i32> {
        i32::try_from(self.count.load(Ordering::Relaxed)).ok()
    }

    /// Whether `/fruit_count` has been published.
    pub fn published(&self) -> bool {
        self.published.load(Ordering::Relaxed)
    }

    /// Whether the node has joined the domain (its topics exist).
    pub fn joined(&self) -> bool {
        self.joined.load(Ordering::Relaxed)
    }

    fn update(&self, counter: &LiveCounter) {
        self.frames.store(counter.frames(), Ordering::Relaxed);
        self.count.store(
            counter.running_count().map_or(i64::MIN, i64::from),
            Ordering::Relaxed,
        );
        self.published
            .store(counter.final_sent(), Ordering::Relaxed);
    }
}

struct Subscriptions {
    colour: Reader<Image>,
    colour_compressed: Reader<CompressedImage>,
    depth: Option<(Reader<Image>, Reader<CompressedImage>)>,
    camera_info: Reader<CameraInfo>,
    odometry: Reader<Odometry>,
    mission: Reader<StringMsg>,
    tf_static: Reader<TfMessage>,
    clock: Reader<Clock>,
    trigger: Reader<Empty>,
}

struct Publications {
    detections: Writer<Detection2DArray>,
    markers: Writer<MarkerArray>,
    running: Writer<Int32>,
    count: Writer<Int32>,
}

impl Publications {
    /// Logs and publishes what the counter gave (recording what it sends), calling
    /// `sent_detections` after each detections message.
    fn send(
        &self,
        out: LiveOutput,
        rec: &mut Option<recording::LiveRecorder>,
        t_ns: u64,
        log: &mut dyn FnMut(Level, &str),
        sent_detections: &mut dyn FnMut(),
    ) -> Result<()> {
        for (level, line) in &out.log {
            log(*level, line);
        }
        for d in out.detections {
            recording::send(&self.detections, rec, t_ns, d)?;
            sent_detections();
        }
        for m in out.markers {
            recording::send(&self.markers, rec, t_ns, m)?;
        }
        if let Some(c) = out.running_count {
            recording::send(&self.running, rec, t_ns, Int32 { data: c })?;
        }
        if let Some(c) = out.fruit_count {
            recording::send(&self.count, rec, t_ns, Int32 { data: c })?;
        }
        Ok(())
    }
}

/// Runs the node until it is told to stop (`stop`), its duration is over, or (with
/// `exit_after_count`) the count is out. `status` follows what it does; `log` receives every
/// line to show.
///
/// # Errors
/// The participant, a subscription or a publication cannot be created (a bad domain id, no
/// sockets); a publication fails.
pub fn run(
    job: &NodeJob,
    stop: &AtomicBool,
    status: &NodeStatus,
    log: &mut dyn FnMut(Level, &str),
) -> Result<NodeSummary> {
    run_with(job, stop, status, log, None)
}

/// What another thread of the same run (the stack beside its counter) puts into the node's
/// recording: a message it sent or took, written at the node's time when it is taken from the
/// inbox.
pub(crate) type Note = Box<dyn FnOnce(&mut recording::LiveRecorder, u64) -> Result<()> + Send>;

/// [`run`], with the notes of `inbox` written into the recording (without a recording they
/// are dropped).
pub(crate) fn run_with(
    job: &NodeJob,
    stop: &AtomicBool,
    status: &NodeStatus,
    log: &mut dyn FnMut(Level, &str),
    inbox: Option<&std::sync::mpsc::Receiver<Note>>,
) -> Result<NodeSummary> {
    let (mut summary, done) = recording::LiveRecorder::around(job.record.as_deref(), |rec| {
        listen(job, stop, status, log, rec, inbox)
    })?;
    if let Some(d) = &done {
        log(Level::Info, &d.line());
    }
    summary.recording = done;
    Ok(summary)
}

/// Records the samples taken on `topic` (when recording) and passes them on.
fn recorded<M: fruitcount_ros::msg::RosMessage + 'static>(
    rec: &mut Option<recording::LiveRecorder>,
    topic: &str,
    t_ns: u64,
    samples: Vec<std::result::Result<M, String>>,
) -> Result<Vec<std::result::Result<M, String>>> {
    if let Some(r) = rec {
        for m in samples.iter().flatten() {
            r.put(topic, t_ns, m)?;
        }
    }
    Ok(samples)
}

/// Writes the notes waiting in `inbox` at `t_ns` (drops them without a recording).
fn take_notes(
    inbox: Option<&std::sync::mpsc::Receiver<Note>>,
    rec: &mut Option<recording::LiveRecorder>,
    t_ns: u64,
) -> Result<()> {
    for note in inbox.into_iter().flat_map(|i| i.try_iter()) {
        if let Some(r) = rec.as_mut() {
            note(r, t_ns)?;
        }
    }
    Ok(())
}

/// The node's loop (`run` around it keeps the recording).
fn listen(
    job: &NodeJob,
    stop: &AtomicBool,
    status: &NodeStatus,
    log: &mut dyn FnMut(Level, &str),
    rec: &mut Option<recording::LiveRecorder>,
    inbox: Option<&std::sync::mpsc::Receiver<Note>>,
) -> Result<NodeSummary> {
    let t = &job.topics;
    let p = Participant::new(&job.dds).map_err(dds_error)?;
    let mut subs = Subscriptions {
        colour: p.reader(&t.colour, Qos::SensorData).map_err(dds_error)?,
        colour_compressed: p
            .reader(&format!("{}/compressed", t.colour), Qos::SensorData)
            .map_err(dds_error)?,
        depth: match job.options.colour_only {
            true => None,
            false => Some((
                p.reader(&t.depth, Qos::SensorData).map_err(dds_error)?,
                p.reader(&format!("{}/compressedDepth", t.depth), Qos::SensorData)
                    .map_err(dds_error)?,
            )),
        },
        camera_info: p
            .reader(&t.camera_info, Qos::SensorData)
            .map_err(dds_error)?,
        // Every sample: a frame is placed by interpolating the odometry around its stamp.
        odometry: p
            .reader(&t.odometry, Qos::SensorStream)
            .map_err(dds_error)?,
        mission: p.reader(&t.mission, Qos::Latched).map_err(dds_error)?,
        tf_static: p.reader(&t.tf_static, Qos::Latched).map_err(dds_error)?,
        clock: p.reader(&t.clock, Qos::SensorData).map_err(dds_error)?,
        trigger: p.reader(&t.trigger, Qos::Reliable).map_err(dds_error)?,
    };
    let pubs = Publications {
        detections: p.writer(&t.detections, Qos::Reliable).map_err(dds_error)?,
        markers: p.writer(&t.markers, Qos::Reliable).map_err(dds_error)?,
        running: p
            .writer(&t.running_count, Qos::Reliable)
            .map_err(dds_error)?,
        count: p.writer(&t.count, Qos::Latched).map_err(dds_error)?,
    };
    let mut poll = mio1::Poll::new().map_err(Error::internal)?;
    {
        let r = poll.registry();
        let token = mio1::Token;
        subs.colour.register(r, token(0)).map_err(dds_error)?;
        subs.colour_compressed
            .register(r, token(1))
            .map_err(dds_error)?;
        if let Some((d, dc)) = subs.depth.as_mut() {
            d.register(r, token(2)).map_err(dds_error)?;
            dc.register(r, token(3)).map_err(dds_error)?;
        }
        subs.odometry.register(r, token(4)).map_err(dds_error)?;
        subs.mission.register(r, token(5)).map_err(dds_error)?;
        subs.trigger.register(r, token(6)).map_err(dds_error)?;
    }
    let mut counter = LiveCounter::new(job.options.clone(), &t.odometry, job.mission.clone())?;
    status.joined.store(true, Ordering::Relaxed);
    log(
        Level::Info,
        &format!(
            "node in {}: {} and {} in, {} out",
            job.dds,
            t.colour,
            if job.options.colour_only {
                "no depth"
            } else {
                t.depth.as_str()
            },
            t.count
        ),
    );
    if let Some(w) = p.warning() {
        log(Level::Warn, w);
    }
    let started = Instant::now();
    let sim_base = Instant::now();
    // The counter's clock: the sim time with `use_sim_time` (from `/clock`), else the wall's.
    let now_of = |sim_now: Option<Duration>| {
        if job.use_sim_time {
            sim_base + sim_now.unwrap_or_default()
        } else {
            Instant::now()
        }
    };
    let mut sim_now: Option<Duration> = None;
    let mut last_status = Instant::now();
    let mut latencies: Vec<f64> = Vec::new();
    let mut events = mio1::Events::with_capacity(64);
    let mut t_ns = 0u64;
    // Why it stops, once known: one more round is taken first, so that the partners of the
    // images taken, already on the way, are taken with them.
    let mut stopping: Option<&'static str> = None;
    let stopped = loop {
        if let Some(why) = stopping {
            break why;
        }
        stopping = if stop.load(Ordering::Relaxed) {
            Some("asked to stop")
        } else if job.duration.is_some_and(|d| started.elapsed() >= d) {
            Some("its duration is over")
        } else if job.exit_after_count && counter.final_sent() {
            Some("the count is out")
        } else {
            None
        };
        // Wakes on samples; the timeout drives the counter's timers.
        if let Err(e) = poll.poll(&mut events, Some(Duration::from_millis(20)))
            && e.kind() != std::io::ErrorKind::Interrupted
        {
            return Err(Error::internal(e));
        }
        let batch_start = Instant::now();
        let mut inputs: Vec<LiveInput> = Vec::new();
        let mut bad: Vec<String> = Vec::new();
        for c in subs.clock.take().into_iter().flatten() {
            sim_now = Some(Duration::from_nanos(c.clock.nanos()));
        }
        // A recording's time: the sim time with `use_sim_time`, else the wall clock's.
        t_ns = if job.use_sim_time {
            sim_now.unwrap_or_default().as_nanos() as u64
        } else {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64)
        };
        let mut take = |r: Vec<std::result::Result<LiveInput, String>>| {
            for x in r {
                match x {
                    Ok(i) => inputs.push(i),
                    Err(e) => bad.push(e),
                }
            }
        };
        take(wrap(
            recorded(rec, &t.mission, t_ns, subs.mission.take())?,
            |m| LiveInput::Mission(m.data),
        ));
        take(wrap(
            recorded(rec, &t.tf_static, t_ns, subs.tf_static.take())?,
            LiveInput::TfStatic,
        ));
        let info_topic = t.camera_info.clone();
        take(wrap(
            recorded(rec, &t.camera_info, t_ns, subs.camera_info.take())?,
            |m| LiveInput::CameraInfo(info_topic.clone(), Box::new(m)),
        ));
        take(wrap(
            recorded(rec, &t.odometry, t_ns, subs.odometry.take())?,
            |m| LiveInput::Odometry(Box::new(m)),
        ));
        let colour = t.colour.clone();
        let colour_frames = recorded(rec, &t.colour, t_ns, subs.colour.take())?;
        if let Some(r) = rec.as_mut() {
            for _ in colour_frames.iter().flatten() {
                r.frame();
            }
        }
        take(wrap(colour_frames, |m| LiveInput::Image(colour.clone(), m)));
        let compressed = recorded(
            rec,
            &format!("{}/compressed", t.colour),
            t_ns,
            subs.colour_compressed.take(),
        )?;
        if let Some(r) = rec.as_mut() {
            for _ in compressed.iter().flatten() {
                r.frame();
            }
        }
        take(wrap(compressed, |m| {
            LiveInput::Compressed(colour.clone(), m)
        }));
        if let Some((d, dc)) = subs.depth.as_mut() {
            let depth = t.depth.clone();
            take(wrap(recorded(rec, &t.depth, t_ns, d.take())?, |m| {
                LiveInput::Image(depth.clone(), m)
            }));
            take(wrap(
                recorded(
                    rec,
                    &format!("{}/compressedDepth", t.depth),
                    t_ns,
                    dc.take(),
                )?,
                |m| LiveInput::Compressed(depth.clone(), m),
            ));
        }
        take(wrap(subs.trigger.take(), |_| LiveInput::Trigger));
        for b in bad.iter().take(3) {
            log(Level::Warn, b);
        }
        let now = now_of(sim_now);
        let mut outs: Vec<LiveOutput> = inputs.into_iter().map(|i| counter.take(i, now)).collect();
        outs.push(counter.tick(now));
        for out in outs {
            pubs.send(out, rec, t_ns, log, &mut || {
                latencies.push(batch_start.elapsed().as_secs_f64() * 1e3);
            })?;
        }
        take_notes(inbox, rec, t_ns)?;
        status.update(&counter);
        if last_status.elapsed() >= Duration::from_secs(5) {
            last_status = Instant::now();
            let waiting = counter.waiting_for();
            if !waiting.is_empty() && !counter.final_sent() {
                log(Level::Info, &format!("waiting for {}", waiting.join("; ")));
            }
        }
    };
    // The images taken and not yet decided (a colour image waits for a later message to know
    // its depth) are counted before the summary: what was taken is what was counted.
    pubs.send(counter.finish(now_of(sim_now)), rec, t_ns, log, &mut || {})?;
    status.update(&counter);
    let [colour_left, depth_left] = counter.unpaired();
    if colour_left + depth_left + counter.dropped() > 0 {
        log(
            Level::Warn,
            &format!(
                "not counted: {colour_left} colour images without a depth image, {depth_left} depth images without a colour one, {} frames dropped",
                counter.dropped()
            ),
        );
    }
    // What was noted before the stop: the notes' senders are gone once the run that noted
    // them is over, and the stop comes after that.
    for note in inbox.into_iter().flat_map(|i| i.iter()) {
        if let Some(r) = rec.as_mut() {
            note(r, t_ns)?;
        }
    }
    latencies.sort_by(f64::total_cmp);
    let quantile = |q: f64| {
        (!latencies.is_empty())
            .then(|| latencies[((latencies.len() - 1) as f64 * q).round() as usize])
    };
    Ok(NodeSummary {
        mission: counter.mission().map(ToString::to_string),
        frames: counter.frames(),
        unpaired: counter.unpaired(),
        dropped: counter.dropped(),
        count: counter.running_count(),
        published: counter.final_sent(),
        latency_median_ms: quantile(0.5),
        latency_p95_ms: quantile(0.95),
        stopped,
        recording: None,
    })
}

fn wrap<M>(
    samples: Vec<std::result::Result<M, String>>,
    f: impl Fn(M) -> LiveInput,
) -> Vec<std::result::Result<LiveInput, String>> {
    samples.into_iter().map(|s| s.map(&f)).collect()
}
