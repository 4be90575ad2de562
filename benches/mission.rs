//! Whole missions, from the mission string to the report (world, plan, flight, frames,
//! detection, fusion, score), and the flight's physics alone.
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

criterion_group!(benches, mission);
criterion_main!(benches);
