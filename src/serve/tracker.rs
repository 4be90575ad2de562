//! The organisers' trajectory tracker, as `sim --ros2` runs it: a pose or a list of points in,
//! a time-optimal trajectory (TOPP-RA at the competition's limits) from the current reference,
//! sampled for the UAV's controller.
//!
//! Like the organisers' `uav_ros_tracker`, a new input replaces the trajectory being flown; the
//! new one starts at the current reference (position and heading) from rest, and an empty
//! trajectory message stops the UAV where its reference is. The status is `ACTIVE` while a
//! trajectory runs and `ACCEPT` when the tracker is idle.

use crate::mission::references;
use fruitcount_planner::{Limits, PlanParams, through};
use fruitcount_ros::msg::{MultiDofJointTrajectory, PoseStamped, Quaternion};
use fruitcount_sim::Reference;
use fruitcount_sim::flight::Trajectory;

/// The frames a tracker input may be given in (an empty frame is taken as the world).
pub const INPUT_FRAMES: [&str; 2] = ["world", ""];

/// The tracker.
#[derive(Debug, Clone)]
pub struct Tracker {
    limits: Limits,
    params: PlanParams,
    /// The trajectory being flown, in sim time (at least one reference: the hold).
    references: Vec<Reference>,
}

/// What the tracker says about itself on `/red/tracker/status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Idle: holding its last reference, ready for an input.
    Accept,
    /// Flying a trajectory.
    Active,
}

impl Status {
    /// The organisers' word for it.
    pub fn word(self) -> &'static str {
        match self {
            Status::Accept => "ACCEPT",
            Status::Active => "ACTIVE",
        }
    }
}

impl Tracker {
    /// A tracker holding `hold`, at the organisers' limits.
    pub fn new(hold: Reference) -> Self {
        Self {
            limits: Limits::icuas24(),
            params: PlanParams::default(),
            references: vec![hold],
        }
    }

    fn trajectory(&self) -> Trajectory<'_> {
        // The references are made sorted (a plan's samples, shifted) or are a single hold.
        Trajectory::new(&self.references).unwrap_or_else(|_| unreachable!("sorted references"))
    }

    /// The reference at sim time `t_s` (held after the trajectory's end).
    pub fn at(&self, t_s: f64) -> Reference {
        self.trajectory().at(t_s)
    }

    /// The status at `t_s`.
    pub fn status(&self, t_s: f64) -> Status {
        if t_s < self.trajectory().end_s() {
            Status::Active
        } else {
            Status::Accept
        }
    }

    /// Flies from the current reference at `t_s` through `points` (positions and headings):
    /// the trajectory's duration, s.
    ///
    /// # Errors
    /// A message naming why the points cannot be flown (non-finite values, no motion).
    pub fn fly(&mut self, t_s: f64, points: &[([f64; 3], f64)]) -> Result<f64, String> {
        let now = self.at(t_s);
        let from = ([now.position.x, now.position.y, now.position.z], now.yaw);
        let plan = through(from, points, &self.limits, &self.params).map_err(|e| e.to_string())?;
        let mut refs = references(&plan);
        for r in &mut refs {
            r.t_s += t_s;
        }
        self.references = refs;
        Ok(plan.duration_s)
    }

    /// Stops where the reference is at `t_s` (an empty trajectory input).
    pub fn stop(&mut self, t_s: f64) {
        let now = self.at(t_s);
        self.references = vec![Reference::hover(t_s, now.position, now.yaw)];
    }
}

/// A heading from a quaternion (the rotation about z of a level pose).
///
/// # Errors
/// A quaternion that is not a rotation (near zero, or not finite).
pub fn yaw_of(q: &Quaternion) -> Result<f64, String> {
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(n.is_finite() && n > 1e-6) {
        return Err(format!(
            "the orientation ({}, {}, {}, {}) is not a rotation",
            q.x, q.y, q.z, q.w
        ));
    }
    let (x, y, z, w) = (q.x / n, q.y / n, q.z / n, q.w / n);
    Ok((2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)))
}

fn check_frame(frame: &str) -> Result<(), String> {
    if INPUT_FRAMES.contains(&frame) {
        Ok(())
    } else {
        Err(format!(
            "frame `{frame}`: the tracker takes points in `world` (there is no tf lookup)"
        ))
    }
}

/// The point of a `geometry_msgs/PoseStamped` input.
///
/// # Errors
/// Another frame than the world's, a non-rotation orientation.
pub fn pose_point(m: &PoseStamped) -> Result<([f64; 3], f64), String> {
    check_frame(&m.header.frame_id)?;
    let p = &m.pose.position;
    Ok(([p.x, p.y, p.z], yaw_of(&m.pose.orientation)?))
}

/// The points of a `trajectory_msgs/MultiDOFJointTrajectory` input (each point's first
/// transform; its times, velocities and accelerations are ignored, as the organisers' tracker
/// re-times them).
///
/// # Errors
/// Another frame than the world's, a point without a transform, a non-rotation orientation.
pub fn trajectory_points(m: &MultiDofJointTrajectory) -> Result<Vec<([f64; 3], f64)>, String> {
    check_frame(&m.header.frame_id)?;
    m.points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let t = p
                .transforms
                .first()
                .ok_or_else(|| format!("point {i} has no transform"))?;
            let v = &t.translation;
            let yaw = yaw_of(&t.rotation).map_err(|e| format!("point {i}: {e}"))?;
            Ok(([v.x, v.y, v.z], yaw))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use fruitcount_ros::msg::{Header, Pose, Transform};
    use nalgebra::Vector3;

    fn q_of_yaw(yaw: f64) -> Quaternion {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: (yaw / 2.0).sin(),
            w: (yaw / 2.0).cos(),
        }
    }

    #[test]
    fn yaw_round_trips_and_bad_quaternions_are_refused() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 3.1] {
            assert!((yaw_of(&q_of_yaw(yaw)).unwrap() - yaw).abs() < 1e-12);
        }
        // Not normalised: the same heading.
        let mut q = q_of_yaw(1.0);
        q.z *= 3.0;
        q.w *= 3.0;
        assert!((yaw_of(&q).unwrap() - 1.0).abs() < 1e-12);
        let zero = Quaternion {
            w: 0.0,
            ..Quaternion::IDENTITY
        };
        assert!(yaw_of(&zero).unwrap_err().contains("not a rotation"));
    }

    #[test]
    fn a_pose_is_flown_to_and_held_then_a_new_input_replaces_it() {
        let mut t = Tracker::new(Reference::hover(0.0, Vector3::new(1.5, 1.5, 2.0), 0.0));
        assert_eq!(t.status(0.0), Status::Accept);
        let pose = PoseStamped {
            header: Header::at(0, "world"),
            pose: Pose {
                position: fruitcount_ros::msg::Point {
                    x: 4.5,
                    y: 1.5,
                    z: 2.0,
                },
                orientation: q_of_yaw(1.0),
            },
        };
        let d = t.fly(1.0, &[pose_point(&pose).unwrap()]).unwrap();
        assert_eq!(t.status(1.0 + d / 2.0), Status::Active);
        let end = t.at(1.0 + d + 5.0);
        assert!((end.position - Vector3::new(4.5, 1.5, 2.0)).norm() < 1e-9);
        assert!((end.yaw - 1.0).abs() < 1e-9 && end.velocity.norm() == 0.0);
        assert_eq!(t.status(1.0 + d), Status::Accept);
        // Mid-flight, a new input starts where the reference is.
        let mid = t.at(1.0 + d / 2.0);
        t.fly(1.0 + d / 2.0, &[([1.5, 1.5, 2.0], 0.0)]).unwrap();
        assert!((t.at(1.0 + d / 2.0).position - mid.position).norm() < 1e-9);
        t.stop(1.0 + d);
        let held = t.at(1.0 + d);
        assert_eq!(t.status(1.0 + d), Status::Accept);
        assert!((t.at(100.0).position - held.position).norm() == 0.0);
    }

    #[test]
    fn bad_inputs_are_refused_with_a_reason() {
        let mut t = Tracker::new(Reference::hover(0.0, Vector3::new(1.5, 1.5, 2.0), 0.0));
        assert!(t.fly(0.0, &[([1.5, 1.5, 2.0], 0.0)]).is_err());
        assert!(t.fly(0.0, &[([f64::NAN, 1.5, 2.0], 0.0)]).is_err());
        let mut m = MultiDofJointTrajectory::default();
        m.header.frame_id = "map".into();
        assert!(trajectory_points(&m).unwrap_err().contains("`map`"));
        m.header.frame_id = "world".into();
        m.points.push(Default::default());
        assert!(trajectory_points(&m).unwrap_err().contains("no transform"));
        m.points[0].transforms.push(Transform {
            rotation: Quaternion::IDENTITY,
            ..Default::default()
        });
        assert_eq!(trajectory_points(&m).unwrap(), vec![([0.0, 0.0, 0.0], 0.0)]);
    }
}
