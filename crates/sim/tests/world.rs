//! The greenhouse and the plant library against the competition figures.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use fruitcount_sim::geometry::{Axis, Shape};
use fruitcount_sim::greenhouse::ObstacleKind;
use fruitcount_sim::{BedId, Greenhouse, PlantLibrary, Side};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-6
}

#[test]
fn bed_numbering_follows_the_competition_formula() {
    let g = Greenhouse::icuas24().unwrap();
    assert_eq!(g.beds.len(), 27);
    for bed in &g.beds {
        let (c, s, l) = bed.id.indices();
        assert_eq!(bed.id.get() as usize, 9 * c + 3 * s + l + 1);
        assert!(close(bed.plant_plane_x(), [4.0, 10.0, 16.0][c]));
        assert!(close(bed.slots[1].y, [6.0, 13.5, 21.0][s]));
        assert!(close(bed.plant_center_z(), [1.1, 3.9, 6.7][l]));
        assert!(close(bed.slots[0].y, bed.slots[1].y - 1.5));
        assert!(close(bed.slots[2].y, bed.slots[1].y + 1.5));
    }
    assert_eq!(BedId::from_indices(1, 1, 1).get(), 14);
    assert!(BedId::new(0).is_err() && BedId::new(28).is_err() && BedId::new(27).is_ok());
}

#[test]
fn obstacle_inventory_matches_the_world_mesh() {
    let g = Greenhouse::icuas24().unwrap();
    let count = |k: fn(&ObstacleKind) -> bool| g.obstacles.iter().filter(|o| k(&o.kind)).count();
    assert_eq!(count(|k| matches!(k, ObstacleKind::Tray(_))), 27);
    assert_eq!(count(|k| matches!(k, ObstacleKind::Post)), 36);
    assert_eq!(count(|k| matches!(k, ObstacleKind::HorizontalPipe)), 9);
    assert_eq!(count(|k| matches!(k, ObstacleKind::VerticalPipe)), 6);
    assert_eq!(g.shelf_units.len(), 9);
}

#[test]
fn every_box_matches_the_figures() {
    let g = Greenhouse::icuas24().unwrap();
    let rows = common::records("geometry.toml", "box");
    let mut ours: Vec<(String, [f64; 6])> = Vec::new();
    for o in &g.obstacles {
        let b = o.shape.aabb();
        let kind = match o.kind {
            ObstacleKind::Tray(_) => "tray_open_box",
            ObstacleKind::Post => "shelf_post",
            ObstacleKind::HorizontalPipe => "pipe_horizontal_y",
            ObstacleKind::VerticalPipe => "pipe_vertical",
        };
        ours.push((
            kind.into(),
            [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z],
        ));
    }
    for bed in &g.beds {
        let b = bed.earth;
        ours.push((
            "earth_slab".into(),
            [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z],
        ));
    }
    assert_eq!(rows.len(), ours.len(), "one derived box per mesh part");
    for row in &rows {
        let mut want = common::nums(row, "min");
        want.extend(common::nums(row, "max"));
        let found = ours.iter().any(|(k, b)| {
            k == common::text(row, "kind") && b.iter().zip(&want).all(|(a, w)| (a - w).abs() < 1e-6)
        });
        assert!(
            found,
            "no derived box for {} {} {:?}",
            common::text(row, "node"),
            common::text(row, "kind"),
            want
        );
    }
}

#[test]
fn beds_match_the_figures() {
    let g = Greenhouse::icuas24().unwrap();
    let rows = common::records("geometry.toml", "bed");
    assert_eq!(rows.len(), 27);
    for row in rows {
        let bed = g.bed(BedId::new(common::num(&row, "bed") as i64).unwrap());
        let (c, s, l) = bed.id.indices();
        let want = common::nums(&row, "indices");
        assert_eq!(
            (c, s, l),
            (want[0] as usize, want[1] as usize, want[2] as usize)
        );
        for (k, y) in common::nums(&row, "slot_y").into_iter().enumerate() {
            assert!(close(bed.slots[k].y, y));
        }
        assert!(close(
            bed.plant_center_z(),
            common::num(&row, "plant_center_z")
        ));
        assert!(close(bed.tray.min.z, common::num(&row, "tray_zmin")));
        assert!(close(bed.tray.max.z, common::num(&row, "tray_rim_top_z")));
        assert!(close(bed.earth.max.z, common::num(&row, "earth_top_z")));
        assert!(close(bed.slots[1].z - 0.5, common::num(&row, "plant_zmin")));
    }
}

#[test]
fn pipes_block_the_gaps_between_shelf_units() {
    let g = Greenhouse::icuas24().unwrap();
    for o in g
        .obstacles
        .iter()
        .filter(|o| o.kind == ObstacleKind::VerticalPipe)
    {
        let Shape::Cylinder(c) = o.shape else {
            panic!("a pipe is a cylinder")
        };
        assert_eq!(c.axis, Axis::Z);
        // In a gap between two shelf units of one column, on the column's centre line.
        assert!(
            g.shelf_units
                .iter()
                .all(|u| !(c.center.y > u.min.y && c.center.y < u.max.y))
        );
        assert!([4.0, 10.0, 16.0].iter().any(|x| close(c.center.x, *x)));
    }
}

#[test]
fn library_has_the_22_models_with_the_figures_fruit_counts() {
    let lib = PlantLibrary::icuas24().unwrap();
    assert_eq!(lib.models.len(), 22);
    let empty = lib.get("plant").unwrap();
    assert!(empty.fruits.is_empty() && empty.species.is_none());
    assert!(lib.models.iter().all(|m| m.fruit_count() <= 5));
    // eggplant_2's two halves at one place are one fruit.
    let e2 = lib.get("eggplant_2").unwrap();
    assert_eq!((e2.fruits.len(), e2.fruit_count()), (3, 2));
    let rows = common::records("models.toml", "model");
    assert_eq!(rows.len(), 22);
    for row in rows {
        let m = lib.get(common::text(&row, "name")).unwrap();
        assert_eq!(
            m.fruit_count(),
            common::num(&row, "fruits") as usize,
            "{}",
            m.name
        );
        assert_eq!(
            m.fruits.len(),
            common::num(&row, "meshes") as usize,
            "{}",
            m.name
        );
        assert_eq!(
            m.fruit_count_seen_from(1.0),
            common::num(&row, "seen_from_plus_y") as usize,
            "{}",
            m.name
        );
        assert_eq!(
            m.fruit_count_seen_from(-1.0),
            common::num(&row, "seen_from_minus_y") as usize,
            "{}",
            m.name
        );
    }
    // Every body's box equals the figures' mesh box.
    let fruits = common::records("models.toml", "fruit");
    for m in &lib.models {
        let rows: Vec<_> = fruits
            .iter()
            .filter(|r| common::text(r, "model") == m.name)
            .collect();
        assert_eq!(rows.len(), m.fruits.len());
        for (f, r) in m.fruits.iter().zip(rows) {
            let (lo_y, hi_y) = match f.side {
                Side::Both => (f.center.y - f.semi_axes.y, f.center.y + f.semi_axes.y),
                Side::PlusY => (f.center.y, f.center.y + f.semi_axes.y),
                Side::MinusY => (f.center.y - f.semi_axes.y, f.center.y),
            };
            let (y_range, size, center) = (
                common::nums(r, "y_range"),
                common::nums(r, "size"),
                common::nums(r, "center"),
            );
            assert!(
                (lo_y - y_range[0]).abs() < 2e-4,
                "{} fruit {}",
                m.name,
                f.id
            );
            assert!(
                (hi_y - y_range[1]).abs() < 2e-4,
                "{} fruit {}",
                m.name,
                f.id
            );
            assert!((2.0 * f.semi_axes.x - size[0]).abs() < 2e-4);
            assert!((2.0 * f.semi_axes.z - size[2]).abs() < 2e-4);
            assert!((f.center.x - center[0]).abs() < 1e-6);
        }
    }
}

#[test]
fn malformed_layouts_and_libraries_are_clear_errors() {
    let e = Greenhouse::from_toml_str("[arena]\nmin = [0, 0, 0]", "bad.toml").unwrap_err();
    assert!(e.to_string().starts_with("bad.toml is not valid"), "{e}");
    let text = fruitcount_sim::greenhouse::GREENHOUSE_TOML
        .replace("diameter = 0.2\nz_range", "diameter = -0.2\nz_range");
    let e = Greenhouse::from_toml_str(&text, "neg.toml").unwrap_err();
    assert!(
        e.to_string().contains("posts.diameter must be positive"),
        "{e}"
    );
    let e = PlantLibrary::from_toml_str(
        "[[model]]\nname = \"x\"\n[[model.fruit]]\nid = 1\nside = \"both\"\ncenter = [0, 0, 0]\nsemi_axes = [0.1, 0.1, 0.1]\n",
        "lib.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("has fruit but no species"), "{e}");
}

/// `obstacle_at` (a bounding-box test before the exact distance) names the obstacle that
/// `nearest_obstacle` finds at distance 0, and none where it finds none: at random points of
/// the arena, and at points on, just inside and just outside every obstacle's surface.
#[test]
fn obstacle_at_agrees_with_the_nearest_obstacle_at_distance_zero() {
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    let g = Greenhouse::icuas24().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let reference = |p: &Point3<f64>| {
        g.nearest_obstacle(p)
            .filter(|(_, d)| *d <= 0.0)
            .map(|(o, _)| o as *const _)
    };
    let (lo, hi) = (g.arena.min, g.arena.max);
    let mut points: Vec<Point3<f64>> = (0..20_000)
        .map(|_| Point3::from(Vector3::from_fn(|k, _| rng.random_range(lo[k]..=hi[k]))))
        .collect();
    for o in &g.obstacles {
        let b = o.shape.aabb();
        for _ in 0..200 {
            // A point of the box, then pushed onto one of its faces, then nudged by at most
            // a few units in the last place either way.
            let mut p = Point3::from(Vector3::from_fn(|k, _| {
                rng.random_range(b.min[k]..=b.max[k])
            }));
            let k = rng.random_range(0..3);
            p[k] = if rng.random_bool(0.5) {
                b.min[k]
            } else {
                b.max[k]
            };
            let ulps = rng.random_range(-3i64..=3);
            p[k] = f64::from_bits((p[k].to_bits() as i64 + ulps) as u64);
            points.push(p);
            // And the cylinder's round surface: a point at its radius.
            if let Shape::Cylinder(c) = o.shape {
                let (a, r0, r1) = c.axes();
                let t: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let mut q = c.center;
                q[a] += rng.random_range(-c.half_length..=c.half_length);
                q[r0] += c.radius * t.cos();
                q[r1] += c.radius * t.sin();
                points.push(q);
            }
        }
    }
    let mut inside = 0;
    for p in &points {
        let got = g.obstacle_at(p).map(|o| o as *const _);
        assert_eq!(got, reference(p), "at {p:?}");
        inside += usize::from(got.is_some());
    }
    // Both outcomes are exercised.
    assert!(
        inside > 1_000 && inside < points.len() - 1_000,
        "{inside} of {}",
        points.len()
    );
}
