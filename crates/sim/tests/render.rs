//! The renderer against the pinhole model, analytic depth, the standard viewpoint and the
//! figures of which fruit each face shows.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_sim::camera::{AisleSide, ViewParams};
use fruitcount_sim::config::{ICUAS_YAW, Placement, PlantConfig};
use fruitcount_sim::{
    BedId, Camera, Greenhouse, Hit, PlantLibrary, RenderOptions, Renderer, UavPose, World,
};
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;

fn quiet() -> RenderOptions {
    RenderOptions {
        noise_sigma: 0.0,
        seed: 0,
        propellers: false,
    }
}

/// A world with one plant of `model` in `bed`'s middle slot, turned by `yaw`.
fn single_plant(model: &str, bed: i64, yaw: f64) -> World {
    let lib = PlantLibrary::icuas24().unwrap();
    let config = PlantConfig {
        name: format!("single:{model}"),
        plants: vec![Placement {
            bed: BedId::new(bed).unwrap(),
            slot: 1,
            yaw,
            model: lib.get(model).unwrap().clone(),
            texture: 0,
        }],
        mission: None,
    };
    World::new(Greenhouse::icuas24().unwrap(), config)
}

/// The UAV pose of the standard view of `bed` from `side`.
fn standard_view(world: &World, bed: BedId, side: AisleSide) -> UavPose {
    Camera::default()
        .bed_view(&world.greenhouse, bed, side, &ViewParams::default())
        .unwrap()
}

fn pixels_by_hit(frame: &fruitcount_sim::Frame) -> HashMap<Hit, Vec<(usize, usize)>> {
    let mut m: HashMap<Hit, Vec<(usize, usize)>> = HashMap::new();
    for v in 0..frame.height {
        for u in 0..frame.width {
            m.entry(frame.hit(u, v)).or_default().push((u, v));
        }
    }
    m
}

#[test]
fn a_fruit_appears_where_the_pinhole_model_puts_it() {
    // tomato_1: one sphere through the slab centre. Look at it from 2 m, off-axis.
    let world = single_plant("tomato_1", 14, ICUAS_YAW);
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let fruit = &world.fruits[0];
    for (dy, dz) in [(0.0, 0.0), (0.6, -0.3), (-0.8, 0.4)] {
        let cam_pos = Point3::new(10.0 - 2.0, fruit.position.y + dy, fruit.position.z + dz);
        let pose = UavPose::level(cam_pos - Vector3::new(0.2, 0.0, 0.05), 0.0);
        let frame = renderer.render(&pose, &quiet());
        let px = pixels_by_hit(&frame);
        let pts = &px[&Hit::Fruit(0)];
        let (su, sv) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), (u, v)| (a + *u as f64, b + *v as f64));
        let (mu, mv) = (su / pts.len() as f64, sv / pts.len() as f64);
        // What shows is the part of the sphere in front of the card's face, whose outline is
        // the circle where the sphere crosses the face plane (x = 9.95): a circle parallel to
        // the image plane, so its image is a circle around the projection of its centre.
        let face_centre = fruit.position - Vector3::new(0.05, 0.0, 0.0);
        let p_cam = frame.world_from_camera.inverse() * face_centre;
        let (pu, pv) = camera.intrinsics.project(&p_cam).unwrap();
        assert!(
            (mu - pu).abs() < 0.25 && (mv - pv).abs() < 0.25,
            "({mu}, {mv}) vs ({pu}, {pv})"
        );
        // Its outline is where the sphere (r = 0.1) leaves the card's face 5 cm in front of its
        // centre: a circle of radius sqrt(0.1^2 - 0.05^2) in a plane parallel to the image,
        // which projects to a circle of radius f r / Z.
        let z_face = 9.95 - cam_pos.x;
        let r_px = camera.intrinsics.fx * (0.1f64 * 0.1 - 0.05 * 0.05).sqrt() / z_face;
        let area = std::f64::consts::PI * r_px * r_px;
        let ratio = pts.len() as f64 / area;
        assert!((0.97..1.03).contains(&ratio), "area ratio {ratio}");
    }
}

#[test]
fn depth_is_the_analytic_distance_to_the_slab_face() {
    // The empty plant: the slab's -x face is at x = 9.95 when seen from the west.
    let world = single_plant("plant", 14, ICUAS_YAW);
    let renderer = Renderer::new(&world, Camera::default());
    let pose = UavPose::level(Point3::new(7.3, 13.5, 3.85), 0.0);
    let frame = renderer.render(&pose, &quiet());
    let cam = frame.world_from_camera.translation.vector;
    let mut checked = 0;
    for v in 0..frame.height {
        for u in 0..frame.width {
            if frame.hit(u, v) == Hit::Plant(0) {
                let want = 9.95 - cam.x; // optical axis along +x: depth = x distance
                let got = f64::from(frame.depth[v * frame.width + u]);
                assert!(
                    (got - want).abs() < 2e-4,
                    "pixel ({u}, {v}): {got} vs {want}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 10_000, "{checked} slab pixels");
}

#[test]
fn depth_follows_the_optical_axis_when_the_camera_tilts() {
    // Pitched down by 20 deg: a point at pixel (u, v) with depth d back-projects onto the slab.
    let world = single_plant("plant", 14, ICUAS_YAW);
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let pose = UavPose {
        position: Point3::new(7.3, 13.4, 4.6),
        roll: 0.05,
        pitch: 0.35,
        yaw: 0.1,
    };
    let frame = renderer.render(&pose, &quiet());
    let mut checked = 0;
    for v in (0..frame.height).step_by(7) {
        for u in (0..frame.width).step_by(7) {
            if frame.hit(u, v) == Hit::Plant(0) {
                let d = f64::from(frame.depth[v * frame.width + u]);
                let p =
                    frame.world_from_camera * camera.intrinsics.back_project(u as f64, v as f64, d);
                // On the card's west face, or on its top edge (seen from above).
                let on_face = (p.x - 9.95).abs() < 5e-4 && (p.z - 3.9).abs() <= 0.5 + 5e-4;
                let on_top =
                    (p.z - 4.4).abs() < 5e-4 && (9.95 - 5e-4..=10.05 + 5e-4).contains(&p.x);
                assert!(on_face || on_top, "({u}, {v}) -> {p}");
                checked += 1;
            }
        }
    }
    assert!(checked > 100);
}

#[test]
fn the_standard_viewpoint_sees_the_three_plants_of_a_bed_whole() {
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    for bed in [2, 14, 27] {
        let bed = BedId::new(bed).unwrap();
        for side in [AisleSide::West, AisleSide::East] {
            let pose = standard_view(&world, bed, side);
            let frame = renderer.render(&pose, &RenderOptions::default());
            let px = pixels_by_hit(&frame);
            let inv = frame.world_from_camera.inverse();
            let b = world.greenhouse.bed(bed);
            for (slot, centre) in b.slots.iter().enumerate() {
                // The corners of the card's near face above the earth (its foot is buried in
                // it) all project inside the image, clear of the edges.
                let face_x = if side == AisleSide::West { -0.05 } else { 0.05 };
                let foot = (centre.z - 0.5).max(b.earth.max.z) + 0.005;
                let mut lo = (f64::MAX, f64::MAX);
                let mut hi = (f64::MIN, f64::MIN);
                for (dy, z) in [
                    (-0.5, foot),
                    (-0.5, centre.z + 0.5),
                    (0.5, foot),
                    (0.5, centre.z + 0.5),
                ] {
                    let p = inv * Point3::new(centre.x + face_x, centre.y + dy, z);
                    let (u, v) = camera.intrinsics.project(&p).unwrap();
                    assert!(
                        u > 2.0 && u < 637.0 && v > 2.0 && v < 477.0,
                        "bed {bed} slot {slot}: ({u}, {v})"
                    );
                    lo = (lo.0.min(u), lo.1.min(v));
                    hi = (hi.0.max(u), hi.1.max(v));
                }
                // Inside that quadrilateral, nothing but the card and its fruit is seen.
                let Some(plant) = world
                    .plants
                    .iter()
                    .position(|p| p.bed == bed && p.slot == slot)
                else {
                    continue;
                };
                let mut foreign = 0;
                let mut total = 0;
                for v in (lo.1.ceil() as usize + 1)..(hi.1.floor() as usize) {
                    for u in (lo.0.ceil() as usize + 1)..(hi.0.floor() as usize) {
                        total += 1;
                        match frame.hit(u, v) {
                            Hit::Plant(p) if p as usize == plant => {}
                            Hit::Fruit(f) if world.fruits[f as usize].plant == plant => {}
                            h => {
                                foreign += 1;
                                if foreign < 4 {
                                    eprintln!("({u}, {v}): {h:?}");
                                }
                            }
                        }
                    }
                }
                assert!(
                    foreign == 0,
                    "bed {bed} {side:?} slot {slot}: {foreign} of {total} pixels occluded"
                );
                assert!(px.contains_key(&Hit::Plant(plant as u32)));
            }
        }
    }
}

#[test]
fn plants_on_the_shelf_line_behind_are_farther_than_5_m() {
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let mut behind = 0;
    for bed in [4, 14, 23] {
        let bed = BedId::new(bed).unwrap();
        for side in [AisleSide::West, AisleSide::East] {
            let pose = standard_view(&world, bed, side);
            let frame = renderer.render(&pose, &quiet());
            let line_x = world.greenhouse.bed(bed).plant_plane_x();
            for (i, id) in frame.ids.iter().enumerate() {
                let plant = match Hit::decode(*id) {
                    Hit::Plant(p) => p as usize,
                    Hit::Fruit(f) => world.fruits[f as usize].plant,
                    _ => continue,
                };
                let x = world.plants[plant].world_from_model.translation.vector.x;
                if (x - line_x).abs() > 1.0 {
                    behind += 1;
                    let d = frame.depth[i];
                    assert!(
                        d.is_nan() || d > 5.0,
                        "a plant of another shelf line at {d} m"
                    );
                }
            }
        }
    }
    assert!(
        behind > 1000,
        "the shelf lines behind are in view ({behind} px)"
    );
}

#[test]
fn the_propellers_occupy_the_top_rows_only() {
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let pose = standard_view(&world, BedId::new(14).unwrap(), AisleSide::West);
    let frame = renderer.render(&pose, &RenderOptions::default());
    let px = pixels_by_hit(&frame);
    for which in 0..2u8 {
        let pts = &px[&Hit::Propeller(which)];
        assert!(pts.len() > 1500, "propeller {which}: {} px", pts.len());
        assert!(
            pts.iter().all(|(_, v)| *v < 200),
            "propeller {which} below row 200"
        );
        // Left propeller on the left half, right on the right.
        let mean_u = pts.iter().map(|(u, _)| *u as f64).sum::<f64>() / pts.len() as f64;
        assert!(
            if which == 0 {
                mean_u < 200.0
            } else {
                mean_u > 440.0
            },
            "propeller {which} at u {mean_u}"
        );
        // Nearer than the depth camera's range.
        for (u, v) in pts {
            assert!(frame.depth[v * frame.width + u].is_nan());
        }
    }
    let without = renderer.render(
        &pose,
        &RenderOptions {
            propellers: false,
            ..Default::default()
        },
    );
    assert!(!pixels_by_hit(&without).contains_key(&Hit::Propeller(0)));
}

#[test]
fn propellers_cover_is_whether_a_rendered_blade_pixel_lies_in_the_polygon() {
    let world = World::scenario("eval_4").unwrap();
    let renderer = Renderer::new(&world, Camera::default());
    let pose = standard_view(&world, BedId::new(14).unwrap(), AisleSide::West);
    let frame = renderer.render(&pose, &RenderOptions::default());
    let blades: Vec<(usize, usize)> = pixels_by_hit(&frame)
        .into_iter()
        .filter(|(h, _)| matches!(h, Hit::Propeller(_)))
        .flat_map(|(_, p)| p)
        .collect();
    // Axis-aligned boxes against the rendered frame's blade pixels, both windings.
    let (w, h) = (frame.width as f64, frame.height as f64);
    let boxes = [
        (0.0, 0.0, w - 1.0, h - 1.0),
        (0.0, 200.0, w - 1.0, h - 1.0),
        (0.0, 0.0, 100.0, 60.0),
        (w - 101.0, 0.0, w - 1.0, 60.0),
        (250.0, 0.0, 390.0, 100.0),
        (100.0, 100.0, 540.0, 400.0),
        (-50.0, -50.0, w + 50.0, 40.0),
    ];
    let mut seen = [false; 2];
    for (u0, v0, u1, v1) in boxes {
        let brute = blades.iter().any(|&(u, v)| {
            let (u, v) = (u as f64, v as f64);
            u >= u0 && u <= u1 && v >= v0 && v <= v1
        });
        let ccw = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)];
        let mut cw = ccw;
        cw.reverse();
        assert_eq!(renderer.propellers_cover(&ccw), brute, "{ccw:?}");
        assert_eq!(renderer.propellers_cover(&cw), brute, "{cw:?}");
        seen[usize::from(brute)] = true;
    }
    assert_eq!(seen, [true, true], "boxes both clear of and over a blade");
    assert!(renderer.propellers_cover(&[(0.0, 0.0), (w - 1.0, 0.0), (0.0, h - 1.0)]));
    assert!(!renderer.propellers_cover(&[(0.0, 0.0), (w, 0.0)]));
}

#[test]
fn each_face_shows_the_fruit_the_figures_say() {
    // For every model: with yaw +1.5707 its +y face looks west. Rendered from the west it must
    // show n_seen_from_plus_y distinct fruits, from the east n_seen_from_minus_y.
    let lib = PlantLibrary::icuas24().unwrap();
    let camera = Camera::default();
    for model in &lib.models {
        let world = single_plant(&model.name, 14, ICUAS_YAW);
        let renderer = Renderer::new(&world, camera.clone());
        for (side, face) in [(AisleSide::West, 1.0), (AisleSide::East, -1.0)] {
            let pose = standard_view(&world, BedId::new(14).unwrap(), side);
            let frame = renderer.render(&pose, &quiet());
            let px = pixels_by_hit(&frame);
            let seen = px.keys().filter(|h| matches!(h, Hit::Fruit(_))).count();
            assert_eq!(
                seen,
                model.fruit_count_seen_from(face),
                "{} from {side:?}",
                model.name
            );
            for (hit, pts) in &px {
                if let Hit::Fruit(_) = hit {
                    assert!(
                        pts.len() > 120,
                        "{} {side:?}: a fruit of {} px",
                        model.name,
                        pts.len()
                    );
                }
            }
        }
    }
}

#[test]
fn the_same_seed_and_pose_give_identical_bytes() {
    let world = World::random(7).unwrap();
    let camera = Camera::default();
    let pose = standard_view(&world, BedId::new(5).unwrap(), AisleSide::East);
    let a = Renderer::new(&world, camera.clone()).render(
        &pose,
        &RenderOptions {
            seed: 3,
            ..Default::default()
        },
    );
    let b = Renderer::new(&World::random(7).unwrap(), camera.clone()).render(
        &pose,
        &RenderOptions {
            seed: 3,
            ..Default::default()
        },
    );
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.ids, b.ids);
    assert!(
        a.depth
            .iter()
            .zip(&b.depth)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    // One thread or many: the same frame.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let renderer = Renderer::new(&world, camera.clone());
    let c = pool.install(|| {
        renderer.render(
            &pose,
            &RenderOptions {
                seed: 3,
                ..Default::default()
            },
        )
    });
    assert_eq!(a.rgb, c.rgb);
    let d = renderer.render(
        &pose,
        &RenderOptions {
            seed: 4,
            ..Default::default()
        },
    );
    assert_ne!(a.rgb, d.rgb, "another noise seed gives other noise");
}

#[test]
fn image_noise_has_the_configured_sigma() {
    let world = World::scenario("eval_1").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let pose = standard_view(&world, BedId::new(13).unwrap(), AisleSide::West);
    let clean = renderer.render(&pose, &quiet());
    let noisy = renderer.render(
        &pose,
        &RenderOptions {
            propellers: false,
            ..Default::default()
        },
    );
    // Over channels that are not clipped (strictly between 8 and 247), the difference is the
    // noise, quantised to 1/255.
    let diffs: Vec<f64> = clean
        .rgb
        .iter()
        .zip(&noisy.rgb)
        .filter(|(c, _)| **c > 8 && **c < 247)
        .map(|(c, n)| (f64::from(*n) - f64::from(*c)) / 255.0)
        .collect();
    let n = diffs.len() as f64;
    let mean = diffs.iter().sum::<f64>() / n;
    let sd = (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(n > 100_000.0);
    assert!(mean.abs() < 3e-4, "mean {mean}");
    // Quantisation adds (1/255)^2 / 12 to the variance.
    let want = (0.007f64.powi(2) + (1.0 / 255.0f64).powi(2) / 12.0).sqrt();
    assert!((sd / want - 1.0).abs() < 0.08, "sd {sd} vs {want}");
}

#[test]
fn hit_codes_round_trip() {
    let mut hits = vec![
        Hit::Nothing,
        Hit::Ground,
        Hit::Propeller(0),
        Hit::Propeller(1),
        Hit::Post,
        Hit::Pipe,
    ];
    for b in BedId::all() {
        hits.push(Hit::Tray(b));
        hits.push(Hit::Earth(b));
    }
    for i in [0, 1, 80, 65_000] {
        hits.push(Hit::Plant(i));
        hits.push(Hit::Fruit(i));
    }
    for h in hits {
        assert_eq!(Hit::decode(h.encode()), h);
    }
}

#[test]
fn colours_are_the_fitted_gazebo_colours() {
    // A tomato facing the camera is (255, 47, 48) in the Gazebo frames; the tray's front wall
    // (vertical wood) about (156, 124, 42).
    let world = single_plant("tomato_1", 14, ICUAS_YAW);
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let pose = standard_view(&world, BedId::new(14).unwrap(), AisleSide::West);
    let frame = renderer.render(&pose, &quiet());
    let cam_from_world = frame.world_from_camera.inverse();
    let (u, v) = camera
        .intrinsics
        .project(&(cam_from_world * world.fruits[0].position))
        .unwrap();
    let i = (v.round() as usize * frame.width + u.round() as usize) * 3;
    let rgb = &frame.rgb[i..i + 3];
    assert_eq!(rgb[0], 255);
    assert!(
        (44..=50).contains(&rgb[1]) && (44..=50).contains(&rgb[2]),
        "{rgb:?}"
    );
    let tray = world.greenhouse.bed(BedId::new(14).unwrap()).tray;
    let p = Point3::new(tray.min.x, 13.0, tray.min.z + 0.6);
    let (u, v) = camera.intrinsics.project(&(cam_from_world * p)).unwrap();
    let i = (v.round() as usize * frame.width + u.round() as usize) * 3;
    let rgb = &frame.rgb[i..i + 3];
    assert!(
        rgb[0].abs_diff(156) <= 4 && rgb[1].abs_diff(124) <= 4 && rgb[2].abs_diff(42) <= 4,
        "{rgb:?}"
    );
}

fn profile(name: &str) -> fruitcount_sim::CameraProfile {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/cameras")
        .join(format!("{name}.toml"));
    fruitcount_sim::CameraProfile::load(&path).unwrap()
}

#[test]
fn the_ideal_profile_gives_the_renderers_own_bytes() {
    let world = single_plant("tomato_3", 14, ICUAS_YAW);
    let ideal = profile("ideal");
    assert!(ideal.is_ideal());
    let renderer = Renderer::new(&world, ideal.camera());
    let pose = standard_view(&world, BedId::new(14).unwrap(), AisleSide::West);
    let options = RenderOptions {
        seed: 7,
        ..RenderOptions::default()
    };
    let today = renderer.render(&pose, &options);
    let moving = fruitcount_sim::Motion {
        velocity: Vector3::new(0.0, 1.0, 0.0),
        ..Default::default()
    };
    assert!(same_bytes(
        &renderer.capture(&pose, &moving, &options, &ideal),
        &today
    ));
    // The developing path itself, with every effect at identity, is byte-identical too.
    let poses = renderer.sub_frame_poses(&pose, &moving, &ideal);
    assert_eq!(poses.len(), 1);
    assert!(same_bytes(
        &renderer.develop(&poses, &options, &ideal),
        &today
    ));
}

/// Colour, depth (bit for bit, NaN included) and ids equal.
fn same_bytes(a: &fruitcount_sim::Frame, b: &fruitcount_sim::Frame) -> bool {
    let bits = |f: &fruitcount_sim::Frame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    (a.width, a.height) == (b.width, b.height)
        && a.rgb == b.rgb
        && a.ids == b.ids
        && bits(a) == bits(b)
}

#[test]
fn motion_blur_smears_by_speed_times_exposure_times_focal_over_depth() {
    // A tomato on its card 3 m ahead; the UAV passes along the aisle at 2 m/s with a 40 ms
    // exposure: the plant plane smears by v e f / d = 2 × 0.04 × 381.362 / 3 = 10.2 px.
    let world = single_plant("tomato_1", 14, ICUAS_YAW);
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let pose = standard_view(&world, BedId::new(14).unwrap(), AisleSide::West);
    let (v, e, d) = (2.0, 0.04, 3.0);
    let expected = v * e * camera.intrinsics.fx / d;
    let blur = fruitcount_sim::CameraProfile {
        exposure_time_s: e,
        noise_sigma: 0.0,
        ..Default::default()
    };
    let motion = fruitcount_sim::Motion {
        velocity: Vector3::new(0.0, v, 0.0),
        ..Default::default()
    };
    let sharp = renderer.render(&pose, &quiet());
    let smeared = renderer.capture(&pose, &motion, &quiet(), &blur);
    assert_ne!(sharp.rgb, smeared.rgb);
    let n = renderer.sub_frame_poses(&pose, &motion, &blur).len();
    // The fruit's rows and a window of columns around it.
    let fruit: Vec<(usize, usize)> = pixels_by_hit(&sharp)
        .into_iter()
        .filter(|(h, _)| matches!(h, Hit::Fruit(_)))
        .flat_map(|(_, p)| p)
        .collect();
    assert!(fruit.len() > 100);
    let (u0, u1) = (
        fruit.iter().map(|p| p.0).min().unwrap() - 30,
        fruit.iter().map(|p| p.0).max().unwrap() + 30,
    );
    let (v0, v1) = (
        fruit.iter().map(|p| p.1).min().unwrap(),
        fruit.iter().map(|p| p.1).max().unwrap(),
    );
    let at = |f: &fruitcount_sim::Frame, u: f64, v: usize, c: usize| -> f64 {
        let (i, t) = (u.floor() as usize, u - u.floor());
        let p = |u: usize| f64::from(f.rgb[(v * f.width + u) * 3 + c]);
        p(i) * (1.0 - t) + p(i + 1) * t
    };
    // The sharp frame shifted to each sub-frame's place and averaged, for a smear of `l` px.
    let misfit = |l: f64| -> f64 {
        let mut err = 0.0;
        for v in v0..=v1 {
            for u in u0..=u1 {
                for c in 0..3 {
                    let model: f64 = (0..n)
                        .map(|k| {
                            at(
                                &sharp,
                                u as f64 + l * ((k as f64 + 0.5) / n as f64 - 0.5),
                                v,
                                c,
                            )
                        })
                        .sum::<f64>()
                        / n as f64;
                    err +=
                        (model - f64::from(smeared.rgb[(v * smeared.width + u) * 3 + c])).powi(2);
                }
            }
        }
        err
    };
    let best = (0..=200)
        .map(|i| f64::from(i) * 0.1)
        .min_by(|a, b| misfit(*a).total_cmp(&misfit(*b)))
        .unwrap();
    assert!(
        (best - expected).abs() < 0.1 * expected,
        "smear {best:.2} px, expected {expected:.2} px"
    );
}

#[test]
fn every_shipped_camera_profile_loads_and_develops() {
    let world = single_plant("tomato_3", 14, ICUAS_YAW);
    for name in ["ideal", "realsense_d435", "harsh"] {
        let p = profile(name);
        assert_eq!(p.name, name);
        let camera = p.camera();
        let renderer = Renderer::new(&world, camera.clone());
        let pose = camera
            .bed_view(
                &world.greenhouse,
                BedId::new(14).unwrap(),
                AisleSide::West,
                &ViewParams::default(),
            )
            .unwrap();
        let f = renderer.capture(&pose, &Default::default(), &RenderOptions::default(), &p);
        assert_eq!(
            (f.width, f.height),
            (camera.intrinsics.width, camera.intrinsics.height)
        );
        assert_eq!(f.rgb.len(), f.width * f.height * 3);
        let seen = f.depth.iter().filter(|d| d.is_finite()).count();
        assert!(seen > f.depth.len() / 2, "{name}: {seen} returns");
    }
    assert_eq!(profile("realsense_d435").intrinsics().width, 848);
}
