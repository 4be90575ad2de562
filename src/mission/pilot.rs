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
//!    view's axis (a gust may have pushed or tilted it), and the camera holds the fruit area
//!    of the view's bed as well as the level view does ([`Camera::holds_view`]; a tilted pass
//!    can rotate a narrow camera's frame off the bed's ends) with no propeller blade over it
//!    ([`Renderer::propellers_cover`]): until then the UAV stops there and waits, up to the
//!    flight's settle timeout, if it passes the view at up to
//!    [`MAX_STOP_SPEED_M_S`](fruitcount_sim::flight::MAX_STOP_SPEED_M_S). A faster pass is not
//!    braked for: its frame is judged as taken ([`FrameProblem::OutOfFrame`] when it fails
//!    the check) and recaptured at [`RECAPTURE_SPEED_M_S`].
//! 5. A hold past the timeout asks for the way home: a route from where the UAV is to the
//!    start, with no views. The beds not yet seen from both sides make the count incomplete.

use super::check::{FrameProblem, holds_planned_view, view_error};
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

/// How near a reference must be to a planned view to be that view, m: the trajectory passes
/// a view within micrometres (a sampled spline), and views stand 0.4 m apart or more.
const VIEW_MATCH_M: f64 = 1e-3;

/// How near a reference's yaw must be to a planned view's, modulo a turn, to be that view, rad.
const VIEW_MATCH_RAD: f64 = 1e-3;

/// The fastest pass of a recaptured view, m/s: slow enough to stop at
/// ([`MAX_STOP_SPEED_M_S`](fruitcount_sim::flight::MAX_STOP_SPEED_M_S)) if it is not held
/// as planned, as the first pass may have been too fast to.
pub const RECAPTURE_SPEED_M_S: f64 = 0.3;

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

    /// The fly-through frames of the stream's `captures` that hold a mission bed face,
    /// rendered and counted in parallel.
    pub fn stream(&self, captures: &[Capture]) -> Result<Vec<MissionFrame>> {
        super::stream::frames(
            self.spec,
            self.world,
            self.camera,
            self.renderer(),
            &self.detector,
            self.plan,
            captures,
            self.options,
        )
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
    /// The camera stream's frames as taken ([`MissionOptions::stream_hz`]), rendered after
    /// the flight where they hold a mission bed face.
    pub stream: Vec<Capture>,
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
            stream: Vec::new(),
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
        // Recaptured views are passed at a crawl, where the UAV can stop and level for them.
        let mut params = self.shared.plan_params;
        params.view_speed = params.view_speed.min(RECAPTURE_SPEED_M_S);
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

/// The viewpoint the reference `at` is at: the trajectory passes a view to a few micrometres
/// (a sampled spline), and its yaw is unwrapped (continuous), so a view is matched within
/// [`VIEW_MATCH_M`] and [`VIEW_MATCH_RAD`], modulo a turn.
fn view_at(viewpoints: &[fruitcount_planner::Viewpoint], at: &Reference) -> Option<usize> {
    viewpoints.iter().position(|v| {
        let turn = (v.yaw - at.yaw).rem_euclid(std::f64::consts::TAU);
        (Vector3::from(v.position) - at.position).norm() < VIEW_MATCH_M
            && turn.min(std::f64::consts::TAU - turn) < VIEW_MATCH_RAD
    })
}

impl MissionPilot<'_, '_, '_> {
    /// Whether the camera, where the UAV believes it is, holds the fruit area of the bed the
    /// view at `at` is of as well as the level view does ([`Camera::holds_view`]; a tilted
    /// pass can rotate a narrow camera's frame off the bed's ends), with no propeller blade
    /// over it ([`Renderer::propellers_cover`]) where the level view has none. The view's
    /// label when it does not.
    fn bed_in_frame(&self, belief: &UavState, at: &Reference) -> std::result::Result<(), String> {
        let s = self.shared;
        // A reference that is no view of the plan (none is asked for such) is not held.
        let Some(view) = view_at(&s.plan.viewpoints, at) else {
            return Ok(());
        };
        let planned = &s.plan.viewpoints[view];
        // (A pepper hidden under a blade by a rolled pass was missed through the D435.)
        if holds_planned_view(
            s.camera,
            s.renderer(),
            &s.world.greenhouse,
            s.spec.beds[view / 2],
            planned,
            &belief.pose(),
        ) {
            Ok(())
        } else {
            Err(planned.label.clone())
        }
    }
}

impl Pilot for MissionPilot<'_, '_, '_> {
    fn streamed(&mut self, capture: Capture) {
        self.stream.push(capture);
    }

    fn captured(&mut self, capture: Capture) {
        let view = self.legs[capture.leg][capture.index];
        let attempt = self.attempts[view];
        self.attempts[view] += 1;
        // A view passed too fast to stop at was not waited for: its frame is judged as taken.
        let out_of_frame = !capture.ready
            && capture.waited_s == 0.0
            && self
                .bed_in_frame(&capture.odometry, &capture.reference)
                .is_err();
        let i = self.shared.push(Job {
            capture,
            view,
            attempt,
            out_of_frame,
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

#[cfg(test)]
mod tests {
    use super::*;
    use fruitcount_planner::Viewpoint;

    #[test]
    fn a_view_is_found_where_the_sampled_trajectory_passes_it_with_its_yaw_unwrapped() {
        let views: Vec<Viewpoint> = [
            ([1.0, 2.0, 3.0], 0.0),
            ([1.0, 2.4, 3.0], std::f64::consts::PI),
        ]
        .into_iter()
        .map(|(position, yaw)| Viewpoint {
            position,
            yaw,
            label: String::new(),
        })
        .collect();
        let at = |p: [f64; 3], yaw: f64| Reference {
            yaw,
            ..Reference::hover(0.0, Vector3::from(p), 0.0)
        };
        // Missed by 6 µm, and three turns on (the tour's unwrapped yaw): these were not found
        // when views were matched within 1e-6 m and by their yaw as it is.
        assert_eq!(
            view_at(
                &views,
                &at([1.0, 2.000_006, 3.0], -6.0 * std::f64::consts::PI)
            ),
            Some(0)
        );
        assert_eq!(
            view_at(
                &views,
                &at([1.0, 2.4, 3.000_004], 7.0 * std::f64::consts::PI)
            ),
            Some(1)
        );
        assert_eq!(view_at(&views, &at([1.0, 2.0, 3.0], 2e-3)), None);
        assert_eq!(view_at(&views, &at([1.0, 2.0, 3.002], 0.0)), None);
        assert_eq!(view_at(&views, &at([1.0, 2.2, 3.0], 0.0)), None);
    }
}
