//! Lower bounds on a tour's length and time: no flight from the start that visits every region
//! and comes back is shorter or faster.
//!
//! # How it works
//!
//! 1. **Regions** are boxes of positions; a flight *visits* one when it passes through it. The
//!    regions are visited in some order (that of their first visits), so the flight is cut
//!    into legs, one between each two consecutive first visits, and back to the start.
//! 2. **Walls** are planes x = const that a flight can cross only through one of their
//!    [`Portal`]s (around a shelf column's end, or over a pipe through a gap). A leg from a box
//!    west of a wall to one east of it crosses it, through some portal.
//! 3. **A leg's length** through boxes B₀ (where it starts), the portals it crosses, …, Bₖ
//!    (where it ends) is at least √(Σ dxy² + Σ dz²) over consecutive boxes, dxy and dz their
//!    horizontal and vertical distances (the horizontal and vertical parts of any path add up,
//!    and √(a² + b²) of the totals is at most the path's length). The leg's bound is the least
//!    over the portals it may take.
//! 4. **A leg's time**, per axis, with the speed and acceleration limits: where the sequence of
//!    boxes forces the coordinate to turn back (a portal south of both ends of the leg: the
//!    y coordinate has a minimum there, where its speed is 0), the leg holds a stop on that
//!    axis, and the time to reach the turning point and leave it is at least that of a 1-D
//!    motion from (or to) rest. With no turning point, the leg's distance at the top speed.
//!    The leg's time is the largest over the axes and over the 3-D length at the top 3-D speed.
//!    A second bound counts every turn, not only the forced ones within a leg: a 1-D motion
//!    from rest to rest (or to any speed) over `d` takes at least `d · T(L) / L`, `L` the
//!    arena's extent on that axis and `T(L)` the time over `L` from rest (the time is concave
//!    in `d`), so a tour takes at least that rate times its total travel on the axis, and the
//!    travel is the sum of the legs'.
//! 5. **The tour**: the least sum over the visiting orders, exactly (Held–Karp) for the length,
//!    the legs' times and each axis's travel, each with its own order. With more regions than
//!    [`EXACT_REGIONS`], the two closest are replaced by the box around both until they fit (a
//!    flight that visits both visits that box: the bound stays a bound, only looser), and the
//!    1-tree bound over all of them ([`one_tree`]) is taken where it is higher.
//!
//! 6. **Each axis alone**: the tour travels at least to the farthest region's near side and
//!    back, on each axis; its length is at least the root of the three travels squared (the
//!    axes' parts of a path add up so), and its time at least each travel at the axis's rate.
//!    The bounds are the largest of these and the orders'.
//!
//! The first leg starts at rest (the start); the last ends anywhere within `return_radius` of
//! the start, at any speed.

use crate::error::{PlannerError, Result};
use crate::roadmap::Box3;
use crate::toppra::Limits;
use crate::tsp::{self, CostMatrix};

/// A way through a wall: the plane's x, and the y and z ranges a crossing must be in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Portal {
    /// The wall's plane.
    pub x: f64,
    /// The crossing's y range (low, high).
    pub y: [f64; 2],
    /// The crossing's z range (low, high).
    pub z: [f64; 2],
}

impl Portal {
    fn as_box(&self) -> Box3 {
        Box3 {
            min: [self.x, self.y[0], self.z[0]],
            max: [self.x, self.y[1], self.z[1]],
        }
    }
}

/// A plane x = const crossed only through its portals.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// The plane.
    pub x: f64,
    /// Where it may be crossed (each at `x`).
    pub portals: Vec<Portal>,
}

/// Most regions solved exactly; more are merged pairwise until this many remain.
pub const EXACT_REGIONS: usize = 12;

/// The bounds of [`tour_bound`].
#[derive(Debug, Clone, PartialEq)]
pub struct TourBound {
    /// No tour is shorter, m.
    pub distance_m: f64,
    /// No tour is faster, s.
    pub time_s: f64,
    /// The regions Held–Karp was solved over exactly: the given ones, or with more than
    /// [`EXACT_REGIONS`], boxes around several of them.
    pub regions: Vec<Box3>,
}

/// The lower bounds on the length and time of a tour from `start` (at rest) that visits every
/// region and returns to within `return_radius` of `start`, inside `arena`, crossing `walls`
/// only through their portals, under per-axis `limits` (x, y, z; a yaw limit is ignored).
///
/// ```
/// use fruitcount_planner::{Box3, Limits, bound::{Portal, Wall, tour_bound}};
/// // A wall at x = 5, crossed only south of y = 0; one region east of it at y = 10.
/// let wall = Wall { x: 5.0, portals: vec![Portal { x: 5.0, y: [-50.0, 0.0], z: [0.0, 9.0] }] };
/// let region = Box3 { min: [9.0, 10.0, 2.0], max: [10.0, 10.0, 2.0] };
/// let arena = Box3 { min: [-50.0, -50.0, 0.0], max: [50.0, 50.0, 9.0] };
/// let b = tour_bound([0.0, 10.0, 2.0], 0.0, &[region], &[wall], &arena, &Limits::icuas24())?;
/// // Down to the corner (5, 0), across to (9, 10), and back: 2 (√125 + √116).
/// let d = 2.0 * (125f64.sqrt() + 116f64.sqrt());
/// assert!((b.distance_m - d).abs() < 1e-9);
/// assert!(b.time_s > b.distance_m / (5.0 * 3f64.sqrt()));
/// # Ok::<(), fruitcount_planner::PlannerError>(())
/// ```
///
/// # Errors
/// [`PlannerError::BadLimits`] for fewer than three positive limits of each kind;
/// [`PlannerError::BadPath`] for a region that is empty or not finite, or a wall with no
/// portal between two regions.
pub fn tour_bound(
    start: [f64; 3],
    return_radius: f64,
    regions: &[Box3],
    walls: &[Wall],
    arena: &Box3,
    limits: &Limits,
) -> Result<TourBound> {
    let axes = Axes::of(limits)?;
    // Seconds per metre of travel on each axis, at least (step 4).
    let rate: [f64; 3] = [0, 1, 2].map(|k| {
        let l = (arena.max[k] - arena.min[k]).max(1e-9);
        rest_to_free(l, axes.v[k], axes.a[k]) / l
    });
    for (k, r) in regions.iter().enumerate() {
        if !(0..3).all(|i| r.min[i].is_finite() && r.max[i].is_finite() && r.min[i] <= r.max[i]) {
            return Err(PlannerError::BadPath(format!(
                "region {k} is empty or not finite: {r:?}"
            )));
        }
    }
    if let Some(w) = walls.iter().find(|w| w.portals.is_empty()) {
        return Err(PlannerError::BadPath(format!(
            "the wall at x = {} has no portal",
            w.x
        )));
    }
    let point = Box3 {
        min: start,
        max: start,
    };
    let home = Box3 {
        min: start.map(|v| v - return_radius.max(0.0)),
        max: start.map(|v| v + return_radius.max(0.0)),
    };
    let legs = |boxes: &[Box3]| -> Result<Costs> {
        let n = boxes.len() + 1;
        let mut c = Costs {
            n,
            each: std::array::from_fn(|_| vec![0.0; n * n]),
        };
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                let from = if i == 0 { &point } else { &boxes[i - 1] };
                let to = if j == 0 { &home } else { &boxes[j - 1] };
                let leg = leg_bound(from, to, walls, &axes, i == 0)?;
                c.each[0][i * n + j] = leg.length;
                c.each[1][i * n + j] = leg.time;
                for (each, (t, r)) in c.each[2..].iter_mut().zip(leg.travel.iter().zip(rate)) {
                    each[i * n + j] = t * r;
                }
            }
        }
        Ok(c)
    };
    // The least over the orders of each sum: exactly over the regions (merged down to
    // EXACT_REGIONS), and, with more regions than that, by the 1-tree bound over them all.
    let merged = merge_to(regions.to_vec(), EXACT_REGIONS, walls);
    let exact = legs(&merged)?;
    let mut sums = [0.0f64; 5];
    for (sum, c) in sums.iter_mut().zip(&exact.each) {
        *sum = tsp::held_karp(&CostMatrix::new(exact.n, c.clone())?)?.cost;
    }
    if merged.len() < regions.len() {
        let all = legs(regions)?;
        for (sum, c) in sums.iter_mut().zip(&all.each) {
            *sum = sum.max(one_tree(all.n, c));
        }
    }
    let [mut distance_m, mut time_s, travel @ ..] = sums;
    // Each axis's travel, at least: the least over the orders of the legs' (step 5), and the
    // reach of the farthest region either way from the start and back (step 6).
    let mut axis_travel = [0.0f64; 3];
    for (k, t) in travel.into_iter().enumerate() {
        let east = regions.iter().map(|r| r.min[k]).fold(start[k], f64::max) - start[k];
        let west = start[k] - regions.iter().map(|r| r.max[k]).fold(start[k], f64::min);
        let reach = 2.0 * (east.max(0.0) + west.max(0.0)) - 2.0 * return_radius.max(0.0);
        axis_travel[k] = (t / rate[k]).max(reach);
        time_s = time_s.max(axis_travel[k] * rate[k]);
    }
    // The path's length is at least the root of the axes' travels squared.
    distance_m = distance_m.max(axis_travel.iter().map(|t| t * t).sum::<f64>().sqrt());
    Ok(TourBound {
        distance_m,
        time_s,
        regions: merged,
    })
}

/// Leg costs between the start (node 0) and boxes: length, time, and the three axes' travel
/// at their rates.
struct Costs {
    n: usize,
    each: [Vec<f64>; 5],
}

/// The Held–Karp 1-tree bound (Held & Karp 1970) on the least tour through the `n × n` costs
/// `c` from node 0: for any node weights π, the cheapest 1-tree (a spanning tree of nodes
/// 1..n, and node 0's two cheapest edges) under `c_ij + π_i + π_j`, less `2 Σ π`, is at most
/// every tour's cost; subgradient steps on π raise it. Costs that differ either way round
/// are taken at the smaller (a tour's cost is at least that of its edges' smaller ways).
pub fn one_tree(n: usize, c: &[f64]) -> f64 {
    if n < 2 {
        return 0.0;
    }
    if n == 2 {
        return c[1] + c[2];
    }
    // The smaller way of each pair, once, so that a tree's rows are read in order.
    let mut table = vec![0.0f64; n * n];
    for i in 0..n {
        for j in 0..n {
            table[i * n + j] = c[i * n + j].min(c[j * n + i]);
        }
    }
    let sym = |i: usize, j: usize| table[i * n + j];
    // An upper bound for the step size: the nearest-neighbour tour.
    let mut seen = vec![false; n];
    let (mut at, mut upper) = (0usize, 0.0f64);
    seen[0] = true;
    for _ in 1..n {
        let next = (0..n)
            .filter(|&j| !seen[j])
            .min_by(|&a, &b| sym(at, a).total_cmp(&sym(at, b)))
            .unwrap_or(0);
        upper += sym(at, next);
        seen[next] = true;
        at = next;
    }
    upper += sym(at, 0);
    let mut pi = vec![0.0f64; n];
    let mut best = f64::NEG_INFINITY;
    let mut lambda = 2.0;
    let mut since = 0;
    let mut key = vec![0.0f64; n];
    let mut parent = vec![0usize; n];
    let mut inside = vec![false; n];
    let mut degree = vec![0i64; n];
    for _ in 0..300 {
        // Prim over nodes 1..n, under c_ij + π_i + π_j.
        degree.iter_mut().for_each(|d| *d = 0);
        inside.iter_mut().for_each(|x| *x = false);
        key.iter_mut().for_each(|k| *k = f64::INFINITY);
        key[1] = 0.0;
        let mut total = 0.0;
        // The next node: the first of the least keys outside the tree, found while the keys
        // are lowered (one pass per node added).
        let mut u = 1;
        for _ in 1..n {
            inside[u] = true;
            if u != 1 {
                total += key[u];
                degree[u] += 1;
                degree[parent[u]] += 1;
            }
            let (row, pu) = (&table[u * n..(u + 1) * n], pi[u]);
            let mut pick: Option<(usize, f64)> = None;
            for v in 1..n {
                if inside[v] {
                    continue;
                }
                let w = row[v] + pu + pi[v];
                if w < key[v] {
                    key[v] = w;
                    parent[v] = u;
                }
                if pick.is_none_or(|(_, k)| key[v].total_cmp(&k).is_lt()) {
                    pick = Some((v, key[v]));
                }
            }
            u = pick.map_or(1, |(v, _)| v);
        }
        // Node 0's two cheapest edges (the first two of a stable sort by weight).
        let (mut e0, mut e1) = ((f64::INFINITY, 0usize), (f64::INFINITY, 0usize));
        for j in 1..n {
            let w = sym(0, j) + pi[0] + pi[j];
            if j == 1 || w.total_cmp(&e0.0).is_lt() {
                (e1, e0) = (e0, (w, j));
            } else if j == 2 || w.total_cmp(&e1.0).is_lt() {
                e1 = (w, j);
            }
        }
        total += e0.0 + e1.0;
        degree[0] = 2;
        degree[e0.1] += 1;
        degree[e1.1] += 1;
        let bound = total - 2.0 * pi.iter().sum::<f64>();
        if bound > best + 1e-12 {
            best = bound;
            since = 0;
        } else {
            since += 1;
            if since >= 10 {
                lambda /= 2.0;
                since = 0;
            }
        }
        let norm: f64 = degree.iter().map(|&d| ((d - 2) * (d - 2)) as f64).sum();
        if norm == 0.0 || lambda < 1e-6 {
            // A tour: the bound is its cost.
            break;
        }
        let step = lambda * (upper - bound).max(1e-9) / norm;
        for (p, &d) in pi.iter_mut().zip(&degree) {
            *p += step * (d - 2) as f64;
        }
    }
    best.max(0.0)
}

/// The limits of the three position axes.
struct Axes {
    v: [f64; 3],
    a: [f64; 3],
}

impl Axes {
    fn of(limits: &Limits) -> Result<Self> {
        let ok = |v: &[f64]| v.len() >= 3 && v[..3].iter().all(|x| x.is_finite() && *x > 0.0);
        if !ok(&limits.velocity) || !ok(&limits.acceleration) {
            return Err(PlannerError::BadLimits(
                "the bound needs positive speed and acceleration limits for x, y and z".into(),
            ));
        }
        Ok(Self {
            v: [limits.velocity[0], limits.velocity[1], limits.velocity[2]],
            a: [
                limits.acceleration[0],
                limits.acceleration[1],
                limits.acceleration[2],
            ],
        })
    }

    fn top_speed(&self) -> f64 {
        self.v.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
}

/// Least time to move `d` along one axis (speed ≤ `v`, acceleration ≤ `a`) from rest to rest.
pub fn rest_to_rest(d: f64, v: f64, a: f64) -> f64 {
    let d = d.max(0.0);
    if d <= v * v / a {
        2.0 * (d / a).sqrt()
    } else {
        d / v + v / a
    }
}

/// Least time to move `d` along one axis from rest to any speed (or from any speed to rest).
pub fn rest_to_free(d: f64, v: f64, a: f64) -> f64 {
    let d = d.max(0.0);
    if d <= v * v / (2.0 * a) {
        (2.0 * d / a).sqrt()
    } else {
        d / v + v / (2.0 * a)
    }
}

/// The distance between two closed intervals (0 when they meet).
fn gap(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[1]).max(b[0] - a[1]).max(0.0)
}

fn range(b: &Box3, k: usize) -> [f64; 2] {
    [b.min[k], b.max[k]]
}

/// Least time along one axis to pass through the intervals in order, from `at_rest` (or any
/// speed) to any speed: the turning points the order forces are stops.
///
/// The motion is the taut string through the intervals: it stays put while the next interval
/// holds a point of every one since it last moved (the plateau), and turns back only when
/// the next lies beyond; a turning point at the plateau's end nearest the next interval
/// makes both of its runs as short as they can be. The test below checks it against every
/// motion through a grid of each interval.
fn axis_time(intervals: &[[f64; 2]], at_rest: bool, v: f64, a: f64, turns: &mut Vec<f64>) -> f64 {
    let Some(first) = intervals.first() else {
        return 0.0;
    };
    turns.clear();
    let mut plateau = *first;
    // +1 up, -1 down, 0 not moved yet.
    let mut dir = 0.0f64;
    for j in &intervals[1..] {
        let lo = plateau[0].max(j[0]);
        let hi = plateau[1].min(j[1]);
        if lo <= hi {
            plateau = [lo, hi];
            continue;
        }
        let up = j[0] > plateau[1];
        let way = if up { 1.0 } else { -1.0 };
        if dir != way {
            // The motion starts, or turns back, at the plateau's end towards `j`.
            turns.push(if up { plateau[1] } else { plateau[0] });
        }
        dir = way;
        plateau = *j;
    }
    // The end: the plateau's point nearest where the last run started.
    let end = match turns.last() {
        Some(&from) => from.clamp(plateau[0], plateau[1]),
        None => return 0.0,
    };
    turns.push(end);
    runs_time(turns, at_rest, v, a)
}

/// The time of a 1-D motion through `values` in order: rest at every turning point, the
/// start at rest or not, the end free.
fn runs_time(values: &[f64], at_rest: bool, v: f64, a: f64) -> f64 {
    // Walk the values: a run goes on while the motion keeps its way; a change of way is a
    // turning point (rest). The first run starts at rest or not; the last ends free.
    let mut total = 0.0;
    let mut run_start = values[0];
    let mut at = values[0];
    let mut dir = 0.0f64;
    let mut first = true;
    for &x in &values[1..] {
        let d = x - at;
        if d == 0.0 {
            continue;
        }
        if dir != 0.0 && d.signum() != dir {
            // The run from `run_start` ends at rest at `at`.
            let len = (at - run_start).abs();
            total += if first && !at_rest {
                rest_to_free(len, v, a)
            } else {
                rest_to_rest(len, v, a)
            };
            first = false;
            run_start = at;
        }
        dir = d.signum();
        at = x;
    }
    // The last run ends free.
    let len = (at - run_start).abs();
    total += if first && !at_rest {
        len / v
    } else {
        rest_to_free(len, v, a)
    };
    total
}

/// A leg's bounds: each the least over the portals of the walls it crosses.
#[derive(Debug, Clone, Copy)]
struct LegBound {
    /// Length, m.
    length: f64,
    /// Time, s.
    time: f64,
    /// Travel along x, y and z, m.
    travel: [f64; 3],
}

/// The leg from `from` to `to`.
fn leg_bound(
    from: &Box3,
    to: &Box3,
    walls: &[Wall],
    axes: &Axes,
    at_rest: bool,
) -> Result<LegBound> {
    // The walls strictly between the two boxes, in the order the leg crosses them.
    let (west, east) = (from.max[0].min(to.max[0]), from.min[0].max(to.min[0]));
    let mut crossed: Vec<&Wall> = walls.iter().filter(|w| w.x > west && w.x < east).collect();
    crossed.sort_by(|a, b| a.x.total_cmp(&b.x));
    if from.min[0] > to.max[0] {
        crossed.reverse();
    }
    let choices: usize = crossed.iter().map(|w| w.portals.len()).product();
    let mut best = LegBound {
        length: f64::INFINITY,
        time: f64::INFINITY,
        travel: [f64::INFINITY; 3],
    };
    let mut seq: Vec<Box3> = Vec::with_capacity(crossed.len() + 2);
    let mut intervals: Vec<[f64; 2]> = Vec::with_capacity(crossed.len() + 2);
    let mut turns: Vec<f64> = Vec::with_capacity(crossed.len() + 3);
    for mut c in 0..choices {
        seq.clear();
        seq.push(*from);
        for w in &crossed {
            seq.push(w.portals[c % w.portals.len()].as_box());
            c /= w.portals.len();
        }
        seq.push(*to);
        let (mut xy, mut z) = (0.0f64, 0.0f64);
        let mut travel = [0.0f64; 3];
        for p in seq.windows(2) {
            let d = [0, 1, 2].map(|k| gap(range(&p[0], k), range(&p[1], k)));
            xy += d[0].hypot(d[1]);
            z += d[2];
            for (t, d) in travel.iter_mut().zip(d) {
                *t += d;
            }
        }
        let length = xy.hypot(z);
        let mut time = length / axes.top_speed();
        for k in 0..3 {
            intervals.clear();
            intervals.extend(seq.iter().map(|b| range(b, k)));
            time = time.max(axis_time(
                &intervals, at_rest, axes.v[k], axes.a[k], &mut turns,
            ));
        }
        best.length = best.length.min(length);
        best.time = best.time.min(time);
        for (b, t) in best.travel.iter_mut().zip(travel) {
            *b = b.min(t);
        }
    }
    if !best.length.is_finite() {
        return Err(PlannerError::BadPath(
            "a leg has no way through its walls".into(),
        ));
    }
    Ok(best)
}

/// The box around two boxes.
fn union(a: &Box3, b: &Box3) -> Box3 {
    Box3 {
        min: [0, 1, 2].map(|k| a.min[k].min(b.min[k])),
        max: [0, 1, 2].map(|k| a.max[k].max(b.max[k])),
    }
}

/// How much looser merging two boxes makes the bound, roughly: the growth of the box around
/// both over the larger of the two, summed over the axes, and far more for a box that would
/// straddle a wall (the legs to it would no longer cross it).
fn merge_cost(a: &Box3, b: &Box3, walls: &[Wall]) -> f64 {
    let u = union(a, b);
    let straddles = |x: &Box3| {
        walls
            .iter()
            .filter(|w| x.min[0] < w.x && w.x < x.max[0])
            .count()
    };
    let growth: f64 = (0..3)
        .map(|k| {
            let span = u.max[k] - u.min[k];
            span - (a.max[k] - a.min[k]).max(b.max[k] - b.min[k])
        })
        .sum();
    growth + 1e3 * (straddles(&u) - straddles(a).max(straddles(b))) as f64
}

/// Merges the two boxes whose merge costs least until at most `max` remain.
fn merge_to(mut boxes: Vec<Box3>, max: usize, walls: &[Wall]) -> Vec<Box3> {
    while boxes.len() > max {
        let mut best = (f64::INFINITY, 0, 1);
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let c = merge_cost(&boxes[i], &boxes[j], walls);
                if c < best.0 {
                    best = (c, i, j);
                }
            }
        }
        let (_, i, j) = best;
        let b = boxes.swap_remove(j);
        boxes[i] = union(&boxes[i], &b);
    }
    boxes
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    /// The least time of a 1-D motion through the intervals, by brute force: every value on a
    /// fine grid of each interval.
    fn brute_axis(intervals: &[[f64; 2]], at_rest: bool, v: f64, a: f64) -> f64 {
        // Every integer of an interval up to 4 long is on the grid.
        let steps = 12;
        let n = intervals.len();
        let mut best = f64::INFINITY;
        let mut idx = vec![0usize; n];
        loop {
            let values: Vec<f64> = (0..n)
                .map(|k| {
                    let [lo, hi] = intervals[k];
                    lo + (hi - lo) * idx[k] as f64 / steps as f64
                })
                .collect();
            best = best.min(runs_time(&values, at_rest, v, a));
            let mut k = 0;
            loop {
                if k == n {
                    return best;
                }
                idx[k] += 1;
                if idx[k] <= steps {
                    break;
                }
                idx[k] = 0;
                k += 1;
            }
        }
    }

    /// Uniform numbers in 0..1 from a seeded linear congruential generator.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn the_axis_time_is_the_least_over_every_motion() {
        let mut rnd = uniform(7);
        for _ in 0..100 {
            let n = 2 + (rnd() * 3.0) as usize;
            let intervals: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    // Grid-aligned ends, so that the brute force sees every end.
                    let lo = (rnd() * 20.0).round();
                    [lo, lo + (rnd() * 4.0).round()]
                })
                .collect();
            for at_rest in [false, true] {
                let fast = axis_time(&intervals, at_rest, 5.0, 1.5, &mut Vec::new());
                let brute = brute_axis(&intervals, at_rest, 5.0, 1.5);
                assert!(
                    (fast - brute).abs() < 1e-9,
                    "{intervals:?} at rest {at_rest}: {fast} vs brute force {brute}"
                );
            }
        }
    }

    /// The 1-tree bound as first written (2026-12-16): every weight through the smaller-way
    /// closure, Prim's next node by `min_by`, node 0's edges by a stable sort.
    fn one_tree_reference(n: usize, c: &[f64]) -> f64 {
        let sym = |i: usize, j: usize| c[i * n + j].min(c[j * n + i]);
        if n < 2 {
            return 0.0;
        }
        if n == 2 {
            return c[1] + c[2];
        }
        let mut seen = vec![false; n];
        let (mut at, mut upper) = (0usize, 0.0f64);
        seen[0] = true;
        for _ in 1..n {
            let next = (0..n)
                .filter(|&j| !seen[j])
                .min_by(|&a, &b| sym(at, a).total_cmp(&sym(at, b)))
                .unwrap_or(0);
            upper += sym(at, next);
            seen[next] = true;
            at = next;
        }
        upper += sym(at, 0);
        let mut pi = vec![0.0f64; n];
        let mut best = f64::NEG_INFINITY;
        let mut lambda = 2.0;
        let mut since = 0;
        let mut key = vec![0.0f64; n];
        let mut parent = vec![0usize; n];
        let mut inside = vec![false; n];
        let mut degree = vec![0i64; n];
        for _ in 0..300 {
            let w = |i: usize, j: usize| sym(i, j) + pi[i] + pi[j];
            degree.iter_mut().for_each(|d| *d = 0);
            inside.iter_mut().for_each(|x| *x = false);
            key.iter_mut().for_each(|k| *k = f64::INFINITY);
            key[1] = 0.0;
            let mut total = 0.0;
            for _ in 1..n {
                let u = (1..n)
                    .filter(|&v| !inside[v])
                    .min_by(|&a, &b| key[a].total_cmp(&key[b]))
                    .unwrap_or(1);
                inside[u] = true;
                if u != 1 {
                    total += key[u];
                    degree[u] += 1;
                    degree[parent[u]] += 1;
                }
                for v in 1..n {
                    if !inside[v] && w(u, v) < key[v] {
                        key[v] = w(u, v);
                        parent[v] = u;
                    }
                }
            }
            let mut e: Vec<(f64, usize)> = (1..n).map(|j| (w(0, j), j)).collect();
            e.sort_by(|a, b| a.0.total_cmp(&b.0));
            total += e[0].0 + e[1].0;
            degree[0] = 2;
            degree[e[0].1] += 1;
            degree[e[1].1] += 1;
            let bound = total - 2.0 * pi.iter().sum::<f64>();
            if bound > best + 1e-12 {
                best = bound;
                since = 0;
            } else {
                since += 1;
                if since >= 10 {
                    lambda /= 2.0;
                    since = 0;
                }
            }
            let norm: f64 = degree.iter().map(|&d| ((d - 2) * (d - 2)) as f64).sum();
            if norm == 0.0 || lambda < 1e-6 {
                break;
            }
            let step = lambda * (upper - bound).max(1e-9) / norm;
            for (p, &d) in pi.iter_mut().zip(&degree) {
                *p += step * (d - 2) as f64;
            }
        }
        best.max(0.0)
    }

    /// The 1-tree bound is the first version's, bit for bit: on points in the plane, on
    /// asymmetric costs, and on small integers (ties in Prim's keys and node 0's edges).
    #[test]
    fn the_one_tree_bound_is_the_first_versions_bit_for_bit() {
        let mut rnd = uniform(5);
        for case in 0..240 {
            let n = 1 + case % 40;
            let p: Vec<(f64, f64)> = (0..n).map(|_| (rnd() * 20.0, rnd() * 27.0)).collect();
            let c: Vec<f64> = (0..n * n)
                .map(|k| {
                    let (i, j) = (k / n, k % n);
                    match (i == j, case % 3) {
                        (true, _) => 0.0,
                        (false, 0) => (p[i].0 - p[j].0).hypot(p[i].1 - p[j].1),
                        (false, 1) => (p[i].0 - p[j].0).hypot(p[i].1 - p[j].1) + 3.0 * rnd(),
                        _ => (rnd() * 4.0).floor(),
                    }
                })
                .collect();
            let (a, b) = (one_tree(n, &c), one_tree_reference(n, &c));
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "case {case} ({n} nodes): {a} against {b}"
            );
        }
    }

    #[test]
    fn the_one_tree_bound_is_below_the_optimal_tour_and_close_to_it() {
        let mut rnd = uniform(11);
        let mut ratios = Vec::new();
        for case in 0..60 {
            let n = 3 + case % 8;
            // Points in the plane, plus an asymmetric term on some cases.
            let p: Vec<(f64, f64)> = (0..n).map(|_| (rnd() * 20.0, rnd() * 27.0)).collect();
            let skew = if case % 3 == 0 { 2.0 } else { 0.0 };
            let c: Vec<f64> = (0..n * n)
                .map(|k| {
                    let (i, j) = (k / n, k % n);
                    if i == j {
                        0.0
                    } else {
                        (p[i].0 - p[j].0).hypot(p[i].1 - p[j].1) + skew * rnd()
                    }
                })
                .collect();
            let exact = tsp::held_karp(&CostMatrix::new(n, c.clone()).unwrap())
                .unwrap()
                .cost;
            let lower = one_tree(n, &c);
            assert!(lower <= exact + 1e-9, "case {case}: {lower} > {exact}");
            if skew == 0.0 {
                ratios.push(lower / exact);
            }
        }
        // On points in the plane the 1-tree bound is within a few per cent of the tour.
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        assert!(mean > 0.95, "{mean}");
    }

    #[test]
    fn one_dimensional_times_are_the_bang_bang_ones() {
        // 3 m at 1.5 m/s²: the top speed of 5 m/s is not reached.
        assert!((rest_to_rest(3.0, 5.0, 1.5) - 2.0 * 2f64.sqrt()).abs() < 1e-12);
        // 30 m: 20/3 m accelerating and braking, the rest at 5 m/s.
        assert!((rest_to_rest(30.0, 5.0, 1.5) - (6.0 + 10.0 / 3.0)).abs() < 1e-12);
        assert!((rest_to_free(3.0, 5.0, 1.5) - 2.0).abs() < 1e-12);
        assert!((rest_to_free(30.0, 5.0, 1.5) - (6.0 + 5.0 / 3.0)).abs() < 1e-12);
        // A turn back is a stop: 0 → 10 → 0 from rest with a free end.
        let t = runs_time(&[0.0, 10.0, 0.0], true, 5.0, 1.5);
        assert!((t - rest_to_rest(10.0, 5.0, 1.5) - rest_to_free(10.0, 5.0, 1.5)).abs() < 1e-12);
        // Straight on is one run.
        assert!((runs_time(&[0.0, 4.0, 10.0], false, 5.0, 1.5) - 2.0).abs() < 1e-12);
    }

    fn pt(x: f64, y: f64, z: f64) -> Box3 {
        Box3 {
            min: [x, y, z],
            max: [x, y, z],
        }
    }

    #[test]
    fn the_bound_is_the_least_over_every_order() {
        // Points on both sides of a wall with two portals; the exact bound against every
        // permutation's sum of leg bounds.
        let wall = Wall {
            x: 5.0,
            portals: vec![
                Portal {
                    x: 5.0,
                    y: [-20.0, 0.0],
                    z: [0.0, 9.0],
                },
                Portal {
                    x: 5.0,
                    y: [8.0, 9.0],
                    z: [8.0, 9.0],
                },
            ],
        };
        let regions = [
            pt(2.0, 3.0, 2.0),
            pt(8.0, 6.0, 4.0),
            pt(8.0, 12.0, 1.0),
            pt(1.0, 15.0, 6.0),
            Box3 {
                min: [6.0, 2.0, 1.0],
                max: [7.0, 4.0, 2.0],
            },
        ];
        let limits = Limits::icuas24();
        let start = [1.5, 1.5, 2.0];
        let arena = Box3 {
            min: [0.0, -20.0, 0.0],
            max: [20.0, 27.0, 9.0],
        };
        let b = tour_bound(
            start,
            0.2,
            &regions,
            std::slice::from_ref(&wall),
            &arena,
            &limits,
        )
        .unwrap();
        let axes = Axes::of(&limits).unwrap();
        let rate: [f64; 3] = [0, 1, 2].map(|k| {
            let l = arena.max[k] - arena.min[k];
            rest_to_free(l, axes.v[k], axes.a[k]) / l
        });
        let home = Box3 {
            min: start.map(|v| v - 0.2),
            max: start.map(|v| v + 0.2),
        };
        let mut perm: Vec<usize> = (0..regions.len()).collect();
        // The least over the orders of the length, of the legs' times, and of each axis's
        // travel at its rate; the time bound is the largest of the last four.
        let mut best = [f64::INFINITY; 5];
        permute(&mut perm, 0, &mut |p| {
            let mut at = pt(start[0], start[1], start[2]);
            let mut sums = [0.0; 5];
            let legs = p.iter().map(|&i| Some(i)).chain([None]);
            for (k, i) in legs.enumerate() {
                let to = i.map_or(home, |i| regions[i]);
                let l = leg_bound(&at, &to, std::slice::from_ref(&wall), &axes, k == 0).unwrap();
                sums[0] += l.length;
                sums[1] += l.time;
                for a in 0..3 {
                    sums[2 + a] += l.travel[a] * rate[a];
                }
                at = to;
            }
            for (b, s) in best.iter_mut().zip(sums) {
                *b = b.min(s);
            }
        });
        let time = best[1..].iter().copied().fold(0.0, f64::max);
        assert!(
            (b.distance_m - best[0]).abs() < 1e-9,
            "{} vs {}",
            b.distance_m,
            best[0]
        );
        assert!((b.time_s - time).abs() < 1e-9, "{} vs {time}", b.time_s);
    }

    fn permute(p: &mut Vec<usize>, k: usize, f: &mut impl FnMut(&[usize])) {
        if k == p.len() {
            f(p);
            return;
        }
        for i in k..p.len() {
            p.swap(k, i);
            permute(p, k + 1, f);
            p.swap(k, i);
        }
    }

    #[test]
    fn a_leg_through_a_wall_goes_round_its_end_or_over_it() {
        let axes = Axes::of(&Limits::icuas24()).unwrap();
        let wall = Wall {
            x: 4.0,
            portals: vec![
                Portal {
                    x: 4.0,
                    y: [-10.0, 3.0],
                    z: [0.0, 9.0],
                },
                Portal {
                    x: 4.0,
                    y: [9.0, 10.5],
                    z: [8.2, 9.0],
                },
            ],
        };
        // (1, 10, 2) to (7, 10, 2): round the end at y = 3 (2 √(9 + 49) m), or up to 8.2 m
        // over the gap (√(36 + 6.2² · 4)).
        let leg = leg_bound(
            &pt(1.0, 10.0, 2.0),
            &pt(7.0, 10.0, 2.0),
            &[wall],
            &axes,
            false,
        )
        .unwrap();
        let (d, t) = (leg.length, leg.time);
        let round = 2.0 * 58f64.sqrt();
        let over = (36.0f64 + 4.0 * 6.2 * 6.2).sqrt();
        assert!((d - round.min(over)).abs() < 1e-9, "{d}");
        // Going round, y turns back at 3: two 7 m runs to and from rest; over, z turns at 8.2.
        let round_t = 2.0 * rest_to_free(7.0, 5.0, 1.5);
        let over_t = 2.0 * rest_to_free(6.2, 5.0, 1.0);
        assert!((t - round_t.min(over_t)).abs() < 1e-9, "{t}");
        // Boxes on the same side cross nothing: the straight distance.
        let d = leg_bound(&pt(1.0, 10.0, 2.0), &pt(2.0, 20.0, 2.0), &[], &axes, false)
            .unwrap()
            .length;
        assert!((d - 101f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn merging_keeps_a_bound_below_the_unmerged_one() {
        let limits = Limits::icuas24();
        let regions: Vec<Box3> = (0..6)
            .map(|k| {
                pt(
                    1.0 + k as f64 * 0.5,
                    3.0 + 3.0 * k as f64,
                    2.0 + (k % 2) as f64,
                )
            })
            .collect();
        let arena = Box3 {
            min: [0.0; 3],
            max: [20.0, 27.0, 9.0],
        };
        let exact = tour_bound([1.5, 1.5, 2.0], 0.2, &regions, &[], &arena, &limits).unwrap();
        let merged = merge_to(regions.clone(), 3, &[]);
        assert_eq!(merged.len(), 3);
        let loose = tour_bound([1.5, 1.5, 2.0], 0.2, &merged, &[], &arena, &limits).unwrap();
        assert!(loose.distance_m <= exact.distance_m + 1e-9);
        assert!(loose.time_s <= exact.time_s + 1e-9);
        for r in &regions {
            assert!(
                merged
                    .iter()
                    .any(|m| (0..3).all(|k| m.min[k] <= r.min[k] && r.max[k] <= m.max[k]))
            );
        }
    }

    #[test]
    fn bad_inputs_are_refused() {
        let limits = Limits::icuas24();
        let arena = Box3 {
            min: [-9.0; 3],
            max: [9.0; 3],
        };
        let empty = Box3 {
            min: [1.0, 1.0, 1.0],
            max: [0.0, 1.0, 1.0],
        };
        assert!(matches!(
            tour_bound([0.0; 3], 0.0, &[empty], &[], &arena, &limits),
            Err(PlannerError::BadPath(_))
        ));
        let closed = Wall {
            x: 1.0,
            portals: vec![],
        };
        assert!(
            tour_bound(
                [0.0; 3],
                0.0,
                &[pt(2.0, 0.0, 0.0)],
                &[closed],
                &arena,
                &limits
            )
            .is_err()
        );
        let slow = Limits {
            velocity: vec![1.0, 0.0, 1.0, 1.0],
            acceleration: vec![1.0; 4],
        };
        assert!(matches!(
            tour_bound([0.0; 3], 0.0, &[pt(2.0, 0.0, 0.0)], &[], &arena, &slow),
            Err(PlannerError::BadLimits(_))
        ));
    }
}
