//! Times the TSP solvers on random Euclidean instances (a developer's tool; the benches measure).
#![allow(missing_docs, clippy::unwrap_used)]
use fruitcount_planner::tsp::{self, CostMatrix, TspParams};
use std::time::Instant;

fn main() {
    for (n, seed) in [(16usize, 1u64), (55, 2), (55, 3)] {
        let mut s = seed | 1;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 10_000) as f64 / 100.0
        };
        let p: Vec<(f64, f64)> = (0..n).map(|_| (next(), next())).collect();
        let m = CostMatrix::from_fn(n, |i, j| {
            ((p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2)).sqrt()
        })
        .unwrap();
        let t = Instant::now();
        let tour = tsp::solve(&m, &TspParams::default()).unwrap();
        println!(
            "n = {n}: cost {:.3} in {:.2} ms",
            tour.cost,
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}
