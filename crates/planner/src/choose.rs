//! Tours that choose their viewpoints: each target (a bed face) may be seen from any one of
//! several viewpoints, its alternatives, and the tour visits one of each.
//!
//! # How it works
//!
//! 1. The tour of every target's first alternative (as [`plan`](crate::plan::plan) solves it),
//!    [`standard_tour`]. It needs only the standard views, so a caller that finds the
//!    alternatives itself can solve it meanwhile and go on with [`plan_choosing_from`].
//! 2. For that visiting order, the alternatives that make the cheapest closed tour
//!    ([`choose_members`]): a shortest path through the layered graph of the order (one layer
//!    per target, the start at both ends), by dynamic programming. It is exact for the order:
//!    every combination of alternatives is weighed, in Σ kᵢ·kᵢ₊₁ leg costs rather than Π kᵢ.
//!    A leg costs what the tour's legs cost ([`PlanParams::distance_weight`] included): the
//!    roadmap path's rest-to-rest time or the yaw turn, whichever is longer. A path's
//!    horizontal course depends on its ends' x and y alone and a face's candidates share a few
//!    (they differ most in height), so each course is found once per pair of consecutive
//!    layers and lifted between the heights without building the path. The pairs' cost
//!    tables are weighed in parallel (rayon); the costs are the same bits as the tour's legs
//!    (a test), so the choice does not depend on the threads.
//!    The tour is not solved again for the chosen viewpoints: over the first 60 missions of
//!    seed 1 that found a cheaper order 3 times, by 0.5 s of estimate in all (against 15.7 s a
//!    mission from the choice), for a second solve's 10 ms.
//! 3. The trajectory through the chosen viewpoints, as [`plan`](crate::plan::plan) builds it.
//!    Its [`Plan::viewpoints`] are the chosen ones, one per target in the targets' order.

use crate::error::{PlannerError, Result};
use crate::plan::{
    Plan, PlanParams, Viewpoint, check_inputs, leg_time_of, legs, plan_of_tour, solved_tour, wrap,
};
use crate::roadmap::{Course, Roadmap};
use crate::toppra::Limits;
use crate::tsp::{self, Tour};
use rayon::prelude::*;

/// A node of [`choose_members`]' layered graph: the start (`None`) or member `m` of the
/// group at position `k` of the order (`Some((k, m))`).
pub type Member = Option<(usize, usize)>;

/// For a closed tour from a fixed start through groups of alternatives in a fixed order (group
/// `k` has `sizes[k]` members) and back, one member of each group that minimises the sum of
/// `cost(from, to)` over the tour's legs, and that sum. Exact, by dynamic programming over the
/// layers; among equal sums the lowest-numbered members win. An empty order costs the start's
/// loop, `cost(None, None)`.
///
/// ```
/// use fruitcount_planner::choose::choose_members;
/// // Points on a line, the start at 0; two groups: {3, 1} then {2, 5}. Distances.
/// let at: [[f64; 2]; 2] = [[3.0, 1.0], [2.0, 5.0]];
/// let x = |n: Option<(usize, usize)>| n.map_or(0.0, |(k, m)| at[k][m]);
/// let (members, cost) = choose_members(&[2, 2], |a, b| (x(a) - x(b)).abs());
/// // 0 → 1 → 2 → 0 is 4; through 3 it is 6, through 5 at least 10.
/// assert_eq!((members, cost), (vec![1, 0], 4.0));
/// ```
pub fn choose_members(
    sizes: &[usize],
    mut cost: impl FnMut(Member, Member) -> f64,
) -> (Vec<usize>, f64) {
    let Some(&first) = sizes.first() else {
        return (Vec::new(), cost(None, None));
    };
    // best[m]: the cheapest way from the start to member m of the current layer; from[k][m]:
    // the member of layer k - 1 it came through.
    let mut best: Vec<f64> = (0..first).map(|m| cost(None, Some((0, m)))).collect();
    let mut from: Vec<Vec<usize>> = vec![vec![0; first]];
    for (k, &size) in sizes.iter().enumerate().skip(1) {
        let mut next = vec![f64::INFINITY; size];
        let mut via = vec![0; size];
        for (m, slot) in next.iter_mut().enumerate() {
            for (p, &before) in best.iter().enumerate() {
                let c = before + cost(Some((k - 1, p)), Some((k, m)));
                if c < *slot {
                    *slot = c;
                    via[m] = p;
                }
            }
        }
        best = next;
        from.push(via);
    }
    let last = sizes.len() - 1;
    let (mut m, total) = best
        .iter()
        .enumerate()
        .map(|(m, &b)| (m, b + cost(Some((last, m)), None)))
        .fold(
            (0, f64::INFINITY),
            |acc, x| if x.1 < acc.1 { x } else { acc },
        );
    let mut members = vec![0; sizes.len()];
    for k in (0..sizes.len()).rev() {
        members[k] = m;
        m = from[k][m];
    }
    (members, total)
}

/// Plans the tour from `start` (position, yaw) and back through one viewpoint of each target,
/// chosen among its alternatives (`targets[i]`, the first the target's standard view) so that
/// the tour costs least (the module header says how).
///
/// ```
/// use fruitcount_planner::{Box3, Limits, PlanParams, Roadmap, Viewpoint, choose::plan_choosing};
/// let arena = Box3 { min: [0.0, 0.0, 0.0], max: [20.0, 20.0, 9.0] };
/// let roadmap = Roadmap::new(arena, &[], 0.5, 0.5)?;
/// let at = |x: f64| Viewpoint { position: [x, 5.0, 2.0], yaw: 0.0, label: format!("x {x}") };
/// // One target that may be seen from 10 m or from 4 m away: the nearer is chosen.
/// let plan = plan_choosing(&roadmap, ([2.0, 5.0, 2.0], 0.0), &[vec![at(12.0), at(6.0)]],
///     &Limits::icuas24(), &PlanParams::default())?;
/// assert_eq!(plan.viewpoints[0].label, "x 6");
/// # Ok::<(), fruitcount_planner::PlannerError>(())
/// ```
///
/// # Errors
/// A target with no alternative; as [`plan`](crate::plan::plan) (the first alternatives must
/// be reachable; an unreachable other alternative is never chosen).
pub fn plan_choosing(
    roadmap: &Roadmap,
    start: ([f64; 3], f64),
    targets: &[Vec<Viewpoint>],
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    check_inputs(limits, params)?;
    check_targets(targets)?;
    let standard: Vec<Viewpoint> = targets.iter().map(|t| t[0].clone()).collect();
    let tour = standard_tour(roadmap, start, &standard, limits, params)?;
    plan_choosing_from(roadmap, start, targets, tour, limits, params)
}

/// Step 1 of [`plan_choosing`] on its own: the tour of the targets' standard views, solved
/// before their alternatives are known. A caller that finds the alternatives itself can solve
/// it meanwhile (the tour's local search runs on one core) and hand it to
/// [`plan_choosing_from`].
#[derive(Debug, Clone)]
pub struct StandardTour {
    tour: Tour,
    views: Vec<([f64; 3], f64)>,
}

/// The tour from `start` through `standard` (each target's standard view, in the targets'
/// order) and back, as step 1 of [`plan_choosing`] solves it.
///
/// # Errors
/// As [`plan`](crate::plan::plan).
pub fn standard_tour(
    roadmap: &Roadmap,
    start: ([f64; 3], f64),
    standard: &[Viewpoint],
    limits: &Limits,
    params: &PlanParams,
) -> Result<StandardTour> {
    check_inputs(limits, params)?;
    let costs = legs(roadmap, start, standard, limits, params.distance_weight)?.costs;
    Ok(StandardTour {
        tour: solved_tour(&costs, &params.tsp)?,
        views: standard.iter().map(|v| (v.position, v.yaw)).collect(),
    })
}

/// Steps 2 and 3 of [`plan_choosing`], from the standard views' `tour` ([`standard_tour`] of
/// every target's first alternative). The same plan as [`plan_choosing`], bit for bit.
///
/// ```
/// use fruitcount_planner::{Box3, Limits, PlanParams, Roadmap, Viewpoint};
/// use fruitcount_planner::choose::{plan_choosing, plan_choosing_from, standard_tour};
/// let arena = Box3 { min: [0.0, 0.0, 0.0], max: [20.0, 20.0, 9.0] };
/// let roadmap = Roadmap::new(arena, &[], 0.5, 0.5)?;
/// let at = |x: f64| Viewpoint { position: [x, 5.0, 2.0], yaw: 0.0, label: format!("x {x}") };
/// let (start, lim, params) = (([2.0, 5.0, 2.0], 0.0), Limits::icuas24(), PlanParams::default());
/// let targets = [vec![at(12.0), at(6.0)], vec![at(15.0), at(9.0)]];
/// let standard = [at(12.0), at(15.0)];
/// let tour = standard_tour(&roadmap, start, &standard, &lim, &params)?;
/// let plan = plan_choosing_from(&roadmap, start, &targets, tour.clone(), &lim, &params)?;
/// assert_eq!(plan.tour_cost_s, plan_choosing(&roadmap, start, &targets, &lim, &params)?.tour_cost_s);
/// // A tour of other views than the targets' first is refused.
/// assert!(plan_choosing_from(&roadmap, start, &targets[..1], tour, &lim, &params).is_err());
/// # Ok::<(), fruitcount_planner::PlannerError>(())
/// ```
///
/// # Errors
/// As [`plan_choosing`]; a `tour` solved for other views than the targets' first
/// alternatives.
pub fn plan_choosing_from(
    roadmap: &Roadmap,
    start: ([f64; 3], f64),
    targets: &[Vec<Viewpoint>],
    standard: StandardTour,
    limits: &Limits,
    params: &PlanParams,
) -> Result<Plan> {
    check_inputs(limits, params)?;
    check_targets(targets)?;
    let same = standard.views.len() == targets.len()
        && targets
            .iter()
            .zip(&standard.views)
            .all(|(t, &(p, y))| t[0].position == p && t[0].yaw == y);
    if !same {
        return Err(PlannerError::BadPath(format!(
            "the standard tour was solved for views ({} of them) other than the first \
             alternatives of the {} targets",
            standard.views.len(),
            targets.len()
        )));
    }
    let w = params.distance_weight;
    let tour = standard.tour;
    let standard: Vec<Viewpoint> = targets.iter().map(|t| t[0].clone()).collect();
    let order: Vec<usize> = tour.order[1..].iter().map(|&i| i - 1).collect();
    let sizes: Vec<usize> = order.iter().map(|&t| targets[t].len()).collect();
    let node = |m: Member| match m {
        None => start,
        Some((k, i)) => {
            let v = &targets[order[k]][i];
            (v.position, v.yaw)
        }
    };
    // The legs between consecutive layers (the start, the order's targets, the start again),
    // each a table of costs from every member of one layer to every member of the next,
    // weighed in parallel. A roadmap path's horizontal course depends on its ends' x and y
    // alone, and a face's candidates share a few of them (heights differ): within a table each
    // course is found once, by the indices of its ends among the layers' distinct (x, y).
    let layer = |k: usize| -> Vec<([f64; 3], f64)> {
        if k == 0 || k > order.len() {
            vec![start]
        } else {
            (0..sizes[k - 1]).map(|m| node(Some((k - 1, m)))).collect()
        }
    };
    let tables: Vec<Vec<f64>> = (0..=order.len())
        .into_par_iter()
        .map(|leg| {
            let (from, to) = (layer(leg), layer(leg + 1));
            let (from_xy, from_at) = distinct_xy(&from);
            let (to_xy, to_at) = distinct_xy(&to);
            let free = |nodes: &[([f64; 3], f64)]| -> Vec<bool> {
                nodes.iter().map(|n| roadmap.is_free(n.0)).collect()
            };
            let (from_free, to_free) = (free(&from), free(&to));
            let mut courses: Vec<Option<Option<Course>>> = vec![None; from_xy.len() * to_xy.len()];
            let mut table = Vec::with_capacity(from.len() * to.len());
            for (i, &a) in from.iter().enumerate() {
                for (j, &b) in to.iter().enumerate() {
                    if !(from_free[i] && to_free[j]) {
                        table.push(f64::INFINITY);
                        continue;
                    }
                    let (ka, kb) = (from_at[i], to_at[j]);
                    let course = courses[ka * to_xy.len() + kb].get_or_insert_with(|| {
                        roadmap
                            .path_xy(from_xy[ka], to_xy[kb])
                            .ok()
                            .map(Course::new)
                    });
                    table.push(
                        course
                            .as_ref()
                            .map_or(f64::INFINITY, |c| lifted_cost(c, a, b, limits, w)),
                    );
                }
            }
            table
        })
        .collect();
    let (members, _) = choose_members(&sizes, |a, b| match (a, b) {
        (None, Some((_, m))) => tables[0][m],
        (Some((k, p)), Some((_, m))) => tables[k + 1][p * sizes[k + 1] + m],
        (Some((_, p)), None) => tables[order.len()][p],
        (None, None) => tables[0][0],
    });
    let mut chosen = standard;
    for (k, &t) in order.iter().enumerate() {
        chosen[t] = targets[t][members[k]].clone();
    }
    let legs_chosen = legs(roadmap, start, &chosen, limits, w)?;
    let tour = Tour {
        cost: tsp::tour_cost(&legs_chosen.costs, &tour.order),
        order: tour.order,
    };
    let mut plan = plan_of_tour(&legs_chosen, tour, &chosen, roadmap, limits, params)?;
    plan.choices = targets.iter().map(Vec::len).collect();
    Ok(plan)
}

/// Every target has an alternative to choose.
fn check_targets(targets: &[Vec<Viewpoint>]) -> Result<()> {
    match targets.iter().position(Vec::is_empty) {
        Some(i) => Err(PlannerError::BadPath(format!(
            "target {i} has no viewpoint to choose from"
        ))),
        None => Ok(()),
    }
}

/// The distinct horizontal positions of `nodes` (by their bits), and each node's index among
/// them.
fn distinct_xy(nodes: &[([f64; 3], f64)]) -> (Vec<[f64; 2]>, Vec<usize>) {
    let mut xy: Vec<[f64; 2]> = Vec::new();
    let at = nodes
        .iter()
        .map(|(p, _)| {
            let bits =
                |q: &[f64; 2]| q[0].to_bits() == p[0].to_bits() && q[1].to_bits() == p[1].to_bits();
            xy.iter().position(bits).unwrap_or_else(|| {
                xy.push([p[0], p[1]]);
                xy.len() - 1
            })
        })
        .collect();
    (xy, at)
}

/// The cost of the leg from `a` to `b` (position, yaw) along `course` lifted between their
/// heights, as [`legs`] weighs a leg: the rest-to-rest time or the yaw turn, whichever is
/// longer, plus `w` seconds a metre.
pub(crate) fn lifted_cost(
    course: &Course,
    (pa, ya): ([f64; 3], f64),
    (pb, yb): ([f64; 3], f64),
    limits: &Limits,
    w: f64,
) -> f64 {
    let (time, length) = leg_time_of(
        course.len(),
        |i| course.lifted(i, pa, pb),
        wrap(yb - ya),
        limits,
    );
    time + w * length
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    use crate::testing::xorshift;

    /// Every combination of members, by brute force.
    fn brute(sizes: &[usize], cost: &dyn Fn(Member, Member) -> f64) -> f64 {
        let mut best = f64::INFINITY;
        let mut idx = vec![0; sizes.len()];
        loop {
            let mut c = 0.0;
            let mut prev: Member = None;
            for (k, &m) in idx.iter().enumerate() {
                c += cost(prev, Some((k, m)));
                prev = Some((k, m));
            }
            c += cost(prev, None);
            best = best.min(c);
            // Next combination.
            let mut k = 0;
            loop {
                if k == sizes.len() {
                    return best;
                }
                idx[k] += 1;
                if idx[k] < sizes[k] {
                    break;
                }
                idx[k] = 0;
                k += 1;
            }
        }
    }

    #[test]
    fn with_one_alternative_each_it_is_the_plan_of_those_views() {
        use crate::roadmap::{Box3, Roadmap};
        let arena = Box3 {
            min: [0.0, 0.0, 0.0],
            max: [20.0, 20.0, 9.0],
        };
        let wall = Box3 {
            min: [8.0, 4.0, 0.0],
            max: [10.0, 16.0, 9.0],
        };
        let roadmap = Roadmap::new(arena, &[wall], 0.5, 0.5).unwrap();
        let vps: Vec<Viewpoint> = [[5.0, 6.0, 2.0], [13.0, 10.0, 3.0], [5.0, 14.0, 4.0]]
            .iter()
            .enumerate()
            .map(|(k, &p)| Viewpoint {
                position: p,
                yaw: k as f64,
                label: format!("v{k}"),
            })
            .collect();
        let (start, lim, params) = (
            ([2.0, 2.0, 2.0], 0.0),
            Limits::icuas24(),
            PlanParams::default(),
        );
        let plain = crate::plan::plan(&roadmap, start, &vps, &lim, &params).unwrap();
        let targets: Vec<Vec<Viewpoint>> = vps.iter().map(|v| vec![v.clone()]).collect();
        let chosen = plan_choosing(&roadmap, start, &targets, &lim, &params).unwrap();
        assert_eq!(chosen.order, plain.order);
        assert_eq!(chosen.viewpoints, plain.viewpoints);
        assert!((chosen.tour_cost_s - plain.tour_cost_s).abs() < 1e-9);
        assert_eq!(chosen.samples, plain.samples);
        assert_eq!(chosen.choices, vec![1, 1, 1]);
        // A nearer alternative of the middle target, round the wall's end, is taken.
        let mut two = targets.clone();
        two[1].push(Viewpoint {
            position: [11.0, 17.0, 3.0],
            ..vps[1].clone()
        });
        let better = plan_choosing(&roadmap, start, &two, &lim, &params).unwrap();
        assert!(better.tour_cost_s < plain.tour_cost_s - 0.5);
        assert_eq!(better.viewpoints[1].position, [11.0, 17.0, 3.0]);
        // No alternative: an error that says which target.
        let mut none = targets;
        none[2].clear();
        let e = plan_choosing(&roadmap, start, &none, &lim, &params).unwrap_err();
        assert!(e.to_string().contains("target 2"), "{e}");
        // The tour solved apart gives the same plan; one solved for other standard views, even
        // as many, is refused rather than flown.
        let tour = standard_tour(&roadmap, start, &vps, &lim, &params).unwrap();
        let apart = plan_choosing_from(&roadmap, start, &two, tour.clone(), &lim, &params).unwrap();
        assert_eq!(apart.samples, better.samples);
        assert_eq!(apart.viewpoints, better.viewpoints);
        let mut moved = two;
        moved[0][0].position[2] += 0.1;
        let e = plan_choosing_from(&roadmap, start, &moved, tour, &lim, &params).unwrap_err();
        assert!(e.to_string().contains("standard tour"), "{e}");
    }

    #[test]
    fn a_lifted_course_costs_its_lifted_path_bit_for_bit() {
        // The choice weighs legs along courses lifted on the fly; the tour's legs are built
        // with `lift` and `leg_time`. Both must give the same bits, on random courses with
        // repeated points, vertical moves and single segments.
        let mut rnd = xorshift(0x2545_f491_4f6c_dd1d);
        let limits = Limits::icuas24();
        for case in 0..2000 {
            let n = 2 + case % 5;
            let mut xy: Vec<[f64; 2]> = (0..n).map(|_| [rnd() * 20.0, rnd() * 20.0]).collect();
            if case % 7 == 0 {
                xy[1] = xy[0]; // a repeated point
            }
            if case % 11 == 0 {
                xy = vec![xy[0], xy[0]]; // straight up or down
            }
            let a = [xy[0][0], xy[0][1], 1.0 + rnd() * 4.0];
            let b = [xy[xy.len() - 1][0], xy[xy.len() - 1][1], 1.0 + rnd() * 4.0];
            let (ya, yb) = (rnd() * 6.0 - 3.0, rnd() * 6.0 - 3.0);
            let (time, length) =
                crate::plan::leg_time(&crate::roadmap::lift(&xy, a, b), wrap(yb - ya), &limits);
            let want = time + 1.5 * length;
            let got = lifted_cost(&Course::new(xy.clone()), (a, ya), (b, yb), &limits, 1.5);
            assert_eq!(got.to_bits(), want.to_bits(), "{xy:?} {a:?} {b:?}");
        }
    }

    #[test]
    fn choose_members_is_the_brute_force_optimum() {
        // Pseudo-random asymmetric costs over small layered graphs.
        let mut rnd = xorshift(0x9e37_79b9_7f4a_7c15);
        for case in 0..200 {
            let layers = 1 + case % 5;
            let sizes: Vec<usize> = (0..layers).map(|_| 1 + (rnd() * 4.0) as usize).collect();
            let key = |m: Member| m.map_or(0, |(k, i)| 1 + 4 * k + i);
            let table: Vec<f64> = (0..(1 + 4 * 5) * (1 + 4 * 5)).map(|_| rnd()).collect();
            let cost = |a: Member, b: Member| table[key(a) * 21 + key(b)];
            let (members, total) = choose_members(&sizes, cost);
            assert_eq!(members.len(), layers);
            assert!(members.iter().zip(&sizes).all(|(&m, &s)| m < s));
            // The members' own tour costs what is returned, and nothing is cheaper.
            let mut c = 0.0;
            let mut prev: Member = None;
            for (k, &m) in members.iter().enumerate() {
                c += cost(prev, Some((k, m)));
                prev = Some((k, m));
            }
            c += cost(prev, None);
            assert!((c - total).abs() < 1e-12, "case {case}: {c} vs {total}");
            let b = brute(&sizes, &cost);
            assert!(
                (b - total).abs() < 1e-12,
                "case {case}: brute {b}, dp {total}"
            );
        }
        // No groups: the start's own loop.
        assert_eq!(choose_members(&[], |_, _| 2.5), (Vec::new(), 2.5));
    }
}
