//! The UAV's flight controller: the organisers' role, not the teams'.
//!
//! A cascade, as the ICUAS 2024 stack flew it (`uav_ros_control`'s position → velocity PID
//! feeding ArduPilot's attitude loop):
//!
//! 1. **Position** (50 Hz): `v_cmd = v_ref + Kp (p_ref − p)`.
//! 2. **Velocity** (50 Hz): `a_cmd = a_ref + Kv (v_cmd − v) + Ki ∫(v_cmd − v)`; the horizontal
//!    part is cut so that the thrust vector `m (a_cmd + g e_z)` leans at most
//!    [`Gains::max_tilt_rad`] (30°), and its length is kept within the rotors' thrust range.
//! 3. **Attitude** (every physics step, as ArduPilot's fast inner loop): the desired body z axis
//!    is the thrust direction, the desired heading the reference yaw; the torque is the
//!    geometric SO(3) PD law of Lee, Leok & McClamroch (2010),
//!    `τ = J (−k_R e_R − k_ω e_ω) + ω × J ω`, with `e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨`.
//!    The collective thrust is the commanded force projected on the actual body z axis, so the
//!    UAV must tilt to accelerate sideways, and the camera, fixed to the body, tilts with it.
//!
//! With perfect attitude the translational error obeys `ë + Kv ė + Kv Kp e = 0`: the default
//! gains (Kp 2, Kv 4) give ω_n = 2.8 rad/s and ζ = 0.71; the attitude loop (k_R 400, k_ω 36)
//! has ω_n = 20 rad/s, ζ = 0.9, seven times faster. Everything is f64 and allocation-free.

use crate::state::UavState;
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.81;

/// The airframe: mass, inertia and actuator limits (the competition's 9 kg quadrotor in X).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Airframe {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Principal moments of inertia about body x, y, z, kg·m².
    pub inertia_kg_m2: [f64; 3],
    /// Distance from the centre to each rotor axis, m (arms at ±45° and ±135°).
    pub arm_m: f64,
    /// Rotor radius, m.
    pub rotor_radius_m: f64,
    /// Height of the rotor discs above the body centre, m.
    pub rotor_height_m: f64,
    /// Half-extents of the central body box (x, y, z), m.
    pub body_half_extents_m: [f64; 3],
    /// Largest total thrust as a multiple of the weight.
    pub thrust_to_weight: f64,
    /// Largest torque magnitude about any axis, N·m.
    pub max_torque_nm: f64,
}

impl Airframe {
    /// The ICUAS 2024 competition UAV: 9 kg, arm 0.52 m, rotor radius 0.285 m. The inertia is
    /// that of the mass spread over a 0.8 m-wide frame (the organisers did not publish it).
    pub fn icuas24() -> Self {
        Self {
            mass_kg: 9.0,
            inertia_kg_m2: [0.36, 0.36, 0.64],
            arm_m: 0.52,
            rotor_radius_m: 0.285,
            rotor_height_m: 0.12,
            body_half_extents_m: [0.2, 0.2, 0.12],
            thrust_to_weight: 2.0,
            max_torque_nm: 12.0,
        }
    }

    /// Half of the airframe's width along body x or y (rotor tips included), m.
    pub fn half_width_m(&self) -> f64 {
        self.arm_m * std::f64::consts::FRAC_1_SQRT_2 + self.rotor_radius_m
    }

    /// The largest horizontal distance from the centre to any part, m (a rotor tip on the
    /// arm's diagonal).
    pub fn radius_m(&self) -> f64 {
        self.arm_m + self.rotor_radius_m
    }

    /// The hover thrust, N.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * GRAVITY
    }
}

/// Controller gains and limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Position gain, 1/s.
    pub position: f64,
    /// Velocity gain, 1/s.
    pub velocity: f64,
    /// Velocity integral gain, 1/s².
    pub velocity_integral: f64,
    /// Bound on the integral's contribution to the acceleration, m/s².
    pub integral_limit_m_s2: f64,
    /// Attitude gain k_R, 1/s².
    pub attitude: f64,
    /// Angular-rate gain k_ω, 1/s.
    pub rate: f64,
    /// Largest tilt of the thrust vector from vertical, radians.
    pub max_tilt_rad: f64,
    /// Largest commanded speed correction from the position loop, m/s.
    pub max_correction_m_s: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            position: 3.0,
            velocity: 6.0,
            velocity_integral: 2.0,
            integral_limit_m_s2: 2.0,
            attitude: 400.0,
            rate: 36.0,
            max_tilt_rad: 30f64.to_radians(),
            max_correction_m_s: 2.0,
        }
    }
}

/// The reference the controller tracks at one instant (a trajectory sample).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Time, s.
    pub t_s: f64,
    /// Position, m.
    pub position: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Acceleration, m/s².
    pub acceleration: Vector3<f64>,
    /// Heading, radians.
    pub yaw: f64,
    /// Heading rate, rad/s.
    pub yaw_rate: f64,
}

impl Reference {
    /// Hovering at `position` with heading `yaw`.
    pub fn hover(t_s: f64, position: Vector3<f64>, yaw: f64) -> Self {
        Self {
            t_s,
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            yaw,
            yaw_rate: 0.0,
        }
    }
}

/// The actuator command: collective thrust along body z and body torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Thrust along the body z axis, N.
    pub thrust_n: f64,
    /// Torque in the body frame, N·m.
    pub torque_body_nm: Vector3<f64>,
}

/// The cascaded controller with its state (the velocity integral and the held setpoint).
#[derive(Debug, Clone)]
pub struct Controller {
    airframe: Airframe,
    gains: Gains,
    integral: Vector3<f64>,
    /// The thrust vector (world, N) and the attitude setpoint of the last outer-loop tick.
    force_world: Vector3<f64>,
    desired: Rotation3<f64>,
    desired_rate_body: Vector3<f64>,
}

impl Controller {
    /// A controller at hover with heading `yaw`.
    pub fn new(airframe: Airframe, gains: Gains, yaw: f64) -> Self {
        Self {
            airframe,
            gains,
            integral: Vector3::zeros(),
            force_world: Vector3::new(0.0, 0.0, airframe.weight_n()),
            desired: Rotation3::from_axis_angle(&Vector3::z_axis(), yaw),
            desired_rate_body: Vector3::zeros(),
        }
    }

    /// The gains.
    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// The outer loops (position and velocity), run at the control rate with period `dt_s`:
    /// update the thrust vector and the attitude setpoint.
    pub fn update(&mut self, reference: &Reference, estimate: &UavState, dt_s: f64) {
        let g = &self.gains;
        let mut correction = g.position * (reference.position - estimate.position.coords);
        let n = correction.norm();
        if n > g.max_correction_m_s {
            correction *= g.max_correction_m_s / n;
        }
        let v_error = reference.velocity + correction - estimate.velocity;
        self.integral += v_error * dt_s * g.velocity_integral;
        let n = self.integral.norm();
        if n > g.integral_limit_m_s2 {
            self.integral *= g.integral_limit_m_s2 / n;
        }
        let mut a = reference.acceleration + g.velocity * v_error + self.integral;
        // Vertical: between 10 % and the thrust-to-weight ratio of the weight.
        let az_min = -0.9 * GRAVITY;
        let az_max = (self.airframe.thrust_to_weight * 0.95 - 1.0) * GRAVITY;
        a.z = a.z.clamp(az_min, az_max);
        // Tilt: the horizontal part may lean the thrust by at most max_tilt.
        let h_max = (a.z + GRAVITY) * g.max_tilt_rad.tan();
        let h = (a.x * a.x + a.y * a.y).sqrt();
        if h > h_max {
            a.x *= h_max / h;
            a.y *= h_max / h;
        }
        self.force_world = self.airframe.mass_kg * (a + Vector3::new(0.0, 0.0, GRAVITY));
        let b3 = self.force_world.normalize();
        let heading = Vector3::new(reference.yaw.cos(), reference.yaw.sin(), 0.0);
        let b2 = b3.cross(&heading).normalize();
        let b1 = b2.cross(&b3);
        self.desired = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3]));
        // The heading rate, expressed in the desired body frame.
        self.desired_rate_body =
            self.desired.inverse() * Vector3::new(0.0, 0.0, reference.yaw_rate);
    }

    /// The inner (attitude) loop, run every physics step: the actuator command for the
    /// current attitude.
    pub fn command(&self, estimate: &UavState) -> Command {
        let r = estimate.attitude.to_rotation_matrix();
        let rd = self.desired;
        let e = (rd.matrix().transpose() * r.matrix() - r.matrix().transpose() * rd.matrix()) * 0.5;
        let e_r = Vector3::new(e[(2, 1)], e[(0, 2)], e[(1, 0)]);
        let w = estimate.angular_velocity_body;
        let e_w = w - (r.inverse() * rd) * self.desired_rate_body;
        let j = Vector3::from(self.airframe.inertia_kg_m2);
        let alpha = -self.gains.attitude * e_r - self.gains.rate * e_w;
        let mut torque = j.component_mul(&alpha) + w.cross(&j.component_mul(&w));
        let n = torque.norm();
        if n > self.airframe.max_torque_nm {
            torque *= self.airframe.max_torque_nm / n;
        }
        let body_z = r * Vector3::z();
        let thrust = self.force_world.dot(&body_z).clamp(
            0.0,
            self.airframe.thrust_to_weight * self.airframe.weight_n(),
        );
        Command {
            thrust_n: thrust,
            torque_body_nm: torque,
        }
    }

    /// The commanded tilt of the thrust vector from vertical, radians.
    pub fn commanded_tilt_rad(&self) -> f64 {
        let f = self.force_world;
        (f.x * f.x + f.y * f.y).sqrt().atan2(f.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn level(yaw: f64) -> UavState {
        UavState {
            t_s: 0.0,
            position: nalgebra::Point3::origin(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            angular_velocity_body: Vector3::zeros(),
        }
    }

    #[test]
    fn hover_needs_the_weight_and_no_torque() {
        let mut c = Controller::new(Airframe::icuas24(), Gains::default(), 0.3);
        let est = level(0.3);
        c.update(&Reference::hover(0.0, Vector3::zeros(), 0.3), &est, 0.02);
        let cmd = c.command(&est);
        assert!((cmd.thrust_n - 9.0 * GRAVITY).abs() < 1e-9);
        assert!(cmd.torque_body_nm.norm() < 1e-9);
    }

    #[test]
    fn a_large_sideways_error_is_cut_at_the_tilt_limit() {
        let mut c = Controller::new(Airframe::icuas24(), Gains::default(), 0.0);
        let r = Reference::hover(0.0, Vector3::new(100.0, 0.0, 0.0), 0.0);
        c.update(&r, &level(0.0), 0.02);
        assert!((c.commanded_tilt_rad() - 30f64.to_radians()).abs() < 1e-9);
        // Leaning towards +x means a positive pitch torque from level.
        assert!(c.command(&level(0.0)).torque_body_nm.y > 0.0);
    }

    #[test]
    fn heading_error_gives_a_yaw_torque_of_the_right_sign() {
        let mut c = Controller::new(Airframe::icuas24(), Gains::default(), 0.0);
        c.update(
            &Reference::hover(0.0, Vector3::zeros(), 0.5),
            &level(0.0),
            0.02,
        );
        let cmd = c.command(&level(0.0));
        assert!(cmd.torque_body_nm.z > 0.0);
        assert!(cmd.torque_body_nm.x.abs() < 1e-9 && cmd.torque_body_nm.y.abs() < 1e-9);
    }
}
