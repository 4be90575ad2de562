//! `fruitcount sim --ros2`: the simulated greenhouse served over ROS 2 (DDS) the way the
//! competition served its Gazebo world, so that a team's own ROS 2 stack can fly in it.
//!
//! # How it works
//!
//! 1. **Join.** One DDS participant in the domain ([`fruitcount_ros::dds`]); the world's topics
//!    ([`SimTopics`], after `--remap`). At once, latched: the mission on `/red/plants_beds`,
//!    the camera mount on `/tf_static`.
//! 2. **Wait for a stack.** Sim time stays at 0, and the UAV hovers at the start at take-off
//!    height, until a publisher of a tracker input (`/red/tracker/input_pose` or
//!    `/red/tracker/input_trajectory`) is discovered. Then `/red/challenge_started` goes true
//!    (latched) and the referee's clock runs from 0.
//! 3. **Step.** Every control tick (50 Hz of sim time): the tracker inputs taken
//!    ([`tracker::Tracker`]: TOPP-RA at the organisers' limits from the current reference), the
//!    same estimator and controller as `mission` on the tracker's reference, then four
//!    200 Hz physics steps. The camera takes a frame at its rate (`--camera-hz`, the
//!    competition's 30 by default) at the UAV's true pose, with the camera profile's effects,
//!    while someone subscribes to an image topic; rendering runs in lockstep with sim time.
//! 4. **Publish.** Per tick: `/clock`, `/red/odometry`, `/tf` and `/red/tracker/status`. Per
//!    frame: colour, depth and their camera infos, one stamp.
//!    - With faults (`--faults`, `--fault`), the per-mission ones are drawn when the world opens,
//!      within the project's plan of the mission, and the simulator applies them (odometry
//!      frozen or jumping, gusts, a weak rotor); each frame draws its own, and goes out as the
//!      camera driver would hand it over (not at all, black, striped, half, without depth, or
//!      stale with its exposure's stamp; every stamp is off by the camera's clock offset).
//! 5. **Pace.** Sim time runs at `--rate` times the wall clock. When rendering cannot keep up,
//!    the sim runs slower than asked (as Gazebo's real-time factor drops), and says so.
//! 6. **Referee.** The first `/fruit_count` is the report; the run ends when the UAV is back
//!    within 0.2 m of the start after it, or is void (a crash, over a shelf unit, past the time
//!    limit). The score report goes out on `/referee/score` (latched, JSON) and in the log,
//!    and the sim exits a second later.

pub mod stack;
pub mod tracker;

use crate::error::{Error, Result, dds_error};
use crate::plan::{MissionSpec, TAKEOFF_HEIGHT_M};
use crate::recording::{
    self, LiveRecorder, RecordingSummary, body_tf, camera_info, image_msgs, mount_tf, nanos,
    odometry_msg, send,
};
use crate::replay::Level;
use crate::replay::live::Throttle;
use crate::request::SimJob;
use crate::score::Points;
use fruitcount_ros::RosMessage;
use fruitcount_ros::dds::{Participant, Qos, Reader, Writer};
use fruitcount_ros::msg::{
    Bool, CameraInfo, Clock, Image, Int32, MultiDofJointTrajectory, Odometry, PoseStamped,
    StringMsg, TfMessage, Time,
};
use fruitcount_sim::faults::{self, FaultEvent, FrameFault};
use fruitcount_sim::flight::Simulator;
use fruitcount_sim::{Motion, Reference, RenderOptions, Renderer, World};
use nalgebra::Point3;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tracker::{Status, Tracker};

/// The true state's topic in a recording (as in a mission's).
pub const TRUTH_TOPIC: &str = "/red/ground_truth/odometry";

/// The world's topics, after remapping.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimTopics {
    /// Out: colour images, `rgb8`.
    pub colour: String,
    /// Out: the colour camera's `CameraInfo`.
    pub colour_info: String,
    /// Out: depth images, `32FC1` metres, registered to the colour camera.
    pub depth: String,
    /// Out: the depth camera's `CameraInfo` (the colour camera's: the depth is registered).
    pub depth_info: String,
    /// Out: `nav_msgs/msg/Odometry` at 50 Hz.
    pub odometry: String,
    /// Out: the body's pose, `tf2_msgs/msg/TFMessage`.
    pub tf: String,
    /// Out: the camera mount (latched).
    pub tf_static: String,
    /// Out: sim time.
    pub clock: String,
    /// Out: the mission, `std_msgs/msg/String` (latched).
    pub mission: String,
    /// Out: `std_msgs/msg/Bool` (latched), true once the challenge runs.
    pub started: String,
    /// Out: the tracker's `ACCEPT` / `ACTIVE`, `std_msgs/msg/String`.
    pub status: String,
    /// Out: the score report, `std_msgs/msg/String` of JSON (latched).
    pub score: String,
    /// In: `geometry_msgs/msg/PoseStamped`, a point to fly to.
    pub input_pose: String,
    /// In: `trajectory_msgs/msg/MultiDOFJointTrajectory`, points to fly through.
    pub input_trajectory: String,
    /// In: `std_msgs/msg/Int32`, the team's count.
    pub count: String,
}

/// The names of the world's topics before remapping, in [`SimTopics`]' order.
pub const TOPIC_NAMES: [&str; 15] = [
    recording::RGB_TOPIC,
    "/red/camera/color/camera_info",
    recording::DEPTH_TOPIC,
    "/red/camera/depth/camera_info",
    recording::ODOM_TOPIC,
    "/tf",
    "/tf_static",
    "/clock",
    recording::MISSION_TOPIC,
    "/red/challenge_started",
    "/red/tracker/status",
    "/referee/score",
    "/red/tracker/input_pose",
    "/red/tracker/input_trajectory",
    recording::COUNT_TOPIC,
];

impl Default for SimTopics {
    fn default() -> Self {
        let mut t = Self {
            colour: String::new(),
            colour_info: String::new(),
            depth: String::new(),
            depth_info: String::new(),
            odometry: String::new(),
            tf: String::new(),
            tf_static: String::new(),
            clock: String::new(),
            mission: String::new(),
            started: String::new(),
            status: String::new(),
            score: String::new(),
            input_pose: String::new(),
            input_trajectory: String::new(),
            count: String::new(),
        };
        for (slot, name) in t.slots().into_iter().zip(TOPIC_NAMES) {
            *slot = name.to_string();
        }
        t
    }
}

impl SimTopics {
    /// Every topic, in [`TOPIC_NAMES`]' order.
    pub(crate) fn slots(&mut self) -> [&mut String; 15] {
        [
            &mut self.colour,
            &mut self.colour_info,
            &mut self.depth,
            &mut self.depth_info,
            &mut self.odometry,
            &mut self.tf,
            &mut self.tf_static,
            &mut self.clock,
            &mut self.mission,
            &mut self.started,
            &mut self.status,
            &mut self.score,
            &mut self.input_pose,
            &mut self.input_trajectory,
            &mut self.count,
        ]
    }
}

/// The referee's report of a run, as `/referee/score` carries it.
#[derive(Debug, Clone, Serialize)]
pub struct ScoreReport {
    /// The mission.
    pub mission: String,
    /// The count reported on `/fruit_count` (none: no report).
    pub counted: Option<i32>,
    /// The world's truth.
    pub truth: u32,
    /// Sim time from the start of the challenge to the end of the run, s.
    pub time_s: f64,
    /// 3-D distance flown, m.
    pub distance_m: f64,
    /// Collision events.
    pub collisions: usize,
    /// Whether the UAV came back to the start after the report.
    pub returned: bool,
    /// Why the run is void, if it is.
    pub void: Option<String>,
    /// The score.
    pub points: Points,
}

impl std::fmt::Display for ScoreReport {
    /// `counted 11 of 11 in 41.20 s over 63.98 m, 0 collisions: 173.72 points`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.counted {
            Some(c) => write!(f, "counted {c} of {}", self.truth)?,
            None => write!(f, "counted nothing of {}", self.truth)?,
        }
        write!(
            f,
            " in {:.2} s over {:.2} m, {} collisions",
            self.time_s, self.distance_m, self.collisions
        )?;
        if let Some(v) = &self.void {
            write!(f, ", void: {v}")?;
        }
        write!(f, ": {:.2} points", self.points.total)
    }
}

/// What a run of the world did, when it stops.
#[derive(Debug, Clone, Serialize)]
pub struct SimSummary {
    /// The mission served.
    pub mission: String,
    /// Sim time run, s.
    pub sim_time_s: f64,
    /// Wall time from the start of the challenge, s.
    pub wall_s: f64,
    /// Sim time per wall second, as achieved.
    pub real_time_factor: f64,
    /// Camera frames published.
    pub frames: usize,
    /// Tracker inputs accepted.
    pub commands: usize,
    /// The referee's report, when the run ended.
    pub score: Option<ScoreReport>,
    /// Why it stopped.
    pub stopped: &'static str,
    /// The recording, with `--record`.
    pub recording: Option<RecordingSummary>,
    /// The faults injected, with `--faults`/`--fault`.
    pub faults: Option<ServedFaults>,
}

/// The faults a served world injected.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ServedFaults {
    /// The per-mission faults, drawn when the world opens (times in sim seconds from the
    /// challenge's start).
    pub injected: Vec<FaultEvent>,
    /// Camera frames per fault kind (`frame_drop`, `depth_missing`, ...), of all frames taken.
    pub frames: std::collections::BTreeMap<&'static str, usize>,
}

/// A control tick's messages: `/clock`, odometry, `/tf` and the tracker's status (and, in a
/// recording, the true state).
fn publish_tick(
    pubs: &Publications,
    rec: &mut Option<LiveRecorder>,
    sim: &mut Simulator<'_>,
    status: Status,
) -> Result<()> {
    let odom = sim.odometry();
    let ns = nanos(odom.t_s);
    send(
        &pubs.clock,
        rec,
        ns,
        Clock {
            clock: Time::from_nanos(ns),
        },
    )?;
    send(&pubs.odometry, rec, ns, odometry_msg(&odom))?;
    send(&pubs.tf, rec, ns, body_tf(&odom))?;
    send(
        &pubs.status,
        rec,
        ns,
        StringMsg {
            data: status.word().into(),
        },
    )?;
    if let Some(r) = rec {
        r.put(TRUTH_TOPIC, ns, &odometry_msg(&sim.state()))?;
    }
    Ok(())
}

fn writer<M: RosMessage>(p: &Participant, topic: &str, qos: Qos) -> Result<Writer<M>> {
    p.writer(topic, qos).map_err(dds_error)
}

struct Publications {
    colour: Writer<Image>,
    colour_info: Writer<CameraInfo>,
    depth: Writer<Image>,
    depth_info: Writer<CameraInfo>,
    odometry: Writer<Odometry>,
    tf: Writer<TfMessage>,
    tf_static: Writer<TfMessage>,
    clock: Writer<Clock>,
    mission: Writer<StringMsg>,
    started: Writer<Bool>,
    status: Writer<StringMsg>,
    score: Writer<StringMsg>,
}

struct Subscriptions {
    pose: Reader<PoseStamped>,
    trajectory: Reader<MultiDofJointTrajectory>,
    count: Reader<Int32>,
}

/// Serves `job`'s world until the run ends, `stop` is set, or the job's wall duration is
/// over. `log` receives every line to show.
///
/// # Errors
/// The participant, a topic or a write fails (a bad domain, no sockets); the simulator
/// refuses the start (a bug).
pub fn run(
    job: &SimJob,
    stop: &AtomicBool,
    log: &mut dyn FnMut(Level, &str),
) -> Result<SimSummary> {
    let (mut summary, done) =
        LiveRecorder::around(job.record.as_deref(), |rec| serve(job, stop, log, rec))?;
    if let Some(d) = &done {
        log(Level::Info, &d.line());
    }
    summary.recording = done;
    Ok(summary)
}

fn serve(
    job: &SimJob,
    stop: &AtomicBool,
    log: &mut dyn FnMut(Level, &str),
    rec: &mut Option<LiveRecorder>,
) -> Result<SimSummary> {
    let t = &job.topics;
    let world: &World = &job.world;
    let spec: &MissionSpec = &job.spec;
    let p = Participant::new(&job.dds).map_err(dds_error)?;
    let pubs = Publications {
        colour: writer(&p, &t.colour, Qos::SensorData)?,
        colour_info: writer(&p, &t.colour_info, Qos::SensorData)?,
        depth: writer(&p, &t.depth, Qos::SensorData)?,
        depth_info: writer(&p, &t.depth_info, Qos::SensorData)?,
        // Deep on the writer's side too: the ticks after a rendered frame go out in a burst.
        odometry: writer(&p, &t.odometry, Qos::SensorStream)?,
        tf: writer(&p, &t.tf, Qos::Tf)?,
        tf_static: writer(&p, &t.tf_static, Qos::Latched)?,
        clock: writer(&p, &t.clock, Qos::SensorData)?,
        mission: writer(&p, &t.mission, Qos::Latched)?,
        started: writer(&p, &t.started, Qos::Latched)?,
        status: writer(&p, &t.status, Qos::Reliable)?,
        score: writer(&p, &t.score, Qos::Latched)?,
    };
    let mut subs = Subscriptions {
        pose: p.reader(&t.input_pose, Qos::Reliable).map_err(dds_error)?,
        trajectory: p
            .reader(&t.input_trajectory, Qos::Reliable)
            .map_err(dds_error)?,
        count: p.reader(&t.count, Qos::Reliable).map_err(dds_error)?,
    };
    let camera = job.camera.camera();
    let renderer = Renderer::new(world, camera.clone());
    renderer.warm_up();
    let s = world.greenhouse.start_position();
    let start = Point3::new(s.x, s.y, TAKEOFF_HEIGHT_M);
    let plan = job.faults.realise(job.seed, job.planned_s);
    let mut served_faults = (!job.faults.is_none()).then(|| ServedFaults {
        injected: plan.events.clone(),
        ..ServedFaults::default()
    });
    for e in &plan.events {
        log(
            Level::Info,
            &format!(
                "fault: {} at {:.1} s of sim time{}, size {}",
                e.kind.name(),
                e.t_s,
                if e.duration_s.is_finite() {
                    format!(" for {:.1} s", e.duration_s)
                } else {
                    " for the whole flight".into()
                },
                e.size
            ),
        );
    }
    let clock_offset_s = plan.clock_offset_s();
    let stale_lag_s = job.faults.frame_stale.lag_s;
    let mut sim =
        Simulator::new(&world.greenhouse, start, 0.0, job.flight)?.with_faults(plan.clone());
    let mut tracker = Tracker::new(Reference::hover(0.0, start.coords, 0.0));
    let substeps = job.flight.physics_hz / job.flight.control_hz;

    send(
        &pubs.mission,
        rec,
        0,
        StringMsg {
            data: spec.to_string(),
        },
    )?;
    send(&pubs.tf_static, rec, 0, mount_tf(&camera))?;
    send(&pubs.started, rec, 0, Bool { data: false })?;
    log(
        Level::Info,
        &format!(
            "world in {}: mission \"{spec}\", the UAV at ({:.1}, {:.1}, {:.1}); \
             waiting for a stack to publish on {} or {}",
            job.dds, start.x, start.y, start.z, t.input_pose, t.input_trajectory
        ),
    );
    if let Some(w) = p.warning() {
        log(Level::Warn, w);
    }

    let opened = Instant::now();
    let over = |since: Instant| job.duration.is_some_and(|d| since.elapsed() >= d);

    // 2. Wait for a stack, hovering at t = 0.
    let waited = loop {
        if stop.load(Ordering::Relaxed) {
            break Some("asked to stop");
        }
        if over(opened) {
            break Some("its duration is over");
        }
        if p.publishers(&t.input_pose) + p.publishers(&t.input_trajectory) > 0 {
            break None;
        }
        publish_tick(&pubs, rec, &mut sim, Status::Accept)?;
        std::thread::sleep(Duration::from_millis(100));
    };
    if let Some(stopped) = waited {
        return Ok(SimSummary {
            mission: spec.to_string(),
            sim_time_s: 0.0,
            wall_s: 0.0,
            real_time_factor: 0.0,
            frames: 0,
            commands: 0,
            score: None,
            stopped,
            recording: None,
            faults: served_faults,
        });
    }
    send(&pubs.started, rec, 0, Bool { data: true })?;
    log(
        Level::Info,
        &format!(
            "challenge started: a stack publishes on the tracker; sim time at {}× the wall clock",
            job.rate
        ),
    );

    // 3–6. Step, publish, pace, referee.
    let wall_start = Instant::now();
    let mut throttle = Throttle::default();
    let mut frames = 0usize;
    let mut taken = 0usize;
    let mut commands = 0usize;
    let mut counted: Option<i32> = None;
    let mut next_frame_s = 0.0f64;
    let frame_dt = if job.camera_hz > 0.0 {
        1.0 / job.camera_hz
    } else {
        f64::INFINITY
    };
    let mut watched = false;
    let mut watched_at: Option<Instant> = None;
    let mut last_say = Instant::now();
    let stopped = loop {
        if stop.load(Ordering::Relaxed) {
            break "asked to stop";
        }
        if over(opened) {
            break "its duration is over";
        }
        let now_s = sim.time_s();
        // Inputs.
        let now_ns = nanos(now_s);
        for m in subs.pose.take() {
            if let (Some(r), Ok(m)) = (rec.as_mut(), &m) {
                r.put(&t.input_pose, now_ns, m)?;
            }
            match m.and_then(|m| tracker::pose_point(&m)) {
                Ok(point) => match tracker.fly(now_s, &[point]) {
                    Ok(d) => {
                        commands += 1;
                        log(
                            Level::Info,
                            &format!(
                                "tracker: to ({:.2}, {:.2}, {:.2}) yaw {:.2} in {d:.2} s",
                                point.0[0], point.0[1], point.0[2], point.1
                            ),
                        );
                    }
                    Err(e) => throttle.warn("pose", &format!("{}: {e}", t.input_pose), log),
                },
                Err(e) => throttle.warn("pose", &format!("{}: {e}", t.input_pose), log),
            }
        }
        for m in subs.trajectory.take() {
            if let (Some(r), Ok(m)) = (rec.as_mut(), &m) {
                r.put(&t.input_trajectory, now_ns, m)?;
            }
            match m.and_then(|m| tracker::trajectory_points(&m)) {
                Ok(points) if points.is_empty() => {
                    tracker.stop(now_s);
                    log(Level::Info, "tracker: empty trajectory, holding");
                }
                Ok(points) => match tracker.fly(now_s, &points) {
                    Ok(d) => {
                        commands += 1;
                        log(
                            Level::Info,
                            &format!("tracker: {} points in {d:.2} s", points.len()),
                        );
                    }
                    Err(e) => {
                        throttle.warn("trajectory", &format!("{}: {e}", t.input_trajectory), log)
                    }
                },
                Err(e) => throttle.warn("trajectory", &format!("{}: {e}", t.input_trajectory), log),
            }
        }
        for m in subs.count.take() {
            if let (Some(r), Ok(m)) = (rec.as_mut(), &m) {
                r.put(&t.count, now_ns, m)?;
            }
            match m {
                Ok(c) if counted.is_none() => {
                    counted = Some(c.data);
                    sim.report(now_s);
                    log(
                        Level::Info,
                        &format!("referee: count {} reported at {now_s:.2} s", c.data),
                    );
                }
                Ok(c) => throttle.warn(
                    "count",
                    &format!(
                        "{}: {} ignored, the count {} was reported first",
                        t.count,
                        c.data,
                        counted.unwrap_or_default()
                    ),
                    log,
                ),
                Err(e) => throttle.warn("count", &format!("{}: {e}", t.count), log),
            }
        }
        // Control and physics; frames at the camera rate.
        let reference = tracker.at(now_s);
        sim.control(&reference);
        if watched_at.is_none_or(|at| at.elapsed() >= Duration::from_millis(500)) {
            watched = p.subscriptions(&t.colour) + p.subscriptions(&t.depth) > 0;
            watched_at = Some(Instant::now());
        }
        for _ in 0..substeps {
            let state = sim.step();
            if state.t_s + 1e-9 >= next_frame_s {
                next_frame_s += frame_dt;
                if watched {
                    // The camera's fault for this frame, as the in-process camera draws one per
                    // capture: a stale frame is the exposure of `lag_s` before, with its stamp.
                    let fault = plan.frame(taken);
                    taken += 1;
                    if let (Some(f), Some(served)) = (fault, served_faults.as_mut()) {
                        *served.frames.entry(f.kind().name()).or_default() += 1;
                    }
                    let exposed = if fault == Some(FrameFault::Stale) {
                        sim.truth_at(state.t_s - stale_lag_s)
                    } else {
                        state
                    };
                    let seed = job.seed.wrapping_mul(1_000_003).wrapping_add(frames as u64);
                    let options = RenderOptions {
                        seed,
                        ..RenderOptions::default()
                    };
                    let motion = Motion {
                        velocity: exposed.velocity,
                        angular_velocity_body: exposed.angular_velocity_body,
                    };
                    let rendered =
                        renderer.capture(&exposed.pose(), &motion, &options, &job.camera);
                    if let Some(frame) = faults::deliver(rendered, fault, seed) {
                        let ns = nanos((exposed.t_s + clock_offset_s).max(0.0));
                        let (rgb, depth) = image_msgs(&frame, ns);
                        let info = camera_info(&camera.intrinsics, ns);
                        send(&pubs.colour_info, rec, ns, info.clone())?;
                        send(&pubs.colour, rec, ns, rgb)?;
                        // A frame without depth goes out without it.
                        if !frame.depth.is_empty() {
                            send(&pubs.depth_info, rec, ns, info)?;
                            send(&pubs.depth, rec, ns, depth)?;
                        }
                        frames += 1;
                        if let Some(r) = rec {
                            r.frame();
                        }
                    }
                }
            }
        }
        let t_s = sim.time_s();
        let status = tracker.status(t_s);
        publish_tick(&pubs, rec, &mut sim, status)?;
        if sim.referee().finished() {
            break "the run ended";
        }
        // Pace: sim time at `rate` × the wall clock.
        let due = Duration::from_secs_f64(t_s / job.rate);
        let elapsed = wall_start.elapsed();
        if due > elapsed {
            std::thread::sleep(due - elapsed);
        }
        if last_say.elapsed() >= Duration::from_secs(5) {
            last_say = Instant::now();
            let rtf = t_s / wall_start.elapsed().as_secs_f64().max(1e-9);
            let s = sim.state();
            log(
                Level::Info,
                &format!(
                    "t = {t_s:.1} s, {rtf:.2}× real time{}; the UAV at ({:.2}, {:.2}, {:.2}), tracker {}; {frames} frames",
                    if rtf < 0.95 * job.rate {
                        format!(
                            " (asked {}×: rendering {:.0} Hz frames holds it back)",
                            job.rate, job.camera_hz
                        )
                    } else {
                        String::new()
                    },
                    s.position.x,
                    s.position.y,
                    s.position.z,
                    status.word()
                ),
            );
        }
    };
    let wall_s = wall_start.elapsed().as_secs_f64();
    let sim_time_s = sim.time_s();
    let score = sim.referee().finished().then(|| {
        let v = sim.referee().verdict();
        let truth = world.truth(spec.plant, &spec.beds).total;
        let void = v
            .void
            .map(|x| x.to_string())
            .or_else(|| (!v.returned).then(|| "the UAV did not return to the start".into()));
        let points = Points::new(
            counted.map_or(0, |c| usize::try_from(c).unwrap_or(0)),
            truth as usize,
            v.time_s,
            v.distance_m,
            v.collisions.len(),
            void.is_some(),
        );
        ScoreReport {
            mission: spec.to_string(),
            counted,
            truth,
            time_s: v.time_s,
            distance_m: v.distance_m,
            collisions: v.collisions.len(),
            returned: v.returned,
            void,
            points,
        }
    });
    if let Some(r) = &score {
        let json = serde_json::to_string(r).map_err(Error::internal)?;
        send(
            &pubs.score,
            rec,
            nanos(sim_time_s),
            StringMsg { data: json },
        )?;
        log(Level::Info, &format!("referee: {r}"));
        // Latched: late readers get it from the writer while it lives.
        std::thread::sleep(Duration::from_secs(1));
    }
    Ok(SimSummary {
        mission: spec.to_string(),
        sim_time_s,
        wall_s,
        real_time_factor: sim_time_s / wall_s.max(1e-9),
        frames,
        commands,
        score,
        stopped,
        recording: None,
        faults: served_faults,
    })
}
