//! The mission's pilot: it sees each frame as it is taken (rendered, checked and counted on the
//! other core while the UAV flies on) and, after the last planned view, inserts the views
//! whose frames could not be counted into the way home.
//!
//! # How it works
//!
//! 1. Each capture becomes a job in a slot. It is spawned on the thread pool at once; whoever
//!    comes first runs it (a pool thread during the flight, or the flight's own thread when it
//!    needs the result), so the flight never waits for a frame it could render itself.
//! 2. After a leg's last frame the pilot needs every verdict: it runs the jobs nobody has
//!    started and waits for the running ones. A view none of whose frames is usable is
//!    recaptured, up to [`MAX_ATTEMPTS`] frames per view and only while the route fits in the
//!    referee's time limit with [`TIME_MARGIN_S`] to spare.
//! 3. The recaptures are a route ([`fruitcount_planner::plan_route`]) from where the UAV is,
//!    through those views, to the start: the remaining tour with the views inserted, planned
//!    in the least estimated time.
//! 4. At each view the pilot is [`Pilot::ready`] only when the UAV believes it is within
//!    [`MAX_VIEW_OFFSET_M`](super::MAX_VIEW_OFFSET_M) of the view, its camera within
//!    [`MAX_VIEW_AXIS_ERROR_DEG`](super::MAX_VIEW_AXIS_ERROR_DEG) of the
//!    view's axis (a gust may have pushed or tilted it), and the camera holds the whole fruit
//!    area of the view's bed ([`Camera::sees_bed`]; a tilted pass can rotate a narrow camera's
//!    frame off the bed's ends): until then the UAV stops there and waits, up to the flight's
//!    settle timeout.
//! 5. A hold past the timeout asks for the way home: a route from where the UAV is to the
//!    start, with no views. The beds not yet seen from both sides make the count incomplete.

use super::check::{FrameProblem, view_error};
use super::frame::MissionFrame;
use super::options::MissionOptions;
use super::report::SeenFault;
use super::see::{Job, see_one};
use crate::count::intrinsics_of;
use crate::plan::{MissionSpec, TAKEOFF_HEIGHT_M, roadmap};
use crate::{Error, Result};
use fruitcount_planner::{Limits, Plan, PlanParams, Roadmap, plan_route};
use fruitcount_sim::flight::{Capture, Leg, Pilot};
use fruitcount_sim::{Camera, Reference, Renderer, UavState, World};
use fruitcount_vision::Detector;
use nalgebra::Vector3;
use std::sync::{Condvar, Mutex, OnceLock};

/// The most frames taken of one view.
pub const MAX_ATTEMPTS: usize = 3;

/// The time a recapture route must leave before the referee's limit, s.
pub const TIME_MARGIN_S: f64 = 60.0;

/// A frame's label, problem and time, as the pilot decides by.
#[derive(Debug, Clone, Default)]
struct Verdict {
    label: String,
    problem: Option<FrameProblem>,
    t_s: f64,
}

enum Slot {
    Pending(Box<Job>),
    Running,
    Done(Box<Result<MissionFrame>>),
}

/// What the jobs share with the flight.
pub(super) struct Shared<'w> {
    pub spec: &'w MissionSpec,
    pub world: &'w World,
    pub camera: &'w Camera,
    pub plan: &'w Plan,
    pub options: &'w MissionOptions,
    /// What the plan was made with (its view speed resolved), for the routes made in flight.
    pub plan_params: PlanParams,
    /// The detector, with the camera's intrinsics.
    detector: Detector,
    renderer: OnceLock<Renderer>,
    slots: Mutex<Vec<Slot>>,
    done: Condvar,
}

impl<'w> Shared<'w> {
    pub fn new(
        spec: &'w MissionSpec,
        world: &'w World,
        camera: &'w Camera,
        plan: &'w Plan,
        options: &'w MissionOptions,
        plan_params: PlanParams,
    ) -> Self {
        Self {
            spec,
            world,
            camera,
            plan,
            options,
            plan_params,
            detector: options
                .detector
                .with_camera(intrinsics_of(&camera.intrinsics)),
            renderer: OnceLock::new(),
            slots: Mutex::new(Vec::new()),
            done: Condvar::new(),
        }
    }

    /// The renderer (made by the first who needs it; the others wait).
    pub fn renderer(&self) -> &Renderer {
        self.renderer.get_or_init(|| {
            let r = Renderer::new(self.world, self.camera.clone());
            r.warm_up();
            r
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Slot>> {
        self.slots
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn push(&self, job: Job) -> usize {
        let mut slots = self.lock();
        slots.push(Slot::Pending(Box::new(job)));
        slots.len() - 1
    }

    /// Runs slot `i` if nobody has started it.
    pub fn run(&self, i: usize) {
        let job = {
            let mut slots = self.lock();
            match std::mem::replace(&mut slots[i], Slot::Running) {
                Slot::Pending(job) => *job,
                other => {
                    slots[i] = other;
                    return;
                }
            }
        };
        let result = see_one(
            self.spec,
            self.world,
            self.renderer(),
            &self.detector,
            self.plan,
            &job,
            self.options,
        );
        self.lock()[i] = Slot::Done(Box::new(result));
        self.done.notify_all();
    }

    /// Runs every job nobody has started and waits for the others.
    fn finish(&self) {
        let n = self.lock().len();
        for i in 0..n {
            self.run(i);
        }
        let mut slots = self.lock();
        while slots.iter().any(|s| matches!(s, Slot::Running)) {
            slots = self
                .done
                .wait(slots)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }

    /// Each frame's label and problem so far, in the order taken (a job that failed counts
    /// as usable here: its error is the mission's when the frames are collected).
    fn verdicts(&self) -> Vec<Verdict> {
        self.finish();
        self.lock()
            .iter()
            .map(|s| match s {
                Slot::Done(r) => match r.as_ref() {
                    Ok(f) => Verdict {
                        label: f.label.clone(),
                        problem: f.problem,
                        t_s: f.truth.t_s,
                    },
                    Err(_) => Verdict::default(),
                },
                _ => Verdict::default(),
            })
            .collect()
    }

    /// Every frame, consumed (after the flight).
    pub fn into_frames(self) -> Result<Vec<MissionFrame>> {
        self.finish();
        let slots = self
            .slots
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        slots
            .into_iter()
            .map(|s| match s {
                Slot::Done(r) => *r,
                _ => Err(Error::Usage("a frame job did not finish".into())),
            })
            .collect()
    }
}

/// The pilot of one mission flight.
pub(super) struct MissionPilot<'a, 's, 'w> {
    scope: &'a rayon::Scope<'s>,
    shared: &'s Shared<'w>,
    /// The viewpoint of each capture of each leg.
    legs: Vec<Vec<usize>>,
    attempts: Vec<usize>,
    roadmap: Option<Roadmap>,
    pub seen: Vec<SeenFault>,
    pub errors: Vec<Error>,
    /// The views (labels) at which the UAV stopped to level the camera: on the view, but a
    /// tilted frame would have cut off part of the bed. Not a fault.
    pub levelled: Vec<String>,
}

impl<'a, 's, 'w> MissionPilot<'a, 's, 'w> {
    pub fn new(scope: &'a rayon::Scope<'s>, shared: &'s Shared<'w>) -> Self {
        let plan = shared.plan;
        Self {
            scope,
            shared,
            legs: vec![plan.order.clone()],
            attempts: vec![0; plan.viewpoints.len()],
            roadmap: None,
            seen: Vec::new(),
            errors: Vec::new(),
            levelled: Vec::new(),
        }
    }

    fn roadmap(&mut self) -> Result<&Roadmap> {
        let r = match self.roadmap.take() {
            Some(r) => r,
            None => roadmap(&self.shared.world.greenhouse)?,
        };
        Ok(self.roadmap.insert(r))
    }

    fn route(&mut self, at: &Reference, views: &[usize]) -> Result<Plan> {
        let s = self.shared.world.greenhouse.start_position();
        let vps: Vec<_> = views
            .iter()
            .map(|&v| self.shared.plan.viewpoints[v].clone())
            .collect();
        let params = self.shared.plan_params;
        let roadmap = self.roadmap()?;
        Ok(plan_route(
            roadmap,
            ([at.position.x, at.position.y, at.position.z], at.yaw),
            &vps,
            ([s.x, s.y, TAKEOFF_HEIGHT_M], 0.0),
            &Limits::icuas24(),
            &params,
        )?)
    }
}

/// The planner's samples as the controller's references.
pub fn references(plan: &Plan) -> Vec<Reference> {
    plan.samples
        .iter()
        .map(|s| Reference {
            t_s: s.t,
            position: Vector3::from(s.position),
            velocity: Vector3::from(s.velocity),
            acceleration: Vector3::from(s.acceleration),
            yaw: s.yaw,
            yaw_rate: s.yaw_rate,
        })
        .collect()
}

fn leg_of(plan: &Plan) -> Leg {
    Leg {
        references: references(plan),
        captures: plan.view_times.clone(),
    }
}

impl MissionPilot<'_, '_, '_> {
    /// Whether the camera, where the UAV believes it is, holds the whole fruit area of the bed
    /// the view at `at` is of ([`Camera::sees_bed`]): a tilted pass can rotate a narrow
    /// camera's frame off the bed's ends. The view's label when it does not.
    fn bed_in_frame(&self, belief: &UavState, at: &Reference) -> std::result::Result<(), String> {
        let s = self.shared;
        let view = s.plan.viewpoints.iter().position(|v| {
            (Vector3::from(v.position) - at.position).norm() < 1e-6 && (v.yaw - at.yaw).abs() < 1e-6
        });
        // A reference that is no view of the plan (none is asked for such) is not held.
        let Some(view) = view else { return Ok(()) };
        let bed = s.spec.beds[view / 2];
        if s.camera.sees_bed(
            &s.world.greenhouse,
            bed,
            &belief.pose(),
            fruitcount_sim::camera::FRAME_MARGIN_PX,
        ) {
            Ok(())
        } else {
            Err(s.plan.viewpoints[view].label.clone())
        }
    }
}

impl Pilot for MissionPilot<'_, '_, '_> {
    fn captured(&mut self, capture: Capture) {
        let view = self.legs[capture.leg][capture.index];
        let attempt = self.attempts[view];
        self.attempts[view] += 1;
        let i = self.shared.push(Job {
            capture,
            view,
            attempt,
        });
        let shared = self.shared;
        self.scope.spawn(move |_| shared.run(i));
    }

    fn next_leg(&mut self, at: &Reference, t_s: f64) -> Option<Leg> {
        let frames = self.shared.verdicts();
        let n_views = self.shared.plan.viewpoints.len();
        let usable: Vec<bool> = (0..n_views)
            .map(|v| {
                let label = &self.shared.plan.viewpoints[v].label;
                frames
                    .iter()
                    .any(|f| &f.label == label && f.problem.is_none())
            })
            .collect();
        // The frames of the leg just flown that cannot be counted.
        let last_leg = self.legs.len() - 1;
        let first = frames.len() - self.legs[last_leg].len();
        let mut again = Vec::new();
        let mut failed: Vec<(usize, &Verdict)> = Vec::new();
        for (k, f) in frames[first..].iter().enumerate() {
            let v = self.legs[last_leg][k];
            if f.problem.is_some() && !usable[v] {
                failed.push((v, f));
                if self.attempts[v] < MAX_ATTEMPTS && !again.contains(&v) {
                    again.push(v);
                }
            }
        }
        if failed.is_empty() {
            return None;
        }
        let limit = self.shared.options.flight.referee.time_limit_s;
        let route = if again.is_empty() {
            None
        } else {
            match self.route(at, &again) {
                Ok(r) if t_s + r.duration_s + TIME_MARGIN_S <= limit => Some(r),
                Ok(_) => None,
                Err(e) => {
                    self.errors.push(e);
                    None
                }
            }
        };
        for (v, f) in &failed {
            let action = if route.is_some() && again.contains(v) {
                "recaptured on the way home".to_string()
            } else if self.attempts[*v] >= MAX_ATTEMPTS {
                format!("given up after {MAX_ATTEMPTS} frames")
            } else {
                "no time to recapture before the time limit".to_string()
            };
            self.seen.push(SeenFault {
                t_s: f.t_s,
                what: f.problem.map_or("", |p| p.name()).to_string(),
                view: Some(f.label.clone()),
                action,
            });
        }
        let route = route?;
        self.legs
            .push(route.order.iter().map(|&k| again[k]).collect());
        Some(leg_of(&route))
    }

    fn ready(&mut self, belief: &UavState, at: &Reference) -> bool {
        if !view_error(belief, at).on_view() {
            return false;
        }
        match self.bed_in_frame(belief, at) {
            Ok(()) => true,
            Err(label) => {
                if !self.levelled.contains(&label) {
                    self.levelled.push(label);
                }
                false
            }
        }
    }

    fn abort(&mut self, at: &Reference, t_s: f64) -> Option<Leg> {
        match self.route(at, &[]) {
            Ok(home) => {
                self.legs.push(Vec::new());
                self.seen.push(SeenFault {
                    t_s,
                    what: "hold_timeout".into(),
                    view: None,
                    action: "flew home by dead reckoning; the count is incomplete".into(),
                });
                Some(leg_of(&home))
            }
            Err(e) => {
                self.errors.push(e);
                None
            }
        }
    }
}
