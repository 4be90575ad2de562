//! Phase 4: the nearest plant plane, from a sampled depth histogram of the bed region's plant
//! pixels.

use super::classify::{GREEN, WHITE};
use super::params::Params;
use super::types::EmptyReason;
use crate::bits::BitMask;
use crate::image::Image;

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
    region: &BitMask,
    plant: &BitMask,
    z: &[f32],
    p: &Params,
) -> Result<Plane, EmptyReason> {
    const BINS: usize = 64;
    let inv_bin = 1.0 / p.plane_bin_m;
    let bin_of = |d: f32| -> usize { ((d * inv_bin) as usize).min(BINS) };
    let mut hist = [0u32; BINS + 1];
    each_sample(region, plant, z, |d| hist[bin_of(d)] += 1);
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
    each_sample(region, plant, z, |d| {
        if bin_of(d) == b {
            inside.push(d);
        }
    });
    // Depths are far below 2^31 m, so the round trip through i32 is exact for integers.
    let whole_metres = inside.iter().all(|&d| (d as i32) as f32 == d);
    median(&mut inside)
        .map(|depth_m| Plane {
            depth_m,
            whole_metres,
        })
        .ok_or(EmptyReason::NoPlaneInDepth)
}

/// The plane's samples: the plant pixels of the region on every fourth row and even column
/// (the plane is a statistic of thousands of pixels), by their depths where there is a return.
/// Only those depths are read.
fn each_sample(region: &BitMask, plant: &BitMask, z: &[f32], mut f: impl FnMut(f32)) {
    let w = region.width();
    for y in (0..region.height()).step_by(PLANE_ROW_STEP) {
        let zr = &z[y * w..(y + 1) * w];
        for (j, (&r, &q)) in region.row(y).iter().zip(plant.row(y)).enumerate() {
            let mut m = r & q & EVEN_COLUMNS;
            while m != 0 {
                let d = zr[64 * j + m.trailing_zeros() as usize];
                m &= m - 1;
                // NaN and non-positive depths fail.
                if d > 0.0 {
                    f(d);
                }
            }
        }
    }
}

/// The even columns of a word (words start at a multiple of 64).
const EVEN_COLUMNS: u64 = 0x5555_5555_5555_5555;

pub(super) fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m)
}

/// Rows below a card's bottom edge at which the tray must show, pixels of the ICUAS camera.
const BELOW_PX: f64 = 4.0;

/// Without depth: the plant plane's distance from the cards' apparent width, or None when no
/// card's bottom edge is seen.
///
/// A card's bottom edge is a run of plant colour (white or green) in one row whose two ends are
/// card white and not the image border, under which the tray shows (`BELOW_PX` and a tenth of
/// the run lower, so that the slanted edge of a rolled view passes: less than a fifth of the
/// run is plant colour there) and over which the card stands: the square above it (0.8 of its
/// width high) is at least 70 % card or leaves, and at least 5 % leaves. Such runs give the
/// cards' width; a stretch of the shelf wall behind, white too, has posts, pipes and shelves
/// above it, not a card, and the shelves farther back are narrower than a card within
/// `plane_max_depth_m`. The width is the median of the runs in the most common 2-pixel bin
/// (and its neighbours), which at least three rows must share; the distance is
/// `fx · card_width_m / width`, and must be within `plane_max_depth_m`.
pub(super) fn card_distance(classes: &Image<u8>, p: &Params) -> Option<f32> {
    if p.card_width_m <= 0.0 {
        return None;
    }
    let (w, h) = (classes.width(), classes.height());
    let fx = p.camera.fx;
    let scale = if p.reference_focal_px > 0.0 {
        fx / p.reference_focal_px
    } else {
        1.0
    };
    let below = ((BELOW_PX * scale).round() as usize).max(1);
    let shortest = (fx * p.card_width_m / f64::from(p.plane_max_depth_m)).max(4.0) as usize;
    let plant = |c: u8| c & (WHITE | GREEN) != 0;
    let mut widths: Vec<usize> = Vec::new();
    for y in 0..h.saturating_sub(below) {
        let row = classes.row(y);
        let mut x = 0;
        while x < w {
            if !plant(row[x]) {
                x += 1;
                continue;
            }
            let a = x;
            while x < w && plant(row[x]) {
                x += 1;
            }
            let n = x - a;
            if a == 0 || x == w || n < shortest || row[a] & WHITE == 0 || row[x - 1] & WHITE == 0 {
                continue;
            }
            // The tray under most of it, a tenth of its length lower still for a UAV that rolls
            // (a card's bottom edge then slants).
            let under = classes.row((y + below + n / 10).min(h - 1));
            if under[a..x].iter().filter(|&&c| plant(c)).count() * 5 >= n {
                continue;
            }
            // The card above it: the square above (0.8 of its width high, every second row
            // and column) mostly card or leaves, with leaves on it.
            let (mut leaves, mut card, mut seen) = (0usize, 0usize, 0usize);
            for yy in (y.saturating_sub(n * 4 / 5)..y).step_by(2) {
                for &c in classes.row(yy)[a..x].iter().step_by(2) {
                    seen += 1;
                    leaves += usize::from(c & GREEN != 0);
                    card += usize::from(plant(c));
                }
            }
            if seen > 0 && leaves * 20 >= seen && card * 10 >= seen * 7 {
                widths.push(n);
            }
        }
    }
    let max = *widths.iter().max()?;
    let mut hist = vec![0usize; max / 2 + 1];
    for &n in &widths {
        hist[n / 2] += 1;
    }
    // The most common bin (the narrowest among equals).
    let (m, &count) = hist
        .iter()
        .enumerate()
        .max_by_key(|&(i, &c)| (c, std::cmp::Reverse(i)))?;
    if count < 3 {
        return None;
    }
    let mut near: Vec<f32> = widths
        .iter()
        .filter(|&&n| (n / 2).abs_diff(m) <= 1)
        .map(|&n| n as f32)
        .collect();
    let px = median(&mut near)?;
    let d = (fx * p.card_width_m) as f32 / px;
    (d > 0.0 && d <= p.plane_max_depth_m).then_some(d)
}
