//! The whole mission (`fruitcount mission Tomato 2 3 8`): plan, fly, see, count, score.
//!
//! # How it works
//!
//! The phases, and the file of each:
//! 1. **World**: a built-in scenario, a scenario file, or a seeded random configuration.
//! 2. **Plan** (`fly`): two viewpoints per bed, the roadmap, the TSP tour and the time-optimal
//!    trajectory ([`crate::plan::plan_mission`]).
//! 3. **Flight** (`fly`): the rapier simulator tracks the trajectory from the start at take-off
//!    height; a frame is taken when the trajectory passes each viewpoint, at the UAV's
//!    *actual* (simulated, tilted) pose.
//! 4. **Vision** (`see`): every frame is rendered and the detector counts the mission's species (the
//!    frames are independent, so they are rendered and counted in parallel after the
//!    flight; simulated time is unaffected: counting is instantaneous on the UAV's clock). The
//!    renderer (scene, leaf textures, propellers) is made on the other core during the flight.
//! 5. **Location**: each detection's optical-frame point (centroid, median depth) goes to the
//!    world through the *odometry* pose (what the UAV believes, noisy when odometry noise is
//!    on) and the camera mount. Points outside the viewed bed's plant volume (a plant of the
//!    level above, a shelf behind) are dropped.
//! 6. **Fusion** (`see`): per bed, the west and the east detections are paired one-to-one, nearest
//!    first, when their (y, z) positions on the plant plane are within
//!    [`FusionParams::merge_radius_m`](crate::fusion::FusionParams::merge_radius_m): a fruit through the slab, seen from both sides, or two
//!    coincident halves on opposite faces, count once. The bed's count is
//!    `west + east − pairs`.
//! 7. **Score** (`report`): the referee's time, distance and collisions with the count against the
//!    world's truth ([`crate::score::Points`]).

//!
//! [`MissionOptions`] (`options`) configures every phase; the 50 Hz trace is written by
//! `trace`.

pub(crate) mod check;
mod frame;
mod options;
mod pilot;
mod report;
mod see;
mod stream;
mod trace;

pub use check::{
    FrameProblem, MAX_CLOCK_SKEW_S, MAX_FLAT_ROWS, MAX_FRAME_AGE_S, MAX_VIEW_AXIS_ERROR_DEG,
    MAX_VIEW_OFFSET_M, MAX_VIEW_ROLL_DEG, ViewError, view_error,
};
pub use frame::{Located, MissionFrame};
pub use options::{MissionOptions, PassSpeed, ViewSpeed, check_stream_hz};
pub use pilot::{MAX_ATTEMPTS, TIME_MARGIN_S, references};
pub use report::{
    BedReport, CollisionReport, FaultsReport, FlightReport, FrameReport, MissionReport, SeenFault,
    StreamReport, text_report,
};
pub use trace::{TRACE_COLUMNS, trace_csv, trace_rows};

use crate::plan::{MissionSpec, plan_mission};
use crate::{Error, Result};
use fruitcount_planner::Plan;
use fruitcount_sim::flight::{FlightLog, Leg, Simulator};
use fruitcount_sim::{Camera, World};
use nalgebra::Point3;

/// A flown mission: its inputs, plan, flight, frames and report.
#[derive(Debug, Clone)]
pub struct Mission {
    /// The mission.
    pub spec: MissionSpec,
    /// The world flown in.
    pub world: World,
    /// The camera that took the frames (its intrinsics are the recording's `camera_info`).
    pub camera: Camera,
    /// The plan.
    pub plan: Plan,
    /// The flight log (trace at 50 Hz, verdict).
    pub flight: FlightLog,
    /// The views' frames in the order taken.
    pub frames: Vec<MissionFrame>,
    /// The fly-through frames ([`MissionOptions::stream_hz`]) that held a mission bed face,
    /// in the order taken (empty without it).
    pub stream: Vec<MissionFrame>,
    /// The report.
    pub report: MissionReport,
}

/// Flies a mission in a world built from `options.world`.
///
/// # Errors
/// Unknown scenarios or invalid scenario files; planner failures (which are bugs for valid
/// missions).
pub fn run_mission(spec: &MissionSpec, options: &MissionOptions) -> Result<Mission> {
    let world = options.world.build(Some(spec))?;
    fly_mission(spec, world, options)
}

/// Flies a mission in `world`.
///
/// # Errors
/// Planner or simulator failures (bugs for valid missions).
pub fn fly_mission(spec: &MissionSpec, world: World, options: &MissionOptions) -> Result<Mission> {
    let camera = options.camera.camera();
    let view = camera.fit_view(&options.view, &world.greenhouse);
    let speed = options.view_speed(&view);
    let plan_params = fruitcount_planner::PlanParams {
        view_speed: speed.m_s,
        ..options.plan
    };
    let plan = plan_mission(&world.greenhouse, &camera, spec, &view, &plan_params)?;
    let faults = options.faults.realise(options.seed, plan.duration_s);
    let refs = references(&plan);
    let start = Point3::from(refs[0].position);
    let sim = Simulator::new(&world.greenhouse, start, refs[0].yaw, options.flight)?
        .with_faults(faults)
        .with_stream(options.stream_hz);
    let shared = pilot::Shared::new(spec, &world, &camera, &plan, options, plan_params);
    // The flight runs on this thread; each frame is rendered and counted on the other core
    // as it is taken (the renderer is made there first).
    let (flight, seen, errors, levelled, streamed) = rayon::scope(|scope| {
        let shared = &shared;
        scope.spawn(move |_| {
            shared.renderer();
        });
        let mut pilot = pilot::MissionPilot::new(scope, shared);
        let flight = sim.fly_piloted(
            Leg {
                references: refs.clone(),
                captures: plan.view_times.clone(),
            },
            &mut pilot,
        );
        (
            flight,
            pilot.seen,
            pilot.errors,
            pilot.levelled,
            pilot.stream,
        )
    });
    let flight = flight?;
    if let Some(e) = errors.into_iter().next() {
        return Err(e);
    }
    let stream = shared.stream(&streamed)?;
    let mut frames = shared.into_frames()?;
    let per_bed = if options.stream_hz > 0.0 {
        stream::fuse_beds(spec, &world, &frames, &stream, &options.fusion)
    } else {
        see::fuse_beds(spec, &world, &mut frames, &options.fusion)
    };
    let uncovered = crate::plan::uncovered_faces(&world.greenhouse, &camera, &spec.beds, &view)?;
    let report = report::report_of(
        spec, &world, options, &plan, &flight, &frames, &stream, per_bed, seen, &levelled, speed,
        uncovered,
    );
    Ok(Mission {
        spec: spec.clone(),
        world,
        camera,
        plan,
        flight,
        frames,
        stream,
        report,
    })
}

/// Parses a mission from its words, for the command line (`Tomato 2 3 8`).
///
/// # Errors
/// [`Error::Usage`] naming what is wrong.
pub fn parse_words(words: &[String]) -> Result<MissionSpec> {
    if words.is_empty() {
        return Err(Error::Usage(
            "no mission: expected `<Plant> <bed> ...`, e.g. `Tomato 2 3 8`".into(),
        ));
    }
    MissionSpec::parse(&words.join(" "))
}
