//! Each fault kind injected into a whole mission: noticed, recovered, and the count exact; or,
//! where recovery is impossible by construction, the count reported incomplete. Every mission
//! is `Tomato 2 3 8` in the organisers' scenario eval_4 (11 tomatoes; bed 8 has none, so a bed
//! without fruit must still be seen from both sides to count as complete).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount::mission::{Mission, MissionOptions, run_mission};
use fruitcount::plan::MissionSpec;
use fruitcount::sim::{FaultKind, Faults};

/// The mission with `items` (`kind=rate`, `kind.key=value`) injected, noise seed `seed`.
fn fly(items: &[&str], seed: u64) -> Mission {
    let spec = MissionSpec::new("Tomato", &[2, 3, 8]).unwrap();
    let mut options = MissionOptions::scenario("eval_4");
    options.seed = seed;
    let mut faults = Faults::default();
    for item in items {
        faults.set(item).unwrap();
    }
    options.faults = faults;
    run_mission(&spec, &options).unwrap()
}

fn noticed(m: &Mission) -> Vec<String> {
    m.report
        .faults
        .as_ref()
        .map(|f| f.noticed.iter().map(|n| n.what.clone()).collect())
        .unwrap_or_default()
}

fn injected(m: &Mission) -> Vec<FaultKind> {
    m.report
        .faults
        .as_ref()
        .map(|f| f.injected.iter().map(|e| e.kind).collect())
        .unwrap_or_default()
}

/// Exact, complete, no collision, returned.
fn assert_recovered(m: &Mission, what: &str) {
    let r = &m.report;
    assert_eq!(r.count, r.truth, "{what}: per bed {:?}", r.per_bed);
    assert!(r.per_bed.iter().all(|b| b.count == b.truth), "{what}");
    assert!(r.complete, "{what}: incomplete {:?}", r.incomplete_beds);
    assert_eq!(r.collisions, 0, "{what}: {:?}", r.collision_events);
    assert!(r.void.is_none(), "{what}: {:?}", r.void);
}

#[test]
fn each_frame_fault_is_noticed_recaptured_and_the_count_exact() {
    for (item, problem) in [
        ("frame_drop=0.3", "missing"),
        ("frame_black=0.3", "black"),
        ("frame_stripes=0.3", "corrupt"),
        ("frame_half=0.3", "corrupt"),
        ("depth_missing=0.3", "no_depth"),
        ("frame_stale=0.3", "stale"),
    ] {
        let m = fly(&[item], 1);
        let seen = noticed(&m);
        assert!(
            seen.iter().any(|s| s == problem),
            "{item}: noticed {seen:?}"
        );
        assert!(
            seen.iter().all(|s| s == problem),
            "{item}: only its own problem, noticed {seen:?}"
        );
        // Every unusable frame was taken again: more frames than views.
        assert!(m.frames.len() > 6, "{item}: {} frames", m.frames.len());
        assert!(m.frames.iter().any(|f| f.attempt > 0), "{item}");
        assert_recovered(&m, item);
        // The recaptures cost time: the mission is longer than the plan.
        assert!(
            m.report.time_s > m.report.flight.planned_duration_s + 2.0,
            "{item}: {:?}",
            m.report.flight
        );
    }
}

#[test]
fn a_camera_that_never_delivers_gives_an_incomplete_count_not_a_wrong_exact_one() {
    let m = fly(&["frame_drop=1"], 0);
    let r = &m.report;
    assert!(!r.complete);
    assert_eq!(r.incomplete_beds, vec![2, 3, 8]);
    // Three frames of each of the six views, then given up.
    assert_eq!(m.frames.len(), 18);
    assert!(
        r.faults
            .as_ref()
            .unwrap()
            .noticed
            .iter()
            .any(|n| n.action.starts_with("given up after 3 frames"))
    );
    // Safe all the same: home, no collision.
    assert_eq!(r.collisions, 0);
    assert!(r.void.is_none(), "{:?}", r.void);
}

#[test]
fn frozen_or_jumping_odometry_makes_the_uav_hold_then_go_on_with_an_exact_count() {
    let calm = fly(&[], 0).report.time_s;
    for (item, seen) in [
        ("odometry_freeze=1", "odometry_stale"),
        ("odometry_jump=1", "odometry_rejected"),
    ] {
        let m = fly(&[item], 0);
        assert_eq!(injected(&m).len(), 1, "{item}");
        assert_eq!(noticed(&m), vec![seen.to_string()], "{item}");
        assert_recovered(&m, item);
        // The hold costs some of the outage and the braking, not more.
        let t = m.report.time_s;
        assert!(
            t > calm + 0.3 && t < calm + 4.0,
            "{item}: {t} s against {calm} s without the fault"
        );
    }
}

#[test]
fn a_jump_is_rejected_rather_than_flown_after() {
    // A 3 m jump flown after would put the UAV into a shelf; rejected, it is not even felt.
    let m = fly(&["odometry_jump=1", "odometry_jump.distance_m=3"], 0);
    assert_recovered(&m, "a 3 m jump");
    assert!(m.report.flight.max_tracking_error_m < 0.15);
}

#[test]
fn odometry_lost_past_the_hold_timeout_flies_home_and_says_the_count_is_incomplete() {
    let m = fly(&["odometry_freeze=1", "odometry_freeze.duration_s=8"], 0);
    let r = &m.report;
    let seen = noticed(&m);
    assert!(seen.contains(&"hold_timeout".to_string()), "{seen:?}");
    assert!(!r.complete);
    assert!(!r.incomplete_beds.is_empty());
    assert_eq!(r.collisions, 0, "{:?}", r.collision_events);
    assert!(r.void.is_none(), "{:?}", r.void);
    // Home well before the referee's limit.
    assert!(r.time_s < 60.0);
}

#[test]
fn wind_storm_gust_and_a_weak_rotor_are_ridden_out_with_an_exact_count() {
    for item in ["wind_storm=1", "gust=1", "weak_rotor=1"] {
        let m = fly(&[item], 0);
        assert_eq!(injected(&m).len(), 1, "{item}");
        assert_recovered(&m, item);
        assert_eq!(m.frames.len(), 6, "{item}: no frame needed again");
    }
}

#[test]
fn a_small_clock_offset_is_tolerated_and_a_large_one_is_noticed() {
    let m = fly(&["clock_offset=1"], 0);
    assert_recovered(&m, "a 30 ms offset");
    for seed in [0, 1] {
        let m = fly(&["clock_offset=1", "clock_offset.offset_s=0.5"], seed);
        let seen = noticed(&m);
        // Ahead: a stamp after the arrival; behind: a frame older than it may be.
        assert!(
            seen.iter().all(|s| s == "clock_skew" || s == "stale") && !seen.is_empty(),
            "{seen:?}"
        );
        assert!(
            !m.report.complete,
            "every frame is off: nothing can be counted"
        );
    }
}

#[test]
fn the_same_faults_and_seed_give_the_same_report() {
    let items = ["frame_drop=0.3", "odometry_freeze=1", "gust=1"];
    let a = fly(&items, 5);
    let b = fly(&items, 5);
    assert_eq!(a.report, b.report);
}
