//! The UAV's RGB-D camera: pinhole intrinsics, the mount on the body, the front propellers
//! that intrude into the top of the image, and the UAV pose that carries it.
//!
//! Frames: the body frame is FLU (x forward, y left, z up); the camera's optical frame is the
//! ROS one (x right, y down, z forward). A pixel `(u, v)` (column, row; integer = pixel
//! centre) looks along `((u - cx) / fx, (v - cy) / fy, 1)` in the optical frame, and depth
//! is the optical z of the hit.

use crate::error::Result;
use crate::greenhouse::{BedId, Greenhouse};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::str::FromStr;

/// Pinhole intrinsics and the valid depth range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u.
    pub cx: f64,
    /// Principal point v.
    pub cy: f64,
    /// Nearest valid depth, metres (exclusive).
    pub near_m: f64,
    /// Farthest valid depth, metres (exclusive).
    pub far_m: f64,
}

impl Default for Intrinsics {
    /// The competition camera: 640x480, HFOV 80 deg, fx = fy = 381.362, (cx, cy) =
    /// (320.5, 240.5), depth valid in (0.3, 10) m.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 381.362,
            fy: 381.362,
            cx: 320.5,
            cy: 240.5,
            near_m: 0.3,
            far_m: 10.0,
        }
    }
}

impl Intrinsics {
    /// Projects a point of the optical frame to pixel coordinates, if it is in front.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        (p.z > 0.0).then(|| (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The optical-frame point at pixel `(u, v)` and depth `depth_m`.
    pub fn back_project(&self, u: f64, v: f64, depth_m: f64) -> Point3<f64> {
        Point3::new(
            (u - self.cx) / self.fx * depth_m,
            (v - self.cy) / self.fy * depth_m,
            depth_m,
        )
    }
}

/// One rotor seen by the camera: a two-blade propeller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Propeller {
    /// The hub in the body frame, metres.
    pub hub_in_body: [f64; 3],
    /// Blade radius, metres.
    pub radius_m: f64,
    /// Blade chord at the root and at the tip, metres.
    pub chord_m: [f64; 2],
    /// Blade pitch (rotation about its long axis), radians.
    pub pitch_rad: f64,
    /// The angle of the first blade from body +x towards +y, radians (the blades stand still
    /// in a frame, as in the Gazebo frames).
    pub angle_rad: f64,
}

/// The camera: intrinsics, where it sits on the body, and the propellers it sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// The camera's optical centre in the body frame (the competition mount: 0.2, 0, 0.05).
    pub position_in_body: [f64; 3],
    /// Front-left and front-right propellers (drawn red and blue).
    pub propellers: [Propeller; 2],
}

/// Arm length of the competition quad X, metres.
pub const ARM_M: f64 = 0.52;
/// Rotor radius, metres.
pub const ROTOR_RADIUS_M: f64 = 0.285;

impl Default for Camera {
    /// The competition camera on the competition airframe (rotors at 45 deg on 0.52 m arms,
    /// their plane 0.12 m above the body centre, blades turned so they cross the top corners
    /// of the image as in the Gazebo frames).
    fn default() -> Self {
        let d = ARM_M * std::f64::consts::FRAC_1_SQRT_2;
        let prop = |side: f64| Propeller {
            hub_in_body: [d, side * d, 0.12],
            radius_m: ROTOR_RADIUS_M,
            chord_m: [0.08, 0.015],
            pitch_rad: 0.9,
            angle_rad: -side * 1.15,
        };
        Self {
            intrinsics: Intrinsics::default(),
            position_in_body: [0.2, 0.0, 0.05],
            propellers: [prop(1.0), prop(-1.0)],
        }
    }
}

impl Camera {
    /// The rotation from the optical frame to the body frame.
    pub fn body_from_optical_rotation() -> UnitQuaternion<f64> {
        // Columns: optical x (right) = -body y, optical y (down) = -body z, optical z = body x.
        let m = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
    }

    /// The optical frame to the body frame.
    pub fn body_from_camera(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.position_in_body)),
            Self::body_from_optical_rotation(),
        )
    }

    /// The optical frame to the world frame for a UAV pose.
    pub fn world_from_camera(&self, pose: &UavPose) -> Isometry3<f64> {
        pose.world_from_body() * self.body_from_camera()
    }
}

/// A UAV pose: position of the body centre and attitude (roll, pitch, yaw; ZYX order).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavPose {
    /// Body centre in the world, metres.
    pub position: Point3<f64>,
    /// Roll about body x, radians.
    pub roll: f64,
    /// Pitch about body y, radians.
    pub pitch: f64,
    /// Yaw about world z, radians (0: facing +x).
    pub yaw: f64,
}

impl UavPose {
    /// A level pose.
    pub fn level(position: Point3<f64>, yaw: f64) -> Self {
        Self {
            position,
            roll: 0.0,
            pitch: 0.0,
            yaw,
        }
    }

    /// The body frame to the world frame.
    pub fn world_from_body(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.position.coords),
            UnitQuaternion::from_euler_angles(self.roll, self.pitch, self.yaw),
        )
    }
}

/// Which aisle a bed is seen from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AisleSide {
    /// The low-x side, looking towards +x.
    West,
    /// The high-x side, looking towards -x.
    East,
}

impl FromStr for AisleSide {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "west" | "w" => Ok(AisleSide::West),
            "east" | "e" => Ok(AisleSide::East),
            _ => Err(format!("unknown side `{s}`: expected west or east")),
        }
    }
}

/// Where a standard view of a bed is taken from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewParams {
    /// Horizontal distance from the plant plane to the camera, metres.
    pub standoff_m: f64,
    /// Camera height above the plant centre, metres.
    pub height_above_plant_m: f64,
}

impl Default for ViewParams {
    /// The paper's viewpoint: 3 m from the plant plane, plant centre height + 0.7 m.
    fn default() -> Self {
        Self {
            standoff_m: 3.0,
            height_above_plant_m: 0.7,
        }
    }
}

impl Camera {
    /// `view` with its height lowered, when this camera's vertical field of view would cut off
    /// the bottom of a plant `plant_half_height_m` high about its centre (with a 10 % margin)
    /// at the view's standoff; `view` itself otherwise (the competition camera keeps the
    /// paper's + 0.7 m).
    pub fn fit_view(&self, view: &ViewParams, plant_half_height_m: f64) -> ViewParams {
        let k = &self.intrinsics;
        // Below the optical axis, the image reaches (height - 1 - cy) / fy of the distance.
        let below = (k.height as f64 - 1.0 - k.cy) / k.fy * view.standoff_m;
        let highest = below - 1.1 * plant_half_height_m;
        ViewParams {
            height_above_plant_m: view.height_above_plant_m.min(highest),
            ..*view
        }
    }

    /// The level UAV pose whose camera looks squarely at a bed's plant plane from one aisle,
    /// centred on the bed's middle slot.
    ///
    /// # Errors
    /// [`crate::SimError::BadPose`] if that camera or body position is outside the arena or
    /// inside an obstacle.
    pub fn bed_view(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        side: AisleSide,
        view: &ViewParams,
    ) -> Result<UavPose> {
        let b = greenhouse.bed(bed);
        let (sign, yaw) = match side {
            AisleSide::West => (-1.0, 0.0),
            AisleSide::East => (1.0, PI),
        };
        let camera = Point3::new(
            b.plant_plane_x() + sign * view.standoff_m,
            b.slots[1].y,
            b.plant_center_z() + view.height_above_plant_m,
        );
        let offset =
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * Vector3::from(self.position_in_body);
        let pose = UavPose::level(camera - offset, yaw);
        greenhouse.check_free_point(&camera)?;
        greenhouse.check_free_point(&pose.position)?;
        Ok(pose)
    }
}
