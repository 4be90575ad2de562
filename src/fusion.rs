//! From detections in frames to fruit in the world: which bed a frame looks at, whether a
//! located fruit lies in that bed, and the merging of views of one fruit from several frames.
//! The mission and the replay of recordings share it.
//!
//! The two sides are merged where their poses put them, without registering one onto the
//! other. A registration (shift one frame in (y, z) by the offset most of its views agree on
//! with the other's) was built and measured on 2026-12-18, and dropped. The organisers' worlds
//! repeat plant models, and a pepper model's fruit repeat 0.235 m apart, so the two sides of a
//! calm Pepper bed agreed on a false shift of ±0.235 m in 19 of 30 all-bed missions. The
//! frames' pose error is met where it arises instead: the estimator filters noisy odometry
//! (`fruitcount_sim::estimator`).

use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::{BedId, Greenhouse};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::Serialize;

/// How detections of a bed's two sides are merged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FusionParams {
    /// Two detections from opposite sides closer than this on the plant plane (y, z) are one
    /// fruit, m. Distinct fruit of one plant are at least a fruit's width (0.13 m) apart.
    pub merge_radius_m: f64,
    /// Margin around a bed's plant volume (slots × 1 m height) within which a located fruit
    /// belongs to the bed, m.
    pub bed_margin_m: f64,
    /// Largest distance of a located fruit from the plant plane, m (a tomato's surface is
    /// 0.1–0.15 m from it).
    pub plane_tolerance_m: f64,
}

impl Default for FusionParams {
    fn default() -> Self {
        Self {
            merge_radius_m: 0.1,
            bed_margin_m: 0.15,
            plane_tolerance_m: 0.4,
        }
    }
}

/// Whether a located fruit lies in the plant volume of `bed` (its slots × the plant slab,
/// grown by the bed margin, within the plane tolerance of the plant plane).
pub fn in_bed(greenhouse: &Greenhouse, bed: BedId, p: &Point3<f64>, fusion: &FusionParams) -> bool {
    let b = greenhouse.bed(bed);
    let half = greenhouse
        .layout
        .plants
        .slab_size
        .map(|s| s * 0.5 + fusion.bed_margin_m);
    let (y0, y1) = b
        .slots
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.y), hi.max(s.y))
        });
    (p.x - b.plant_plane_x()).abs() <= fusion.plane_tolerance_m
        && p.y >= y0 - half[0]
        && p.y <= y1 + half[0]
        && (p.z - b.plant_center_z()).abs() <= half[2]
}

/// The bed a camera looks at: where its optical axis first meets a plant plane, the bed
/// whose plant volume is nearest that point (within `reach_m` in y and z), and the aisle side
/// the camera is on. `None` when the axis meets no bed (looking along an aisle, at a wall).
pub fn viewed_bed(
    greenhouse: &Greenhouse,
    world_from_camera: &Isometry3<f64>,
    reach_m: f64,
) -> Option<(BedId, AisleSide)> {
    let o = world_from_camera.translation.vector;
    let d = world_from_camera.rotation * Vector3::z();
    if d.x.abs() < 1e-6 {
        return None;
    }
    let half = greenhouse.layout.plants.slab_size.map(|s| s * 0.5);
    let mut best: Option<(f64, f64, BedId)> = None;
    for bed in BedId::all() {
        let b = greenhouse.bed(bed);
        let t = (b.plant_plane_x() - o.x) / d.x;
        if t <= 0.0 {
            continue;
        }
        let hit = o + d * t;
        let (y0, y1) = b
            .slots
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s.y), hi.max(s.y))
            });
        let dy = (y0 - half[0] - hit.y).max(hit.y - y1 - half[0]).max(0.0);
        let dz = ((hit.z - b.plant_center_z()).abs() - half[2]).max(0.0);
        let miss = dy.hypot(dz);
        if miss > reach_m {
            continue;
        }
        // The nearest plane first (to the centimetre: beds of one column share it), then the
        // nearest bed on it.
        let key = ((t * 100.0).round(), miss);
        if best.is_none_or(|(bt, bm, _)| key < (bt, bm)) {
            best = Some((key.0, key.1, bed));
        }
    }
    best.map(|(_, _, bed)| {
        let side = if o.x < greenhouse.bed(bed).plant_plane_x() {
            AisleSide::West
        } else {
            AisleSide::East
        };
        (bed, side)
    })
}

/// Groups views of fruit into fruit. `points` are (frame, position); two views are one fruit
/// when they are within `radius_m` in (y, z) — the plant plane — and come from different
/// frames. Merging goes nearest pair first, and a group never takes two views from one frame
/// (the detector already split what one frame shows). Returns each point's group, numbered
/// 0.. in order of first appearance.
///
/// With one frame per bed side this is the one-to-one nearest-first pairing of the two sides.
pub fn group_views(points: &[(usize, [f64; 3])], radius_m: f64) -> Vec<usize> {
    let n = points.len();
    // (distance's bits, i, j): a distance is ≥ 0 (or NaN, after every number), where the
    // bits' order is `total_cmp`'s, so the tuples sort nearest first, then by views.
    let mut pairs: Vec<(u64, u32, u32)> = Vec::new();
    // Sort by y so only neighbours within the radius are compared.
    let mut by_y: Vec<usize> = (0..n).collect();
    by_y.sort_by(|&a, &b| points[a].1[1].total_cmp(&points[b].1[1]));
    for (k, &i) in by_y.iter().enumerate() {
        for &j in &by_y[k + 1..] {
            let (a, b) = (&points[i], &points[j]);
            if b.1[1] - a.1[1] > radius_m {
                break;
            }
            if a.0 == b.0 {
                continue;
            }
            let d = (a.1[1] - b.1[1]).hypot(a.1[2] - b.1[2]);
            if d <= radius_m {
                pairs.push((d.to_bits(), i.min(j) as u32, i.max(j) as u32));
            }
        }
    }
    // Every key is distinct (one per pair), so the unstable sort's order is the stable one's.
    pairs.sort_unstable();
    // Union-find whose roots keep the sorted frames of their group.
    let mut parent: Vec<usize> = (0..n).collect();
    let mut frames: Vec<Vec<usize>> = points.iter().map(|p| vec![p.0]).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (_, i, j) in pairs {
        let (ri, rj) = (root(&mut parent, i as usize), root(&mut parent, j as usize));
        if ri == rj {
            continue;
        }
        let (keep, gone) = if frames[ri].len() >= frames[rj].len() {
            (ri, rj)
        } else {
            (rj, ri)
        };
        // The smaller group's frames looked up in the larger's.
        let (big, small) = (&frames[keep], &frames[gone]);
        if small.iter().any(|f| big.binary_search(f).is_ok()) {
            continue;
        }
        let moved = std::mem::take(&mut frames[gone]);
        let merged = merge_sorted(&frames[keep], &moved);
        frames[keep] = merged;
        parent[gone] = keep;
    }
    let mut label = vec![usize::MAX; n];
    let mut next = 0;
    (0..n)
        .map(|i| {
            let r = root(&mut parent, i);
            if label[r] == usize::MAX {
                label[r] = next;
                next += 1;
            }
            label[r]
        })
        .collect()
}

/// Two sorted lists as one sorted list.
fn merge_sorted(a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i] <= b[j] {
            out.push(a[i]);
            i += 1;
        } else {
            out.push(b[j]);
            j += 1;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The brute force: every way of grouping is not needed; with two frames the greedy
    /// nearest-first one-to-one pairing is the reference.
    fn pair_two(w: &[[f64; 3]], e: &[[f64; 3]], r: f64) -> usize {
        let mut pairs = Vec::new();
        for (i, a) in w.iter().enumerate() {
            for (j, b) in e.iter().enumerate() {
                let d = (a[1] - b[1]).hypot(a[2] - b[2]);
                if d <= r {
                    pairs.push((d, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut uw, mut ue) = (vec![false; w.len()], vec![false; e.len()]);
        let mut m = 0;
        for (_, i, j) in pairs {
            if !uw[i] && !ue[j] {
                uw[i] = true;
                ue[j] = true;
                m += 1;
            }
        }
        w.len() + e.len() - m
    }

    #[test]
    fn two_frames_group_as_the_one_to_one_pairing() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..500 {
            let nw = rng.random_range(0..8);
            let ne = rng.random_range(0..8);
            let mut pt = || {
                [
                    rng.random_range(9.0..11.0),
                    rng.random_range(0.0..0.6),
                    rng.random_range(0.0..0.4),
                ]
            };
            let w: Vec<[f64; 3]> = (0..nw).map(|_| pt()).collect();
            let e: Vec<[f64; 3]> = (0..ne).map(|_| pt()).collect();
            let points: Vec<(usize, [f64; 3])> = w
                .iter()
                .map(|p| (0, *p))
                .chain(e.iter().map(|p| (1, *p)))
                .collect();
            let groups = group_views(&points, 0.1);
            let count = groups.iter().copied().max().map_or(0, |m| m + 1);
            assert_eq!(count, pair_two(&w, &e, 0.1));
        }
    }

    /// The reference grouping: every pair compared, nearest first, the groups as plain sets
    /// of views relabelled on each merge.
    fn group_naive(points: &[(usize, [f64; 3])], r: f64) -> Vec<usize> {
        let n = points.len();
        let mut pairs = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&points[i], &points[j]);
                let d = (a.1[1] - b.1[1]).hypot(a.1[2] - b.1[2]);
                if a.0 != b.0 && d <= r {
                    pairs.push((d, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut group: Vec<usize> = (0..n).collect();
        for (_, i, j) in pairs {
            let (gi, gj) = (group[i], group[j]);
            if gi == gj {
                continue;
            }
            let frames = |g: usize| -> Vec<usize> {
                (0..n)
                    .filter(|&k| group[k] == g)
                    .map(|k| points[k].0)
                    .collect()
            };
            let (fi, fj) = (frames(gi), frames(gj));
            if fi.iter().any(|f| fj.contains(f)) {
                continue;
            }
            for g in group.iter_mut() {
                if *g == gj {
                    *g = gi;
                }
            }
        }
        // Numbered in order of first appearance.
        let mut label = vec![usize::MAX; n];
        let mut next = 0;
        group
            .iter()
            .map(|&g| {
                if label[g] == usize::MAX {
                    label[g] = next;
                    next += 1;
                }
                label[g]
            })
            .collect()
    }

    #[test]
    fn many_frames_group_as_the_full_comparison_does() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..300 {
            // A video of a few fruit: many frames, each seeing some of them, jittered, and a
            // stray view now and then; views on a coarse grid make equal distances common.
            let fruit: Vec<[f64; 2]> = (0..rng.random_range(1..6))
                .map(|_| [rng.random_range(0.0..0.8), rng.random_range(0.0..0.4)])
                .collect();
            let mut points = Vec::new();
            for f in 0..rng.random_range(1..12) {
                for p in &fruit {
                    if rng.random_bool(0.8) {
                        let q = |v: f64| (v * 100.0).round() / 100.0;
                        points.push((
                            f,
                            [
                                10.0,
                                q(p[0] + rng.random_range(-0.06..0.06)),
                                q(p[1] + rng.random_range(-0.06..0.06)),
                            ],
                        ));
                    }
                }
            }
            assert_eq!(
                group_views(&points, 0.1),
                group_naive(&points, 0.1),
                "{points:?}"
            );
        }
    }

    #[test]
    fn a_group_never_takes_two_views_of_one_frame() {
        // Three views in a row 6 cm apart: frames 0, 1, 0. The middle one joins one of its
        // neighbours; the two views of frame 0 stay apart.
        let p = |f, y| (f, [10.0, y, 1.0]);
        let g = group_views(&[p(0, 0.0), p(1, 0.06), p(0, 0.12)], 0.1);
        assert_ne!(g[0], g[2]);
        assert!(g[1] == g[0] || g[1] == g[2]);
        // Many frames of one fruit (a video) are one fruit.
        let g = group_views(
            &(0..30).map(|f| p(f, 0.001 * f as f64)).collect::<Vec<_>>(),
            0.1,
        );
        assert!(g.iter().all(|&x| x == 0));
        assert!(group_views(&[], 0.1).is_empty());
    }
}
