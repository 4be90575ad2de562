//! Times TOPP-RA on a long spline (a developer's tool; benches will measure).
#![allow(missing_docs, clippy::unwrap_used)]
use fruitcount_planner::path::{CubicSpline, GeometricPath};
use fruitcount_planner::toppra::{Limits, ToppraParams, parametrize};
use std::time::Instant;

fn main() {
    let w: Vec<Vec<f64>> = (0..20)
        .map(|i| {
            let t = i as f64;
            vec![
                7.0 + 5.0 * (t * 0.7).sin(),
                1.5 + t * 1.2,
                2.0 + 1.5 * (t * 0.3).cos(),
                0.1 * t,
            ]
        })
        .collect();
    let path = CubicSpline::new(&w).unwrap();
    let t = Instant::now();
    let prof = parametrize(&path, &Limits::icuas24(), &ToppraParams::default()).unwrap();
    println!(
        "path {:.1} (param) with {} grid points: duration {:.2} s, computed in {:.2} ms",
        path.length(),
        prof.s.len(),
        prof.duration(),
        t.elapsed().as_secs_f64() * 1e3
    );
}
