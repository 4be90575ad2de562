//! The planner on the greenhouse: the whole 27-bed mission (54 viewpoints) end to end, and its
//! parts (roadmap, cost matrix, tour, TOPP-RA).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use fruitcount::plan::{MissionSpec, mission_costs, plan_mission, roadmap};
use fruitcount::planner::tsp::{self, CostMatrix, TspParams};
use fruitcount::planner::{CubicSpline, Limits, PlanParams, ToppraParams, parametrize};
use fruitcount::sim::camera::ViewParams;
use fruitcount::sim::{Camera, Greenhouse};
use std::hint::black_box;

fn planner(c: &mut Criterion) {
    let g = Greenhouse::icuas24().unwrap();
    let cam = Camera::default();
    let view = ViewParams::default();
    let all = MissionSpec::new("Tomato", &(1..=27).collect::<Vec<_>>()).unwrap();
    let small = MissionSpec::new("Tomato", &[2, 3, 8]).unwrap();
    let params = PlanParams::default();
    let mut grp = c.benchmark_group("planner");
    grp.sample_size(20);
    grp.bench_function("plan_tomato_2_3_8", |b| {
        b.iter(|| plan_mission(&g, &cam, black_box(&small), &view, &params).unwrap())
    });
    grp.bench_function("plan_all_27_beds", |b| {
        b.iter(|| plan_mission(&g, &cam, black_box(&all), &view, &params).unwrap())
    });
    grp.bench_function("roadmap", |b| b.iter(|| roadmap(black_box(&g)).unwrap()));
    grp.bench_function("cost_matrix_55_nodes", |b| {
        b.iter(|| mission_costs(&g, &cam, black_box(&all), &view, params.distance_weight).unwrap())
    });
    let costs = mission_costs(&g, &cam, &all, &view, params.distance_weight).unwrap();
    let n = costs.len();
    let m = CostMatrix::from_fn(n, |i, j| costs[i][j]).unwrap();
    grp.bench_function("tsp_local_search_55_nodes", |b| {
        b.iter(|| tsp::local_search(black_box(&m), &TspParams::default()))
    });
    let eight = MissionSpec::new("Tomato", &[1, 2, 3, 10, 11, 12, 20, 21]).unwrap();
    let costs16 = mission_costs(&g, &cam, &eight, &view, params.distance_weight).unwrap();
    let m16 = CostMatrix::from_fn(costs16.len(), |i, j| costs16[i][j]).unwrap();
    grp.bench_function("tsp_held_karp_17_nodes", |b| {
        b.iter(|| tsp::held_karp(black_box(&m16)).unwrap())
    });
    let plan = plan_mission(&g, &cam, &all, &view, &params).unwrap();
    let rows: Vec<Vec<f64>> = plan.waypoints.iter().map(|w| w.to_vec()).collect();
    let spline = CubicSpline::new(&rows).unwrap();
    grp.bench_function("toppra_all_27_beds_path", |b| {
        b.iter(|| {
            parametrize(
                black_box(&spline),
                &Limits::icuas24(),
                &ToppraParams::default(),
            )
            .unwrap()
        })
    });
    grp.finish();
}

criterion_group!(benches, planner);
criterion_main!(benches);
