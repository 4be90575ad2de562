//! Planned missions against the world: collision-free with the UAV's half-width to spare, never
//! over a shelf unit, inside the arena, within the tracker's limits, through every viewpoint.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use fruitcount::plan::{MissionSpec, plan_mission};
use fruitcount::planner::{Limits, PlanParams};
use fruitcount::sim::camera::ViewParams;
use fruitcount::sim::{Camera, Greenhouse};

/// The UAV's half-width: arm 0.52 m × cos 45° + rotor radius 0.285 m.
const HALF_WIDTH: f64 = 0.65;

fn box_distance(p: [f64; 3], min: [f64; 3], max: [f64; 3]) -> f64 {
    let d: Vec<f64> = (0..3)
        .map(|i| (min[i] - p[i]).max(0.0).max(p[i] - max[i]))
        .collect();
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// The default plan of a Tomato mission on `beds`.
fn plan_of(g: &Greenhouse, beds: &[i64]) -> fruitcount::planner::Plan {
    let m = MissionSpec::new("Tomato", beds).unwrap();
    plan_mission(
        g,
        &Camera::default(),
        &m,
        &ViewParams::default(),
        &PlanParams::default(),
    )
    .unwrap()
}

fn check(beds: &[i64]) -> f64 {
    let g = Greenhouse::icuas24().unwrap();
    check_plan(
        &g,
        &plan_of(&g, beds),
        beds.len(),
        PlanParams::default().view_speed,
    )
}

/// The plan `p` of `n_beds` beds keeps its distance from every obstacle, flies within the
/// limits and passes every viewpoint at its yaw, at `view_speed` or slower.
fn check_plan(
    g: &Greenhouse,
    p: &fruitcount::planner::Plan,
    n_beds: usize,
    view_speed: f64,
) -> f64 {
    assert_eq!(p.order.len(), 2 * n_beds);
    let lim = Limits::icuas24();
    let start = g.start_position();
    for (k, s) in p.samples.iter().enumerate() {
        let q = s.position;
        for o in &g.obstacles {
            let b = o.shape.aabb();
            let d = box_distance(q, [b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]);
            assert!(
                d >= HALF_WIDTH,
                "sample {k} at {q:?} is {d:.2} m from {:?}",
                o.kind
            );
        }
        for u in &g.shelf_units {
            let over = q[0] > u.min.x && q[0] < u.max.x && q[1] > u.min.y && q[1] < u.max.y;
            assert!(!over, "sample {k} at {q:?} flies over a shelf unit");
        }
        let a = &g.arena;
        assert!(
            q[0] - HALF_WIDTH > a.min.x
                && q[0] + HALF_WIDTH < a.max.x
                && q[1] - HALF_WIDTH > a.min.y
                && q[1] + HALF_WIDTH < a.max.y
        );
        assert!(q[2] > 0.5 && q[2] < a.max.z - 0.3);
        for i in 0..3 {
            assert!(
                s.velocity[i].abs() <= lim.velocity[i] * 1.01,
                "sample {k}: v{i} = {}",
                s.velocity[i]
            );
            assert!(
                s.acceleration[i].abs() <= lim.acceleration[i] * 1.01,
                "sample {k}: a{i} = {}",
                s.acceleration[i]
            );
        }
        assert!(
            s.yaw_rate.abs() <= lim.velocity[3] * 1.01
                && s.yaw_acceleration.abs() <= lim.acceleration[3] * 1.01
        );
    }
    let (first, last) = (p.samples[0], *p.samples.last().unwrap());
    for s in [first, last] {
        assert!((s.position[0] - start.x).abs() < 1e-6 && (s.position[1] - start.y).abs() < 1e-6);
        assert!(s.velocity.iter().all(|v| v.abs() < 1e-6));
    }
    assert!(
        p.samples
            .windows(2)
            .all(|w| (w[1].t - w[0].t - 0.01).abs() < 1e-9 || w[1].t == p.duration_s)
    );
    // Each viewpoint is passed, at its yaw, slowly.
    for (&i, &t) in p.order.iter().zip(&p.view_times) {
        let v = &p.viewpoints[i];
        let s = p
            .samples
            .iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .unwrap();
        let d = (0..3)
            .map(|k| (s.position[k] - v.position[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d < 0.02, "{}: {d:.3} m off at t = {t:.2}", v.label);
        let dyaw = (s.yaw - v.yaw).rem_euclid(std::f64::consts::TAU);
        assert!(
            dyaw.min(std::f64::consts::TAU - dyaw) < 0.02,
            "{}: yaw {} vs {}",
            v.label,
            s.yaw,
            v.yaw
        );
        let speed = s.velocity.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(speed <= view_speed + 0.06, "{}: {speed:.2} m/s", v.label);
    }
    p.duration_s
}

#[test]
fn a_plan_that_chooses_its_views_keeps_their_order_costs_no_more_and_is_as_safe() {
    use fruitcount::plan::{roadmap, view_choices};
    let g = Greenhouse::icuas24().unwrap();
    let camera = Camera::default();
    let view = ViewParams::default();
    let mut o = fruitcount::mission::MissionOptions::seeded(0);
    fruitcount::eval::Strategy::Default.apply(&mut o);
    let chosen_params = o.plan_params(&view);
    assert!(chosen_params.choose_views);
    let standard_params = PlanParams {
        choose_views: false,
        ..chosen_params
    };
    let mut saved = 0.0;
    for beds in [vec![2, 3, 8], (1..=27).collect::<Vec<i64>>()] {
        let m = MissionSpec::new("Tomato", &beds).unwrap();
        let standard = plan_mission(&g, &camera, &m, &view, &standard_params).unwrap();
        let chosen = plan_mission(&g, &camera, &m, &view, &chosen_params).unwrap();
        // The standard views are one of the choices for the same order: never cheaper.
        assert_eq!(chosen.order, standard.order, "{beds:?}");
        assert!(
            chosen.tour_cost_s <= standard.tour_cost_s + 1e-9,
            "{beds:?}"
        );
        saved += standard.tour_cost_s - chosen.tour_cost_s;
        // Each face's view is one of its choices, the standard one first, in the same order.
        let choices = view_choices(&g, &camera, &roadmap(&g).unwrap(), &m.beds, &view).unwrap();
        assert_eq!(chosen.viewpoints.len(), choices.len());
        assert_eq!(
            chosen.choices,
            choices.iter().map(Vec::len).collect::<Vec<_>>()
        );
        for (k, (v, c)) in chosen.viewpoints.iter().zip(&choices).enumerate() {
            assert_eq!(c[0], standard.viewpoints[k]);
            assert!(c.contains(v), "{}: {v:?}", v.label);
        }
        assert!(
            chosen.choices.iter().all(|&n| n >= 2),
            "{:?}",
            chosen.choices
        );
        check_plan(&g, &chosen, beds.len(), chosen_params.view_speed);
    }
    // The choice pays: seconds of the tour's estimate over the two missions.
    assert!(saved > 10.0, "{saved}");
}

#[test]
fn tomato_2_3_8_is_collision_free_and_within_limits() {
    check(&[2, 3, 8]);
}

#[test]
fn every_bed_of_the_greenhouse() {
    check(&(1..=27).collect::<Vec<_>>());
}

#[test]
fn mission_strings_and_their_errors() {
    let m = MissionSpec::parse("Tomato 8 2 3").unwrap();
    assert_eq!(
        m.beds.iter().map(|b| b.get()).collect::<Vec<_>>(),
        vec![2, 3, 8]
    );
    assert!(
        MissionSpec::parse("Tomato 2 2")
            .unwrap_err()
            .to_string()
            .contains("bed 2 is listed twice")
    );
    assert!(
        MissionSpec::parse("Tomato 28")
            .unwrap_err()
            .to_string()
            .contains("28")
    );
    assert!(
        MissionSpec::parse("Tomato")
            .unwrap_err()
            .to_string()
            .contains("no beds")
    );
    assert!(
        MissionSpec::parse("Banana 1")
            .unwrap_err()
            .to_string()
            .contains("Tomato, Pepper or Eggplant")
    );
    assert!(
        MissionSpec::parse("Tomato x")
            .unwrap_err()
            .to_string()
            .contains("not a number")
    );
    assert!(MissionSpec::parse("").is_err());
}

#[test]
fn a_dwell_stops_at_every_viewpoint_and_adds_its_time() {
    let g = Greenhouse::icuas24().unwrap();
    let m = MissionSpec::new("Pepper", &[4, 13]).unwrap();
    let plan = |params: &PlanParams| {
        plan_mission(&g, &Camera::default(), &m, &ViewParams::default(), params).unwrap()
    };
    let stop = plan(&PlanParams {
        view_speed: 0.0,
        ..PlanParams::default()
    });
    let dwell = plan(&PlanParams {
        dwell_s: 1.5,
        ..PlanParams::default()
    });
    assert_eq!(stop.order, dwell.order);
    // Four viewpoints, 1.5 s each.
    assert!((dwell.duration_s - stop.duration_s - 6.0).abs() < 1e-9);
    for (k, (&ts, &td)) in stop.view_times.iter().zip(&dwell.view_times).enumerate() {
        // The k-th view is passed after k whole dwells and half of its own.
        assert!((td - ts - 1.5 * (k as f64 + 0.5)).abs() < 1e-9);
        let vp = stop.viewpoints[stop.order[k]].position;
        // Every sample within the dwell holds the viewpoint at rest.
        let hold: Vec<_> = dwell
            .samples
            .iter()
            .filter(|s| (s.t - td).abs() < 0.7)
            .collect();
        assert!(hold.len() >= 130);
        for s in hold {
            let d: f64 = (0..3)
                .map(|i| (s.position[i] - vp[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d < 1e-6, "{d}");
            assert_eq!(s.velocity, [0.0; 3]);
        }
    }
}

#[test]
fn a_viewpoint_on_a_roadmap_node_plans() {
    // Regression: at a 2.8 m standoff the west viewpoints of column 0 fall on the roadmap's
    // outer aisle line; the repeated point gave a 0-length leg and NaN waypoints ("waypoints of
    // one dimension and finite values"). Found by a sweep over the standoff.
    let g = Greenhouse::icuas24().unwrap();
    let m = MissionSpec::new("Tomato", &[1, 5, 9, 14]).unwrap();
    for standoff in [2.7, 2.8, 2.9] {
        let view = ViewParams {
            standoff_m: standoff,
            ..ViewParams::default()
        };
        let p = plan_mission(&g, &Camera::default(), &m, &view, &PlanParams::default()).unwrap();
        assert!(
            p.waypoints.iter().flatten().all(|v| v.is_finite()),
            "{standoff}"
        );
        assert_eq!(p.view_times.len(), 8);
    }
}

/// Every order of `views` (indices of the route's nodes 1..=m) from node 0 to node m + 1.
fn best_route_by_brute_force(costs: &fruitcount::planner::CostMatrix, m: usize) -> f64 {
    fn go(
        c: &fruitcount::planner::CostMatrix,
        at: usize,
        left: &mut Vec<usize>,
        end: usize,
    ) -> f64 {
        if left.is_empty() {
            return c.get(at, end);
        }
        let mut best = f64::INFINITY;
        for k in 0..left.len() {
            let v = left.remove(k);
            best = best.min(c.get(at, v) + go(c, v, left, end));
            left.insert(k, v);
        }
        best
    }
    go(costs, 0, &mut (1..=m).collect(), m + 1)
}

#[test]
fn a_route_through_views_to_the_start_is_the_cheapest_order_and_ends_there() {
    let g = Greenhouse::icuas24().unwrap();
    let tour = plan_of(&g, &[2, 9, 14, 20, 26]);
    let roadmap = fruitcount::plan::roadmap(&g).unwrap();
    let s = g.start_position();
    let home = ([s.x, s.y, fruitcount::plan::TAKEOFF_HEIGHT_M], 0.0);
    // From the third view of the tour through four others (not in tour order) home.
    let from = &tour.viewpoints[tour.order[2]];
    let views: Vec<_> = [7, 0, 4, 9]
        .iter()
        .map(|&i| tour.viewpoints[i].clone())
        .collect();
    let route = fruitcount::planner::plan_route(
        &roadmap,
        (from.position, from.yaw),
        &views,
        home,
        &Limits::icuas24(),
        &PlanParams::default(),
    )
    .unwrap();
    let mut order = route.order.clone();
    order.sort_unstable();
    assert_eq!(order, vec![0, 1, 2, 3]);
    assert_eq!(route.view_times.len(), 4);
    let best = best_route_by_brute_force(&route.costs, 4);
    assert!(
        (route.tour_cost_s - best).abs() < 1e-9,
        "{} against {best}",
        route.tour_cost_s
    );
    let (first, last) = (&route.samples[0], route.samples.last().unwrap());
    for k in 0..3 {
        assert!((first.position[k] - from.position[k]).abs() < 1e-6);
        assert!((last.position[k] - home.0[k]).abs() < 1e-6);
        assert_eq!(first.velocity[k], 0.0);
        assert!(last.velocity[k].abs() < 1e-6);
    }
    // Each view is passed where it is.
    for (k, &t) in route.view_times.iter().enumerate() {
        let i = route
            .samples
            .partition_point(|s| s.t < t)
            .min(route.samples.len() - 1);
        let p = route.samples[i].position;
        let v = &views[route.order[k]].position;
        let d = ((p[0] - v[0]).powi(2) + (p[1] - v[1]).powi(2) + (p[2] - v[2]).powi(2)).sqrt();
        assert!(d < 0.05, "view {k} passed {d:.3} m away");
    }
    // No view: the way home.
    let home_only = fruitcount::planner::plan_route(
        &roadmap,
        (from.position, from.yaw),
        &[],
        home,
        &Limits::icuas24(),
        &PlanParams::default(),
    )
    .unwrap();
    assert!(home_only.view_times.is_empty());
    assert!(home_only.duration_s < route.duration_s);
}

/// The largest horizontal acceleration over a plan's samples within `around` s of each view.
fn acceleration_near_views(p: &fruitcount::planner::Plan, around: f64) -> Vec<f64> {
    p.view_times
        .iter()
        .map(|&tv| {
            p.samples
                .iter()
                .filter(|s| (s.t - tv).abs() <= around)
                .map(|s| s.acceleration[0].hypot(s.acceleration[1]))
                .fold(0.0, f64::max)
        })
        .collect()
}

#[test]
fn a_steady_pass_carries_the_camera_level_past_every_view() {
    let g = Greenhouse::icuas24().unwrap();
    let m = MissionSpec::new("Tomato", &[2, 3, 8, 14]).unwrap();
    let plan = |params: &PlanParams| {
        plan_mission(&g, &Camera::default(), &m, &ViewParams::default(), params).unwrap()
    };
    let at_views = |p: &fruitcount::planner::Plan| acceleration_near_views(p, 0.1);
    let point = plan(&PlanParams {
        view_speed: 1.0,
        ..PlanParams::default()
    });
    let steady = plan(&PlanParams {
        view_speed: 1.0,
        steady_m: 0.15,
        ..PlanParams::default()
    });
    assert_eq!(point.order, steady.order);
    // With the cap at the view alone, TOPP-RA brakes and speeds up at full acceleration there.
    assert!(
        at_views(&point).iter().any(|&a| a > 1.0),
        "{:?}",
        at_views(&point)
    );
    // In the window, each axis within 0.5 m/s² (the diagonal within √2 of it), and the speed
    // within the cap.
    for (k, a) in at_views(&steady).into_iter().enumerate() {
        assert!(a <= 0.5 * 2f64.sqrt() * 1.02, "view {k}: {a} m/s²");
    }
    for &tv in &steady.view_times {
        for s in steady.samples.iter().filter(|s| (s.t - tv).abs() <= 0.1) {
            let v = s.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(v <= 1.0 * 1.02, "{v} m/s at {}", s.t);
        }
    }
    let bad = plan_mission(
        &g,
        &Camera::default(),
        &m,
        &ViewParams::default(),
        &PlanParams {
            steady_m: -1.0,
            ..PlanParams::default()
        },
    );
    assert!(bad.unwrap_err().to_string().contains("steady pass"));
}

/// With a distance weight, each leg's cost is its estimated time plus the weight times the
/// length of its roadmap path, summed here from the path itself; a weight that is negative or
/// not finite is refused, naming it.
#[test]
fn a_distance_weight_adds_the_legs_roadmap_length() {
    let g = Greenhouse::icuas24().unwrap();
    let roadmap = fruitcount::plan::roadmap(&g).unwrap();
    let beds = [2, 9, 14, 20, 26].map(fruitcount::sim::BedId::new);
    let beds: Vec<_> = beds.into_iter().map(|b| b.unwrap()).collect();
    let vps = fruitcount::plan::viewpoints(&g, &Camera::default(), &beds, &ViewParams::default())
        .unwrap();
    let s = g.start_position();
    let start = ([s.x, s.y, fruitcount::plan::TAKEOFF_HEIGHT_M], 0.0);
    let lim = Limits::icuas24();
    let time = fruitcount::planner::plan::cost_matrix(&roadmap, start, &vps, &lim, 0.0).unwrap();
    let weighted =
        fruitcount::planner::plan::cost_matrix(&roadmap, start, &vps, &lim, 2.5).unwrap();
    let node = |i: usize| if i == 0 { start.0 } else { vps[i - 1].position };
    let n = vps.len() + 1;
    let mut longest: f64 = 0.0;
    for i in 0..n {
        for j in 0..n {
            if i == j {
                continue;
            }
            let path = roadmap.path(node(i), node(j)).unwrap();
            let length: f64 = path
                .windows(2)
                .map(|w| {
                    (0..3)
                        .map(|k| (w[1][k] - w[0][k]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .sum();
            longest = longest.max(length);
            let want = time.get(i, j) + 2.5 * length;
            assert!(
                (weighted.get(i, j) - want).abs() < 1e-9,
                "{i} → {j}: {} against {want}",
                weighted.get(i, j)
            );
        }
    }
    assert!(longest > 10.0, "the legs include long ones: {longest} m");
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let e = fruitcount::planner::plan::cost_matrix(&roadmap, start, &vps, &lim, bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("distance weight"), "{e}");
        let params = PlanParams {
            distance_weight: bad,
            ..PlanParams::default()
        };
        let m = MissionSpec::new("Tomato", &[2, 9]).unwrap();
        let e = plan_mission(&g, &Camera::default(), &m, &ViewParams::default(), &params)
            .unwrap_err()
            .to_string();
        assert!(e.contains("distance weight"), "{e}");
    }
}

#[test]
fn a_fast_steady_pass_lasts_its_time_at_the_views_speed() {
    // At 4 m/s the 0.15 m stretch lasts 37 ms: the planner may switch from full acceleration
    // to full braking just before it, and the body is still swinging at the view.
    let g = Greenhouse::icuas24().unwrap();
    let m = MissionSpec::new("Tomato", &[2, 3, 8, 14]).unwrap();
    let plan = |steady_s: f64| {
        let params = PlanParams {
            view_speed: 4.0,
            steady_m: 0.15,
            steady_s,
            ..PlanParams::default()
        };
        plan_mission(&g, &Camera::default(), &m, &ViewParams::default(), &params).unwrap()
    };
    let at_views = acceleration_near_views;
    let short = plan(0.0);
    let long = plan(0.3);
    assert_eq!(short.order, long.order);
    assert!(
        at_views(&short, 0.2).iter().any(|&a| a > 1.0),
        "{:?}",
        at_views(&short, 0.2)
    );
    for (k, a) in at_views(&long, 0.2).into_iter().enumerate() {
        assert!(a <= 0.5 * 2f64.sqrt() * 1.02, "view {k}: {a} m/s²");
    }
    // For little time: the passes are as fast, the stretches longer.
    assert!(long.duration_s < short.duration_s * 1.02);
    let bad = plan_mission(
        &g,
        &Camera::default(),
        &m,
        &ViewParams::default(),
        &PlanParams {
            steady_s: f64::NAN,
            ..PlanParams::default()
        },
    );
    assert!(bad.unwrap_err().to_string().contains("steady pass"));
}

#[test]
fn the_faces_no_pose_covers_are_named_and_flown_from_their_standard_views() {
    use fruitcount::plan::{uncovered_faces, viewpoints};
    let g = Greenhouse::icuas24().unwrap();
    let all: Vec<i64> = (1..=27).collect();
    let m = MissionSpec::new("Tomato", &all).unwrap();
    // The competition camera covers all 54 faces.
    let ideal = Camera::default();
    let view = ideal.fit_view(&ViewParams::default(), &g);
    assert!(
        uncovered_faces(&g, &ideal, &m.beds, &view)
            .unwrap()
            .is_empty()
    );
    // The D435's views of the 18 faces on the arena's walls are moved in from the walls and cut
    // off the ends of their fruit area; every other face is covered.
    let camera = fruitcount::cameras::profile("realsense_d435")
        .unwrap()
        .camera();
    let view = camera.fit_view(&ViewParams::default(), &g);
    let uncovered = uncovered_faces(&g, &camera, &m.beds, &view).unwrap();
    let faces: Vec<&str> = uncovered.iter().map(|u| u.face.as_str()).collect();
    let walls: Vec<String> = (1..=9)
        .map(|b| format!("bed {b} west"))
        .chain((19..=27).map(|b| format!("bed {b} east")))
        .collect();
    assert_eq!(faces, walls);
    assert!(uncovered.iter().all(|u| u.why.contains("cuts off")));
    // The plan keeps each of them at its standard view and chooses among several elsewhere.
    let mut o = fruitcount::mission::MissionOptions::seeded(0);
    fruitcount::eval::Strategy::Default.apply(&mut o);
    o.camera = fruitcount::cameras::profile("realsense_d435").unwrap();
    let plan = plan_mission(&g, &camera, &m, &view, &o.plan_params(&view)).unwrap();
    let standard = viewpoints(&g, &camera, &m.beds, &view).unwrap();
    for (k, v) in plan.viewpoints.iter().enumerate() {
        if faces.contains(&v.label.as_str()) {
            assert_eq!(plan.choices[k], 1, "{}", v.label);
            assert_eq!(*v, standard[k]);
        } else {
            assert!(plan.choices[k] >= 2, "{}: {}", v.label, plan.choices[k]);
        }
    }
}
