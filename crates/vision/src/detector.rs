//! The fruit detector of Szolc et al. (ICUAS 2024), on this crate's kernels.
//!
//! Pipeline, for one RGB-D frame (every threshold is a field of [`Params`]):
//! 1. One fused pass converts RGB to OpenCV HSV and writes the masks white, green, the three
//!    fruit colours and the two propeller colours ([`hsv::threshold`]).
//! 2. Bed region: `white ∪ green`, dilated with a 1×k and a k×1 line (k = `region_dilate_px`),
//!    median-filtered (`region_median_px`), so that the fruit inside a plant are covered too.
//! 3. The UAV's propellers (grown by `propeller_dilate_px`) are removed from the region.
//! 4. Depth gate: the nearest plant plane is the nearest depth bin (`plane_bin_m`) holding at
//!    least `plane_min_fraction` of the region's white/green pixels with a return, if it is
//!    nearer than `plane_max_depth_m` (else the frame has no plant plane); only region
//!    pixels within `plane_front_m` before and `plane_back_m` behind it are kept, so the plants
//!    of the shelf lines behind (≥ 6 m further) fall out. Depth quantised to whole metres (the
//!    8-bit Gazebo photo files) is recognised and the window widened by one quantum.
//! 5. Connected regions smaller than `region_min_area_m2` (pixel area scaled to metres at the
//!    plane's depth) are dropped.
//! 6. Per fruit colour, inside the region: median, erosion, dilation (3×3 by default), 8-connected
//!    components with stats; a component is a candidate when its area and bounding-box area reach
//!    `fruit_min_area_px` and `fruit_min_bbox_px` (both given at `reference_depth_m` and scaled
//!    by (reference / depth)², so the detector does not depend on the standoff).
//! 7. Touching fruit are split: the exact Euclidean distance transform of each candidate
//!    ([`distance::squared_distance`], on its bounding box only) is cut at `split_fraction` of
//!    its maximum; every core of at least `core_min_area_px` pixels is one fruit, and the
//!    candidate's pixels go to the nearest core. A candidate with no such core is one fruit.
//! 8. Each fruit gets its pixel centroid, area, box, median depth and the 3-D point of the
//!    camera's optical frame (x right, y down, z forward) at that pixel and depth.
//!
//! Colours that are not fruit: the shelf wood (H ≈ 17–23) lies just below the pepper hue range
//! (24–32) and is mostly outside the region and the depth window; the propellers are saturated
//! beyond the fruit ranges (S ≥ 240) and masked out; far fruit fail the depth gate and the area.

use crate::components::Components;
use crate::distance;
use crate::error::{Result, VisionError};
use crate::hsv::{self, HsvRange};
use crate::image::{Image, Mask, Rect, RgbView};
use crate::median::median_mask_into;
use crate::morphology::{dilate_mask, dilate_mask_into, erode_mask_into};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The three fruit species of the competition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fruit {
    /// Red, round.
    Tomato,
    /// Yellow.
    Pepper,
    /// Purple, elongated.
    Eggplant,
}

impl Fruit {
    /// All species, in index order.
    pub const ALL: [Fruit; 3] = [Fruit::Tomato, Fruit::Pepper, Fruit::Eggplant];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Fruit::Tomato => "tomato",
            Fruit::Pepper => "pepper",
            Fruit::Eggplant => "eggplant",
        }
    }

    /// Index 0..3 (tomato, pepper, eggplant).
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Fruit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Fruit {
    type Err = VisionError;
    /// Case-insensitive: `tomato`, `Pepper`, `EGGPLANT`.
    fn from_str(s: &str) -> Result<Self> {
        Fruit::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| VisionError::UnknownFruit(s.to_string()))
    }
}

/// Pinhole intrinsics of the depth-registered colour camera (pixel index convention: the ray
/// of pixel column `u` has x = (u − cx) / fx).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Default for Intrinsics {
    /// The ICUAS 2024 competition camera (640×480, HFOV 80°).
    fn default() -> Self {
        Self {
            fx: 381.362,
            fy: 381.362,
            cx: 320.5,
            cy: 240.5,
        }
    }
}

/// Every tunable of the detector, with the defaults used on the ICUAS world (fitted to this
/// project's renderer and checked on the real Gazebo frames). Loadable from TOML
/// ([`Params::from_toml_str`]); missing fields take their defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// White plant-card background.
    pub white: HsvRange,
    /// Green leaves.
    pub green: HsvRange,
    /// Tomato red (wraps through hue 0).
    pub tomato: HsvRange,
    /// Pepper yellow (above the shelf wood's hue).
    pub pepper: HsvRange,
    /// Eggplant purple (above the blue propeller's hue).
    pub eggplant: HsvRange,
    /// The red propeller (saturated dark red).
    pub propeller_red: HsvRange,
    /// The blue propeller (saturated blue).
    pub propeller_blue: HsvRange,
    /// Length of the line structuring elements (1×k then k×1) that grow white ∪ green into the
    /// bed region (the paper: 25).
    pub region_dilate_px: usize,
    /// Median window (odd) applied to the grown region.
    pub region_median_px: usize,
    /// Growth of the propeller mask before it is removed, pixels.
    pub propeller_dilate_px: usize,
    /// Width of the depth histogram's bins used to find the nearest plant plane, metres.
    pub plane_bin_m: f32,
    /// Least share of the region's white/green pixels (with a return) a bin must hold to be the
    /// plant plane.
    pub plane_min_fraction: f32,
    /// The plant plane must be nearer than this, metres: the bed being looked at is a few metres
    /// away, and when it is empty the plants of the next shelf line (6 m further) are not it.
    pub plane_max_depth_m: f32,
    /// Region pixels nearer than the plane by more than this are dropped, metres.
    pub plane_front_m: f32,
    /// Region pixels farther than the plane by more than this are dropped, metres.
    pub plane_back_m: f32,
    /// Quantum of the depth input, metres: 0 = detect (when every depth of the plant plane's
    /// bin is a whole number of metres, 1.0, else 0); the depth window is widened by one quantum.
    pub depth_resolution_m: f32,
    /// Connected regions whose area, in square metres at the plane's depth, is smaller than
    /// this are dropped (one plant card shows about 0.9 m²).
    pub region_min_area_m2: f32,
    /// Median window (odd) on each fruit mask.
    pub fruit_median_px: usize,
    /// Erosion (square) on each fruit mask.
    pub fruit_erode_px: usize,
    /// Dilation (square) on each fruit mask, after the erosion.
    pub fruit_dilate_px: usize,
    /// Least area of a fruit component at `reference_depth_m`, pixels (the paper: 100).
    pub fruit_min_area_px: f64,
    /// Least bounding-box area of a fruit component at `reference_depth_m`, pixels (the paper:
    /// 200; an eggplant at 3 m fills a 10×20 px box, right at the paper's bound, so the default
    /// is 150).
    pub fruit_min_bbox_px: f64,
    /// Largest ratio of a fruit component's longer to shorter bounding-box side (a strip of
    /// shelf wood is 10:1, an eggplant 3:1).
    pub fruit_max_aspect: f64,
    /// Width of the ring around a fruit component in which its support is measured, pixels.
    pub support_ring_px: usize,
    /// Least share of that ring that must be plant (white or green) or fruit colour: fruit
    /// hang on the plant card, while a wood-coloured strip borders earth and wood.
    pub fruit_min_support: f64,
    /// Depth at which the pixel thresholds are given; they scale with (reference / depth)². 0
    /// turns the scaling off.
    pub reference_depth_m: f64,
    /// Cores are the pixels whose distance to the component's edge is at least this share of
    /// the component's largest distance (the paper: 0.7).
    pub split_fraction: f64,
    /// Least area of a core to be a fruit of its own, pixels (the paper: 10).
    pub core_min_area_px: usize,
    /// The camera, for the 3-D positions.
    pub camera: Intrinsics,
}

const fn range(h_min: u8, h_max: u8, s_min: u8, s_max: u8, v_min: u8, v_max: u8) -> HsvRange {
    HsvRange {
        h_min,
        h_max,
        s_min,
        s_max,
        v_min,
        v_max,
    }
}

impl Default for Params {
    fn default() -> Self {
        Self {
            white: range(0, 179, 0, 40, 200, 255),
            green: range(30, 95, 40, 255, 40, 255),
            tomato: range(170, 8, 140, 235, 110, 255),
            pepper: range(24, 32, 140, 235, 120, 255),
            eggplant: range(122, 140, 90, 235, 100, 255),
            propeller_red: range(170, 8, 240, 255, 20, 200),
            propeller_blue: range(112, 126, 200, 255, 40, 255),
            region_dilate_px: 25,
            region_median_px: 5,
            propeller_dilate_px: 5,
            plane_bin_m: 0.25,
            plane_min_fraction: 0.05,
            plane_max_depth_m: 5.0,
            plane_front_m: 0.6,
            plane_back_m: 2.5,
            depth_resolution_m: 0.0,
            region_min_area_m2: 0.05,
            fruit_median_px: 3,
            fruit_erode_px: 3,
            fruit_dilate_px: 3,
            fruit_min_area_px: 100.0,
            fruit_min_bbox_px: 150.0,
            fruit_max_aspect: 4.0,
            support_ring_px: 2,
            fruit_min_support: 0.6,
            reference_depth_m: 3.0,
            split_fraction: 0.7,
            core_min_area_px: 10,
            camera: Intrinsics::default(),
        }
    }
}

impl Params {
    /// Parses a TOML document; absent fields keep their defaults.
    ///
    /// # Errors
    /// [`VisionError::ParamsFile`] on syntax errors or unknown fields, and the errors of
    /// [`Params::validate`].
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let p: Params = toml::from_str(text).map_err(|e| {
            // One line: where, then what (toml's own rendering spans several lines).
            let what = e.message().replace('\n', " ");
            VisionError::ParamsFile(match e.span() {
                Some(span) => {
                    let before = &text[..span.start.min(text.len())];
                    let line = before.matches('\n').count() + 1;
                    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                    format!("line {line}, column {column}: {what}")
                }
                None => what,
            })
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Checks that every field is in its valid range.
    ///
    /// # Errors
    /// [`VisionError::BadParam`] naming the first offending field.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, message: &str| {
            Err(VisionError::BadParam {
                name,
                message: message.to_string(),
            })
        };
        for (name, r) in [
            ("white", &self.white),
            ("green", &self.green),
            ("tomato", &self.tomato),
            ("pepper", &self.pepper),
            ("eggplant", &self.eggplant),
            ("propeller_red", &self.propeller_red),
            ("propeller_blue", &self.propeller_blue),
        ] {
            if r.h_min >= 180 || r.h_max >= 180 {
                return bad(name, "hue bounds must be below 180 (OpenCV's 8-bit hue)");
            }
            if r.s_min > r.s_max || r.v_min > r.v_max {
                return bad(name, "minimum above maximum");
            }
        }
        for (name, k) in [
            ("region_median_px", self.region_median_px),
            ("fruit_median_px", self.fruit_median_px),
        ] {
            if k.is_multiple_of(2) {
                return bad(name, "a median window must be odd");
            }
        }
        let positive = [
            ("plane_bin_m", f64::from(self.plane_bin_m)),
            ("split_fraction", self.split_fraction),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, "must be a positive number");
            }
        }
        let non_negative = [
            ("plane_min_fraction", f64::from(self.plane_min_fraction)),
            ("plane_max_depth_m", f64::from(self.plane_max_depth_m)),
            ("plane_front_m", f64::from(self.plane_front_m)),
            ("plane_back_m", f64::from(self.plane_back_m)),
            ("depth_resolution_m", f64::from(self.depth_resolution_m)),
            ("region_min_area_m2", f64::from(self.region_min_area_m2)),
            ("fruit_min_area_px", self.fruit_min_area_px),
            ("fruit_min_bbox_px", self.fruit_min_bbox_px),
            ("reference_depth_m", self.reference_depth_m),
            ("fruit_max_aspect", self.fruit_max_aspect),
            ("fruit_min_support", self.fruit_min_support),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, "must be a finite number ≥ 0");
            }
        }
        if self.split_fraction >= 1.0 {
            return bad("split_fraction", "must be below 1");
        }
        let c = &self.camera;
        if ![c.fx, c.fy, c.cx, c.cy].iter().all(|v| v.is_finite()) || c.fx <= 0.0 || c.fy <= 0.0 {
            return bad(
                "camera",
                "focal lengths must be positive and all values finite",
            );
        }
        Ok(())
    }

    fn range_of(&self, fruit: Fruit) -> HsvRange {
        match fruit {
            Fruit::Tomato => self.tomato,
            Fruit::Pepper => self.pepper,
            Fruit::Eggplant => self.eggplant,
        }
    }
}

/// A borrowed depth image, metres along the optical axis, NaN (or any non-finite or
/// non-positive value) where there is no return.
#[derive(Clone, Copy, Debug)]
pub struct DepthView<'a> {
    width: usize,
    height: usize,
    data: &'a [f32],
}

impl<'a> DepthView<'a> {
    /// Wraps a row-major buffer.
    ///
    /// # Errors
    /// [`VisionError::BufferSize`] when the length is not `width * height`.
    pub fn new(width: usize, height: usize, data: &'a [f32]) -> Result<Self> {
        if data.len() != width * height {
            return Err(VisionError::BufferSize {
                name: "depth",
                width,
                height,
                expected: width * height,
                actual: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The values, row-major.
    pub fn data(&self) -> &'a [f32] {
        self.data
    }
}

impl<'a> From<&'a Image<f32>> for DepthView<'a> {
    fn from(img: &'a Image<f32>) -> Self {
        Self {
            width: img.width(),
            height: img.height(),
            data: img.data(),
        }
    }
}

/// One detected fruit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Species.
    pub fruit: Fruit,
    /// Pixel centroid (u, v) in the image's index coordinates.
    pub center_px: [f64; 2],
    /// Number of pixels.
    pub area_px: usize,
    /// Bounding box, half-open `[x0, x1) × [y0, y1)`.
    pub bbox: Rect,
    /// Median depth of its pixels with a return, metres (None if it has none).
    pub depth_m: Option<f32>,
    /// The point at the centroid and median depth in the camera's optical frame (x right,
    /// y down, z forward), metres.
    pub position_m: Option<[f64; 3]>,
}

/// The result for one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameCount {
    /// Fruit per species, indexed by [`Fruit::index`].
    pub counts: [usize; 3],
    /// Every detection, by species then raster order.
    pub fruits: Vec<Detection>,
    /// Depth of the nearest plant plane, metres, if one was found.
    pub plane_depth_m: Option<f32>,
}

impl FrameCount {
    /// Fruit of one species.
    pub fn count(&self, fruit: Fruit) -> usize {
        self.counts[fruit.index()]
    }

    /// Fruit of every species.
    pub fn total(&self) -> usize {
        self.counts.iter().sum()
    }
}

/// Counts every species in one frame.
///
/// # Errors
/// Size mismatch between colour and depth, an empty image, or invalid parameters.
pub fn count_fruits(
    rgb: &RgbView<'_>,
    depth: &DepthView<'_>,
    params: &Params,
) -> Result<FrameCount> {
    count_species(rgb, depth, params, &Fruit::ALL, false)
}

/// Counts the given species only; with `bgr` the colour image's channels are blue, green, red.
///
/// # Errors
/// Size mismatch between colour and depth, an empty image, or invalid parameters.
pub fn count_species(
    rgb: &RgbView<'_>,
    depth: &DepthView<'_>,
    params: &Params,
    species: &[Fruit],
    bgr: bool,
) -> Result<FrameCount> {
    let (w, h) = (rgb.width(), rgb.height());
    if w == 0 || h == 0 {
        return Err(VisionError::Empty {
            name: "rgb",
            width: w,
            height: h,
        });
    }
    if depth.width() != w || depth.height() != h {
        return Err(VisionError::SizeMismatch {
            name: "depth",
            width: w,
            height: h,
            actual_w: depth.width(),
            actual_h: depth.height(),
        });
    }
    params.validate()?;

    crate::scratch::with_scratch(&SCRATCH, |scratch| {
        detect(rgb, depth, params, species, bgr, scratch)
    })
}

/// The frame-sized buffers of one detection, kept per thread so that a steady stream of frames
/// allocates (and page-faults) nothing.
#[derive(Default)]
struct Scratch {
    classes: Image<u8>,
    plant: Mask,
    grown: Mask,
    region: Mask,
    props: Mask,
    tmp: Mask,
    kept: Mask,
    fruit: Image<u8>,
    crop_a: Mask,
    crop_b: Mask,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

const WHITE: u8 = 1;
const GREEN: u8 = 2;
const PROPS: u8 = 4 | 8;
const FRUIT0: usize = 4;

fn detect(
    rgb: &RgbView<'_>,
    depth: &DepthView<'_>,
    p: &Params,
    species: &[Fruit],
    bgr: bool,
    s: &mut Scratch,
) -> Result<FrameCount> {
    let (w, h) = (rgb.width(), rgb.height());
    // 1. One pass, all masks: bit i of `classes` is range i.
    let mut ranges = vec![p.white, p.green, p.propeller_red, p.propeller_blue];
    ranges.extend(species.iter().map(|&f| p.range_of(f)));
    let fruit_bits: u8 = (0..species.len()).fold(0, |acc, i| acc | 1 << (FRUIT0 + i));
    classifier(&ranges).classify_into(rgb, bgr, &mut s.classes);

    // 2. Bed region.
    hsv::select_into(&s.classes, WHITE | GREEN, &mut s.plant);
    let k = p.region_dilate_px;
    dilate_mask_into(&s.plant, k, k, &mut s.grown);
    median_mask_into(&s.grown, p.region_median_px, &mut s.region);

    // 3. Propellers (grown on the box around their own pixels only).
    hsv::select_into(&s.classes, PROPS, &mut s.tmp);
    s.props.reset(w, h, 0);
    if let Some(bx) = s.tmp.bounding_box() {
        let g = p.propeller_dilate_px;
        let bx = bx.expand(g + 1, w, h);
        s.tmp.crop_into(bx, &mut s.crop_a);
        dilate_mask_into(&s.crop_a, g, g, &mut s.crop_b);
        for y in 0..bx.height() {
            s.props.row_mut(y + bx.y0)[bx.x0..bx.x1].copy_from_slice(s.crop_b.row(y));
        }
    }
    s.region.and_not_assign(&s.props);

    // 4. Depth gate.
    let z = depth.data();
    let Some(Plane {
        depth_m: plane,
        whole_metres,
    }) = nearest_plane(&s.region, &s.plant, z, p)
    else {
        return Ok(FrameCount::default());
    };
    let quantum = if p.depth_resolution_m > 0.0 {
        p.depth_resolution_m
    } else if whole_metres {
        1.0
    } else {
        0.0
    };
    let near = plane - p.plane_front_m - quantum;
    let far = plane + p.plane_back_m + quantum;
    for (m, &d) in s.region.data_mut().iter_mut().zip(z) {
        // NaN compares false: no return, no region.
        *m &= u8::from((d >= near) & (d <= far));
    }

    // 5. Region size; the fruit stages run only on the box around the kept regions.
    let regions = Components::label(&s.region);
    let px_area_m2 = f64::from(plane) * f64::from(plane) / (p.camera.fx * p.camera.fy);
    s.kept.reset(w, h, 0);
    let mut roi: Option<Rect> = None;
    for (l, st) in regions.stats.iter().enumerate() {
        if st.area as f64 * px_area_m2 >= f64::from(p.region_min_area_m2) {
            for r in regions.runs_of(l) {
                s.kept.row_mut(r.y as usize)[r.x0 as usize..r.x1 as usize].fill(1);
            }
            roi = Some(roi.map_or(st.bbox, |b| union(b, st.bbox)));
        }
    }
    let mut out = FrameCount {
        plane_depth_m: Some(plane),
        ..Default::default()
    };
    let Some(roi) = roi else {
        return Ok(out);
    };
    // A margin of off pixels keeps the crop's border rules from changing any result.
    const MARGIN: usize = 4;
    let roi = roi.expand(MARGIN, w, h);
    let support = Support {
        classes: &s.classes,
        bits: WHITE | GREEN | fruit_bits,
        x0: 0,
        y0: 0,
    };

    // 6–8. Fruit, each species on the box around its own raw pixels.
    let boxes = fruit_pixels(&s.classes, &s.kept, &s.props, fruit_bits, roi, &mut s.fruit);
    for (i, &fruit) in species.iter().enumerate() {
        let bit = 1 << (FRUIT0 + i);
        let Some(bx) = boxes[FRUIT0 + i] else {
            continue;
        };
        let bx = bx.expand(MARGIN, roi.width(), roi.height());
        s.crop_a.reset(bx.width(), bx.height(), 0);
        for y in 0..bx.height() {
            let src = &s.fruit.row(y + bx.y0)[bx.x0..bx.x1];
            for (o, &c) in s.crop_a.row_mut(y).iter_mut().zip(src) {
                *o = u8::from(c & bit != 0);
            }
        }
        median_mask_into(&s.crop_a, p.fruit_median_px, &mut s.crop_b);
        erode_mask_into(&s.crop_b, p.fruit_erode_px, p.fruit_erode_px, &mut s.crop_a);
        dilate_mask_into(
            &s.crop_a,
            p.fruit_dilate_px,
            p.fruit_dilate_px,
            &mut s.crop_b,
        );
        let (x0, y0) = (roi.x0 + bx.x0, roi.y0 + bx.y0);
        let frame = FrameRef {
            z,
            width: w,
            roi: Rect {
                x0,
                y0,
                x1: roi.x0 + bx.x1,
                y1: roi.y0 + bx.y1,
            },
        };
        let found = detect_in_mask(&s.crop_b, &Support { x0, y0, ..support }, &frame, fruit, p);
        out.counts[fruit.index()] += found.len();
        out.fruits.extend(found);
    }
    Ok(out)
}

/// One pass over `roi`: the fruit-colour bits (`bits`) of the pixels inside the kept region
/// and outside the propellers, written to `out` (ROI coordinates), and for every bit the box of
/// its pixels (ROI coordinates).
fn fruit_pixels(
    classes: &Image<u8>,
    kept: &Mask,
    props: &Mask,
    bits: u8,
    roi: Rect,
    out: &mut Image<u8>,
) -> [Option<Rect>; 8] {
    out.resize_for_overwrite(roi.width(), roi.height(), 0);
    let mut boxes: [Option<Rect>; 8] = [None; 8];
    for y in roi.y0..roi.y1 {
        let (c, k, pr) = (
            &classes.row(y)[roi.x0..roi.x1],
            &kept.row(y)[roi.x0..roi.x1],
            &props.row(y)[roi.x0..roi.x1],
        );
        let dst = out.row_mut(y - roi.y0);
        let mut any = 0u8;
        for (((o, &c), &k), &pr) in dst.iter_mut().zip(c).zip(k).zip(pr) {
            // k and pr are 0/1: all ones when kept and not a propeller.
            let v = c & bits & (k & (pr ^ 1)).wrapping_neg();
            *o = v;
            any |= v;
        }
        let mut left = any;
        while left != 0 {
            let i = left.trailing_zeros() as usize;
            left &= left - 1;
            let bit = 1u8 << i;
            let first = dst.iter().position(|&v| v & bit != 0).unwrap_or(0);
            let last = dst.iter().rposition(|&v| v & bit != 0).unwrap_or(first) + 1;
            let yy = y - roi.y0;
            boxes[i] = Some(match boxes[i] {
                None => Rect {
                    x0: first,
                    y0: yy,
                    x1: last,
                    y1: yy + 1,
                },
                Some(b) => Rect {
                    x0: b.x0.min(first),
                    y0: b.y0,
                    x1: b.x1.max(last),
                    y1: yy + 1,
                },
            });
        }
    }
    boxes
}

/// What may surround a fruit (pixels of `classes` with any of `bits`), and where the current
/// crop starts in the frame.
#[derive(Clone, Copy)]
struct Support<'a> {
    classes: &'a Image<u8>,
    bits: u8,
    x0: usize,
    y0: usize,
}

/// Frames classified with the same ranges before the 16 MiB colour table is built: a single
/// frame costs less with the two small tables than building the big one.
const COLOUR_TABLE_AFTER: usize = 3;

/// The compiled colour classifiers of one set of ranges, shared by all threads.
struct Classifier {
    table: hsv::RangeTable,
    colours: std::sync::OnceLock<hsv::ColourTable>,
    building: std::sync::atomic::AtomicBool,
    frames: std::sync::atomic::AtomicUsize,
}

impl Classifier {
    fn classify_into(&self, rgb: &RgbView<'_>, bgr: bool, out: &mut Image<u8>) {
        use std::sync::atomic::Ordering;
        if let Some(colours) = self.colours.get() {
            return colours.classify_into(rgb, bgr, out);
        }
        let seen = self.frames.fetch_add(1, Ordering::Relaxed);
        // One thread builds the big table; the others go on with the small ones meanwhile.
        if seen + 1 >= COLOUR_TABLE_AFTER && !self.building.swap(true, Ordering::AcqRel) {
            let colours = self
                .colours
                .get_or_init(|| hsv::ColourTable::new(&self.table));
            return colours.classify_into(rgb, bgr, out);
        }
        hsv::classify_into(rgb, &self.table, bgr, out);
    }
}

/// The classifier of `ranges`: the last one used, kept process-wide (a few recent sets, so that
/// alternating parameter sets do not rebuild each other's tables).
fn classifier(ranges: &[HsvRange]) -> std::sync::Arc<Classifier> {
    use std::sync::{Arc, Mutex};
    static CACHE: Mutex<Vec<Arc<Classifier>>> = Mutex::new(Vec::new());
    const KEEP: usize = 4;
    let mut cache = match CACHE.lock() {
        Ok(c) => c,
        Err(poisoned) => poisoned.into_inner(),
    };
    if let Some(i) = cache.iter().position(|c| c.table.ranges() == ranges) {
        let c = cache.remove(i);
        cache.push(c.clone());
        return c;
    }
    let c = Arc::new(Classifier {
        table: hsv::RangeTable::new(ranges),
        colours: std::sync::OnceLock::new(),
        building: std::sync::atomic::AtomicBool::new(false),
        frames: std::sync::atomic::AtomicUsize::new(0),
    });
    if cache.len() >= KEEP {
        cache.remove(0);
    }
    cache.push(c.clone());
    c
}

fn union(a: Rect, b: Rect) -> Rect {
    Rect {
        x0: a.x0.min(b.x0),
        y0: a.y0.min(b.y0),
        x1: a.x1.max(b.x1),
        y1: a.y1.max(b.y1),
    }
}

/// The depth image and where the fruit stages' crop lies in it.
struct FrameRef<'a> {
    z: &'a [f32],
    width: usize,
    roi: Rect,
}

impl FrameRef<'_> {
    /// Depth at crop coordinates (x, y), if it is a return.
    #[inline]
    fn depth(&self, x: usize, y: usize) -> Option<f32> {
        let d = self.z[(y + self.roi.y0) * self.width + x + self.roi.x0];
        (d.is_finite() && d > 0.0).then_some(d)
    }
}

/// Counts many frames, spread over rayon's thread pool; results in input order.
pub fn count_fruits_batch(
    frames: &[(RgbView<'_>, DepthView<'_>)],
    params: &Params,
) -> Vec<Result<FrameCount>> {
    frames
        .par_iter()
        .map(|(rgb, depth)| count_fruits(rgb, depth, params))
        .collect()
}

/// The nearest plant plane: its depth, and whether the frame's depth is quantised to whole
/// metres (every depth in the plane's bin is an integer).
struct Plane {
    depth_m: f32,
    whole_metres: bool,
}

/// Rows between the samples of the plane histogram.
const PLANE_ROW_STEP: usize = 4;

/// The nearest plant plane: the nearest histogram bin holding at least `plane_min_fraction` of
/// the region's plant pixels with a return (sampled on every fourth row and second column); within
/// that bin, the median depth.
fn nearest_plane(region: &Mask, plant: &Mask, z: &[f32], p: &Params) -> Option<Plane> {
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
        return None;
    }
    let need = ((f64::from(p.plane_min_fraction) * f64::from(total)).ceil() as u32).max(1);
    let b = hist.iter().position(|&c| c >= need)?;
    if b as f32 * p.plane_bin_m >= p.plane_max_depth_m {
        return None;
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
    median(&mut inside).map(|depth_m| Plane {
        depth_m,
        whole_metres,
    })
}

fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m)
}

/// Components of one cleaned fruit mask (crop coordinates) → filtered, split detections.
fn detect_in_mask(
    m: &Mask,
    support: &Support<'_>,
    frame: &FrameRef<'_>,
    fruit: Fruit,
    p: &Params,
) -> Vec<Detection> {
    let comps = Components::label(m);
    let mut out = Vec::new();
    let mut depths = Vec::new();
    for (l, s) in comps.stats.iter().enumerate() {
        depths.clear();
        for r in comps.runs_of(l) {
            depths.extend((r.x0..r.x1).filter_map(|x| frame.depth(x as usize, r.y as usize)));
        }
        let depth = median(&mut depths);
        let scale = match depth {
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
            && ring_support(&comps, l, support, p.support_ring_px) < p.fruit_min_support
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

/// Share of the ring of width `ring` around component `l` (inside the image) that `support`
/// covers; 1 when the ring is empty.
fn ring_support(comps: &Components, l: usize, support: &Support<'_>, ring: usize) -> f64 {
    if ring == 0 {
        return 1.0;
    }
    let (mask, rect) = comps.component_mask(l, ring);
    let grown = dilate_mask(&mask, 2 * ring + 1, 2 * ring + 1);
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
    let position = depth.map(|d| {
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
