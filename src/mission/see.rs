//! Phases 4–6: every frame rendered and counted (in parallel: the frames are independent), its
//! fruit located in the world through the odometry pose, and each bed's two sides fused.

use super::frame::{Located, MissionFrame};
use super::options::MissionOptions;
use super::report::BedReport;
use crate::Result;
use crate::count::{frame_of, fruit_of, intrinsics_of};
use crate::fusion::{self, FusionParams};
use crate::plan::MissionSpec;
use fruitcount_planner::Plan;
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::flight::Capture;
use fruitcount_sim::{Motion, RenderOptions, Renderer, World};
use nalgebra::Point3;
use rayon::prelude::*;

/// Renders and counts every captured frame, and locates its fruit.
///
/// # Errors
/// None for frames of the renderer (the detector's checks cannot fail on them).
pub(super) fn see(
    spec: &MissionSpec,
    world: &World,
    renderer: &Renderer,
    plan: &Plan,
    captures: &[Capture],
    options: &MissionOptions,
) -> Result<Vec<MissionFrame>> {
    let camera = renderer.camera();
    let detector = options
        .detector
        .with_camera(intrinsics_of(&camera.intrinsics));
    let fruit = fruit_of(spec.plant);
    captures
        .par_iter()
        .map(|c| -> Result<MissionFrame> {
            let vp_index = plan.order[c.index];
            let bed = spec.beds[vp_index / 2];
            let side = if vp_index.is_multiple_of(2) {
                AisleSide::West
            } else {
                AisleSide::East
            };
            let render = RenderOptions {
                seed: options
                    .seed
                    .wrapping_mul(1000)
                    .wrapping_add(vp_index as u64),
                ..RenderOptions::default()
            };
            // The exposure follows the UAV's true motion at the capture.
            let motion = Motion {
                velocity: c.truth.velocity,
                angular_velocity_body: c.truth.angular_velocity_body,
            };
            let image = renderer.capture(&c.truth.pose(), &motion, &render, &options.camera);
            let count = detector.count_species(&frame_of(&image)?, &[fruit])?;
            let world_from_camera = camera.world_from_camera(&c.odometry.pose());
            let located = count
                .fruits
                .iter()
                .enumerate()
                .filter_map(|(i, d)| {
                    let p = world_from_camera * Point3::from(d.position_m?);
                    Some(Located {
                        detection: i,
                        world: [p.x, p.y, p.z],
                        in_bed: fusion::in_bed(&world.greenhouse, bed, &p, &options.fusion),
                        merged_with: None,
                    })
                })
                .collect();
            Ok(MissionFrame {
                label: plan.viewpoints[vp_index].label.clone(),
                bed,
                side,
                truth: c.truth,
                odometry: c.odometry,
                detections: count.fruits,
                located,
                image: options.keep_images.then_some(image),
            })
        })
        .collect()
}

/// Each bed's count: its west and east frames fused, against the world's truth.
pub(super) fn fuse_beds(
    spec: &MissionSpec,
    world: &World,
    frames: &mut [MissionFrame],
    fusion: &FusionParams,
) -> Vec<BedReport> {
    let truth = world.truth(spec.plant, &spec.beds);
    let mut per_bed = Vec::with_capacity(spec.beds.len());
    for (k, &bed) in spec.beds.iter().enumerate() {
        let west = frames
            .iter()
            .position(|f| f.bed == bed && f.side == AisleSide::West);
        let east = frames
            .iter()
            .position(|f| f.bed == bed && f.side == AisleSide::East);
        let (nw, ne, merged) = fuse_bed(frames, west, east, fusion);
        per_bed.push(BedReport {
            bed: bed.get(),
            count: nw + ne - merged,
            truth: truth.per_bed[k].1 as usize,
            west: nw,
            east: ne,
            merged,
            sides_seen: usize::from(west.is_some()) + usize::from(east.is_some()),
        });
    }
    per_bed
}

/// Merges the in-bed detections of the west and east frames of one bed (views of one fruit
/// from both sides, nearest first, within the merge radius: [`fusion::group_views`]); marks
/// the pairs; returns (west, east, pairs).
fn fuse_bed(
    frames: &mut [MissionFrame],
    west: Option<usize>,
    east: Option<usize>,
    fusion: &FusionParams,
) -> (usize, usize, usize) {
    // (frame, located index, position) of every in-bed view.
    let views: Vec<(usize, usize, [f64; 3])> = [west, east]
        .into_iter()
        .flatten()
        .flat_map(|f| {
            frames[f]
                .located
                .iter()
                .enumerate()
                .filter(|(_, l)| l.in_bed)
                .map(move |(k, l)| (f, k, l.world))
        })
        .collect();
    let points: Vec<(usize, [f64; 3])> = views.iter().map(|v| (v.0, v.2)).collect();
    let groups = fusion::group_views(&points, fusion.merge_radius_m);
    let n_groups = groups.iter().copied().max().map_or(0, |m| m + 1);
    let nw = views.iter().filter(|v| Some(v.0) == west).count();
    let ne = views.len() - nw;
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n_groups];
    for (v, &g) in groups.iter().enumerate() {
        members[g].push(v);
    }
    for m in members.iter().filter(|m| m.len() == 2) {
        let (a, b) = (views[m[0]], views[m[1]]);
        let (da, db) = (
            frames[a.0].located[a.1].detection,
            frames[b.0].located[b.1].detection,
        );
        frames[a.0].located[a.1].merged_with = Some(db);
        frames[b.0].located[b.1].merged_with = Some(da);
    }
    (nw, ne, views.len() - n_groups)
}
