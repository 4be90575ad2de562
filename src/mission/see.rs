//! Phases 4–6: a frame rendered as delivered, checked, counted, its fruit located in the world
//! through the odometry pose; and each bed's two sides fused.

use super::check::{self, FrameProblem};
use super::frame::{Located, MissionFrame};
use super::options::MissionOptions;
use super::report::BedReport;
use crate::Result;
use crate::count::{frame_of, fruit_of};
use crate::fusion::{self, FusionParams};
use crate::plan::MissionSpec;
use fruitcount_planner::Plan;
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::faults::{self, FrameFault};
use fruitcount_sim::flight::Capture;
use fruitcount_sim::{BedId, Motion, RenderOptions, Renderer, World};
use fruitcount_vision::Detector;
use nalgebra::Point3;

/// What a frame is taken for: which viewpoint, which attempt at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Job {
    /// The capture.
    pub capture: Capture,
    /// The viewpoint's index in the plan's viewpoints.
    pub view: usize,
    /// 0 for the first frame of the view, then 1, 2, ... for its recaptures.
    pub attempt: usize,
    /// Whether it was taken unready, passing too fast to stop, with the bed's fruit area not
    /// held as the view plans ([`FrameProblem::OutOfFrame`]).
    pub out_of_frame: bool,
}

/// Renders one captured frame as the camera delivers it (with the fault the camera has, if
/// any), checks it, and counts (with `detector`, which has the camera's intrinsics) and locates
/// its fruit if it is usable.
///
/// # Errors
/// None for frames of the renderer (the detector's checks cannot fail on them).
pub(super) fn see_one(
    spec: &MissionSpec,
    world: &World,
    renderer: &Renderer,
    detector: &Detector,
    plan: &Plan,
    job: &Job,
    options: &MissionOptions,
) -> Result<MissionFrame> {
    let c = &job.capture;
    let vp_index = job.view;
    let side = if vp_index.is_multiple_of(2) {
        AisleSide::West
    } else {
        AisleSide::East
    };
    let target = Target {
        label: plan.viewpoints[vp_index].label.clone(),
        bed: spec.beds[vp_index / 2],
        side,
        attempt: job.attempt,
        seed: options
            .seed
            .wrapping_mul(1000)
            .wrapping_add(vp_index as u64)
            .wrapping_add(100_000 * job.attempt as u64),
    };
    let view = check::view_error(&c.odometry, &c.reference);
    see(
        spec,
        world,
        renderer,
        detector,
        &target,
        c,
        view,
        job.out_of_frame,
        options,
    )
}

/// What a frame is of: its label, the bed face it is counted for, which attempt, and the seed
/// of its image noise.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Target {
    pub label: String,
    pub bed: BedId,
    pub side: AisleSide,
    pub attempt: usize,
    pub seed: u64,
}

/// Renders the frame of capture `c` as the camera delivers it, checks it (`view`: where the
/// camera looked against where it should have), and counts and locates its fruit for
/// `target`'s bed if it is usable.
#[allow(clippy::too_many_arguments)]
pub(super) fn see(
    spec: &MissionSpec,
    world: &World,
    renderer: &Renderer,
    detector: &Detector,
    target: &Target,
    c: &Capture,
    view: check::ViewError,
    out_of_frame: bool,
    options: &MissionOptions,
) -> Result<MissionFrame> {
    let camera = renderer.camera();
    let (bed, side, seed) = (target.bed, target.side, target.seed);
    let render = RenderOptions {
        seed,
        ..RenderOptions::default()
    };
    // The exposure follows the UAV's true motion at the capture.
    let motion = Motion {
        velocity: c.truth.velocity,
        angular_velocity_body: c.truth.angular_velocity_body,
    };
    let mut frame = MissionFrame {
        label: target.label.clone(),
        bed,
        side,
        truth: c.truth,
        odometry: c.odometry,
        attempt: target.attempt,
        stamp_s: c.stamp_s,
        waited_s: c.waited_s,
        problem: None,
        detections: Vec::new(),
        located: Vec::new(),
        image: None,
    };
    let rendered = if c.fault == Some(FrameFault::Drop) {
        // Nothing arrives: nothing to render.
        None
    } else {
        Some(renderer.capture(&c.truth.pose(), &motion, &render, &options.camera))
    };
    let delivered = rendered.and_then(|f| faults::deliver(f, c.fault, seed));
    frame.problem = check::problem(
        delivered.as_ref(),
        c.stamp_s,
        c.requested_s,
        c.trusted,
        view,
    )
    .or(out_of_frame.then_some(FrameProblem::OutOfFrame));
    let Some(image) = delivered else {
        return Ok(frame);
    };
    if matches!(frame.problem, None | Some(FrameProblem::UntrustedPose)) {
        let count = detector.count_species(&frame_of(&image)?, &[fruit_of(spec.plant)])?;
        let world_from_camera = camera.world_from_camera(&c.odometry.pose());
        frame.located = count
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
        frame.detections = count.fruits;
    }
    if options.keep_images && image.depth.len() == image.width * image.height {
        frame.image = Some(image);
    }
    Ok(frame)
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
        // Each side's usable frame (the last, when a recapture was taken anyway).
        let west = frames
            .iter()
            .rposition(|f| f.bed == bed && f.side == AisleSide::West && f.problem.is_none());
        let east = frames
            .iter()
            .rposition(|f| f.bed == bed && f.side == AisleSide::East && f.problem.is_none());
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
