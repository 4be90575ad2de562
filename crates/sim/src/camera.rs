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

/// How far a plant's fruit reach from its centre along the slab (model x) and up or down
/// (model z), m: every fruit body of the 22 models (0.42 at most) and of the procedural plants
/// (by construction) lies within it.
pub const FRUIT_REACH_M: f64 = 0.46;

/// How far a fruit stands off the slab's face towards the camera, at most, m (the largest
/// semi-axis across the slab, 0.1 m, beyond the face at 0.05 m).
pub const FRUIT_STANDOFF_M: f64 = 0.15;

/// The tilt a fitted view leaves room for: a frame taken rolled by up to this about the
/// optical axis still holds the whole bed, degrees (calm passes reach 13.5°; beyond the
/// room, the pilot stops and levels before the frame).
pub const VIEW_ROLL_ROOM_DEG: f64 = 10.0;

/// The pitch a fitted view leaves room for, with the roll, degrees (calm passes reach 8.2° off
/// the axis). The room is the competition camera's at the paper's view (3 m, + 0.7 m).
pub const VIEW_PITCH_ROOM_DEG: f64 = 4.0;

/// How much farther than asked a fitted view may stand from the plant plane, m (at 3.5 m the
/// body is 1.3 m from the opposite shelf's tray in a 4 m aisle).
pub const VIEW_STANDOFF_REACH_M: f64 = 0.5;

/// How far inside the image's edges a bed's fruit area must stay, pixels.
pub const FRAME_MARGIN_PX: f64 = 2.0;

/// How much nearer the image's edge than its level view has it a point of a bed's fruit-area
/// outline may come in a tilted frame, where that view holds it with less than this more than
/// [`FRAME_MARGIN_PX`] to spare, pixels (about 6 cm on the fruit's plane through the D435 from
/// 2.5 m).
pub const VIEW_CLIP_SLACK_PX: f64 = 16.0;

/// How many steps [`Camera::outline_margins`] takes along each edge of a fruit area's outline.
pub const OUTLINE_STEPS: usize = 64;

/// Where a bed face's fruit can be: the three slots' [`FRUIT_REACH_M`] along the bed and up
/// and down, on the plane [`FRUIT_STANDOFF_M`] in front of the plant plane on one side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FruitArea {
    /// The plane's x.
    pub x: f64,
    /// Its y range (low, high).
    pub y: [f64; 2],
    /// Its z range (low, high).
    pub z: [f64; 2],
}

impl FruitArea {
    /// The fruit area of `bed`'s face on the side `toward` (−1 west, +1 east) of its plant plane.
    pub fn of(bed: &crate::greenhouse::Bed, toward: f64) -> Self {
        let (c, zc) = (bed.plant_plane_x(), bed.plant_center_z());
        Self {
            x: c + toward * FRUIT_STANDOFF_M,
            y: [
                bed.slots[0].y.min(bed.slots[2].y) - FRUIT_REACH_M,
                bed.slots[0].y.max(bed.slots[2].y) + FRUIT_REACH_M,
            ],
            z: [zc - FRUIT_REACH_M, zc + FRUIT_REACH_M],
        }
    }
}

impl Camera {
    /// The image points of the four corners of a bed face's fruit area (the three slots'
    /// [`FRUIT_REACH_M`], at [`FRUIT_STANDOFF_M`] in front of the plant plane on the camera's
    /// side), seen from `pose`; `None` for a corner behind the camera.
    pub fn bed_corners(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        pose: &UavPose,
    ) -> [Option<(f64, f64)>; 4] {
        self.bed_corners_from(greenhouse, bed, &self.world_from_camera(pose))
    }

    /// [`Camera::bed_corners`] from the camera's pose in the world.
    pub(crate) fn bed_corners_from(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        world_from_camera: &Isometry3<f64>,
    ) -> [Option<(f64, f64)>; 4] {
        let b = greenhouse.bed(bed);
        let camera = world_from_camera.translation.vector;
        let area = FruitArea::of(b, (camera.x - b.plant_plane_x()).signum());
        let (x, [y0, y1], [z0, z1]) = (area.x, area.y, area.z);
        let camera_from_world = world_from_camera.inverse();
        [(y0, z0), (y0, z1), (y1, z0), (y1, z1)].map(|(y, z)| {
            self.intrinsics
                .project(&(camera_from_world * Point3::new(x, y, z)))
        })
    }

    /// Whether a frame taken from `pose` holds the whole of a bed face's fruit area
    /// ([`Camera::bed_corners`]) at least `margin_px` inside the image's edges.
    pub fn sees_bed(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        pose: &UavPose,
        margin_px: f64,
    ) -> bool {
        self.sees_bed_from(greenhouse, bed, &self.world_from_camera(pose), margin_px)
    }

    /// [`Camera::sees_bed`] from the camera's pose in the world.
    pub(crate) fn sees_bed_from(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        world_from_camera: &Isometry3<f64>,
        margin_px: f64,
    ) -> bool {
        let k = &self.intrinsics;
        let (w, h) = (k.width as f64 - 1.0, k.height as f64 - 1.0);
        self.bed_corners_from(greenhouse, bed, world_from_camera)
            .iter()
            .all(|c| {
                c.is_some_and(|(u, v)| {
                    u >= margin_px && v >= margin_px && u <= w - margin_px && v <= h - margin_px
                })
            })
    }

    /// How far inside the image's edges (the nearest edge, pixels; −∞ behind the camera) the
    /// points of a bed face's fruit-area outline are from `pose`: its corners and
    /// [`OUTLINE_STEPS`] − 1 points between each pair of them, in order around it.
    pub fn outline_margins(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        pose: &UavPose,
    ) -> [f64; 4 * OUTLINE_STEPS] {
        let b = greenhouse.bed(bed);
        let world_from_camera = self.world_from_camera(pose);
        let area = FruitArea::of(
            b,
            (world_from_camera.translation.vector.x - b.plant_plane_x()).signum(),
        );
        let camera_from_world = world_from_camera.inverse();
        let k = &self.intrinsics;
        let (w, h) = (k.width as f64 - 1.0, k.height as f64 - 1.0);
        let ([y0, y1], [z0, z1]) = (area.y, area.z);
        let corners = [(y0, z0), (y0, z1), (y1, z1), (y1, z0)];
        std::array::from_fn(|i| {
            let (edge, step) = (i / OUTLINE_STEPS, i % OUTLINE_STEPS);
            let (a, c) = (corners[edge], corners[(edge + 1) % 4]);
            let f = step as f64 / OUTLINE_STEPS as f64;
            let p = Point3::new(area.x, a.0 + f * (c.0 - a.0), a.1 + f * (c.1 - a.1));
            k.project(&(camera_from_world * p))
                .map_or(f64::NEG_INFINITY, |(u, v)| u.min(v).min(w - u).min(h - v))
        })
    }

    /// Whether a frame taken from `pose` holds a bed face's fruit area as well as the level
    /// frame from its planned `view` does: every point of the area's outline
    /// ([`Camera::outline_margins`]) stays [`FRAME_MARGIN_PX`] inside the image, or, where
    /// the view itself holds it with less than [`VIEW_CLIP_SLACK_PX`] more to spare, comes
    /// no more than that slack nearer the edge (or further out) than the view has it.
    ///
    /// Where the view holds the whole area with the slack to spare, this is
    /// [`Camera::sees_bed`] with [`FRAME_MARGIN_PX`]. A view the aisle's wall moves closer
    /// may cut off the ends of a bed's fruit area even level (a narrow camera's); a tilted
    /// pass there must not cut off much more.
    pub fn holds_view(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        view: &UavPose,
        pose: &UavPose,
    ) -> bool {
        let planned = self.outline_margins(greenhouse, bed, view);
        let taken = self.outline_margins(greenhouse, bed, pose);
        planned
            .iter()
            .zip(&taken)
            .all(|(&p, &t)| t >= FRAME_MARGIN_PX.min(p - VIEW_CLIP_SLACK_PX))
    }

    /// How much of the room ([`VIEW_ROLL_ROOM_DEG`], [`VIEW_PITCH_ROOM_DEG`]) the view of
    /// `bed` from `side` leaves: the largest share (in tenths, 0..=1) of it at whose every
    /// corner tilt the bed's fruit area stays in frame; `None` when the fruit are not all seen
    /// over the tray's near rim (with 5 cm to spare) or not even a level frame holds them.
    pub fn view_room(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        side: AisleSide,
        view: &ViewParams,
    ) -> Option<f64> {
        let level = self.bed_view(greenhouse, bed, side, view).ok()?;
        self.pose_room(greenhouse, bed, &level)
    }

    /// `view` fitted to this camera: among the standoffs from `view`'s to
    /// [`VIEW_STANDOFF_REACH_M`] more (5 cm steps) and the heights from `view`'s down to the
    /// plant centre (5 cm steps), the one with the most room for a tilted pass
    /// ([`Camera::view_room`]), the nearest and then the highest of those; where not even a
    /// level frame holds a bed, `view` with its height lowered so that the bottom of the plants
    /// is in frame (with a 10 % margin). The competition camera keeps the paper's view (3 m,
    /// 0.7 m above the plant centre) with the whole room. A tilt beyond a view's room, or a viewpoint that the
    /// aisle's wall moves closer, is left to the pilot's check before each frame
    /// ([`Camera::holds_view`]): it stops and levels at a slow pass, and has a fast pass's
    /// frame recaptured.
    pub fn fit_view(&self, view: &ViewParams, greenhouse: &Greenhouse) -> ViewParams {
        let steps = (VIEW_STANDOFF_REACH_M / 0.05).round() as u32;
        let mut best: Option<(f64, ViewParams)> = None;
        for i in 0..=steps {
            let farther = ViewParams {
                standoff_m: view.standoff_m + 0.05 * f64::from(i),
                ..*view
            };
            if let Some((room, v)) = self.fit_height_room(&farther, greenhouse)
                && best.is_none_or(|(r, _)| room > r + 1e-9)
            {
                best = Some((room, v));
            }
        }
        best.map_or_else(|| self.fit_bottom(view, greenhouse), |(_, v)| v)
    }

    /// At `view`'s standoff, the height (from `view`'s down to the plant centre, in 5 cm
    /// steps) with the most room ([`Camera::view_room`]), the highest of those; `None` if no
    /// height holds a level frame of a bed seen over its rim.
    pub fn fit_height(&self, view: &ViewParams, greenhouse: &Greenhouse) -> Option<ViewParams> {
        self.fit_height_room(view, greenhouse).map(|(_, v)| v)
    }

    fn fit_height_room(
        &self,
        view: &ViewParams,
        greenhouse: &Greenhouse,
    ) -> Option<(f64, ViewParams)> {
        // Any inner bed: every bed face has the same geometry.
        let bed = BedId::from_indices(1, 1, 1);
        let mut best: Option<(f64, ViewParams)> = None;
        for i in 0u32.. {
            let height_above_plant_m = view.height_above_plant_m - 0.05 * f64::from(i);
            if height_above_plant_m < -1e-9 {
                break;
            }
            let v = ViewParams {
                height_above_plant_m,
                ..*view
            };
            if let Some(room) = self.view_room(greenhouse, bed, AisleSide::West, &v)
                && best.is_none_or(|(r, _)| room > r + 1e-9)
            {
                best = Some((room, v));
            }
        }
        best
    }

    /// `view` with its height lowered, when this camera's vertical field of view would cut off
    /// the bottom of the plants (with a 10 % margin) at the view's standoff.
    pub fn fit_bottom(&self, view: &ViewParams, greenhouse: &Greenhouse) -> ViewParams {
        let k = &self.intrinsics;
        let half_height = greenhouse.layout.plants.slab_size[2] / 2.0;
        // Below the optical axis, the image reaches (height - 1 - cy) / fy of the distance.
        let below = (k.height as f64 - 1.0 - k.cy) / k.fy * view.standoff_m;
        let highest = below - 1.1 * half_height;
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
