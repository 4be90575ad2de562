//! Whether a delivered frame can be counted: the checks a camera driver's client makes before it
//! trusts a frame. They read only what arrived (the image, its depth, its stamp) and the
//! estimator's trust, never the fault injector.

use fruitcount_planner::Viewpoint;
use fruitcount_sim::camera::UavPose;
use fruitcount_sim::{BedId, Camera, Frame, Greenhouse, Reference, Renderer, UavState};
use nalgebra::Vector3;
use serde::Serialize;

/// The oldest a frame may be when it arrives, s: a frame exposed longer ago than this was not
/// taken where it was asked for.
pub const MAX_FRAME_AGE_S: f64 = 0.1;

/// The farthest a frame's stamp may be after its arrival, s: a frame cannot arrive before it
/// is exposed, so a later stamp means the camera's clock is off the odometry's, and its pose
/// would be looked up at the wrong time.
pub const MAX_CLOCK_SKEW_S: f64 = 0.1;

/// The farthest the UAV may believe it is from the planned view when the frame is taken, m.
/// In calm air the controller passes the views within 0.03 m (0.05 m with the robustness
/// tests' odometry noise); more means a push moved it, and the view may miss the bed's edge.
pub const MAX_VIEW_OFFSET_M: f64 = 0.1;

/// The largest angle between the camera's optical axis (the body's forward axis) and the
/// view's (level, at the view's heading) at a frame, degrees. Over 434 frames of 40 calm
/// missions it was at most 8.2° (braking and speeding up pitch the UAV as it passes a view); in
/// a σ 10 N storm the frames that lost a fruit had 11–22° (at 3 m, 11° moves the view 0.6 m
/// up or down the bed).
pub const MAX_VIEW_AXIS_ERROR_DEG: f64 = 10.0;

/// The largest roll about the optical axis at a frame, degrees (a rotation of the image; calm
/// frames had up to 13.5°).
pub const MAX_VIEW_ROLL_DEG: f64 = 16.0;

/// Rows whose every pixel is the same colour, beyond which a frame is corrupt. A real exposure
/// has noise (σ ≈ 2 levels), so a flat row of 640 pixels is never an image.
pub const MAX_FLAT_ROWS: usize = 4;

/// The share of black pixels (every channel ≤ 2) beyond which a frame is black.
const BLACK_SHARE: f64 = 0.98;

/// Why a frame cannot be counted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "problem")]
pub enum FrameProblem {
    /// No frame arrived.
    Missing,
    /// It arrived without its depth image (or with one of another size).
    NoDepth,
    /// It is black.
    Black,
    /// Rows of it are one flat colour: a torn or half-written transfer.
    Corrupt {
        /// How many rows are flat.
        flat_rows: usize,
    },
    /// It was exposed too long before it was asked for.
    Stale {
        /// How long before, s.
        age_s: f64,
    },
    /// Its stamp is later than its arrival: the camera's clock is ahead of the odometry's.
    ClockSkew {
        /// By how much at least, s.
        ahead_s: f64,
    },
    /// It was taken away from the planned view, or looking off it (a push moved or tilted
    /// the UAV).
    OffView {
        /// The distance from the planned position, m.
        offset_m: f64,
        /// The angle between the optical axis and the view's, degrees.
        axis_error_deg: f64,
        /// The roll about the optical axis, degrees.
        roll_deg: f64,
    },
    /// The UAV did not trust its own pose at the frame's stamp (odometry frozen or
    /// rejected): its fruit cannot be located.
    UntrustedPose,
    /// It was taken passing the view too fast to stop at
    /// ([`MAX_STOP_SPEED_M_S`](fruitcount_sim::flight::MAX_STOP_SPEED_M_S)), tilted so that
    /// it does not hold the bed's fruit area as the level view does, or with a propeller
    /// blade over it ([`fruitcount_sim::Camera::holds_view`]).
    OutOfFrame,
}

impl FrameProblem {
    /// The snake_case name.
    pub fn name(&self) -> &'static str {
        match self {
            FrameProblem::Missing => "missing",
            FrameProblem::NoDepth => "no_depth",
            FrameProblem::Black => "black",
            FrameProblem::Corrupt { .. } => "corrupt",
            FrameProblem::Stale { .. } => "stale",
            FrameProblem::ClockSkew { .. } => "clock_skew",
            FrameProblem::OffView { .. } => "off_view",
            FrameProblem::UntrustedPose => "untrusted_pose",
            FrameProblem::OutOfFrame => "out_of_frame",
        }
    }
}

/// How far the UAV believes its camera is from the planned view: the position's distance
/// (m), the optical axis's angle to the view's (degrees) and the roll about it (degrees).
///
/// ```
/// use fruitcount::mission::{ViewError, view_error};
/// use fruitcount::sim::{Reference, UavState};
/// use nalgebra::{Point3, UnitQuaternion, Vector3};
/// let at = Reference::hover(0.0, Vector3::new(1.0, 2.0, 3.0), 0.0);
/// // Pitched 12° (looking down) and rolled 5°, 4 cm off.
/// let belief = UavState {
///     t_s: 0.0,
///     position: Point3::new(1.0, 2.04, 3.0),
///     velocity: Vector3::zeros(),
///     attitude: UnitQuaternion::from_euler_angles(5f64.to_radians(), 12f64.to_radians(), 0.0),
///     angular_velocity_body: Vector3::zeros(),
/// };
/// let e = view_error(&belief, &at);
/// assert!((e.offset_m - 0.04).abs() < 1e-9);
/// assert!((e.axis_error_deg - 12.0).abs() < 1e-9 && (e.roll_deg - 5.0).abs() < 1e-9);
/// assert!(!e.on_view());
/// ```
pub fn view_error(belief: &UavState, reference: &Reference) -> ViewError {
    let forward = belief.attitude * Vector3::x();
    let planned = Vector3::new(reference.yaw.cos(), reference.yaw.sin(), 0.0);
    let (roll, _, _) = belief.attitude.euler_angles();
    ViewError {
        offset_m: (belief.position.coords - reference.position).norm(),
        axis_error_deg: forward.dot(&planned).clamp(-1.0, 1.0).acos().to_degrees(),
        roll_deg: roll.to_degrees().abs(),
    }
}

/// [`view_error`]'s answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewError {
    /// The position's distance from the view's, m.
    pub offset_m: f64,
    /// The optical axis's angle to the view's, degrees.
    pub axis_error_deg: f64,
    /// The roll about the optical axis, degrees.
    pub roll_deg: f64,
}

impl ViewError {
    /// Whether a frame taken so sees the view as planned (every bound of the module).
    pub fn on_view(&self) -> bool {
        self.offset_m <= MAX_VIEW_OFFSET_M
            && self.axis_error_deg <= MAX_VIEW_AXIS_ERROR_DEG
            && self.roll_deg <= MAX_VIEW_ROLL_DEG
    }
}

/// The first problem of a delivered frame, or None when it can be counted. `view` is
/// [`view_error`] at the capture.
pub fn problem(
    delivered: Option<&Frame>,
    stamp_s: f64,
    requested_s: f64,
    trusted: bool,
    view: ViewError,
) -> Option<FrameProblem> {
    let Some(f) = delivered else {
        return Some(FrameProblem::Missing);
    };
    let n = f.width * f.height;
    if f.depth.len() != n || f.rgb.len() != 3 * n {
        return Some(FrameProblem::NoDepth);
    }
    let black = f
        .rgb
        .chunks_exact(3)
        .filter(|p| p.iter().all(|&c| c <= 2))
        .count();
    if n > 0 && black as f64 >= BLACK_SHARE * n as f64 {
        return Some(FrameProblem::Black);
    }
    let flat_rows = flat_rows(f);
    if flat_rows > MAX_FLAT_ROWS {
        return Some(FrameProblem::Corrupt { flat_rows });
    }
    let age_s = requested_s - stamp_s;
    if age_s > MAX_FRAME_AGE_S {
        return Some(FrameProblem::Stale { age_s });
    }
    if -age_s > MAX_CLOCK_SKEW_S {
        return Some(FrameProblem::ClockSkew { ahead_s: -age_s });
    }
    if !trusted {
        return Some(FrameProblem::UntrustedPose);
    }
    if !view.on_view() {
        return Some(FrameProblem::OffView {
            offset_m: view.offset_m,
            axis_error_deg: view.axis_error_deg,
            roll_deg: view.roll_deg,
        });
    }
    None
}

/// Rows of one colour throughout.
fn flat_rows(f: &Frame) -> usize {
    if f.width == 0 {
        return 0;
    }
    f.rgb
        .chunks_exact(3 * f.width)
        .filter(|row| {
            let first = &row[..3];
            row.chunks_exact(3).all(|p| p == first)
        })
        .count()
}

/// Whether a frame from `pose` holds the fruit area of `bed` as well as the level frame from its
/// `planned` view does ([`Camera::holds_view`]; a tilted pass can rotate a narrow camera's
/// frame off the bed's ends), with no propeller blade over it where the level view has none (a
/// rolled pass can turn the area's top corner under a blade).
pub(super) fn holds_planned_view(
    camera: &Camera,
    renderer: &Renderer,
    greenhouse: &Greenhouse,
    bed: BedId,
    planned: &Viewpoint,
    pose: &UavPose,
) -> bool {
    let level = UavPose {
        position: planned.position.into(),
        roll: 0.0,
        pitch: 0.0,
        yaw: planned.yaw,
    };
    let clear = |pose: &UavPose| {
        let c = camera.bed_corners(greenhouse, bed, pose);
        let quad: Option<Vec<(f64, f64)>> = [c[0], c[1], c[3], c[2]].into_iter().collect();
        quad.is_some_and(|q| !renderer.propellers_cover(&q))
    };
    camera.holds_view(greenhouse, bed, &level, pose) && (clear(pose) || !clear(&level))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noisy(w: usize, h: usize) -> Frame {
        // A deterministic hash as noise: no row is flat.
        let rgb = (0..w * h * 3)
            .map(|i| ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as u8)
            .collect();
        Frame {
            width: w,
            height: h,
            rgb,
            depth: vec![3.0; w * h],
            ids: vec![0; w * h],
            world_from_camera: nalgebra::Isometry3::identity(),
        }
    }

    const OK: ViewError = ViewError {
        offset_m: 0.01,
        axis_error_deg: 5.0,
        roll_deg: 5.0,
    };

    #[test]
    fn a_good_frame_has_no_problem_and_each_fault_its_own() {
        let f = noisy(64, 48);
        assert_eq!(problem(Some(&f), 1.0, 1.0, true, OK), None);
        assert_eq!(
            problem(None, 1.0, 1.0, true, OK),
            Some(FrameProblem::Missing)
        );
        let mut d = f.clone();
        d.depth.clear();
        assert_eq!(
            problem(Some(&d), 1.0, 1.0, true, OK),
            Some(FrameProblem::NoDepth)
        );
        let mut b = f.clone();
        b.rgb.fill(1);
        assert_eq!(
            problem(Some(&b), 1.0, 1.0, true, OK),
            Some(FrameProblem::Black)
        );
        let mut h = f.clone();
        h.rgb[40 * 64 * 3..].fill(0);
        assert_eq!(
            problem(Some(&h), 1.0, 1.0, true, OK),
            Some(FrameProblem::Corrupt { flat_rows: 8 })
        );
        assert_eq!(
            problem(Some(&f), 0.5, 1.0, true, OK),
            Some(FrameProblem::Stale { age_s: 0.5 })
        );
        // A camera clock a little ahead of the odometry's is tolerated; far ahead, not.
        assert_eq!(problem(Some(&f), 1.03, 1.0, true, OK), None);
        assert_eq!(
            problem(Some(&f), 1.5, 1.0, true, OK),
            Some(FrameProblem::ClockSkew { ahead_s: 0.5 })
        );
        assert_eq!(
            problem(Some(&f), 1.0, 1.0, false, OK),
            Some(FrameProblem::UntrustedPose)
        );
        let off = ViewError {
            offset_m: 0.2,
            ..OK
        };
        assert_eq!(
            problem(Some(&f), 1.0, 1.0, true, off),
            Some(FrameProblem::OffView {
                offset_m: 0.2,
                axis_error_deg: 5.0,
                roll_deg: 5.0
            })
        );
        for e in [
            ViewError {
                axis_error_deg: 11.0,
                ..OK
            },
            ViewError {
                roll_deg: 17.0,
                ..OK
            },
        ] {
            assert!(problem(Some(&f), 1.0, 1.0, true, e).is_some(), "{e:?}");
        }
    }
}
