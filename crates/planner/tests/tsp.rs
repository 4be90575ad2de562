//! The TSP solvers against brute force, and their guarantees.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_planner::tsp::{self, CostMatrix, TspParams, held_karp, local_search, tour_cost};
use proptest::prelude::*;

/// Euclidean costs between random points (symmetric, metric).
fn points(n: usize, seed: u64) -> CostMatrix {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 10_000) as f64 / 100.0
    };
    let p: Vec<(f64, f64)> = (0..n).map(|_| (next(), next())).collect();
    CostMatrix::from_fn(n, |i, j| {
        ((p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2)).sqrt()
    })
    .unwrap()
}

/// Every tour, by permuting nodes 1..n.
fn brute_force(m: &CostMatrix) -> f64 {
    fn rec(m: &CostMatrix, order: &mut Vec<usize>, left: &mut Vec<usize>, best: &mut f64) {
        if left.is_empty() {
            *best = best.min(tour_cost(m, order));
            return;
        }
        for i in 0..left.len() {
            let v = left.remove(i);
            order.push(v);
            rec(m, order, left, best);
            order.pop();
            left.insert(i, v);
        }
    }
    let mut best = f64::INFINITY;
    rec(m, &mut vec![0], &mut (1..m.len()).collect(), &mut best);
    if m.len() <= 1 { 0.0 } else { best }
}

/// Small integer costs, asymmetric: many moves tie, which is where a changed scan order shows.
fn ties(n: usize, seed: u64) -> CostMatrix {
    let mut s = seed | 1;
    CostMatrix::from_fn(n, |_, _| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 40) % 6) as f64
    })
    .unwrap()
}

/// One of three kinds of instance: metric, asymmetric with ties, symmetric with ties.
fn instance(kind: u8, n: usize, seed: u64) -> CostMatrix {
    match kind % 3 {
        0 => points(n, seed),
        1 => ties(n, seed),
        _ => {
            let t = ties(n, seed);
            CostMatrix::from_fn(n, |i, j| t.get(i.min(j), i.max(j))).unwrap()
        }
    }
}

fn is_tour(order: &[usize], n: usize) -> bool {
    let mut seen = vec![false; n];
    order.len() == n
        && order.first() == Some(&0)
        && order
            .iter()
            .all(|&v| v < n && !std::mem::replace(&mut seen[v], true))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]

    #[test]
    fn held_karp_equals_brute_force(n in 1usize..=9, seed in any::<u64>()) {
        let m = points(n, seed);
        let t = held_karp(&m).unwrap();
        prop_assert!(is_tour(&t.order, n));
        prop_assert!((t.cost - tour_cost(&m, &t.order)).abs() < 1e-9);
        prop_assert!((t.cost - brute_force(&m)).abs() < 1e-9, "{} vs {}", t.cost, brute_force(&m));
    }

    #[test]
    fn held_karp_equals_brute_force_on_asymmetric_costs(n in 2usize..=8, seed in any::<u64>()) {
        let mut s = seed | 1;
        let m = CostMatrix::from_fn(n, |_, _| { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (s >> 40) as f64 }).unwrap();
        prop_assert!((held_karp(&m).unwrap().cost - brute_force(&m)).abs() < 1e-6);
    }

    #[test]
    fn solve_equals_brute_force(n in 1usize..=10, seed in any::<u64>()) {
        let m = points(n, seed);
        let t = tsp::solve(&m, &TspParams::default()).unwrap();
        prop_assert!(is_tour(&t.order, n));
        prop_assert!((t.cost - brute_force(&m)).abs() < 1e-9);
    }

    #[test]
    fn or_opt_moves_price_what_they_change(n in 4usize..20, seed in any::<u64>()) {
        // Asymmetric costs: every accepted move lowers the true tour cost.
        let mut s = seed | 1;
        let m = CostMatrix::from_fn(n, |_, _| { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (s >> 40) as f64 }).unwrap();
        let mut order: Vec<usize> = (0..n).collect();
        let before = tour_cost(&m, &order);
        tsp::or_opt(&m, &mut order);
        prop_assert!(is_tour(&order, n));
        prop_assert!(tour_cost(&m, &order) <= before);
    }

    #[test]
    fn local_search_on_asymmetric_and_tied_costs_is_a_tour_no_worse_than_its_start(kind in 0u8..3, n in 8usize..40, seed in any::<u64>()) {
        // The nearest-neighbour tour is where the search starts on asymmetric costs (2-opt
        // needs symmetric ones); every move and kept kick only lowers the cost.
        let m = instance(kind, n, seed);
        let t = local_search(&m, &TspParams { kicks: 100, ..TspParams::default() });
        prop_assert!(is_tour(&t.order, n));
        prop_assert!((t.cost - tour_cost(&m, &t.order)).abs() < 1e-9);
        prop_assert!(t.cost <= tour_cost(&m, &tsp::nearest_neighbour(&m)) + 1e-9);
    }

    #[test]
    fn local_search_is_never_worse_than_nearest_neighbour_and_2opt(n in 16usize..60, seed in any::<u64>()) {
        let m = points(n, seed);
        let t = local_search(&m, &TspParams::default());
        prop_assert!(is_tour(&t.order, n));
        let mut baseline = tsp::nearest_neighbour(&m);
        tsp::two_opt(&m, &mut baseline, &tsp::neighbour_lists(&m, n));
        prop_assert!(t.cost <= tour_cost(&m, &baseline) + 1e-9);
    }
}

#[test]
fn local_search_gap_to_the_optimum_on_fixed_instances() {
    // The heuristic alone (solve() would be exact here), on 120 fixed instances of 8–12 nodes:
    // it finds the optimum on nearly all and is never far off.
    let (mut optimal, mut worst) = (0, 0.0f64);
    let cases = 120;
    for seed in 0..cases {
        let n = 8 + (seed % 5) as usize;
        let m = points(n, 1000 + seed);
        let best = held_karp(&m).unwrap().cost;
        let got = local_search(&m, &TspParams::default()).cost;
        assert!(got >= best - 1e-9);
        if got <= best + 1e-9 {
            optimal += 1;
        }
        worst = worst.max(got / best - 1.0);
    }
    eprintln!(
        "local search alone: optimal on {optimal} of {cases}, worst gap {:.2} %",
        worst * 100.0
    );
    assert!(
        optimal * 100 >= cases as usize * 95,
        "optimal on {optimal} of {cases}"
    );
    assert!(worst < 0.05, "worst gap {:.2} %", worst * 100.0);
}

/// Greenhouse missions of `benches/compare_planner.py` with the cost of `fast_tsp`'s tour on
/// each (see fixtures/README.md): each mission's header words, its cost matrix and `fast_tsp`'s
/// tour cost.
fn fixture_missions(text: &str) -> Vec<(String, CostMatrix, f64)> {
    let mut lines = text.lines().filter(|l| !l.starts_with('#')).peekable();
    let mut out = Vec::new();
    while let Some(head) = lines.next() {
        let words: Vec<&str> = head.split_whitespace().collect();
        assert_eq!(words[0], "mission", "a mission header: {head}");
        let n: usize = words[5].parse().unwrap();
        let theirs: f64 = words[7].parse().unwrap();
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                let row = lines.next().unwrap();
                row.split_whitespace().map(|v| v.parse().unwrap()).collect()
            })
            .collect();
        let m = CostMatrix::from_fn(n, |i, j| rows[i][j]).unwrap();
        out.push((words[1..4].join(" "), m, theirs));
    }
    out
}

/// The eight missions of seed 1 on which the search before the candidate lists lost to
/// `fast_tsp` (time alone, milliseconds).
fn greenhouse_missions() -> Vec<(String, CostMatrix, f64)> {
    let out = fixture_missions(include_str!("fixtures/fast_tsp_tours.txt"));
    assert_eq!(out.len(), 8);
    out
}

/// Four missions of seed 2, priced by time and distance (2 ms units), on which the search
/// without threshold accepting lost to `fast_tsp`.
fn weighted_missions() -> Vec<(String, CostMatrix, f64)> {
    let out = fixture_missions(include_str!("fixtures/fast_tsp_tours_weighted.txt"));
    assert_eq!(out.len(), 4);
    out
}

/// The tour is no worse than `fast_tsp`'s on every one of those missions.
#[test]
fn no_worse_than_fast_tsp_on_greenhouse_missions() {
    for (name, m, theirs) in greenhouse_missions().into_iter().chain(weighted_missions()) {
        let ours = tsp::solve(&m, &TspParams::default()).unwrap();
        assert!(is_tour(&ours.order, m.len()));
        assert!(
            ours.cost <= theirs,
            "mission {name}: {} ms against fast_tsp's {theirs}",
            ours.cost
        );
    }
}

/// The unit of the costs does not matter: the same matrix in seconds (the fixture's
/// milliseconds / 1000, so that the costs have fractions and their sums round), and scaled by
/// powers of two from there (so that every sum and comparison scales exactly), gives the same
/// tour. With a fixed 10⁻¹² threshold, costs of 10⁴ and more let a move and its undoing
/// both look improving by a rounding error, and the search cycled forever; the run is on a
/// thread so that such a hang fails the test rather than stalling it.
#[test]
fn the_same_tour_in_any_unit_of_cost() {
    let (done, finished) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for (name, ms, _) in greenhouse_missions() {
            let n = ms.len();
            let m = CostMatrix::from_fn(n, |i, j| ms.get(i, j) / 1000.0).unwrap();
            let base = tsp::solve(&m, &TspParams::default()).unwrap();
            for scale in [2f64.powi(-20), 2f64.powi(10), 2f64.powi(20), 2f64.powi(40)] {
                let scaled = CostMatrix::from_fn(n, |i, j| m.get(i, j) * scale).unwrap();
                let tour = tsp::solve(&scaled, &TspParams::default()).unwrap();
                assert_eq!(tour.order, base.order, "mission {name} at scale {scale}");
                assert_eq!(
                    tour.cost,
                    base.cost * scale,
                    "mission {name} at scale {scale}"
                );
            }
        }
        done.send(()).unwrap();
    });
    match finished.recv_timeout(std::time::Duration::from_secs(120)) {
        Ok(()) => {}
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            panic!("the solver panicked (see above)")
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
            panic!("the local search did not end in 120 s on scaled costs (it takes milliseconds)")
        }
    }
}

/// Threshold accepting is what ties `fast_tsp` on the weighted missions: without it (the same
/// kicks, each result taken only when no worse) the search stays in a worse basin on each.
#[test]
fn without_the_threshold_the_weighted_missions_are_lost() {
    let off = TspParams {
        threshold: 0.0,
        ..TspParams::default()
    };
    for (name, m, theirs) in weighted_missions() {
        let t = tsp::solve(&m, &off).unwrap();
        assert!(
            t.cost > theirs,
            "mission {name}: {} against {theirs}",
            t.cost
        );
    }
}

#[test]
fn deterministic_for_a_seed() {
    let m = points(54, 7);
    let p = TspParams::default();
    let a = local_search(&m, &p);
    assert_eq!(a, local_search(&m, &p));
    // Another seed may take another path, but is still a tour.
    let b = local_search(&m, &TspParams { seed: 99, ..p });
    assert!(is_tour(&b.order, 54));
}

#[test]
fn solve_is_exact_up_to_exact_max() {
    let p = TspParams::default();
    for seed in 0..5 {
        let m = points(p.exact_max + 1, seed);
        assert_eq!(tsp::solve(&m, &p).unwrap(), held_karp(&m).unwrap());
    }
}

#[test]
fn bad_matrices_and_limits() {
    assert!(
        CostMatrix::new(3, vec![0.0; 8])
            .unwrap_err()
            .to_string()
            .contains("8 values for 3 nodes")
    );
    let e = CostMatrix::from_fn(2, |_, _| -1.0).unwrap_err().to_string();
    assert!(e.contains("cost 0 → 1 is -1"), "{e}");
    assert!(CostMatrix::from_fn(2, |_, _| f64::NAN).is_err());
    let big = points(tsp::HELD_KARP_MAX + 1, 1);
    assert!(held_karp(&big).unwrap_err().to_string().contains("at most"));
    // Degenerate sizes.
    for n in 0..=3 {
        let m = points(n, 3);
        let t = tsp::solve(&m, &TspParams::default()).unwrap();
        assert_eq!(t.order.len(), n);
    }
}
