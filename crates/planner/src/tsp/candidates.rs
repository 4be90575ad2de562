//! The local search of [`super::local_search`]: 2-opt and Or-opt moves drawn from each node's
//! candidate list (its nearest nodes), driven by a queue of nodes whose surroundings changed
//! (Bentley's "don't-look bits", 1992).
//!
//! # How it works
//!
//! 1. A node in the queue is *looked at*: every move that adds an edge from it to one of its
//!    candidates is priced in O(1) from the edges it changes, and the best improving one is made.
//!    - 2-opt (symmetric costs only): the edge to its successor (or predecessor) and the edge
//!      that leaves (or enters) the candidate are replaced by the edge to the candidate and the
//!      edge between their other ends; candidates are scanned only while the new edge is shorter
//!      than the one it replaces (the neighbour-list rule: an improving 2-opt move has such an
//!      edge at one of its four ends, and each end is looked at).
//!    - Or-opt: a chain of 1–3 nodes that begins or ends at the node is moved, either way
//!      round, into an edge that touches one of the chain's ends' candidates; candidates are
//!      scanned only while they are nearer than what taking the chain out saves (a heuristic
//!      cut: without the triangle inequality a farther one could still help).
//! 2. The ends of every edge a move adds or removes go back into the queue; a node whose look
//!    finds nothing leaves it (its bit is set: nothing near it changed).
//! 3. The search ends when the queue is empty. After a double-bridge kick only the six ends of
//!    the three edges it changed are queued, so a kick costs a few dozen looks rather than a
//!    scan of the whole tour.
//!
//! Position 0 (the start) never moves: reversals and chains stay within positions 1..n.

use super::matrix::CostMatrix;
use std::collections::VecDeque;

/// A tour under local search: the order, each node's position, and the queue of nodes to look
/// at.
pub(super) struct Search<'a> {
    m: &'a CostMatrix,
    /// Each node's candidates, nearest first (by the smaller of the two ways for asymmetric
    /// costs).
    near: &'a [Vec<usize>],
    symmetric: bool,
    pub(super) order: Vec<usize>,
    pos: Vec<usize>,
    queue: VecDeque<usize>,
    queued: Vec<bool>,
}

/// A move found by a look: what to do, and its price (< 0).
#[derive(Debug, Clone, Copy)]
enum Move {
    /// Reverse `order[i + 1..=j]` (i < j).
    TwoOpt { i: usize, j: usize },
    /// Move `order[i..i + len]` (reversed or not) into the edge that leaves position `p`.
    OrOpt {
        i: usize,
        len: usize,
        p: usize,
        reversed: bool,
    },
}

impl<'a> Search<'a> {
    pub(super) fn new(
        m: &'a CostMatrix,
        near: &'a [Vec<usize>],
        symmetric: bool,
        order: Vec<usize>,
    ) -> Self {
        let n = order.len();
        let mut s = Self {
            m,
            near,
            symmetric,
            order,
            pos: vec![0; n],
            queue: VecDeque::with_capacity(n),
            queued: vec![false; n],
        };
        s.reposition();
        s
    }

    /// Replaces the tour (positions recomputed, queue emptied).
    pub(super) fn reset(&mut self, order: &[usize]) {
        self.order.clear();
        self.order.extend_from_slice(order);
        self.reposition();
        while let Some(v) = self.queue.pop_front() {
            self.queued[v] = false;
        }
    }

    fn reposition(&mut self) {
        for (p, &v) in self.order.iter().enumerate() {
            self.pos[v] = p;
        }
    }

    /// Queues node `v` to be looked at (once).
    pub(super) fn wake(&mut self, v: usize) {
        if !std::mem::replace(&mut self.queued[v], true) {
            self.queue.push_back(v);
        }
    }

    /// Queues every node.
    pub(super) fn wake_all(&mut self) {
        for v in 0..self.order.len() {
            self.wake(v);
        }
    }

    fn succ(&self, v: usize) -> usize {
        let p = self.pos[v] + 1;
        if p == self.order.len() {
            self.order[0]
        } else {
            self.order[p]
        }
    }

    fn pred(&self, v: usize) -> usize {
        let p = self.pos[v];
        if p == 0 {
            self.order[self.order.len() - 1]
        } else {
            self.order[p - 1]
        }
    }

    /// Looks at queued nodes until none is left: a local optimum for the moves of step 1.
    pub(super) fn descend(&mut self) {
        while self.step().is_some() {}
    }

    /// Looks at the next queued node and makes its best improving move. `None` when the queue
    /// is empty; else the move's price (the change of the tour's cost), 0 when none helped.
    fn step(&mut self) -> Option<f64> {
        if self.order.len() < 5 {
            // Nothing to move: every chain or reversal leaves the same cycle.
            while let Some(v) = self.queue.pop_front() {
                self.queued[v] = false;
            }
            return None;
        }
        let v = self.queue.pop_front()?;
        self.queued[v] = false;
        let mut best: Option<(f64, Move)> = None;
        if self.symmetric {
            self.look_two_opt(v, &mut best);
        }
        self.look_or_opt(v, &mut best);
        let Some((price, mv)) = best else {
            return Some(0.0);
        };
        self.apply(mv);
        self.wake(v);
        Some(price)
    }

    fn look_two_opt(&self, a: usize, best: &mut Option<(f64, Move)>) {
        let m = self.m;
        let n = self.order.len();
        for forward in [true, false] {
            // The edge a–b to replace, and for each candidate c the edge c–d on the same side.
            let b = if forward { self.succ(a) } else { self.pred(a) };
            let ab = m.get(a, b);
            for &c in &self.near[a] {
                let ac = m.get(a, c);
                if ac >= ab {
                    break;
                }
                let d = if forward { self.succ(c) } else { self.pred(c) };
                if c == b || d == a {
                    continue;
                }
                let delta = ac + m.get(b, d) - ab - m.get(c, d);
                if delta < -self.m.tolerance() && best.is_none_or(|(x, _)| delta < x) {
                    // Edges leave positions e1 and e2; reversing between them makes the move.
                    let (e1, e2) = if forward {
                        (self.pos[a], self.pos[c])
                    } else {
                        (self.pos[b], self.pos[d])
                    };
                    let (i, j) = (e1.min(e2), e1.max(e2));
                    debug_assert!(j < n);
                    *best = Some((delta, Move::TwoOpt { i, j }));
                }
            }
        }
    }

    fn look_or_opt(&self, v: usize, best: &mut Option<(f64, Move)>) {
        let n = self.order.len();
        let pv = self.pos[v];
        for len in 1..=3usize.min(n - 2) {
            // The chains of `len` nodes with `v` at one end: starting at v, or ending at it.
            let starts = [Some(pv), pv.checked_sub(len - 1)];
            for (k, start) in starts.into_iter().enumerate() {
                if len == 1 && k == 1 {
                    break;
                }
                let Some(i) = start else { continue };
                if i == 0 || i + len > n {
                    continue;
                }
                self.price_chain(i, len, best);
            }
        }
    }

    /// The best improving place for the chain `order[i..i + len]` among the edges that touch
    /// its ends' candidates.
    fn price_chain(&self, i: usize, len: usize, best: &mut Option<(f64, Move)>) {
        let m = self.m;
        let n = self.order.len();
        let o = &self.order;
        let (first, last) = (o[i], o[i + len - 1]);
        let prev = o[i - 1];
        let next = if i + len == n { o[0] } else { o[i + len] };
        let removed = m.get(prev, first) + m.get(last, next) - m.get(prev, next);
        let (mut inner, mut inner_rev) = (0.0, 0.0);
        for q in i..i + len - 1 {
            inner += m.get(o[q], o[q + 1]);
            inner_rev += m.get(o[q + 1], o[q]);
        }
        let mut consider = |p: usize| {
            // The edge leaving position p; it must not touch the chain.
            if p + 1 >= i && p < i + len {
                return;
            }
            let x = o[p];
            let y = if p + 1 == n { o[0] } else { o[p + 1] };
            let xy = m.get(x, y);
            let delta = m.get(x, first) + m.get(last, y) - xy - removed;
            if delta < -self.m.tolerance() && best.is_none_or(|(b, _)| delta < b) {
                *best = Some((
                    delta,
                    Move::OrOpt {
                        i,
                        len,
                        p,
                        reversed: false,
                    },
                ));
            }
            if len > 1 {
                let delta = m.get(x, last) + m.get(first, y) - xy - removed + inner_rev - inner;
                if delta < -self.m.tolerance() && best.is_none_or(|(b, _)| delta < b) {
                    *best = Some((
                        delta,
                        Move::OrOpt {
                            i,
                            len,
                            p,
                            reversed: true,
                        },
                    ));
                }
            }
        };
        let ends: &[usize] = if len == 1 {
            &[first][..]
        } else {
            &[first, last]
        };
        for &e in ends {
            for &c in &self.near[e] {
                // An edge to the candidate as long as what removing the chain saves: the
                // candidates beyond are farther still.
                if m.get(e, c).min(m.get(c, e)) >= removed {
                    break;
                }
                let pc = self.pos[c];
                // The edges leaving c and entering it.
                consider(pc);
                consider(if pc == 0 { n - 1 } else { pc - 1 });
            }
        }
    }

    fn apply(&mut self, mv: Move) {
        let n = self.order.len();
        let at = |o: &[usize], p: usize| o[p % n];
        // The ends of every edge the move removes or adds.
        let mut woken = [usize::MAX; 6];
        match mv {
            Move::TwoOpt { i, j } => {
                let o = &self.order;
                woken[..4].copy_from_slice(&[o[i], at(o, i + 1), o[j], at(o, j + 1)]);
                self.order[i + 1..=j].reverse();
                for p in i + 1..=j {
                    self.pos[self.order[p]] = p;
                }
            }
            Move::OrOpt {
                i,
                len,
                p,
                reversed,
            } => {
                let o = &self.order;
                woken = [
                    o[i - 1],
                    o[i],
                    o[i + len - 1],
                    at(o, i + len),
                    o[p],
                    at(o, p + 1),
                ];
                apply_or_move(&mut self.order, i, len, p, reversed);
                let (lo, hi) = (i.min(p), (i + len).max(p + 1));
                for q in lo..=hi.min(n - 1) {
                    self.pos[self.order[q]] = q;
                }
            }
        }
        for v in woken {
            if v != usize::MAX {
                self.wake(v);
            }
        }
    }
}

/// Moves the chain `order[i..i + len]` (reversed or not) to after position `p` of the order.
pub(super) fn apply_or_move(
    order: &mut Vec<usize>,
    i: usize,
    len: usize,
    p: usize,
    reversed: bool,
) {
    let mut chain: Vec<usize> = order.drain(i..i + len).collect();
    if reversed {
        chain.reverse();
    }
    // Position p in the old order; after the drain, positions beyond the chain shift.
    let at = if p < i { p + 1 } else { p + 1 - len };
    order.splice(at..at, chain);
}

/// Each node's `k` nearest other nodes by the smaller of the two ways (ties to the lower
/// index): the candidate lists.
pub(super) fn candidate_lists(m: &CostMatrix, k: usize) -> Vec<Vec<usize>> {
    let n = m.len();
    let d = |i: usize, j: usize| m.get(i, j).min(m.get(j, i));
    (0..n)
        .map(|i| {
            let mut v: Vec<usize> = (0..n).filter(|&j| j != i).collect();
            v.sort_by(|&a, &b| d(i, a).total_cmp(&d(i, b)).then(a.cmp(&b)));
            v.truncate(k);
            v
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::tsp::{tour_cost, two_opt};

    /// Costs of three kinds: points in the plane (metric, symmetric), small integers (many
    /// ties; asymmetric), and those made symmetric.
    fn instance(kind: u64, n: usize, seed: u64) -> CostMatrix {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        match kind % 3 {
            0 => {
                let p: Vec<(f64, f64)> = (0..n)
                    .map(|_| ((next() % 1000) as f64, (next() % 1000) as f64))
                    .collect();
                CostMatrix::from_fn(n, |i, j| (p[i].0 - p[j].0).hypot(p[i].1 - p[j].1)).unwrap()
            }
            1 => CostMatrix::from_fn(n, |_, _| (next() % 6) as f64).unwrap(),
            _ => {
                let c: Vec<f64> = (0..n * n).map(|_| (next() % 6) as f64).collect();
                CostMatrix::from_fn(n, |i, j| c[i.min(j) * n + i.max(j)]).unwrap()
            }
        }
    }

    fn shuffled(n: usize, seed: u64) -> Vec<usize> {
        let mut order: Vec<usize> = (0..n).collect();
        let mut s = seed | 1;
        for k in (2..n).rev() {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            order.swap(k, 1 + (s >> 33) as usize % k);
        }
        order
    }

    /// Every move changes the tour's true cost (summed again from scratch) by exactly its
    /// price, keeps the start at position 0 and the positions right; the descent ends with an
    /// empty queue.
    #[test]
    fn every_move_changes_the_tour_by_its_price() {
        let mut moves = 0;
        for case in 0..300u64 {
            let n = 4 + (case % 37) as usize;
            let m = instance(case, n, case);
            let near = candidate_lists(&m, 1 + (case % 12) as usize);
            let symmetric = m.is_symmetric();
            let mut s = Search::new(&m, &near, symmetric, shuffled(n, case ^ 0xabc));
            s.wake_all();
            let mut before = tour_cost(&m, &s.order);
            while let Some(price) = s.step() {
                let after = tour_cost(&m, &s.order);
                assert!(price <= 0.0, "case {case}: a move of price {price}");
                assert!(
                    (after - before - price).abs() < 1e-9,
                    "case {case}: cost {before} -> {after}, price {price}"
                );
                assert_eq!(s.order[0], 0);
                let mut seen = vec![false; n];
                for (p, &v) in s.order.iter().enumerate() {
                    assert_eq!(s.pos[v], p, "case {case}: position of {v}");
                    assert!(!std::mem::replace(&mut seen[v], true));
                }
                moves += usize::from(price < 0.0);
                before = after;
            }
            assert!(s.queue.is_empty() && s.queued.iter().all(|q| !q));
        }
        assert!(moves > 1000, "only {moves} moves were made");
    }

    /// With every node a candidate, a tour at which no node's look finds a move has no
    /// improving 2-opt move on symmetric costs: the neighbour-list rule misses none (an
    /// improving move has a new edge shorter than the old edge at one of its four ends). The
    /// queue alone does not promise this: a node looked at before one of the move's edges
    /// entered is not looked at again unless that edge touches it.
    #[test]
    fn with_full_lists_no_two_opt_move_is_left() {
        for case in 0..200u64 {
            let n = 5 + (case % 40) as usize;
            let kind = if case % 2 == 0 { 0 } else { 2 };
            let m = instance(kind, n, case);
            let near = candidate_lists(&m, n - 1);
            let mut s = Search::new(&m, &near, true, shuffled(n, case));
            loop {
                s.wake_all();
                let mut moved = false;
                while let Some(price) = s.step() {
                    moved |= price < 0.0;
                }
                if !moved {
                    break;
                }
            }
            let mut order = s.order.clone();
            let full = crate::tsp::neighbour_lists(&m, n);
            assert!(
                !two_opt(&m, &mut order, &full),
                "case {case}: the scan improved {:?} to {order:?}",
                s.order
            );
        }
    }
}
