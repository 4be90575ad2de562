//! `fruitcount mission --ros2`: the project's own strategy as a ROS 2 stack, a client of
//! `fruitcount sim --ros2` (or of any world that speaks the competition's topics).
//!
//! # How it works
//!
//! 1. **Count.** The live counter runs beside the flight as `fruitcount node` does
//!    ([`crate::node::run`], on its own participant and thread, on sim time): it reads the
//!    camera and the odometry, and publishes `/fruit_count` once every bed face of the mission
//!    is seen.
//! 2. **Mission.** From the command line, or else the first valid one on `/red/plants_beds`.
//! 3. **Plan.** The same plan as the in-process mission ([`crate::plan::plan_mission`]): two
//!    viewpoints per bed, the roadmap around the shelves, the TSP tour. Its path is cut at the
//!    viewpoints into legs.
//! 4. **Fly.** Each leg goes to the tracker as one `MultiDOFJointTrajectory`. The organisers'
//!    tracker times every input from rest to rest, so the UAV stops at each viewpoint (the
//!    in-process mission passes them as fast as the camera's exposure allows). At a viewpoint
//!    the stack waits until the odometry is on the view (the in-process pilot's check,
//!    [`view_error`]), then for two camera frames stamped after that, and flies on. The last leg is the way home.
//! 5. **Report.** At home, if the counter has not published yet (a face it did not see), the
//!    stack triggers it (`/fruit_count/trigger`), as a team's stack that decides for itself
//!    would. It then waits for the referee's score on `/referee/score`, when the world has one.

use crate::error::{Error, Result, dds_error};
use crate::mission::view_error;
use crate::node::{NodeSummary, Note};
use crate::plan::{MissionSpec, plan_mission};
use crate::replay::Level;
use crate::replay::pose::odom_isometry;
use crate::request::StackJob;
use fruitcount_planner::Plan;
use fruitcount_ros::dds::{Participant, Qos, Reader};
use fruitcount_ros::msg::{
    Bool, CameraInfo, Empty, Header, MultiDofJointTrajectory, MultiDofJointTrajectoryPoint,
    Odometry, Quaternion, StringMsg, Transform, Vector3,
};
use fruitcount_sim::{Greenhouse, Reference, UavState};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Sender, channel};
use std::time::{Duration, Instant};

/// The longest wait for the world to do one thing (discovery, a leg, a frame), wall s.
pub const WAIT_S: f64 = 120.0;

/// The stack's own topics before remapping (its counter's are [`crate::node::TOPIC_NAMES`]),
/// in [`StackTopics::slots`]' order.
pub const STACK_TOPIC_NAMES: [&str; 4] = [
    "/red/tracker/input_trajectory",
    "/red/tracker/status",
    "/red/challenge_started",
    "/referee/score",
];

/// The stack's own topics, after remapping.
#[derive(Debug, Clone, PartialEq)]
pub struct StackTopics {
    /// The tracker's input, out.
    pub trajectory: String,
    /// The tracker's status, in.
    pub status: String,
    /// Whether the challenge has started, in.
    pub challenge_started: String,
    /// The referee's report, in.
    pub score: String,
}

impl Default for StackTopics {
    fn default() -> Self {
        let [trajectory, status, challenge_started, score] =
            STACK_TOPIC_NAMES.map(ToString::to_string);
        Self {
            trajectory,
            status,
            challenge_started,
            score,
        }
    }
}

impl StackTopics {
    /// Every topic, in [`STACK_TOPIC_NAMES`]' order.
    pub(crate) fn slots(&mut self) -> [&mut String; 4] {
        [
            &mut self.trajectory,
            &mut self.status,
            &mut self.challenge_started,
            &mut self.score,
        ]
    }
}

/// Puts `m`, sent or taken on `topic`, into the counter's recording (when it records).
fn note<M: fruitcount_ros::msg::RosMessage + Clone + Send + 'static>(
    notes: Option<&Sender<Note>>,
    topic: &str,
    m: &M,
) {
    if let Some(n) = notes {
        let (topic, m) = (topic.to_string(), m.clone());
        // The counter has stopped only when the run failed: nothing is left to record then.
        let _ = n.send(Box::new(move |r, t_ns| r.put(&topic, t_ns, &m)));
    }
}

/// One leg of the flight: the points to fly through, and the view it ends at (none: home).
#[derive(Debug, Clone, PartialEq)]
pub struct StackLeg {
    /// Positions and headings.
    pub points: Vec<([f64; 3], f64)>,
    /// The viewpoint's label, e.g. `bed 2 west`.
    pub view: Option<String>,
}

/// The legs of a plan: its path cut at each viewpoint, in the tour's order, then home.
///
/// # Errors
/// A viewpoint that is not on the path (a planner bug).
pub fn legs_of(plan: &Plan) -> Result<Vec<StackLeg>> {
    let mut legs = Vec::new();
    let mut from = 0usize;
    for &v in &plan.order {
        let vp = &plan.viewpoints[v];
        let near = |w: &[f64; 4]| (0..3).all(|k| (w[k] - vp.position[k]).abs() < 1e-6);
        let Some(at) = (from + 1..plan.waypoints.len()).find(|&i| near(&plan.waypoints[i])) else {
            return Err(Error::Usage(format!(
                "the plan's path does not pass {} (a planner bug)",
                vp.label
            )));
        };
        legs.push(StackLeg {
            points: points_of(&plan.waypoints[from + 1..=at]),
            view: Some(vp.label.clone()),
        });
        from = at;
    }
    legs.push(StackLeg {
        points: points_of(&plan.waypoints[from + 1..]),
        view: None,
    });
    Ok(legs)
}

fn points_of(w: &[[f64; 4]]) -> Vec<([f64; 3], f64)> {
    w.iter().map(|p| ([p[0], p[1], p[2]], p[3])).collect()
}

fn trajectory_msg(points: &[([f64; 3], f64)]) -> MultiDofJointTrajectory {
    MultiDofJointTrajectory {
        header: Header::at(0, crate::recording::WORLD_FRAME),
        joint_names: vec!["base_link".into()],
        points: points
            .iter()
            .map(|&(p, yaw)| MultiDofJointTrajectoryPoint {
                transforms: vec![Transform {
                    translation: Vector3 {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    rotation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: (yaw / 2.0).sin(),
                        w: (yaw / 2.0).cos(),
                    },
                }],
                ..Default::default()
            })
            .collect(),
    }
}

/// What the stack did.
#[derive(Debug, Clone, Serialize)]
pub struct StackSummary {
    /// The mission flown.
    pub mission: Option<String>,
    /// Legs flown (the viewpoints, then home).
    pub legs: usize,
    /// Whether the stack had to trigger the count at home.
    pub triggered: bool,
    /// The counter's summary.
    pub node: Option<NodeSummary>,
    /// The referee's report (`/referee/score`), when the world sent one.
    pub score: Option<serde_json::Value>,
    /// Wall time from the mission's arrival to the end, s.
    pub wall_s: f64,
    /// Why it stopped.
    pub stopped: &'static str,
}

/// Whether the UAV is on the view at `end` (position and heading) by its odometry: the
/// in-process pilot's check ([`view_error`]).
fn on_view(o: &Odometry, end: ([f64; 3], f64)) -> bool {
    let pose = odom_isometry(o);
    let belief = UavState {
        t_s: o.header.stamp.nanos() as f64 * 1e-9,
        position: pose.translation.vector.into(),
        velocity: nalgebra::Vector3::zeros(),
        attitude: pose.rotation,
        angular_velocity_body: nalgebra::Vector3::zeros(),
    };
    let at = Reference::hover(0.0, end.0.into(), end.1);
    view_error(&belief, &at).on_view()
}

/// What the stack has seen of the world.
#[derive(Default)]
struct Seen {
    /// The latest odometry.
    odometry: Option<Odometry>,
    /// The latest camera frame's stamp (from its camera_info), ns.
    frame_ns: u64,
    /// The tracker's statuses since the last poll.
    statuses: Vec<String>,
    /// The referee's report.
    score: Option<serde_json::Value>,
}

/// The world's topics the stack watches.
struct Watch {
    odometry: Reader<Odometry>,
    camera_info: Reader<CameraInfo>,
    status: Reader<StringMsg>,
    score: Reader<StringMsg>,
    seen: Seen,
    /// Where what is taken goes to be recorded, with the topics' names.
    notes: Option<Sender<Note>>,
    topics: StackTopics,
}

impl Watch {
    fn poll(&mut self) {
        let seen = &mut self.seen;
        if let Some(o) = self.odometry.take().into_iter().flatten().last() {
            seen.odometry = Some(o);
        }
        if let Some(i) = self.camera_info.take().into_iter().flatten().last() {
            seen.frame_ns = seen.frame_ns.max(i.header.stamp.nanos());
        }
        let statuses: Vec<StringMsg> = self.status.take().into_iter().flatten().collect();
        for s in &statuses {
            note(self.notes.as_ref(), &self.topics.status, s);
        }
        seen.statuses = statuses.into_iter().map(|s| s.data).collect();
        if let Some(s) = self.score.take().into_iter().flatten().last() {
            note(self.notes.as_ref(), &self.topics.score, &s);
            seen.score = serde_json::from_str(&s.data).ok();
        }
    }

    /// Polls until `done` holds (true), `stop` is set (false), or `limit_s` of wall time
    /// passes (an error naming `what`).
    fn wait(
        &mut self,
        stop: &AtomicBool,
        what: &str,
        limit_s: f64,
        mut done: impl FnMut(&Seen) -> bool,
    ) -> Result<bool> {
        let started = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
            self.poll();
            if done(&self.seen) {
                return Ok(true);
            }
            if started.elapsed().as_secs_f64() > limit_s {
                return Err(Error::Usage(format!(
                    "ROS 2: no {what} within {limit_s:.0} s of wall time"
                )));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Flies `job`'s mission over ROS 2 until it is home and scored, `stop` is set, or a wait
/// times out. `log` receives every line with the name of who says it.
///
/// # Errors
/// The participants or topics cannot be made; the mission cannot be planned; the world does
/// not answer within [`WAIT_S`].
pub fn run(
    job: &StackJob,
    stop: &AtomicBool,
    log: &(dyn Fn(&str, Level, &str) + Sync),
) -> Result<StackSummary> {
    let node_stop = AtomicBool::new(false);
    // What the stack sends and takes goes into the counter's recording, in one bag.
    let (notes, inbox) = channel::<Note>();
    let notes = job.node.record.is_some().then_some(notes);
    std::thread::scope(|scope| {
        let node_stop = &node_stop;
        let counter = scope.spawn(move || {
            let mut node_log = |level: Level, line: &str| log("fruitcount_node", level, line);
            crate::node::run_with(
                &job.node,
                node_stop,
                &crate::node::NodeStatus::new(),
                &mut node_log,
                Some(&inbox),
            )
        });
        // `fly` owns the sender: once it returns, the counter has every note.
        let flown = fly(job, stop, notes, &mut |level, line| {
            log("fruitcount_mission", level, line)
        });
        node_stop.store(true, Ordering::Relaxed);
        let node = counter
            .join()
            .map_err(|_| Error::Usage("the counter's thread panicked".into()))?;
        let mut summary = flown?;
        summary.node = Some(node?);
        Ok(summary)
    })
}

fn fly(
    job: &StackJob,
    stop: &AtomicBool,
    notes: Option<Sender<Note>>,
    log: &mut dyn FnMut(Level, &str),
) -> Result<StackSummary> {
    let topics = &job.node.topics;
    let own = &job.topics;
    let p = Participant::new(&job.node.dds).map_err(dds_error)?;
    if let Some(w) = p.warning() {
        log(Level::Warn, w);
    }
    let mut mission_r = p
        .reader::<StringMsg>(&topics.mission, Qos::Latched)
        .map_err(dds_error)?;
    let mut watch = Watch {
        odometry: p
            .reader(&topics.odometry, Qos::SensorData)
            .map_err(dds_error)?,
        camera_info: p
            .reader(&topics.camera_info, Qos::SensorData)
            .map_err(dds_error)?,
        status: p.reader(&own.status, Qos::Reliable).map_err(dds_error)?,
        score: p.reader(&own.score, Qos::Latched).map_err(dds_error)?,
        seen: Seen::default(),
        notes,
        topics: own.clone(),
    };
    let mut started_r = p
        .reader::<Bool>(&own.challenge_started, Qos::Latched)
        .map_err(dds_error)?;
    let trajectory_w = p
        .writer::<MultiDofJointTrajectory>(&own.trajectory, Qos::Reliable)
        .map_err(dds_error)?;
    let trigger_w = p
        .writer::<Empty>(&topics.trigger, Qos::Reliable)
        .map_err(dds_error)?;

    let mut summary = StackSummary {
        mission: None,
        legs: 0,
        triggered: false,
        node: None,
        score: None,
        wall_s: 0.0,
        stopped: "asked to stop",
    };
    // 2. The mission.
    let spec: MissionSpec = match &job.node.mission {
        Some(m) => m.clone(),
        None => {
            let t0 = Instant::now();
            loop {
                if stop.load(Ordering::Relaxed) {
                    return Ok(summary);
                }
                let mut found = None;
                for m in mission_r.take().into_iter().flatten() {
                    match MissionSpec::parse(&m.data) {
                        Ok(s) => found = Some(s),
                        Err(e) => log(
                            Level::Error,
                            &format!(
                                "`{}` is not a mission ({e}); waiting for a valid one",
                                m.data
                            ),
                        ),
                    }
                }
                if let Some(s) = found {
                    break s;
                }
                if t0.elapsed().as_secs_f64() > WAIT_S {
                    return Err(Error::Usage(format!(
                        "ROS 2: no mission on {} within {WAIT_S:.0} s",
                        topics.mission
                    )));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    };
    let wall = Instant::now();
    summary.mission = Some(spec.to_string());
    // 3. The plan.
    let greenhouse = Greenhouse::icuas24()?;
    let camera = job.options.camera.camera();
    let view = camera.fit_view(&job.options.view, &greenhouse);
    let plan = plan_mission(
        &greenhouse,
        &camera,
        &spec,
        &view,
        &job.options.plan_params(&view),
    )?;
    let legs = legs_of(&plan)?;
    log(
        Level::Info,
        &format!(
            "mission \"{spec}\": {} viewpoints, {:.1} m; flying it as {} legs through the tracker",
            plan.viewpoints.len(),
            plan.length_m,
            legs.len()
        ),
    );
    // 4. Fly: wait for the world to take the tracker input.
    let t0 = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(summary);
        }
        let started: Vec<Bool> = started_r.take().into_iter().flatten().collect();
        for b in &started {
            note(watch.notes.as_ref(), &own.challenge_started, b);
        }
        if started.iter().any(|b| b.data) && p.subscriptions(&own.trajectory) > 0 {
            break;
        }
        if t0.elapsed().as_secs_f64() > WAIT_S {
            return Err(Error::Usage(format!(
                "ROS 2: the challenge did not start ({}) within {WAIT_S:.0} s",
                own.challenge_started
            )));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // The tracker's reader may be discovered a moment before it is matched.
    std::thread::sleep(Duration::from_millis(300));
    for leg in &legs {
        let input = trajectory_msg(&leg.points);
        note(watch.notes.as_ref(), &own.trajectory, &input);
        trajectory_w.write(input).map_err(dds_error)?;
        summary.legs += 1;
        // The tracker takes it (ACTIVE), then finishes it (ACCEPT).
        let mut active = false;
        let end = *leg.points.last().unwrap_or(&([0.0; 3], 0.0));
        let what = leg.view.clone().unwrap_or_else(|| "the start".into());
        if !watch.wait(stop, &format!("arrival at {what}"), WAIT_S, |seen| {
            active |= seen.statuses.iter().any(|s| s == "ACTIVE");
            // At home, the referee's score may come first (the run ends on arrival).
            (active
                && seen.statuses.last().is_some_and(|s| s == "ACCEPT")
                && seen.odometry.as_ref().is_some_and(|o| on_view(o, end)))
                || (leg.view.is_none() && seen.score.is_some())
        })? {
            return Ok(summary);
        }
        let Some(label) = &leg.view else {
            break;
        };
        // Two frames stamped after the UAV is on the view.
        let settled_ns = watch
            .seen
            .odometry
            .as_ref()
            .map_or(0, |o| o.header.stamp.nanos());
        let mut frames_seen = 0;
        let mut last = watch.seen.frame_ns;
        if !watch.wait(stop, &format!("camera frame at {label}"), WAIT_S, |seen| {
            if seen.frame_ns > last && seen.frame_ns >= settled_ns {
                frames_seen += 1;
                last = seen.frame_ns;
            }
            frames_seen >= 2
        })? {
            return Ok(summary);
        }
        log(
            Level::Info,
            &format!("{label}: on the view at {:.2} s", settled_ns as f64 * 1e-9),
        );
    }
    log(Level::Info, "home");
    // 5. The count and the score.
    let scored = watch.wait(stop, "score", 3.0, |seen| seen.score.is_some());
    if !matches!(scored, Ok(true)) {
        summary.triggered = true;
        log(
            Level::Warn,
            "home without a score: triggering the count (a bed face the counter did not see?)",
        );
        note(watch.notes.as_ref(), &topics.trigger, &Empty);
        trigger_w.write(Empty).map_err(dds_error)?;
        let _ = watch.wait(stop, "score", 10.0, |seen| seen.score.is_some());
    }
    summary.score = watch.seen.score;
    summary.wall_s = wall.elapsed().as_secs_f64();
    summary.stopped = "home";
    Ok(summary)
}
