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

/// The pose at `t` from samples sorted by stamp: the last sample with exactly that stamp, else
/// the interpolation of its neighbours (at most 0.5 s apart).
pub(super) fn pose_at(samples: &[Stamped], t: u64) -> Option<Isometry3<f64>> {
    let k = samples.partition_point(|s| s.0 <= t);
    if k > 0 && samples[k - 1].0 == t {
        return Some(samples[k - 1].1);
    }
    let (a, b) = (samples.get(k.checked_sub(1)?)?, samples.get(k)?);
    if b.0 - a.0 > 500_000_000 {
        return None;
    }
    let s = (t - a.0) as f64 / (b.0 - a.0) as f64;
    Some(a.1.lerp_slerp(&b.1, s))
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
