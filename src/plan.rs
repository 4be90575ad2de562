//! Missions and their plans: the mission string, the viewpoints of its beds, the roadmap of the
//! greenhouse, and the planner's tour and trajectory (`fruitcount plan`).

use crate::{Error, Result};
use fruitcount_planner::{self as planner, Box3, Limits, Plan, PlanParams, Roadmap, Viewpoint};
use fruitcount_sim::camera::{AisleSide, ViewParams};
use fruitcount_sim::{BedId, Camera, Greenhouse, Species, UavPose};
use rayon::prelude::*;
use serde::Serialize;

/// UAV half-width (arm 0.52 m + rotor radius 0.285 m, over √2 for the X frame ≈ 0.65 m) plus a
/// margin, kept from every tray, post and pipe.
pub const OBSTACLE_CLEARANCE_M: f64 = 0.9;
/// Kept from the arena's walls, floor and ceiling by the roadmap (the outer aisles' viewpoints
/// keep [`VIEW_WALL_CLEARANCE_M`] from the walls).
pub const WALL_CLEARANCE_M: f64 = 0.7;
/// The start's height after take-off.
pub const TAKEOFF_HEIGHT_M: f64 = 2.0;

/// "Tomato 2 3 8": the species to count and the beds to see.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissionSpec {
    /// The species.
    pub plant: Species,
    /// The beds, ascending, distinct.
    pub beds: Vec<BedId>,
}

impl std::fmt::Display for MissionSpec {
    /// The competition's `/red/plants_beds` text: `Tomato 2 3 8`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.plant.mission_name())?;
        for b in &self.beds {
            write!(f, " {}", b.get())?;
        }
        Ok(())
    }
}

impl MissionSpec {
    /// From the plant name and bed numbers. Beds may come in any order (they are sorted);
    /// duplicates and beds outside 1..27 are rejected.
    ///
    /// # Errors
    /// [`Error::Usage`] naming the problem.
    pub fn new(plant: &str, beds: &[i64]) -> Result<Self> {
        let plant: Species = plant.parse().map_err(|_| {
            Error::Usage(format!(
                "unknown plant `{plant}`: expected Tomato, Pepper or Eggplant"
            ))
        })?;
        if beds.is_empty() {
            return Err(Error::Usage(
                "no beds: give at least one bed number (1..27)".into(),
            ));
        }
        let mut ids = beds
            .iter()
            .map(|&b| BedId::new(b).map_err(|e| Error::Usage(e.to_string())))
            .collect::<Result<Vec<_>>>()?;
        ids.sort();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::Usage(format!("bed {} is listed twice", w[0])));
        }
        Ok(Self { plant, beds: ids })
    }

    /// Parses `<Plant> <bed> <bed> ...`.
    ///
    /// # Errors
    /// [`Error::Usage`] for anything else.
    pub fn parse(text: &str) -> Result<Self> {
        let mut words = text.split_whitespace();
        let plant = words
            .next()
            .ok_or_else(|| Error::Usage("empty mission: expected `<Plant> <bed> ...`".into()))?;
        let beds = words
            .map(|w| {
                w.parse::<i64>()
                    .map_err(|_| Error::Usage(format!("bed `{w}` is not a number")))
            })
            .collect::<Result<Vec<_>>>()?;
        Self::new(plant, &beds)
    }
}

/// The roadmap of the greenhouse: every tray, post, pipe and shelf unit is an obstacle.
///
/// # Errors
/// Only if the clearances do not fit the arena.
pub fn roadmap(greenhouse: &Greenhouse) -> Result<Roadmap> {
    let to_box = |min: &nalgebra::Point3<f64>, max: &nalgebra::Point3<f64>| Box3 {
        min: [min.x, min.y, min.z],
        max: [max.x, max.y, max.z],
    };
    let mut boxes: Vec<Box3> = greenhouse
        .obstacles
        .iter()
        .map(|o| {
            let b = o.shape.aabb();
            to_box(&b.min, &b.max)
        })
        .collect();
    boxes.extend(
        greenhouse
            .shelf_units
            .iter()
            .map(|b| to_box(&b.min, &b.max)),
    );
    let a = &greenhouse.arena;
    Ok(Roadmap::new(
        to_box(&a.min, &a.max),
        &boxes,
        OBSTACLE_CLEARANCE_M,
        WALL_CLEARANCE_M,
    )?)
}

/// How far a viewpoint's body centre stays from the arena's walls, m: the UAV's half-width
/// (0.65 m) and 0.35 m for a gust to push it (a σ 10 N storm moves it up to 0.3 m while it
/// stops at a view). An outer aisle's view is moved in from the wall, closer to its bed, its
/// height refitted to the shorter standoff.
pub const VIEW_WALL_CLEARANCE_M: f64 = 1.0;

/// The two viewpoints (west and east aisle) of every bed of the mission.
///
/// # Errors
/// A viewpoint outside the arena (not for the standard view).
pub fn viewpoints(
    greenhouse: &Greenhouse,
    camera: &Camera,
    beds: &[BedId],
    view: &ViewParams,
) -> Result<Vec<Viewpoint>> {
    faces(beds)
        .map(|(bed, side)| {
            let pose = standard_pose(greenhouse, camera, bed, side, view)?;
            Ok(viewpoint_of(&pose, bed, side))
        })
        .collect()
}

/// The mission's bed faces in the order of [`viewpoints`]: bed by bed, west before east.
fn faces(beds: &[BedId]) -> impl Iterator<Item = (BedId, AisleSide)> + '_ {
    beds.iter()
        .flat_map(|&bed| [(bed, AisleSide::West), (bed, AisleSide::East)])
}

/// A bed face that no pose covers ([`fruitcount_sim::coverage`]): its standard view does not,
/// so no other is sought around it. A mission flies the standard view anyway (the fixed
/// viewpoint of the paper's strategy) and its report names the face and why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Uncovered {
    /// The face, as the viewpoints are labelled: `bed 19 west`.
    pub face: String,
    /// Why no pose covers it: `its level frame cuts off part of the fruit area`.
    pub why: String,
}

/// The text reports' lines for `uncovered`: one per reason, naming its faces.
///
/// ```
/// use fruitcount::plan::{Uncovered, uncovered_lines};
/// let u = |face: &str, why: &str| Uncovered { face: face.into(), why: why.into() };
/// let lines = uncovered_lines(&[u("bed 1 west", "a"), u("bed 2 west", "b"), u("bed 3 west", "a")]);
/// assert_eq!(lines, [
///     "bed 1 west, bed 3 west: no pose covers the face (a); flown from the standard view",
///     "bed 2 west: no pose covers the face (b); flown from the standard view",
/// ]);
/// assert!(uncovered_lines(&[]).is_empty());
/// ```
pub fn uncovered_lines(uncovered: &[Uncovered]) -> Vec<String> {
    let mut reasons: Vec<&str> = Vec::new();
    for u in uncovered {
        if !reasons.contains(&u.why.as_str()) {
            reasons.push(&u.why);
        }
    }
    reasons
        .iter()
        .map(|why| {
            let faces: Vec<&str> = uncovered
                .iter()
                .filter(|u| u.why == *why)
                .map(|u| u.face.as_str())
                .collect();
            format!(
                "{}: no pose covers the face ({why}); flown from the standard view",
                faces.join(", ")
            )
        })
        .collect()
}

/// The mission's bed faces (in the order of [`viewpoints`]) whose standard view does not cover
/// them ([`Camera::standard_coverage`]), so that no pose is chosen for them: each one's
/// standard view is flown. Empty for the competition's camera in the ICUAS greenhouse.
///
/// # Errors
/// As [`viewpoints`].
pub fn uncovered_faces(
    greenhouse: &Greenhouse,
    camera: &Camera,
    beds: &[BedId],
    view: &ViewParams,
) -> Result<Vec<Uncovered>> {
    let mut out = Vec::new();
    for (bed, side) in faces(beds) {
        let pose = standard_pose(greenhouse, camera, bed, side, view)?;
        if let Err(why) = camera.standard_coverage(greenhouse, bed, &pose) {
            out.push(Uncovered {
                face: format!("bed {bed} {}", side_name(side)),
                why: why.to_string(),
            });
        }
    }
    Ok(out)
}

/// The standard view of one bed face: `view` from `side`, an outer aisle's moved in from the
/// wall ([`VIEW_WALL_CLEARANCE_M`]) with its height refitted.
fn standard_pose(
    greenhouse: &Greenhouse,
    camera: &Camera,
    bed: BedId,
    side: AisleSide,
    view: &ViewParams,
) -> Result<UavPose> {
    let pose = camera.bed_view(greenhouse, bed, side, view)?;
    let x = pose.position.x;
    let (west, east) = view_x_range(greenhouse);
    let inside = x.clamp(west, east);
    if inside == x {
        return Ok(pose);
    }
    let closer = ViewParams {
        standoff_m: view.standoff_m - (x - inside).abs(),
        ..*view
    };
    // The height kept when a level frame still holds the bed from there, else the one with the
    // most room for a tilted pass.
    let kept = camera.fit_bottom(&closer, greenhouse);
    let fitted = if camera.view_room(greenhouse, bed, side, &kept).is_some() {
        kept
    } else {
        camera.fit_height(&closer, greenhouse).unwrap_or(kept)
    };
    Ok(camera.bed_view(greenhouse, bed, side, &fitted)?)
}

/// The x range a viewpoint's body keeps to: [`VIEW_WALL_CLEARANCE_M`] from the arena's walls.
fn view_x_range(greenhouse: &Greenhouse) -> (f64, f64) {
    let a = &greenhouse.arena;
    (
        a.min.x + VIEW_WALL_CLEARANCE_M,
        a.max.x - VIEW_WALL_CLEARANCE_M,
    )
}

fn viewpoint_of(pose: &UavPose, bed: BedId, side: AisleSide) -> Viewpoint {
    Viewpoint {
        position: [pose.position.x, pose.position.y, pose.position.z],
        yaw: pose.yaw,
        label: format!("bed {bed} {}", side_name(side)),
    }
}

/// Every viewpoint that covers each bed face of the mission as well as its standard view does
/// ([`Camera::view_candidates`]: the fruit in frame with as much room to tilt, over the rim,
/// unoccluded, no farther), and whose body the roadmap can reach: one list per face, in the
/// order of [`viewpoints`] (bed by bed, west before east), the standard view first. A face that
/// no pose covers ([`uncovered_faces`]) has its standard view alone.
///
/// # Errors
/// As [`viewpoints`].
pub fn view_choices(
    greenhouse: &Greenhouse,
    camera: &Camera,
    roadmap: &Roadmap,
    beds: &[BedId],
    view: &ViewParams,
) -> Result<Vec<Vec<Viewpoint>>> {
    let (west, east) = view_x_range(greenhouse);
    let faces: Vec<(BedId, AisleSide)> = faces(beds).collect();
    // The faces' candidates are independent: weighed in parallel, kept in the faces' order.
    faces
        .par_iter()
        .map(|&(bed, side)| {
            let standard = standard_pose(greenhouse, camera, bed, side, view)?;
            Ok(camera
                .view_candidates(greenhouse, bed, &standard)
                .iter()
                .enumerate()
                .filter(|(k, p)| {
                    let x = p.position.x;
                    *k == 0
                        || (roadmap.is_free([x, p.position.y, p.position.z])
                            && x >= west - 1e-9
                            && x <= east + 1e-9)
                })
                .map(|(_, p)| viewpoint_of(p, bed, side))
                .collect())
        })
        .collect::<Vec<Result<Vec<Viewpoint>>>>()
        .into_iter()
        .collect()
}

/// `west` or `east`.
pub(crate) fn side_name(side: AisleSide) -> &'static str {
    match side {
        AisleSide::West => "west",
        AisleSide::East => "east",
    }
}

/// Plans a mission with the competition's limits from the start after take-off.
///
/// # Errors
/// Unreachable viewpoints or an infeasible trajectory.
pub fn plan_mission(
    greenhouse: &Greenhouse,
    camera: &Camera,
    mission: &MissionSpec,
    view: &ViewParams,
    params: &PlanParams,
) -> Result<Plan> {
    let (roadmap, start, vps) = mission_inputs(greenhouse, camera, mission, view)?;
    if params.choose_views {
        // The standard views' tour (its local search is sequential) is solved on one core
        // while the faces' candidates are weighed on the other; both are needed only after.
        let limits = Limits::icuas24();
        let (tour, choices) = rayon::join(
            || planner::choose::standard_tour(&roadmap, start, &vps, &limits, params),
            || view_choices(greenhouse, camera, &roadmap, &mission.beds, view),
        );
        let choices = choices?;
        return Ok(planner::choose::plan_choosing_from(
            &roadmap, start, &choices, tour?, &limits, params,
        )?);
    }
    Ok(planner::plan(
        &roadmap,
        start,
        &vps,
        &Limits::icuas24(),
        params,
    )?)
}

/// The planner's inputs for a mission: the roadmap, the start after take-off (position, yaw)
/// and the viewpoints.
type MissionInputs = (Roadmap, ([f64; 3], f64), Vec<Viewpoint>);

fn mission_inputs(
    greenhouse: &Greenhouse,
    camera: &Camera,
    mission: &MissionSpec,
    view: &ViewParams,
) -> Result<MissionInputs> {
    let roadmap = roadmap(greenhouse)?;
    let vps = viewpoints(greenhouse, camera, &mission.beds, view)?;
    Ok((roadmap, takeoff_start(greenhouse), vps))
}

/// The start after take-off (position, yaw), where a mission's plan begins and ends.
fn takeoff_start(greenhouse: &Greenhouse) -> ([f64; 3], f64) {
    let s = greenhouse.start_position();
    ([s.x, s.y, TAKEOFF_HEIGHT_M], 0.0)
}

/// The tour's cost matrix of a mission (estimated flight times plus `distance_weight` seconds
/// per metre, as [`PlanParams::distance_weight`]; node 0 the start, then the viewpoints in bed
/// order, west before east), as the planner computes it.
///
/// # Errors
/// Unreachable viewpoints; a distance weight that is negative or not finite.
pub fn mission_costs(
    greenhouse: &Greenhouse,
    camera: &Camera,
    mission: &MissionSpec,
    view: &ViewParams,
    distance_weight: f64,
) -> Result<Vec<Vec<f64>>> {
    let (roadmap, start, vps) = mission_inputs(greenhouse, camera, mission, view)?;
    let m = planner::plan::cost_matrix(&roadmap, start, &vps, &Limits::icuas24(), distance_weight)?;
    Ok(cost_rows(&m))
}

/// A cost matrix as rows.
pub fn cost_rows(m: &planner::CostMatrix) -> Vec<Vec<f64>> {
    (0..m.len())
        .map(|i| (0..m.len()).map(|j| m.get(i, j)).collect())
        .collect()
}

/// The JSON report of `fruitcount plan --json`.
#[derive(Debug, Serialize)]
pub struct PlanReport {
    /// The mission's plant.
    pub plant: &'static str,
    /// The mission's beds.
    pub beds: Vec<u8>,
    /// Viewpoint labels in visiting order.
    pub order: Vec<String>,
    /// Planned 3-D path length, metres.
    pub length_m: f64,
    /// Planned duration, seconds.
    pub duration_s: f64,
    /// The viewpoints in visiting order, with the time they are passed.
    pub viewpoints: Vec<ViewpointReport>,
    /// The geometric path: x, y, z, yaw.
    pub waypoints: Vec<[f64; 4]>,
    /// The 100 Hz samples.
    pub trajectory: Vec<SampleReport>,
}

/// One viewpoint in the report.
#[derive(Debug, Serialize)]
pub struct ViewpointReport {
    /// "bed 2 west".
    pub label: String,
    /// Body position, metres.
    pub position: [f64; 3],
    /// Yaw, radians.
    pub yaw: f64,
    /// When the trajectory passes it, seconds.
    pub t: f64,
}

/// One trajectory sample in the report.
#[derive(Debug, Serialize)]
pub struct SampleReport {
    /// Time, seconds.
    pub t: f64,
    /// Position, metres.
    pub position: [f64; 3],
    /// Yaw, radians.
    pub yaw: f64,
    /// Velocity, m/s.
    pub velocity: [f64; 3],
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Acceleration, m/s².
    pub acceleration: [f64; 3],
    /// Yaw acceleration, rad/s².
    pub yaw_acceleration: f64,
}

impl PlanReport {
    /// The report of `plan` for `mission`.
    pub fn new(mission: &MissionSpec, plan: &Plan) -> Self {
        Self {
            plant: mission.plant.mission_name(),
            beds: mission.beds.iter().map(|b| b.get()).collect(),
            order: plan
                .order
                .iter()
                .map(|&i| plan.viewpoints[i].label.clone())
                .collect(),
            length_m: plan.length_m,
            duration_s: plan.duration_s,
            viewpoints: plan
                .order
                .iter()
                .zip(&plan.view_times)
                .map(|(&i, &t)| {
                    let v = &plan.viewpoints[i];
                    ViewpointReport {
                        label: v.label.clone(),
                        position: v.position,
                        yaw: v.yaw,
                        t,
                    }
                })
                .collect(),
            waypoints: plan.waypoints.clone(),
            trajectory: plan
                .samples
                .iter()
                .map(|s| SampleReport {
                    t: s.t,
                    position: s.position,
                    yaw: s.yaw,
                    velocity: s.velocity,
                    yaw_rate: s.yaw_rate,
                    acceleration: s.acceleration,
                    yaw_acceleration: s.yaw_acceleration,
                })
                .collect(),
        }
    }
}

/// The trajectory as CSV: a header and one line per sample.
pub fn trajectory_csv(plan: &Plan) -> String {
    let mut out = String::from("t,x,y,z,yaw,vx,vy,vz,yaw_rate,ax,ay,az,yaw_acc\n");
    for s in &plan.samples {
        out.push_str(&format!(
            "{:.2},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}\n",
            s.t,
            s.position[0],
            s.position[1],
            s.position[2],
            s.yaw,
            s.velocity[0],
            s.velocity[1],
            s.velocity[2],
            s.yaw_rate,
            s.acceleration[0],
            s.acceleration[1],
            s.acceleration[2],
            s.yaw_acceleration
        ));
    }
    out
}

/// The greenhouse from above (SVG): shelf units, the grown footprints kept clear, the route and
/// the viewpoints numbered in visiting order; for each, the bed face it covers (its fruit area,
/// green) and the lines of sight to the area's ends. `beds` are the mission's (viewpoint k sees
/// bed `beds[k / 2]`, from the west when k is even); `choices`, when given, are every face's
/// candidates ([`view_choices`]), drawn as grey dots.
pub fn plan_svg(
    greenhouse: &Greenhouse,
    roadmap: &Roadmap,
    plan: &Plan,
    beds: &[BedId],
    choices: Option<&[Vec<Viewpoint>]>,
) -> String {
    let scale = 30.0;
    let a = &greenhouse.arena;
    let (w, h) = ((a.max.x - a.min.x) * scale, (a.max.y - a.min.y) * scale);
    // y up: flip.
    let px = |x: f64| (x - a.min.x) * scale;
    let py = |y: f64| h - (y - a.min.y) * scale;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\">\n<rect width=\"100%\" height=\"100%\" fill=\"#f7f7f2\" stroke=\"#333\"/>\n",
        w, h
    );
    for r in roadmap.footprints() {
        s.push_str(&format!(
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#f3d9a0\" opacity=\"0.5\"/>\n",
            px(r.min[0]),
            py(r.max[1]),
            (r.max[0] - r.min[0]) * scale,
            (r.max[1] - r.min[1]) * scale
        ));
    }
    for b in &greenhouse.shelf_units {
        s.push_str(&format!(
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#c9a227\" stroke=\"#7a5c00\"/>\n",
            px(b.min.x),
            py(b.max.y),
            (b.max.x - b.min.x) * scale,
            (b.max.y - b.min.y) * scale
        ));
    }
    let pts: Vec<String> = plan
        .samples
        .iter()
        .step_by(5)
        .map(|p| format!("{:.1},{:.1}", px(p.position[0]), py(p.position[1])))
        .collect();
    s.push_str(&format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f5fbf\" stroke-width=\"2\"/>\n",
        pts.join(" ")
    ));
    for c in choices.unwrap_or(&[]).iter().flatten() {
        s.push_str(&format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"1.6\" fill=\"#999\"/>\n",
            px(c.position[0]),
            py(c.position[1])
        ));
    }
    for (k, v) in plan.viewpoints.iter().enumerate() {
        let Some(&bed) = beds.get(k / 2) else {
            continue;
        };
        let b = greenhouse.bed(bed);
        let area = fruitcount_sim::camera::FruitArea::of(b, if k % 2 == 0 { -1.0 } else { 1.0 });
        let (x, y) = (px(v.position[0]), py(v.position[1]));
        for end in area.y {
            s.push_str(&format!(
                "<line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#2a8a2a\" stroke-width=\"0.7\" opacity=\"0.6\"/>\n",
                px(area.x),
                py(end)
            ));
        }
        s.push_str(&format!(
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{0:.1}\" y2=\"{2:.1}\" stroke=\"#2a8a2a\" stroke-width=\"4\"/>\n",
            px(area.x),
            py(area.y[0]),
            py(area.y[1])
        ));
    }
    let st = greenhouse.start_position();
    s.push_str(&format!(
        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"6\" fill=\"#2a2\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" font-family=\"sans-serif\">start</text>\n",
        px(st.x),
        py(st.y),
        px(st.x) + 8.0,
        py(st.y) - 8.0
    ));
    for (k, &i) in plan.order.iter().enumerate() {
        let v = &plan.viewpoints[i];
        let (x, y) = (px(v.position[0]), py(v.position[1]));
        let (dx, dy) = (v.yaw.cos() * 14.0, -v.yaw.sin() * 14.0);
        s.push_str(&format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"5\" fill=\"#d22\"/><line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#d22\" stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" font-family=\"sans-serif\">{}</text>\n",
            x + dx,
            y + dy,
            x + 6.0,
            y + 14.0,
            k + 1
        ));
    }
    s.push_str(&format!(
        "<text x=\"8\" y=\"16\" font-size=\"13\" font-family=\"sans-serif\">{} viewpoints, {:.1} m, {:.1} s</text>\n</svg>\n",
        plan.order.len(),
        plan.length_m,
        plan.duration_s
    ));
    s
}

/// A time-optimal parametrisation sampled at a fixed rate (what `parametrize_path` returns to
/// Python and what `benches/compare_toppra.py` compares with toppra).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledProfile {
    /// Duration from rest to rest, seconds.
    pub duration_s: f64,
    /// Time of the parametrisation alone, seconds.
    pub compute_s: f64,
    /// The spline's chord-length knots.
    pub knots: Vec<f64>,
    /// Velocity of every coordinate at each sample.
    pub velocity: Vec<Vec<f64>>,
    /// Acceleration of every coordinate at each sample.
    pub acceleration: Vec<Vec<f64>>,
}

/// TOPP-RA on the natural cubic spline through `waypoints` under per-coordinate `limits`, from
/// rest to rest, sampled at `sample_hz`.
///
/// # Errors
/// [`Error::Usage`] for a non-positive rate; the planner's errors (too few or repeated
/// waypoints, limits of the wrong length or not positive, an infeasible path).
pub fn sample_parametrized(
    waypoints: &[Vec<f64>],
    limits: &Limits,
    sample_hz: f64,
) -> Result<SampledProfile> {
    if !(sample_hz.is_finite() && sample_hz > 0.0) {
        return Err(Error::Usage("the sample rate must be positive".into()));
    }
    let d = waypoints.first().map_or(0, Vec::len);
    let spline = planner::CubicSpline::new(waypoints)?;
    let started = std::time::Instant::now();
    let prof = planner::parametrize(&spline, limits, &planner::ToppraParams::default())?;
    let compute_s = started.elapsed().as_secs_f64();
    let steps = (prof.duration() * sample_hz).ceil() as usize;
    let (mut p, mut dp, mut ddp) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
    let (mut velocity, mut acceleration) =
        (Vec::with_capacity(steps + 1), Vec::with_capacity(steps + 1));
    for k in 0..=steps {
        let (s, sd, sdd) = prof.at((k as f64 / sample_hz).min(prof.duration()));
        planner::GeometricPath::eval(&spline, s, &mut p, &mut dp, &mut ddp);
        velocity.push((0..d).map(|j| dp[j] * sd).collect());
        acceleration.push((0..d).map(|j| dp[j] * sdd + ddp[j] * sd * sd).collect());
    }
    Ok(SampledProfile {
        duration_s: prof.duration(),
        compute_s,
        knots: spline.knots().to_vec(),
        velocity,
        acceleration,
    })
}
