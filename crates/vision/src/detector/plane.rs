//! Phase 4: the nearest plant plane, from a sampled depth histogram of the bed region's plant
//! pixels.

use super::params::Params;
use super::types::EmptyReason;
use crate::image::Mask;

/// The nearest plant plane: its depth, and whether the frame's depth is quantised to whole
/// metres (every depth in the plane's bin is an integer).
pub(super) struct Plane {
    pub(super) depth_m: f32,
    pub(super) whole_metres: bool,
}

/// Rows between the samples of the plane histogram.
const PLANE_ROW_STEP: usize = 4;

/// The nearest plant plane: the nearest histogram bin holding at least `plane_min_fraction` of
/// the region's plant pixels with a return (sampled on every fourth row and second column); within
/// that bin, the median depth. Why there is none: no plant pixel with a return, or none near
/// enough.
pub(super) fn nearest_plane(
    region: &Mask,
    plant: &Mask,
    z: &[f32],
    p: &Params,
) -> Result<Plane, EmptyReason> {
    const BINS: usize = 64;
    let inv_bin = 1.0 / p.plane_bin_m;
    let bin_of = |d: f32| -> usize { ((d * inv_bin) as usize).min(BINS) };
    // Four interleaved histograms, so that runs of equal bins do not serialise on one counter,
    // and a dummy bin for the pixels that do not count, so that the loop has no branch.
    const DUMMY: usize = BINS + 1;
    let mut sub = [[0u32; BINS + 2]; 4];
    // Every fourth row and second column: the plane is a statistic of thousands of pixels,
    // and skipping rows skips their cache lines of the (cold) depth image.
    let (w, h) = (region.width(), region.height());
    let (rd, pd) = (region.data(), plant.data());
    for y in (0..h).step_by(PLANE_ROW_STEP) {
        for x in (0..w).step_by(2) {
            let i = y * w + x;
            let d = z[i];
            // NaN and non-positive depths fail `d > 0`; `as usize` saturates.
            let valid = (rd[i] & pd[i] != 0) & (d > 0.0);
            let bin = if valid { bin_of(d) } else { DUMMY };
            sub[(x >> 1) & 3][bin] += 1;
        }
    }
    let mut hist = [0u32; BINS + 1];
    for (i, hb) in hist.iter_mut().enumerate() {
        *hb = sub.iter().map(|s| s[i]).sum();
    }
    let total: u32 = hist.iter().sum();
    if total == 0 {
        return Err(EmptyReason::NoPlantInView);
    }
    let need = ((f64::from(p.plane_min_fraction) * f64::from(total)).ceil() as u32).max(1);
    let b = hist
        .iter()
        .position(|&c| c >= need)
        .ok_or(EmptyReason::NoPlaneInDepth)?;
    if b as f32 * p.plane_bin_m >= p.plane_max_depth_m {
        return Err(EmptyReason::NoPlaneInDepth);
    }
    let mut inside = Vec::with_capacity(hist[b] as usize);
    for y in (0..h).step_by(PLANE_ROW_STEP) {
        for x in (0..w).step_by(2) {
            let i = y * w + x;
            let d = z[i];
            if (rd[i] & pd[i] != 0) & (d > 0.0) && bin_of(d) == b {
                inside.push(d);
            }
        }
    }
    // Depths are far below 2^31 m, so the round trip through i32 is exact for integers.
    let whole_metres = inside.iter().all(|&d| (d as i32) as f32 == d);
    median(&mut inside)
        .map(|depth_m| Plane {
            depth_m,
            whole_metres,
        })
        .ok_or(EmptyReason::NoPlaneInDepth)
}

pub(super) fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m)
}
