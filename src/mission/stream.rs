//! Fly-through capture ([`MissionOptions::stream_hz`]): besides the planned views' frames, the
//! camera's frames at a fixed rate along the whole flight, each counted where it holds a
//! mission bed face, and every usable frame of a bed fused in 3-D as `replay` fuses a
//! recording's ([`fusion::viewed_bed`], [`fusion::in_bed`], [`fusion::group_views`]).
//!
//! # How it works
//!
//! 1. **Taken in flight**: the simulator runs the camera at the stream's rate
//!    ([`Simulator::with_stream`](fruitcount_sim::flight::Simulator::with_stream)): at each
//!    tick a frame is taken as a view's is, with the camera's faults drawn for it (dropped,
//!    black, striped, half, without depth, stale), its clock's offset, and the belief at its
//!    stamp (untrusted while the odometry is), without changing the flight.
//! 2. **Which frames are rendered**: only those that see a mission bed face as a view does,
//!    judged on the UAV's *belief* as the pilot judges its views: the optical axis meets the
//!    face's bed ([`fusion::viewed_bed`]), within
//!    [`MAX_VIEW_AXIS_ERROR_DEG`](super::MAX_VIEW_AXIS_ERROR_DEG) of square-on to it and
//!    rolled by at most [`MAX_VIEW_ROLL_DEG`](super::MAX_VIEW_ROLL_DEG), with the bed's fruit
//!    area held as well as the face's planned view holds it ([`Camera::holds_view`], the
//!    pilot's test of a view's frame) and no propeller blade over it. A frame that cuts a
//!    fruit at its edge would locate it off its centre.
//! 3. **Rendering and counting**: in parallel after the flight, each at the UAV's true pose
//!    and motion at its exposure (the blur), with its own noise seed, delivered with its
//!    fault, through the same checks and detector as a view's frame.
//! 4. **Fusion** ([`fuse_beds`]): per bed, the located in-bed fruit of every usable frame (the
//!    views' and the stream's, either side) grouped into fruit; a group never takes two
//!    detections of one frame. The bed's count is the number of groups.

use super::check::{self, MAX_VIEW_AXIS_ERROR_DEG, MAX_VIEW_ROLL_DEG};
use super::frame::MissionFrame;
use super::options::MissionOptions;
use super::report::BedReport;
use super::see::{Target, see};
use crate::Result;
use crate::fusion::{self, FusionParams};
use crate::plan::{MissionSpec, side_name};
use fruitcount_planner::Plan;
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::flight::Capture;
use fruitcount_sim::{Camera, Reference, Renderer, World};
use fruitcount_vision::Detector;
use rayon::prelude::*;

/// The seed offset of the stream's frames' noise (the views' are below 100 000 per attempt).
const STREAM_SEED: u64 = 1 << 40;

/// The heading a camera looks square-on at a bed face from `side`.
fn face_yaw(side: AisleSide) -> f64 {
    match side {
        AisleSide::West => 0.0,
        AisleSide::East => std::f64::consts::PI,
    }
}

/// The face of a mission bed the camera holds as its planned view does at `belief`, if any:
/// looked at square-on within the views' limits, its fruit area held as well as the level
/// view holds it ([`Camera::holds_view`]: a view the aisle's wall moves closer may cut the
/// area's ends even level), with no propeller blade over it where the view has none.
fn face_held(
    spec: &MissionSpec,
    world: &World,
    camera: &Camera,
    renderer: &Renderer,
    plan: &Plan,
    belief: &fruitcount_sim::UavState,
) -> Option<(fruitcount_sim::BedId, AisleSide)> {
    let gh = &world.greenhouse;
    let pose = belief.pose();
    let (bed, side) = fusion::viewed_bed(gh, &camera.world_from_camera(&pose), 1.0)?;
    let k = spec.beds.iter().position(|&b| b == bed)?;
    let square = Reference::hover(belief.t_s, belief.position.coords, face_yaw(side));
    let e = check::view_error(belief, &square);
    if e.axis_error_deg > MAX_VIEW_AXIS_ERROR_DEG || e.roll_deg > MAX_VIEW_ROLL_DEG {
        return None;
    }
    // The face's view in the plan: the viewpoints are the beds' in order, west then east.
    let planned = plan
        .viewpoints
        .get(2 * k + usize::from(side == AisleSide::East))?;
    check::holds_planned_view(camera, renderer, gh, bed, planned, &pose).then_some((bed, side))
}

/// The stream's frames of a flown mission: each of `captures` whose frame holds a mission bed
/// face, rendered, checked and counted in parallel.
///
/// # Errors
/// As a view's frame (none for the renderer's frames).
#[allow(clippy::too_many_arguments)]
pub(super) fn frames(
    spec: &MissionSpec,
    world: &World,
    camera: &Camera,
    renderer: &Renderer,
    detector: &Detector,
    plan: &Plan,
    captures: &[Capture],
    options: &MissionOptions,
) -> Result<Vec<MissionFrame>> {
    let jobs: Vec<(&Capture, fruitcount_sim::BedId, AisleSide)> = captures
        .iter()
        .filter_map(|c| {
            let (bed, side) = face_held(spec, world, camera, renderer, plan, &c.odometry)?;
            Some((c, bed, side))
        })
        .collect();
    jobs.par_iter()
        .map(|&(capture, bed, side)| {
            let t = capture.requested_s;
            let target = Target {
                label: format!("stream {t:.2} s, bed {bed} {}", side_name(side)),
                bed,
                side,
                attempt: 0,
                seed: options
                    .seed
                    .wrapping_mul(1000)
                    .wrapping_add(STREAM_SEED)
                    .wrapping_add(capture.index as u64),
            };
            // Judged square-on to the face it holds (where it was taken from is free).
            let o = &capture.odometry;
            let square = Reference::hover(t, o.position.coords, face_yaw(side));
            let view = check::view_error(o, &square);
            see(
                spec, world, renderer, detector, &target, capture, view, false, options,
            )
        })
        .collect()
}

/// Each bed's count from every usable frame of it, the views' (`frames`) and the stream's
/// (`stream`), fused in 3-D: its located in-bed fruit grouped into fruit
/// ([`fusion::group_views`]). A bed's `west` and `east` are the fruit seen from each side,
/// `merged` those seen from both.
pub(super) fn fuse_beds(
    spec: &MissionSpec,
    world: &World,
    frames: &[MissionFrame],
    stream: &[MissionFrame],
    fusion_params: &FusionParams,
) -> Vec<BedReport> {
    let truth = world.truth(spec.plant, &spec.beds);
    let usable: Vec<&MissionFrame> = frames
        .iter()
        .chain(stream)
        .filter(|f| f.problem.is_none())
        .collect();
    spec.beds
        .iter()
        .enumerate()
        .map(|(k, &bed)| {
            let of_bed: Vec<&MissionFrame> =
                usable.iter().copied().filter(|f| f.bed == bed).collect();
            let views: Vec<(usize, [f64; 3], AisleSide)> = of_bed
                .iter()
                .enumerate()
                .flat_map(|(i, f)| {
                    f.located
                        .iter()
                        .filter(|l| l.in_bed)
                        .map(move |l| (i, l.world, f.side))
                })
                .collect();
            let points: Vec<(usize, [f64; 3])> = views.iter().map(|v| (v.0, v.1)).collect();
            let groups = fusion::group_views(&points, fusion_params.merge_radius_m);
            let n = groups.iter().copied().max().map_or(0, |m| m + 1);
            let mut sides = vec![[false; 2]; n];
            for (v, &g) in views.iter().zip(&groups) {
                sides[g][usize::from(v.2 == AisleSide::East)] = true;
            }
            let west = sides.iter().filter(|s| s[0]).count();
            let east = sides.iter().filter(|s| s[1]).count();
            let seen = |side| of_bed.iter().any(|f| f.side == side);
            BedReport {
                bed: bed.get(),
                count: n,
                truth: truth.per_bed[k].1 as usize,
                west,
                east,
                merged: west + east - n,
                sides_seen: usize::from(seen(AisleSide::West)) + usize::from(seen(AisleSide::East)),
            }
        })
        .collect()
}
