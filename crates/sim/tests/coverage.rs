//! Coverage from the greenhouse's geometry: which frames see a bed face's fruit well enough to
//! count them, against a brute-force line-of-sight check on the true shapes, and the viewpoints a
//! planner may choose from.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_sim::camera::{AisleSide, FruitArea, ViewParams};
use fruitcount_sim::coverage::{
    CANDIDATE_ALONG_REACH_M, CANDIDATE_FARTHER_M, CANDIDATE_HEIGHT_REACH_M, CANDIDATE_MIN_ROOM,
    CANDIDATE_NEARER_M, CANDIDATE_RANGE_SHARE, Coverage, NotCovered, OCCLUSION_GRID,
};
use fruitcount_sim::{BedId, Camera, CameraProfile, Greenhouse, Intrinsics, ObstacleKind, UavPose};
use nalgebra::Point3;

fn cameras() -> Vec<(&'static str, Camera)> {
    [
        ("ideal", include_str!("../../../data/cameras/ideal.toml")),
        (
            "realsense_d435",
            include_str!("../../../data/cameras/realsense_d435.toml"),
        ),
    ]
    .into_iter()
    .map(|(n, t)| (n, CameraProfile::from_toml_str(t, n).unwrap().camera()))
    .collect()
}

/// Every face's standard view for `camera` (its fitted view), where the arena holds it.
fn standard_views(gh: &Greenhouse, camera: &Camera) -> Vec<(BedId, AisleSide, UavPose)> {
    let view = camera.fit_view(&ViewParams::default(), gh);
    BedId::all()
        .flat_map(|bed| [AisleSide::West, AisleSide::East].map(move |side| (bed, side)))
        .filter_map(|(bed, side)| {
            let pose = camera.bed_view(gh, bed, side, &view).ok()?;
            (pose.position.x > 1.0 && pose.position.x < 19.0).then_some((bed, side, pose))
        })
        .collect()
}

/// Whether any obstacle but the bed's own tray (its true shape: boxes and cylinders) touches the
/// line from the camera to a point of the same grid, sampled every centimetre (the thinnest
/// obstacle, a tray's wall, is 6 cm).
fn occluded_by_sampling(gh: &Greenhouse, camera: &Camera, bed: BedId, pose: &UavPose) -> bool {
    let b = gh.bed(bed);
    let eye = Point3::from(camera.world_from_camera(pose).translation.vector);
    let area = FruitArea::of(b, (eye.x - b.plant_plane_x()).signum());
    let others: Vec<_> = gh
        .obstacles
        .iter()
        .filter(|o| o.kind != ObstacleKind::Tray(bed))
        .collect();
    let [ny, nz] = OCCLUSION_GRID;
    (0..ny).any(|i| {
        (0..nz).any(|j| {
            let y = area.y[0] + (area.y[1] - area.y[0]) * i as f64 / (ny - 1) as f64;
            let z = area.z[0] + (area.z[1] - area.z[0]) * j as f64 / (nz - 1) as f64;
            let target = Point3::new(area.x, y, z);
            let steps = ((target - eye).norm() / 0.01).ceil() as usize;
            (0..=steps).any(|k| {
                let p = eye + (target - eye) * (k as f64 / steps as f64);
                others.iter().any(|o| o.shape.distance(&p) <= 0.0)
            })
        })
    })
}

#[test]
fn every_candidate_covers_its_face_nearly_as_well_as_the_standard_view() {
    let gh = Greenhouse::icuas24().unwrap();
    for (name, camera) in cameras() {
        let mut counts = Vec::new();
        for (bed, side, standard) in standard_views(&gh, &camera) {
            let candidates = camera.view_candidates(&gh, bed, &standard);
            assert_eq!(candidates[0], standard, "{name} bed {bed} {side:?}");
            let room = camera.pose_room(&gh, bed, &standard).unwrap();
            let need = Coverage {
                room: room.min(CANDIDATE_MIN_ROOM),
                max_range_m: camera.fruit_range(&gh, bed, &standard) * CANDIDATE_RANGE_SHARE,
            };
            assert!(
                camera.covers(&gh, bed, &standard, &need),
                "{name} bed {bed}"
            );
            for c in &candidates[1..] {
                assert!(camera.covers(&gh, bed, c, &need), "{name} bed {bed}: {c:?}");
                // Level, facing as the standard view, within the reach, out of obstacles.
                assert_eq!((c.roll, c.pitch, c.yaw), (0.0, 0.0, standard.yaw));
                let d = c.position - standard.position;
                // Farther from the plant plane (against the camera's forward, ±x) or nearer.
                let farther = -d.x * standard.yaw.cos();
                assert!(
                    (-CANDIDATE_NEARER_M - 1e-9..=CANDIDATE_FARTHER_M + 1e-9).contains(&farther),
                    "{d}"
                );
                assert!(d.y.abs() <= CANDIDATE_ALONG_REACH_M + 1e-9, "{d}");
                assert!(d.z.abs() <= CANDIDATE_HEIGHT_REACH_M + 1e-9, "{d}");
                assert!(gh.check_free_point(&c.position).is_ok());
                // The pose room of each is at least the need (so the pilot's tilted passes hold).
                assert!(camera.pose_room(&gh, bed, c).unwrap() >= need.room - 1e-9);
            }
            counts.push(candidates.len());
        }
        let most = counts.iter().copied().max().unwrap();
        match name {
            // The competition camera's wide frame leaves room to move (69 on an inner face).
            "ideal" => assert!(most >= 40, "{name}: {counts:?}"),
            // The D435's narrow one much less (12): it may stand farther and then higher.
            _ => assert!((2..=20).contains(&most), "{name}: {counts:?}"),
        }
    }
}

#[test]
fn the_occlusion_test_is_a_sampled_line_of_sight_on_the_true_shapes_or_stricter() {
    let gh = Greenhouse::icuas24().unwrap();
    let camera = Camera::default();
    let mut poses: Vec<(BedId, UavPose)> = Vec::new();
    for (bed, _, standard) in standard_views(&gh, &camera) {
        if bed.indices().0 == 1 && bed.indices().1 == 1 {
            poses.extend(
                camera
                    .view_candidates(&gh, bed, &standard)
                    .into_iter()
                    .step_by(5)
                    .map(|p| (bed, p)),
            );
        }
    }
    // Poses that look at a bed past another one's tray or a post: close to the shelf and high
    // (through the tray above), and far along the aisle (past the posts).
    for bed in BedId::all().filter(|b| b.indices().2 < 2) {
        let b = gh.bed(bed);
        for (dx, dy, z) in [
            (1.3, 0.0, 1.9),
            (1.3, 0.0, 2.6),
            (3.0, 3.6, 1.1),
            (3.0, -3.6, 1.1),
        ] {
            let position = Point3::new(
                b.plant_plane_x() + dx - 0.2,
                b.slots[1].y + dy,
                b.plant_center_z() + z,
            );
            poses.push((bed, UavPose::level(position, std::f64::consts::PI)));
        }
    }
    let (mut blocked, mut stricter) = (0, 0);
    for (bed, pose) in &poses {
        let sampled = occluded_by_sampling(&gh, &camera, *bed, pose);
        let clear = camera.sees_fruit_area_unoccluded(&gh, *bed, pose);
        // Never clear where a line of sight is blocked.
        assert!(!(sampled && clear), "bed {bed} from {pose:?}");
        blocked += usize::from(sampled);
        stricter += usize::from(!sampled && !clear);
    }
    eprintln!("{blocked} of {} blocked, {stricter} stricter", poses.len());
    assert!(blocked >= 10, "{blocked} of {} blocked", poses.len());
    // A cylinder's box occludes a little more than the cylinder, seldom.
    assert!(
        stricter * 10 <= blocked,
        "{stricter} stricter, {blocked} blocked"
    );
}

#[test]
fn a_wide_camera_covers_two_levels_from_above_the_upper_one() {
    let gh = Greenhouse::icuas24().unwrap();
    // 116° of vertical field: from level 1's standard view it sees down to level 0's bed,
    // under level 1's tray and over level 0's rim.
    let wide = Camera {
        intrinsics: Intrinsics {
            fx: 150.0,
            fy: 150.0,
            ..Intrinsics::default()
        },
        ..Camera::default()
    };
    let (upper, lower) = (BedId::from_indices(1, 1, 1), BedId::from_indices(1, 1, 0));
    let pose = wide
        .bed_view(&gh, upper, AisleSide::West, &ViewParams::default())
        .unwrap();
    let need = Coverage {
        room: 0.0,
        max_range_m: 6.0,
    };
    assert!(wide.covers(&gh, upper, &pose, &need));
    assert!(wide.covers(&gh, lower, &pose, &need));
    // The competition camera sees only the upper bed from there.
    let ideal = Camera::default();
    assert!(ideal.covers(&gh, upper, &pose, &need));
    assert!(!ideal.covers(&gh, lower, &pose, &need));
    // And from level 0's view, the upper bed's fruit are below its rim: not covered, whatever
    // the camera.
    let low = wide
        .bed_view(&gh, lower, AisleSide::West, &ViewParams::default())
        .unwrap();
    assert!(wide.covers(&gh, lower, &low, &need));
    assert!(!wide.covers(&gh, upper, &low, &need));
    assert!(!wide.sees_over_rim(&gh, upper, &low));
}

#[test]
fn no_frame_of_the_competition_camera_or_the_d435_covers_two_faces() {
    let gh = Greenhouse::icuas24().unwrap();
    for (name, camera) in cameras() {
        let views = standard_views(&gh, &camera);
        let mut tried = 0;
        for (bed, side, standard) in &views {
            for c in camera.view_candidates(&gh, *bed, standard) {
                for (other, other_side, other_standard) in &views {
                    if other == bed || other_side != side {
                        continue;
                    }
                    // Even with no room to tilt and half a metre more range than its own view.
                    let need = Coverage {
                        room: 0.0,
                        max_range_m: camera.fruit_range(&gh, *other, other_standard) + 0.5,
                    };
                    tried += 1;
                    assert!(
                        !camera.covers(&gh, *other, &c, &need),
                        "{name}: bed {bed}'s candidate {c:?} covers bed {other}"
                    );
                }
            }
        }
        assert!(tried > 1000, "{name}: {tried}");
    }
}

#[test]
fn a_face_its_standard_view_does_not_cover_has_no_other_candidate_and_a_reason() {
    let gh = Greenhouse::icuas24().unwrap();
    let bed = BedId::from_indices(1, 1, 1);
    let ideal = Camera::default();
    let standard = ideal
        .bed_view(&gh, bed, AisleSide::West, &ViewParams::default())
        .unwrap();
    // The competition camera covers every face it has a standard view of.
    for (b, _, pose) in standard_views(&gh, &ideal) {
        let need = ideal.standard_coverage(&gh, b, &pose).unwrap();
        assert!(ideal.covers(&gh, b, &pose, &need), "bed {b}");
    }
    // A narrow camera (a 35° field: 1.9 m wide at 3 m) holds no face's 3.9 m of fruit area.
    let narrow = Camera {
        intrinsics: Intrinsics {
            fx: 1000.0,
            fy: 1000.0,
            ..Intrinsics::default()
        },
        ..Camera::default()
    };
    assert_eq!(
        narrow.standard_coverage(&gh, bed, &standard),
        Err(NotCovered::Clipped)
    );
    assert_eq!(narrow.view_candidates(&gh, bed, &standard), vec![standard]);
    // From just above the tray's rim the lowest fruit are behind it.
    let low = UavPose::level(
        standard.position - nalgebra::Vector3::new(0.0, 0.0, 1.6),
        standard.yaw,
    );
    assert!(!ideal.sees_over_rim(&gh, bed, &low));
    assert_eq!(
        ideal.standard_coverage(&gh, bed, &low),
        Err(NotCovered::UnderRim)
    );
    assert_eq!(ideal.view_candidates(&gh, bed, &low), vec![low]);
    // A pole in the aisle between the standard view and the plants (a pathological greenhouse):
    // the frame still holds the area, but the pole hides part of it.
    let b = gh.bed(bed);
    let mut poled = gh.clone();
    let (x, y) = (b.plant_plane_x() - 1.5, b.slots[1].y);
    poled.obstacles.push(fruitcount_sim::Obstacle {
        kind: ObstacleKind::VerticalPipe,
        shape: fruitcount_sim::geometry::Shape::Box(fruitcount_sim::geometry::Aabb::new(
            Point3::new(x - 0.1, y - 0.1, 0.0),
            Point3::new(x + 0.1, y + 0.1, 9.0),
        )),
    });
    assert!(ideal.pose_room(&poled, bed, &standard).is_some());
    assert_eq!(
        ideal.standard_coverage(&poled, bed, &standard),
        Err(NotCovered::Occluded)
    );
    assert_eq!(
        ideal.view_candidates(&poled, bed, &standard),
        vec![standard]
    );
    // Each reason says what it is.
    for (reason, word) in [
        (NotCovered::UnderRim, "rim"),
        (NotCovered::Clipped, "cuts off"),
        (NotCovered::Occluded, "obstacle"),
    ] {
        assert!(reason.to_string().contains(word), "{reason}");
    }
}
