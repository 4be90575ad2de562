//! The travelling-salesman tour: from the start (node 0) through every other node once and back
//! to the start, minimising the summed costs (flight times).
//!
//! - [`held_karp`]: exact dynamic programme over subsets (Held & Karp 1962), O(2ⁿ·n²) time and
//!   O(2ⁿ·n) memory; used up to [`TspParams::exact_max`] nodes besides the start.
//! - [`local_search`]: nearest-neighbour start, full 2-opt, then a local search over each
//!   node's candidate list (its [`TspParams::neighbours`] nearest): 2-opt and Or-opt (moving a
//!   chain of 1–3 nodes, either way round, into an edge next to a candidate), driven by a
//!   queue of the nodes whose surroundings changed (don't-look bits). Then iterated local
//!   search: a random double-bridge kick, the local search from the kick's six ends, and the
//!   result taken as the tour to kick next if it is no worse than that tour by more than a
//!   threshold ([`TspParams::threshold`] × the mean edge cost at the first kick, falling
//!   linearly to 0 at the last: threshold accepting, Dueck & Scheuer 1990), the best tour seen
//!   kept besides. Sideways and slightly uphill steps let the search leave the basins of the
//!   greenhouse's symmetric layout. [`TspParams::rounds`] independent
//!   rounds of kicks start from the same first local optimum, and the best tour is kept. The
//!   random numbers come from a seeded generator and the budget is a number of kicks (not a
//!   time), so the same input and seed always give the same tour.
//! - [`two_opt`] and [`or_opt`]: the same moves by scans of the whole tour (first
//!   improvement), for the start and as references.
//!
//! 2-opt assumes symmetric costs (a reversed segment costs the same); [`solve`] checks this and
//! uses Or-opt alone otherwise.

use crate::error::{PlannerError, Result};

mod candidates;
mod matrix;

pub use matrix::CostMatrix;

/// A closed tour: `order` starts with the start node 0 and lists every node once; the return
/// to 0 is implied.
#[derive(Debug, Clone, PartialEq)]
pub struct Tour {
    /// The visiting order, starting with 0.
    pub order: Vec<usize>,
    /// Total cost, the return to the start included.
    pub cost: f64,
}

/// Cost of the closed tour `order` (which should start at 0).
pub fn tour_cost(m: &CostMatrix, order: &[usize]) -> f64 {
    if order.len() < 2 {
        return 0.0;
    }
    let mut c: f64 = order.windows(2).map(|w| m.get(w[0], w[1])).sum();
    c += m.get(order[order.len() - 1], order[0]);
    c
}

/// The parameters of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TspParams {
    /// Up to this many nodes besides the start, the tour is exact (Held–Karp).
    pub exact_max: usize,
    /// Seed of the kicks of the local search.
    pub seed: u64,
    /// Number of double-bridge kicks of each round of the iterated local search.
    pub kicks: usize,
    /// Independent rounds of kicks (each its own stream of random numbers, from the same first
    /// local optimum); the best tour over them is kept, the first on ties.
    pub rounds: usize,
    /// Candidate list length of the local search (each node's nearest).
    pub neighbours: usize,
    /// How much worse than the tour it kicked a kick's result may be and still be kicked next,
    /// in mean edge costs (the tour's cost / its nodes) at a round's first kick, falling
    /// linearly to 0 at its last (0: only results no worse are taken).
    pub threshold: f64,
}

impl Default for TspParams {
    fn default() -> Self {
        Self {
            exact_max: 15,
            seed: 0x5eed,
            kicks: 1000,
            rounds: 2,
            neighbours: 12,
            threshold: 0.3,
        }
    }
}

/// The most nodes [`held_karp`] accepts (2^20 subsets × 21 entries of f64 and u8 = ~200 MB).
pub const HELD_KARP_MAX: usize = 21;

/// The optimal tour, by Held–Karp.
///
/// # Errors
/// [`PlannerError::TooLarge`] above [`HELD_KARP_MAX`] nodes.
pub fn held_karp(m: &CostMatrix) -> Result<Tour> {
    let n = m.len();
    if n > HELD_KARP_MAX {
        return Err(PlannerError::TooLarge {
            n,
            max: HELD_KARP_MAX,
        });
    }
    if n <= 2 {
        let order: Vec<usize> = (0..n).collect();
        let cost = tour_cost(m, &order);
        return Ok(Tour { order, cost });
    }
    // Nodes 1..n are bits 0..k of the subset; dp[s * k + j] = cheapest path from 0 through
    // exactly the set s, ending at node j + 1 (bit j in s).
    let k = n - 1;
    let full = 1usize << k;
    let mut dp = vec![f64::INFINITY; full * k];
    let mut parent = vec![u8::MAX; full * k];
    for j in 0..k {
        dp[(1 << j) * k + j] = m.get(0, j + 1);
    }
    for s in 1..full {
        for j in 0..k {
            if s & (1 << j) == 0 {
                continue;
            }
            let here = dp[s * k + j];
            if !here.is_finite() {
                continue;
            }
            let mut rest = (full - 1) & !s;
            while rest != 0 {
                let t = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                let ns = s | (1 << t);
                let cand = here + m.get(j + 1, t + 1);
                if cand < dp[ns * k + t] {
                    dp[ns * k + t] = cand;
                    parent[ns * k + t] = j as u8;
                }
            }
        }
    }
    let s = full - 1;
    let (mut best, mut last) = (f64::INFINITY, 0usize);
    for j in 0..k {
        let c = dp[s * k + j] + m.get(j + 1, 0);
        if c < best {
            best = c;
            last = j;
        }
    }
    let mut order = Vec::with_capacity(n);
    let (mut s, mut j) = (s, last);
    loop {
        order.push(j + 1);
        let p = parent[s * k + j];
        s &= !(1 << j);
        if p == u8::MAX {
            break;
        }
        j = p as usize;
    }
    order.push(0);
    order.reverse();
    Ok(Tour { order, cost: best })
}

/// The nearest-neighbour tour from the start (ties to the lower index).
pub fn nearest_neighbour(m: &CostMatrix) -> Vec<usize> {
    let n = m.len();
    if n == 0 {
        return Vec::new();
    }
    let mut seen = vec![false; n];
    let mut order = vec![0];
    seen[0] = true;
    for _ in 1..n {
        let cur = order[order.len() - 1];
        let next = (0..n)
            .filter(|&j| !seen[j])
            .min_by(|&a, &b| m.get(cur, a).total_cmp(&m.get(cur, b)).then(a.cmp(&b)));
        let Some(next) = next else { break };
        seen[next] = true;
        order.push(next);
    }
    order
}

/// Improves `order` with 2-opt moves until none helps (symmetric costs). Position 0 (the start)
/// never moves. Returns whether anything changed.
pub fn two_opt(m: &CostMatrix, order: &mut [usize], neighbours: &[Vec<usize>]) -> bool {
    let n = order.len();
    if n < 4 {
        return false;
    }
    let mut pos = vec![0usize; n];
    let mut changed = false;
    loop {
        for (p, &v) in order.iter().enumerate() {
            pos[v] = p;
        }
        let mut improved = false;
        // Edge (order[i], order[i+1]) with i in 0..n, closing edge included.
        'outer: for i in 0..n {
            let a = order[i];
            let b = order[(i + 1) % n];
            for &c in &neighbours[a] {
                let j = pos[c];
                // Reverse order[i+1..=j] when i < j; edges (a, b) and (c, d) become (a, c), (b, d).
                if j <= i + 1 || j >= n {
                    continue;
                }
                let d = order[(j + 1) % n];
                let delta = m.get(a, c) + m.get(b, d) - m.get(a, b) - m.get(c, d);
                if delta < -m.tolerance() {
                    order[i + 1..=j].reverse();
                    improved = true;
                    changed = true;
                    break 'outer;
                }
            }
        }
        if !improved {
            return changed;
        }
    }
}

/// Improves `order` by moving chains of 1–3 consecutive nodes (either orientation) elsewhere,
/// taking the first improving move of each scan of every chain at every place, until no move
/// helps; each move is priced in O(1) from the edges it changes, so a scan is O(n²). Works for
/// asymmetric costs. Position 0 (the start) never moves. Returns whether anything changed.
pub fn or_opt(m: &CostMatrix, order: &mut Vec<usize>) -> bool {
    let n = order.len();
    if n < 4 {
        return false;
    }
    let mut changed = false;
    loop {
        // (delta, chain start, chain length, insert after position, reversed)
        let mut best: Option<(f64, usize, usize, usize, bool)> = None;
        'search: for len in 1..=3.min(n - 2) {
            for i in 1..=n - len {
                let (first, last) = (order[i], order[i + len - 1]);
                let prev = order[i - 1];
                let next = order[(i + len) % n];
                let removed = m.get(prev, first) + m.get(last, next) - m.get(prev, next);
                let inner: f64 = (i..i + len - 1)
                    .map(|q| m.get(order[q], order[q + 1]))
                    .sum();
                let inner_rev: f64 = (i..i + len - 1)
                    .map(|q| m.get(order[q + 1], order[q]))
                    .sum();
                for p in 0..n {
                    // Insert between order[p] and its successor in the tour without the chain.
                    if p >= i - 1 && p < i + len {
                        continue;
                    }
                    let a = order[p];
                    let b = if (p + 1) % n == i {
                        next
                    } else {
                        order[(p + 1) % n]
                    };
                    for reversed in [false, true] {
                        if reversed && len == 1 {
                            continue;
                        }
                        let (f, l, inside) = if reversed {
                            (last, first, inner_rev)
                        } else {
                            (first, last, inner)
                        };
                        let delta =
                            m.get(a, f) + m.get(l, b) - m.get(a, b) - removed + inside - inner;
                        // First improvement: take it and scan again.
                        if delta < -m.tolerance() {
                            best = Some((delta, i, len, p, reversed));
                            break 'search;
                        }
                    }
                }
            }
        }
        let Some((_, i, len, p, reversed)) = best else {
            return changed;
        };
        candidates::apply_or_move(order, i, len, p, reversed);
        changed = true;
    }
}

/// Each node's `k` nearest other nodes (by `get(i, j)`, ties to the lower index).
pub fn neighbour_lists(m: &CostMatrix, k: usize) -> Vec<Vec<usize>> {
    (0..m.len())
        .map(|i| {
            let mut v: Vec<usize> = (0..m.len()).filter(|&j| j != i).collect();
            v.sort_by(|&a, &b| m.get(i, a).total_cmp(&m.get(i, b)).then(a.cmp(&b)));
            v.truncate(k);
            v
        })
        .collect()
}

/// SplitMix64: a small, well-mixed, seedable generator (the kicks need nothing more).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Iterated local search from the nearest-neighbour tour (see the module header).
pub fn local_search(m: &CostMatrix, p: &TspParams) -> Tour {
    let n = m.len();
    let (near, symmetric, first) = first_optimum(m, p);
    let first_cost = tour_cost(m, &first);
    let (mut best, mut best_cost) = (first.clone(), first_cost);
    if n >= 8 {
        // The rounds are independent (each kick replaces the search's whole state), so they
        // run at once, each with its own search, and the best is taken in round order.
        use rayon::prelude::*;
        let rounds: Vec<(Vec<usize>, f64)> = (0..p.rounds.max(1))
            .into_par_iter()
            .map(|round| round_of_kicks(m, &near, symmetric, &first, first_cost, round, p))
            .collect();
        for (order, cost) in rounds {
            if cost < best_cost - m.tolerance() {
                (best, best_cost) = (order, cost);
            }
        }
    }
    Tour {
        cost: tour_cost(m, &best),
        order: best,
    }
}

/// The search's first local optimum: the nearest-neighbour tour, fully 2-opted when the costs
/// are symmetric (everything after only improves on it, so the result is never worse than
/// that baseline), then the candidates' descent from it; with the candidate lists and whether
/// the costs are symmetric.
fn first_optimum(m: &CostMatrix, p: &TspParams) -> (Vec<Vec<usize>>, bool, Vec<usize>) {
    let mut first = nearest_neighbour(m);
    let symmetric = m.is_symmetric();
    if symmetric {
        two_opt(m, &mut first, &neighbour_lists(m, m.len()));
    }
    let near = candidates::candidate_lists(m, p.neighbours.max(1));
    let mut search = candidates::Search::new(m, &near, symmetric, first);
    search.wake_all();
    search.descend();
    let first = std::mem::take(&mut search.order);
    (near, symmetric, first)
}

/// Round `round` of the iterated local search: its kicks from the first local optimum `first`
/// (of cost `first_cost`), with its own search and stream of random numbers; the best tour it
/// saw and its cost.
fn round_of_kicks(
    m: &CostMatrix,
    near: &[Vec<usize>],
    symmetric: bool,
    first: &[usize],
    first_cost: f64,
    round: usize,
    p: &TspParams,
) -> (Vec<usize>, f64) {
    let mut search = candidates::Search::new(m, near, symmetric, first.to_vec());
    let (mut order, mut cost) = (first.to_vec(), first_cost);
    let mut rng = SplitMix(p.seed.wrapping_add(round as u64));
    kick_and_descend(m, &mut search, &mut order, &mut cost, &mut rng, p);
    (order, cost)
}

/// `p.kicks` double-bridge kicks, each of the current tour (at first `order`) and followed by
/// the candidates' descent. A result within the falling threshold of the current tour becomes
/// the current tour; `order` and `cost` keep the best seen (the last of equals: sideways moves
/// drift across plateaus).
fn kick_and_descend(
    m: &CostMatrix,
    s: &mut candidates::Search<'_>,
    order: &mut Vec<usize>,
    cost: &mut f64,
    rng: &mut SplitMix,
    p: &TspParams,
) {
    let n = order.len();
    let kicks = p.kicks;
    let mut cand = Vec::with_capacity(n);
    let first_threshold = p.threshold.max(0.0) * *cost / n as f64;
    let (mut current, mut current_cost) = (order.clone(), *cost);
    for k in 0..kicks {
        // Double bridge on positions 1..n: A B C D → A C B D.
        let mut cuts = [
            1 + rng.below(n - 1),
            1 + rng.below(n - 1),
            1 + rng.below(n - 1),
        ];
        cuts.sort_unstable();
        let [x, y, z] = cuts;
        if x == y || y == z {
            continue;
        }
        cand.clear();
        cand.extend_from_slice(&current[..x]);
        cand.extend_from_slice(&current[y..z]);
        cand.extend_from_slice(&current[x..y]);
        cand.extend_from_slice(&current[z..]);
        s.reset(&cand);
        // The ends of the three edges the kick made.
        for q in [x, x + (z - y), z] {
            s.wake(cand[q - 1]);
            s.wake(cand[q % n]);
        }
        s.descend();
        let c = tour_cost(m, &s.order);
        let threshold = first_threshold * (1.0 - k as f64 / kicks as f64);
        if c <= current_cost + threshold + m.tolerance() {
            current_cost = c;
            current.clone_from(&s.order);
        }
        if c <= *cost + m.tolerance() {
            *cost = c;
            order.clone_from(&s.order);
        }
    }
}

/// The tour: exact up to `exact_max` nodes besides the start, else the iterated local search.
///
/// # Errors
/// Never for a valid matrix; kept for future solvers' limits.
pub fn solve(m: &CostMatrix, p: &TspParams) -> Result<Tour> {
    if m.len() <= p.exact_max.min(HELD_KARP_MAX - 1) + 1 {
        held_karp(m)
    } else {
        Ok(local_search(m, p))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The search as it was before its rounds ran at once: one search object carried from
    /// round to round.
    fn sequential(m: &CostMatrix, p: &TspParams) -> Tour {
        let (near, symmetric, first) = first_optimum(m, p);
        let mut search = candidates::Search::new(m, &near, symmetric, first.clone());
        let first_cost = tour_cost(m, &first);
        let (mut best, mut best_cost) = (first.clone(), first_cost);
        for round in 0..p.rounds.max(1) {
            let (mut order, mut cost) = (first.clone(), first_cost);
            let mut rng = SplitMix(p.seed.wrapping_add(round as u64));
            kick_and_descend(m, &mut search, &mut order, &mut cost, &mut rng, p);
            if cost < best_cost - m.tolerance() {
                (best, best_cost) = (order, cost);
            }
        }
        Tour {
            cost: tour_cost(m, &best),
            order: best,
        }
    }

    /// The rounds at once give the tour of the rounds one after the other, bit for bit, on
    /// random symmetric and asymmetric instances of 8 to 60 nodes, with one to four rounds.
    #[test]
    fn the_rounds_at_once_give_the_sequential_search_s_tour() {
        let mut next = crate::testing::xorshift(0x1234_5678_9ABC_DEF1);
        for case in 0..24 {
            let n = 8 + (next() * 53.0) as usize;
            let pts: Vec<(f64, f64)> = (0..n).map(|_| (100.0 * next(), 100.0 * next())).collect();
            let skew: Vec<f64> = (0..n * n)
                .map(|_| if case % 2 == 0 { 0.0 } else { 20.0 * next() })
                .collect();
            let m = CostMatrix::from_fn(n, |i, j| {
                (pts[i].0 - pts[j].0).hypot(pts[i].1 - pts[j].1) + skew[i * n + j]
            })
            .unwrap();
            let p = TspParams {
                rounds: 1 + case % 4,
                kicks: 150,
                exact_max: 0,
                ..TspParams::default()
            };
            let (want, got) = (sequential(&m, &p), local_search(&m, &p));
            assert_eq!(got.order, want.order, "case {case}: {n} nodes");
            assert_eq!(got.cost.to_bits(), want.cost.to_bits(), "case {case}");
        }
    }
}
