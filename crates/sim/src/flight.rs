//! The flight: the UAV as a rapier3d rigid body in the greenhouse, flown by the
//! [`Controller`] along a reference trajectory, watched by the [`Referee`].
//!
//! - **Body**: one dynamic rigid body with the airframe's mass and principal inertia (set
//!   explicitly; the collider has zero density) and one compound collider of its real extent:
//!   the body box and the four rotor discs (cylinders of the rotor radius on the ±45° arms).
//! - **World**: every tray, post and pipe of the [`Greenhouse`] is a collider of one fixed body
//!   (cuboids and cylinders, exactly the shapes of the world model), and the floor is a slab
//!   under z = 0. Gravity is −9.81 m/s² along z.
//! - **Stepping**: physics at a fixed step ([`FlightParams::physics_hz`], 200 Hz); the outer
//!   control loops at [`FlightParams::control_hz`] (50 Hz, the organisers' rate) from the
//!   odometry; the attitude loop and the actuators every physics step. Each step applies the
//!   rotor thrust along body z, the body torque and, if enabled, the wind force.
//! - **Reference**: the planner's samples, linearly interpolated in time; after the last one
//!   the UAV holds it (the start, where a mission ends).
//! - **Disturbances** ([`Disturbance`], off by default): wind gusts as an Ornstein–Uhlenbeck
//!   force per axis, and white odometry noise on position, velocity and heading, drawn from a
//!   ChaCha8 stream of the given seed.
//!
//! The flight is deterministic: one thread, a fixed step and a seeded noise stream give the
//! same trajectory bit for bit.
//!
//! Performance: one physics step with ~80 static colliders is a few microseconds (see
//! `benches/mission.rs`).

use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d::dynamics::{RigidBodyBuilder, RigidBodyHandle};
use rapier3d::geometry::{ColliderBuilder, ColliderHandle, SharedShape};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::pipeline::PhysicsWorld;
use serde::{Deserialize, Serialize};

use crate::controller::{Airframe, Controller, Gains, Reference};
use crate::error::{Result, SimError};
use crate::estimator::{Distrust, Estimate, Estimator, EstimatorParams};
use crate::faults::{FaultEvent, FaultKind, FaultPlan, FrameFault};
use crate::geometry::{Axis, Shape};
use crate::greenhouse::Greenhouse;
use crate::referee::{Contact, Referee, RefereeParams, Verdict};
pub use crate::state::UavState;

/// Optional disturbances (all zero: none).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Disturbance {
    /// Standard deviation of the wind force per horizontal axis, N (a third of it vertically).
    pub wind_force_n: f64,
    /// Correlation time of the wind, s (0 is taken as 2 s).
    pub wind_correlation_s: f64,
    /// Standard deviation of the odometry's position noise, m.
    pub odometry_position_m: f64,
    /// Standard deviation of the odometry's velocity noise, m/s.
    pub odometry_velocity_m_s: f64,
    /// Standard deviation of the odometry's heading noise, radians.
    pub odometry_yaw_rad: f64,
    /// The seed of the noise stream.
    pub seed: u64,
}

impl Disturbance {
    /// Moderate gusts (σ 6 N ≈ 0.7 m/s² on 9 kg) and odometry noise (σ 1.5 cm, 3 cm/s,
    /// 0.5°), as used by the robustness tests.
    pub fn moderate(seed: u64) -> Self {
        Self {
            wind_force_n: 6.0,
            wind_correlation_s: 2.0,
            odometry_position_m: 0.015,
            odometry_velocity_m_s: 0.03,
            odometry_yaw_rad: 0.5f64.to_radians(),
            seed,
        }
    }

    /// Gusts of standard deviation `wind_force_n` and odometry position noise
    /// `odometry_position_m` (with velocity noise twice and heading noise a third of it, per
    /// metre, in radians), or none when both are 0.
    pub fn of_levels(wind_force_n: f64, odometry_position_m: f64, seed: u64) -> Self {
        if wind_force_n == 0.0 && odometry_position_m == 0.0 {
            return Self::default();
        }
        Self {
            wind_force_n,
            wind_correlation_s: 2.0,
            odometry_position_m,
            odometry_velocity_m_s: 2.0 * odometry_position_m,
            odometry_yaw_rad: odometry_position_m / 3.0,
            seed,
        }
    }

    /// Whether the odometry is noisy (the stack's estimator is then tuned to filter it:
    /// [`EstimatorParams::for_odometry_noise`]).
    pub fn noisy_odometry(&self) -> bool {
        self.odometry_position_m != 0.0
            || self.odometry_velocity_m_s != 0.0
            || self.odometry_yaw_rad != 0.0
    }

    fn is_none(&self) -> bool {
        self.wind_force_n == 0.0 && !self.noisy_odometry()
    }
}

/// Flight parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightParams {
    /// Physics rate, Hz.
    pub physics_hz: u32,
    /// Outer control loop rate, Hz (must divide the physics rate).
    pub control_hz: u32,
    /// The airframe.
    pub airframe: Airframe,
    /// The controller's gains.
    pub gains: Gains,
    /// Disturbances.
    pub disturbance: Disturbance,
    /// The referee's rules.
    pub referee: RefereeParams,
}

impl Default for FlightParams {
    fn default() -> Self {
        Self {
            physics_hz: 200,
            control_hz: 50,
            airframe: Airframe::icuas24(),
            gains: Gains::default(),
            disturbance: Disturbance::default(),
            referee: RefereeParams::default(),
        }
    }
}

/// One row of the flight trace (at the control rate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TraceRow {
    /// The true state.
    pub state: UavState,
    /// The odometry the controller was given at this tick (equal to `state` without noise).
    pub odometry: UavState,
    /// The reference position being tracked, m.
    pub reference: Vector3<f64>,
    /// The reference heading, radians.
    pub reference_yaw: f64,
}

/// A frame taken during the flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capture {
    /// Which of its leg's requested capture times.
    pub index: usize,
    /// Which leg (0: the first trajectory; then each one a [`Pilot`] gave).
    pub leg: usize,
    /// The true state at the exposure (where the camera really was).
    pub truth: UavState,
    /// What the UAV believes its state was at the frame's stamp.
    pub odometry: UavState,
    /// The frame's stamp, s (the exposure on the camera's clock).
    pub stamp_s: f64,
    /// When the frame was requested, s.
    pub requested_s: f64,
    /// Whether the belief at the stamp was the odometry's (not dead reckoning).
    pub trusted: bool,
    /// The reference being tracked when the frame was requested (where the view was planned
    /// from, and the acceleration that sets the planned tilt).
    pub reference: Reference,
    /// What the camera does to the frame ([`crate::faults::deliver`] applies it); the
    /// UAV's code must not read it.
    pub fault: Option<FrameFault>,
    /// How long the UAV stopped at the view before it was [`Pilot::ready`], s.
    pub waited_s: f64,
    /// Whether the pilot was [`Pilot::ready`] for it: not when the view was passed faster
    /// than [`MAX_STOP_SPEED_M_S`] (taken as it was, with no wait), nor after
    /// [`SETTLE_TIMEOUT_S`] of waiting.
    pub ready: bool,
}

/// A piece of flight: references to track and the times along them to take frames at.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// The references (times from the leg's start).
    pub references: Vec<Reference>,
    /// When to take frames, s along the leg (sorted).
    pub captures: Vec<f64>,
}

/// The UAV's mission logic during a flight: it receives the frames and decides what comes
/// after a leg, and how to get home when the state estimate is lost for too long.
pub trait Pilot {
    /// A frame was taken.
    fn captured(&mut self, capture: Capture);
    /// A frame of the camera's stream was taken ([`Simulator::with_stream`]; its `index` is
    /// its tick). Ignored unless a pilot takes it.
    fn streamed(&mut self, capture: Capture) {
        let _ = capture;
    }
    /// The leg's last frame was taken at `t_s` with the reference at `at`: another leg from
    /// there (frames to take again on the way home), or `None` to finish the current one
    /// (the count is then reported).
    fn next_leg(&mut self, at: &Reference, t_s: f64) -> Option<Leg>;
    /// The estimate has not been trusted for longer than the hold timeout at `t_s`: the way
    /// home from `at` (flown by dead reckoning), or `None` to keep holding.
    fn abort(&mut self, at: &Reference, t_s: f64) -> Option<Leg>;
    /// Whether a frame may be taken now, the UAV believing `belief` with the view's reference
    /// `at`. While it may not, the UAV stops at the view (up to [`SETTLE_TIMEOUT_S`]), if the
    /// view is passed at [`MAX_STOP_SPEED_M_S`] or slower; a faster pass is not braked for,
    /// and its frame is taken unready ([`Capture::ready`]).
    fn ready(&mut self, belief: &UavState, at: &Reference) -> bool {
        let _ = (belief, at);
        true
    }
}

/// What the flight did about the faults it noticed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "what")]
pub enum FlightEvent {
    /// The estimate lost the odometry; the UAV slows to a hold along its path.
    Hold {
        /// When, s.
        t_s: f64,
        /// Why.
        why: Distrust,
    },
    /// The odometry is back; the UAV goes on.
    Resume {
        /// When, s.
        t_s: f64,
        /// How long the estimate was dead reckoning, s.
        outage_s: f64,
    },
    /// The hold timed out: the UAV flies home by dead reckoning.
    Abort {
        /// When, s.
        t_s: f64,
    },
    /// A leg after the planned one (frames to take again).
    Replan {
        /// When, s.
        t_s: f64,
        /// Frames it takes.
        captures: usize,
    },
}

/// What a flight produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightLog {
    /// The referee's verdict.
    pub verdict: Verdict,
    /// The trace at the control rate.
    pub trace: Vec<TraceRow>,
    /// Physics steps taken.
    pub steps: u64,
    /// Largest distance between the true and the reference position, m.
    pub max_tracking_error_m: f64,
    /// Root-mean-square tracking error, m.
    pub rms_tracking_error_m: f64,
    /// Largest tilt of the body from vertical, radians.
    pub max_tilt_rad: f64,
    /// The faults injected (drawn at take-off; empty without a fault profile).
    #[serde(default)]
    pub faults: Vec<FaultEvent>,
    /// What the flight did about the faults it noticed.
    #[serde(default)]
    pub events: Vec<FlightEvent>,
}

/// A reference trajectory: samples sorted by time, linearly interpolated.
#[derive(Debug, Clone, Copy)]
pub struct Trajectory<'a> {
    samples: &'a [Reference],
}

impl<'a> Trajectory<'a> {
    /// Wraps samples (at least one, times strictly increasing and finite).
    ///
    /// # Errors
    /// [`SimError::Invalid`] for an empty or unsorted trajectory.
    pub fn new(samples: &'a [Reference]) -> Result<Self> {
        let bad = |message: &str| SimError::Invalid {
            what: "trajectory".into(),
            message: message.into(),
        };
        if samples.is_empty() {
            return Err(bad("no samples"));
        }
        if samples
            .windows(2)
            .any(|w| w[1].t_s.partial_cmp(&w[0].t_s) != Some(std::cmp::Ordering::Greater))
            || !samples[0].t_s.is_finite()
        {
            return Err(bad("sample times must be finite and strictly increasing"));
        }
        Ok(Self { samples })
    }

    /// Wraps samples already checked by [`Trajectory::new`].
    fn checked(samples: &'a [Reference]) -> Self {
        Self { samples }
    }

    /// The last sample's time, s.
    pub fn end_s(&self) -> f64 {
        self.samples[self.samples.len() - 1].t_s
    }

    /// The reference at time `t_s` (held at the ends).
    pub fn at(&self, t_s: f64) -> Reference {
        let s = self.samples;
        let i = s.partition_point(|r| r.t_s <= t_s);
        if i == 0 {
            return Reference { t_s, ..s[0] };
        }
        if i == s.len() {
            let last = s[i - 1];
            return Reference {
                t_s,
                velocity: Vector3::zeros(),
                acceleration: Vector3::zeros(),
                yaw_rate: 0.0,
                ..last
            };
        }
        let (a, b) = (&s[i - 1], &s[i]);
        let u = (t_s - a.t_s) / (b.t_s - a.t_s);
        let lerp = |x: &Vector3<f64>, y: &Vector3<f64>| x + (y - x) * u;
        Reference {
            t_s,
            position: lerp(&a.position, &b.position),
            velocity: lerp(&a.velocity, &b.velocity),
            acceleration: lerp(&a.acceleration, &b.acceleration),
            yaw: a.yaw + (b.yaw - a.yaw) * u,
            yaw_rate: a.yaw_rate + (b.yaw_rate - a.yaw_rate) * u,
        }
    }
}

fn vec_f32(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn vec_f64(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// The user data of the floor collider (obstacles carry their index).
const FLOOR: u128 = u128::MAX;

/// The simulator: physics world, UAV, controller, disturbances and referee.
pub struct Simulator<'g> {
    greenhouse: &'g Greenhouse,
    params: FlightParams,
    physics: PhysicsWorld,
    uav: RigidBodyHandle,
    uav_collider: ColliderHandle,
    controller: Controller,
    referee: Referee,
    rng: ChaCha8Rng,
    wind_n: Vector3<f64>,
    steps: u64,
    substeps: u64,
    dt_s: f64,
    contacts: Vec<Contact>,
    faults: FaultPlan,
    estimator: Estimator,
    /// The odometry message held while the odometry is frozen.
    frozen: Option<UavState>,
    /// The true velocity at the last control tick (the IMU's acceleration is its change).
    tick_velocity: Option<Vector3<f64>>,
    /// The true states of the last [`HISTORY_S`] (stale frames are exposed in the past).
    history: std::collections::VecDeque<UavState>,
    /// The camera's stream along the flight, Hz ([`Simulator::with_stream`]; 0: none).
    stream_hz: f64,
}

/// How long the simulator keeps the true states, s.
const HISTORY_S: f64 = 12.0;
/// How long the UAV slows for when it loses or regains its estimate, s.
pub const BRAKE_S: f64 = 1.5;
/// How long it holds on dead reckoning before it flies home, s.
pub const HOLD_TIMEOUT_S: f64 = 4.0;
/// How long it waits at a view for the pilot to be [`Pilot::ready`] before it takes the frame
/// anyway, s.
pub const SETTLE_TIMEOUT_S: f64 = 3.0;
/// The fastest pass of a view at which the UAV stops there when the pilot is not ready, m/s:
/// the reference stops at once, and from 0.5 m/s the controller brakes within about 0.1 m.
/// A faster pass (a steady pass at up to the tracker's 5 m/s) is not braked for: stopping the
/// reference at 2–4 m/s swung the body to the controller's 30° tilt limit and 1.7 m off its
/// path.
pub const MAX_STOP_SPEED_M_S: f64 = 0.5;

impl<'g> Simulator<'g> {
    /// A UAV hovering at `start` with heading `yaw` at t = 0.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for rates that do not divide, or a start outside the arena or
    /// touching an obstacle.
    pub fn new(
        greenhouse: &'g Greenhouse,
        start: Point3<f64>,
        yaw: f64,
        params: FlightParams,
    ) -> Result<Self> {
        let invalid = |message: String| SimError::Invalid {
            what: "flight".into(),
            message,
        };
        if params.control_hz == 0 || !params.physics_hz.is_multiple_of(params.control_hz) {
            return Err(invalid(format!(
                "the physics rate ({} Hz) must be a multiple of the control rate ({} Hz)",
                params.physics_hz, params.control_hz
            )));
        }
        greenhouse.check_free_point(&start)?;
        let dt_s = 1.0 / f64::from(params.physics_hz);
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -crate::controller::GRAVITY as f32);
        physics.integration_parameters.dt = dt_s as f32;

        let fixed = physics.insert_body(RigidBodyBuilder::fixed());
        for (i, o) in greenhouse.obstacles.iter().enumerate() {
            let builder = match o.shape {
                Shape::Box(b) => {
                    let h = b.size() * 0.5;
                    ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32)
                        .translation(vec_f32(&b.center().coords))
                }
                Shape::Cylinder(c) => {
                    // rapier's cylinders run along local y.
                    let rotation = match c.axis {
                        Axis::Y => Vector::ZERO,
                        Axis::Z => Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0),
                    };
                    ColliderBuilder::cylinder(c.half_length as f32, c.radius as f32)
                        .translation(vec_f32(&c.center.coords))
                        .rotation(rotation)
                }
            };
            physics.insert_collider(builder.user_data(i as u128), Some(fixed));
        }
        let arena = greenhouse.arena;
        let floor_half = (arena.size() * 0.5 + Vector3::new(10.0, 10.0, 0.0)).map(|x| x as f32);
        physics.insert_collider(
            ColliderBuilder::cuboid(floor_half.x, floor_half.y, 0.5)
                .translation(Vector::new(
                    arena.center().x as f32,
                    arena.center().y as f32,
                    -0.5,
                ))
                .user_data(FLOOR),
            Some(fixed),
        );

        let a = params.airframe;
        let mut parts = vec![(
            Pose::identity(),
            SharedShape::cuboid(
                a.body_half_extents_m[0] as f32,
                a.body_half_extents_m[1] as f32,
                a.body_half_extents_m[2] as f32,
            ),
        )];
        let d = (a.arm_m * std::f64::consts::FRAC_1_SQRT_2) as f32;
        for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
            parts.push((
                Pose::new(
                    Vector::new(sx * d, sy * d, a.rotor_height_m as f32),
                    Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0),
                ),
                SharedShape::cylinder(0.01, a.rotor_radius_m as f32),
            ));
        }
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                vec_f32(&start.coords),
                Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
            ))
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                a.mass_kg as f32,
                Vector::new(
                    a.inertia_kg_m2[0] as f32,
                    a.inertia_kg_m2[1] as f32,
                    a.inertia_kg_m2[2] as f32,
                ),
            ))
            .can_sleep(false);
        let (uav, uav_collider) =
            physics.insert(body, ColliderBuilder::compound(parts).density(0.0));

        let controller = Controller::new(a, params.gains, yaw);
        let referee = Referee::new(start, params.referee);
        Ok(Self {
            greenhouse,
            params,
            physics,
            uav,
            uav_collider,
            controller,
            referee,
            rng: ChaCha8Rng::seed_from_u64(params.disturbance.seed),
            wind_n: Vector3::zeros(),
            steps: 0,
            substeps: u64::from(params.physics_hz / params.control_hz),
            dt_s,
            contacts: Vec::new(),
            faults: FaultPlan::none(),
            estimator: Estimator::new(
                EstimatorParams::for_odometry_noise(params.disturbance.noisy_odometry()),
                Vector3::zeros(),
            ),
            frozen: None,
            tick_velocity: None,
            history: std::collections::VecDeque::new(),
            stream_hz: 0.0,
        })
    }

    /// Runs the camera at `hz` along the whole flight besides the legs' captures: at the
    /// first control tick at or after each tick `k / hz` of sim time, [`Pilot::streamed`]
    /// receives a frame taken as a leg's is (its frame fault drawn by [`stream_key`], stale
    /// and clock-offset as the camera's are, its belief the odometry at its stamp), without
    /// changing the flight: the stream's belief is the control tick's estimate (or the
    /// trace's at a stamp off the tick), so it draws nothing from the odometry's noise. `hz`
    /// ≤ 0 turns it off.
    pub fn with_stream(mut self, hz: f64) -> Self {
        self.stream_hz = if hz.is_finite() { hz.max(0.0) } else { 0.0 };
        self
    }

    /// Injects the faults of `plan` (its whole-flight wind storm replaces weaker gusts), and
    /// gives the IMU a bias of [`EstimatorParams::imu_bias_m_s2`] in a direction drawn from
    /// the plan's seed.
    pub fn with_faults(mut self, plan: FaultPlan) -> Self {
        if let Some(storm) = plan.event(FaultKind::WindStorm) {
            let d = &mut self.params.disturbance;
            if storm.size > d.wind_force_n {
                d.wind_force_n = storm.size;
                if d.wind_correlation_s <= 0.0 {
                    d.wind_correlation_s = 2.0;
                }
                self.rng = ChaCha8Rng::seed_from_u64(d.seed ^ plan.seed ^ 0x5707_3000);
            }
        }
        if !plan.events.is_empty() {
            let a = plan.seed as f64 * 0.618_033_988_75;
            let dir = Vector3::new(a.cos(), a.sin(), 0.2);
            self.estimator = Estimator::new(
                EstimatorParams::for_odometry_noise(self.params.disturbance.noisy_odometry()),
                dir,
            );
        }
        self.faults = plan;
        self
    }

    /// The simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// The true state.
    pub fn state(&self) -> UavState {
        let body = &self.physics.bodies[self.uav];
        let r: Rotation = *body.rotation();
        let attitude = UnitQuaternion::from_quaternion(Quaternion::new(
            f64::from(r.w),
            f64::from(r.x),
            f64::from(r.y),
            f64::from(r.z),
        ));
        let w_world = vec_f64(body.angvel());
        UavState {
            t_s: self.time_s(),
            position: Point3::from(vec_f64(body.translation())),
            velocity: vec_f64(body.linvel()),
            attitude,
            angular_velocity_body: attitude.inverse() * w_world,
        }
    }

    /// The odometry message: the true state with the configured noise and faults.
    pub fn odometry(&mut self) -> UavState {
        let t = self.time_s();
        if let Some(freeze) = self.faults.event(FaultKind::OdometryFreeze)
            && freeze.active(t)
        {
            if let Some(held) = self.frozen {
                return held;
            }
            let held = self.noisy_state();
            self.frozen = Some(held);
            return held;
        }
        let mut s = self.noisy_state();
        if let Some(jump) = self.faults.event(FaultKind::OdometryJump)
            && jump.active(t)
        {
            s.position += Vector3::new(jump.direction[0], jump.direction[1], 0.0) * jump.size;
        }
        s
    }

    fn noisy_state(&mut self) -> UavState {
        let mut s = self.state();
        let d = self.params.disturbance;
        if d.is_none() {
            return s;
        }
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        s.position += Vector3::new(n(), n(), n()) * d.odometry_position_m;
        s.velocity += Vector3::new(n(), n(), n()) * d.odometry_velocity_m_s;
        s.attitude =
            UnitQuaternion::from_euler_angles(0.0, 0.0, n() * d.odometry_yaw_rad) * s.attitude;
        s
    }

    /// The belief now, between control ticks (a frame's stamp): the estimator's correction
    /// of a fresh odometry message, not kept. While the estimator distrusts the odometry it is
    /// the message (the frame is then flagged untrusted). With exact odometry it is the
    /// message, bit for bit.
    fn belief_now(&mut self) -> UavState {
        let odometry = self.odometry();
        let truth = self.state();
        let Some(last) = self.estimator.last() else {
            return odometry;
        };
        let dt = truth.t_s - last.state.t_s;
        let e = self
            .estimator
            .estimate(&odometry, &truth, &Vector3::zeros(), dt);
        if e.trusted() { e.state } else { odometry }
    }

    /// The referee (its running record).
    pub fn referee(&self) -> &Referee {
        &self.referee
    }

    /// Tells the referee that the count was reported at `t_s` (for a flight stepped from
    /// outside, as `sim --ros2` does; [`Self::fly_piloted`] reports by itself).
    pub fn report(&mut self, t_s: f64) {
        self.referee.report(t_s);
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Runs the estimator and the outer control loops on `reference` (call at the control
    /// rate; [`Self::fly`] does). Returns the estimate the controller used.
    pub fn control(&mut self, reference: &Reference) -> Estimate {
        let odometry = self.odometry();
        let truth = self.state();
        let dt = 1.0 / f64::from(self.params.control_hz);
        let accel = self
            .tick_velocity
            .map_or(Vector3::zeros(), |v| (truth.velocity - v) / dt);
        self.tick_velocity = Some(truth.velocity);
        let estimate = self.estimator.update(&odometry, &truth, &accel, dt);
        self.controller.update(reference, &estimate.state, dt);
        estimate
    }

    /// The true state at `t_s` (the nearest kept step at or before it; the steps are kept
    /// only while faults are injected, else this is the current state).
    pub fn truth_at(&self, t_s: f64) -> UavState {
        let i = self.history.partition_point(|s| s.t_s <= t_s + 1e-9);
        if i == 0 {
            self.history
                .front()
                .copied()
                .unwrap_or_else(|| self.state())
        } else {
            self.history[i - 1]
        }
    }

    /// What the airframe produces for a command when one rotor gives only `share` of its
    /// thrust: the command's allocation to the four rotors (X layout, the yaw torque from
    /// the rotors' drag), and that rotor's missing thrust taken off the total and the torques
    /// it would have made.
    fn weak_rotor(
        &self,
        thrust_n: f64,
        torque: Vector3<f64>,
        rotor: usize,
        share: f64,
    ) -> (f64, Vector3<f64>) {
        let a = self.params.airframe;
        let d = a.arm_m * std::f64::consts::FRAC_1_SQRT_2;
        // Drag torque per newton of thrust, m (a typical propeller's).
        let k = 0.016;
        let max = a.thrust_to_weight * a.weight_n() / 4.0;
        // Front left, back left, back right, front right; spin directions alternate.
        let layout = [
            (1.0, 1.0, 1.0),
            (-1.0, 1.0, -1.0),
            (-1.0, -1.0, 1.0),
            (1.0, -1.0, -1.0),
        ];
        let (sx, sy, spin) = layout[rotor % 4];
        let f = (thrust_n / 4.0 + torque.x * sy / (4.0 * d) - torque.y * sx / (4.0 * d)
            + torque.z * spin / (4.0 * k))
            .clamp(0.0, max);
        let missing = f * (1.0 - share);
        (
            thrust_n - missing,
            torque - Vector3::new(d * sy, -d * sx, k * spin) * missing,
        )
    }

    /// One physics step: the attitude loop, the actuators, the wind, rapier, the referee.
    /// Returns the true state after the step.
    pub fn step(&mut self) -> UavState {
        let state = self.state();
        let command = self.controller.command(&state);
        let d = self.params.disturbance;
        if d.wind_force_n > 0.0 {
            let tau = if d.wind_correlation_s > 0.0 {
                d.wind_correlation_s
            } else {
                2.0
            };
            let k = (-self.dt_s / tau).exp();
            let s = d.wind_force_n * (1.0 - k * k).sqrt();
            let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
            let noise = Vector3::new(n(), n(), n() / 3.0) * s;
            self.wind_n = self.wind_n * k + noise;
        }
        let t = state.t_s;
        let (thrust_n, torque_body) = match self.faults.event(FaultKind::WeakRotor) {
            Some(w) if w.active(t) => {
                self.weak_rotor(command.thrust_n, command.torque_body_nm, w.rotor, w.size)
            }
            _ => (command.thrust_n, command.torque_body_nm),
        };
        let mut push = self.wind_n;
        if let Some(g) = self.faults.event(FaultKind::Gust)
            && g.active(t)
        {
            push += Vector3::new(g.direction[0], g.direction[1], 0.0) * g.size;
        }
        let thrust = state.attitude * Vector3::new(0.0, 0.0, thrust_n);
        let torque = state.attitude * torque_body;
        let body = &mut self.physics.bodies[self.uav];
        body.reset_forces(false);
        body.reset_torques(false);
        body.add_force(vec_f32(&(thrust + push)), true);
        body.add_torque(vec_f32(&torque), true);
        self.physics.step();
        self.steps += 1;

        self.contacts.clear();
        for pair in self
            .physics
            .narrow_phase
            .contact_pairs_with(self.uav_collider)
        {
            let touching = pair
                .find_deepest_contact()
                .is_some_and(|(_, c)| c.dist <= 0.0);
            if !touching {
                continue;
            }
            let other = if pair.collider1 == self.uav_collider {
                pair.collider2
            } else {
                pair.collider1
            };
            if let Some(c) = self.physics.colliders.get(other) {
                self.contacts.push(if c.user_data == FLOOR {
                    Contact::Floor
                } else {
                    Contact::Obstacle(c.user_data as usize)
                });
            }
        }
        let aabb = self.physics.colliders[self.uav_collider].compute_aabb();
        let (lo, hi) = (vec_f64(aabb.mins), vec_f64(aabb.maxs));
        let state = self.state();
        self.referee
            .observe(self.greenhouse, &state, &self.contacts, (&lo, &hi));
        if !self.faults.events.is_empty() || self.faults.faults.frame_stale.rate > 0.0 {
            self.history.push_back(state);
            while self
                .history
                .front()
                .is_some_and(|s| s.t_s < state.t_s - HISTORY_S)
            {
                self.history.pop_front();
            }
        }
        state
    }

    /// Flies `trajectory` from the current state and returns the log. `captures` are the
    /// times (sorted) at which `on_capture` receives the state; the count counts as reported
    /// once the last capture is taken. The flight ends when the UAV is back within the
    /// return radius of the start after that, or when the referee voids the run.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for unsorted capture times.
    pub fn fly(
        self,
        trajectory: &Trajectory<'_>,
        captures: &[f64],
        on_capture: impl FnMut(Capture),
    ) -> Result<FlightLog> {
        /// A pilot that only watches.
        struct Watch<F>(F);
        impl<F: FnMut(Capture)> Pilot for Watch<F> {
            fn captured(&mut self, capture: Capture) {
                (self.0)(capture);
            }
            fn next_leg(&mut self, _: &Reference, _: f64) -> Option<Leg> {
                None
            }
            fn abort(&mut self, _: &Reference, _: f64) -> Option<Leg> {
                None
            }
        }
        self.fly_piloted(
            Leg {
                references: trajectory.samples.to_vec(),
                captures: captures.to_vec(),
            },
            &mut Watch(on_capture),
        )
    }

    /// How fast trajectory time's rate changes, 1/s: down to 0 over [`BRAKE_S`] while
    /// `holding`, else back up to 1 (never past either end within a step).
    fn rate_change(&self, rate: f64, holding: bool) -> f64 {
        if holding {
            -(1.0 / BRAKE_S).min(rate / self.dt_s)
        } else {
            ((1.0 - rate) / self.dt_s).min(1.0 / BRAKE_S)
        }
    }

    /// Flies `first` and whatever legs `pilot` adds, and returns the log.
    ///
    /// # How it works
    ///
    /// 1. The reference runs on *trajectory time*, which advances with the sim clock at a rate
    ///    between 0 and 1. While the estimate is dead reckoning (frozen or rejected odometry)
    ///    the rate ramps down to 0 over [`BRAKE_S`]: the UAV slows along its own path and
    ///    holds. When the odometry is accepted again it ramps back up. Without an outage the
    ///    rate is 1 and trajectory time is the sim time.
    /// 2. A frame is taken when trajectory time passes each of the leg's capture times. Its
    ///    true state is that of its exposure; the belief is the odometry at its stamp.
    /// 3. After the leg's last frame, the pilot may give a new leg (it starts from the
    ///    current reference); otherwise the count is reported there.
    /// 4. A hold longer than [`HOLD_TIMEOUT_S`] asks the pilot for the way home, which is
    ///    flown without holding; the count is reported then.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for an invalid leg (empty or unsorted).
    pub fn fly_piloted(mut self, first: Leg, pilot: &mut dyn Pilot) -> Result<FlightLog> {
        let check = |leg: &Leg| -> Result<()> {
            Trajectory::new(&leg.references)?;
            if leg.captures.windows(2).any(|w| w[1] < w[0])
                || leg.captures.iter().any(|t| !t.is_finite())
            {
                return Err(SimError::Invalid {
                    what: "captures".into(),
                    message: "capture times must be finite and sorted".into(),
                });
            }
            Ok(())
        };
        check(&first)?;
        let mut leg = first;
        let mut leg_index = 0;
        let mut leg_start = 0.0f64;
        let mut lost = 0.0f64;
        let mut rate = 1.0f64;
        let mut trace =
            Vec::with_capacity((Trajectory::new(&leg.references)?.end_s() * 50.0) as usize + 64);
        let mut events = Vec::new();
        let mut untrusted: Vec<(f64, f64)> = Vec::new();
        let mut next_capture = 0;
        let mut reported = false;
        let mut aborted = false;
        let mut hold_since: Option<f64> = None;
        // Since when the UAV has been stopped at a view, waiting to be ready.
        let mut settling: Option<f64> = None;
        let (mut max_err, mut sum_sq, mut n_err) = (0.0f64, 0.0f64, 0u64);
        let mut max_tilt = 0.0f64;
        if leg.captures.is_empty() {
            self.referee.report(0.0);
            reported = true;
        }
        let clock_offset = self.faults.clock_offset_s();
        let stale_lag = self.faults.faults.frame_stale.lag_s;
        // The stream's next tick.
        let mut next_tick = 0u64;
        loop {
            // Every leg was checked when it was adopted.
            let trajectory = Trajectory::checked(&leg.references);
            let t = self.time_s();
            let tau = t - leg_start - lost;
            // The rate's change this step, as the step below makes it (stopped at a view, it
            // stays 0: no feed-forward acceleration towards a reference that does not move).
            let rate_dot = self.rate_change(
                rate,
                (hold_since.is_some() && !aborted) || settling.is_some(),
            );
            if self.steps.is_multiple_of(self.substeps) {
                let r = trajectory.at(tau);
                let reference = if rate == 1.0 && rate_dot == 0.0 {
                    r
                } else {
                    Reference {
                        velocity: r.velocity * rate,
                        acceleration: r.acceleration * (rate * rate) + r.velocity * rate_dot,
                        yaw_rate: r.yaw_rate * rate,
                        ..r
                    }
                };
                let estimate = self.control(&reference);
                trace.push(TraceRow {
                    state: self.state(),
                    odometry: estimate.state,
                    reference: reference.position,
                    reference_yaw: reference.yaw,
                });
                // The camera's stream, at control ticks: the belief at a tick is the estimate
                // the controller was given (a stamp off the tick is looked up in the trace).
                if self.stream_hz > 0.0 && t + 1e-9 >= next_tick as f64 / self.stream_hz {
                    let k = next_tick;
                    next_tick = (t * self.stream_hz + 1e-9).floor() as u64 + 1;
                    let (fault, exposure, stamp) =
                        frame_timing(&self.faults, stream_key(k), t, (stale_lag, clock_offset));
                    let trusted = estimate.distrust.is_none()
                        && trusted_at(&untrusted, stamp)
                        && hold_since.is_none();
                    pilot.streamed(Capture {
                        index: k as usize,
                        leg: leg_index,
                        reference,
                        truth: if exposure == t {
                            self.state()
                        } else {
                            self.truth_at(exposure)
                        },
                        odometry: if stamp == t {
                            estimate.state
                        } else {
                            belief_at(&trace, stamp)
                        },
                        stamp_s: stamp,
                        requested_s: t,
                        trusted,
                        fault,
                        waited_s: 0.0,
                        ready: true,
                    });
                }
                match (estimate.distrust, hold_since) {
                    (Some(why), None) => {
                        hold_since = Some(estimate.since_s);
                        untrusted.push((estimate.since_s, f64::INFINITY));
                        if !aborted {
                            events.push(FlightEvent::Hold { t_s: t, why });
                        }
                    }
                    (None, Some(since)) => {
                        hold_since = None;
                        if let Some(u) = untrusted.last_mut() {
                            u.1 = t;
                        }
                        events.push(FlightEvent::Resume {
                            t_s: t,
                            outage_s: t - since,
                        });
                    }
                    _ => {}
                }
                if let Some(since) = hold_since
                    && !aborted
                    && t - since > HOLD_TIMEOUT_S
                    && let Some(home) = pilot.abort(&trajectory.at(tau), t)
                {
                    check(&home)?;
                    events.push(FlightEvent::Abort { t_s: t });
                    aborted = true;
                    leg = home;
                    leg_index += 1;
                    leg_start = t;
                    lost = 0.0;
                    rate = 1.0;
                    next_capture = leg.captures.len();
                    if !reported {
                        self.referee.report(t);
                        reported = true;
                    }
                    continue;
                }
            }
            let rate_dot = self.rate_change(
                rate,
                (hold_since.is_some() && !aborted) || settling.is_some(),
            );
            let next_rate = (rate + rate_dot * self.dt_s).clamp(0.0, 1.0);
            // Trajectory time lost this step (0 at the full rate).
            if rate < 1.0 || next_rate < 1.0 {
                lost += self.dt_s * (1.0 - 0.5 * (rate + next_rate));
            }
            rate = next_rate;
            let state = self.step();
            let t = state.t_s;
            let tau = t - leg_start - lost;
            if tau <= trajectory.end_s() {
                let e = (state.position.coords - trajectory.at(tau).position).norm();
                max_err = max_err.max(e);
                sum_sq += e * e;
                n_err += 1;
            }
            max_tilt = max_tilt.max(state.tilt_rad());
            while next_capture < leg.captures.len() && tau >= leg.captures[next_capture] {
                let at = trajectory.at(leg.captures[next_capture]);
                let belief = self.estimator.last().map_or(state, |e| e.state);
                let (waited_s, ready) = match settling {
                    None if !pilot.ready(&belief, &at) => {
                        if at.velocity.norm() * rate > MAX_STOP_SPEED_M_S {
                            // Too fast to stop at: taken as it is.
                            (0.0, false)
                        } else {
                            // Stop at the view: trajectory time stays at the capture's.
                            settling = Some(t);
                            lost = t - leg_start - leg.captures[next_capture];
                            rate = 0.0;
                            break;
                        }
                    }
                    None => (0.0, true),
                    Some(since) if t - since < SETTLE_TIMEOUT_S && !pilot.ready(&belief, &at) => {
                        break;
                    }
                    Some(since) => {
                        settling = None;
                        (t - since, t - since < SETTLE_TIMEOUT_S)
                    }
                };
                let (fault, exposure, stamp) = frame_timing(
                    &self.faults,
                    capture_key(leg_index, next_capture),
                    t,
                    (stale_lag, clock_offset),
                );
                let odometry = if stamp == t {
                    self.belief_now()
                } else {
                    belief_at(&trace, stamp)
                };
                let trusted = trusted_at(&untrusted, stamp) && hold_since.is_none();
                let r = trajectory.at(tau);
                let reference = if rate == 1.0 {
                    r
                } else {
                    Reference {
                        velocity: r.velocity * rate,
                        acceleration: r.acceleration * (rate * rate),
                        yaw_rate: r.yaw_rate * rate,
                        ..r
                    }
                };
                pilot.captured(Capture {
                    index: next_capture,
                    leg: leg_index,
                    reference,
                    truth: if exposure == t {
                        state
                    } else {
                        self.truth_at(exposure)
                    },
                    odometry,
                    stamp_s: stamp,
                    requested_s: t,
                    trusted,
                    fault,
                    waited_s,
                    ready,
                });
                next_capture += 1;
                if next_capture == leg.captures.len() && !reported {
                    match pilot.next_leg(&trajectory.at(tau), t) {
                        Some(next) => {
                            check(&next)?;
                            events.push(FlightEvent::Replan {
                                t_s: t,
                                captures: next.captures.len(),
                            });
                            leg = next;
                            leg_index += 1;
                            leg_start = t;
                            lost = 0.0;
                            next_capture = 0;
                            if leg.captures.is_empty() {
                                self.referee.report(t);
                                reported = true;
                            }
                            break;
                        }
                        None => {
                            self.referee.report(t);
                            reported = true;
                        }
                    }
                }
            }
            if self.referee.finished() {
                break;
            }
        }
        let trajectory = Trajectory::checked(&leg.references);
        let tau = self.time_s() - leg_start - lost;
        let odometry = self.odometry();
        trace.push(TraceRow {
            state: self.state(),
            odometry,
            reference: trajectory.at(tau).position,
            reference_yaw: trajectory.at(tau).yaw,
        });
        Ok(FlightLog {
            verdict: self.referee.verdict(),
            trace,
            steps: self.steps,
            max_tracking_error_m: max_err,
            rms_tracking_error_m: if n_err > 0 {
                (sum_sq / n_err as f64).sqrt()
            } else {
                0.0
            },
            max_tilt_rad: max_tilt,
            faults: self.faults.events.clone(),
            events,
        })
    }
}

/// The fault of the frame of fault key `key` asked for at `t`, its exposure and its stamp: a
/// stale frame was exposed `stale_lag` before, and the camera's clock is `clock_offset` off.
fn frame_timing(
    faults: &FaultPlan,
    key: usize,
    t: f64,
    (stale_lag, clock_offset): (f64, f64),
) -> (Option<FrameFault>, f64, f64) {
    let fault = faults.frame(key);
    let exposure = if fault == Some(FrameFault::Stale) {
        t - stale_lag
    } else {
        t
    };
    (fault, exposure, exposure + clock_offset)
}

/// Whether a belief at `stamp` lies outside every outage of `untrusted` (from, to).
fn trusted_at(untrusted: &[(f64, f64)], stamp: f64) -> bool {
    !untrusted
        .iter()
        .any(|&(a, b)| stamp >= a - 1e-9 && stamp <= b + 1e-9)
}

/// The frame-fault stream's key of the camera stream's tick `k` ([`Simulator::with_stream`]):
/// apart from the captures' of the first 2^14 legs ([`capture_key`]).
pub fn stream_key(k: u64) -> usize {
    (1 << 30) | (k as usize & ((1 << 30) - 1))
}

/// The frame-fault stream's key of a leg's capture (the first leg's captures are the views).
pub fn capture_key(leg: usize, index: usize) -> usize {
    leg << 16 | index
}

/// The belief at `t_s` from the trace: the last row at or before it, moved on by its
/// velocity (the pose lookup of a stamp between or after the control ticks).
fn belief_at(trace: &[TraceRow], t_s: f64) -> UavState {
    let i = trace.partition_point(|r| r.odometry.t_s <= t_s);
    let row = if i == 0 {
        trace.first()
    } else {
        trace.get(i - 1)
    };
    match row {
        Some(r) => {
            let mut s = r.odometry;
            s.position += s.velocity * (t_s - s.t_s);
            s.t_s = t_s;
            s
        }
        None => UavState {
            t_s,
            position: Point3::origin(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            angular_velocity_body: Vector3::zeros(),
        },
    }
}
