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
//! 3. **Estimate**: an accepted message is the estimate; otherwise the prediction is (dead
//!    reckoning), and [`Estimate::trusted`] is false until a message is accepted again.
//!
//! Without faults the odometry always passes, and the estimate is the odometry itself, bit
//! for bit.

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
}

impl Default for EstimatorParams {
    fn default() -> Self {
        Self {
            gate_m: 0.2,
            imu_bias_m_s2: 0.01,
            bias_bound_m_s2: 0.03,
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
        let fresh = odometry.t_s > self.last_stamp_s;
        self.last_stamp_s = self.last_stamp_s.max(odometry.t_s);
        let Some(last) = self.last else {
            let e = Estimate {
                state: *odometry,
                distrust: None,
                since_s: odometry.t_s,
            };
            self.last = Some(e);
            self.last_accepted_s = odometry.t_s;
            return e;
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
        let e = match distrust {
            None => {
                self.last_accepted_s = odometry.t_s;
                Estimate {
                    state: *odometry,
                    distrust: None,
                    since_s: odometry.t_s,
                }
            }
            Some(d) => Estimate {
                state: predicted,
                distrust: Some(d),
                since_s: self.last_accepted_s,
            },
        };
        self.last = Some(e);
        e
    }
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
