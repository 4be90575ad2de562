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

    fn is_none(&self) -> bool {
        self.wind_force_n == 0.0
            && self.odometry_position_m == 0.0
            && self.odometry_velocity_m_s == 0.0
            && self.odometry_yaw_rad == 0.0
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
    /// Which of the requested capture times.
    pub index: usize,
    /// The true state (where the camera really is).
    pub truth: UavState,
    /// The odometry's state (what the UAV believes).
    pub odometry: UavState,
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
}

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
        })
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

    /// The odometry: the true state with the configured noise.
    pub fn odometry(&mut self) -> UavState {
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

    /// The referee (its running record).
    pub fn referee(&self) -> &Referee {
        &self.referee
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Runs the outer control loops on `reference` (call at the control rate; [`Self::fly`]
    /// does). Returns the odometry the controller used.
    pub fn control(&mut self, reference: &Reference) -> UavState {
        let odometry = self.odometry();
        let dt = 1.0 / f64::from(self.params.control_hz);
        self.controller.update(reference, &odometry, dt);
        odometry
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
        let thrust = state.attitude * Vector3::new(0.0, 0.0, command.thrust_n);
        let torque = state.attitude * command.torque_body_nm;
        let body = &mut self.physics.bodies[self.uav];
        body.reset_forces(false);
        body.reset_torques(false);
        body.add_force(vec_f32(&(thrust + self.wind_n)), true);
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
        mut self,
        trajectory: &Trajectory<'_>,
        captures: &[f64],
        mut on_capture: impl FnMut(Capture),
    ) -> Result<FlightLog> {
        if captures.windows(2).any(|w| w[1] < w[0]) || captures.iter().any(|t| !t.is_finite()) {
            return Err(SimError::Invalid {
                what: "captures".into(),
                message: "capture times must be finite and sorted".into(),
            });
        }
        let mut trace = Vec::with_capacity((trajectory.end_s() * 50.0) as usize + 64);
        let mut next_capture = 0;
        let (mut max_err, mut sum_sq, mut n_err) = (0.0f64, 0.0f64, 0u64);
        let mut max_tilt = 0.0f64;
        if captures.is_empty() {
            self.referee.report(0.0);
        }
        loop {
            let t = self.time_s();
            let reference = trajectory.at(t);
            if self.steps.is_multiple_of(self.substeps) {
                let odometry = self.control(&reference);
                trace.push(TraceRow {
                    state: self.state(),
                    odometry,
                    reference: reference.position,
                    reference_yaw: reference.yaw,
                });
            }
            let state = self.step();
            let t = state.t_s;
            if t <= trajectory.end_s() {
                let e = (state.position.coords - trajectory.at(t).position).norm();
                max_err = max_err.max(e);
                sum_sq += e * e;
                n_err += 1;
            }
            max_tilt = max_tilt.max(state.tilt_rad());
            while next_capture < captures.len() && t >= captures[next_capture] {
                let odometry = self.odometry();
                on_capture(Capture {
                    index: next_capture,
                    truth: state,
                    odometry,
                });
                next_capture += 1;
                if next_capture == captures.len() {
                    self.referee.report(t);
                }
            }
            if self.referee.finished() {
                break;
            }
        }
        let odometry = self.odometry();
        trace.push(TraceRow {
            state: self.state(),
            odometry,
            reference: trajectory.at(self.time_s()).position,
            reference_yaw: trajectory.at(self.time_s()).yaw,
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
        })
    }
}
