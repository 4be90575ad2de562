//! A whole plan: the viewpoints' tour from the start and back, its collision-free geometric
//! path, and the time-optimal trajectory sampled at a fixed rate.
//!
//! 1. Paths between every pair of nodes (start and viewpoints) on the [`Roadmap`]; their cost is
//!    the estimated flight time from rest to rest (a view is passed at a crawl): the path's
//!    length at the speed and acceleration its most constrained piece allows under the per-axis
//!    limits, or the yaw turn to the next heading at the yaw limits, whichever is longer (two
//!    faces of one aisle are seen from nearly one place: between them the UAV only turns);
//!    plus `distance_weight` seconds per metre of the path, where the score pays for distance
//!    too.
//! 2. The tour ([`tsp::solve`]): exact up to 15 viewpoints, else iterated local search.
//! 3. The waypoints: the tour's polylines, long pieces subdivided (`densify_m`) so that the
//!    spline keeps to them; yaw at each viewpoint is the viewpoint's and is held for 0.6 m on
//!    either side (so that the camera does not turn while passing it); in between it turns the
//!    short way round, smoothly (smoothstep in the distance).
//! 4. A natural cubic spline through the waypoints in (x, y, z, yaw), checked against the
//!    roadmap every 5 cm of the parameter; where it strays, the subdivision is halved (up to
//!    five times).
//! 5. TOPP-RA under the limits, with ṡ capped at each viewpoint (`view_speed`), sampled at
//!    `sample_hz`; the time of passing each viewpoint is recorded.

use crate::error::{PlannerError, Result};
use crate::path::{CubicSpline, GeometricPath};
use crate::roadmap::Roadmap;
use crate::toppra::{self, Limits, ToppraParams, Window};
use crate::tsp::{self, CostMatrix, TspParams};
use rayon::prelude::*;

/// A place to take a picture from: the UAV body's position and yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct Viewpoint {
    /// Body position, metres.
    pub position: [f64; 3],
    /// Yaw, radians.
    pub yaw: f64,
    /// A name for reports ("bed 2 west").
    pub label: String,
}

/// The parameters of [`plan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanParams {
    /// The tour.
    pub tsp: TspParams,
    /// The time parametrisation.
    pub toppra: ToppraParams,
    /// Trajectory sampling rate, Hz.
    pub sample_hz: f64,
    /// Longest waypoint spacing along straight pieces, metres.
    pub densify_m: f64,
    /// Largest speed when passing a viewpoint, m/s (0 = stop there).
    pub view_speed: f64,
    /// Time to hover at each viewpoint, s (> 0 makes the trajectory stop there whatever
    /// `view_speed`; the viewpoint is passed, for the camera, in the middle of the hover).
    pub dwell_s: f64,
    /// Half-length of the steady pass around each viewpoint, along the path, m (0: the speed
    /// is capped at the viewpoint alone, and the UAV brakes and speeds up at full acceleration
    /// on either side of it, tilted by about 9°).
    pub steady_m: f64,
    /// The least time the steady pass lasts on either side of a viewpoint at its speed, s:
    /// the half-length is at least the speed at which a parametrisation with `steady_m`
    /// passes the view × this (0: `steady_m` alone). The body's attitude needs this long to
    /// settle from full acceleration to the steady pass's, so a fast pass needs a longer
    /// stretch than a crawl.
    pub steady_s: f64,
    /// The largest horizontal acceleration in a steady pass, m/s² (0.5: a tilt of 3°).
    pub steady_acceleration: f64,
    /// Whether a mission's planner may choose each bed face's viewpoint among those that cover
    /// it as well as the standard view ([`crate::choose::plan_choosing`]) rather than take the
    /// standard view (the planner's [`plan`] itself takes the viewpoints it is given).
    pub choose_views: bool,
    /// Seconds that a metre of path adds to a leg's cost in the tour, besides its estimated
    /// flight time (0: the time alone). The competition's score pays for both: near a typical
    /// mission a metre costs as many points as about 1.5 s.
    pub distance_weight: f64,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            tsp: TspParams::default(),
            toppra: ToppraParams::default(),
            sample_hz: 100.0,
            densify_m: 2.0,
            view_speed: 0.3,
            dwell_s: 0.0,
            steady_m: 0.0,
            steady_s: 0.0,
            steady_acceleration: 0.5,
            choose_views: false,
            distance_weight: 0.0,
        }
    }
}

/// One trajectory sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time from the start, seconds.
    pub t: f64,
    /// Position, metres.
    pub position: [f64; 3],
    /// Yaw, radians (unwrapped: continuous, not reduced to ±π).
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

/// The plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The viewpoints, as given.
    pub viewpoints: Vec<Viewpoint>,
    /// Viewpoint indices in visiting order.
    pub order: Vec<usize>,
    /// The tour's cost: its estimated flight time plus `distance_weight` × its roadmap length,
    /// seconds.
    pub tour_cost_s: f64,
    /// The cost matrix the tour was solved on: estimated flight times plus `distance_weight` ×
    /// the legs' roadmap lengths, seconds, node 0 the start, node i + 1 viewpoint i.
    pub costs: CostMatrix,
    /// The geometric path handed to the time parametrisation: (x, y, z, yaw).
    pub waypoints: Vec<[f64; 4]>,
    /// Length of the planned 3-D path, metres.
    pub length_m: f64,
    /// Duration of the trajectory, seconds.
    pub duration_s: f64,
    /// The trajectory, sampled at `sample_hz` (the last sample is at `duration_s`).
    pub samples: Vec<Sample>,
    /// When each viewpoint of `order` is passed, seconds.
    pub view_times: Vec<f64>,
    /// How many viewpoints each of `viewpoints` was chosen from (1 each where they were given,
    /// [`crate::choose::plan_choosing`]'s alternatives per target).
    pub choices: Vec<usize>,
}

/// The profile's time of trajectory time `t` when the UAV hovers `dwell` seconds at each of
/// the (sorted) profile times `views`, and whether it is hovering then.
fn warp(t: f64, views: &[f64], dwell: f64) -> (f64, bool) {
    if dwell <= 0.0 {
        return (t, false);
    }
    let mut shift = 0.0;
    for &v in views {
        if t < v + shift {
            break;
        }
        if t <= v + shift + dwell {
            return (v, true);
        }
        shift += dwell;
    }
    (t - shift, false)
}

/// The least time to move `len` along a line from rest to rest, at most `v` and `a` (bang-bang,
/// with a cruise when the speed limit is reached).
fn rest_to_rest(len: f64, v: f64, a: f64) -> f64 {
    if len <= 0.0 {
        0.0
    } else if len * a <= v * v {
        2.0 * (len / a).sqrt()
    } else {
        len / v + v / a
    }
}

/// A leg's time estimate along `path`: the whole length from rest to rest at the speed and
/// acceleration its most constrained piece allows, or the yaw turn through `turn` from rest to
/// rest at the yaw limits, whichever is longer; and the path's length.
pub(crate) fn leg_time(path: &[[f64; 3]], turn: f64, lim: &Limits) -> (f64, f64) {
    leg_time_of(path.len(), |i| path[i], turn, lim)
}

/// [`leg_time`] of the path whose `n` points `point(i)` gives.
pub(crate) fn leg_time_of(
    n: usize,
    point: impl Fn(usize) -> [f64; 3],
    turn: f64,
    lim: &Limits,
) -> (f64, f64) {
    let mut len = 0.0;
    let (mut v, mut a) = (f64::INFINITY, f64::INFINITY);
    for i in 1..n {
        let (p, q) = (point(i - 1), point(i));
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if l < 1e-12 {
            continue;
        }
        len += l;
        for (k, dk) in d.iter().enumerate() {
            let c = (dk.abs() / l).max(1e-9);
            v = v.min(lim.velocity[k] / c);
            a = a.min(lim.acceleration[k] / c);
        }
    }
    let translation = if len > 0.0 {
        rest_to_rest(len, v, a)
    } else {
        0.0
    };
    let yaw = match (lim.velocity.get(3), lim.acceleration.get(3)) {
        (Some(&w), Some(&al)) => rest_to_rest(turn.abs(), w, al),
        _ => 0.0,
    };
    (translation.max(yaw), len)
}

pub(crate) fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

/// Plans the tour of `viewpoints` from `start` (position, yaw) and back.
///
/// # Errors
/// Limits that are not four positive values (x, y, z, yaw); an unreachable start or viewpoint;
/// no admissible time parametrisation.
pub fn plan(
    roadmap: &Roadmap,
    start: ([f64; 3], f64),
    viewpoints: &[Viewpoint],
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    check_inputs(limits, params)?;
    let legs = legs(roadmap, start, viewpoints, limits, params.distance_weight)?;
    let tour = solved_tour(&legs.costs, &params.tsp)?;
    plan_of_tour(&legs, tour, viewpoints, roadmap, limits, params)
}

/// The tour of `costs` ([`tsp::solve`]), checked to be a tour from node 0 through every node.
pub(crate) fn solved_tour(costs: &CostMatrix, p: &TspParams) -> Result<tsp::Tour> {
    let n = costs.len();
    let tour = tsp::solve(costs, p)?;
    let mut seen = vec![false; n];
    if tour.order.len() != n
        || tour.order[0] != 0
        || !tour
            .order
            .iter()
            .all(|&v| v < n && !std::mem::replace(&mut seen[v], true))
    {
        return Err(PlannerError::BadCosts(format!(
            "the tour solver returned {:?}, not a tour of {n} nodes",
            tour.order
        )));
    }
    Ok(tour)
}

/// Steps 3–5 for a closed `tour` of `legs`' nodes (node 0 the start).
pub(crate) fn plan_of_tour(
    legs: &Legs,
    tour: tsp::Tour,
    viewpoints: &[Viewpoint],
    roadmap: &Roadmap,
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    let order: Vec<usize> = tour.order[1..].iter().map(|&i| i - 1).collect();
    let sequence: Vec<usize> = tour.order.iter().copied().chain([0]).collect();
    trajectory_of(
        legs, &sequence, viewpoints, order, tour.cost, roadmap, limits, params,
    )
}

/// Plans a route from `from` (position, yaw) through `viewpoints`, in the order of least
/// estimated flight time, to `to`: the remaining tour of a flight that must re-visit views
/// (a recapture) or go home. Both ends are at rest; the route's [`Plan::costs`] have node 0
/// at `from`, the viewpoints, then `to`, and [`Plan::tour_cost_s`] is the route's estimate.
///
/// # Errors
/// As [`plan`].
pub fn plan_route(
    roadmap: &Roadmap,
    from: ([f64; 3], f64),
    viewpoints: &[Viewpoint],
    to: ([f64; 3], f64),
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    check_inputs(limits, params)?;
    let m = viewpoints.len();
    let mut with_end = viewpoints.to_vec();
    with_end.push(Viewpoint {
        position: to.0,
        yaw: to.1,
        label: "end".into(),
    });
    let legs = legs(roadmap, from, &with_end, limits, params.distance_weight)?;
    let costs = &legs.costs;
    // The open path as a closed tour: the way back from `to` to `from` is free and forced
    // (every other way back, and every way on from `to`, costs more than any whole route).
    let end = m + 1;
    let big = 1.0
        + 2.0
            * (0..=end)
                .flat_map(|i| (0..=end).map(move |j| (i, j)))
                .map(|(i, j)| costs.get(i, j))
                .sum::<f64>();
    let forced = CostMatrix::from_fn(end + 1, |i, j| match (i, j) {
        (i, 0) if i == end => 0.0,
        (_, 0) => big,
        (i, _) if i == end => big,
        _ => costs.get(i, j),
    })?;
    let tour = tsp::solve(&forced, &params.tsp)?;
    if tour.order.len() != end + 1 || tour.order.last() != Some(&end) {
        return Err(PlannerError::BadCosts(format!(
            "the route solver returned {:?}, not a route of {} nodes ending at {end}",
            tour.order,
            end + 1
        )));
    }
    let sequence = tour.order.clone();
    let order: Vec<usize> = tour.order[1..end].iter().map(|&i| i - 1).collect();
    let cost = sequence.windows(2).map(|w| costs.get(w[0], w[1])).sum();
    trajectory_of(
        &legs, &sequence, viewpoints, order, cost, roadmap, limits, params,
    )
}

/// The organisers' tracker: the time-optimal trajectory from `from` through `points` (each a
/// position and a yaw), straight between them, at rest at both ends, without a roadmap (a
/// tracker flies what it is given). Yaw turns the short way round between points, smoothly;
/// points that repeat the one before are dropped.
///
/// ```
/// use fruitcount_planner::{Limits, PlanParams, plan::through};
/// let p = through(([1.5, 1.5, 2.0], 0.0), &[([4.5, 1.5, 2.0], 0.0)], &Limits::icuas24(),
///     &PlanParams::default())?;
/// let last = p.samples.last().unwrap();
/// assert!((last.position[0] - 4.5).abs() < 1e-9 && last.velocity[0].abs() < 1e-6);
/// assert!((p.length_m - 3.0).abs() < 1e-3);
/// // 3 m at 1.5 m/s² with no speed limit reached: 2·sqrt(3 / 1.5) = 2.83 s.
/// assert!((p.duration_s - 2.0 * 2.0f64.sqrt()).abs() < 0.05);
/// # Ok::<(), fruitcount_planner::PlannerError>(())
/// ```
///
/// # Errors
/// [`PlannerError::BadPath`] when no point moves the UAV (or a value is not finite); as
/// [`plan`] for the limits and the parametrisation.
pub fn through(
    from: ([f64; 3], f64),
    points: &[([f64; 3], f64)],
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    check_inputs(limits, params)?;
    let finite = |p: &([f64; 3], f64)| p.0.iter().all(|v| v.is_finite()) && p.1.is_finite();
    if !finite(&from) || !points.iter().all(finite) {
        return Err(PlannerError::BadPath(
            "positions and yaws must be finite".into(),
        ));
    }
    let mut waypoints: Vec<[f64; 4]> = vec![[from.0[0], from.0[1], from.0[2], from.1]];
    let mut yaw = from.1;
    for &(p, target_yaw) in points {
        let a = waypoints[waypoints.len() - 1];
        let target = yaw + wrap(target_yaw - yaw);
        let len = dist3([a[0], a[1], a[2]], p);
        let turn = target - yaw;
        if len < 1e-6 && turn.abs() < 1e-6 {
            continue;
        }
        // Enough points for the spline to keep to the line and to follow the smoothstep.
        let pieces = ((len / params.densify_m).ceil() as usize)
            .max((turn.abs() / 0.25).ceil() as usize)
            .max(1);
        for k in 1..=pieces {
            let f = k as f64 / pieces as f64;
            let g = f * f * (3.0 - 2.0 * f);
            waypoints.push([
                a[0] + (p[0] - a[0]) * f,
                a[1] + (p[1] - a[1]) * f,
                a[2] + (p[2] - a[2]) * f,
                yaw + turn * g,
            ]);
        }
        yaw = target;
    }
    if waypoints.len() < 2 {
        return Err(PlannerError::BadPath(
            "every point is where the trajectory starts".into(),
        ));
    }
    let rows: Vec<Vec<f64>> = waypoints.iter().map(|w| w.to_vec()).collect();
    let spline = CubicSpline::new(&rows)?;
    let timed = timed(&spline, &[], limits, params)?;
    Ok(Plan {
        viewpoints: Vec::new(),
        order: Vec::new(),
        tour_cost_s: 0.0,
        costs: CostMatrix::from_fn(1, |_, _| 0.0)?,
        waypoints,
        length_m: timed.length_m,
        duration_s: timed.duration_s,
        samples: timed.samples,
        view_times: timed.view_times,
        choices: Vec::new(),
    })
}

pub(crate) fn check_inputs(limits: &Limits, params: &PlanParams) -> Result<()> {
    if limits.velocity.len() != 4 || limits.acceleration.len() != 4 {
        return Err(PlannerError::BadLimits(
            "the plan needs limits for x, y, z and yaw".into(),
        ));
    }
    if limits
        .velocity
        .iter()
        .chain(&limits.acceleration)
        .any(|v| !(v.is_finite() && *v > 0.0))
    {
        return Err(PlannerError::BadLimits(
            "limits must be positive and finite".into(),
        ));
    }
    if !(params.sample_hz.is_finite() && params.sample_hz > 0.0 && params.densify_m > 0.0) {
        return Err(PlannerError::BadLimits(
            "sample rate and waypoint spacing must be positive".into(),
        ));
    }
    let non_negative = |x: f64| x.is_finite() && x >= 0.0;
    if !(non_negative(params.steady_m) && non_negative(params.steady_s))
        || ((params.steady_m > 0.0 || params.steady_s > 0.0)
            && !(params.steady_acceleration.is_finite() && params.steady_acceleration > 0.0))
    {
        return Err(PlannerError::BadLimits(format!(
            "a steady pass needs a length ≥ 0, a time ≥ 0 and an acceleration > 0, not {} m, {} s \
             and {} m/s²",
            params.steady_m, params.steady_s, params.steady_acceleration
        )));
    }
    check_distance_weight(params.distance_weight)
}

fn check_distance_weight(w: f64) -> Result<()> {
    if w.is_finite() && w >= 0.0 {
        Ok(())
    } else {
        Err(PlannerError::BadLimits(format!(
            "the distance weight must be a finite number of seconds per metre ≥ 0, not {w}"
        )))
    }
}

/// The nodes (start, viewpoints, maybe an end), the roadmap paths between every pair and
/// their costs.
pub(crate) struct Legs {
    nodes: Vec<([f64; 3], f64)>,
    paths: Vec<Option<Vec<[f64; 3]>>>,
    pub(crate) costs: CostMatrix,
}

/// Steps 3–5 for the node `sequence` (from node 0 to its last node, which is a viewpoint
/// when it is in `1..=viewpoints.len()`).
fn trajectory_of(
    legs: &Legs,
    sequence: &[usize],
    viewpoints: &[Viewpoint],
    order: Vec<usize>,
    cost_s: f64,
    roadmap: &Roadmap,
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    let (nodes, paths) = (&legs.nodes, &legs.paths);
    let n_views = viewpoints.len();

    let mut densify = params.densify_m;
    for _attempt in 0..6 {
        let (waypoints, view_index) = waypoints_of(nodes, sequence, paths, n_views, densify);
        let rows: Vec<Vec<f64>> = waypoints.iter().map(|w| w.to_vec()).collect();
        let spline = CubicSpline::new(&rows)?;
        if !spline_is_free(&spline, roadmap) {
            densify /= 2.0;
            continue;
        }
        let knots = spline.knots();
        let cap = if params.dwell_s > 0.0 {
            0.0
        } else {
            params.view_speed
        };
        // A steady pass: the view's speed cap and the horizontal acceleration cap over the
        // stretch around it (the body tilts with the horizontal acceleration).
        let half = if cap > 0.0 {
            params.steady_m.max(0.0)
        } else {
            0.0
        };
        let a = params.steady_acceleration;
        let windows = |halves: &[f64]| -> Vec<Window> {
            view_index
                .iter()
                .zip(halves)
                .map(|(&k, &half)| Window {
                    from: knots[k] - half,
                    to: knots[k] + half,
                    max_sd: cap,
                    acceleration: if half > 0.0 {
                        vec![a, a, f64::INFINITY, f64::INFINITY]
                    } else {
                        Vec::new()
                    },
                })
                .collect()
        };
        let mut caps = windows(&vec![half; view_index.len()]);
        // A steady pass as long in time as `steady_s` at each view's own speed: the speeds
        // of a first parametrisation with the `steady_m` stretches (on a grid 4 times
        // coarser: a stretch's length needs no more), then the stretches lengthened to them
        // (which can only slow the passes).
        if cap > 0.0 && params.steady_s > 0.0 {
            let coarse = ToppraParams {
                max_step: 4.0 * params.toppra.max_step,
                ..params.toppra
            };
            let first = toppra::parametrize_with_windows(&spline, limits, &coarse, &caps)?;
            let halves: Vec<f64> = view_index
                .iter()
                .map(|&k| {
                    let sk = knots[k];
                    let i = first
                        .s
                        .partition_point(|&s| s < sk - 1e-9)
                        .min(first.s.len() - 1);
                    let (mut p, mut dp, mut ddp) = ([0.0; 4], [0.0; 4], [0.0; 4]);
                    spline.eval(sk, &mut p, &mut dp, &mut ddp);
                    let speed = first.sd[i] * dp[..3].iter().map(|d| d * d).sum::<f64>().sqrt();
                    half.max(speed * params.steady_s)
                })
                .collect();
            caps = windows(&halves);
        }
        let timed = timed(&spline, &caps, limits, params)?;
        return Ok(Plan {
            viewpoints: viewpoints.to_vec(),
            order,
            tour_cost_s: cost_s,
            costs: legs.costs.clone(),
            waypoints,
            length_m: timed.length_m,
            duration_s: timed.duration_s,
            samples: timed.samples,
            view_times: timed.view_times,
            choices: vec![1; viewpoints.len()],
        });
    }
    Err(PlannerError::Unreachable(
        "the smoothed path keeps straying into an obstacle's clearance".into(),
    ))
}

/// A spline's time-optimal trajectory, sampled.
struct Timed {
    samples: Vec<Sample>,
    view_times: Vec<f64>,
    duration_s: f64,
    length_m: f64,
}

/// Step 5 on `spline`: TOPP-RA with ṡ capped at the `caps` (parameter, cap; the viewpoints'),
/// a hover of `dwell_s` at each, sampled at `sample_hz`; and the 3-D length.
fn timed(
    spline: &CubicSpline,
    caps: &[Window],
    limits: &Limits,
    params: &PlanParams,
) -> Result<Timed> {
    // The length depends on the spline alone: it is resampled while TOPP-RA runs (whose rows
    // and forward pass leave the other core idle).
    let (profile, length) = rayon::join(
        || toppra::parametrize_with_windows(spline, limits, &params.toppra, caps),
        || spline_length(spline),
    );
    let profile = profile?;
    let flight_s = profile.duration();
    let view_s: Vec<f64> = caps
        .iter()
        .map(|w| {
            let sk = 0.5 * (w.from + w.to);
            let i = profile
                .s
                .partition_point(|&s| s < sk - 1e-9)
                .min(profile.s.len() - 1);
            profile.t[i]
        })
        .collect();
    let dwell = params.dwell_s.max(0.0);
    let duration = flight_s + dwell * view_s.len() as f64;
    let steps = (duration * params.sample_hz).floor() as usize;
    let mut times: Vec<f64> = (0..=steps).map(|k| k as f64 / params.sample_hz).collect();
    if times.last().is_some_and(|&t| t < duration - 1e-9) {
        times.push(duration);
    }
    let (mut p, mut dp, mut ddp) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    let (mut in_profile, mut in_spline) = (0, 0);
    let samples: Vec<Sample> = times
        .iter()
        .map(|&t| {
            // With dwells, the trajectory's time t maps to the profile's time `tp`; during
            // the k-th hover the UAV holds the k-th viewpoint at rest.
            let (tp, hover) = warp(t, &view_s, dwell);
            let (s, sd, sdd) = profile.at_sweep(&mut in_profile, tp);
            let (sd, sdd) = if hover { (0.0, 0.0) } else { (sd, sdd) };
            spline.eval_sweep(&mut in_spline, s, &mut p, &mut dp, &mut ddp);
            let v = |k: usize| dp[k] * sd;
            let a = |k: usize| dp[k] * sdd + ddp[k] * sd * sd;
            Sample {
                t,
                position: [p[0], p[1], p[2]],
                yaw: p[3],
                velocity: [v(0), v(1), v(2)],
                yaw_rate: v(3),
                acceleration: [a(0), a(1), a(2)],
                yaw_acceleration: a(3),
            }
        })
        .collect();
    let view_times = view_s
        .iter()
        .enumerate()
        .map(|(k, &v)| v + dwell * (k as f64 + 0.5))
        .collect();
    Ok(Timed {
        samples,
        view_times,
        duration_s: duration,
        length_m: length,
    })
}

/// The spline's 3-D length, from a resampling every centimetre (at least 4 000 pieces).
fn spline_length(spline: &CubicSpline) -> f64 {
    let fine = 4000usize.max((spline.length() / 0.01) as usize);
    let (mut p, mut dp, mut ddp) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    let mut length = 0.0;
    let mut last = [0.0; 3];
    let mut cursor = 0;
    for k in 0..=fine {
        spline.eval_sweep(
            &mut cursor,
            spline.length() * k as f64 / fine as f64,
            &mut p,
            &mut dp,
            &mut ddp,
        );
        if k > 0 {
            length +=
                ((p[0] - last[0]).powi(2) + (p[1] - last[1]).powi(2) + (p[2] - last[2]).powi(2))
                    .sqrt();
        }
        last = [p[0], p[1], p[2]];
    }
    length
}

pub(crate) fn legs(
    roadmap: &Roadmap,
    start: ([f64; 3], f64),
    viewpoints: &[Viewpoint],
    limits: &Limits,
    distance_weight: f64,
) -> Result<Legs> {
    let mut nodes: Vec<([f64; 3], f64)> = vec![start];
    nodes.extend(viewpoints.iter().map(|v| (v.position, v.yaw)));
    let n = nodes.len();
    // Paths between every pair, a row of the upper triangle per task (in parallel); the first
    // failure in row order is the error.
    let rows: Vec<Vec<Result<Vec<[f64; 3]>>>> = (0..n)
        .into_par_iter()
        .map(|i| {
            (i + 1..n)
                .map(|j| roadmap.path(nodes[i].0, nodes[j].0))
                .collect()
        })
        .collect();
    let mut paths: Vec<Option<Vec<[f64; 3]>>> = vec![None; n * n];
    for (i, row) in rows.into_iter().enumerate() {
        for (j, p) in (i + 1..n).zip(row) {
            let p = p.map_err(|e| match e {
                PlannerError::Unreachable(m) => PlannerError::Unreachable(format!(
                    "{} → {}: {m}",
                    label(viewpoints, i),
                    label(viewpoints, j)
                )),
                other => other,
            })?;
            let mut rev = p.clone();
            rev.reverse();
            paths[i * n + j] = Some(p);
            paths[j * n + i] = Some(rev);
        }
    }
    let costs = CostMatrix::from_fn(n, |i, j| {
        let p = paths[i * n + j].as_deref().unwrap_or(&[]);
        let (time, length) = leg_time(p, wrap(nodes[j].1 - nodes[i].1), limits);
        time + distance_weight * length
    })?;
    Ok(Legs {
        nodes,
        paths,
        costs,
    })
}

/// The tour's cost matrix: estimated flight times between the start (node 0) and the
/// viewpoints (nodes 1..), along roadmap paths, plus `distance_weight` seconds per metre of
/// each path (as [`plan`] solves it with [`PlanParams::distance_weight`]).
///
/// # Errors
/// Unreachable points, limits with fewer than three axes, or a distance weight that is
/// negative or not finite.
pub fn cost_matrix(
    roadmap: &Roadmap,
    start: ([f64; 3], f64),
    viewpoints: &[Viewpoint],
    limits: &Limits,
    distance_weight: f64,
) -> Result<CostMatrix> {
    if limits.velocity.len() < 3 || limits.acceleration.len() < 3 {
        return Err(PlannerError::BadLimits(
            "the costs need limits for x, y and z".into(),
        ));
    }
    check_distance_weight(distance_weight)?;
    Ok(legs(roadmap, start, viewpoints, limits, distance_weight)?.costs)
}

fn label(viewpoints: &[Viewpoint], node: usize) -> String {
    if node == 0 {
        "start".into()
    } else {
        viewpoints[node - 1].label.clone()
    }
}

/// Distance from each end of a leg over which the yaw is held, metres: the camera is steady
/// when passing a viewpoint, and turns between viewpoints.
const YAW_HOLD_M: f64 = 0.6;

/// How many waypoints a turn on the spot between two viewpoints at one place takes.
const YAW_SPOT_STEPS: usize = 4;

/// The waypoints of the tour and, for each viewpoint in visiting order, its waypoint index.
fn waypoints_of(
    nodes: &[([f64; 3], f64)],
    sequence: &[usize],
    paths: &[Option<Vec<[f64; 3]>>],
    n_views: usize,
    densify: f64,
) -> (Vec<[f64; 4]>, Vec<usize>) {
    let n = nodes.len();
    let mut out: Vec<[f64; 4]> = Vec::new();
    let mut views = Vec::new();
    let mut yaw = nodes[0].1;
    out.push([nodes[0].0[0], nodes[0].0[1], nodes[0].0[2], yaw]);
    for w in sequence.windows(2) {
        let (i, j) = (w[0], w[1]);
        let path = paths[i * n + j].as_deref().unwrap_or(&[]);
        let total: f64 = path.windows(2).map(|p| dist3(p[0], p[1])).sum();
        // Turn the short way round from this yaw to the next node's, away from both ends.
        let target = yaw + wrap(nodes[j].1 - yaw);
        let hold = if total > 4.0 * YAW_HOLD_M {
            YAW_HOLD_M
        } else {
            0.0
        };
        let yaw_at = |d: f64| {
            let f = if total - 2.0 * hold > 1e-9 {
                ((d - hold) / (total - 2.0 * hold)).clamp(0.0, 1.0)
            } else {
                d / total.max(1e-9)
            };
            // Smoothstep: no yaw rate at either end of the turn.
            let f = f * f * (3.0 - 2.0 * f);
            yaw + (target - yaw) * f
        };
        // Two viewpoints at one place (the two faces of an aisle from its middle): the UAV
        // turns on the spot, through waypoints that differ in yaw alone.
        if total < 1e-9 && (target - yaw).abs() > 1e-9 {
            let p = nodes[j].0;
            for k in 1..=YAW_SPOT_STEPS {
                let f = k as f64 / YAW_SPOT_STEPS as f64;
                let f = f * f * (3.0 - 2.0 * f);
                out.push([p[0], p[1], p[2], yaw + (target - yaw) * f]);
            }
        }
        let mut run = 0.0;
        for seg in path.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let len = dist3(a, b);
            // A viewpoint on a roadmap node repeats it: nothing to walk (0 / 0 otherwise).
            if len < 1e-9 {
                continue;
            }
            // A leg that turns gets enough points for the spline to follow the smoothstep.
            let turning = (target - yaw).abs() > 0.05;
            let min_pieces = if turning {
                ((8.0 * len / total.max(1e-9)).ceil() as usize).max(1)
            } else {
                1
            };
            let pieces = ((len / densify).ceil() as usize).max(min_pieces);
            // Distances along the segment: the subdivision, and the hold points if they fall here.
            let mut ds: Vec<f64> = (1..=pieces)
                .map(|k| len * k as f64 / pieces as f64)
                .collect();
            if hold > 0.0 {
                for h in [hold, total - hold] {
                    if h > run + 1e-6 && h < run + len - 1e-6 {
                        ds.push(h - run);
                    }
                }
            }
            ds.sort_by(f64::total_cmp);
            // Points closer than 5 cm merge; the segment's end (a node or a corner) always stays.
            let mut kept: Vec<f64> = Vec::with_capacity(ds.len());
            for d in ds {
                match kept.last_mut() {
                    Some(prev) if d - *prev < 0.05 => *prev = d.max(*prev),
                    _ => kept.push(d),
                }
            }
            if kept.len() >= 2 && kept[kept.len() - 1] - kept[kept.len() - 2] < 0.05 {
                kept.remove(kept.len() - 2);
            }
            let ds = kept;
            for d in ds {
                let f = d / len;
                let p = [
                    a[0] + (b[0] - a[0]) * f,
                    a[1] + (b[1] - a[1]) * f,
                    a[2] + (b[2] - a[2]) * f,
                ];
                out.push([p[0], p[1], p[2], yaw_at(run + d)]);
            }
            run += len;
        }
        if let Some(last) = out.last_mut() {
            last[3] = target;
        }
        yaw = target;
        if (1..=n_views).contains(&j) {
            views.push(out.len() - 1);
        }
    }
    (out, views)
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn spline_is_free(spline: &CubicSpline, roadmap: &Roadmap) -> bool {
    let steps = (spline.length() / 0.05).ceil() as usize;
    let (mut p, mut dp, mut ddp) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    let mut cursor = 0;
    (0..=steps).all(|k| {
        spline.eval_sweep(
            &mut cursor,
            spline.length() * k as f64 / steps.max(1) as f64,
            &mut p,
            &mut dp,
            &mut ddp,
        );
        roadmap.is_free([p[0], p[1], p[2]])
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Two viewpoints at one place, facing opposite ways (the two faces of an aisle from its
    /// middle): each is passed at its own yaw, the UAV turning on the spot between them. (The
    /// turn used to be squeezed into the leg before: both views were passed at the time of one.)
    #[test]
    fn two_viewpoints_at_one_place_are_each_passed_at_their_yaw() {
        let arena = crate::roadmap::Box3 {
            min: [0.0, 0.0, 0.0],
            max: [20.0, 20.0, 9.0],
        };
        let roadmap = Roadmap::new(arena, &[], 0.5, 0.5).unwrap();
        let at = |yaw: f64, label: &str| Viewpoint {
            position: [7.0, 6.0, 2.0],
            yaw,
            label: label.into(),
        };
        let vps = [at(0.0, "east face"), at(std::f64::consts::PI, "west face")];
        let p = plan(
            &roadmap,
            ([2.0, 2.0, 2.0], 0.0),
            &vps,
            &Limits::icuas24(),
            &PlanParams::default(),
        )
        .unwrap();
        let (t0, t1) = (p.view_times[0], p.view_times[1]);
        // A turn of 180° at 1.5 rad/s² takes 2.9 s from rest (a little less here: the views
        // are passed, not stopped at).
        assert!(t1 - t0 > 2.5, "{t0} {t1}");
        for (&i, &t) in p.order.iter().zip(&p.view_times) {
            let s = p
                .samples
                .iter()
                .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
                .unwrap();
            let d = (s.yaw - vps[i].yaw).rem_euclid(std::f64::consts::TAU);
            assert!(
                d.min(std::f64::consts::TAU - d) < 0.02,
                "{}: {}",
                vps[i].label,
                s.yaw
            );
            assert!(s.yaw_rate.abs() < 0.35, "{}: {}", vps[i].label, s.yaw_rate);
            assert!(dist3(s.position, vps[i].position) < 0.02);
        }
    }

    /// The leg estimate of a straight flight is the time-optimal straight flight's from rest to
    /// rest (TOPP-RA's, through [`through`]), in every direction, short and long; a turn in
    /// place is never estimated longer than the trajectory that makes it.
    #[test]
    fn leg_time_is_the_time_optimal_straight_flight() {
        let lim = Limits::icuas24();
        let params = PlanParams::default();
        let from = [2.0, 2.0, 2.0];
        for d in [
            [3.0, 0.0, 0.0],
            [0.0, 7.5, 0.0],
            [0.0, 0.0, 2.8],
            [4.0, 3.0, 0.0],
            [1.0, -2.0, 1.5],
            [0.0, 18.0, 0.0],
            [0.3, 0.0, 0.0],
        ] {
            let to = [from[0] + d[0], from[1] + d[1], from[2] + d[2]];
            let est = leg_time(&[from, to], 0.0, &lim).0;
            let flown = through((from, 0.0), &[(to, 0.0)], &lim, &params)
                .unwrap()
                .duration_s;
            assert!(
                (est - flown).abs() <= 0.02 * flown + 0.02,
                "{d:?}: estimated {est:.3} s, time-optimal {flown:.3} s"
            );
        }
        for turn in [0.5, 1.5, std::f64::consts::PI] {
            let est = leg_time(&[from, from], turn, &lim).0;
            let flown = through((from, 0.0), &[(from, turn)], &lim, &params)
                .unwrap()
                .duration_s;
            assert!(est > 0.0 && est <= flown + 1e-6, "{turn}: {est} > {flown}");
        }
        // A longer turn than flight is the turn's time; a path of one point costs nothing.
        let short = [from[0] + 0.4, from[1], from[2]];
        assert_eq!(
            leg_time(&[from, short], std::f64::consts::PI, &lim).0,
            rest_to_rest(std::f64::consts::PI, 2.5, 1.5)
        );
        assert_eq!(leg_time(&[from], 0.0, &lim), (0.0, 0.0));
    }

    #[test]
    fn rest_to_rest_against_its_two_regimes() {
        // 3 m at 1.5 m/s²: 2·sqrt(2) s without reaching 5 m/s; 30 m: 30/5 + 5/1.5.
        assert!((rest_to_rest(3.0, 5.0, 1.5) - 2.0 * 2.0f64.sqrt()).abs() < 1e-12);
        assert!((rest_to_rest(30.0, 5.0, 1.5) - (6.0 + 5.0 / 1.5)).abs() < 1e-12);
        // Continuous where the speed limit is first reached (v² / a).
        let edge = 25.0 / 1.5;
        assert!((rest_to_rest(edge, 5.0, 1.5) - rest_to_rest(edge + 1e-9, 5.0, 1.5)).abs() < 1e-6);
        assert_eq!(rest_to_rest(0.0, 5.0, 1.5), 0.0);
    }
}
