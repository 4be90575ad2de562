//! The whole mission (`fruitcount mission Tomato 2 3 8`): plan, fly, see, count, score.
//!
//! 1. **World**: a built-in scenario, a scenario file, or a seeded random configuration.
//! 2. **Plan**: two viewpoints per bed, the roadmap, the TSP tour and the time-optimal
//!    trajectory ([`crate::plan::plan_mission`]).
//! 3. **Flight**: the rapier simulator tracks the trajectory from the start at take-off
//!    height; a frame is taken when the trajectory passes each viewpoint, at the UAV's
//!    *actual* (simulated, tilted) pose.
//! 4. **Vision**: every frame is rendered and the detector counts the mission's species (the
//!    frames are independent, so they are rendered and counted in parallel after the
//!    flight; simulated time is unaffected: counting is instantaneous on the UAV's clock).
//! 5. **Location**: each detection's optical-frame point (centroid, median depth) goes to the
//!    world through the *odometry* pose (what the UAV believes, noisy when odometry noise is
//!    on) and the camera mount. Points outside the viewed bed's plant volume (a plant of the
//!    level above, a shelf behind) are dropped.
//! 6. **Fusion**: per bed, the west and the east detections are paired one-to-one, nearest
//!    first, when their (y, z) positions on the plant plane are within
//!    [`FusionParams::merge_radius_m`]: a fruit through the slab, seen from both sides, or two
//!    coincident halves on opposite faces, count once. The bed's count is
//!    `west + east − pairs`.
//! 7. **Score**: the referee's time, distance and collisions with the count against the
//!    world's truth ([`crate::score::Points`]).

use crate::count::{fruit_of, intrinsics_of};
use crate::fusion::{self, FusionParams};
use crate::plan::{MissionSpec, plan_mission};
use crate::score::Points;
use crate::view::WorldSource;
use crate::{Error, Result};
use fruitcount_planner::{Plan, PlanParams};
use fruitcount_sim::camera::{AisleSide, ViewParams};
use fruitcount_sim::flight::{Capture, FlightLog, FlightParams, Simulator, Trajectory, UavState};
use fruitcount_sim::referee::{Collision, Struck};
use fruitcount_sim::{BedId, Camera, Frame, Reference, RenderOptions, Renderer, World};
use fruitcount_vision::{Detection, Detector};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

/// Everything a mission can be configured with.
#[derive(Debug, Clone)]
pub struct MissionOptions {
    /// Where the plants come from.
    pub world: WorldSource,
    /// The seed of the image noise (each frame derives its own from it).
    pub seed: u64,
    /// The flight (airframe, controller, disturbances, referee).
    pub flight: FlightParams,
    /// The detector (its camera is replaced by the world's).
    pub detector: Detector,
    /// The viewpoints.
    pub view: ViewParams,
    /// The planner.
    pub plan: PlanParams,
    /// The fusion of the two sides.
    pub fusion: FusionParams,
    /// Keep every rendered frame in [`Mission::frames`] (for recordings).
    pub keep_images: bool,
}

impl MissionOptions {
    /// The defaults with a seeded random plant configuration.
    pub fn random(seed: u64) -> Self {
        Self {
            world: WorldSource::Random(seed),
            seed,
            flight: FlightParams::default(),
            detector: Detector::default(),
            view: ViewParams::default(),
            plan: PlanParams::default(),
            fusion: FusionParams::default(),
            keep_images: false,
        }
    }

    /// The defaults in a scenario (built-in name or file).
    pub fn scenario(name: &str) -> Self {
        Self {
            world: WorldSource::Scenario(name.to_string()),
            ..Self::random(0)
        }
    }

    /// What the command line and Python ask for: a scenario if given, else a procedural or a
    /// random configuration of `seed`; `seed` also seeds the image noise and the disturbances
    /// (`wind_force_n`, `odometry_position_m`; 0 for none).
    pub fn of_choices(
        scenario: Option<&str>,
        procedural: bool,
        seed: u64,
        wind_force_n: f64,
        odometry_position_m: f64,
    ) -> Self {
        let mut o = match (scenario, procedural) {
            (Some(s), _) => Self {
                seed,
                ..Self::scenario(s)
            },
            (None, true) => Self {
                world: WorldSource::Procedural(seed),
                ..Self::random(seed)
            },
            (None, false) => Self::random(seed),
        };
        o.flight.disturbance =
            fruitcount_sim::Disturbance::of_levels(wind_force_n, odometry_position_m, seed);
        o
    }
}

/// A fruit located in the world from one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Located {
    /// Index of the detection in its frame's detections.
    pub detection: usize,
    /// World position (from the odometry pose), m.
    pub world: [f64; 3],
    /// Whether it lies in the viewed bed's plant volume (counted) or not (dropped).
    pub in_bed: bool,
    /// Index in the other side's frame of the detection it was merged with.
    pub merged_with: Option<usize>,
}

/// One frame of the mission.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// The viewpoint's label (`bed 8 west`).
    pub label: String,
    /// The bed viewed.
    pub bed: BedId,
    /// The side it is viewed from.
    pub side: AisleSide,
    /// The true state when it was taken.
    pub truth: UavState,
    /// The odometry's state when it was taken.
    pub odometry: UavState,
    /// The detector's output (the mission's species).
    pub detections: Vec<Detection>,
    /// The detections located in the world.
    pub located: Vec<Located>,
    /// The rendered frame, if [`MissionOptions::keep_images`].
    pub image: Option<Frame>,
}

/// A flown mission: its inputs, plan, flight, frames and report.
#[derive(Debug, Clone)]
pub struct Mission {
    /// The mission.
    pub spec: MissionSpec,
    /// The world flown in.
    pub world: World,
    /// The plan.
    pub plan: Plan,
    /// The flight log (trace at 50 Hz, verdict).
    pub flight: FlightLog,
    /// The frames in the order taken.
    pub frames: Vec<FrameRecord>,
    /// The report.
    pub report: MissionReport,
}

/// Counted and true fruit of one bed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BedReport {
    /// The bed.
    pub bed: u8,
    /// Fruit counted (after fusion).
    pub count: usize,
    /// True fruit of the mission's species.
    pub truth: usize,
    /// Detections kept from the west side.
    pub west: usize,
    /// Detections kept from the east side.
    pub east: usize,
    /// Pairs merged (seen from both sides).
    pub merged: usize,
    /// Sides of the bed a frame was taken from (2 unless the run was cut short).
    pub sides_seen: usize,
}

/// One frame in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameReport {
    /// The viewpoint.
    pub label: String,
    /// Simulated time, s.
    pub t_s: f64,
    /// True UAV position, m.
    pub position: [f64; 3],
    /// True roll, pitch, yaw, degrees.
    pub attitude_deg: [f64; 3],
    /// Detections of the species.
    pub detections: usize,
    /// Of those, in the bed.
    pub in_bed: usize,
}

/// A collision in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CollisionReport {
    /// When, s.
    pub t_s: f64,
    /// Where the UAV's centre was, m.
    pub position: [f64; 3],
    /// What was struck (`post`, `tray 8`, `horizontal pipe`, `vertical pipe`, `floor`,
    /// `arena boundary`).
    pub with: String,
}

/// How well the flight followed the plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightReport {
    /// Planned path length, m.
    pub planned_length_m: f64,
    /// Planned trajectory duration, s.
    pub planned_duration_s: f64,
    /// Largest distance from the reference, m.
    pub max_tracking_error_m: f64,
    /// RMS distance from the reference, m.
    pub rms_tracking_error_m: f64,
    /// Largest tilt, degrees.
    pub max_tilt_deg: f64,
    /// When the count was reported, s.
    pub reported_s: Option<f64>,
    /// Physics steps.
    pub physics_steps: u64,
}

/// The mission report (`fruitcount mission --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MissionReport {
    /// The species (`Tomato`).
    pub plant: &'static str,
    /// The beds.
    pub beds: Vec<u8>,
    /// The world (`scenario eval_4`, `random seed 3`).
    pub world: String,
    /// The seed.
    pub seed: u64,
    /// Fruit counted.
    pub count: usize,
    /// True fruit.
    pub truth: usize,
    /// Per bed.
    pub per_bed: Vec<BedReport>,
    /// Mission time, s.
    pub time_s: f64,
    /// Path length flown, m.
    pub distance_m: f64,
    /// Number of collision events.
    pub collisions: usize,
    /// The collision events.
    pub collision_events: Vec<CollisionReport>,
    /// Why the run is void, or None.
    pub void: Option<String>,
    /// The score.
    pub points: Points,
    /// The flight against the plan.
    pub flight: FlightReport,
    /// The frames.
    pub frames: Vec<FrameReport>,
}

fn describe_world(source: &WorldSource) -> String {
    match source {
        WorldSource::Scenario(s) => format!("scenario {s}"),
        WorldSource::Random(seed) => format!("random seed {seed}"),
        WorldSource::Procedural(seed) => format!("procedural seed {seed}"),
    }
}

fn describe_struck(c: &Collision) -> String {
    match c.struck {
        Struck::Obstacle { kind, .. } => match kind {
            fruitcount_sim::ObstacleKind::Tray(bed) => format!("tray {bed}"),
            fruitcount_sim::ObstacleKind::Post => "post".into(),
            fruitcount_sim::ObstacleKind::HorizontalPipe => "horizontal pipe".into(),
            fruitcount_sim::ObstacleKind::VerticalPipe => "vertical pipe".into(),
        },
        Struck::Floor => "floor".into(),
        Struck::ArenaBoundary => "arena boundary".into(),
    }
}

/// The planner's samples as the controller's references.
pub fn references(plan: &Plan) -> Vec<Reference> {
    plan.samples
        .iter()
        .map(|s| Reference {
            t_s: s.t,
            position: Vector3::from(s.position),
            velocity: Vector3::from(s.velocity),
            acceleration: Vector3::from(s.acceleration),
            yaw: s.yaw,
            yaw_rate: s.yaw_rate,
        })
        .collect()
}

/// Flies a mission in a world built from `options.world`.
///
/// # Errors
/// Unknown scenarios or invalid scenario files; planner failures (which are bugs for valid
/// missions).
pub fn run_mission(spec: &MissionSpec, options: &MissionOptions) -> Result<Mission> {
    let world = options.world.build()?;
    fly_mission(spec, world, options)
}

/// Flies a mission in `world`.
///
/// # Errors
/// Planner or simulator failures (bugs for valid missions).
pub fn fly_mission(spec: &MissionSpec, world: World, options: &MissionOptions) -> Result<Mission> {
    let camera = Camera::default();
    let plan = plan_mission(
        &world.greenhouse,
        &camera,
        spec,
        &options.view,
        &options.plan,
    )?;
    let refs = references(&plan);
    let trajectory = Trajectory::new(&refs)?;
    let start = Point3::from(refs[0].position);
    let sim = Simulator::new(&world.greenhouse, start, refs[0].yaw, options.flight)?;
    let mut captures: Vec<Capture> = Vec::with_capacity(plan.view_times.len());
    let flight = sim.fly(&trajectory, &plan.view_times, |c| captures.push(c))?;

    // Render and count every frame taken (in parallel: frames are independent).
    let renderer = Renderer::new(&world, camera.clone());
    let detector = options
        .detector
        .with_camera(intrinsics_of(&camera.intrinsics));
    let fruit = fruit_of(spec.plant);
    let mut frames = captures
        .par_iter()
        .map(|c| -> Result<FrameRecord> {
            let vp_index = plan.order[c.index];
            let bed = spec.beds[vp_index / 2];
            let side = if vp_index % 2 == 0 {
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
            let image = renderer.render(&c.truth.pose(), &render);
            let count = detector.count_species(&crate::count::frame_of(&image)?, &[fruit])?;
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
            Ok(FrameRecord {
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
        .collect::<Result<Vec<_>>>()?;

    let truth = world.truth(spec.plant, &spec.beds);
    let mut per_bed = Vec::with_capacity(spec.beds.len());
    for (k, &bed) in spec.beds.iter().enumerate() {
        let west = frames
            .iter()
            .position(|f| f.bed == bed && f.side == AisleSide::West);
        let east = frames
            .iter()
            .position(|f| f.bed == bed && f.side == AisleSide::East);
        let (nw, ne, merged) = fuse_bed(&mut frames, west, east, &options.fusion);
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
    let count = per_bed.iter().map(|b| b.count).sum();
    let v = &flight.verdict;
    let void = v
        .void
        .map(|x| x.to_string())
        .or_else(|| (!v.returned).then(|| "the UAV did not return to the start".to_string()));
    let points = Points::new(
        count,
        truth.total as usize,
        v.time_s,
        v.distance_m,
        v.collisions.len(),
        void.is_some(),
    );
    let report = MissionReport {
        plant: spec.plant.mission_name(),
        beds: spec.beds.iter().map(|b| b.get()).collect(),
        world: describe_world(&options.world),
        seed: options.seed,
        count,
        truth: truth.total as usize,
        per_bed,
        time_s: v.time_s,
        distance_m: v.distance_m,
        collisions: v.collisions.len(),
        collision_events: v
            .collisions
            .iter()
            .map(|c| CollisionReport {
                t_s: c.t_s,
                position: [c.position.x, c.position.y, c.position.z],
                with: describe_struck(c),
            })
            .collect(),
        void,
        points,
        flight: FlightReport {
            planned_length_m: plan.length_m,
            planned_duration_s: plan.duration_s,
            max_tracking_error_m: flight.max_tracking_error_m,
            rms_tracking_error_m: flight.rms_tracking_error_m,
            max_tilt_deg: flight.max_tilt_rad.to_degrees(),
            reported_s: v.reported_s,
            physics_steps: flight.steps,
        },
        frames: frames
            .iter()
            .map(|f| {
                let p = f.truth.pose();
                FrameReport {
                    label: f.label.clone(),
                    t_s: f.truth.t_s,
                    position: [p.position.x, p.position.y, p.position.z],
                    attitude_deg: [
                        p.roll.to_degrees(),
                        p.pitch.to_degrees(),
                        p.yaw.to_degrees(),
                    ],
                    detections: f.detections.len(),
                    in_bed: f.located.iter().filter(|l| l.in_bed).count(),
                }
            })
            .collect(),
    };
    Ok(Mission {
        spec: spec.clone(),
        world,
        plan,
        flight,
        frames,
        report,
    })
}

/// Merges the in-bed detections of the west and east frames of one bed (views of one fruit
/// from both sides, nearest first, within the merge radius: [`fusion::group_views`]); marks
/// the pairs; returns (west, east, pairs).
fn fuse_bed(
    frames: &mut [FrameRecord],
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

/// The columns of [`trace_rows`].
pub const TRACE_COLUMNS: [&str; 14] = [
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "ref_x_m",
    "ref_y_m",
    "ref_z_m",
    "ref_yaw_rad",
];

/// The flight trace at the control rate (50 Hz), one row per tick: time; true position;
/// roll, pitch, yaw (radians); velocity; the reference position and heading being tracked.
pub fn trace_rows(log: &FlightLog) -> Vec<[f64; 14]> {
    log.trace
        .iter()
        .map(|r| {
            let p = r.state.pose();
            let v = r.state.velocity;
            [
                r.state.t_s,
                p.position.x,
                p.position.y,
                p.position.z,
                p.roll,
                p.pitch,
                p.yaw,
                v.x,
                v.y,
                v.z,
                r.reference.x,
                r.reference.y,
                r.reference.z,
                r.reference_yaw,
            ]
        })
        .collect()
}

/// The flight trace as CSV ([`trace_rows`] under a [`TRACE_COLUMNS`] header).
pub fn trace_csv(log: &FlightLog) -> String {
    use std::fmt::Write;
    let mut s = TRACE_COLUMNS.join(",");
    s.push('\n');
    // Time to the millisecond, positions and speeds to 0.1 mm(/s), angles to 10 µrad.
    let digits = [3, 4, 4, 4, 5, 5, 5, 4, 4, 4, 4, 4, 4, 5];
    for row in trace_rows(log) {
        for (k, (x, d)) in row.iter().zip(digits).enumerate() {
            let sep = if k == 0 { "" } else { "," };
            let _ = write!(s, "{sep}{x:.d$}");
        }
        s.push('\n');
    }
    s
}

/// The human report of `fruitcount mission`.
pub fn text_report(r: &MissionReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let beds: Vec<String> = r.beds.iter().map(u8::to_string).collect();
    let verdict = if r.count == r.truth {
        "exact".to_string()
    } else {
        format!("off by {:+}", r.count as i64 - r.truth as i64)
    };
    let _ = writeln!(
        s,
        "mission {} {} ({}): counted {} of {} ({verdict})",
        r.plant,
        beds.join(" "),
        r.world,
        r.count,
        r.truth
    );
    let _ = writeln!(s, "  bed  counted  true  west  east  both");
    for b in &r.per_bed {
        let mark = if b.count == b.truth { "" } else { "  <- wrong" };
        let _ = writeln!(
            s,
            "  {:>3}  {:>7}  {:>4}  {:>4}  {:>4}  {:>4}{mark}",
            b.bed, b.count, b.truth, b.west, b.east, b.merged
        );
    }
    let f = &r.flight;
    let _ = writeln!(
        s,
        "flight: {:.1} s, {:.1} m flown (planned {:.1} s, {:.1} m); tracking error max {:.2} m, rms {:.2} m; tilt max {:.1}°",
        r.time_s,
        r.distance_m,
        f.planned_duration_s,
        f.planned_length_m,
        f.max_tracking_error_m,
        f.rms_tracking_error_m,
        f.max_tilt_deg
    );
    if r.collisions == 0 {
        let _ = writeln!(s, "collisions: none");
    } else {
        let _ = writeln!(s, "collisions: {}", r.collisions);
        for c in &r.collision_events {
            let _ = writeln!(
                s,
                "  t = {:.2} s at ({:.2}, {:.2}, {:.2}): {}",
                c.t_s, c.position[0], c.position[1], c.position[2], c.with
            );
        }
    }
    if let Some(v) = &r.void {
        let _ = writeln!(s, "VOID: {v}");
    }
    let p = &r.points;
    let _ = writeln!(
        s,
        "score: fruit {:.2} + time {:.2} + distance {:.2} − collisions {:.2} = {:.2}{}",
        p.fruit,
        p.time,
        p.distance,
        p.collision,
        p.total,
        if r.void.is_some() { " (void: 0)" } else { "" }
    );
    s
}
