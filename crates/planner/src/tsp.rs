//! The travelling-salesman tour: from the start (node 0) through every other node once and back
//! to the start, minimising the summed costs (flight times).
//!
//! - [`held_karp`]: exact dynamic programme over subsets (Held & Karp 1962), O(2ⁿ·n²) time and
//!   O(2ⁿ·n) memory; used up to [`TspParams::exact_max`] nodes besides the start.
//! - [`local_search`]: nearest-neighbour start, then 2-opt (segment reversal, candidates from
//!   each node's `neighbours` nearest) and Or-opt (moving a chain of 1–3 nodes, either way
//!   round, to the first place that helps; a chain whose neighbours did not change is priced
//!   only against the tour's new edges, [`OrOptMemo`]) to a local optimum, then iterated local search: a random
//!   double-bridge kick, local search again, keep it if no worse (sideways moves let the search
//!   drift across plateaus of equal cost, common in the greenhouse's symmetric layout). The random numbers come from a
//!   seeded generator and the budget is a number of kicks (not a time), so the same input and
//!   seed always give the same tour.
//!
//! 2-opt assumes symmetric costs (a reversed segment costs the same); [`solve`] checks this and
//! uses Or-opt alone otherwise.

use crate::error::{PlannerError, Result};

/// A dense matrix of travel costs between nodes; node 0 is the start.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    n: usize,
    c: Vec<f64>,
}

impl CostMatrix {
    /// Wraps `n × n` row-major costs.
    ///
    /// # Errors
    /// [`PlannerError::BadCosts`] when the data is not `n²` long or a cost off the diagonal is
    /// negative or not finite.
    pub fn new(n: usize, c: Vec<f64>) -> Result<Self> {
        if c.len() != n * n {
            return Err(PlannerError::BadCosts(format!(
                "{} values for {n} nodes",
                c.len()
            )));
        }
        for i in 0..n {
            for j in 0..n {
                let v = c[i * n + j];
                if i != j && !(v.is_finite() && v >= 0.0) {
                    return Err(PlannerError::BadCosts(format!("cost {i} → {j} is {v}")));
                }
            }
        }
        Ok(Self { n, c })
    }

    /// Builds the matrix from a cost function (the diagonal is 0).
    ///
    /// # Errors
    /// As [`CostMatrix::new`].
    pub fn from_fn(n: usize, mut f: impl FnMut(usize, usize) -> f64) -> Result<Self> {
        let mut c = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    c[i * n + j] = f(i, j);
                }
            }
        }
        Self::new(n, c)
    }

    /// Number of nodes, the start included.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no node at all.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Cost from `i` to `j`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.c[i * self.n + j]
    }

    /// Whether `get(i, j) == get(j, i)` for all pairs (within a relative 1e-12).
    pub fn is_symmetric(&self) -> bool {
        (0..self.n).all(|i| {
            (i + 1..self.n).all(|j| {
                let (a, b) = (self.get(i, j), self.get(j, i));
                (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
            })
        })
    }
}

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
    /// Number of double-bridge kicks of the iterated local search.
    pub kicks: usize,
    /// Candidate list length of 2-opt (each node's nearest).
    pub neighbours: usize,
}

impl Default for TspParams {
    fn default() -> Self {
        Self {
            exact_max: 15,
            seed: 0x5eed,
            kicks: 600,
            neighbours: 10,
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
                if delta < -1e-12 {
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
/// taking the first improving move of each scan, until no move helps; each move is priced in
/// O(1) from the edges it changes. Works for
/// asymmetric costs. Position 0 (the start) never moves. Returns whether anything changed.
///
/// The moves, and so the tour, are exactly those of [`or_opt_exhaustive`], which prices every
/// chain at every place on every scan; this one remembers, per chain, which of the tour's edges
/// it was already priced against (see [`OrOptMemo`]).
pub fn or_opt(m: &CostMatrix, order: &mut Vec<usize>) -> bool {
    or_opt_with(m, order, &mut OrOptMemo::new(order.len()))
}

/// What Or-opt remembers between scans, so that a scan prices a chain only against the edges
/// that entered the tour since the chain was last found to have no improving place.
///
/// How it stays exact: a move's price is `g(s)`, where `s` depends only on the chain and on the
/// edge it is put into (never on where that edge lies in the tour), and `g` only on the chain
/// and its two neighbours; `g` is a chain of rounded additions, so it is monotone. Each
/// directed edge carries the time it last entered the tour. A chain found to have no improving
/// place at time `t` keeps `t`, its nodes and the least `s` it saw. Later, with the same nodes,
/// every edge that entered at or before `t` and is still in the tour was there at `t` and was
/// priced then; if `g` of the least `s` (with the chain's neighbours of now) does not improve,
/// none of those edges can, so only the newer edges (a log in time order) can hold an
/// improving move, and the first of them in tour order is the scan's first. Otherwise the
/// chain is priced everywhere again. Any change of the tour (a move, 2-opt, a kick, a rejected
/// kick's tour given back) is found by comparing it with the last tour seen.
#[derive(Debug, Clone)]
pub struct OrOptMemo {
    n: usize,
    now: u32,
    /// `since[a * n + b]`: when the directed edge a → b last entered the tour.
    since: Vec<u32>,
    in_tour: Vec<bool>,
    /// (time, a, b) of every edge's entry, in time order.
    log: Vec<(u32, u32, u32)>,
    /// `starts[k]`: where the entries of time `base + k` begin in the log.
    starts: Vec<usize>,
    base: u32,
    pos: Vec<usize>,
    /// Per chain, at `(len - 1) * n + first node`.
    memo: Vec<Checked>,
    seen: Vec<usize>,
}

/// What a chain was priced against when no place for it helped.
#[derive(Debug, Clone, Copy, Default)]
struct Checked {
    /// When (0: never).
    checked: u32,
    /// Its nodes, 32 bits each.
    chain: u128,
    /// The least edge part of a move's price, either way round (see `first_or_move`).
    low: f64,
    low_rev: f64,
}

impl OrOptMemo {
    /// Nothing remembered, for tours of `n` nodes.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            now: 0,
            since: vec![0; n * n],
            in_tour: vec![false; n * n],
            log: Vec::new(),
            starts: Vec::new(),
            base: 1,
            pos: vec![0; n],
            memo: vec![Checked::default(); 3 * n],
            seen: Vec::new(),
        }
    }

    /// Brings the edge times up to `order`.
    fn sync(&mut self, order: &[usize]) {
        if order.len() != self.n {
            *self = Self::new(order.len());
        }
        let n = self.n;
        if order == self.seen.as_slice() {
            return;
        }
        if self.log.len() > 16 * n {
            // Forget everything rather than let the log grow.
            self.log.clear();
            self.starts.clear();
            self.base = self.now + 1;
            for e in &mut self.memo {
                e.checked = 0;
            }
        }
        let stamp = self.now + 1;
        let start = self.log.len();
        let mut fresh = false;
        for k in 0..n {
            let (a, b) = (order[k], order[(k + 1) % n]);
            if !self.in_tour[a * n + b] {
                self.since[a * n + b] = stamp;
                self.log.push((stamp, a as u32, b as u32));
                fresh = true;
            }
        }
        let m = self.seen.len();
        for k in 0..m {
            let (a, b) = (self.seen[k], self.seen[(k + 1) % m]);
            self.in_tour[a * n + b] = false;
        }
        for k in 0..n {
            let (a, b) = (order[k], order[(k + 1) % n]);
            self.in_tour[a * n + b] = true;
            self.pos[order[k]] = k;
        }
        if fresh {
            self.now = stamp;
            self.starts.push(start);
        }
        self.seen.clear();
        self.seen.extend_from_slice(order);
    }
}

impl OrOptMemo {
    /// Where the log's entries later than time `t` begin (`t` is a chain's check time, so
    /// `base - 1 <= t <= now`).
    fn newer_than(&self, t: u32) -> usize {
        if t >= self.now {
            self.log.len()
        } else {
            self.starts
                .get((t + 1).saturating_sub(self.base) as usize)
                .copied()
                .unwrap_or(0)
        }
    }
}

/// [`or_opt`] with the memo kept by the caller, so it carries over from one call to the next
/// (the iterated local search calls it after every kick).
pub fn or_opt_with(m: &CostMatrix, order: &mut Vec<usize>, memo: &mut OrOptMemo) -> bool {
    let n = order.len();
    if n < 4 {
        return false;
    }
    let mut changed = false;
    loop {
        memo.sync(order);
        let Some((i, len, p, reversed)) = first_or_move(m, order, memo) else {
            return changed;
        };
        apply_or_move(order, i, len, p, reversed);
        changed = true;
    }
}

/// The first improving Or-opt move of a scan, as (chain start, length, insert after, reversed).
fn first_or_move(
    m: &CostMatrix,
    order: &[usize],
    memo: &mut OrOptMemo,
) -> Option<(usize, usize, usize, bool)> {
    let n = order.len();
    for len in 1..=3.min(n - 2) {
        for i in 1..=n - len {
            let (first, last) = (order[i], order[i + len - 1]);
            let prev = order[i - 1];
            let next = order[(i + len) % n];
            let chain = order[i..i + len]
                .iter()
                .enumerate()
                .fold(u128::MAX, |c, (k, &v)| {
                    c & !(0xffff_ffff << (32 * k)) | (v as u128) << (32 * k)
                });
            let removed = m.get(prev, first) + m.get(last, next) - m.get(prev, next);
            let inner: f64 = (i..i + len - 1)
                .map(|q| m.get(order[q], order[q + 1]))
                .sum();
            let inner_rev: f64 = (i..i + len - 1)
                .map(|q| m.get(order[q + 1], order[q]))
                .sum();
            // A move's price is `g(s)`, with `s` the part that depends on the edge a → b: the
            // same sums, in the same order, as the exhaustive scan's. Each rounded operation
            // is monotone, so `g(s) >= g(s_min)` for every edge with `s >= s_min`.
            let edge = |a: usize, b: usize| -> (f64, f64) {
                let ab = m.get(a, b);
                let s = m.get(a, first) + m.get(last, b) - ab;
                let s_rev = if len > 1 {
                    m.get(a, last) + m.get(first, b) - ab
                } else {
                    f64::INFINITY
                };
                (s, s_rev)
            };
            let improves = |s: f64| s - removed + inner - inner < -1e-12;
            let improves_rev = |s: f64| s - removed + inner_rev - inner < -1e-12;
            let excluded = |p: usize| p >= i - 1 && p < i + len;
            let key = (len - 1) * n + first;
            let known = memo.memo[key];
            let newer = memo.newer_than(known.checked);
            let (mut low, mut low_rev) = (f64::INFINITY, f64::INFINITY);
            let mut found = None;
            if known.checked != 0
                && known.chain == chain
                && memo.log.len() - newer <= n / 2
                && !improves(known.low)
                && !improves_rev(known.low_rev)
            {
                // No edge priced then can help now, whatever the chain's new neighbours:
                // only the edges that entered since, the first of them in tour order.
                (low, low_rev) = (known.low, known.low_rev);
                let mut best: Option<(usize, bool)> = None;
                for &(t, a, b) in &memo.log[newer..] {
                    let (a, b) = (a as usize, b as usize);
                    if memo.since[a * n + b] != t || !memo.in_tour[a * n + b] {
                        continue;
                    }
                    let p = memo.pos[a];
                    if excluded(p) {
                        continue;
                    }
                    let (s, s_rev) = edge(a, b);
                    (low, low_rev) = (low.min(s), low_rev.min(s_rev));
                    if best.is_some_and(|(q, _)| q < p) {
                        continue;
                    }
                    if improves(s) {
                        best = Some((p, false));
                    } else if improves_rev(s_rev) {
                        best = Some((p, true));
                    }
                }
                found = best;
            } else {
                for p in (0..n).filter(|&p| !excluded(p)) {
                    let b = if p + 1 == n { order[0] } else { order[p + 1] };
                    let (s, s_rev) = edge(order[p], b);
                    if improves(s) {
                        found = Some((p, false));
                        break;
                    }
                    if improves_rev(s_rev) {
                        found = Some((p, true));
                        break;
                    }
                    (low, low_rev) = (low.min(s), low_rev.min(s_rev));
                }
            }
            if let Some((p, reversed)) = found {
                return Some((i, len, p, reversed));
            }
            memo.memo[key] = Checked {
                checked: memo.now,
                chain,
                low,
                low_rev,
            };
        }
    }
    None
}

/// Moves the chain `order[i..i + len]` (reversed or not) to after position `p` of the order.
fn apply_or_move(order: &mut Vec<usize>, i: usize, len: usize, p: usize, reversed: bool) {
    let mut chain: Vec<usize> = order.drain(i..i + len).collect();
    if reversed {
        chain.reverse();
    }
    // Position p in the old order; after the drain, positions beyond the chain shift.
    let at = if p < i { p + 1 } else { p + 1 - len };
    order.splice(at..at, chain);
}

/// Or-opt by exhaustive scans: every chain priced at every place on every scan. The reference
/// [`or_opt`] is tested against (the same moves, so the same tours); O(n²) per scan.
pub fn or_opt_exhaustive(m: &CostMatrix, order: &mut Vec<usize>) -> bool {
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
                        if delta < -1e-12 {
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
        apply_or_move(order, i, len, p, reversed);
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

/// The Or-opt a search uses: the fast one or the exhaustive reference.
type OrOpt<'a> = dyn FnMut(&CostMatrix, &mut Vec<usize>) -> bool + 'a;

fn descend(
    m: &CostMatrix,
    order: &mut Vec<usize>,
    neighbours: &[Vec<usize>],
    symmetric: bool,
    or_opt: &mut OrOpt<'_>,
) {
    loop {
        let a = symmetric && two_opt(m, order, neighbours);
        let b = or_opt(m, order);
        if !a && !b {
            return;
        }
    }
}

/// Iterated local search from the nearest-neighbour tour (see the module header).
pub fn local_search(m: &CostMatrix, p: &TspParams) -> Tour {
    let mut memo = OrOptMemo::new(m.len());
    search(m, p, &mut |m, order| or_opt_with(m, order, &mut memo))
}

/// [`local_search`] with [`or_opt_exhaustive`]: the reference it is tested against (the same
/// tour, found slower).
pub fn local_search_exhaustive(m: &CostMatrix, p: &TspParams) -> Tour {
    search(m, p, &mut or_opt_exhaustive)
}

fn search(m: &CostMatrix, p: &TspParams, or_opt: &mut OrOpt<'_>) -> Tour {
    let n = m.len();
    let mut order = nearest_neighbour(m);
    let neighbours = neighbour_lists(m, p.neighbours.max(1));
    let symmetric = m.is_symmetric();
    // First the plain nearest-neighbour + full 2-opt tour; everything after only improves on
    // it, so the result is never worse than that baseline.
    if symmetric {
        two_opt(m, &mut order, &neighbour_lists(m, n));
    }
    descend(m, &mut order, &neighbours, symmetric, or_opt);
    let mut best_cost = tour_cost(m, &order);
    if n >= 8 {
        let mut rng = SplitMix(p.seed);
        for _ in 0..p.kicks {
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
            let mut cand = Vec::with_capacity(n);
            cand.extend_from_slice(&order[..x]);
            cand.extend_from_slice(&order[y..z]);
            cand.extend_from_slice(&order[x..y]);
            cand.extend_from_slice(&order[z..]);
            descend(m, &mut cand, &neighbours, symmetric, or_opt);
            let c = tour_cost(m, &cand);
            // Equal is accepted too: drifting across plateaus finds better tours.
            if c <= best_cost + 1e-12 {
                best_cost = c;
                order = cand;
            }
        }
    }
    Tour {
        cost: tour_cost(m, &order),
        order,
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
