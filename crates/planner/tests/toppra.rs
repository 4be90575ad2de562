//! TOPP-RA against the analytic bang-bang optimum on straight lines, and dense (1 kHz) checks of
//! every limit on random splines.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_planner::path::{CubicSpline, GeometricPath, Line};
use fruitcount_planner::toppra::{Limits, Profile, ToppraParams, parametrize};
use proptest::prelude::*;

/// Rest-to-rest time along a straight line of length `l` under speed `v` and acceleration `a`.
fn bang_bang(l: f64, v: f64, a: f64) -> f64 {
    if l >= v * v / a {
        l / v + v / a
    } else {
        2.0 * (l / a).sqrt()
    }
}

/// The largest violation, relative to the limit, over samples every `dt` seconds.
fn worst_violation(
    path: &dyn GeometricPath,
    prof: &Profile,
    lim: &Limits,
    dt: f64,
) -> (f64, String) {
    let d = path.dim();
    let (mut p, mut dp, mut ddp) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
    let mut worst = (0.0f64, String::new());
    let steps = (prof.duration() / dt).ceil() as usize;
    for k in 0..=steps {
        let t = (k as f64 * dt).min(prof.duration());
        let (s, sd, sdd) = prof.at(t);
        path.eval(s, &mut p, &mut dp, &mut ddp);
        for j in 0..d {
            let v = (dp[j] * sd).abs() / lim.velocity[j];
            let a = (dp[j] * sdd + ddp[j] * sd * sd).abs() / lim.acceleration[j];
            if v - 1.0 > worst.0 {
                worst = (v - 1.0, format!("velocity of coordinate {j} at t = {t:.3}"));
            }
            if a - 1.0 > worst.0 {
                worst = (
                    a - 1.0,
                    format!("acceleration of coordinate {j} at t = {t:.3}"),
                );
            }
        }
    }
    worst
}

#[test]
fn straight_lines_match_the_bang_bang_optimum() {
    let lim = Limits::icuas24();
    let p = ToppraParams::default();
    for (from, to, v, a) in [
        ([0.0, 0.0, 2.0, 0.0], [10.0, 0.0, 2.0, 0.0], 5.0, 1.5), // triangular, x
        ([0.0, 0.0, 2.0, 0.0], [0.0, 40.0, 2.0, 0.0], 5.0, 1.5), // trapezoidal, y
        ([1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 7.0, 0.0], 5.0, 1.0),  // z has its own limit
        ([0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 2.0, 3.0], 2.5, 1.5),  // yaw only
    ] {
        let line = Line::new(&from, &to).unwrap();
        let prof = parametrize(&line, &lim, &p).unwrap();
        let want = bang_bang(line.length(), v, a);
        let got = prof.duration();
        assert!(
            (got - want).abs() / want < 0.005,
            "{from:?} → {to:?}: {got:.4} s vs analytic {want:.4} s"
        );
        assert_eq!(prof.sd[0], 0.0);
        assert_eq!(*prof.sd.last().unwrap(), 0.0);
    }
    // A diagonal in x–y: each axis carries cos 45° of the motion, so the limits stretch by √2.
    let line = Line::new(&[0.0, 0.0, 2.0, 0.0], &[20.0, 20.0, 2.0, 0.0]).unwrap();
    let want = bang_bang(line.length(), 5.0 * 2f64.sqrt(), 1.5 * 2f64.sqrt());
    let got = parametrize(&line, &lim, &p).unwrap().duration();
    assert!((got - want).abs() / want < 0.005, "{got} vs {want}");
}

fn spline_strategy() -> impl Strategy<Value = Vec<Vec<f64>>> {
    proptest::collection::vec(
        (0.0..20.0f64, 0.0..27.0f64, 1.0..8.0f64, -3.0..3.0f64),
        2..7,
    )
    .prop_filter_map("consecutive waypoints apart", |pts| {
        let w: Vec<Vec<f64>> = pts
            .iter()
            .map(|&(x, y, z, yaw)| vec![x, y, z, yaw])
            .collect();
        w.windows(2)
            .all(|p| {
                ((p[1][0] - p[0][0]).powi(2)
                    + (p[1][1] - p[0][1]).powi(2)
                    + (p[1][2] - p[0][2]).powi(2))
                .sqrt()
                    > 0.5
            })
            .then_some(w)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn dense_sampling_respects_every_limit_within_one_percent(w in spline_strategy()) {
        let path = CubicSpline::new(&w).unwrap();
        let lim = Limits::icuas24();
        let prof = parametrize(&path, &lim, &ToppraParams::default()).unwrap();
        let (worst, where_) = worst_violation(&path, &prof, &lim, 1e-3);
        prop_assert!(worst <= 0.01, "{:.2} % over at {where_}", worst * 100.0);
        prop_assert_eq!(prof.sd[0], 0.0);
        prop_assert_eq!(*prof.sd.last().unwrap(), 0.0);
        prop_assert!(prof.t.windows(2).all(|t| t[1] > t[0]));
    }
}

#[test]
fn spline_passes_through_its_waypoints() {
    let w = vec![
        vec![0.0, 0.0, 1.0],
        vec![3.0, 1.0, 2.0],
        vec![5.0, 4.0, 2.0],
        vec![9.0, 4.0, 3.0],
    ];
    let path = CubicSpline::new(&w).unwrap();
    let (mut p, mut dp, mut ddp) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 3]);
    for (k, wp) in path.knots().iter().zip(&w) {
        path.eval(*k, &mut p, &mut dp, &mut ddp);
        for i in 0..3 {
            assert!((p[i] - wp[i]).abs() < 1e-9);
        }
    }
    // Natural ends: no curvature at either end.
    path.eval(0.0, &mut p, &mut dp, &mut ddp);
    assert!(ddp.iter().all(|v| v.abs() < 1e-9));
    // First derivative by finite differences.
    let s = 4.0;
    let h = 1e-6;
    let (mut a, mut b) = (vec![0.0; 3], vec![0.0; 3]);
    path.eval(s - h, &mut a, &mut dp, &mut ddp);
    path.eval(s + h, &mut b, &mut dp, &mut ddp);
    path.eval(s, &mut p, &mut dp, &mut ddp);
    for i in 0..3 {
        assert!(((b[i] - a[i]) / (2.0 * h) - dp[i]).abs() < 1e-6);
    }
}

#[test]
fn bad_limits_and_paths() {
    let line = Line::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0, 1.0, 0.0]).unwrap();
    let zero = Limits {
        velocity: vec![5.0, 5.0, 0.0, 2.5],
        acceleration: vec![1.5; 4],
    };
    assert!(
        parametrize(&line, &zero, &ToppraParams::default())
            .unwrap_err()
            .to_string()
            .contains("positive")
    );
    let short = Limits {
        velocity: vec![5.0; 3],
        acceleration: vec![1.5; 3],
    };
    assert!(
        parametrize(&line, &short, &ToppraParams::default())
            .unwrap_err()
            .to_string()
            .contains("4-coordinate")
    );
    assert!(Line::new(&[1.0, 2.0], &[1.0, 2.0]).is_err());
    assert!(CubicSpline::new(&[vec![0.0, 0.0, 0.0]]).is_err());
    assert!(CubicSpline::new(&[vec![0.0, 0.0, 0.0], vec![0.0, 0.0, 0.0]]).is_err());
}

/// A circle of radius `r` in the x–y plane at height 2, `turns` times round, by arc length.
struct Circle {
    r: f64,
    turns: f64,
}

impl GeometricPath for Circle {
    fn dim(&self) -> usize {
        2
    }

    fn length(&self) -> f64 {
        std::f64::consts::TAU * self.r * self.turns
    }

    fn eval(&self, s: f64, p: &mut [f64], dp: &mut [f64], ddp: &mut [f64]) {
        let th = s / self.r;
        p[0] = self.r * th.cos();
        p[1] = self.r * th.sin();
        dp[0] = -th.sin();
        dp[1] = th.cos();
        ddp[0] = -th.cos() / self.r;
        ddp[1] = -th.sin() / self.r;
    }
}

#[test]
fn circles_reach_the_centripetal_bound_and_keep_the_limits() {
    let lim = Limits {
        velocity: vec![5.0, 5.0],
        acceleration: vec![1.5, 1.5],
    };
    let circle = Circle { r: 3.0, turns: 3.0 };
    let p = ToppraParams::default();
    let prof = parametrize(&circle, &lim, &p).unwrap();
    let (worst, at) = worst_violation(&circle, &prof, &lim, 1e-3);
    assert!(worst <= 0.01, "{:.2} % over at {at}", worst * 100.0);
    // Where the path runs along y (θ = 0, π), the x acceleration is purely centripetal, so the
    // speed there is at most √(a·r) — the analytic bound — and the optimum reaches it once
    // under way (the grid's limits are scaled by `safety`).
    let bound = (1.5 * p.safety * 3.0f64).sqrt();
    let crossings: Vec<f64> = (1..6)
        .map(|k| {
            let s = k as f64 * std::f64::consts::PI * 3.0;
            let i = prof.s.partition_point(|&x| x < s);
            prof.sd[i]
        })
        .collect();
    assert!(
        crossings.iter().all(|&v| v <= bound * 1.01),
        "{crossings:?} vs {bound}"
    );
    assert!(
        crossings[1..4].iter().all(|&v| v >= bound * 0.995),
        "{crossings:?} vs {bound}"
    );
    // The duration has converged: a grid ten times finer changes it by less than 0.5 %.
    let fine = parametrize(
        &circle,
        &lim,
        &ToppraParams {
            max_step: p.max_step / 10.0,
            ..p
        },
    )
    .unwrap();
    let rel = (prof.duration() - fine.duration()).abs() / fine.duration();
    assert!(rel < 0.005, "{} vs {}", prof.duration(), fine.duration());
}

/// The rows of one TOPP-RA interval as the solver builds them: the limits at both ends of a
/// grid step of a path with derivatives `dp0, ddp0` and `dp1, ddp1`, and the next set.
fn interval_rows(
    dp: [[f64; 4]; 2],
    ddp: [[f64; 4]; 2],
    delta: f64,
    next: (f64, f64),
) -> Vec<fruitcount_planner::toppra::Row> {
    use fruitcount_planner::toppra::Row;
    let lim = Limits::icuas24();
    let mut rows = Vec::new();
    for end in 0..2 {
        let shift = if end == 1 { 2.0 * delta } else { 0.0 };
        for j in 0..4 {
            let (v, a) = (lim.velocity[j] * 0.98, lim.acceleration[j] * 0.98);
            let (p, pp) = (dp[end][j], ddp[end][j]);
            if p.abs() > 1e-12 {
                rows.push(Row {
                    a: shift * p * p,
                    b: p * p,
                    c: v * v,
                });
            }
            rows.push(Row {
                a: p + shift * pp,
                b: pp,
                c: a,
            });
            rows.push(Row {
                a: -p - shift * pp,
                b: -pp,
                c: a,
            });
        }
        rows.push(Row {
            a: -shift,
            b: -1.0,
            c: 0.0,
        });
        rows.push(Row {
            a: shift,
            b: 1.0,
            c: 1e8,
        });
    }
    rows.push(Row {
        a: 2.0 * delta,
        b: 1.0,
        c: next.1,
    });
    rows.push(Row {
        a: -2.0 * delta,
        b: -1.0,
        c: -next.0,
    });
    rows
}

proptest! {
    /// The O(m) Newton search over the concave feasibility function finds the same range of x
    /// as enumerating every vertex of the polygon, on the rows TOPP-RA builds and on random ones.
    #[test]
    fn x_range_equals_vertex_enumeration(
        dp in prop::array::uniform2(prop::array::uniform4(-2.0f64..2.0)),
        ddp in prop::array::uniform2(prop::array::uniform4(-6.0f64..6.0)),
        delta in 0.001f64..0.05,
        next in (0.0f64..30.0, 0.0f64..30.0),
        random in prop::collection::vec((-3.0f64..3.0, -3.0f64..3.0, -5.0f64..20.0), 0..24),
    ) {
        use fruitcount_planner::toppra::{Row, x_range, x_range_by_vertices};
        let next = (next.0.min(next.1), next.0.max(next.1));
        let mut sets = vec![interval_rows(dp, ddp, delta, next)];
        let mut other: Vec<Row> = random.iter().map(|&(a, b, c)| Row { a, b, c }).collect();
        // Bounds on u and x, as every TOPP-RA interval has (the next set's rows and the cap),
        // so that the polygon has vertices for the enumeration to find.
        other.extend([Row { a: 1.0, b: 0.0, c: 1e3 }, Row { a: -1.0, b: 0.0, c: 1e3 }, Row { a: 0.0, b: 1.0, c: 1e8 }]);
        sets.push(other);
        for rows in sets {
            let (fast, brute) = (x_range(&rows), x_range_by_vertices(&rows));
            match (fast, brute) {
                (Some(f), Some(b)) => {
                    let tol = |v: f64| 1e-7 * (1.0 + v.abs());
                    prop_assert!((f.0 - b.0).abs() <= tol(b.0) && (f.1 - b.1).abs() <= tol(b.1), "{f:?} vs {b:?}");
                }
                (None, None) => {}
                // A range that is empty but for the tolerance may fall on either side.
                (Some(f), None) | (None, Some(f)) => prop_assert!((f.1 - f.0).abs() <= 1e-6 * (1.0 + f.1.abs()), "{fast:?} vs {brute:?}"),
            }
        }
    }
}

#[test]
fn a_long_mission_path_is_parametrized_within_the_limits() {
    // A regression: the Newton search once accepted points outside the controllable sets on
    // this 18-bed path (its tolerance scaled with the bound of a cap row, 10¹⁰), and the forward
    // pass lost controllability at s = 137 m.
    let text = include_str!("fixtures/tomato_18_beds_waypoints.csv");
    let waypoints: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(waypoints.len(), 334);
    let path = CubicSpline::new(&waypoints).unwrap();
    let lim = Limits::icuas24();
    let prof = parametrize(&path, &lim, &ToppraParams::default()).unwrap();
    let (worst, what) = worst_violation(&path, &prof, &lim, 1e-3);
    assert!(worst <= 0.01, "{worst} at {what}");
}

/// The 1-D time-optimal motion along `length` from rest to rest, on a fine grid, with the speed
/// cap `vmax(x)` and the acceleration `a(x)` (forward and backward passes of the reachable
/// speed): an independent reference for windows.
fn fine_grid_time(length: f64, vmax: impl Fn(f64) -> f64, a: impl Fn(f64) -> f64) -> f64 {
    let n = 400_000usize;
    let dx = length / n as f64;
    let x = |i: usize| i as f64 * dx;
    let mut v: Vec<f64> = (0..=n).map(|i| vmax(x(i))).collect();
    v[0] = 0.0;
    v[n] = 0.0;
    for i in 0..n {
        let acc = a(x(i)).min(a(x(i + 1)));
        v[i + 1] = v[i + 1].min((v[i] * v[i] + 2.0 * acc * dx).sqrt());
    }
    for i in (0..n).rev() {
        let acc = a(x(i)).min(a(x(i + 1)));
        v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * acc * dx).sqrt());
    }
    (0..n).map(|i| 2.0 * dx / (v[i] + v[i + 1])).sum()
}

#[test]
fn windows_match_the_fine_grid_optimum_on_straight_lines() {
    use fruitcount_planner::toppra::{Window, parametrize_with_windows};
    let lim = Limits::icuas24();
    let p = ToppraParams::default();
    let line = Line::new(&[0.0, 0.0, 2.0, 0.0], &[0.0, 20.0, 2.0, 0.0]).unwrap();
    for (from, to, vw, aw) in [
        (8.0, 12.0, 1.0, 0.3),
        (2.0, 3.0, 0.3, 0.5),
        (15.0, 19.5, 2.0, 0.2),
        (10.0, 10.0, 0.5, f64::INFINITY),
    ] {
        let w = Window {
            from,
            to,
            max_sd: vw,
            acceleration: vec![aw, aw, aw, aw],
        };
        let prof = parametrize_with_windows(&line, &lim, &p, &[w]).unwrap();
        let inside = |x: f64| x >= from && x <= to;
        let want = fine_grid_time(
            20.0,
            |x| if inside(x) { vw } else { 5.0 },
            |x| if inside(x) { aw.min(1.5) } else { 1.5 },
        );
        let got = prof.duration();
        assert!(
            (got - want).abs() / want < 0.01,
            "window {from}..{to} at {vw} m/s, {aw} m/s²: {got:.3} s against {want:.3} s"
        );
        // Inside the window, at 1 kHz: the cap, and the window's acceleration (the limits are
        // held at the grid points, 2 cm apart).
        let steps = (prof.duration() / 1e-3) as usize;
        for k in 0..=steps {
            let (s, sd, sdd) = prof.at(k as f64 * 1e-3);
            if s > from + 0.05 && s < to - 0.05 {
                assert!(sd <= vw * 1.001, "{sd} m/s at {s} inside {from}..{to}");
                assert!(
                    sdd.abs() <= aw * 1.01,
                    "{sdd} m/s² at {s} inside {from}..{to}"
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// A steady window on a random spline: every limit still holds at 1 kHz, and inside the
    /// window the speed cap and the window's horizontal acceleration hold too.
    #[test]
    fn windows_keep_their_cap_and_acceleration_on_random_splines(
        w in spline_strategy(), at in 0.2..0.8f64, half in 0.1..0.6f64,
    ) {
        use fruitcount_planner::toppra::{Window, parametrize_with_windows};
        let path = CubicSpline::new(&w).unwrap();
        let lim = Limits::icuas24();
        let mid = path.length() * at;
        let win = Window { from: mid - half, to: mid + half, max_sd: 0.8, acceleration: vec![0.4, 0.4, f64::INFINITY, f64::INFINITY] };
        let prof = parametrize_with_windows(&path, &lim, &ToppraParams::default(), &[win]).unwrap();
        let (worst, where_) = worst_violation(&path, &prof, &lim, 1e-3);
        prop_assert!(worst <= 0.01, "{:.2} % over at {where_}", worst * 100.0);
        let (mut p, mut dp, mut ddp) = (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
        let steps = (prof.duration() / 1e-3) as usize;
        for k in 0..=steps {
            let (s, sd, sdd) = prof.at(k as f64 * 1e-3);
            if s > mid - half + 0.05 && s < mid + half - 0.05 {
                path.eval(s, &mut p, &mut dp, &mut ddp);
                prop_assert!(sd <= 0.8 * 1.001, "ṡ {sd} at {s}");
                for j in 0..2 {
                    let a = (dp[j] * sdd + ddp[j] * sd * sd).abs();
                    prop_assert!(a <= 0.4 * 1.02, "{a} m/s² on axis {j} at s = {s:.3}");
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// The sweeps give exactly what the searches give, bit for bit: on parameters and times
    /// that mostly increase, jump back now and then, sit on knots and grid times, and fall
    /// outside the range (clamped), including NaN.
    #[test]
    fn sweeps_are_the_searches(w in spline_strategy(), jumps in proptest::collection::vec(0u32..1000, 1..40)) {
        let spline = CubicSpline::new(&w).unwrap();
        let prof = parametrize(&spline, &Limits::icuas24(), &ToppraParams::default()).unwrap();
        let len = spline.length();
        let mut probes: Vec<f64> = Vec::new();
        for (k, &j) in jumps.iter().enumerate() {
            let x = f64::from(j) / 1000.0;
            match k % 5 {
                0 => probes.push(x * len),
                1 => probes.extend((0..20).map(|q| (x + q as f64 * 0.01) * len)),
                2 => probes.extend(spline.knots().iter().copied()),
                3 => probes.extend([-1.0, len + 1.0, f64::NAN, 0.0, len]),
                _ => probes.push(-x),
            }
        }
        let d = spline.dim();
        let (mut a, mut b) = ((vec![0.0; d], vec![0.0; d], vec![0.0; d]), (vec![0.0; d], vec![0.0; d], vec![0.0; d]));
        let mut cursor = 0;
        for &s in &probes {
            spline.eval(s, &mut a.0, &mut a.1, &mut a.2);
            spline.eval_sweep(&mut cursor, s, &mut b.0, &mut b.1, &mut b.2);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a.0), bits(&b.0), "p at {}", s);
            prop_assert_eq!(bits(&a.1), bits(&b.1), "p' at {}", s);
            prop_assert_eq!(bits(&a.2), bits(&b.2), "p'' at {}", s);
        }
        let dur = prof.duration();
        let mut cursor = 0;
        let times = probes.iter().map(|s| s / len * dur).chain(prof.t.iter().copied());
        for t in times {
            let (x, y) = (prof.at(t), prof.at_sweep(&mut cursor, t));
            prop_assert_eq!([x.0.to_bits(), x.1.to_bits(), x.2.to_bits()], [y.0.to_bits(), y.1.to_bits(), y.2.to_bits()], "profile at {}", t);
        }
    }
}
