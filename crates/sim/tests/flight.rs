//! The flight: controller tracking, tilt limit, hover, collisions, voiding, determinism.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_sim::flight::{Disturbance, FlightLog, FlightParams, Simulator, Trajectory};
use fruitcount_sim::referee::{Struck, Void};
use fruitcount_sim::{Greenhouse, ObstacleKind, Reference};
use nalgebra::{Point3, Vector3};

/// A rest-to-rest straight line from `a` to `b` with a trapezoidal speed profile (the
/// planner's limits: 1.5 m/s² and `v_max`), sampled at 100 Hz, then `hold_s` of hover.
fn line(a: Vector3<f64>, b: Vector3<f64>, v_max: f64, acc: f64, hold_s: f64) -> Vec<Reference> {
    let d = (b - a).norm();
    let u = (b - a) / d;
    let v = v_max.min((acc * d).sqrt());
    let ta = v / acc;
    let tc = (d - v * ta) / v;
    let total = 2.0 * ta + tc;
    let n = ((total + hold_s) * 100.0).ceil() as usize;
    (0..=n)
        .map(|i| {
            let t = i as f64 / 100.0;
            let (s, sd, sdd) = if t < ta {
                (0.5 * acc * t * t, acc * t, acc)
            } else if t < ta + tc {
                (0.5 * acc * ta * ta + v * (t - ta), v, 0.0)
            } else if t < total {
                let r = total - t;
                (d - 0.5 * acc * r * r, acc * r, -acc)
            } else {
                (d, 0.0, 0.0)
            };
            Reference {
                t_s: t,
                position: a + u * s,
                velocity: u * sd,
                acceleration: u * sdd,
                yaw: 0.0,
                yaw_rate: 0.0,
            }
        })
        .collect()
}

/// Flies a trajectory that does not return to its start: the run ends at a time limit
/// just after the trajectory's end (a void the caller checks for).
fn fly(gh: &Greenhouse, refs: &[Reference], mut params: FlightParams) -> FlightLog {
    let start = Point3::from(refs[0].position);
    let traj = Trajectory::new(refs).unwrap();
    params.referee.time_limit_s = traj.end_s();
    let sim = Simulator::new(gh, start, refs[0].yaw, params).unwrap();
    let log = sim.fly(&traj, &[traj.end_s()], |_| {}).unwrap();
    eprintln!(
        "max error {:.4} m, rms {:.4} m, max tilt {:.2}°, {:?}",
        log.max_tracking_error_m,
        log.rms_tracking_error_m,
        log.max_tilt_rad.to_degrees(),
        log.verdict.void
    );
    log
}

/// Whether the run ended only because its time was up.
fn timed_out(log: &FlightLog) -> bool {
    matches!(log.verdict.void, Some(Void::TimeLimit { .. }))
}

fn greenhouse() -> Greenhouse {
    Greenhouse::icuas24().unwrap()
}

#[test]
fn hovers_stably_at_the_start() {
    let gh = greenhouse();
    let s = Vector3::new(1.5, 1.5, 2.0);
    let refs: Vec<Reference> = (0..=1000)
        .map(|i| Reference::hover(i as f64 / 100.0, s, 0.0))
        .collect();
    let log = fly(&gh, &refs, FlightParams::default());
    assert!(timed_out(&log));
    assert!(log.verdict.collisions.is_empty());
    // Hovering from rest at the reference: the error stays below a millimetre.
    assert!(
        log.max_tracking_error_m < 1e-3,
        "{}",
        log.max_tracking_error_m
    );
    assert!(log.max_tilt_rad < 1e-3);
    let last = log.trace.last().unwrap().state;
    assert!(last.velocity.norm() < 1e-3);
}

#[test]
fn tracks_a_straight_line_within_ten_centimetres() {
    let gh = greenhouse();
    // Along the west wall aisle at x = 1.5, from y 1.5 to 25, at the planner's limits.
    let a = Vector3::new(1.5, 1.5, 2.0);
    let b = Vector3::new(1.5, 25.0, 2.0);
    let refs = line(a, b, 5.0, 1.5, 3.0);
    let log = fly(&gh, &refs, FlightParams::default());
    assert!(
        log.verdict.collisions.is_empty(),
        "{:?}",
        log.verdict.collisions
    );
    assert!(timed_out(&log));
    assert!(
        log.max_tracking_error_m < 0.10,
        "max error {}",
        log.max_tracking_error_m
    );
    assert!(
        log.rms_tracking_error_m < 0.05,
        "rms {}",
        log.rms_tracking_error_m
    );
    // It tilts to accelerate (1.5 m/s² needs atan(1.5/9.81) = 8.7°) but not beyond.
    let tilt = log.max_tilt_rad.to_degrees();
    assert!(tilt > 7.0 && tilt < 15.0, "tilt {tilt}°");
    // The path flown is the line's length, within the tracking error.
    assert!(
        (log.verdict.distance_m - 23.5).abs() < 0.2,
        "{}",
        log.verdict.distance_m
    );
}

#[test]
fn an_impossible_step_is_flown_within_the_tilt_limit() {
    let gh = greenhouse();
    // The reference jumps 8 m at once: the controller must saturate at 30°.
    let refs: Vec<Reference> = (0..=800)
        .map(|i| {
            let p = if i == 0 { 1.5 } else { 9.5 };
            Reference::hover(i as f64 / 100.0, Vector3::new(1.5, p, 2.0), 0.0)
        })
        .collect();
    let log = fly(&gh, &refs[..], FlightParams::default());
    let tilt = log.max_tilt_rad.to_degrees();
    assert!(tilt > 20.0 && tilt < 31.0, "tilt {tilt}°");
    let last = log.trace.last().unwrap().state.position;
    assert!((last - Point3::new(1.5, 9.5, 2.0)).norm() < 0.2, "{last}");
}

#[test]
fn flying_into_a_post_is_a_collision() {
    let gh = greenhouse();
    let post = gh
        .obstacles
        .iter()
        .find(|o| o.kind == ObstacleKind::Post)
        .unwrap()
        .shape
        .aabb()
        .center();
    // Approach the post from the low-y side at 2 m and stop 0.3 m short of its centre:
    // the rotors (0.65 m half-width) must strike it.
    let a = Vector3::new(post.x, post.y - 3.0, 2.0);
    let b = Vector3::new(post.x, post.y - 0.3, 2.0);
    let refs = line(a, b, 2.0, 1.5, 2.0);
    let log = fly(&gh, &refs, FlightParams::default());
    let posts: Vec<_> = log
        .verdict
        .collisions
        .iter()
        .filter(|c| {
            matches!(
                c.struck,
                Struck::Obstacle {
                    kind: ObstacleKind::Post,
                    ..
                }
            )
        })
        .collect();
    assert!(!posts.is_empty(), "{:?}", log.verdict);
    // A scrape against the same post is one event, not one per step.
    assert!(
        log.verdict.collisions.len() <= 3,
        "{:?}",
        log.verdict.collisions
    );
}

#[test]
fn flying_over_a_shelf_unit_voids_the_run() {
    let gh = greenhouse();
    let unit = gh.shelf_units[4];
    let c = unit.center();
    // Cross the middle unit at 8.6 m, clear of the top pipes (8.34 m) and of the ceiling:
    // touching nothing, but over the plants, which voids the run whatever the height.
    let a = Vector3::new(c.x - 3.0, c.y, 8.6);
    let b = Vector3::new(c.x + 3.0, c.y, 8.6);
    let refs = line(a, b, 2.0, 1.5, 1.0);
    let log = fly(&gh, &refs, FlightParams::default());
    match log.verdict.void {
        Some(Void::OverShelfUnit { unit: u, .. }) => assert_eq!(u, 4),
        other => panic!("expected a void over unit 4, got {other:?}"),
    }
}

#[test]
fn leaving_the_arena_is_a_collision() {
    let gh = greenhouse();
    let a = Vector3::new(1.5, 1.5, 2.0);
    let b = Vector3::new(0.3, 1.5, 2.0);
    let refs = line(a, b, 1.0, 1.0, 1.0);
    let log = fly(&gh, &refs, FlightParams::default());
    let n = log
        .verdict
        .collisions
        .iter()
        .filter(|c| c.struck == Struck::ArenaBoundary)
        .count();
    assert_eq!(n, 1, "{:?}", log.verdict.collisions);
}

#[test]
fn returns_to_the_start_and_stops_the_clock() {
    let gh = greenhouse();
    let a = Vector3::new(1.5, 1.5, 2.0);
    let b = Vector3::new(1.5, 8.0, 2.0);
    let mut refs = line(a, b, 5.0, 1.5, 0.0);
    let back = line(b, a, 5.0, 1.5, 5.0);
    let t0 = refs.last().unwrap().t_s;
    refs.extend(back.into_iter().skip(1).map(|r| Reference {
        t_s: r.t_s + t0,
        ..r
    }));
    let sim = Simulator::new(&gh, Point3::from(a), 0.0, FlightParams::default()).unwrap();
    let mut taken = Vec::new();
    let log = sim
        .fly(&Trajectory::new(&refs).unwrap(), &[t0], |c| taken.push(c))
        .unwrap();
    assert_eq!(taken.len(), 1);
    assert!((taken[0].truth.position - Point3::from(b)).norm() < 0.1);
    let v = &log.verdict;
    assert!(v.returned && v.void.is_none());
    assert!(v.reported_s.unwrap() >= t0);
    // The clock stops when the UAV is within 0.2 m of the start, a little before the
    // reference itself arrives.
    let end = 2.0 * t0;
    assert!(
        v.time_s > end - 1.0 && v.time_s < end + 0.5,
        "{} vs {end}",
        v.time_s
    );
    assert!((v.distance_m - 13.0).abs() < 0.6, "{}", v.distance_m);
}

#[test]
fn the_same_seed_gives_the_same_flight_bit_for_bit() {
    let gh = greenhouse();
    let refs = line(
        Vector3::new(1.5, 1.5, 2.0),
        Vector3::new(1.5, 20.0, 3.0),
        5.0,
        1.5,
        1.0,
    );
    let params = FlightParams {
        disturbance: Disturbance::moderate(7),
        ..FlightParams::default()
    };
    let a = fly(&gh, &refs, params);
    let b = fly(&gh, &refs, params);
    assert_eq!(a, b);
    let c = fly(
        &gh,
        &refs,
        FlightParams {
            disturbance: Disturbance::moderate(8),
            ..params
        },
    );
    assert_ne!(a.trace, c.trace);
}

#[test]
fn tracks_within_fifteen_centimetres_in_wind_and_odometry_noise() {
    let gh = greenhouse();
    let refs = line(
        Vector3::new(1.5, 1.5, 2.0),
        Vector3::new(1.5, 25.0, 2.0),
        5.0,
        1.5,
        2.0,
    );
    for seed in 0..3 {
        let params = FlightParams {
            disturbance: Disturbance::moderate(seed),
            ..FlightParams::default()
        };
        let log = fly(&gh, &refs, params);
        assert!(log.verdict.collisions.is_empty() && timed_out(&log));
        assert!(
            log.max_tracking_error_m < 0.15,
            "seed {seed}: {}",
            log.max_tracking_error_m
        );
    }
}

/// A pilot that is never (or always) ready for a frame, and keeps what it is given (the
/// views' frames, and the camera stream's).
#[derive(Default)]
struct Picky {
    ready: bool,
    taken: Vec<fruitcount_sim::flight::Capture>,
    streamed: Vec<fruitcount_sim::flight::Capture>,
}

impl fruitcount_sim::flight::Pilot for Picky {
    fn captured(&mut self, capture: fruitcount_sim::flight::Capture) {
        self.taken.push(capture);
    }
    fn streamed(&mut self, capture: fruitcount_sim::flight::Capture) {
        self.streamed.push(capture);
    }
    fn next_leg(&mut self, _: &Reference, _: f64) -> Option<fruitcount_sim::flight::Leg> {
        None
    }
    fn abort(&mut self, _: &Reference, _: f64) -> Option<fruitcount_sim::flight::Leg> {
        None
    }
    fn ready(&mut self, _: &fruitcount_sim::UavState, _: &Reference) -> bool {
        self.ready
    }
}

#[test]
fn a_view_passed_too_fast_to_stop_at_is_not_braked_for_and_a_slow_one_is_waited_at() {
    use fruitcount_sim::flight::{Leg, MAX_STOP_SPEED_M_S, SETTLE_TIMEOUT_S};
    let gh = greenhouse();
    let (a, b) = (Vector3::new(1.5, 1.5, 2.0), Vector3::new(1.5, 8.0, 2.0));
    let refs = line(a, b, 5.0, 1.5, 5.0);
    // Halfway, at full speed (3.1 m/s), and at the end, at rest.
    let middle = refs
        .iter()
        .find(|r| r.position.y >= 0.5 * (a.y + b.y))
        .unwrap()
        .t_s;
    let end = refs.iter().find(|r| r.position == b).unwrap().t_s + 0.5;
    let fly = |ready: bool| {
        let mut params = FlightParams::default();
        params.referee.time_limit_s = refs.last().unwrap().t_s + 2.0 * SETTLE_TIMEOUT_S;
        let sim = Simulator::new(&gh, Point3::from(a), 0.0, params).unwrap();
        let mut pilot = Picky {
            ready,
            ..Picky::default()
        };
        let leg = Leg {
            references: refs.clone(),
            captures: vec![middle, end],
        };
        let log = sim.fly_piloted(leg, &mut pilot).unwrap();
        (log, pilot.taken)
    };
    let (calm, taken) = fly(true);
    assert!(taken.iter().all(|c| c.ready && c.waited_s == 0.0));
    let (picky, unready) = fly(false);
    assert_eq!(unready.len(), 2);
    // The fast pass: taken at once, unready, with the flight as it was.
    assert!(unready[0].reference.velocity.norm() > 2.0 * MAX_STOP_SPEED_M_S);
    assert!(!unready[0].ready && unready[0].waited_s == 0.0);
    assert!((unready[0].requested_s - taken[0].requested_s).abs() < 0.011);
    assert!(picky.max_tracking_error_m <= calm.max_tracking_error_m + 1e-3);
    assert!(picky.max_tilt_rad <= calm.max_tilt_rad + 1e-3);
    // At rest: waited for, up to the timeout, then taken unready.
    assert!(!unready[1].ready);
    assert!((unready[1].waited_s - SETTLE_TIMEOUT_S).abs() < 0.05);
}

/// The camera's stream ([`Simulator::with_stream`]): a frame at the first control tick at or
/// after each tick of its rate, taken as a view's is, with the camera's faults drawn for it,
/// and the flight the same as without it, in wind and odometry noise too.
#[test]
fn the_camera_stream_takes_a_frame_each_tick_without_changing_the_flight() {
    use fruitcount_sim::faults::{Faults, FrameFault};
    use fruitcount_sim::flight::{Leg, stream_key};
    let gh = greenhouse();
    let refs = line(
        Vector3::new(1.5, 1.5, 2.0),
        Vector3::new(1.5, 12.0, 3.0),
        5.0,
        1.5,
        1.0,
    );
    let traj = Trajectory::new(&refs).unwrap();
    let mut params = FlightParams {
        disturbance: Disturbance::moderate(3),
        ..FlightParams::default()
    };
    params.referee.time_limit_s = traj.end_s();
    let mut faults = Faults::default();
    faults.set("frame_drop=0.3").unwrap();
    faults.set("frame_stale=0.2").unwrap();
    let fly = |hz: f64| {
        let sim = Simulator::new(&gh, Point3::from(refs[0].position), 0.0, params)
            .unwrap()
            .with_faults(faults.realise(5, traj.end_s()))
            .with_stream(hz);
        let mut pilot = Picky {
            ready: true,
            ..Picky::default()
        };
        let leg = Leg {
            references: refs.clone(),
            captures: vec![traj.end_s()],
        };
        (sim.fly_piloted(leg, &mut pilot).unwrap(), pilot.streamed)
    };
    let (without, none) = fly(0.0);
    assert!(none.is_empty());
    for hz in [7.0, 10.0, 50.0] {
        let (with, frames) = fly(hz);
        assert_eq!(with, without, "{hz} Hz changed the flight");
        // One frame per tick, at the first control tick (50 Hz) at or after it.
        let end = with.trace.last().unwrap().state.t_s;
        let ticks: Vec<u64> = frames.iter().map(|c| c.index as u64).collect();
        assert_eq!(
            ticks,
            (0..ticks.len() as u64).collect::<Vec<_>>(),
            "{hz} Hz"
        );
        assert!(
            (ticks.len() as f64 - end * hz).abs() <= 1.5,
            "{hz} Hz: {} frames in {end} s",
            ticks.len()
        );
        let faults_plan = faults.realise(5, traj.end_s());
        for c in &frames {
            let tick = c.index as f64 / hz;
            assert!(c.requested_s + 1e-9 >= tick && c.requested_s < tick + 0.02 + 1e-9);
            // Its fault is the stream's own draw; a stale frame is exposed 0.5 s before.
            assert_eq!(c.fault, faults_plan.frame(stream_key(c.index as u64)));
            let lag = if c.fault == Some(FrameFault::Stale) {
                0.5
            } else {
                0.0
            };
            assert!((c.requested_s - lag - c.stamp_s).abs() < 1e-9, "{c:?}");
            // (A stale frame asked for in the first half second shows the start.)
            assert!(
                (c.truth.t_s - c.stamp_s.max(0.0)).abs() <= 0.005 + 1e-9,
                "{c:?}"
            );
        }
        let drops = frames
            .iter()
            .filter(|c| c.fault == Some(FrameFault::Drop))
            .count();
        assert!(
            drops > 0 && drops < frames.len(),
            "{drops} of {}",
            frames.len()
        );
    }
}
