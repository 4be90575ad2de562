//! Learning a detector's colours, sizes and scene from a user's labelled photos: the engine of
//! `fruitcount calibrate`.
//!
//! # How it works
//!
//! 1. Samples. Each photo is looked at as the detector would look at it: through the colour
//!    constancy when a trial has it on. A label's pixels are those inside the ellipse inscribed
//!    in its box, shrunk to [`INNER`] of its half-axes (a box's corners are leaf or card); the
//!    background is every pixel more than [`MARGIN`] pixels outside every box. The pixels in
//!    between (the rim of each label), and those of unsure (`iscrowd`) and ignored boxes, tell
//!    nothing and are left out.
//! 2. Colours (`learn_range`). Per species, a histogram over OpenCV HSV (every hue; saturation
//!    and value in bins of [`SV_BIN`]) weighs the species' pixels +[`OWN_WEIGHT`], the pixels
//!    near its labels and in the other species' −[`NEAR_WEIGHT`], and the rest of the photo
//!    −[`FAR_WEIGHTS`] (a strict and a loose weighing, both tried). The species' range is
//!    the HSV box (its hue may wrap through 0) of the largest weight: coordinate ascent over the
//!    six bounds, each set in turn to its best value on 3-D prefix sums, from the heaviest cells.
//!    A box of positive weight holds more of the fruit than of anything else, so what the
//!    detector's median and erosion leave of stray background pixels is little.
//! 3. Rules ([`calibrate`]). Trials vary the colours (the given ranges, and the learned ones
//!    of each weighing and constancy) and what the colours cannot tell: the scene (the
//!    greenhouse's beds, or an open scene without cards and beds), the colour constancy on or off,
//!    the least fruit size (in bed scenes a factor on the defaults, given at the reference
//!    distance; in open scenes a share of the smallest labelled box, relative to the image
//!    width) and the least support. Each trial counts every photo; the one with the least total
//!    count error (below the sure labels or above the sure and unsure ones) is kept, the first in
//!    the order of preference among equals: bed before open, the given colours before the
//!    learned (a calibration that counts no better changes nothing), the strict weighing before
//!    the loose, the constancy off before on (the ranges are the user's camera's own; the
//!    constancy stays on where the photos' whites differ enough to need it, and then maps every
//!    photo to the reference white), the default sizes first.

use crate::detector::{Detector, Frame, Fruit, Params, Scene, constancy};
use crate::error::{Result, VisionError};
use crate::hsv::{self, HsvRange};
use crate::image::{Rect, RgbView};
use rayon::prelude::*;

/// The share of a label box's half-axes whose ellipse gives the species' pixels.
pub const INNER: f64 = 0.8;
/// Background pixels are at least this far outside every label box, pixels.
pub const MARGIN: usize = 2;
/// Saturation and value are histogrammed in bins of this many levels.
pub const SV_BIN: usize = 4;
/// The weight of a pixel of the species' labels.
pub const OWN_WEIGHT: i64 = 20;
/// The weight of a pixel that is not the species' near a label (within one box size of it) or
/// in another species' label: what the detector must tell the fruit from, the leaves and card
/// around it.
pub const NEAR_WEIGHT: i64 = 40;
/// The weights tried for a background pixel farther from every label: small, because the rest
/// of a photo holds fruit nobody labelled (the shelves behind, fruit too small to count), which
/// are of the species' colours; yet large enough that what fills the photo (leaves, wood,
/// earth) stays out. The stricter is preferred where both count the photos alike.
pub const FAR_WEIGHTS: [i64; 2] = [4, 1];

/// One labelled box: a fruit of `fruit` inside `rect` (half-open, image pixels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LabelBox {
    /// The species.
    pub fruit: Fruit,
    /// The box.
    pub rect: Rect,
    /// A fruit that may be counted or not (COCO's `iscrowd`: cut by the border, mostly
    /// hidden): its pixels are no sample, and a count may include it or not.
    pub unsure: bool,
}

/// A photo and its labels.
#[derive(Clone, Debug)]
pub struct LabelledImage<'a> {
    /// The colour image.
    pub rgb: RgbView<'a>,
    /// Every fruit the detector should count in it, and those it may.
    pub boxes: Vec<LabelBox>,
    /// Boxes of categories that are no species (mapped to `ignore`): their pixels are no
    /// sample.
    pub ignore: Vec<Rect>,
}

impl LabelledImage<'_> {
    /// Labelled fruit per species that must be counted.
    pub fn labelled(&self) -> [usize; 3] {
        let mut n = [0; 3];
        for b in self.boxes.iter().filter(|b| !b.unsure) {
            n[b.fruit.index()] += 1;
        }
        n
    }

    /// Labelled fruit per species that may be counted (the sure and the unsure).
    pub fn at_most(&self) -> [usize; 3] {
        let mut n = [0; 3];
        for b in &self.boxes {
            n[b.fruit.index()] += 1;
        }
        n
    }

    /// How far `counts` are from what the labels allow, summed over the species.
    pub fn error(&self, counts: &[usize; 3]) -> usize {
        let (lo, hi) = (self.labelled(), self.at_most());
        (0..3)
            .map(|k| lo[k].saturating_sub(counts[k]) + counts[k].saturating_sub(hi[k]))
            .sum()
    }
}

/// The counts of one photo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageCounts {
    /// Labelled fruit per species that must be counted.
    pub labelled: [usize; 3],
    /// … and that may be (with the unsure ones).
    pub at_most: [usize; 3],
    /// Counted with the parameters calibrate started from.
    pub before: [usize; 3],
    /// Counted with the calibrated parameters.
    pub counted: [usize; 3],
}

impl ImageCounts {
    /// Absolute count error (outside the labels' bounds) summed over the species, with the
    /// calibrated parameters.
    pub fn error(&self) -> usize {
        self.error_of(&self.counted)
    }

    /// The same, with the parameters calibrate started from.
    pub fn error_before(&self) -> usize {
        self.error_of(&self.before)
    }

    fn error_of(&self, c: &[usize; 3]) -> usize {
        (0..3)
            .map(|k| self.labelled[k].saturating_sub(c[k]) + c[k].saturating_sub(self.at_most[k]))
            .sum()
    }
}

/// What calibration learned, and how well it counts the photos it learned from.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The calibrated parameters.
    pub params: Params,
    /// The species whose colours were learned (those with at least one label).
    pub learned: Vec<Fruit>,
    /// Per photo, in input order.
    pub images: Vec<ImageCounts>,
    /// How many trials were counted.
    pub trials: usize,
}

impl Calibration {
    /// Mean absolute count error per photo, calibrated.
    pub fn mean_error(&self) -> f64 {
        mean(self.images.iter().map(ImageCounts::error))
    }

    /// The same, with the parameters calibrate started from.
    pub fn mean_error_before(&self) -> f64 {
        mean(self.images.iter().map(ImageCounts::error_before))
    }
}

fn mean(v: impl ExactSizeIterator<Item = usize>) -> f64 {
    let n = v.len().max(1);
    v.sum::<usize>() as f64 / n as f64
}

/// Calibrates `base` on `images`: learns the colours of every labelled species, then chooses
/// the scene, constancy, least size and support that count the photos best (see the module
/// header).
///
/// # Errors
/// [`VisionError::Calibration`] with no photo, or a box that is empty or not inside its photo;
/// [`VisionError::BadParam`] for an invalid `base`.
pub fn calibrate(images: &[LabelledImage<'_>], base: &Params) -> Result<Calibration> {
    base.validate()?;
    if images.is_empty() {
        return Err(VisionError::Calibration("no labelled photo".into()));
    }
    for (i, im) in images.iter().enumerate() {
        let (w, h) = (im.rgb.width(), im.rgb.height());
        let named = im.boxes.iter().map(|b| (b.fruit.name(), b.rect));
        for (what, r) in named.chain(im.ignore.iter().map(|r| ("ignored", *r))) {
            if r.x0 >= r.x1 || r.y0 >= r.y1 || r.x1 > w || r.y1 > h {
                return Err(VisionError::Calibration(format!(
                    "photo {i}: the {what} box [{}, {}) x [{}, {}) is not inside the {w}x{h} image",
                    r.x0, r.x1, r.y0, r.y1
                )));
            }
        }
    }
    let learned: Vec<Fruit> = Fruit::ALL
        .into_iter()
        .filter(|f| {
            images
                .iter()
                .any(|im| im.boxes.iter().any(|b| b.fruit == *f))
        })
        .collect();
    let before_detector = Detector::new(base.clone())?;
    let before: Vec<[usize; 3]> = count_all(&before_detector, images)?;

    // The open scene's sizes: relative to the first photo's width.
    let ref_w = images[0].rgb.width() as f64;
    let smallest_box = images
        .iter()
        .flat_map(|im| {
            let s = ref_w / im.rgb.width() as f64;
            im.boxes
                .iter()
                .filter(|b| !b.unsure)
                .map(move |b| b.rect.area() as f64 * s * s)
        })
        .fold(f64::INFINITY, f64::min);
    let most_elongated = images
        .iter()
        .flat_map(|im| im.boxes.iter().filter(|b| !b.unsure))
        .map(|b| {
            let (w, h) = (b.rect.width() as f64, b.rect.height() as f64);
            w.max(h) / w.min(h)
        })
        .fold(1.0, f64::max);

    // The colour sets tried, in the order of preference: the ranges as given (a calibration
    // that cannot count the photos better changes nothing), then the learned ones, the strict
    // weighing of the far background first, the constancy off before on (the ranges are
    // learned on the user's own camera; the constancy is kept only where the photos' whites
    // differ enough to need it).
    let mut sets: Vec<(usize, Params)> = vec![(0, base.clone())];
    for constancy_on in [false, true] {
        let coloured = Params {
            colour_constancy: constancy_on,
            // Every photo is mapped to the reference white, those near it too: the learned
            // ranges are then in one space, whatever each photo's white (a tolerance would put
            // the photos on either side of it in two).
            constancy_tolerance: if constancy_on {
                0.0
            } else {
                base.constancy_tolerance
            },
            fruit_max_aspect: base.fruit_max_aspect.max(1.25 * most_elongated),
            ..base.clone()
        };
        let seen: Vec<Seen> = images
            .par_iter()
            .map(|im| Seen::new(im, &coloured))
            .collect();
        for (k, far) in FAR_WEIGHTS.into_iter().enumerate() {
            let mut set = coloured.clone();
            for &f in &learned {
                *set.range_of_mut(f) = learn_range(&seen, f, far);
            }
            sets.push((1 + 2 * k + usize::from(constancy_on), set));
        }
    }
    sets.sort_by_key(|(rank, _)| *rank);

    // Every trial: (preference, its detector); counted in parallel.
    let smallest = smallest_box.is_finite().then_some(smallest_box);
    let mut runs: Vec<(usize, Detector)> = Vec::new();
    for (rank, coloured) in &sets {
        let colours = Detector::new(coloured.clone())?;
        for (t, trial) in rule_trials(coloured, smallest, ref_w)
            .into_iter()
            .enumerate()
        {
            // The simplest rules that count the photos: the bed scene before the open one.
            let scene = usize::from(trial.scene == Scene::Open);
            runs.push((
                (scene * 100 + rank) * 1000 + t,
                colours.with_same_colours(trial)?,
            ));
        }
    }
    let trials = runs.len();
    let counted: Vec<(usize, usize, Vec<[usize; 3]>)> = runs
        .par_iter()
        .map(|(preference, detector)| {
            let counted = count_all(detector, images)?;
            let error = images.iter().zip(&counted).map(|(im, c)| im.error(c)).sum();
            Ok((error, *preference, counted))
        })
        .collect::<Result<_>>()?;
    // The least error wins, then the least preference.
    let best = counted
        .into_iter()
        .zip(&runs)
        .min_by_key(|((error, preference, _), _)| (*error, *preference))
        .map(|((e, p, counted), (_, d))| (e, p, d.params().clone(), counted));
    let Some((_, _, params, counted)) = best else {
        return Err(VisionError::Calibration("no trial was counted".into()));
    };
    let images = images
        .iter()
        .zip(before)
        .zip(counted)
        .map(|((im, before), counted)| ImageCounts {
            labelled: im.labelled(),
            at_most: im.at_most(),
            before,
            counted,
        })
        .collect();
    Ok(Calibration {
        params,
        learned,
        images,
        trials,
    })
}

fn count_all(detector: &Detector, images: &[LabelledImage<'_>]) -> Result<Vec<[usize; 3]>> {
    images
        .iter()
        .map(|im| Ok(detector.count(&Frame::new(im.rgb, None)?)?.counts))
        .collect()
}

/// The rule trials of one set of colours, in the order of preference.
fn rule_trials(coloured: &Params, smallest_box: Option<f64>, ref_w: f64) -> Vec<Params> {
    let supports = [coloured.fruit_min_support, 0.0];
    let mut out = Vec::new();
    for support in supports {
        for factor in [1.0, 0.6, 1.6] {
            out.push(Params {
                scene: Scene::Bed,
                fruit_min_support: support,
                fruit_min_area_px: coloured.fruit_min_area_px * factor,
                fruit_min_bbox_px: coloured.fruit_min_bbox_px * factor,
                ..coloured.clone()
            });
        }
    }
    if let Some(a) = smallest_box {
        for support in supports {
            for share in [0.25, 0.1, 0.45] {
                out.push(Params {
                    scene: Scene::Open,
                    reference_width_px: ref_w,
                    reference_depth_m: 0.0,
                    fruit_min_support: support,
                    fruit_min_area_px: share * a,
                    fruit_min_bbox_px: (1.5 * share).min(1.0) * a,
                    core_min_area_px: coloured.core_min_area_px.max((0.02 * a).round() as usize),
                    ..coloured.clone()
                });
            }
        }
    }
    out
}

/// A photo as one trial's detector sees it: OpenCV HSV per pixel, and per pixel what it is a
/// sample of ([`NEAR`] or [`FAR`] background, [`RIM`], or a species' index).
struct Seen {
    hsv: Vec<hsv::Hsv>,
    label: Vec<u8>,
}

/// A background pixel near a label.
const NEAR: u8 = 3;
/// A pixel of a label's rim or margin: no sample.
const RIM: u8 = 4;
/// A background pixel far from every label.
const FAR: u8 = 5;

impl Seen {
    fn new(im: &LabelledImage<'_>, p: &Params) -> Self {
        let (w, h) = (im.rgb.width(), im.rgb.height());
        let mut corrected = Vec::new();
        let view = match constancy::gains_for(&im.rgb, p) {
            Some(g) => {
                constancy::apply(&im.rgb, &g, &mut corrected);
                // `apply` keeps the view's size and channel order: the view is valid.
                RgbView::new(w, h, &corrected)
                    .map(|v| v.with_order(im.rgb.order()))
                    .unwrap_or(im.rgb)
            }
            None => im.rgb,
        };
        let mut hsv = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                hsv.push(hsv::rgb_to_hsv(view.rgb_pixel(x, y)));
            }
        }
        let mut label = vec![FAR; w * h];
        for b in im.boxes.iter().filter(|b| !b.unsure) {
            let r = b.rect.expand(b.rect.width().max(b.rect.height()), w, h);
            for y in r.y0..r.y1 {
                label[y * w + r.x0..y * w + r.x1].fill(NEAR);
            }
        }
        let all = im
            .boxes
            .iter()
            .map(|b| b.rect)
            .chain(im.ignore.iter().copied());
        for r in all {
            let r = r.expand(MARGIN, w, h);
            for y in r.y0..r.y1 {
                label[y * w + r.x0..y * w + r.x1].fill(RIM);
            }
        }
        for b in im.boxes.iter().filter(|b| !b.unsure) {
            let r = b.rect;
            let (cx, cy) = ((r.x0 + r.x1) as f64 / 2.0, (r.y0 + r.y1) as f64 / 2.0);
            let (ax, ay) = (
                INNER * r.width() as f64 / 2.0,
                INNER * r.height() as f64 / 2.0,
            );
            for y in r.y0..r.y1 {
                for x in r.x0..r.x1 {
                    let (dx, dy) = ((x as f64 + 0.5 - cx) / ax, (y as f64 + 0.5 - cy) / ay);
                    if dx * dx + dy * dy <= 1.0 {
                        label[y * w + x] = b.fruit.index() as u8;
                    }
                }
            }
        }
        Self { hsv, label }
    }
}

/// The colour range of `fruit` learned from `seen` (step 2 of the module header).
fn learn_range(seen: &[Seen], fruit: Fruit, far_weight: i64) -> HsvRange {
    let dims = Dims {
        h: 180,
        s: 256 / SV_BIN,
        v: 256 / SV_BIN,
    };
    let mut cells = vec![0i64; dims.h * dims.s * dims.v];
    // What the fruit must be told from: the pixels near the labels and the other species'.
    let mut near = vec![0i64; cells.len()];
    let mut mine = vec![0i64; cells.len()];
    let own = fruit.index() as u8;
    for im in seen {
        for (c, &l) in im.hsv.iter().zip(&im.label) {
            let i = dims.index(
                usize::from(c.h),
                usize::from(c.s) / SV_BIN,
                usize::from(c.v) / SV_BIN,
            );
            cells[i] += match l {
                RIM => 0,
                l if l == own => {
                    mine[i] += 1;
                    OWN_WEIGHT
                }
                FAR => -far_weight,
                _ => {
                    near[i] += 1;
                    -NEAR_WEIGHT
                }
            };
        }
    }
    let (b, _) = best_box(&cells, dims);
    let b = tighten(b, &Prefix::new(&mine, dims));
    let b = widen(b, &Prefix::new(&near, dims));
    let bin = |k: usize, hi: bool| -> u8 {
        let v = k * SV_BIN + if hi { SV_BIN - 1 } else { 0 };
        v.min(255) as u8
    };
    HsvRange {
        h_min: b[0] as u8,
        h_max: b[1] as u8,
        s_min: bin(b[2], false),
        s_max: bin(b[3], true),
        v_min: bin(b[4], false),
        v_max: bin(b[5], true),
    }
}

/// `b` shrunk to the hull of the species' pixels it holds (`mine` holds their counts): the
/// ascent spreads a box over colours nothing shows, where its sum does not change. The hue
/// hull is the circle less its longest run of hues without a pixel of the species (inside the
/// box's saturation and value), so a box that went all the way round comes back to the fruit's
/// hues; saturation and value move inward while they hold as many pixels.
fn tighten(mut b: Bounds, mine: &Prefix) -> Bounds {
    let d = mine.dims;
    let n = mine.sum(&b);
    if n == 0 {
        return b;
    }
    let in_box = |h: usize| {
        if b[0] <= b[1] {
            (b[0]..=b[1]).contains(&h)
        } else {
            h >= b[0] || h <= b[1]
        }
    };
    let shows: Vec<bool> = (0..d.h)
        .map(|h| in_box(h) && mine.sum(&[h, h, b[2], b[3], b[4], b[5]]) > 0)
        .collect();
    // The longest circular run of hues without a pixel; the hull starts after it.
    let (mut best_len, mut best_end, mut run) = (0, 0, 0);
    for i in 0..2 * d.h {
        if shows[i % d.h] {
            run = 0;
        } else {
            run += 1;
            if run > best_len && run <= d.h {
                (best_len, best_end) = (run, i % d.h);
            }
        }
    }
    if best_len > 0 {
        b[0] = (best_end + 1) % d.h;
        b[1] = (best_end + d.h - best_len) % d.h;
    }
    for k in 2..6 {
        loop {
            let mut t = b;
            match k {
                2 | 4 if b[k] < b[k + 1] => t[k] += 1,
                3 | 5 if b[k] > b[k - 1] => t[k] -= 1,
                _ => break,
            }
            if mine.sum(&t) < n {
                break;
            }
            b = t;
        }
    }
    b
}

/// How far [`widen`] moves a hue bound, hue units, and a saturation or value bound, bins.
const SLACK: [usize; 2] = [3, 8];

/// `b` with each bound moved outward, by up to [`SLACK`], over colours that nothing near a
/// label shows (`near` holds the counts of those pixels): a range fitted tightly to a few
/// photos would lose the fruit of the next one in a slightly other light. The far background
/// does not stop it: it holds the unlabelled fruit of the same colours.
fn widen(mut b: Bounds, near: &Prefix) -> Bounds {
    let d = near.dims;
    let n = near.sum(&b);
    let full_circle = |b: &Bounds| (b[1] + 1) % d.h == b[0];
    for k in 0..6 {
        let limit = SLACK[usize::from(k >= 2)];
        for _ in 0..limit {
            let mut t = b;
            match k {
                0 if !full_circle(&b) => t[0] = (b[0] + d.h - 1) % d.h,
                1 if !full_circle(&b) => t[1] = (b[1] + 1) % d.h,
                2 | 4 if b[k] > 0 => t[k] -= 1,
                3 if b[3] + 1 < d.s => t[3] += 1,
                5 if b[5] + 1 < d.v => t[5] += 1,
                _ => break,
            }
            if near.sum(&t) > n {
                break;
            }
            b = t;
        }
    }
    b
}

/// The sizes of a histogram: hue bins (circular), saturation and value bins.
#[derive(Clone, Copy, Debug)]
struct Dims {
    h: usize,
    s: usize,
    v: usize,
}

impl Dims {
    fn index(&self, h: usize, s: usize, v: usize) -> usize {
        (h * self.s + s) * self.v + v
    }
}

/// A box of bins, inclusive: `[h_min, h_max, s_min, s_max, v_min, v_max]`; `h_min > h_max`
/// wraps through 0.
type Bounds = [usize; 6];

/// 3-D prefix sums of a histogram: any box's sum in eight lookups.
struct Prefix {
    dims: Dims,
    sums: Vec<i64>,
}

impl Prefix {
    fn new(cells: &[i64], dims: Dims) -> Self {
        let (ns, nv) = (dims.s + 1, dims.v + 1);
        let at = |h: usize, s: usize, v: usize| (h * ns + s) * nv + v;
        let mut sums = vec![0i64; (dims.h + 1) * ns * nv];
        for h in 0..dims.h {
            for s in 0..dims.s {
                for v in 0..dims.v {
                    sums[at(h + 1, s + 1, v + 1)] = cells[dims.index(h, s, v)]
                        + sums[at(h, s + 1, v + 1)]
                        + sums[at(h + 1, s, v + 1)]
                        + sums[at(h + 1, s + 1, v)]
                        - sums[at(h, s, v + 1)]
                        - sums[at(h, s + 1, v)]
                        - sums[at(h + 1, s, v)]
                        + sums[at(h, s, v)];
                }
            }
        }
        Self { dims, sums }
    }

    /// The sum over hues `h0..=h1` (h0 ≤ h1) and the box's S and V bins.
    fn straight(&self, h0: usize, h1: usize, b: &Bounds) -> i64 {
        let (ns, nv) = (self.dims.s + 1, self.dims.v + 1);
        let at = |h: usize, s: usize, v: usize| self.sums[(h * ns + s) * nv + v];
        let (s0, s1, v0, v1) = (b[2], b[3] + 1, b[4], b[5] + 1);
        let (h1, h0) = (h1 + 1, h0);
        at(h1, s1, v1) - at(h0, s1, v1) - at(h1, s0, v1) - at(h1, s1, v0)
            + at(h0, s0, v1)
            + at(h0, s1, v0)
            + at(h1, s0, v0)
            - at(h0, s0, v0)
    }

    /// The sum over a box (its hue wrapping when `h_min > h_max`).
    fn sum(&self, b: &Bounds) -> i64 {
        if b[0] <= b[1] {
            self.straight(b[0], b[1], b)
        } else {
            self.straight(b[0], self.dims.h - 1, b) + self.straight(0, b[1], b)
        }
    }
}

/// The box of largest sum found by coordinate ascent from the heaviest cells, and its sum.
fn best_box(cells: &[i64], dims: Dims) -> (Bounds, i64) {
    const STARTS: usize = 8;
    let prefix = Prefix::new(cells, dims);
    let mut order: Vec<usize> = (0..cells.len()).filter(|&i| cells[i] > 0).collect();
    order.sort_unstable_by_key(|&i| std::cmp::Reverse(cells[i]));
    let mut best: Option<(Bounds, i64)> = None;
    for &i in order.iter().take(STARTS) {
        let (h, s, v) = (i / (dims.s * dims.v), (i / dims.v) % dims.s, i % dims.v);
        let found = ascend([h, h, s, s, v, v], &prefix);
        if best.is_none_or(|(_, j)| found.1 > j) {
            best = Some(found);
        }
    }
    // No cell of positive weight: the species' colour is everywhere else too; the heaviest
    // single cell is the least bad range.
    best.unwrap_or_else(|| {
        let i = (0..cells.len()).max_by_key(|&i| cells[i]).unwrap_or(0);
        let (h, s, v) = (i / (dims.s * dims.v), (i / dims.v) % dims.s, i % dims.v);
        ([h, h, s, s, v, v], cells[i])
    })
}

/// Coordinate ascent: each bound in turn moves to the value of largest sum (the others held),
/// until no move gains.
fn ascend(mut b: Bounds, prefix: &Prefix) -> (Bounds, i64) {
    let d = prefix.dims;
    let mut j = prefix.sum(&b);
    loop {
        let mut moved = false;
        for k in 0..6 {
            let candidates = match k {
                0 | 1 => 0..d.h,
                2 => 0..b[3] + 1,
                3 => b[2]..d.s,
                4 => 0..b[5] + 1,
                _ => b[4]..d.v,
            };
            for c in candidates {
                let mut t = b;
                t[k] = c;
                let tj = prefix.sum(&t);
                if tj > j {
                    (b, j, moved) = (t, tj, true);
                }
            }
        }
        if !moved {
            return (b, j);
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const SMALL: Dims = Dims { h: 7, s: 4, v: 3 };

    fn every_box(d: Dims) -> Vec<Bounds> {
        let mut out = Vec::new();
        for h0 in 0..d.h {
            for h1 in 0..d.h {
                for s0 in 0..d.s {
                    for s1 in s0..d.s {
                        for v0 in 0..d.v {
                            for v1 in v0..d.v {
                                out.push([h0, h1, s0, s1, v0, v1]);
                            }
                        }
                    }
                }
            }
        }
        out
    }

    fn brute_sum(cells: &[i64], d: Dims, b: &Bounds) -> i64 {
        let mut total = 0;
        for h in 0..d.h {
            let in_hue = if b[0] <= b[1] {
                h >= b[0] && h <= b[1]
            } else {
                h >= b[0] || h <= b[1]
            };
            for s in b[2]..=b[3] {
                for v in b[4]..=b[5] {
                    if in_hue {
                        total += cells[d.index(h, s, v)];
                    }
                }
            }
        }
        total
    }

    fn random_cells(d: Dims, seed: u64) -> Vec<i64> {
        // A 64-bit LCG (Knuth's MMIX constants): enough noise for a histogram.
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..d.h * d.s * d.v)
            .map(|_| {
                x = x
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((x >> 33) % 40) as i64 - 20
            })
            .collect()
    }

    #[test]
    fn prefix_sums_equal_the_brute_force_sum_of_every_box() {
        for seed in 0..3 {
            let cells = random_cells(SMALL, seed);
            let prefix = Prefix::new(&cells, SMALL);
            for b in every_box(SMALL) {
                assert_eq!(prefix.sum(&b), brute_sum(&cells, SMALL, &b), "{b:?}");
            }
        }
    }

    #[test]
    fn the_ascent_finds_a_planted_box_exactly_even_through_hue_zero() {
        let d = Dims { h: 12, s: 6, v: 5 };
        // +5 inside hues 10..=1 (wrapping), S 2..=4, V 1..=3; -3 everywhere else.
        let planted: Bounds = [10, 1, 2, 4, 1, 3];
        let mut cells = vec![-3i64; d.h * d.s * d.v];
        for h in [10, 11, 0, 1] {
            for s in 2..=4 {
                for v in 1..=3 {
                    cells[d.index(h, s, v)] = 5;
                }
            }
        }
        let (b, j) = best_box(&cells, d);
        assert_eq!(b, planted);
        let brute = every_box(d)
            .iter()
            .map(|b| brute_sum(&cells, d, b))
            .max()
            .unwrap();
        assert_eq!(j, brute);
        assert_eq!(j, 5 * 4 * 3 * 3);
    }

    #[test]
    fn the_ascent_is_never_above_the_brute_force_optimum_and_near_it() {
        for seed in 0..20 {
            let cells = random_cells(SMALL, seed);
            let (b, j) = best_box(&cells, SMALL);
            assert_eq!(j, brute_sum(&cells, SMALL, &b));
            let brute = every_box(SMALL)
                .iter()
                .map(|b| brute_sum(&cells, SMALL, b))
                .max()
                .unwrap();
            assert!(j <= brute);
            // A local optimum of random noise: at least the best single cell.
            assert!(j >= *cells.iter().max().unwrap(), "seed {seed}");
        }
    }

    #[test]
    fn tighten_brings_a_box_that_went_round_the_circle_back_to_the_fruit_hues() {
        let d = Dims { h: 12, s: 4, v: 4 };
        let mut mine = vec![0i64; d.h * d.s * d.v];
        // The species shows hues 11, 0 and 1 (through 0), at S 2, V 1..=2.
        for h in [11, 0, 1] {
            mine[d.index(h, 2, 1)] = 3;
            mine[d.index(h, 2, 2)] = 1;
        }
        let prefix = Prefix::new(&mine, d);
        // Every hue, wrapping at 5 | 4, and all of S and V.
        assert_eq!(tighten([5, 4, 0, 3, 0, 3], &prefix), [11, 1, 2, 2, 1, 2]);
        assert_eq!(tighten([0, 11, 0, 3, 0, 3], &prefix), [11, 1, 2, 2, 1, 2]);
        // A box already tight stays.
        assert_eq!(tighten([11, 1, 2, 2, 1, 2], &prefix), [11, 1, 2, 2, 1, 2]);
        // Brute force: the hull holds every pixel the box held, and no smaller box does.
        let brute = every_box(d)
            .into_iter()
            .filter(|b| brute_sum(&mine, d, b) == 12)
            .map(|b| {
                let hues = if b[0] <= b[1] {
                    b[1] - b[0] + 1
                } else {
                    d.h - b[0] + b[1] + 1
                };
                hues * (b[3] - b[2] + 1) * (b[5] - b[4] + 1)
            })
            .min()
            .unwrap();
        // Three hues, one saturation, two values.
        assert_eq!(brute, 6);
    }

    /// A grey photo with orange discs of radius `r` at `centres`, each labelled.
    fn photo(w: usize, h: usize, centres: &[(usize, usize)], r: usize) -> (Vec<u8>, Vec<LabelBox>) {
        let mut rgb = vec![0u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                let c = if centres.iter().any(|&(cx, cy)| {
                    let (dx, dy) = (x as f64 - cx as f64, y as f64 - cy as f64);
                    dx * dx + dy * dy <= (r * r) as f64
                }) {
                    [230, 120, 30]
                } else if (x / 16 + y / 16) % 2 == 0 {
                    // Brown earth: the hue of the fruit (12 against 14), darker and duller.
                    [90, 60, 40]
                } else {
                    [120, 120, 125]
                };
                rgb[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&c);
            }
        }
        let boxes = centres
            .iter()
            .map(|&(cx, cy)| LabelBox {
                fruit: Fruit::Tomato,
                rect: Rect {
                    x0: cx - r,
                    y0: cy - r,
                    x1: cx + r + 1,
                    y1: cy + r + 1,
                },
                unsure: false,
            })
            .collect();
        (rgb, boxes)
    }

    #[test]
    fn a_scene_without_cards_calibrates_to_an_open_scene_that_counts_it() {
        let (w, h) = (320, 120);
        let shots = [
            photo(w, h, &[(40, 40), (200, 70)], 12),
            photo(w, h, &[(100, 60), (160, 60), (280, 30)], 12),
        ];
        let images: Vec<LabelledImage<'_>> = shots
            .iter()
            .map(|(rgb, boxes)| LabelledImage {
                rgb: RgbView::new(w, h, rgb).unwrap(),
                boxes: boxes.clone(),
                ignore: vec![],
            })
            .collect();
        let c = calibrate(&images, &Params::default()).unwrap();
        // Orange (hue 14) is no default fruit colour: before, no tomato is counted (and the
        // constancy, taking the grey for white, brightens the orange into pepper yellow).
        assert!(c.images.iter().all(|i| i.before[0] == 0), "{:?}", c.images);
        assert!(c.mean_error_before() >= 2.5);
        assert_eq!(c.mean_error(), 0.0, "{c:?}");
        assert_eq!(c.learned, vec![Fruit::Tomato]);
        assert!(
            c.params.tomato.h_min <= 14 && c.params.tomato.h_max >= 14,
            "{c:?}"
        );
        // No card, no bed region: only the open scene counts these.
        assert_eq!(c.params.scene, Scene::Open);
        assert_eq!(c.params.reference_width_px, w as f64);
        assert!(!c.params.colour_constancy);
        // A new photo of the same scene at twice the size, with a speck of a quarter of a
        // fruit's area: sizes hold relative to the width, so the speck is too small.
        let (big, _) = photo(
            2 * w,
            2 * h,
            &[(80, 80), (400, 140), (600, 60), (240, 200)],
            24,
        );
        let (speck, _) = photo(2 * w, 2 * h, &[(240, 200)], 12);
        let d = Detector::new(c.params.clone()).unwrap();
        let count = |rgb: &[u8]| {
            let frame = Frame::new(RgbView::new(2 * w, 2 * h, rgb).unwrap(), None).unwrap();
            d.count(&frame).unwrap().counts
        };
        assert_eq!(count(&big), [4, 0, 0]);
        assert_eq!(count(&speck), [0, 0, 0]);
        // At the photos' own width the speck would have been a fruit.
        let fixed = Detector::new(Params {
            reference_width_px: 0.0,
            ..c.params.clone()
        })
        .unwrap();
        let frame = Frame::new(RgbView::new(2 * w, 2 * h, &speck).unwrap(), None).unwrap();
        assert_eq!(fixed.count(&frame).unwrap().counts, [1, 0, 0]);
    }

    #[test]
    fn bad_labels_are_errors() {
        let (w, h) = (64, 48);
        let rgb = vec![0u8; w * h * 3];
        let rgb = RgbView::new(w, h, &rgb).unwrap();
        assert!(calibrate(&[], &Params::default()).is_err());
        let outside = LabelledImage {
            rgb,
            boxes: vec![LabelBox {
                fruit: Fruit::Pepper,
                rect: Rect {
                    x0: 60,
                    y0: 0,
                    x1: 70,
                    y1: 10,
                },
                unsure: false,
            }],
            ignore: vec![],
        };
        let e = calibrate(&[outside], &Params::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not inside the 64x48 image"), "{e}");
    }
}
