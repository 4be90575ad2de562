//! Phases 6–8 per component: the size, shape and support rules, the split of touching fruit by
//! the distance transform's cores, and each fruit's centroid, box, depth and 3-D point.

use super::params::Params;
use super::plane::median;
use super::types::{Detection, Fruit};
use crate::bits::BitMask;
use crate::components::Components;
use crate::distance;
use crate::image::{Image, Mask, Rect};
use crate::morphology::dilate_mask;

/// What may surround a fruit (pixels of `classes` with any of `bits`), and where the current
/// crop starts in the frame.
#[derive(Clone, Copy)]
pub(super) struct Support<'a> {
    pub(super) classes: &'a Image<u8>,
    pub(super) bits: u8,
    pub(super) x0: usize,
    pub(super) y0: usize,
}

/// The depth image (if any) and where the fruit stages' crop lies in it; without depth, the
/// plant plane's distance when it was measured from the cards.
pub(super) struct FrameRef<'a> {
    pub(super) z: Option<&'a [f32]>,
    pub(super) plane_m: Option<f32>,
    pub(super) width: usize,
    pub(super) roi: Rect,
}

impl FrameRef<'_> {
    /// Depth at crop coordinates (x, y), if it is a return.
    #[inline]
    fn depth(&self, x: usize, y: usize) -> Option<f32> {
        let d = self.z?[(y + self.roi.y0) * self.width + x + self.roi.x0];
        (d.is_finite() && d > 0.0).then_some(d)
    }

    /// The depths at crop row `y`, columns `x0..x1`, that are returns, onto `out`.
    #[inline]
    fn depths_of_run(&self, y: usize, x0: usize, x1: usize, out: &mut Vec<f32>) {
        let Some(z) = self.z else {
            return;
        };
        let at = (y + self.roi.y0) * self.width + self.roi.x0;
        let run = &z[at + x0..at + x1];
        out.reserve(run.len());
        out.extend(run.iter().copied().filter(|d| d.is_finite() && *d > 0.0));
    }
}

/// Components of one cleaned fruit mask (crop coordinates) → filtered, split detections.
pub(super) fn detect_in_mask(
    m: &BitMask,
    support: &Support<'_>,
    frame: &FrameRef<'_>,
    fruit: Fruit,
    p: &Params,
) -> Vec<Detection> {
    let comps = Components::label_bits(m);
    let mut out = Vec::new();
    let mut depths = Vec::new();
    for (l, s) in comps.stats.iter().enumerate() {
        depths.clear();
        for r in comps.runs_of(l) {
            frame.depths_of_run(r.y as usize, r.x0 as usize, r.x1 as usize, &mut depths);
        }
        let depth = median(&mut depths);
        let scale = match depth.or(frame.plane_m) {
            Some(d) if p.reference_depth_m > 0.0 => (p.reference_depth_m / f64::from(d)).powi(2),
            _ => 1.0,
        };
        if (s.area as f64) < p.fruit_min_area_px * scale
            || (s.bbox.area() as f64) < p.fruit_min_bbox_px * scale
        {
            continue;
        }
        let (bw, bh) = (s.bbox.width() as f64, s.bbox.height() as f64);
        if bw.max(bh) > p.fruit_max_aspect * bw.min(bh) {
            continue;
        }
        if p.fruit_min_support > 0.0
            && ring_support(&comps, l, support, p.support_gap_px, p.support_ring_px)
                < p.fruit_min_support
        {
            continue;
        }
        let (mask, rect) = comps.component_mask(l, 1);
        for part in split(&mask, p) {
            out.push(describe(fruit, &part, rect, frame, p));
        }
    }
    out
}

/// Share of the ring of width `ring` around component `l`, `gap` pixels off its edge (inside
/// the image), that `support` covers; 1 when the ring is empty.
fn ring_support(
    comps: &Components,
    l: usize,
    support: &Support<'_>,
    gap: usize,
    ring: usize,
) -> f64 {
    if ring == 0 {
        return 1.0;
    }
    let (mut mask, rect) = comps.component_mask(l, gap + ring);
    let grown = dilate_mask(&mask, 2 * (gap + ring) + 1, 2 * (gap + ring) + 1);
    if gap > 0 {
        mask = dilate_mask(&mask, 2 * gap + 1, 2 * gap + 1);
    }
    let (mut total, mut covered) = (0usize, 0usize);
    for y in 0..rect.height() {
        let (sx, sy) = (support.x0 + rect.x0, support.y0 + rect.y0);
        let srow = &support.classes.row(y + sy)[sx..sx + rect.width()];
        for ((&g, &c), &s) in grown.row(y).iter().zip(mask.row(y)).zip(srow) {
            if g != 0 && c == 0 {
                total += 1;
                covered += usize::from(s & support.bits != 0);
            }
        }
    }
    if total == 0 {
        1.0
    } else {
        covered as f64 / total as f64
    }
}

/// Pixel lists (coordinates of `mask`) of the fruits in one component's mask.
fn split(mask: &Mask, p: &Params) -> Vec<Vec<(u32, u32)>> {
    let dist = distance::squared_distance(mask);
    let max = dist.data().iter().copied().max().unwrap_or(0);
    let cut = p.split_fraction * p.split_fraction * f64::from(max);
    let pixels: Vec<(u32, u32)> = (0..mask.height())
        .flat_map(|y| (0..mask.width()).map(move |x| (x as u32, y as u32)))
        .filter(|&(x, y)| mask.get(x as usize, y as usize) != 0)
        .collect();
    let Ok(cores_mask) = Image::from_vec(
        mask.width(),
        mask.height(),
        dist.data()
            .iter()
            .map(|&d| u8::from(d > 0 && f64::from(d) >= cut))
            .collect(),
    ) else {
        return vec![pixels];
    };
    let cores = Components::label(&cores_mask);
    let centres: Vec<(f64, f64)> = cores
        .stats
        .iter()
        .filter(|s| s.area >= p.core_min_area_px)
        .map(|s| s.centroid())
        .collect();
    if centres.len() <= 1 {
        return vec![pixels];
    }
    let mut parts = vec![Vec::new(); centres.len()];
    for (x, y) in pixels {
        let nearest = centres
            .iter()
            .enumerate()
            .map(|(i, &(cx, cy))| (i, (f64::from(x) - cx).powi(2) + (f64::from(y) - cy).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i);
        parts[nearest].push((x, y));
    }
    parts.retain(|p| !p.is_empty());
    parts
}

/// A detection from its pixels (coordinates of the component mask at `rect` of the crop).
fn describe(
    fruit: Fruit,
    part: &[(u32, u32)],
    rect: Rect,
    frame: &FrameRef<'_>,
    p: &Params,
) -> Detection {
    let n = part.len().max(1) as f64;
    let (ox, oy) = (rect.x0 + frame.roi.x0, rect.y0 + frame.roi.y0);
    let (mut sx, mut sy) = (0.0, 0.0);
    let mut bbox = Rect {
        x0: usize::MAX,
        y0: usize::MAX,
        x1: 0,
        y1: 0,
    };
    let mut depths = Vec::with_capacity(part.len());
    for &(x, y) in part {
        let (cx, cy) = (x as usize + rect.x0, y as usize + rect.y0);
        if let Some(d) = frame.depth(cx, cy) {
            depths.push(d);
        }
        let (x, y) = (x as usize + ox, y as usize + oy);
        sx += x as f64;
        sy += y as f64;
        bbox.x0 = bbox.x0.min(x);
        bbox.y0 = bbox.y0.min(y);
        bbox.x1 = bbox.x1.max(x + 1);
        bbox.y1 = bbox.y1.max(y + 1);
    }
    let center = [sx / n, sy / n];
    let depth = median(&mut depths);
    // Without depth, at the plane measured from the cards (the fruit hang on them).
    let position = depth.or(frame.plane_m).map(|d| {
        let d = f64::from(d);
        [
            (center[0] - p.camera.cx) / p.camera.fx * d,
            (center[1] - p.camera.cy) / p.camera.fy * d,
            d,
        ]
    });
    Detection {
        fruit,
        center_px: center,
        area_px: part.len(),
        bbox,
        depth_m: depth,
        position_m: position,
    }
}
