//! End to end: whole missions against the world's ground truth, the referee and the score.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount::mission::{Mission, MissionOptions, fly_mission, run_mission};
use fruitcount::plan::MissionSpec;
use fruitcount::sim::{Disturbance, PlantConfig, Species, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn assert_clean(m: &Mission) {
    let r = &m.report;
    let what = format!("{} {:?} in {}", r.plant, r.beds, r.world);
    assert_eq!(r.count, r.truth, "{what}: per bed {:?}", r.per_bed);
    for b in &r.per_bed {
        assert_eq!(b.count, b.truth, "{what}: bed {}", b.bed);
    }
    assert_eq!(r.collisions, 0, "{what}: {:?}", r.collision_events);
    assert!(r.void.is_none(), "{what}: {:?}", r.void);
    // The controller tracks the planned trajectory within 0.15 m and never tilts past 30°.
    assert!(
        r.flight.max_tracking_error_m < 0.15,
        "{what}: {:?}",
        r.flight
    );
    assert!(r.flight.max_tilt_deg <= 30.0, "{what}: {:?}", r.flight);
    // The referee's time and distance are the flight's, close to (not equal to) the plan's.
    assert!(
        (r.time_s - r.flight.planned_duration_s).abs() < 2.0,
        "{what}: {:?}",
        r.flight
    );
    assert!(
        (r.distance_m / r.flight.planned_length_m - 1.0).abs() < 0.05,
        "{what}"
    );
    assert_eq!(r.frames.len(), 2 * r.beds.len());
    // No flight beats the bounds: this one is no shorter, no faster and scores no more.
    let b = r
        .bound
        .expect("every mission in the ICUAS greenhouse has a bound");
    for (kind, x) in [("views", b.views), ("anywhere", b.anywhere)] {
        assert!(x.distance_m <= r.distance_m, "{what}: {kind} {x:?}");
        assert!(x.time_s <= r.time_s, "{what}: {kind} {x:?}");
        assert!(x.best >= r.points.total, "{what}: {kind} {x:?}");
    }
    // Without faults no frame is judged unusable (no recapture, nothing noticed).
    assert!(r.complete && r.incomplete_beds.is_empty(), "{what}");
    assert!(r.faults.is_none(), "{what}: {:?}", r.faults);
}

/// The seven scenarios' mission totals, from the project's copy of the competition figures
/// (`tests/fixtures/icuas24/truths.toml`).
fn scenario_totals() -> Vec<(String, usize)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/icuas24/truths.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    table["mission"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["scenario"].as_str().unwrap().to_string(),
                m["total"].as_integer().unwrap() as usize,
            )
        })
        .collect()
}

#[test]
fn the_seven_icuas_scenario_missions_count_exactly() {
    let totals = scenario_totals();
    assert_eq!(totals.len(), PlantConfig::builtin_names().len());
    for name in PlantConfig::builtin_names() {
        let world = World::scenario(name).unwrap();
        let sm = world.config.mission.clone().unwrap();
        let spec = MissionSpec {
            plant: sm.plant,
            beds: sm.beds,
        };
        let m = fly_mission(&spec, world, &MissionOptions::scenario(name)).unwrap();
        assert_clean(&m);
        let (_, t) = totals.iter().find(|(n, _)| n == name).unwrap();
        assert_eq!(m.report.truth, *t, "{name}");
        assert_eq!(m.report.count, *t, "{name}");
        let p = m.report.points;
        assert_eq!(p.fruit, 50.0);
        assert!((p.total - (p.fruit + p.time + p.distance)).abs() < 1e-9);
    }
}

/// Random missions as the paper's scheduler draws them: a species, 1..27 distinct beds, a
/// random plant configuration.
#[test]
fn seeded_random_missions_count_exactly_without_collisions() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    for i in 0..6 {
        let plant = Species::ALL[rng.random_range(0..3)];
        let n = rng.random_range(1..=27);
        let mut beds: Vec<i64> = (1..=27).collect();
        for k in 0..n {
            let j = rng.random_range(k..27);
            beds.swap(k, j);
        }
        beds.truncate(n);
        let spec = MissionSpec::new(plant.mission_name(), &beds).unwrap();
        let m = run_mission(&spec, &MissionOptions::seeded(100 + i)).unwrap();
        assert_clean(&m);
    }
}

#[test]
fn every_bed_in_one_mission_counts_exactly_in_wind_and_odometry_noise() {
    let spec = MissionSpec::new("Tomato", &(1..=27).collect::<Vec<_>>()).unwrap();
    // The odometry noise is white per message (σ 1.5 cm, and 0.5° of heading: 2.6 cm at 3 m),
    // and one draw shifts every fruit of a frame. Before the estimator filtered the odometry
    // and the fusion registered the two sides, 18 of seeds 0–39 of this mission miscounted
    // (by +1 to +12), seed 2 by +5 and seed 7 by +8; on 2026-12-18 all 40 count exactly.
    for seed in [2, 7] {
        let mut options = MissionOptions::seeded(seed);
        options.flight.disturbance = Disturbance::moderate(seed);
        let m = run_mission(&spec, &options).unwrap();
        let r = &m.report;
        assert_eq!(r.count, r.truth, "seed {seed}: {:?}", r.per_bed);
        assert_eq!(r.collisions, 0, "seed {seed}: {:?}", r.collision_events);
        assert!(r.void.is_none());
        assert!(r.flight.max_tracking_error_m < 0.2, "{:?}", r.flight);
        // The wind makes the flight differ from the calm one.
        let calm = run_mission(&spec, &MissionOptions::seeded(seed)).unwrap();
        assert_ne!(calm.report.distance_m, r.distance_m);
    }
}

/// Fly-through capture: the camera's frames at 10 Hz along the whole flight besides the views',
/// those that hold a mission bed face rendered and counted, and each bed fused in 3-D from all
/// its frames. The flight is the same; the count stays exact with every fruit seen many times.
#[test]
fn a_fly_through_mission_counts_exactly_from_every_frame_fused_in_3d() {
    let spec = MissionSpec::parse("Tomato 2 3 8").unwrap();
    let views = run_mission(&spec, &MissionOptions::scenario("eval_4")).unwrap();
    let mut options = MissionOptions::scenario("eval_4");
    options.stream_hz = 10.0;
    let m = run_mission(&spec, &options).unwrap();
    assert_clean(&m);
    assert_eq!(m.flight.trace, views.flight.trace);
    assert!(views.report.stream.is_none() && views.stream.is_empty());
    let s = m.report.stream.as_ref().unwrap();
    assert_eq!((s.hz, s.frames), (10.0, m.stream.len()));
    assert_eq!(
        s.counted + s.problems.values().sum::<usize>(),
        s.frames,
        "{s:?}"
    );
    // Every mission face in several frames besides its view's.
    assert!(s.per_face[0] >= 2, "{s:?}");
    // Frames at most 10 a second, each of a mission bed, taken where its face is in view.
    let times: Vec<f64> = m.stream.iter().map(|f| f.truth.t_s).collect();
    assert!(
        times.windows(2).all(|w| w[1] - w[0] >= 0.1 - 1e-9),
        "{times:?}"
    );
    for f in &m.stream {
        assert!(spec.beds.contains(&f.bed), "{}", f.label);
        let wfc = m.camera.world_from_camera(&f.truth.pose());
        let seen = fruitcount::fusion::viewed_bed(&m.world.greenhouse, &wfc, 1.0);
        assert_eq!(seen, Some((f.bed, f.side)), "{}", f.label);
    }
    // The fruit were seen many times over and fused to one each.
    assert!(s.in_bed >= 3 * m.report.truth, "{s:?}");
    for (a, b) in m.report.per_bed.iter().zip(&views.report.per_bed) {
        assert_eq!((a.bed, a.count), (b.bed, b.count));
        assert_eq!(a.west + a.east - a.merged, a.count, "{a:?}");
    }
    // The stream alone counts every bed exactly too: its frames are views of their own.
    for b in &m.report.per_bed {
        let points: Vec<(usize, [f64; 3])> = m
            .stream
            .iter()
            .enumerate()
            .filter(|(_, f)| f.bed.get() == b.bed && f.problem.is_none())
            .flat_map(|(i, f)| {
                f.located
                    .iter()
                    .filter(|l| l.in_bed)
                    .map(move |l| (i, l.world))
            })
            .collect();
        let groups = fruitcount::fusion::group_views(&points, options.fusion.merge_radius_m);
        let fruit = groups.iter().max().map_or(0, |g| g + 1);
        assert_eq!(fruit, b.truth, "bed {} from {} views", b.bed, points.len());
    }
}

#[test]
fn the_same_mission_twice_gives_the_same_report() {
    let spec = MissionSpec::parse("Pepper 4 13 22").unwrap();
    let mut options = MissionOptions::seeded(9);
    options.flight.disturbance = Disturbance::moderate(9);
    let a = run_mission(&spec, &options).unwrap();
    let b = run_mission(&spec, &options).unwrap();
    let ja = serde_json::to_string(&a.report).unwrap();
    let jb = serde_json::to_string(&b.report).unwrap();
    assert_eq!(ja, jb);
    assert_eq!(a.flight.trace, b.flight.trace);
}

#[test]
fn frames_are_taken_at_the_actual_tilted_pose_and_fruit_located_in_the_bed() {
    let spec = MissionSpec::parse("Tomato 16").unwrap();
    let m = run_mission(&spec, &MissionOptions::scenario("eval_4")).unwrap();
    for f in &m.frames {
        // The UAV passes the viewpoint at 0.3 m/s, close to the planned pose.
        let planned = m
            .plan
            .viewpoints
            .iter()
            .find(|v| v.label == f.label)
            .unwrap();
        let d = (f.truth.position.coords - nalgebra::Vector3::from(planned.position)).norm();
        assert!(d < 0.15, "{}: {d} m from the viewpoint", f.label);
        // Every counted fruit is a true fruit of the bed: within 0.2 m of one.
        for l in f.located.iter().filter(|l| l.in_bed) {
            let p = nalgebra::Point3::from(l.world);
            let nearest = m
                .world
                .fruits
                .iter()
                .filter(|w| w.bed == f.bed && w.species == Species::Tomato)
                .map(|w| (w.position - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 0.2,
                "{}: a detection {nearest} m from any fruit",
                f.label
            );
        }
    }
    // Bed 16 of eval_4 holds 8 tomatoes; some are seen from both sides and merged.
    assert_eq!(m.report.truth, 8);
    assert_eq!(m.report.count, 8);
    assert!(m.report.per_bed[0].merged > 0);
}

#[test]
fn a_realsense_d435_mission_counts_exactly_and_records_its_own_camera() {
    // eval_3's pepper beds through the D435's narrower 69° x 42° view (848x480, fx 612): the
    // viewpoints come down so that the plants' bottoms stay in the frame, the pixel sizes scale
    // with the focal length, and the frames blur with the UAV's motion over 10 ms.
    let spec = MissionSpec::parse("Pepper 8 27").unwrap();
    let mut options = MissionOptions::scenario("eval_3");
    options.camera = fruitcount::cameras::profile("realsense_d435").unwrap();
    options.keep_images = true;
    let m = run_mission(&spec, &options).unwrap();
    assert_clean(&m);
    assert_eq!(m.camera.intrinsics.width, 848);
    let image = m.frames[0].image.as_ref().unwrap();
    assert_eq!((image.width, image.height), (848, 480));
}

/// Issue 17: every mission of a 50-mission seeded set, flown by the default strategy (each
/// face's view chosen among the poses that cover it), counts exactly, bed by bed, with no
/// collision, and flies no faster and no shorter than its bound allows. The first 50 missions
/// of seed 1, as `eval --missions 50 --seed 1` flies them.
#[test]
fn the_first_50_missions_of_seed_1_count_exactly_with_chosen_views() {
    use fruitcount::eval::{Strategy, fly_scheduled};
    use rayon::prelude::*;
    let settings = fruitcount::settings::Settings::default();
    let records: Vec<_> = (0..50u64)
        .into_par_iter()
        .map(|i| fly_scheduled(1, i, &settings).unwrap().1)
        .collect();
    let mut beds = 0;
    for r in &records {
        let what = format!("mission {} ({} {:?})", r.index, r.plant, r.beds);
        assert_eq!(r.strategy, Strategy::Default, "{what}");
        assert_eq!(r.count, r.truth, "{what}: {:?}", r.per_bed);
        assert!(r.per_bed.iter().all(|b| b.count == b.truth), "{what}");
        assert_eq!(
            (r.collisions, &r.void, r.complete),
            (0, &None, true),
            "{what}"
        );
        let b = &r.bound.as_ref().unwrap().views;
        assert!(
            b.time_s <= r.time_s && b.distance_m <= r.distance_m,
            "{what}: {b:?}"
        );
        beds += r.beds.len();
    }
    // Missions of every size: 1 to 27 beds, about 14 on average.
    assert!(beds > 50 * 8, "{beds} beds");
}
