//! Views fitted to a camera: the bed's whole fruit area in frame, with room for a tilted pass,
//! against the plant models' real fruit and a brute-force check of the projection.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_sim::camera::{
    AisleSide, FRAME_MARGIN_PX, FRUIT_REACH_M, FRUIT_STANDOFF_M, OUTLINE_STEPS, VIEW_CLIP_SLACK_PX,
    ViewParams,
};
use fruitcount_sim::{BedId, CameraProfile, Greenhouse, PlantLibrary, UavPose};

fn profiles() -> Vec<(&'static str, CameraProfile)> {
    [
        ("ideal", include_str!("../../../data/cameras/ideal.toml")),
        (
            "realsense_d435",
            include_str!("../../../data/cameras/realsense_d435.toml"),
        ),
        ("harsh", include_str!("../../../data/cameras/harsh.toml")),
    ]
    .into_iter()
    .map(|(n, t)| (n, CameraProfile::from_toml_str(t, n).unwrap()))
    .collect()
}

#[test]
fn every_fruit_of_the_models_lies_within_the_reach() {
    let library = PlantLibrary::icuas24().unwrap();
    let mut widest: f64 = 0.0;
    let mut deepest: f64 = 0.0;
    for m in &library.models {
        for f in &m.fruits {
            widest = widest.max(f.center.x.abs() + f.semi_axes.x);
            widest = widest.max(f.center.z.abs() + f.semi_axes.z);
            deepest = deepest.max(f.semi_axes.y);
        }
    }
    eprintln!("fruit reach {widest:.3} m, depth {deepest:.3} m");
    assert!(widest <= FRUIT_REACH_M, "{widest}");
    assert!(0.05 + deepest <= FRUIT_STANDOFF_M + 1e-12, "{deepest}");
}

#[test]
fn fitted_views_hold_every_bed_and_keep_the_competition_camera_s() {
    let greenhouse = Greenhouse::icuas24().unwrap();
    let asked = ViewParams::default();
    for (name, profile) in profiles() {
        let camera = profile.camera();
        let fitted = camera.fit_view(&asked, &greenhouse);
        let inner = BedId::from_indices(1, 1, 1);
        let room = camera.view_room(&greenhouse, inner, AisleSide::West, &fitted);
        eprintln!("{name}: {fitted:?}, room {room:?}");
        assert!(room.is_some(), "{name}: no level frame holds a bed");
        if name == "ideal" {
            assert_eq!(
                fitted, asked,
                "the competition camera keeps 3 m and + 0.7 m"
            );
            assert_eq!(room, Some(1.0), "with the whole room");
        }
        // Level, every bed face of an inner aisle is wholly in frame.
        for bed in BedId::all() {
            for side in [AisleSide::West, AisleSide::East] {
                let Ok(pose) = camera.bed_view(&greenhouse, bed, side, &fitted) else {
                    continue;
                };
                if !(1.0..=19.0).contains(&pose.position.x) {
                    continue; // an outer aisle's view is moved in by the planner
                }
                assert!(
                    camera.sees_bed(&greenhouse, bed, &pose, FRAME_MARGIN_PX),
                    "{name}: bed {bed} {side:?} from {fitted:?}"
                );
            }
        }
    }
}

#[test]
fn sees_bed_is_the_projection_of_the_fruit_area() {
    // Against a brute force: sample the fruit area's boundary densely and project each point.
    let greenhouse = Greenhouse::icuas24().unwrap();
    let camera = profiles()[1].1.camera();
    let bed = BedId::new(14).unwrap();
    let b = greenhouse.bed(bed);
    let view = camera.fit_view(&ViewParams::default(), &greenhouse);
    let level = camera
        .bed_view(&greenhouse, bed, AisleSide::West, &view)
        .unwrap();
    let k = camera.intrinsics;
    for roll_deg in [-20.0f64, -12.9, -5.0, 0.0, 5.0, 12.9, 20.0] {
        for pitch_deg in [-8.0f64, -3.0, 0.0, 3.0, 8.0] {
            let pose = UavPose {
                roll: roll_deg.to_radians(),
                pitch: pitch_deg.to_radians(),
                ..level
            };
            let inverse = camera.world_from_camera(&pose).inverse();
            let x = b.plant_plane_x() - FRUIT_STANDOFF_M;
            let (ya, yb) = (b.slots[0].y - FRUIT_REACH_M, b.slots[2].y + FRUIT_REACH_M);
            let (za, zb) = (
                b.plant_center_z() - FRUIT_REACH_M,
                b.plant_center_z() + FRUIT_REACH_M,
            );
            let mut inside = true;
            for i in 0..=200 {
                let t = f64::from(i) / 200.0;
                for (y, z) in [
                    (ya + t * (yb - ya), za),
                    (ya + t * (yb - ya), zb),
                    (ya, za + t * (zb - za)),
                    (yb, za + t * (zb - za)),
                ] {
                    let p = inverse * nalgebra::Point3::new(x, y, z);
                    let ok = k.project(&p).is_some_and(|(u, v)| {
                        u >= FRAME_MARGIN_PX
                            && v >= FRAME_MARGIN_PX
                            && u <= k.width as f64 - 1.0 - FRAME_MARGIN_PX
                            && v <= k.height as f64 - 1.0 - FRAME_MARGIN_PX
                    });
                    inside &= ok;
                }
            }
            assert_eq!(
                camera.sees_bed(&greenhouse, bed, &pose, FRAME_MARGIN_PX),
                inside,
                "roll {roll_deg}°, pitch {pitch_deg}°"
            );
        }
    }
}

#[test]
fn the_d435_frame_that_lost_a_pepper_is_refused_and_the_fitted_view_has_room_for_it() {
    // Mission 0 of evaluation seed 1 with the D435 (before its views were fitted): bed 19
    // west, taken from the paper's 3 m at the bottom-fitted height with roll -12.9° and pitch
    // -3.0°, counted 3 of its 4 peppers.
    let greenhouse = Greenhouse::icuas24().unwrap();
    let camera = profiles()[1].1.camera();
    let bed = BedId::new(19).unwrap();
    let old = camera.fit_bottom(&ViewParams::default(), &greenhouse);
    let tilted = |view: &ViewParams| {
        let level = camera
            .bed_view(&greenhouse, bed, AisleSide::West, view)
            .unwrap();
        UavPose {
            roll: (-12.9f64).to_radians(),
            pitch: (-3.0f64).to_radians(),
            ..level
        }
    };
    assert!(!camera.sees_bed(&greenhouse, bed, &tilted(&old), FRAME_MARGIN_PX));
    // Even level, that view held the fruit area only to within 3 px of the image's sides.
    let level = camera
        .bed_view(&greenhouse, bed, AisleSide::West, &old)
        .unwrap();
    assert!(camera.sees_bed(&greenhouse, bed, &level, 0.0));
    assert!(!camera.sees_bed(&greenhouse, bed, &level, 4.0));
    // The fitted view holds the bed at 8° of roll with 3.2° of pitch, but not at 12.9°: the
    // pilot levels the UAV first.
    let fitted = camera.fit_view(&ViewParams::default(), &greenhouse);
    let room = camera.view_room(&greenhouse, bed, AisleSide::West, &fitted);
    assert_eq!(room, Some(0.8));
}

/// The brute force of [`fruitcount_sim::Camera::holds_view`]: the same points along each edge
/// of the fruit area's outline, projected through the camera's pose, each no nearer the
/// image's edge than the rule allows.
fn holds_view_brute(
    camera: &fruitcount_sim::Camera,
    greenhouse: &Greenhouse,
    bed: BedId,
    view: &UavPose,
    pose: &UavPose,
) -> bool {
    let b = greenhouse.bed(bed);
    let k = camera.intrinsics;
    let margin = |pose: &UavPose, y: f64, z: f64| {
        let from = camera.world_from_camera(pose);
        let toward = (from.translation.vector.x - b.plant_plane_x()).signum();
        let x = b.plant_plane_x() + toward * FRUIT_STANDOFF_M;
        k.project(&(from.inverse() * nalgebra::Point3::new(x, y, z)))
            .map_or(f64::NEG_INFINITY, |(u, v)| {
                u.min(v)
                    .min(k.width as f64 - 1.0 - u)
                    .min(k.height as f64 - 1.0 - v)
            })
    };
    let (ya, yb) = (b.slots[0].y - FRUIT_REACH_M, b.slots[2].y + FRUIT_REACH_M);
    let (za, zb) = (
        b.plant_center_z() - FRUIT_REACH_M,
        b.plant_center_z() + FRUIT_REACH_M,
    );
    (0..=OUTLINE_STEPS).all(|i| {
        let t = i as f64 / OUTLINE_STEPS as f64;
        [
            (ya + t * (yb - ya), za),
            (ya + t * (yb - ya), zb),
            (ya, za + t * (zb - za)),
            (yb, za + t * (zb - za)),
        ]
        .iter()
        .all(|&(y, z)| {
            margin(pose, y, z) >= FRAME_MARGIN_PX.min(margin(view, y, z) - VIEW_CLIP_SLACK_PX)
        })
    })
}

#[test]
fn holds_view_is_sees_bed_where_the_view_has_room_and_bounds_the_loss_where_it_cuts_the_ends() {
    let greenhouse = Greenhouse::icuas24().unwrap();
    let camera = profiles()[1].1.camera();
    let bed = BedId::new(14).unwrap();
    let poses = |level: UavPose| {
        let mut out = Vec::new();
        for roll_deg in [-20.0f64, -8.0, -3.0, -1.0, 0.0, 1.0, 3.0, 8.0, 20.0] {
            for pitch_deg in [-6.0f64, -2.0, 0.0, 2.0, 6.0] {
                for dy in [-0.05, 0.0, 0.05] {
                    let mut p = UavPose {
                        roll: roll_deg.to_radians(),
                        pitch: pitch_deg.to_radians(),
                        ..level
                    };
                    p.position.y += dy;
                    out.push(p);
                }
            }
        }
        out
    };
    // The fitted view holds the whole area with the slack to spare: the rule is sees_bed.
    let fitted = camera.fit_view(&ViewParams::default(), &greenhouse);
    let level = camera
        .bed_view(&greenhouse, bed, AisleSide::West, &fitted)
        .unwrap();
    let room = camera.outline_margins(&greenhouse, bed, &level);
    assert!(
        room.iter()
            .all(|&m| m >= FRAME_MARGIN_PX + VIEW_CLIP_SLACK_PX)
    );
    let mut refused = 0;
    for pose in poses(level) {
        let held = camera.holds_view(&greenhouse, bed, &level, &pose);
        assert_eq!(
            held,
            camera.sees_bed(&greenhouse, bed, &pose, FRAME_MARGIN_PX),
            "{pose:?}"
        );
        assert_eq!(
            held,
            holds_view_brute(&camera, &greenhouse, bed, &level, &pose)
        );
        refused += usize::from(!held);
    }
    assert!(refused > 0);
    // 2.5 m from the plant plane (a view the wall moved closer), the level frame cuts off
    // both ends of the D435's fruit area: sees_bed can never hold there, holds_view can.
    let close = ViewParams {
        standoff_m: 2.5,
        ..fitted
    };
    let level = camera
        .bed_view(&greenhouse, bed, AisleSide::West, &close)
        .unwrap();
    assert!(!camera.sees_bed(&greenhouse, bed, &level, 0.0));
    let (mut held, mut refused) = (0, 0);
    for pose in poses(level) {
        let h = camera.holds_view(&greenhouse, bed, &level, &pose);
        assert_eq!(
            h,
            holds_view_brute(&camera, &greenhouse, bed, &level, &pose),
            "{pose:?}"
        );
        if pose.roll.abs() <= 1e-9 && pose.pitch.abs() <= 1e-9 && pose.position == level.position {
            assert!(h, "the level view holds itself");
        }
        if pose.roll.abs() > 19f64.to_radians() {
            assert!(!h, "a roll of 20° turns the cut ends further out: {pose:?}");
        }
        held += usize::from(h);
        refused += usize::from(!h);
    }
    assert!(held > 1 && refused > 0);
}
