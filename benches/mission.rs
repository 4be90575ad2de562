//! Whole missions, from the mission string to the report (world, plan, flight, frames,
//! detection, fusion, score), the flight's physics alone, and the fusion's grouping of a bed's
//! views from a video (what replay and the live node do per bed).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fruitcount::mission::{MissionOptions, references, run_mission};
use fruitcount::plan::{MissionSpec, plan_mission};
use fruitcount::planner::PlanParams;
use fruitcount::sim::camera::ViewParams;
use fruitcount::sim::flight::{FlightParams, Simulator, Trajectory};
use fruitcount::sim::{Camera, Greenhouse};
use nalgebra::Point3;
use std::hint::black_box;

fn mission(c: &mut Criterion) {
    let mut grp = c.benchmark_group("mission");
    grp.sample_size(10);
    let small = MissionSpec::parse("Tomato 2 3 8").unwrap();
    let all = MissionSpec::new("Tomato", &(1..=27).collect::<Vec<_>>()).unwrap();
    let options = MissionOptions::seeded(0);
    grp.bench_function("tomato_2_3_8", |b| {
        b.iter(|| run_mission(black_box(&small), &options).unwrap())
    });
    grp.bench_function("all_27_beds", |b| {
        b.iter(|| run_mission(black_box(&all), &options).unwrap())
    });

    // Physics alone: rapier, the controller and the referee along the planned trajectory
    // (the capture callback does nothing). Throughput in physics steps (5 ms each).
    let g = Greenhouse::icuas24().unwrap();
    for (name, spec) in [
        ("physics_tomato_2_3_8", &small),
        ("physics_all_27_beds", &all),
    ] {
        let plan = plan_mission(
            &g,
            &Camera::default(),
            spec,
            &ViewParams::default(),
            &PlanParams::default(),
        )
        .unwrap();
        let refs = references(&plan);
        let traj = Trajectory::new(&refs).unwrap();
        let fly = || {
            let sim = Simulator::new(
                &g,
                Point3::from(refs[0].position),
                refs[0].yaw,
                FlightParams::default(),
            )
            .unwrap();
            sim.fly(&traj, &plan.view_times, |_| {}).unwrap()
        };
        let steps = fly().steps;
        grp.throughput(Throughput::Elements(steps));
        grp.bench_function(name, |b| b.iter(|| black_box(fly())));
    }
    grp.finish();
}

/// A video of one bed: 8 fruit in every frame, jittered by 1 cm, 30 and 300 frames.
fn fusion(c: &mut Criterion) {
    use rand::{Rng, SeedableRng};
    let mut grp = c.benchmark_group("fusion");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for frames in [30usize, 300] {
        let mut views = Vec::new();
        for f in 0..frames {
            for k in 0..8 {
                let (y, z) = (5.0 + 0.5 * k as f64, 1.0 + 0.05 * k as f64);
                views.push((
                    f,
                    [
                        10.0,
                        y + rng.random_range(-0.01..0.01),
                        z + rng.random_range(-0.01..0.01),
                    ],
                ));
            }
        }
        grp.throughput(Throughput::Elements(views.len() as u64));
        grp.bench_function(format!("group_views_{frames}_frames"), |b| {
            b.iter(|| fruitcount::fusion::group_views(black_box(&views), 0.1))
        });
    }
    grp.finish();
}

criterion_group!(benches, mission, fusion);
criterion_main!(benches);
