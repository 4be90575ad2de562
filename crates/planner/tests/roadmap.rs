//! Roadmap paths keep their clearance (checked by sampling against the raw obstacles) and stay
//! in the arena; unreachable points are errors.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_planner::roadmap::{Box3, Roadmap};
use proptest::prelude::*;

const ARENA: Box3 = Box3 {
    min: [0.0, 0.0, 0.0],
    max: [20.0, 27.0, 9.0],
};

/// Horizontal distance from a point to a box's footprint (0 inside).
fn footprint_distance(p: [f64; 3], b: &Box3) -> f64 {
    let dx = (b.min[0] - p[0]).max(0.0).max(p[0] - b.max[0]);
    let dy = (b.min[1] - p[1]).max(0.0).max(p[1] - b.max[1]);
    (dx * dx + dy * dy).sqrt()
}

fn greenhouse_like() -> Vec<Box3> {
    let mut v = Vec::new();
    for cx in [4.0, 10.0, 16.0] {
        for (y0, y1) in [(3.0, 9.0), (10.5, 16.5), (18.0, 24.0)] {
            v.push(Box3 {
                min: [cx - 1.0, y0, 0.0],
                max: [cx + 1.0, y1, 6.4],
            });
        }
        // Vertical pipes closing the gaps.
        for y in [9.75, 17.25] {
            v.push(Box3 {
                min: [cx - 0.1, y - 0.1, 0.0],
                max: [cx + 0.1, y + 0.1, 8.24],
            });
        }
    }
    v
}

fn check_path(r: &Roadmap, obstacles: &[Box3], path: &[[f64; 3]], clearance: f64, wall: f64) {
    for w in path.windows(2) {
        for k in 0..=200 {
            let f = k as f64 / 200.0;
            let p = [0, 1, 2].map(|i| w[0][i] + (w[1][i] - w[0][i]) * f);
            for b in obstacles {
                assert!(
                    footprint_distance(p, b) >= clearance - 1e-9,
                    "{p:?} is {:.3} m from {b:?}",
                    footprint_distance(p, b)
                );
            }
            for i in 0..3 {
                assert!(
                    p[i] >= ARENA.min[i] + wall - 1e-9 && p[i] <= ARENA.max[i] - wall + 1e-9,
                    "{p:?} leaves the arena"
                );
            }
            assert!(r.is_free(p));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn paths_between_aisles_keep_their_clearance(
        a in (0.8f64..19.2, 0.8..26.2, 1.0..8.0),
        b in (0.8f64..19.2, 0.8..26.2, 1.0..8.0),
    ) {
        let obstacles = greenhouse_like();
        let r = Roadmap::new(ARENA, &obstacles, 0.9, 0.7).unwrap();
        let (a, b) = ([a.0, a.1, a.2], [b.0, b.1, b.2]);
        prop_assume!(r.is_free(a) && r.is_free(b));
        let path = r.path(a, b).unwrap();
        prop_assert_eq!(path[0], a);
        prop_assert_eq!(*path.last().unwrap(), b);
        check_path(&r, &obstacles, &path, 0.9, 0.7);
        // Never shorter than the straight line, and no longer than going round both ends.
        let len: f64 = path.windows(2).map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt()).sum();
        let straight = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        prop_assert!(len >= straight - 1e-9 && len <= straight + 60.0);
    }
}

#[test]
fn aisles_connect_only_around_the_shelf_ends() {
    let obstacles = greenhouse_like();
    let r = Roadmap::new(ARENA, &obstacles, 0.9, 0.7).unwrap();
    // From the west aisle of column 0 to its east aisle at the middle: around an end.
    let path = r.path([0.8, 13.5, 2.0], [7.0, 13.5, 2.0]).unwrap();
    let ys: Vec<f64> = path.iter().map(|p| p[1]).collect();
    assert!(
        ys.iter().any(|&y| y < 3.0 - 0.9) || ys.iter().any(|&y| y > 24.0 + 0.9),
        "{path:?}"
    );
    check_path(&r, &obstacles, &path, 0.9, 0.7);
    // A purely vertical move keeps its heights.
    let up = r.path([0.8, 6.0, 1.75], [0.8, 6.0, 4.55]).unwrap();
    assert_eq!(up, vec![[0.8, 6.0, 1.75], [0.8, 6.0, 4.55]]);
}

#[test]
fn unreachable_and_bad_scenes() {
    let obstacles = greenhouse_like();
    let r = Roadmap::new(ARENA, &obstacles, 0.9, 0.7).unwrap();
    let e = r
        .path([4.0, 6.0, 2.0], [0.8, 6.0, 2.0])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("start (4.00, 6.00, 2.00) is inside an obstacle's clearance"),
        "{e}"
    );
    assert!(r.path([0.8, 6.0, 2.0], [30.0, 6.0, 2.0]).is_err());
    // A wall across the arena: the two halves do not connect.
    let wall = [Box3 {
        min: [-1.0, 13.0, 0.0],
        max: [21.0, 14.0, 9.0],
    }];
    let r = Roadmap::new(ARENA, &wall, 0.9, 0.7).unwrap();
    let e = r
        .path([5.0, 5.0, 2.0], [5.0, 20.0, 2.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("no collision-free path"), "{e}");
    assert!(Roadmap::new(ARENA, &[], 0.0, 0.7).is_err());
    assert!(Roadmap::new(ARENA, &[], 0.9, 5.0).is_err());
}
