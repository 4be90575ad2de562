//! The best a mission can score: lower bounds on its time and distance, from the greenhouse,
//! the camera and the competition's limits, beside the achieved ones in every mission report,
//! evaluation record and summary.
//!
//! # How it works
//!
//! Two bounds, each over a set of regions a flight must pass through:
//! - **Through the views** ([`views_bound`]): the plan's viewpoints, each within
//!   [`MAX_VIEW_OFFSET_M`], as the frame checks demand. No flight through these views is
//!   shorter or faster, whatever its order, its speed at the views or its path between them:
//!   the gap to it is what a better route and fly-through capture could gain.
//! - **From anywhere a frame counts** ([`anywhere_bound`]): for each bed face, the box of
//!   body positions from which a frame can hold the face's whole fruit area
//!   ([`Camera::bed_corners`]) seen over the tray's near rim and under the tray above, with
//!   the optical axis within [`MAX_VIEW_AXIS_ERROR_DEG`] of square-on and the image rolled by at
//!   most [`MAX_VIEW_ROLL_DEG`] (the frame checks' limits); the body is the camera less its
//!   mount, turned by up to those angles, off the shelf units' footprints ([`face_region`]).
//!   The gap to it is what choosing the views could gain besides.
//!
//! Both solve [`fruitcount_planner::bound::tour_bound`]: the shelf columns are walls
//! ([`walls`]; the body centre may not be over a shelf unit, and each gap between a column's
//! units is narrower than the UAV beside the pipe that stands in it, up to the pipes' top), the
//! start is the start after take-off at rest, the end anywhere within the referee's return
//! radius, the limits the competition's. The best score is an exact count (50), p_t and p_d at
//! the bounds, no collision: no flight of the kind scores more.
//!
//! Neither knows of the detector, of blur or of the controller: they are the geometry and the
//! limits only.

use crate::mission::check::{MAX_VIEW_AXIS_ERROR_DEG, MAX_VIEW_OFFSET_M, MAX_VIEW_ROLL_DEG};
use crate::plan::MissionSpec;
use crate::score::Points;
use crate::{Error, Result};
use fruitcount_planner::bound::{Portal, TourBound, Wall, tour_bound};
use fruitcount_planner::{Box3, Limits, Viewpoint};
use fruitcount_sim::camera::{AisleSide, FruitArea};
use fruitcount_sim::controller::Airframe;
use fruitcount_sim::{BedId, Camera, Greenhouse};
use serde::{Deserialize, Serialize};

/// A lower bound on a mission's distance and time, and the best score it allows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    /// No flight of the kind is shorter, m.
    pub distance_m: f64,
    /// No flight of the kind is faster, s.
    pub time_s: f64,
    /// The best score: an exact count, p_t and p_d at the bounds, no collision.
    pub best: f64,
}

impl Bound {
    fn of(b: &TourBound) -> Self {
        Self {
            distance_m: b.distance_m,
            time_s: b.time_s,
            best: Points::new(1, 1, b.time_s, b.distance_m, 0, false).total,
        }
    }
}

/// A mission's two bounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MissionBound {
    /// Through the plan's views.
    pub views: Bound,
    /// From anywhere a frame can count each face.
    pub anywhere: Bound,
}

/// How the bounds are taken: the airframe (its narrowest width closes the columns' gaps, its
/// height keeps it off the floor, the ceiling and the pipes) and the referee's return radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundParams {
    /// The airframe.
    pub airframe: Airframe,
    /// How close to the start counts as returned, m.
    pub return_radius_m: f64,
}

impl Default for BoundParams {
    fn default() -> Self {
        Self {
            airframe: Airframe::icuas24(),
            return_radius_m: fruitcount_sim::referee::RefereeParams::default().return_radius_m,
        }
    }
}

/// Both bounds of `mission`, whose plan has `viewpoints`.
///
/// ```
/// use fruitcount::bound::{BoundParams, mission_bound};
/// use fruitcount::plan::{MissionSpec, plan_mission};
/// use fruitcount_sim::{Camera, Greenhouse, camera::ViewParams};
/// let gh = Greenhouse::icuas24()?;
/// let camera = Camera::default();
/// let mission = MissionSpec::parse("Tomato 2 3 8")?;
/// let view = camera.fit_view(&ViewParams::default(), &gh);
/// let plan = plan_mission(&gh, &camera, &mission, &view, &Default::default())?;
/// let b = mission_bound(&gh, &camera, &mission, &plan.viewpoints, &BoundParams::default())?;
/// // The plan is one flight through the views, and one of those from where frames count.
/// for x in [b.views, b.anywhere] {
///     assert!(x.distance_m <= plan.length_m && x.time_s <= plan.duration_s);
/// }
/// # Ok::<(), fruitcount::Error>(())
/// ```
///
/// # Errors
/// As [`views_bound`] and [`anywhere_bound`].
pub fn mission_bound(
    greenhouse: &Greenhouse,
    camera: &Camera,
    mission: &MissionSpec,
    viewpoints: &[Viewpoint],
    params: &BoundParams,
) -> Result<MissionBound> {
    Ok(MissionBound {
        views: views_bound(greenhouse, viewpoints, params)?,
        anywhere: anywhere_bound(greenhouse, camera, &mission.beds, params)?,
    })
}

/// The bound through `viewpoints`, each within [`MAX_VIEW_OFFSET_M`].
///
/// # Errors
/// A viewpoint that is not finite.
pub fn views_bound(
    greenhouse: &Greenhouse,
    viewpoints: &[Viewpoint],
    params: &BoundParams,
) -> Result<Bound> {
    let regions: Vec<Box3> = viewpoints
        .iter()
        .map(|v| Box3 {
            min: v.position.map(|x| x - MAX_VIEW_OFFSET_M),
            max: v.position.map(|x| x + MAX_VIEW_OFFSET_M),
        })
        .collect();
    solve(greenhouse, &regions, params)
}

/// The bound from anywhere a frame can count each face of `beds`.
///
/// # Errors
/// As [`face_region`].
pub fn anywhere_bound(
    greenhouse: &Greenhouse,
    camera: &Camera,
    beds: &[BedId],
    params: &BoundParams,
) -> Result<Bound> {
    let mut regions = Vec::with_capacity(beds.len() * 2);
    for &bed in beds {
        for side in [AisleSide::West, AisleSide::East] {
            regions.push(face_region(
                greenhouse,
                camera,
                &params.airframe,
                bed,
                side,
            )?);
        }
    }
    solve(greenhouse, &regions, params)
}

fn solve(greenhouse: &Greenhouse, regions: &[Box3], params: &BoundParams) -> Result<Bound> {
    let s = greenhouse.start_position();
    let start = [s.x, s.y, crate::plan::TAKEOFF_HEIGHT_M];
    let b = tour_bound(
        start,
        params.return_radius_m,
        regions,
        &walls(greenhouse, &params.airframe),
        &arena_box(greenhouse),
        &Limits::icuas24(),
    )?;
    Ok(Bound::of(&b))
}

/// The box of body positions from which a frame can count `bed`'s face on `side` (step 1 of
/// the module's header).
///
/// # Errors
/// [`Error::Usage`] naming the face when no pose in its aisle can hold it.
pub fn face_region(
    greenhouse: &Greenhouse,
    camera: &Camera,
    airframe: &Airframe,
    bed: BedId,
    side: AisleSide,
) -> Result<Box3> {
    let b = greenhouse.bed(bed);
    let k = &camera.intrinsics;
    let toward = match side {
        AisleSide::West => -1.0,
        AisleSide::East => 1.0,
    };
    let plane = b.plant_plane_x();
    // The fruit area, its plane on the camera's side.
    let area = FruitArea::of(b, toward);
    let (x_f, [y0, y1], [z0, z1]) = (area.x, area.y, area.z);
    // The frame's half-angles, widened by the roll and the axis error a frame may have.
    let (axis, roll) = (
        MAX_VIEW_AXIS_ERROR_DEG.to_radians(),
        MAX_VIEW_ROLL_DEG.to_radians(),
    );
    let (hw, hh) = (k.width as f64 / 2.0, k.height as f64 / 2.0);
    let t_h = (((hw * roll.cos() + hh * roll.sin()) / k.fx).atan() + axis).tan();
    let t_v = (((hh * roll.cos() + hw * roll.sin()) / k.fy).atan() + axis).tan();
    // The body's x range in the aisle: off this bed's footprint, off the neighbour's (or
    // inside the arena); the camera is the mount ahead of it, turned by up to the angles.
    let near_edge = if toward < 0.0 {
        b.tray.min.x
    } else {
        b.tray.max.x
    };
    let far_edge = aisle_far_edge(greenhouse, plane, toward);
    let mount = camera.position_in_body;
    let mount_norm = mount.iter().map(|v| v * v).sum::<f64>().sqrt();
    let slack = 2.0 * mount_norm * ((axis + roll) / 2.0).sin();
    let cam_x = |body_x: f64| body_x - toward * mount[0];
    // Standoffs of the camera from the fruit plane, nearest and farthest.
    let s_near = ((cam_x(near_edge) - x_f) * toward - slack).max(0.0);
    let s_far = (cam_x(far_edge) - x_f) * toward + slack;
    let name = || {
        format!(
            "bed {bed} {}",
            match side {
                AisleSide::West => "west",
                AisleSide::East => "east",
            }
        )
    };
    if s_far <= s_near {
        return Err(Error::Usage(format!(
            "{}: its aisle leaves no room for the UAV",
            name()
        )));
    }
    // Over the near rim (the lowest fruit), under the tray above (the highest).
    let rim_run = (near_edge - x_f).abs().max(1e-6);
    let rim_rise = (b.tray.max.z - z0).max(0.0) / rim_run;
    let above = bed_above(greenhouse, bed).map(|t| (t - z1) / rim_run);
    let z_range = |s: f64| {
        let lo = (z1 - s * t_v).max(z0 + s * rim_rise);
        let hi = (z0 + s * t_v).min(above.map_or(f64::INFINITY, |r| z1 + s * r));
        (lo, hi)
    };
    let y_ok = |s: f64| y1 - s * t_h <= y0 + s * t_h;
    // The nearest standoff with room, one step early (so the box holds it).
    let steps = 400;
    let step = (s_far - s_near) / steps as f64;
    let first = (0..=steps)
        .map(|i| s_near + step * i as f64)
        .position(|s| y_ok(s) && z_range(s).0 <= z_range(s).1)
        .ok_or_else(|| {
            Error::Usage(format!(
                "{}: no frame from its aisle holds its whole fruit area over the tray's rim",
                name()
            ))
        })?;
    let s_lo = (s_near + step * first as f64 - step).max(s_near);
    // The widest y and the highest z are at the farthest standoff; the lowest z where the
    // frame's bottom edge meets the rim's line.
    let cross = (z1 - z0) / (t_v + rim_rise);
    let s_low = cross.clamp(s_lo, s_far);
    let cy = [y1 - s_far * t_h, y0 + s_far * t_h];
    let cz = [z_range(s_low).0, z_range(s_far).1];
    let cx = [x_f + toward * s_lo, x_f + toward * s_far];
    let (cx0, cx1) = (cx[0].min(cx[1]), cx[0].max(cx[1]));
    // Back to the body: the mount, and the slack of its turning.
    let bx = [
        (cx0 + toward * mount[0] - slack).max(near_edge.min(far_edge)),
        (cx1 + toward * mount[0] + slack).min(near_edge.max(far_edge)),
    ];
    let (lowest, highest, _) = body_heights(greenhouse, airframe);
    let bz = [
        (cz[0] - mount[2] - slack).max(lowest),
        (cz[1] - mount[2] + slack).min(highest),
    ];
    if bz[0] > bz[1] {
        return Err(Error::Usage(format!(
            "{}: its views would be above the ceiling or below the floor",
            name()
        )));
    }
    Ok(Box3 {
        min: [bx[0], cy[0] - slack, bz[0]],
        max: [bx[1], cy[1] + slack, bz[1]],
    })
}

/// The x where the aisle in front of the plant plane at `plane` ends, going `toward` (−1
/// west, +1 east): the next shelf unit's footprint or the arena's wall.
fn aisle_far_edge(greenhouse: &Greenhouse, plane: f64, toward: f64) -> f64 {
    let wall = if toward < 0.0 {
        greenhouse.arena.min.x
    } else {
        greenhouse.arena.max.x
    };
    greenhouse
        .shelf_units
        .iter()
        .filter_map(|u| {
            let (lo, hi) = (u.min.x, u.max.x);
            if toward < 0.0 && hi < plane - 1e-9 && !(lo..=hi).contains(&plane) {
                Some(hi)
            } else if toward > 0.0 && lo > plane + 1e-9 && !(lo..=hi).contains(&plane) {
                Some(lo)
            } else {
                None
            }
        })
        .fold(
            wall,
            |acc, e| {
                if toward < 0.0 { acc.max(e) } else { acc.min(e) }
            },
        )
}

/// The arena as the planner's box.
fn arena_box(greenhouse: &Greenhouse) -> Box3 {
    let a = &greenhouse.arena;
    Box3 {
        min: [a.min.x, a.min.y, a.min.z],
        max: [a.max.x, a.max.y, a.max.z],
    }
}

/// The bottom of the tray above `bed`'s, if there is a level above.
fn bed_above(greenhouse: &Greenhouse, bed: BedId) -> Option<f64> {
    let (c, s, l) = bed.indices();
    let levels = greenhouse.layout.shelves.level_z.len();
    (l + 1 < levels).then(|| greenhouse.bed(BedId::from_indices(c, s, l + 1)).tray.min.z)
}

/// The lowest and highest body centre that touches neither the floor nor the ceiling, and
/// how far the airframe reaches below its centre.
fn body_heights(greenhouse: &Greenhouse, airframe: &Airframe) -> (f64, f64, f64) {
    let below = airframe.body_half_extents_m[2];
    let above = airframe.body_half_extents_m[2].max(airframe.rotor_height_m + 0.01);
    (
        greenhouse.arena.min.z + below,
        greenhouse.arena.max.z - above,
        below,
    )
}

/// The shelf columns as walls (step 2 of the module's header): each column's plane, crossed
/// round its ends, through a gap wide enough for `airframe`, or over the top of what stands
/// in a gap that is not.
pub fn walls(greenhouse: &Greenhouse, airframe: &Airframe) -> Vec<Wall> {
    let a = &greenhouse.arena;
    let width = 2.0 * airframe.half_width_m();
    let (lowest, highest, below) = body_heights(greenhouse, airframe);
    let mut columns: Vec<(f64, Vec<[f64; 2]>)> = Vec::new();
    for u in &greenhouse.shelf_units {
        let x = (u.min.x + u.max.x) / 2.0;
        match columns.iter_mut().find(|c| (c.0 - x).abs() < 1e-6) {
            Some(c) => c.1.push([u.min.y, u.max.y]),
            None => columns.push((x, vec![[u.min.y, u.max.y]])),
        }
    }
    columns
        .into_iter()
        .map(|(x, mut spans)| {
            spans.sort_by(|p, q| p[0].total_cmp(&q[0]));
            let z = [lowest, highest];
            let mut portals = vec![
                Portal {
                    x,
                    y: [a.min.y, spans[0][0]],
                    z,
                },
                Portal {
                    x,
                    y: [spans[spans.len() - 1][1], a.max.y],
                    z,
                },
            ];
            for w in spans.windows(2) {
                let gap = [w[0][1], w[1][0]];
                if gap[1] <= gap[0] {
                    continue;
                }
                // What is in the gap on the column's centre line: the pipes.
                let inside: Vec<fruitcount_sim::geometry::Aabb> = greenhouse
                    .obstacles
                    .iter()
                    .map(|o| o.shape.aabb())
                    .filter(|b| {
                        b.min.x <= x && x <= b.max.x && b.max.y > gap[0] && b.min.y < gap[1]
                    })
                    .collect();
                // The widest free stretch of the gap beside what stands from the floor.
                let mut standing: Vec<[f64; 2]> = inside
                    .iter()
                    .filter(|b| b.min.z <= a.min.z + 0.1)
                    .map(|b| [b.min.y, b.max.y])
                    .collect();
                standing.sort_by(|p, q| p[0].total_cmp(&q[0]));
                let (mut free, mut at) = (0.0f64, gap[0]);
                for s in &standing {
                    free = free.max(s[0].max(gap[0]) - at);
                    at = at.max(s[1]);
                }
                free = free.max(gap[1] - at);
                if free >= width {
                    portals.push(Portal {
                        x,
                        y: gap,
                        z: [lowest, highest],
                    });
                    continue;
                }
                // Too narrow: over everything in it, under the ceiling.
                let top = inside.iter().map(|b| b.max.z).fold(a.min.z, f64::max);
                let over = top + below;
                if over <= highest {
                    portals.push(Portal {
                        x,
                        y: gap,
                        z: [over, highest],
                    });
                }
            }
            Wall { x, portals }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;
    use fruitcount_sim::camera::{FRUIT_REACH_M, FRUIT_STANDOFF_M};
    use fruitcount_sim::camera::{UavPose, ViewParams};
    use nalgebra::Point3;

    #[test]
    fn the_columns_are_walls_crossed_round_their_ends_or_over_their_pipes() {
        let gh = Greenhouse::icuas24().unwrap();
        let w = walls(&gh, &Airframe::icuas24());
        assert_eq!(w.len(), 3);
        for wall in &w {
            // Two ends and two gaps, each gap open only above its pipe (8.24 m).
            assert_eq!(wall.portals.len(), 4, "{wall:?}");
            for p in &wall.portals[2..] {
                // Over the top pipe (8.34 m) with the body's 0.12 m below its centre.
                assert!((p.z[0] - 8.46).abs() < 0.02, "{p:?}");
                assert!((p.y[1] - p.y[0] - 1.5).abs() < 1e-6, "{p:?}");
            }
            assert!((wall.portals[0].y[1] - 3.0).abs() < 1e-6);
            assert!((wall.portals[1].y[0] - 24.0).abs() < 1e-6);
        }
        // A UAV as narrow as a gap beside its pipe (0.65 m) would fit through it: open.
        let narrow = Airframe {
            arm_m: 0.3,
            rotor_radius_m: 0.1,
            ..Airframe::icuas24()
        };
        let open = walls(&gh, &narrow);
        assert!(open[0].portals[2..].iter().all(|p| p.z[0] < 1.0));
    }

    #[test]
    fn the_gaps_are_closed_for_the_uav_beside_the_pipes() {
        // Every body position in a gap below the pipe's top, on the column's centre line,
        // touches a pipe or a tray: the UAV's half-width reaches them.
        let gh = Greenhouse::icuas24().unwrap();
        let half = Airframe::icuas24().half_width_m();
        for y in (0..=30).map(|i| 9.0 + 1.5 * i as f64 / 30.0) {
            for z in [1.0, 3.0, 4.5, 6.0, 7.5, 8.0] {
                let p = Point3::new(4.0, y, z);
                let (_, d) = gh.nearest_obstacle(&p).unwrap();
                let over = gh.over_shelf_unit(&p);
                assert!(
                    over || d < half,
                    "({y}, {z}): {d} m from the nearest obstacle"
                );
            }
        }
    }

    #[test]
    fn every_fitted_and_every_chosen_view_is_in_its_faces_region() {
        let gh = Greenhouse::icuas24().unwrap();
        for camera in [
            Camera::default(),
            crate::cameras::profile("realsense_d435").unwrap().camera(),
        ] {
            let view = camera.fit_view(&ViewParams::default(), &gh);
            let beds: Vec<BedId> = BedId::all().collect();
            let roadmap = crate::plan::roadmap(&gh).unwrap();
            // Every view a plan may choose, the standard ones among them.
            let choices = crate::plan::view_choices(&gh, &camera, &roadmap, &beds, &view).unwrap();
            let vps = crate::plan::viewpoints(&gh, &camera, &beds, &view).unwrap();
            assert!(choices.iter().zip(&vps).all(|(c, v)| &c[0] == v));
            for (k, vp) in choices
                .iter()
                .enumerate()
                .flat_map(|(k, c)| c.iter().map(move |v| (k, v)))
            {
                let side = if k % 2 == 0 {
                    AisleSide::West
                } else {
                    AisleSide::East
                };
                let r = face_region(&gh, &camera, &Airframe::icuas24(), beds[k / 2], side).unwrap();
                assert!(
                    (0..3).all(|i| r.min[i] <= vp.position[i] && vp.position[i] <= r.max[i]),
                    "{}: {:?} outside {r:?}",
                    vp.label,
                    vp.position
                );
            }
        }
    }

    #[test]
    fn a_pose_outside_the_region_does_not_see_the_face() {
        // Sampled level poses facing the bed: every one that holds the fruit area over the
        // rim is inside the region (the region is not too small).
        let gh = Greenhouse::icuas24().unwrap();
        let camera = Camera::default();
        let bed = BedId::new(14).unwrap();
        for side in [AisleSide::West, AisleSide::East] {
            let r = face_region(&gh, &camera, &Airframe::icuas24(), bed, side).unwrap();
            let b = gh.bed(bed);
            let (toward, yaw) = match side {
                AisleSide::West => (-1.0, 0.0),
                AisleSide::East => (1.0, std::f64::consts::PI),
            };
            let mut seen = 0;
            for i in 0..=24 {
                for j in 0..=40 {
                    for h in 0..=30 {
                        let x = b.plant_plane_x() + toward * (1.0 + 3.0 * i as f64 / 24.0);
                        let y = b.slots[1].y - 5.0 + 10.0 * j as f64 / 40.0;
                        let z = b.plant_center_z() - 2.5 + 5.0 * h as f64 / 30.0;
                        let p = Point3::new(x, y, z);
                        let pose = UavPose::level(p, yaw);
                        // The camera sees the lowest fruit over the near rim.
                        let c = camera.world_from_camera(&pose).translation.vector;
                        let x_f = b.plant_plane_x() + toward * FRUIT_STANDOFF_M;
                        let rim_x = if toward < 0.0 {
                            b.tray.min.x
                        } else {
                            b.tray.max.x
                        };
                        let z0 = b.plant_center_z() - FRUIT_REACH_M;
                        let over_rim = c.z - z0
                            >= (b.tray.max.z - z0) * (c.x - x_f).abs() / (rim_x - x_f).abs();
                        if camera.sees_bed(&gh, bed, &pose, 0.0) && over_rim {
                            seen += 1;
                            assert!(
                                (0..3).all(|k| r.min[k] - 1e-9 <= p[k] && p[k] <= r.max[k] + 1e-9),
                                "{side:?} ({x:.2}, {y:.2}, {z:.2}) sees the face but is outside {r:?}"
                            );
                        }
                    }
                }
            }
            assert!(seen > 50, "{seen}");
        }
    }

    #[test]
    fn the_bound_is_below_the_plan_for_missions_of_every_size() {
        let gh = Greenhouse::icuas24().unwrap();
        let camera = Camera::default();
        let view = camera.fit_view(&ViewParams::default(), &gh);
        for words in [
            "Tomato 1",
            "Pepper 27",
            "Eggplant 2 3 8",
            "Tomato 5 14 23",
            "Pepper 1 4 7 10 13 16 19 22 25",
        ] {
            let m = MissionSpec::parse(words).unwrap();
            let p =
                crate::plan::plan_mission(&gh, &camera, &m, &view, &Default::default()).unwrap();
            let b =
                mission_bound(&gh, &camera, &m, &p.viewpoints, &BoundParams::default()).unwrap();
            for x in [b.views, b.anywhere] {
                assert!(
                    x.distance_m <= p.length_m,
                    "{words}: {} > {}",
                    x.distance_m,
                    p.length_m
                );
                assert!(
                    x.time_s <= p.duration_s,
                    "{words}: {} > {}",
                    x.time_s,
                    p.duration_s
                );
            }
        }
    }
}
