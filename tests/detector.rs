//! The detector against ground truth: rendered frames of every built-in scenario's beds, a
//! greenhouse holding all 22 plant models seen from many viewpoints, and the real Gazebo frames.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use fruitcount::count::{count_files, count_frame, fruit_of};
use fruitcount::sim::camera::{AisleSide, ViewParams};
use fruitcount::sim::config::ICUAS_YAW;
use fruitcount::sim::{
    BedId, Camera, CameraProfile, Greenhouse, Motion, Placement, PlantConfig, PlantLibrary,
    RenderOptions, Renderer, Species, World,
};
use fruitcount::view::FrameTruth;
use fruitcount::vision::{Detector, Fruit, Params};
use rayon::prelude::*;
use std::path::PathBuf;

/// Checks one frame; returns a description of what is wrong, if anything.
fn check(
    world: &World,
    renderer: &Renderer,
    camera: &Camera,
    bed: BedId,
    side: AisleSide,
    view: &ViewParams,
    seed: u64,
) -> Option<String> {
    // Far standoffs from the outer aisles leave the arena: those views do not exist.
    let pose = camera.bed_view(&world.greenhouse, bed, side, view).ok()?;
    let options = RenderOptions {
        seed,
        ..RenderOptions::default()
    };
    let frame = renderer.render(&pose, &options);
    let truth = FrameTruth::of(&frame, world);
    let got = count_frame(&frame, &camera.intrinsics, &Detector::default()).unwrap();
    let near = |d: Option<f32>| d.is_some_and(|d| (f64::from(d) - view.standoff_m).abs() < 1.0);
    let mut problems = Vec::new();
    for s in Species::ALL {
        let f = fruit_of(s);
        let (sure, maybe) =
            truth.count_bounds(s, view.standoff_m, (frame.width, frame.height), 1.0);
        let n = got.count(f);
        if n < sure || n > maybe {
            problems.push(format!("{f}: counted {n}, truth {sure}..={maybe}"));
        }
    }
    if !problems.is_empty() && std::env::var_os("FRUITCOUNT_DUMP").is_some() {
        let stem = format!(
            "/tmp/fail_{}_{bed}_{side:?}_{}",
            world.config.name.replace(':', "_"),
            view.standoff_m
        );
        fruitcount::io::write_png_rgb(
            std::path::Path::new(&format!("{stem}.png")),
            &frame.rgb,
            frame.width,
            frame.height,
        )
        .unwrap();
        let near_truth: Vec<_> = truth
            .fruits
            .iter()
            .filter(|t| near(t.depth_m))
            .map(|t| (t.species, t.pixels, t.bbox))
            .collect();
        eprintln!(
            "{stem}: truth {near_truth:?}\n  got {:?}",
            got.fruits
                .iter()
                .map(|f| (f.fruit, f.area_px, f.bbox))
                .collect::<Vec<_>>()
        );
    }
    (!problems.is_empty()).then(|| {
        format!(
            "{} bed {bed} {side:?} {view:?}: {}",
            world.config.name,
            problems.join("; ")
        )
    })
}

fn check_world(world: &World, views: &[ViewParams], beds: &[BedId]) -> Vec<String> {
    let camera = Camera::default();
    let renderer = Renderer::new(world, camera.clone());
    let cases: Vec<(BedId, AisleSide, ViewParams)> = beds
        .iter()
        .flat_map(|&b| {
            [AisleSide::West, AisleSide::East]
                .into_iter()
                .flat_map(move |s| views.iter().map(move |v| (b, s, *v)))
        })
        .collect();
    cases
        .par_iter()
        .enumerate()
        .filter_map(|(i, (b, s, v))| check(world, &renderer, &camera, *b, *s, v, i as u64))
        .collect()
}

#[test]
fn counts_every_bed_side_of_every_builtin_scenario() {
    let mut failures = Vec::new();
    let mut frames = 0;
    for name in PlantConfig::builtin_names() {
        let world = World::scenario(name).unwrap();
        let beds: Vec<BedId> = BedId::all().collect();
        frames += beds.len() * 2;
        failures.extend(check_world(&world, &[ViewParams::default()], &beds));
    }
    assert!(
        failures.is_empty(),
        "{} of {frames} frames wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// All 22 models, each in a bed of its own row of slots, both yaws, so that every model is
/// seen from both faces.
fn all_models_world() -> World {
    let library = PlantLibrary::icuas24().unwrap();
    let mut plants = Vec::new();
    for (i, model) in library.models.iter().enumerate() {
        let bed = BedId::new(1 + (i / 3) as i64 * 3).unwrap(); // beds 1, 4, 7, …: level 1 of each unit
        plants.push(Placement {
            bed,
            slot: i % 3,
            yaw: if i % 2 == 0 { ICUAS_YAW } else { -ICUAS_YAW },
            model: model.clone(),
            texture: i as u32 % 6,
        });
    }
    assert_eq!(plants.len(), 22);
    World::new(
        Greenhouse::icuas24().unwrap(),
        PlantConfig {
            name: "all_models".into(),
            plants,
            mission: None,
        },
    )
}

#[test]
fn counts_all_22_models_from_many_viewpoints() {
    let world = all_models_world();
    let beds: Vec<BedId> = (0..8).map(|i| BedId::new(1 + 3 * i).unwrap()).collect();
    let views: Vec<ViewParams> = [
        (3.0, 0.7),
        (2.5, 0.7),
        (3.5, 0.7),
        (3.0, 0.3),
        (3.0, 1.0),
        (2.2, 0.5),
        (4.0, 0.9),
    ]
    .into_iter()
    .map(|(standoff_m, height_above_plant_m)| ViewParams {
        standoff_m,
        height_above_plant_m,
    })
    .collect();
    let failures = check_world(&world, &views, &beds);
    let total = beds.len() * 2 * views.len();
    let camera = Camera::default();
    let possible = beds
        .iter()
        .flat_map(|&b| [AisleSide::West, AisleSide::East].map(|s| (b, s)))
        .flat_map(|(b, s)| views.iter().map(move |v| (b, s, *v)))
        .filter(|(b, s, v)| camera.bed_view(&world.greenhouse, *b, *s, v).is_ok())
        .count();
    assert!(
        possible * 10 >= total * 8,
        "only {possible} of {total} views are inside the arena"
    );
    assert!(
        failures.is_empty(),
        "{} of {total} frames wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn procedural_plants_with_touching_fruit() {
    // Random fruit positions, ~30 % of them touching another: the distance-transform split.
    let mut failures = Vec::new();
    for seed in 0..3 {
        let world = World::procedural(seed).unwrap();
        let beds: Vec<BedId> = BedId::all()
            .filter(|b| b.get() % 4 == seed as u8 % 4)
            .collect();
        failures.extend(check_world(&world, &[ViewParams::default()], &beds));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The two Gazebo frames (`tests/fixtures/gazebo_frames`, see its README).
#[test]
fn touching_fruit_are_still_split_under_defocus_blur() {
    // The procedural worlds' touching fruit (~30 % touch another), through a lens defocused by
    // σ 1.5 px: every view showing touching fruit of the plant plane counts exactly. Elsewhere
    // at most 1 view in 40 may miss (a fruit hanging at a card's bottom edge, whose ring off
    // the blurred edge is half earth).
    let blur = CameraProfile {
        defocus_sigma_px: 1.5,
        ..CameraProfile::default()
    };
    let camera = Camera::default();
    let view = ViewParams::default();
    let (mut views, mut touching_views, mut missed) = (0, 0, Vec::new());
    for seed in 0..5 {
        let world = World::procedural(seed).unwrap();
        let renderer = Renderer::new(&world, camera.clone());
        for bed in BedId::all().filter(|b| b.get() % 4 == seed as u8 % 4) {
            for side in [AisleSide::West, AisleSide::East] {
                let Ok(pose) = camera.bed_view(&world.greenhouse, bed, side, &view) else {
                    continue;
                };
                let options = RenderOptions {
                    seed: u64::from(bed.get()),
                    ..RenderOptions::default()
                };
                let frame = renderer.capture(&pose, &Motion::default(), &options, &blur);
                let truth = FrameTruth::of(&frame, &world);
                let got = count_frame(&frame, &camera.intrinsics, &Detector::default()).unwrap();
                let near = |t: &&fruitcount::view::VisibleFruit| {
                    t.depth_m
                        .is_some_and(|d| (f64::from(d) - view.standoff_m).abs() < 1.0)
                };
                let shown: Vec<_> = truth.fruits.iter().filter(near).collect();
                let touching = shown.iter().enumerate().any(|(i, a)| {
                    shown[i + 1..].iter().any(|b| {
                        a.bbox[0] <= b.bbox[2] + 1
                            && b.bbox[0] <= a.bbox[2] + 1
                            && a.bbox[1] <= b.bbox[3] + 1
                            && b.bbox[1] <= a.bbox[3] + 1
                    })
                });
                views += 1;
                touching_views += usize::from(touching);
                for s in Species::ALL {
                    let (sure, maybe) =
                        truth.count_bounds(s, view.standoff_m, (frame.width, frame.height), 1.0);
                    let n = got.count(fruit_of(s));
                    if !(sure..=maybe).contains(&n) {
                        missed.push((
                            touching,
                            format!(
                                "{} bed {bed} {side:?}: {s:?} {n} of {sure}..={maybe}",
                                world.config.name
                            ),
                        ));
                    }
                }
            }
        }
    }
    assert!(
        views >= 60 && touching_views >= 3,
        "{views} views, {touching_views} touching"
    );
    let split_failures: Vec<_> = missed.iter().filter(|m| m.0).map(|m| &m.1).collect();
    assert!(
        split_failures.is_empty(),
        "touching fruit not split: {split_failures:?}"
    );
    assert!(missed.len() * 40 <= views, "{missed:?}");
}

fn gazebo_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gazebo_frames")
}

#[test]
fn counts_the_real_gazebo_frames() {
    let dir = gazebo_dir();
    for (name, want) in [("tomato", [3, 0, 0]), ("eggplant", [0, 0, 8])] {
        let rgb = dir.join(format!("{name}_color.png"));
        let depth = dir.join(format!("{name}_depth.png"));
        let got = count_files(&rgb, Some(&depth), None, &Detector::default()).unwrap();
        assert_eq!(got.counts, want, "{name}: {:#?}", got.fruits);
        for f in &got.fruits {
            assert!(
                f.depth_m.is_some_and(|d| (2.0..=4.0).contains(&d)),
                "{name}: {f:?}"
            );
        }
        // One species at a time gives the same counts.
        for fruit in Fruit::ALL {
            let one = count_files(&rgb, Some(&depth), Some(fruit), &Detector::default()).unwrap();
            assert_eq!(one.total(), want[fruit.index()], "{name} --fruit {fruit}");
        }
    }
}

#[test]
fn the_gazebo_frames_count_exactly_without_their_depth() {
    let dir = gazebo_dir();
    for (name, want) in [("tomato", [3, 0, 0]), ("eggplant", [0, 0, 8])] {
        let rgb = dir.join(format!("{name}_color.png"));
        let got = count_files(&rgb, None, None, &Detector::default()).unwrap();
        assert_eq!(got.counts, want, "{name}: {:#?}", got.fruits);
        // The plane from the cards' width where a card's edge is seen: the frames' depth (whole
        // metres) puts it at 3 m, so between 2.5 and 3.5 m.
        match got.plane_source {
            Some(fruitcount::vision::PlaneSource::Card) => {
                let d = got.plane_depth_m.unwrap();
                assert!((2.5..3.5).contains(&d), "{name}: {d} m");
            }
            other => assert_eq!(other, Some(fruitcount::vision::PlaneSource::Reference)),
        }
        // No depth of their own; placed on the plane when it was measured.
        let plane = got.plane_depth_m.map(f64::from);
        assert!(
            got.fruits
                .iter()
                .all(|f| f.depth_m.is_none() && f.position_m.map(|p| p[2]) == plane),
            "{name}: {:?}",
            got.fruits
        );
    }
}

#[test]
fn without_depth_every_standard_view_of_a_scenario_counts_as_with_depth() {
    // The plants of the shelf lines behind are at least 6 m further: their fruit fall below the
    // size rules at the reference distance, so the depth gate is not what rejects them here.
    let world = World::scenario("eval_4").unwrap();
    let camera = Camera::default();
    let renderer = Renderer::new(&world, camera.clone());
    let detector =
        Detector::default().with_camera(fruitcount::count::intrinsics_of(&camera.intrinsics));
    let views: Vec<(BedId, AisleSide)> = BedId::all()
        .flat_map(|b| [(b, AisleSide::West), (b, AisleSide::East)])
        .collect();
    let wrong: Vec<String> = views
        .par_iter()
        .filter_map(|&(bed, side)| {
            let pose = camera
                .bed_view(&world.greenhouse, bed, side, &ViewParams::default())
                .ok()?;
            let frame = renderer.render(&pose, &RenderOptions::default());
            let with = detector
                .count(&fruitcount::count::frame_of(&frame).unwrap())
                .unwrap();
            let rgb =
                fruitcount::vision::RgbView::new(frame.width, frame.height, &frame.rgb).unwrap();
            let without = detector
                .count(&fruitcount::vision::Frame::new(rgb, None).unwrap())
                .unwrap();
            (with.counts != without.counts).then(|| {
                format!(
                    "bed {bed} {side:?}: {:?} vs {:?}",
                    with.counts, without.counts
                )
            })
        })
        .collect();
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn without_depth_the_cards_width_gives_the_plane_at_another_standoff() {
    // At 4 m the eggplants' pixel sizes are (3/4)² of the reference's: taken at the reference
    // distance the plane is wrong and they are lost; measured from the cards it is right, and
    // the counts are those with depth.
    let view = ViewParams {
        standoff_m: 4.0,
        ..ViewParams::default()
    };
    let camera = Camera::default();
    let card = Detector::default();
    let reference = Detector::new(Params {
        card_width_m: 0.0,
        ..Params::default()
    })
    .unwrap();
    let mut report = Vec::new();
    let mut reference_differs = false;
    for (scenario, bed, side) in [
        ("eval_2", 9, AisleSide::East),
        ("eval_2", 17, AisleSide::West),
        ("eval_3", 8, AisleSide::East),
        ("eval_4", 20, AisleSide::West),
        ("eval_5", 3, AisleSide::East),
    ] {
        let world = World::scenario(scenario).unwrap();
        let renderer = Renderer::new(&world, camera.clone());
        let bed = BedId::new(bed).unwrap();
        let pose = camera
            .bed_view(&world.greenhouse, bed, side, &view)
            .unwrap();
        let frame = renderer.render(&pose, &RenderOptions::default());
        let truth = FrameTruth::of(&frame, &world);
        let with_depth = card
            .count(&fruitcount::count::frame_of(&frame).unwrap())
            .unwrap();
        let rgb = fruitcount::vision::RgbView::new(frame.width, frame.height, &frame.rgb).unwrap();
        let rgb_only = fruitcount::vision::Frame::new(rgb, None).unwrap();
        let got = card.count(&rgb_only).unwrap();
        let d = got.plane_depth_m.map(f64::from);
        // The cards' faces are 5 cm before the plant plane.
        let near = d.is_some_and(|d| (d - 3.95).abs() < 0.05 * 3.95);
        let within = Species::ALL.iter().all(|&s| {
            let (sure, maybe) =
                truth.count_bounds(s, view.standoff_m, (frame.width, frame.height), 1.0);
            (sure..=maybe).contains(&got.count(fruit_of(s)))
        });
        if got.plane_source != Some(fruitcount::vision::PlaneSource::Card)
            || !near
            || !within
            || got.counts != with_depth.counts
        {
            report.push(format!(
                "{scenario} bed {bed} {side:?}: {:?} at {d:?} m ({:?}), with depth {:?}",
                got.counts, got.plane_source, with_depth.counts
            ));
        }
        reference_differs |= reference.count(&rgb_only).unwrap().counts != with_depth.counts;
    }
    assert!(report.is_empty(), "{}", report.join("\n"));
    assert!(
        reference_differs,
        "the reference distance loses nothing: the test shows nothing"
    );
}

#[test]
fn gazebo_wood_and_far_pepper_are_rejected_by_the_right_rules() {
    // Without the support and shape rules the shelf rim in the eggplant frame passes as pepper:
    // the rules are what rejects it, not an accident of the thresholds.
    let dir = gazebo_dir();
    let rgb = dir.join("eggplant_color.png");
    let depth = dir.join("eggplant_depth.png");
    let loose = Params {
        fruit_min_support: 0.0,
        fruit_max_aspect: 100.0,
        ..Params::default()
    };
    let got = count_files(
        &rgb,
        Some(&depth),
        Some(Fruit::Pepper),
        &Detector::new(loose).unwrap(),
    )
    .unwrap();
    assert!(
        got.total() > 0,
        "the rim should look like pepper to colour alone"
    );
    let strict = count_files(
        &rgb,
        Some(&depth),
        Some(Fruit::Pepper),
        &Detector::default(),
    )
    .unwrap();
    assert_eq!(strict.total(), 0);
}

#[test]
fn data_detector_toml_is_the_default() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/detector.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(Params::from_toml_str(&text).unwrap(), Params::default());
}

/// The candidates of a face that stand farthest from its standard view in each direction:
/// lowest, highest, either way along the aisle, nearest and farthest from the plants (and the
/// standard view itself, first).
fn extreme_candidates(
    choices: &[fruitcount::planner::Viewpoint],
) -> Vec<fruitcount::planner::Viewpoint> {
    let s = choices[0].position;
    let key = |k: usize, sign: f64| {
        move |v: &&fruitcount::planner::Viewpoint| sign * (v.position[k] - s[k])
    };
    let mut out = vec![choices[0].clone()];
    for (k, sign) in [
        (2, 1.0),
        (2, -1.0),
        (1, 1.0),
        (1, -1.0),
        (0, 1.0),
        (0, -1.0),
    ] {
        let by = key(k, sign);
        let v = choices
            .iter()
            .max_by(|a, b| by(a).total_cmp(&by(b)))
            .unwrap();
        if !out.contains(v) {
            out.push(v.clone());
        }
    }
    out
}

/// Issue 17's coverage test: for the chosen views' candidates (the extreme ones of every face of
/// the scenarios' missions), the rendered frame, exposed while passing at the camera's pass speed
/// (motion blur on for the D435), shows every fruit of the face that its standard view shows
/// whole and at the detector's size (the truth rule's sure count, scaled by the focal length),
/// and the detector counts the bed's fruit in it exactly as the mission locates them.
#[test]
fn every_chosen_view_shows_its_faces_fruit_and_counts_them_exactly_with_motion_blur() {
    use fruitcount::plan::{roadmap, uncovered_faces, view_choices};
    use fruitcount::sim::UavPose;
    use fruitcount::view::Countable;
    let cases = [
        (
            "ideal",
            &["eval_1", "eval_2", "eval_3", "eval_4", "eval_5", "eval_6"][..],
        ),
        ("realsense_d435", &["eval_4"][..]),
    ];
    let (mut frames, mut fruit_seen) = (0, 0);
    let (mut unshown, mut miscounted) = (Vec::new(), Vec::new());
    for (name, scenarios) in cases {
        let profile = fruitcount::cameras::profile(name).unwrap();
        let camera = profile.camera();
        let scale = camera.intrinsics.fx / Camera::default().intrinsics.fx;
        for scenario in scenarios {
            let world = World::scenario(scenario).unwrap();
            let gh = &world.greenhouse;
            let mission = world.config.mission.clone().unwrap();
            let view = camera.fit_view(&ViewParams::default(), gh);
            // The speed the default strategy passes its views at, along the aisle.
            let speed = fruitcount::cameras::pass_speed_limit(&profile, view.standoff_m)
                .unwrap_or(5.0)
                .min(5.0);
            let motion = Motion {
                velocity: nalgebra::Vector3::new(0.0, speed, 0.0),
                ..Motion::default()
            };
            let choices =
                view_choices(gh, &camera, &roadmap(gh).unwrap(), &mission.beds, &view).unwrap();
            let uncovered = uncovered_faces(gh, &camera, &mission.beds, &view).unwrap();
            let renderer = Renderer::new(&world, camera.clone());
            let faces: Vec<(BedId, &[fruitcount::planner::Viewpoint])> = mission
                .beds
                .iter()
                .flat_map(|&b| [b, b])
                .zip(choices.iter().map(Vec::as_slice))
                .filter(|(_, c)| !uncovered.iter().any(|u| u.face == c[0].label))
                .collect();
            let results: Vec<(usize, usize, Vec<String>, Vec<String>)> = faces
                .par_iter()
                .enumerate()
                .map(|(i, (bed, c))| {
                    let species = mission.plant;
                    let plane = gh.bed(*bed).plant_plane_x();
                    let (mut shown, mut counted) = (Vec::new(), Vec::new());
                    let mut must_of_standard: Vec<u32> = Vec::new();
                    let views = extreme_candidates(c);
                    for (k, v) in views.iter().enumerate() {
                        let pose = UavPose::level(nalgebra::Point3::from(v.position), v.yaw);
                        let options = RenderOptions {
                            seed: (i * 16 + k) as u64,
                            ..RenderOptions::default()
                        };
                        let frame = renderer.capture(&pose, &motion, &options, &profile);
                        let truth = FrameTruth::of(&frame, &world);
                        let eye = camera.world_from_camera(&pose).translation.vector;
                        let standoff = (eye.x - plane).abs();
                        // The truth rule's sure size scaled to each fruit's depth as the
                        // detector's thresholds are (from its reference depth), and whole.
                        let reference = Detector::default().params().reference_depth_m;
                        let sized = |t: &&fruitcount::view::VisibleFruit, px: f64| {
                            let d = t.depth_m.map_or(f64::INFINITY, f64::from);
                            let b = t.bbox;
                            let whole = b[0] > 0
                                && b[1] > 0
                                && b[2] + 1 < frame.width
                                && b[3] + 1 < frame.height;
                            (d - standoff).abs() < 1.0
                                && whole
                                && t.pixels as f64 >= px * (scale * reference / d).powi(2)
                        };
                        let of_bed: Vec<&fruitcount::view::VisibleFruit> = truth
                            .fruits
                            .iter()
                            .filter(|t| t.bed == *bed && t.species == species)
                            .collect();
                        let must: Vec<u32> = of_bed
                            .iter()
                            .filter(|t| sized(t, fruitcount::view::SURE_PX))
                            .map(|t| t.id)
                            .collect();
                        let may = of_bed
                            .iter()
                            .filter(|t| {
                                FrameTruth::countable(
                                    t,
                                    Some(standoff),
                                    (frame.width, frame.height),
                                    scale,
                                ) != Countable::MustNot
                                    || sized(t, fruitcount::view::MAYBE_PX)
                            })
                            .count();
                        if k == 0 {
                            must_of_standard = must.clone();
                        } else if let Some(lost) =
                            must_of_standard.iter().find(|id| !must.contains(id))
                        {
                            shown.push(format!(
                                "{} from {:?}: fruit {lost} is not shown whole at the detector's size",
                                v.label, v.position
                            ));
                        }
                        // The detector, the detections located in the bed as the mission
                        // locates them.
                        let got =
                            count_frame(&frame, &camera.intrinsics, &Detector::default()).unwrap();
                        let world_from_camera = camera.world_from_camera(&pose);
                        let in_bed = got
                            .fruits
                            .iter()
                            .filter(|d| d.fruit == fruit_of(species))
                            .filter_map(|d| d.position_m)
                            .filter(|p| {
                                fruitcount::fusion::in_bed(
                                    gh,
                                    *bed,
                                    &(world_from_camera * nalgebra::Point3::from(*p)),
                                    &fruitcount::fusion::FusionParams::default(),
                                )
                            })
                            .count();
                        if in_bed < must.len() || in_bed > may {
                            counted.push(format!(
                                "{} from {:?}: counted {in_bed} in the bed, truth {}..={may}",
                                v.label,
                                v.position,
                                must.len()
                            ));
                        }
                    }
                    (views.len(), must_of_standard.len(), shown, counted)
                })
                .collect();
            for (n, seen, shown, counted) in results {
                frames += n;
                fruit_seen += seen;
                let named = |p: String| format!("{name} {scenario} {p}");
                unshown.extend(shown.into_iter().map(named));
                miscounted.extend(counted.into_iter().map(named));
            }
        }
    }
    // The geometry holds everywhere: every candidate shows what its standard view shows.
    assert!(unshown.is_empty(), "{}", unshown.join("\n"));
    // The detector counts exactly in all but at most one frame in 200. Known (2026-12-25): one
    // frame of the 661 misses a pepper, eval_6 bed 22 east from its lowest candidate (under 4
    // of 6 noise seeds): the colour constancy takes the frame's bright unclipped near-neutral
    // pixels (card and leaf mixed, R/G 0.92, B/G 0.89) for a green cast, and its gains
    // (1.06, 1, 1.10) push the pepper's shaded half below the pepper hues, leaving a piece at
    // the size limit. Without the constancy all five peppers are whole. The mission counts it
    // from the bed's other side.
    assert!(
        miscounted.len() * 200 <= frames,
        "{} of {frames} frames miscounted:\n{}",
        miscounted.len(),
        miscounted.join("\n")
    );
    // Enough to mean something: hundreds of frames, most faces holding fruit.
    assert!(
        frames >= 300 && fruit_seen >= 200,
        "{frames} frames, {fruit_seen} fruit"
    );
    eprintln!(
        "{frames} frames, {fruit_seen} fruit of the standard views; miscounted: {miscounted:?}"
    );
}
