//! Phase 7: the score and the report of a flown mission (`fruitcount mission --json`), and its
//! text.

use super::frame::MissionFrame;
use super::options::{MissionOptions, ViewSpeed};
use crate::bound::{BoundParams, MissionBound};
use crate::plan::MissionSpec;
use crate::score::Points;
use crate::view::WorldSource;
use fruitcount_planner::Plan;
use fruitcount_sim::FaultEvent;
use fruitcount_sim::World;
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::estimator::Distrust;
use fruitcount_sim::flight::{FlightEvent, FlightLog};
use fruitcount_sim::referee::{Collision, Struck};
use serde::Serialize;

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
    /// True speed at the capture, m/s.
    pub speed_m_s: f64,
    /// Detections of the species.
    pub detections: usize,
    /// Of those, in the bed.
    pub in_bed: usize,
    /// 0 for the view's first frame, then 1, 2, ... for its recaptures.
    #[serde(skip_serializing_if = "is_zero")]
    pub attempt: usize,
    /// How long the UAV stopped at the view for it, s (pushed off the view, it waits).
    #[serde(skip_serializing_if = "is_zero_f64")]
    pub waited_s: f64,
    /// How long the UAV stopped at the view to level the camera, s: on the view, a tilted
    /// frame would have cut off part of the bed (a narrow camera's passes). Not a fault.
    #[serde(skip_serializing_if = "is_zero_f64")]
    pub levelled_s: f64,
    /// Why it could not be counted (`missing`, `black`, ...), if it could not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub problem: Option<&'static str>,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

/// A fault the mission noticed and what it did about it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeenFault {
    /// When, s.
    pub t_s: f64,
    /// What was seen (`missing`, `black`, `corrupt`, `stale`, `no_depth`, `untrusted_pose`,
    /// `off_view`, `out_of_frame`, `odometry_stale`, `odometry_rejected`, `hold_timeout`).
    pub what: String,
    /// The view, for a frame.
    pub view: Option<String>,
    /// What the mission did.
    pub action: String,
}

/// The faults of a mission: those injected, and those the mission noticed with what it did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultsReport {
    /// The per-mission faults drawn at take-off (the per-frame ones show in `noticed`).
    pub injected: Vec<FaultEvent>,
    /// What the mission noticed and did, in time order.
    pub noticed: Vec<SeenFault>,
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
    /// The planned speed's cap at the views, m/s (0: stopping at each).
    pub view_speed_m_s: f64,
    /// Why that cap (`the tracker's limit`, `a 10 ms exposure smears ≤ 4.5 px`, `as set`,
    /// `stopping at each`).
    pub view_speed_from: String,
}

/// The fly-through frames of a mission ([`MissionOptions::stream_hz`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StreamReport {
    /// The camera's rate along the flight, Hz.
    pub hz: f64,
    /// Frames that held a mission bed face (the only ones rendered).
    pub frames: usize,
    /// Those that were counted (the others' problems below).
    pub counted: usize,
    /// The fewest and the most stream frames counted of one mission bed face.
    pub per_face: [usize; 2],
    /// Why the others were not counted, by problem.
    pub problems: std::collections::BTreeMap<&'static str, usize>,
    /// Detections in those frames that lay in their bed (the views of fruit fused).
    pub in_bed: usize,
}

/// The mission report (`fruitcount mission --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MissionReport {
    /// The species (`Tomato`).
    pub plant: &'static str,
    /// The beds.
    pub beds: Vec<u8>,
    /// The world (`scenario eval_4`, `organisers seed 3`, `uniform seed 3`).
    pub world: String,
    /// The seed.
    pub seed: u64,
    /// Fruit counted.
    pub count: usize,
    /// True fruit.
    pub truth: usize,
    /// Per bed.
    pub per_bed: Vec<BedReport>,
    /// Whether every bed was counted from both sides with usable frames. When false the
    /// count is not to be trusted: `incomplete_beds` were not.
    pub complete: bool,
    /// The beds not counted from both sides.
    pub incomplete_beds: Vec<u8>,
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
    /// The views' frames.
    pub frames: Vec<FrameReport>,
    /// The fly-through frames (absent without [`MissionOptions::stream_hz`]); each bed is
    /// then fused from all its usable frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stream: Option<StreamReport>,
    /// The faults (absent when none was injected or noticed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultsReport>,
    /// The best this mission could score: lower bounds on its distance and time through the
    /// plan's views and from anywhere a frame counts ([`crate::bound`]); absent when the
    /// greenhouse leaves a face no view.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bound: Option<MissionBound>,
    /// The bed faces no pose covers ([`crate::plan::uncovered_faces`]), flown from their
    /// standard views (absent when there is none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub uncovered: Vec<crate::plan::Uncovered>,
}

fn describe_world(source: &WorldSource) -> String {
    match source {
        WorldSource::Scenario(s) => format!("scenario {s}"),
        WorldSource::Seeded { seed, generator } => format!("{} seed {seed}", generator.name()),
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
    let fastest = r.frames.iter().map(|f| f.speed_m_s).fold(0.0, f64::max);
    let tilt = r
        .frames
        .iter()
        .map(|f| f.attitude_deg[0].hypot(f.attitude_deg[1]))
        .fold(0.0, f64::max);
    let _ = writeln!(
        s,
        "views: {} frames at up to {:.1} m/s (cap {:.1} m/s: {}), tilted at most {:.1}°",
        r.frames.len(),
        fastest,
        f.view_speed_m_s,
        f.view_speed_from,
        tilt
    );
    for line in crate::plan::uncovered_lines(&r.uncovered) {
        let _ = writeln!(s, "  uncovered: {line}");
    }
    if let Some(st) = &r.stream {
        let _ = writeln!(
            s,
            "stream: {} frames at {} Hz held a mission bed face, {} counted ({}–{} a face), {} fruit views; each bed fused in 3-D from all its frames",
            st.frames, st.hz, st.counted, st.per_face[0], st.per_face[1], st.in_bed
        );
    }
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
    if let Some(f) = &r.faults {
        let _ = writeln!(
            s,
            "faults: {} injected, {} noticed",
            f.injected.len(),
            f.noticed.len()
        );
        for e in &f.injected {
            let _ = writeln!(s, "  injected {} at t = {:.2} s", e.kind, e.t_s);
        }
        for n in &f.noticed {
            let view = n
                .view
                .as_deref()
                .map_or(String::new(), |v| format!(" ({v})"));
            let _ = writeln!(s, "  t = {:.2} s: {}{view}: {}", n.t_s, n.what, n.action);
        }
    }
    if !r.complete {
        let beds: Vec<String> = r.incomplete_beds.iter().map(u8::to_string).collect();
        let _ = writeln!(
            s,
            "INCOMPLETE: bed {} not counted from both sides; the count is not to be trusted",
            beds.join(", ")
        );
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
    if let Some(b) = &r.bound {
        let _ = writeln!(
            s,
            "best possible: {:.2} through these views (≥ {:.1} s, ≥ {:.1} m), {:.2} from anywhere a frame counts (≥ {:.1} s, ≥ {:.1} m)",
            b.views.best,
            b.views.time_s,
            b.views.distance_m,
            b.anywhere.best,
            b.anywhere.time_s,
            b.anywhere.distance_m
        );
    }
    s
}

/// The report of a flown mission: the referee's verdict, the count against the world's truth,
/// the score, the flight against the plan, and every frame.
pub(super) fn report_of(
    spec: &MissionSpec,
    world: &World,
    options: &MissionOptions,
    plan: &Plan,
    flight: &FlightLog,
    frames: &[MissionFrame],
    stream: &[MissionFrame],
    per_bed: Vec<BedReport>,
    mut noticed: Vec<SeenFault>,
    levelled: &[String],
    speed: ViewSpeed,
    uncovered: Vec<crate::plan::Uncovered>,
) -> MissionReport {
    let truth = world.truth(spec.plant, &spec.beds).total as usize;
    let count = per_bed.iter().map(|b| b.count).sum();
    let v = &flight.verdict;
    let void = v
        .void
        .map(|x| x.to_string())
        .or_else(|| (!v.returned).then(|| "the UAV did not return to the start".to_string()));
    let points = Points::new(
        count,
        truth,
        v.time_s,
        v.distance_m,
        v.collisions.len(),
        void.is_some(),
    );
    noticed.extend(flight_faults(flight));
    let levelled_at = |f: &MissionFrame| f.attempt == 0 && levelled.contains(&f.label);
    noticed.extend(frames.iter().filter(|f| f.waited_s > 0.0 && !levelled_at(f)).map(|f| SeenFault {
        t_s: f.truth.t_s - f.waited_s,
        what: "off_view".into(),
        view: Some(f.label.clone()),
        action: format!(
            "stopped at the view {:.2} s until back on it (within {:.2} m, the camera within {:.0}°)",
            f.waited_s,
            super::check::MAX_VIEW_OFFSET_M,
            super::check::MAX_VIEW_AXIS_ERROR_DEG
        ),
    }));
    noticed.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let faults = (!flight.faults.is_empty() || !noticed.is_empty()).then(|| FaultsReport {
        injected: flight.faults.clone(),
        noticed,
    });
    let incomplete_beds: Vec<u8> = per_bed
        .iter()
        .filter(|b| b.sides_seen < 2)
        .map(|b| b.bed)
        .collect();
    let bound = crate::bound::mission_bound(
        &world.greenhouse,
        &options.camera.camera(),
        spec,
        &plan.viewpoints,
        &BoundParams {
            airframe: options.flight.airframe,
            return_radius_m: options.flight.referee.return_radius_m,
        },
    )
    .ok();
    let stream = (options.stream_hz > 0.0).then(|| {
        let counted: Vec<&MissionFrame> = stream.iter().filter(|f| f.problem.is_none()).collect();
        let per_face: Vec<usize> = spec
            .beds
            .iter()
            .flat_map(|&b| {
                [AisleSide::West, AisleSide::East].map(|side| {
                    counted
                        .iter()
                        .filter(|f| f.bed == b && f.side == side)
                        .count()
                })
            })
            .collect();
        StreamReport {
            hz: options.stream_hz,
            frames: stream.len(),
            counted: counted.len(),
            per_face: [
                per_face.iter().copied().min().unwrap_or(0),
                per_face.iter().copied().max().unwrap_or(0),
            ],
            problems: stream.iter().filter_map(|f| f.problem.as_ref()).fold(
                std::collections::BTreeMap::new(),
                |mut m, p| {
                    *m.entry(p.name()).or_insert(0) += 1;
                    m
                },
            ),
            in_bed: counted
                .iter()
                .map(|f| f.located.iter().filter(|l| l.in_bed).count())
                .sum(),
        }
    });
    MissionReport {
        bound,
        uncovered,
        stream,
        complete: incomplete_beds.is_empty(),
        incomplete_beds,
        faults,
        plant: spec.plant.mission_name(),
        beds: spec.beds.iter().map(|b| b.get()).collect(),
        world: describe_world(&options.world),
        seed: options.seed,
        count,
        truth,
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
            view_speed_m_s: speed.m_s,
            view_speed_from: speed.from,
        },
        frames: frames
            .iter()
            .map(|f| frame_report(f, levelled_at(f)))
            .collect(),
    }
}

fn frame_report(f: &MissionFrame, levelled: bool) -> FrameReport {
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
        speed_m_s: f.truth.velocity.norm(),
        detections: f.detections.len(),
        in_bed: f.located.iter().filter(|l| l.in_bed).count(),
        attempt: f.attempt,
        waited_s: if levelled { 0.0 } else { f.waited_s },
        levelled_s: if levelled { f.waited_s } else { 0.0 },
        problem: f.problem.map(|p| p.name()),
    }
}

/// The holds, resumes and aborts of the flight as noticed faults.
fn flight_faults(flight: &FlightLog) -> Vec<SeenFault> {
    let mut out = Vec::new();
    // The open outage: when it began, why, and when the hold timed out.
    let mut hold: Option<(f64, Distrust, Option<f64>)> = None;
    for e in &flight.events {
        match *e {
            FlightEvent::Hold { t_s, why } => hold = Some((t_s, why, None)),
            FlightEvent::Abort { t_s } => {
                if let Some(h) = hold.as_mut() {
                    h.2 = Some(t_s);
                }
            }
            FlightEvent::Resume { t_s, outage_s } => {
                if let Some((t0, why, abort)) = hold.take() {
                    let action = match abort {
                        None => format!(
                            "held on dead reckoning; odometry back after {outage_s:.2} s, went on at t = {t_s:.2} s"
                        ),
                        Some(ta) => format!(
                            "held on dead reckoning until t = {ta:.2} s, then flew home; odometry back after {outage_s:.2} s"
                        ),
                    };
                    out.push(SeenFault {
                        t_s: t0,
                        what: odometry_name(why).into(),
                        view: None,
                        action,
                    });
                }
            }
            FlightEvent::Replan { .. } => {}
        }
    }
    if let Some((t0, why, _)) = hold {
        out.push(SeenFault {
            t_s: t0,
            what: odometry_name(why).into(),
            view: None,
            action: "held on dead reckoning; the odometry did not come back in flight".into(),
        });
    }
    out
}

fn odometry_name(why: Distrust) -> &'static str {
    match why {
        Distrust::Stale => "odometry_stale",
        Distrust::Rejected => "odometry_rejected",
    }
}
