//! The UAV's state: what the simulator integrates, what the odometry reports, what the
//! controller and the referee read. It has a module of its own so that the flight, the
//! controller and the referee depend on it and not on each other.

use crate::camera::UavPose;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The UAV's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavState {
    /// Time from the mission start, s.
    pub t_s: f64,
    /// Body centre, m.
    pub position: Point3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude, world from body.
    pub attitude: UnitQuaternion<f64>,
    /// Angular velocity in the body frame, rad/s.
    pub angular_velocity_body: Vector3<f64>,
}

impl UavState {
    /// The pose as roll, pitch, yaw (what the camera model takes).
    pub fn pose(&self) -> UavPose {
        let (roll, pitch, yaw) = self.attitude.euler_angles();
        UavPose {
            position: self.position,
            roll,
            pitch,
            yaw,
        }
    }

    /// The tilt of the body z axis from vertical, radians.
    pub fn tilt_rad(&self) -> f64 {
        (self.attitude * Vector3::z()).z.clamp(-1.0, 1.0).acos()
    }
}
