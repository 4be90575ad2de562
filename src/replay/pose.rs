//! Phase 3a: where the camera was: odometry poses interpolated at a frame's stamp, the mount
//! from `/tf_static`, and the intrinsics from `camera_info`.

use fruitcount_ros::msg::{CameraInfo, Odometry, Transform};
use fruitcount_vision as vision;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::collections::BTreeMap;

pub(super) fn isometry(t: &Transform) -> Isometry3<f64> {
    let r = &t.rotation;
    Isometry3::from_parts(
        Translation3::new(t.translation.x, t.translation.y, t.translation.z),
        UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// The pose of an odometry message (body in its world frame).
pub(crate) fn odom_isometry(o: &Odometry) -> Isometry3<f64> {
    let p = &o.pose.pose;
    Isometry3::from_parts(
        Translation3::new(p.position.x, p.position.y, p.position.z),
        UnitQuaternion::from_quaternion(Quaternion::new(
            p.orientation.w,
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
        )),
    )
}

/// A pose at a stamp, ns.
pub(super) type Stamped = (u64, Isometry3<f64>);

/// Gaps in the odometry up to this many of the stream's typical intervals (the median of the
/// positive ones among the [`GAP_WINDOW`] samples around the frame) are bridged by
/// interpolation: a lost sample or two.
pub(super) const GAP_INTERVALS: u64 = 3;

/// How many samples around a frame its odometry's typical interval is taken from.
pub(super) const GAP_WINDOW: usize = 32;

/// Across a longer gap (up to 0.5 s) the UAV may have turned in a way its ends do not show,
/// and a pose interpolated there misplaces the frame's fruit. (Seen: 0.12 s of lost 50 Hz
/// odometry while the UAV's roll rate changed put a tomato 9 cm off its other views, and it
/// was counted twice.) Such a gap is bridged only when the motion on both sides, carried on
/// into the gap, agrees with the interpolation at the frame within these: 2 cm and 0.5° (at
/// the competition's 3 m standoff, 2.6 cm on the plants; fruit seen from opposite sides merge
/// within 10 cm). On a recording that lost the 5 samples after each of its 209 frames, the
/// motion around 3 in 4 of the gaps agreed within 0.5° (median 0.1°, 1 in 10 beyond 1°).
pub(super) const GAP_AGREE_M: f64 = 0.02;
/// See [`GAP_AGREE_M`], radians.
pub(super) const GAP_AGREE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The pose at `t` from samples sorted by stamp: the last sample with exactly that stamp, else
/// the interpolation of its neighbours: across a gap of at most [`GAP_INTERVALS`] typical
/// intervals, or one of at most 0.5 s across which the motion on both sides agrees with it
/// ([`GAP_AGREE_M`]).
///
/// ```text
/// 50 Hz samples: 0, 20, 40, 60 ms     → a frame at 30 ms, between 20 and 40: placed
/// 40 and 60 lost: 0, 20, 80 ms        → a frame at 30 ms, in a 60 ms gap: placed
/// 40 to 100 lost: 0, 20, 120, 140 ms  → a frame at 30 ms, in a 100 ms gap: placed when the
///                                       motion at 0–20 and at 120–140, carried to 30 ms,
///                                       agrees with the interpolation there
/// ```
pub(super) fn pose_at(samples: &[Stamped], t: u64) -> Option<Isometry3<f64>> {
    let k = samples.partition_point(|s| s.0 <= t);
    if k > 0 && samples[k - 1].0 == t {
        return Some(samples[k - 1].1);
    }
    let (a, b) = (samples.get(k.checked_sub(1)?)?, samples.get(k)?);
    let gap = b.0 - a.0;
    if gap > 500_000_000 {
        return None;
    }
    let s = (t - a.0) as f64 / gap as f64;
    let pose = a.1.lerp_slerp(&b.1, s);
    if gap <= GAP_INTERVALS.saturating_mul(typical_interval(samples, k)) {
        return Some(pose);
    }
    // The motion before the gap carried forward to t, and the motion after it carried back.
    let before = k.checked_sub(2).map(|i| &samples[i]);
    let after = samples.get(k + 1);
    let carried = [before.map(|p| (p, a)), after.map(|n| (n, b))];
    let mut any = false;
    for (from, to) in carried.into_iter().flatten() {
        // A side whose two samples share a stamp or lie far apart tells nothing.
        let Some(guess) = carry(from, to, t) else {
            continue;
        };
        let off = (guess.translation.vector - pose.translation.vector).norm();
        let turn = guess.rotation.angle_to(&pose.rotation);
        if off > GAP_AGREE_M || turn > GAP_AGREE_RAD {
            return None;
        }
        any = true;
    }
    any.then_some(pose)
}

/// The motion from sample `from` to sample `to` carried on (or back) to `t`, at its rate; None
/// when the two share a stamp or are more than 0.25 s apart (too far to tell a rate).
fn carry(from: &Stamped, to: &Stamped, t: u64) -> Option<Isometry3<f64>> {
    let span = to.0 as f64 - from.0 as f64;
    if span == 0.0 || span.abs() > 0.25e9 {
        return None;
    }
    let s = (t as f64 - to.0 as f64) / span;
    let step = to.1.rotation * from.1.rotation.inverse();
    let rotation = UnitQuaternion::from_scaled_axis(step.scaled_axis() * s) * to.1.rotation;
    let translation =
        to.1.translation.vector + (to.1.translation.vector - from.1.translation.vector) * s;
    Some(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}

/// The median of the positive intervals between the [`GAP_WINDOW`] samples around index `k`
/// (ns; 0.5 s when there are none).
fn typical_interval(samples: &[Stamped], k: usize) -> u64 {
    let from = k.saturating_sub(GAP_WINDOW / 2);
    let to = (from + GAP_WINDOW).min(samples.len());
    let from = to.saturating_sub(GAP_WINDOW);
    let mut gaps: Vec<u64> = samples[from..to]
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .filter(|&g| g > 0)
        .collect();
    if gaps.is_empty() {
        return 500_000_000;
    }
    let mid = gaps.len() / 2;
    *gaps.select_nth_unstable(mid).1
}

/// The `camera_info` of a colour image: the one beside its topic (`…/image_raw` →
/// `…/camera_info`), else one in its optical frame.
pub(super) fn camera_info_for<'a>(
    infos: &'a BTreeMap<String, CameraInfo>,
    rgb_topic: &str,
    frame_id: &str,
) -> Option<(&'a String, &'a CameraInfo)> {
    let beside = format!(
        "{}/camera_info",
        rgb_topic.rsplit_once('/').map_or("", |(dir, _)| dir)
    );
    infos
        .get_key_value(&beside)
        .or_else(|| infos.iter().find(|(_, i)| i.header.frame_id == frame_id))
}

/// The intrinsics of a `camera_info`, for the detector.
pub(super) fn intrinsics_of_info(info: &CameraInfo) -> vision::Intrinsics {
    vision::Intrinsics {
        fx: info.k[0],
        fy: info.k[4],
        cx: info.k[2],
        cy: info.k[5],
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Samples at the stamps (ms), the body at x = stamp in metres / 1000 · 1 m/s.
    fn at_ms(ms: &[u64]) -> Vec<Stamped> {
        ms.iter()
            .map(|&m| {
                let pose = Isometry3::translation(m as f64 * 1e-3, 0.0, 0.0);
                (m * 1_000_000, pose)
            })
            .collect()
    }

    fn x_at(samples: &[Stamped], ms: u64) -> Option<f64> {
        pose_at(samples, ms * 1_000_000).map(|p| p.translation.vector.x)
    }

    /// Samples of a UAV moving along x at 1 m/s and rolling at `roll_rate(t)` rad/s (t in s),
    /// integrated at 1 ms, at the stamps (ms).
    fn flown(ms: &[u64], roll_rate: impl Fn(f64) -> f64) -> Vec<Stamped> {
        let last = ms.iter().copied().max().unwrap_or(0);
        let mut roll = vec![0.0; last as usize + 1];
        for m in 1..=last as usize {
            roll[m] = roll[m - 1] + roll_rate(m as f64 * 1e-3) * 1e-3;
        }
        ms.iter()
            .map(|&m| {
                let pose = Isometry3::from_parts(
                    Translation3::new(m as f64 * 1e-3, 0.0, 0.0),
                    UnitQuaternion::from_euler_angles(roll[m as usize], 0.0, 0.0),
                );
                (m * 1_000_000, pose)
            })
            .collect()
    }

    #[test]
    fn a_longer_gap_is_bridged_only_where_the_motion_around_it_agrees() {
        // 50 Hz, 340 to 400 ms lost (80 ms), a frame at 350 ms.
        let kept: Vec<u64> = (0..50)
            .map(|k| k * 20)
            .filter(|m| !(340..=400).contains(m))
            .collect();
        // Flying straight and level: the interpolation is exact, and the frame is placed.
        let level = flown(&kept, |_| 0.0);
        assert!((x_at(&level, 350).unwrap() - 0.35).abs() < 1e-9);
        // Rolling at a steady 40°/s: still agrees (a steady turn carries on as interpolated).
        let steady = flown(&kept, |_| 40f64.to_radians());
        assert!(x_at(&steady, 350).is_some());
        // The roll rate reversing inside the gap (as when a leg starts): the interpolation
        // is off by about a degree there, and the frame is not placed.
        let reversing = flown(&kept, |t| {
            if t < 0.37 {
                40f64.to_radians()
            } else {
                -40f64.to_radians()
            }
        });
        assert_eq!(x_at(&reversing, 350), None);
        let truth = flown(&(0..50).map(|k| k * 20).collect::<Vec<_>>(), |t| {
            if t < 0.37 {
                40f64.to_radians()
            } else {
                -40f64.to_radians()
            }
        });
        let at = |s: &[Stamped]| pose_at(s, 350_000_000).unwrap();
        let interpolated = {
            let (a, b) = (&reversing[16], &reversing[17]);
            a.1.lerp_slerp(&b.1, 30.0 / 80.0)
        };
        assert!(interpolated.rotation.angle_to(&at(&truth).rotation) > GAP_AGREE_RAD);
    }

    #[test]
    fn a_pose_is_interpolated_across_a_lost_sample_or_two_but_not_a_longer_loss() {
        let every: Vec<u64> = (0..50).map(|k| k * 20).collect();
        let all = at_ms(&every);
        assert!((x_at(&all, 330).unwrap() - 0.33).abs() < 1e-12);
        assert_eq!(x_at(&all, 340), Some(0.34)); // a sample's own stamp
        // 340 and 360 lost: a 60 ms gap, three intervals: bridged.
        let two_lost: Vec<u64> = every
            .iter()
            .copied()
            .filter(|&m| m != 340 && m != 360)
            .collect();
        assert!((x_at(&at_ms(&two_lost), 350).unwrap() - 0.35).abs() < 1e-12);
        // 340 to 400 lost: an 80 ms gap, bridged at a steady speed (the motion on both sides
        // agrees with the interpolation), and so with one side known (the latest sample after
        // a gap, as a live counter has it).
        let four_lost: Vec<u64> = every
            .iter()
            .copied()
            .filter(|&m| !(340..=400).contains(&m))
            .collect();
        let s = at_ms(&four_lost);
        for ms in [321, 350, 399, 419] {
            assert!(
                (x_at(&s, ms).unwrap() - ms as f64 * 1e-3).abs() < 1e-9,
                "{ms} ms"
            );
        }
        assert!((x_at(&at_ms(&[0, 20, 40, 200]), 100).unwrap() - 0.1).abs() < 1e-9);
    }

    #[test]
    fn the_gap_allowed_follows_the_streams_own_rate() {
        // 10 Hz odometry: 100 ms apart is its rate, and 250 ms (one and a half lost) bridged.
        let slow: Vec<u64> = (0..30).map(|k| k * 100).filter(|&m| m != 1200).collect();
        let s = at_ms(&slow);
        assert!((x_at(&s, 1150).unwrap() - 1.15).abs() < 1e-12);
        assert!((x_at(&s, 1250).unwrap() - 1.25).abs() < 1e-12);
        // A stream at 1 Hz is not bridged at all: 0.5 s at most.
        let sparse = at_ms(&[0, 1000, 2000, 3000]);
        assert_eq!(x_at(&sparse, 1500), None);
        // Repeated stamps do not make the typical interval zero.
        let mut doubled = at_ms(&(0..20).map(|k| k * 20).collect::<Vec<_>>());
        doubled.extend(at_ms(&(0..20).map(|k| k * 20).collect::<Vec<_>>()));
        doubled.sort_by_key(|s| s.0);
        assert!(x_at(&doubled, 110).is_some());
        // Outside the samples: nothing.
        assert_eq!(x_at(&doubled, 1000), None);
    }
}
