//! The UAV's state estimator: odometry checked against an IMU prediction.
//!
//! # How it works
//!
//! At every control tick:
//! 1. **Predict** from the last estimate with the IMU: the attitude and the body rates as
//!    measured, the position and the velocity integrated from the measured acceleration (the
//!    true one plus a constant accelerometer bias, [`EstimatorParams::imu_bias_m_s2`]).
//! 2. **Check** the odometry message. One whose stamp did not advance is *stale* (the odometry
//!    froze). One farther from the prediction than the gate is *rejected* (a jump). The gate is
//!    [`EstimatorParams::gate_m`] plus what the bias can have drifted since the last accepted
//!    message (½ b t²), so that a message after a long outage is not refused for the drift.
//! 3. **Estimate**: an accepted message corrects the prediction by
//!    [`EstimatorParams::odometry_gain`] of their difference (position, velocity, heading: a
//!    complementary filter); otherwise the prediction is the estimate (dead reckoning), and
//!    [`Estimate::trusted`] is false until a message is accepted again.
//!
//! With exact odometry the gain is 1 ([`EstimatorParams::for_odometry_noise`]): the odometry
//! always passes, and the estimate is the odometry itself, bit for bit. With noisy odometry
//! the gain is [`NOISY_ODOMETRY_GAIN`]: white noise of σ per message leaves
//! σ √(k / (2 − k)) in the estimate, a third of it.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::state::UavState;

/// The estimator's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorParams {
    /// How far an odometry message may be from the prediction, m: many times the odometry
    /// noise (σ 1.5 cm in the robustness tests), well under a jump worth rejecting.
    pub gate_m: f64,
    /// The accelerometer's residual bias, m/s² (a MEMS IMU whose bias the filter has been
    /// estimating in flight: about a hundredth).
    pub imu_bias_m_s2: f64,
    /// The bound on that bias the gate allows for, m/s².
    pub bias_bound_m_s2: f64,
    /// The share of an accepted message's difference from the prediction that corrects it,
    /// 0 < k ≤ 1 (1: the message is the estimate).
    pub odometry_gain: f64,
}

/// The gain for an odometry with white noise: the estimate's noise is √(k / (2 − k)) = 0.33
/// of the message's, and the filter follows the odometry with a time constant of
/// dt (1 − k) / k = 80 ms at 50 Hz, against an IMU bias of 0.01 m/s² a lag under 0.1 mm.
pub const NOISY_ODOMETRY_GAIN: f64 = 0.2;

impl EstimatorParams {
    /// The estimator of a stack tuned for its odometry: gain 1 for an exact one,
    /// [`NOISY_ODOMETRY_GAIN`] for a noisy one.
    pub fn for_odometry_noise(noisy: bool) -> Self {
        Self {
            odometry_gain: if noisy { NOISY_ODOMETRY_GAIN } else { 1.0 },
            ..Self::default()
        }
    }
}

impl Default for EstimatorParams {
    fn default() -> Self {
        Self {
            gate_m: 0.2,
            imu_bias_m_s2: 0.01,
            bias_bound_m_s2: 0.03,
            odometry_gain: 1.0,
        }
    }
}

/// Why the estimate is not the odometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distrust {
    /// The odometry stopped updating.
    Stale,
    /// The odometry jumped beyond the plausible motion.
    Rejected,
}

/// The estimate at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The state the controller flies by.
    pub state: UavState,
    /// Why it is dead reckoning, if it is.
    pub distrust: Option<Distrust>,
    /// Since when the odometry has not been accepted, s (the last accepted stamp).
    pub since_s: f64,
}

impl Estimate {
    /// Whether the estimate is the odometry's.
    pub fn trusted(&self) -> bool {
        self.distrust.is_none()
    }
}

/// The estimator's running state.
#[derive(Debug, Clone)]
pub struct Estimator {
    params: EstimatorParams,
    bias: Vector3<f64>,
    last: Option<Estimate>,
    last_stamp_s: f64,
    last_accepted_s: f64,
}

impl Estimator {
    /// An estimator whose IMU bias points along `bias_direction` (normalised; zero: none).
    pub fn new(params: EstimatorParams, bias_direction: Vector3<f64>) -> Self {
        let bias = bias_direction
            .try_normalize(1e-12)
            .map_or(Vector3::zeros(), |d| d * params.imu_bias_m_s2);
        Self {
            params,
            bias,
            last: None,
            last_stamp_s: f64::NEG_INFINITY,
            last_accepted_s: 0.0,
        }
    }

    /// The last estimate.
    pub fn last(&self) -> Option<&Estimate> {
        self.last.as_ref()
    }

    /// One tick at `truth.t_s`: `odometry` is the message received, `truth` what the IMU
    /// measures (attitude, rates, acceleration `accel`), `dt_s` the time since the last tick.
    pub fn update(
        &mut self,
        odometry: &UavState,
        truth: &UavState,
        accel: &Vector3<f64>,
        dt_s: f64,
    ) -> Estimate {
        let e = self.estimate(odometry, truth, accel, dt_s);
        self.last_stamp_s = self.last_stamp_s.max(odometry.t_s);
        if e.trusted() {
            self.last_accepted_s = odometry.t_s;
        }
        self.last = Some(e);
        e
    }

    /// What [`Self::update`] would estimate, without keeping it: the belief at a moment
    /// between ticks (a camera frame's stamp).
    pub fn estimate(
        &self,
        odometry: &UavState,
        truth: &UavState,
        accel: &Vector3<f64>,
        dt_s: f64,
    ) -> Estimate {
        let fresh = odometry.t_s > self.last_stamp_s;
        let Some(last) = self.last else {
            return Estimate {
                state: *odometry,
                distrust: None,
                since_s: odometry.t_s,
            };
        };
        let a = accel + self.bias;
        let mut predicted = last.state;
        predicted.t_s = truth.t_s;
        predicted.position += predicted.velocity * dt_s + a * (0.5 * dt_s * dt_s);
        predicted.velocity += a * dt_s;
        predicted.attitude = truth.attitude;
        predicted.angular_velocity_body = truth.angular_velocity_body;
        let outage = (truth.t_s - self.last_accepted_s).max(0.0);
        let gate = self.params.gate_m + 0.5 * self.params.bias_bound_m_s2 * outage * outage;
        let distrust = if !fresh {
            Some(Distrust::Stale)
        } else if (odometry.position - predicted.position).norm() > gate {
            Some(Distrust::Rejected)
        } else {
            None
        };
        match distrust {
            None => Estimate {
                state: blend(&predicted, odometry, self.params.odometry_gain),
                distrust: None,
                since_s: odometry.t_s,
            },
            Some(d) => Estimate {
                state: predicted,
                distrust: Some(d),
                since_s: self.last_accepted_s,
            },
        }
    }
}

/// The prediction corrected by `k` of the message's difference from it (the message itself
/// for k = 1, bit for bit): position, velocity and heading; roll, pitch and the rates are the
/// IMU's.
fn blend(predicted: &UavState, odometry: &UavState, k: f64) -> UavState {
    if k >= 1.0 {
        return *odometry;
    }
    let mut s = *predicted;
    s.t_s = odometry.t_s;
    s.position += (odometry.position - predicted.position) * k;
    s.velocity += (odometry.velocity - predicted.velocity) * k;
    // The heading difference, as a rotation about the world's z.
    let (_, _, yp) = predicted.attitude.euler_angles();
    let (_, _, yo) = odometry.attitude.euler_angles();
    let dyaw =
        (yo - yp + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    s.attitude = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, dyaw * k) * s.attitude;
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, UnitQuaternion};

    fn state(t: f64, x: f64, vx: f64) -> UavState {
        UavState {
            t_s: t,
            position: Point3::new(x, 0.0, 2.0),
            velocity: Vector3::new(vx, 0.0, 0.0),
            attitude: UnitQuaternion::identity(),
            angular_velocity_body: Vector3::zeros(),
        }
    }

    #[test]
    fn good_odometry_is_the_estimate_bit_for_bit() {
        let mut e = Estimator::new(EstimatorParams::default(), Vector3::x());
        for k in 0..100 {
            let t = k as f64 * 0.02;
            let s = state(t, t, 1.0);
            let est = e.update(&s, &s, &Vector3::zeros(), 0.02);
            assert_eq!(est.state, s);
            assert!(est.trusted());
        }
    }

    #[test]
    fn noisy_odometry_is_filtered_to_the_gains_share_of_its_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let (sigma_p, sigma_v, sigma_yaw) = (0.015, 0.03, 0.5f64.to_radians());
        let params = EstimatorParams::for_odometry_noise(true);
        let k = params.odometry_gain;
        let mut e = Estimator::new(params, Vector3::x());
        let (mut sp, mut sv, mut syaw, mut m) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..20_000 {
            let t = i as f64 * 0.02;
            // A curving flight: 1 m/s along x, a sine across, turning.
            let mut truth = state(t, t, 1.0);
            truth.position.y = (0.5 * t).sin();
            truth.velocity.y = 0.5 * (0.5 * t).cos();
            truth.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1 * t);
            let accel = Vector3::new(0.0, -0.25 * (0.5 * t).sin(), 0.0);
            let mut odo = truth;
            odo.position += Vector3::new(n(), n(), n()) * sigma_p;
            odo.velocity += Vector3::new(n(), n(), n()) * sigma_v;
            odo.attitude =
                UnitQuaternion::from_euler_angles(0.0, 0.0, n() * sigma_yaw) * odo.attitude;
            let est = e.update(&odo, &truth, &accel, 0.02);
            assert!(est.trusted());
            if i >= 100 {
                sp += (est.state.position - truth.position).x.powi(2);
                sv += (est.state.velocity - truth.velocity).y.powi(2);
                syaw += est.state.attitude.angle_to(&truth.attitude).powi(2);
                m += 1.0;
            }
        }
        // White noise of σ through x ← x + k (z − x) leaves σ √(k / (2 − k)); the
        // position also carries the velocity's error, 0.02 s of it per tick (a few per cent).
        let share = (k / (2.0 - k)).sqrt();
        let (rp, rv, ryaw) = (
            (sp / m).sqrt() / sigma_p,
            (sv / m).sqrt() / sigma_v,
            (syaw / m).sqrt() / sigma_yaw,
        );
        assert!((rv / share - 1.0).abs() < 0.05, "velocity {rv} vs {share}");
        assert!((rp / share - 1.0).abs() < 0.08, "position {rp} vs {share}");
        // The heading's prediction is the IMU's attitude: only k of the message's noise stays.
        assert!((ryaw / k - 1.0).abs() < 0.05, "heading {ryaw} vs {k}");
    }

    #[test]
    fn a_frozen_message_is_stale_and_the_prediction_follows_the_imu() {
        let mut e = Estimator::new(EstimatorParams::default(), Vector3::zeros());
        let frozen = state(1.0, 1.0, 1.0);
        e.update(&frozen, &frozen, &Vector3::zeros(), 0.02);
        let mut last = frozen;
        for k in 1..=50 {
            let t = 1.0 + k as f64 * 0.02;
            let truth = state(t, t, 1.0);
            last = e.update(&frozen, &truth, &Vector3::zeros(), 0.02).state;
            assert_eq!(e.last().unwrap().distrust, Some(Distrust::Stale));
        }
        // Constant velocity, no bias: dead reckoning is exact up to rounding.
        assert!((last.position.x - 2.0).abs() < 1e-9, "{:?}", last.position);
        // The thaw: the next fresh message is accepted.
        let back = state(2.02, 2.02, 1.0);
        assert!(e.update(&back, &back, &Vector3::zeros(), 0.02).trusted());
    }

    #[test]
    fn a_jump_beyond_the_gate_is_rejected_until_the_odometry_comes_back() {
        let mut e = Estimator::new(EstimatorParams::default(), Vector3::zeros());
        let s = state(0.0, 0.0, 0.0);
        e.update(&s, &s, &Vector3::zeros(), 0.02);
        for k in 1..=25 {
            let t = k as f64 * 0.02;
            let truth = state(t, 0.0, 0.0);
            let jumped = state(t, 0.5, 0.0);
            let est = e.update(&jumped, &truth, &Vector3::zeros(), 0.02);
            assert_eq!(est.distrust, Some(Distrust::Rejected));
            assert!(est.state.position.x.abs() < 1e-9);
            assert_eq!(est.since_s, 0.0);
        }
        // Within the gate: accepted.
        let near = state(0.52, 0.1, 0.0);
        assert!(e.update(&near, &near, &Vector3::zeros(), 0.02).trusted());
    }
}
