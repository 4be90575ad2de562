//! Whether a delivered frame can be counted: the checks a camera driver's client makes before it
//! trusts a frame. They read only what arrived (the image, its depth, its stamp) and the
//! estimator's trust, never the fault injector.

use fruitcount_sim::Frame;
use serde::Serialize;

/// The oldest a frame may be when it arrives, s: a frame exposed longer ago than this was not
/// taken where it was asked for.
pub const MAX_FRAME_AGE_S: f64 = 0.1;

/// The farthest a frame's stamp may be after its arrival, s: a frame cannot arrive before it
/// is exposed, so a later stamp means the camera's clock is off the odometry's, and its pose
/// would be looked up at the wrong time.
pub const MAX_CLOCK_SKEW_S: f64 = 0.1;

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
    /// The UAV did not trust its own pose at the frame's stamp (odometry frozen or
    /// rejected): its fruit cannot be located.
    UntrustedPose,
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
            FrameProblem::UntrustedPose => "untrusted_pose",
        }
    }
}

/// The first problem of a delivered frame, or None when it can be counted.
pub fn problem(
    delivered: Option<&Frame>,
    stamp_s: f64,
    requested_s: f64,
    trusted: bool,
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

    #[test]
    fn a_good_frame_has_no_problem_and_each_fault_its_own() {
        let f = noisy(64, 48);
        assert_eq!(problem(Some(&f), 1.0, 1.0, true), None);
        assert_eq!(problem(None, 1.0, 1.0, true), Some(FrameProblem::Missing));
        let mut d = f.clone();
        d.depth.clear();
        assert_eq!(
            problem(Some(&d), 1.0, 1.0, true),
            Some(FrameProblem::NoDepth)
        );
        let mut b = f.clone();
        b.rgb.fill(1);
        assert_eq!(problem(Some(&b), 1.0, 1.0, true), Some(FrameProblem::Black));
        let mut h = f.clone();
        h.rgb[40 * 64 * 3..].fill(0);
        assert_eq!(
            problem(Some(&h), 1.0, 1.0, true),
            Some(FrameProblem::Corrupt { flat_rows: 8 })
        );
        assert_eq!(
            problem(Some(&f), 0.5, 1.0, true),
            Some(FrameProblem::Stale { age_s: 0.5 })
        );
        // A camera clock a little ahead of the odometry's is tolerated; far ahead, not.
        assert_eq!(problem(Some(&f), 1.03, 1.0, true), None);
        assert_eq!(
            problem(Some(&f), 1.5, 1.0, true),
            Some(FrameProblem::ClockSkew { ahead_s: 0.5 })
        );
        assert_eq!(
            problem(Some(&f), 1.0, 1.0, false),
            Some(FrameProblem::UntrustedPose)
        );
    }
}
