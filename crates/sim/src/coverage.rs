//! Coverage: whether one frame sees a bed face's fruit well enough to count them, computed from
//! the greenhouse's geometry, and the viewpoints that do ([`Camera::view_candidates`]).
//!
//! # How it works
//!
//! A level frame from a UAV pose covers a bed face ([`Camera::covers`]) when, for the face's
//! fruit area ([`FruitArea`]: wherever the three slots' fruit can be):
//! 1. **In frame, with room to tilt.** The area stays [`FRAME_MARGIN_PX`] inside the image at
//!    every corner tilt of [`Coverage::room`] of the room a view leaves ([`VIEW_ROLL_ROOM_DEG`],
//!    [`VIEW_PITCH_ROOM_DEG`]): [`Camera::pose_room`].
//! 2. **Over the tray's rim.** The lowest fruit are seen over the near rim with 5 cm to spare
//!    (also [`Camera::pose_room`]).
//! 3. **Unoccluded.** No obstacle but the face's own tray (trays, posts and pipes, a cylinder by
//!    its box, which only ever occludes more) cuts the line from the camera to any point of a
//!    grid over the area ([`OCCLUSION_GRID`]).
//! 4. **At the detector's resolution.** No point of the area is farther from the camera than
//!    [`Coverage::max_range_m`]. The detector's thresholds scale with the plane's depth, but
//!    its filters are whole pixels; the candidates ask for at most [`CANDIDATE_RANGE_SHARE`] of
//!    the standard view's range, where the detector is shown exact, so no fruit is much smaller
//!    in a chosen frame than there.
//!
//! The candidates of a face ([`Camera::view_candidates`]) are the level poses around its
//! standard view that cover it nearly as well: the height in [`CANDIDATE_HEIGHT_STEP_M`] steps,
//! the place along the aisle in [`CANDIDATE_ALONG_STEP_M`] steps and the standoff in
//! [`CANDIDATE_STANDOFF_STEP_M`] steps, at the standard view's yaw. A farther standoff widens
//! the band of heights a narrow camera may see the face from (over the rim, and the plants'
//! bottom still in frame); it is what gives the D435 any choice. The yaw is not varied: a turned
//! camera sees the face's far end farther away (rule 4) for a turn of a few degrees less.
//!
//! In the ICUAS greenhouse no frame covers two faces (computed over every candidate of every
//! face, for the competition camera and the D435, even with no room to tilt and half a metre
//! more range): the levels are 2.8 m apart, a level frame from between two levels sees the upper
//! bed's fruit from below its tray's rim, and two shelf units along an aisle are 7.5 m apart.

use crate::camera::{
    Camera, FRAME_MARGIN_PX, FRUIT_REACH_M, FRUIT_STANDOFF_M, FruitArea, UavPose,
    VIEW_PITCH_ROOM_DEG, VIEW_ROLL_ROOM_DEG,
};
use crate::geometry::Aabb;
use crate::greenhouse::{BedId, Greenhouse, ObstacleKind};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// The grid of points over a fruit area whose lines of sight [`Camera::covers`] checks: along
/// the bed, and up.
pub const OCCLUSION_GRID: [usize; 2] = [13, 5];

/// The step of a candidate's height, m.
pub const CANDIDATE_HEIGHT_STEP_M: f64 = 0.1;

/// How far a candidate's height may be from the standard view's, m (either way).
pub const CANDIDATE_HEIGHT_REACH_M: f64 = 1.2;

/// The step of a candidate's place along the aisle, m.
pub const CANDIDATE_ALONG_STEP_M: f64 = 0.2;

/// How far along the aisle a candidate may be from the standard view, m (either way).
pub const CANDIDATE_ALONG_REACH_M: f64 = 0.6;

/// The least share of the tilt room a candidate leaves, where its standard view leaves more:
/// half (5° of roll with 2° of pitch). The default strategy's steady passes are tilted about 3°
/// at a view; asking for the standard view's whole room left the competition camera 0.5 m of
/// height to choose from and no place along the aisle. Over the first 60 missions of seed 1
/// (ideal camera) the pilot levelled for 0.4 s in all and counted exactly; with 0.3 of the room
/// and [`CANDIDATE_RANGE_SHARE`] 1.15 one mission missed a fruit.
pub const CANDIDATE_MIN_ROOM: f64 = 0.5;

/// How much farther than in its standard view a candidate may see a face's farthest fruit: 10 %
/// (each fruit at least 91 % of its size in the standard view's image, where the detector is
/// shown exact).
pub const CANDIDATE_RANGE_SHARE: f64 = 1.1;

/// The step of a candidate's standoff, m.
pub const CANDIDATE_STANDOFF_STEP_M: f64 = 0.2;

/// How much farther from the plant plane than the standard view a candidate may stand, m.
pub const CANDIDATE_FARTHER_M: f64 = 0.4;

/// How much nearer to the plant plane than the standard view a candidate may stand, m.
pub const CANDIDATE_NEARER_M: f64 = 0.2;

/// Why a bed face's standard view does not cover it ([`Camera::standard_coverage`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotCovered {
    /// Its lowest fruit are not seen over the tray's near rim.
    UnderRim,
    /// Not even its level frame holds the whole fruit area.
    Clipped,
    /// An obstacle other than its own tray cuts a line of sight to the fruit area.
    Occluded,
}

impl std::fmt::Display for NotCovered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NotCovered::UnderRim => "the tray's rim hides its lowest fruit from the standard view",
            NotCovered::Clipped => {
                "the standard view's level frame cuts off part of its fruit area"
            }
            NotCovered::Occluded => {
                "an obstacle hides part of its fruit area from the standard view"
            }
        })
    }
}

/// What a frame must give to cover a face (see the module header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// The least share (0..=1) of the tilt room at whose every corner the fruit area stays in
    /// frame.
    pub room: f64,
    /// The farthest a point of the fruit area may be from the camera, m.
    pub max_range_m: f64,
}

impl Camera {
    /// How much of the room ([`VIEW_ROLL_ROOM_DEG`], [`VIEW_PITCH_ROOM_DEG`]) a frame from the
    /// level pose `pose` leaves to a bed face: the largest share (in tenths, 0..=1) at whose
    /// every corner tilt the face's fruit area stays in frame; `None` when the fruit are not all
    /// seen over the tray's near rim (with 5 cm to spare) or not even the level frame holds
    /// them.
    pub fn pose_room(&self, greenhouse: &Greenhouse, bed: BedId, pose: &UavPose) -> Option<f64> {
        if !self.sees_over_rim(greenhouse, bed, pose) {
            return None;
        }
        (0..=10)
            .rev()
            .map(|k| f64::from(k) / 10.0)
            .find(|&share| self.holds_tilted(greenhouse, bed, pose, share))
    }

    /// Whether the lowest fruit of a bed face are seen from `pose`'s camera over the tray's near
    /// rim, with 5 cm to spare (in the vertical plane across the bed, where the rim is a line).
    pub fn sees_over_rim(&self, greenhouse: &Greenhouse, bed: BedId, pose: &UavPose) -> bool {
        let level = UavPose::level(pose.position, pose.yaw);
        let camera = Point3::from(self.world_from_camera(&level).translation.vector);
        sees_over_rim_from(greenhouse, bed, &camera)
    }

    /// Whether the frames from the level pose `pose` rolled and pitched by `share` of the room
    /// ([`VIEW_ROLL_ROOM_DEG`], [`VIEW_PITCH_ROOM_DEG`]), at each corner tilt and level, hold a
    /// bed face's fruit area [`FRAME_MARGIN_PX`] inside the image.
    pub fn holds_tilted(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        pose: &UavPose,
        share: f64,
    ) -> bool {
        let tilts = Tilts::new(self, pose.yaw, share);
        self.holds_tilts(greenhouse, bed, &pose.position, &tilts)
    }

    /// [`Camera::holds_tilted`] at the body position `position`, with the tilts' rotations given.
    fn holds_tilts(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        position: &Point3<f64>,
        tilts: &Tilts,
    ) -> bool {
        (0..tilts.attitudes.len()).all(|k| {
            let world_from_camera = tilts.world_from_camera(position, k);
            self.sees_bed_from(greenhouse, bed, &world_from_camera, FRAME_MARGIN_PX)
        })
    }

    /// The farthest point of a bed face's fruit area (on the camera's side) from the camera at
    /// `pose`, m.
    pub fn fruit_range(&self, greenhouse: &Greenhouse, bed: BedId, pose: &UavPose) -> f64 {
        let camera = Point3::from(self.world_from_camera(pose).translation.vector);
        fruit_range_from(greenhouse, bed, &camera)
    }

    /// Whether no obstacle but the face's own tray cuts a line of sight from the camera at
    /// `pose` to a bed face's fruit area (the [`OCCLUSION_GRID`] over it).
    pub fn sees_fruit_area_unoccluded(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        pose: &UavPose,
    ) -> bool {
        let boxes = occluders(greenhouse, bed, None);
        let camera = Point3::from(self.world_from_camera(pose).translation.vector);
        unoccluded_from(greenhouse, bed, &camera, &boxes)
    }

    /// Whether a level frame from `pose` covers a bed face as `need` asks (the module header's
    /// four rules; the cheap ones first).
    pub fn covers(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        pose: &UavPose,
        need: &Coverage,
    ) -> bool {
        self.covers_among(
            greenhouse,
            bed,
            &pose.position,
            &Tilts::new(self, pose.yaw, need.room),
            need,
            &occluders(greenhouse, bed, None),
        )
    }

    /// [`Camera::covers`] from the level pose at body position `position` whose tilts are
    /// `tilts` (their share of the room `need.room`), with the occluding obstacles' boxes
    /// given.
    fn covers_among(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        position: &Point3<f64>,
        tilts: &Tilts,
        need: &Coverage,
        boxes: &[Aabb],
    ) -> bool {
        let camera = tilts.camera_at(position);
        fruit_range_from(greenhouse, bed, &camera) <= need.max_range_m + 1e-9
            && sees_over_rim_from(greenhouse, bed, &camera)
            && self.holds_tilts(greenhouse, bed, position, tilts)
            && unoccluded_from(greenhouse, bed, &camera, boxes)
    }

    /// What a face's candidates must give, from its standard view `standard`
    /// ([`Camera::view_candidates`]): as much of the tilt room as it leaves (or
    /// [`CANDIDATE_MIN_ROOM`], whichever is less) and at most [`CANDIDATE_RANGE_SHARE`] of its
    /// range.
    ///
    /// # Errors
    /// Why the standard view does not cover the face itself, when it does not: then no pose
    /// around it is sought, and a mission flies the standard view and says so.
    pub fn standard_coverage(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        standard: &UavPose,
    ) -> Result<Coverage, NotCovered> {
        if !self.sees_over_rim(greenhouse, bed, standard) {
            return Err(NotCovered::UnderRim);
        }
        let room = self
            .pose_room(greenhouse, bed, standard)
            .ok_or(NotCovered::Clipped)?;
        if !self.sees_fruit_area_unoccluded(greenhouse, bed, standard) {
            return Err(NotCovered::Occluded);
        }
        Ok(Coverage {
            room: room.min(CANDIDATE_MIN_ROOM),
            max_range_m: self.fruit_range(greenhouse, bed, standard) * CANDIDATE_RANGE_SHARE,
        })
    }

    /// The level poses around `standard` (a view of `bed`, e.g. [`Camera::bed_view`]'s) that cover the face nearly as well as it does: at least its room
    /// or [`CANDIDATE_MIN_ROOM`], whichever is less, and at most [`CANDIDATE_RANGE_SHARE`] of its
    /// range; the module header says which poses are tried. `standard` itself comes first; the
    /// camera and the body stay out of obstacles. A standard view that does not itself cover
    /// the face (its level frame clips the fruit area) has no other candidate.
    pub fn view_candidates(
        &self,
        greenhouse: &Greenhouse,
        bed: BedId,
        standard: &UavPose,
    ) -> Vec<UavPose> {
        let mut out = vec![*standard];
        let Ok(need) = self.standard_coverage(greenhouse, bed, standard) else {
            return out;
        };
        let nh = (CANDIDATE_HEIGHT_REACH_M / CANDIDATE_HEIGHT_STEP_M).round() as i32;
        let na = (CANDIDATE_ALONG_REACH_M / CANDIDATE_ALONG_STEP_M).round() as i32;
        // Only what can stand between a candidate's camera and the area can occlude it.
        let reach = Vector3::new(
            CANDIDATE_FARTHER_M.max(CANDIDATE_NEARER_M) + 0.5,
            CANDIDATE_ALONG_REACH_M + 0.5,
            CANDIDATE_HEIGHT_REACH_M + 0.5,
        );
        let camera = Point3::from(self.world_from_camera(standard).translation.vector);
        let boxes = occluders(
            greenhouse,
            bed,
            Some(Aabb::new(camera - reach, camera + reach)),
        );
        // Every candidate has the standard view's yaw and is tilted by the same share of the
        // room: one set of rotations for all of them.
        let tilts = Tilts::new(self, standard.yaw, need.room);
        let nfar = (CANDIDATE_FARTHER_M / CANDIDATE_STANDOFF_STEP_M).round() as i32;
        let nnear = (CANDIDATE_NEARER_M / CANDIDATE_STANDOFF_STEP_M).round() as i32;
        let back = -Vector3::new(standard.yaw.cos(), standard.yaw.sin(), 0.0);
        let steps = (-nnear..=nfar)
            .flat_map(|f| (-nh..=nh).flat_map(move |i| (-na..=na).map(move |j| (f, i, j))))
            .filter(|&step| step != (0, 0, 0));
        for (f, i, j) in steps {
            let shift = Vector3::new(
                0.0,
                f64::from(j) * CANDIDATE_ALONG_STEP_M,
                f64::from(i) * CANDIDATE_HEIGHT_STEP_M,
            ) + back * (f64::from(f) * CANDIDATE_STANDOFF_STEP_M);
            let pose = UavPose::level(standard.position + shift, standard.yaw);
            if self.covers_among(greenhouse, bed, &pose.position, &tilts, &need, &boxes)
                && greenhouse
                    .check_free_point(&tilts.camera_at(&pose.position))
                    .is_ok()
                && greenhouse.check_free_point(&pose.position).is_ok()
            {
                out.push(pose);
            }
        }
        out
    }
}

/// The rotations of a level pose at one yaw and of its four corner tilts by a share of the room
/// ([`Camera::holds_tilted`]'s, in its order), and the camera's mount: the same for every
/// candidate of a face, so computed once. A camera pose from them is
/// [`Camera::world_from_camera`]'s to the bit.
struct Tilts {
    body_from_camera: Isometry3<f64>,
    /// Level first, then (roll, pitch) = (r, p), (r, −p), (−r, p), (−r, −p).
    attitudes: [UnitQuaternion<f64>; 5],
}

impl Tilts {
    fn new(camera: &Camera, yaw: f64, share: f64) -> Self {
        let (r, p) = (
            share * VIEW_ROLL_ROOM_DEG.to_radians(),
            share * VIEW_PITCH_ROOM_DEG.to_radians(),
        );
        let at = |(roll, pitch): (f64, f64)| UavPose {
            roll,
            pitch,
            ..UavPose::level(Point3::origin(), yaw)
        };
        Self {
            body_from_camera: camera.body_from_camera(),
            attitudes: [(0.0, 0.0), (r, p), (r, -p), (-r, p), (-r, -p)]
                .map(|tilt| at(tilt).world_from_body().rotation),
        }
    }

    /// The camera in the world with the body at `position` in attitude `k`.
    fn world_from_camera(&self, position: &Point3<f64>, k: usize) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(position.coords), self.attitudes[k])
            * self.body_from_camera
    }

    /// The camera's optical centre with the body level at `position`.
    fn camera_at(&self, position: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.world_from_camera(position, 0).translation.vector)
    }
}

/// [`Camera::sees_over_rim`] from the camera's optical centre (level).
fn sees_over_rim_from(greenhouse: &Greenhouse, bed: BedId, camera: &Point3<f64>) -> bool {
    let b = greenhouse.bed(bed);
    let toward = (camera.x - b.plant_plane_x()).signum();
    let rim_x = if toward > 0.0 {
        b.tray.max.x
    } else {
        b.tray.min.x
    };
    let fruit_x = b.plant_plane_x() + toward * FRUIT_STANDOFF_M;
    let low = b.plant_center_z() - FRUIT_REACH_M;
    let along = (rim_x - fruit_x) / (camera.x - fruit_x);
    along > 0.0 && low + along * (camera.z - low) > b.tray.max.z + 0.05
}

/// [`Camera::fruit_range`] from the camera's optical centre.
fn fruit_range_from(greenhouse: &Greenhouse, bed: BedId, camera: &Point3<f64>) -> f64 {
    let b = greenhouse.bed(bed);
    let area = FruitArea::of(b, (camera.x - b.plant_plane_x()).signum());
    let mut far: f64 = 0.0;
    for y in area.y {
        for z in area.z {
            far = far.max((Point3::new(area.x, y, z) - camera).norm());
        }
    }
    far
}

/// Whether none of `boxes` cuts a line of sight from `camera` to the [`OCCLUSION_GRID`] over
/// a bed face's fruit area.
fn unoccluded_from(
    greenhouse: &Greenhouse,
    bed: BedId,
    camera: &Point3<f64>,
    boxes: &[Aabb],
) -> bool {
    let b = greenhouse.bed(bed);
    let area = FruitArea::of(b, (camera.x - b.plant_plane_x()).signum());
    let [ny, nz] = OCCLUSION_GRID;
    (0..ny).all(|i| {
        (0..nz).all(|j| {
            let y = area.y[0] + (area.y[1] - area.y[0]) * i as f64 / (ny - 1) as f64;
            let z = area.z[0] + (area.z[1] - area.z[0]) * j as f64 / (nz - 1) as f64;
            let target = Point3::new(area.x, y, z);
            boxes
                .iter()
                .all(|bx| !segment_hits_box(camera, &target, &bx.min, &bx.max))
        })
    })
}

/// The boxes of every obstacle but `bed`'s own tray (a cylinder by its box) that can stand
/// between a camera in `cameras` (anywhere, when `None`) and the bed's fruit area.
fn occluders(greenhouse: &Greenhouse, bed: BedId, cameras: Option<Aabb>) -> Vec<Aabb> {
    let b = greenhouse.bed(bed);
    let area = [-1.0, 1.0].map(|t| FruitArea::of(b, t));
    let around = cameras.map(|c| {
        area.iter().fold(c, |acc, a| {
            acc.union(&Aabb::new(
                Point3::new(a.x, a.y[0], a.z[0]),
                Point3::new(a.x, a.y[1], a.z[1]),
            ))
        })
    });
    greenhouse
        .obstacles
        .iter()
        .filter(|o| o.kind != ObstacleKind::Tray(bed))
        .map(|o| o.shape.aabb())
        .filter(|bx| {
            around.is_none_or(|r| (0..3).all(|k| bx.min[k] <= r.max[k] && bx.max[k] >= r.min[k]))
        })
        .collect()
}

/// Whether the segment from `a` to `b` meets the closed box (slab test).
pub fn segment_hits_box(
    a: &Point3<f64>,
    b: &Point3<f64>,
    min: &Point3<f64>,
    max: &Point3<f64>,
) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        if d[k].abs() < 1e-15 {
            if a[k] < min[k] || a[k] > max[k] {
                return false;
            }
        } else {
            let (mut lo, mut hi) = ((min[k] - a[k]) / d[k], (max[k] - a[k]) / d[k]);
            if lo > hi {
                std::mem::swap(&mut lo, &mut hi);
            }
            t0 = t0.max(lo);
            t1 = t1.min(hi);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn segment_hits_box_is_sampling_the_segment() {
        let (min, max) = (Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 2.0, 0.5));
        let mut state = 12345u64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 1.5
        };
        let inside = |p: &Point3<f64>| (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]);
        let mut hits = 0;
        for _ in 0..3000 {
            let a = Point3::new(rnd(), rnd(), rnd());
            let b = Point3::new(rnd(), rnd(), rnd());
            let sampled = (0..=4000).any(|k| inside(&(a + (b - a) * (f64::from(k) / 4000.0))));
            let exact = segment_hits_box(&a, &b, &min, &max);
            // Sampling misses only grazing segments: it may say no where the exact test says
            // yes, never the other way.
            assert!(!sampled || exact, "{a} → {b}");
            hits += usize::from(exact);
            if exact && !sampled {
                // A grazing hit: a finer look finds it within a hair of the box.
                let near = (0..=100_000).any(|k| {
                    let p = a + (b - a) * (f64::from(k) / 100_000.0);
                    (0..3).all(|i| p[i] >= min[i] - 1e-3 && p[i] <= max[i] + 1e-3)
                });
                assert!(near, "{a} → {b}");
            }
        }
        assert!(hits > 300, "{hits}");
    }

    /// The rotations computed once give the camera poses `world_from_camera` gives, to the
    /// bit, level and at each corner tilt, for any position, yaw and share of the room.
    #[test]
    fn the_tilts_camera_poses_are_world_from_camera_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let camera = Camera::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(25);
        let mut next = move || rng.random::<f64>();
        for _ in 0..500 {
            let position = Point3::new(30.0 * next(), 30.0 * next(), 9.0 * next());
            let (yaw, share) = (8.0 * next() - 4.0, next());
            let tilts = Tilts::new(&camera, yaw, share);
            let (r, p) = (
                share * VIEW_ROLL_ROOM_DEG.to_radians(),
                share * VIEW_PITCH_ROOM_DEG.to_radians(),
            );
            for (k, (roll, pitch)) in [(0.0, 0.0), (r, p), (r, -p), (-r, p), (-r, -p)]
                .into_iter()
                .enumerate()
            {
                let pose = UavPose {
                    position,
                    roll,
                    pitch,
                    yaw,
                };
                let (want, got) = (
                    camera.world_from_camera(&pose),
                    tilts.world_from_camera(&position, k),
                );
                let bits = |i: &Isometry3<f64>| {
                    let (t, q) = (i.translation.vector, i.rotation.coords);
                    [t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::to_bits)
                };
                assert_eq!(
                    bits(&got),
                    bits(&want),
                    "{position:?} yaw {yaw} share {share} tilt {k}"
                );
            }
            let level = camera.world_from_camera(&UavPose::level(position, yaw));
            assert_eq!(
                tilts.camera_at(&position),
                Point3::from(level.translation.vector)
            );
        }
    }
}
