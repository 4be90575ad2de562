//! The fruit detector of Szolc et al. (ICUAS 2024), on this crate's kernels.
//!
//! A [`Detector`] is built once from [`Params`] (validated then, and holding its compiled colour
//! classifier) and detects in [`Frame`]s: a colour image whose channel order is its own, with a
//! depth image when the camera has one. Every caller (the command line, Python, missions,
//! recordings) goes through it.
//!
//! # How it works
//!
//! For one frame (every threshold is a field of [`Params`], in the camera's pixels, or per image
//! width when `reference_width_px` is set; the phase files are named in brackets):
//! 1. One fused pass converts RGB to OpenCV HSV and writes the classes white, green, the three
//!    fruit colours and the two propeller colours (`classify`), and packs the masks of the
//!    plant (white or green), the propellers and each fruit, 64 pixels per word.
//! 2. Bed region: `white ∪ green`, dilated with a 1×k and a k×1 line (k = `region_dilate_px`),
//!    median-filtered (`region_median_px`), so that the fruit inside a plant are covered too.
//!    From here to the fruit's components the masks are bit-packed ([`crate::bits`], 64 pixels
//!    per word), with exactly the byte kernels' results.
//! 3. The UAV's propellers are removed from the region: the components of their colours that
//!    enter from the frame's edge, grown by `propeller_dilate_px`. A blade colour inside the
//!    frame is not a blade (a bright eggplant shade is in the blue blade's range).
//! 4. Depth gate (`plane`): the nearest plant plane is the nearest depth bin (`plane_bin_m`)
//!    holding at least `plane_min_fraction` of the region's white/green pixels with a return, if
//!    it is nearer than `plane_max_depth_m` (else the frame has no plant plane); only region
//!    pixels within `plane_front_m` before and `plane_back_m` behind it are kept, so the plants
//!    of the shelf lines behind (≥ 6 m further) fall out. Depth quantised to whole metres (the
//!    8-bit Gazebo photo files) is recognised and the window widened by one quantum.
//!    - A frame without depth skips the gate and measures the plane's distance from the plant
//!      cards (`plane`): `card_width_m` over the width in pixels of a card's bottom edge (a
//!      run of card white, both ends white, over the tray, below leaves), times the focal
//!      length; where no card's edge is seen, the plane is taken at `reference_depth_m`. The
//!      size rules at that distance then keep the far plants out. Its detections have no depth
//!      and no 3-D point.
//! 5. Connected regions smaller than `region_min_area_m2` (pixel area scaled to metres at the
//!    plane's depth) are dropped. A frame left with no region gives no fruit and says why
//!    ([`FrameCount::empty_reason`]: no plant in view, no plane in the depth, regions too
//!    small).
//!    - An open scene ([`Scene::Open`], chosen by `fruitcount calibrate` for photos without
//!      white cards or beds) skips steps 2–5: the fruit rules run on the whole frame.
//! 6. Per fruit colour, inside the region (`classify`): median, erosion, dilation (3×3 by
//!    default), 8-connected components with stats; a component is a candidate when its area and
//!    bounding-box area reach `fruit_min_area_px` and `fruit_min_bbox_px` (both given at
//!    `reference_depth_m` and scaled by (reference / depth)², so the detector does not depend
//!    on the standoff), its box is not too elongated and its ring is plant (`split`).
//! 7. Touching fruit are split (`split`): the exact Euclidean distance transform of each
//!    candidate ([`distance::squared_distance`](crate::distance::squared_distance), on its
//!    bounding box only) is cut at `split_fraction` of its maximum; every core of at least
//!    `core_min_area_px` pixels is one fruit, and the candidate's pixels go to the nearest core.
//!    A candidate with no such core is one fruit.
//! 8. Each fruit gets its pixel centroid, area, box, median depth and the 3-D point of the
//!    camera's optical frame (x right, y down, z forward) at that pixel and depth.
//!
//! Colours that are not fruit: the shelf wood (H ≈ 17–23) lies just below the pepper hue range
//! (24–32) and is mostly outside the region and the depth window; the propellers are saturated
//! beyond the fruit ranges (S ≥ 240) and masked out; far fruit fail the depth gate and the area.
//!
//! # Example
//!
//! ```
//! use fruitcount_vision::{DepthView, Detector, Frame, Fruit, Params, RgbView};
//! // A white card 2.5 m away with one red disc of radius 14 px on it.
//! let (w, h) = (160, 120);
//! let mut rgb = vec![255u8; w * h * 3];
//! for y in 0..h {
//!     for x in 0..w {
//!         if (x as f64 - 80.0).powi(2) + (y as f64 - 60.0).powi(2) <= 14.0 * 14.0 {
//!             rgb[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&[200, 20, 20]);
//!         }
//!     }
//! }
//! let depth = vec![2.5f32; w * h];
//! let detector = Detector::new(Params::default())?;
//! let frame = Frame::new(RgbView::new(w, h, &rgb)?, Some(DepthView::new(w, h, &depth)?))?;
//! let result = detector.count(&frame)?;
//! assert_eq!(result.counts, [1, 0, 0]);
//! assert_eq!(result.plane_depth_m, Some(2.5));
//! let tomato = &result.fruits[0];
//! assert_eq!(tomato.fruit, Fruit::Tomato);
//! assert!((tomato.center_px[0] - 80.0).abs() < 0.5 && (tomato.center_px[1] - 60.0).abs() < 0.5);
//! // One species at a time:
//! assert_eq!(detector.count_species(&frame, &[Fruit::Pepper])?.total(), 0);
//! # Ok::<(), fruitcount_vision::VisionError>(())
//! ```

mod classify;
pub mod constancy;
mod params;
mod plane;
mod split;
mod types;

pub use params::{Intrinsics, Params, Scene};
pub use types::{DepthView, Detection, EmptyReason, Frame, FrameCount, Fruit, PlaneSource};

use crate::bits::{self, BitMask};
use crate::components::Components;
use crate::error::Result;
use crate::image::{Image, Rect};
use classify::{Classifier, GREEN, PROPS, WHITE, fruit_bit};
use plane::{Plane, card_distance, nearest_plane};
use rayon::prelude::*;
use split::{FrameRef, Support, detect_in_mask};
use std::sync::Arc;
use wide::f32x8;

/// The fruit detector: validated parameters and their compiled colour classifier. Cheap to
/// clone (the classifier is shared) and safe to use from many threads at once.
#[derive(Clone)]
pub struct Detector {
    params: Params,
    /// `params` in the camera's pixels ([`Params::in_camera_pixels`]): what detection uses.
    scaled: Params,
    classifier: Arc<Classifier>,
}

impl std::fmt::Debug for Detector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Detector")
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl Default for Detector {
    /// The detector with [`Params::default`] (valid by construction: a test checks it).
    fn default() -> Self {
        let params = Params::default();
        let classifier = Classifier::shared(&params);
        Self {
            scaled: params.in_camera_pixels(),
            params,
            classifier,
        }
    }
}

impl Detector {
    /// A detector with `params`, checked once here.
    ///
    /// # Errors
    /// [`VisionError::BadParam`](crate::VisionError::BadParam) naming the first invalid field.
    pub fn new(params: Params) -> Result<Self> {
        params.validate()?;
        let classifier = Classifier::shared(&params);
        Ok(Self {
            scaled: params.in_camera_pixels(),
            params,
            classifier,
        })
    }

    /// Its parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The same detector for another camera: the intrinsics place fruit in 3-D, and the
    /// pixel sizes scale with its focal length ([`Params::in_camera_pixels`]); the classifier
    /// is shared.
    pub fn with_camera(&self, camera: Intrinsics) -> Self {
        let params = Params {
            camera,
            ..self.params.clone()
        };
        Self {
            scaled: params.in_camera_pixels(),
            params,
            classifier: self.classifier.clone(),
        }
    }

    /// A detector of `params` sharing this one's compiled colours, when its colour ranges are
    /// this one's (else a new one): what calibration's trials of rules count with.
    pub(crate) fn with_same_colours(&self, params: Params) -> Result<Self> {
        let same = self.params.colour_ranges() == params.colour_ranges();
        if !same {
            return Self::new(params);
        }
        params.validate()?;
        Ok(Self {
            scaled: params.in_camera_pixels(),
            params,
            classifier: self.classifier.clone(),
        })
    }

    /// Whether this detector's colours go through the 16 MiB table of every colour yet (it is
    /// built once the process has classified enough frames with these colours; both ways give
    /// the same bits). For tests.
    #[doc(hidden)]
    pub fn uses_colour_table(&self) -> bool {
        self.classifier.has_colour_table()
    }

    /// Counts every species in one frame.
    ///
    /// # Errors
    /// None today for a valid [`Frame`]; the `Result` is kept for detectors that can fail.
    pub fn count(&self, frame: &Frame<'_>) -> Result<FrameCount> {
        self.count_species(frame, &Fruit::ALL)
    }

    /// Counts the given species only (results in the order of `species`).
    ///
    /// # Errors
    /// As [`Detector::count`].
    pub fn count_species(&self, frame: &Frame<'_>, species: &[Fruit]) -> Result<FrameCount> {
        crate::scratch::with_scratch(&SCRATCH, |scratch| self.detect(frame, species, scratch))
    }

    /// Counts many frames, spread over rayon's thread pool; results in input order.
    pub fn count_batch(&self, frames: &[Frame<'_>]) -> Vec<Result<FrameCount>> {
        frames.par_iter().map(|f| self.count(f)).collect()
    }

    fn detect(&self, frame: &Frame<'_>, species: &[Fruit], s: &mut Scratch) -> Result<FrameCount> {
        let for_width;
        let p = if self.params.reference_width_px > 0.0 {
            for_width = self.params.for_width(frame.width());
            &for_width
        } else {
            &self.scaled
        };
        let rgb = frame.rgb();
        let (w, h) = (frame.width(), frame.height());
        // 0. Colour constancy.
        let gains = constancy::gains_for(rgb, p);
        // 1. One pass, all classes, and the masks of the plant, the propellers and each
        // species, 64 pixels per word.
        let fruit_bits: u8 = species.iter().fold(0, |acc, &f| acc | fruit_bit(f));
        let [f_a, f_b, f_c] = Fruit::ALL.map(fruit_bit);
        let [f0, f1, f2] = &mut s.fruit;
        self.classifier.classify_packed_into(
            rgb,
            gains.as_ref(),
            [WHITE | GREEN, PROPS, f_a, f_b, f_c],
            &mut s.corrected,
            &mut s.classes,
            [&mut s.plant, &mut s.tmp, f0, f1, f2],
        )?;
        let z = frame.depth().map(DepthView::data);
        let mut out = FrameCount {
            white_gains: gains,
            ..Default::default()
        };
        // 2–5. Where fruit may be: the bed region on its plane, or the whole open scene.
        let roi = match p.scene {
            Scene::Bed => match bed_region(z, p, s) {
                Ok((roi, source, depth)) => {
                    out.plane_source = Some(source);
                    out.plane_depth_m = depth;
                    roi
                }
                Err((reason, source, depth)) => {
                    out.plane_source = source;
                    out.plane_depth_m = depth;
                    out.empty_reason = Some(reason);
                    return Ok(out);
                }
            },
            Scene::Open => {
                s.kept.reset_on(w, h);
                s.props.reset(w, h);
                out.plane_source = Some(PlaneSource::OpenScene);
                Rect {
                    x0: 0,
                    y0: 0,
                    x1: w,
                    y1: h,
                }
            }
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

        // 6–8. Fruit, each species on the box around its own raw pixels (kept, not a
        // propeller), 64 pixels per word.
        s.keep.clone_from(&s.kept);
        s.keep.and_not_assign(&s.props);
        for &fruit in species {
            let mask = &mut s.fruit[fruit.index()];
            mask.and_assign(&s.keep);
            let Some(b) = mask.bounding_box() else {
                continue;
            };
            // The box widened by the margin, inside the ROI.
            let e = b.expand(MARGIN, w, h);
            let crop = Rect {
                x0: e.x0.max(roi.x0),
                y0: e.y0.max(roi.y0),
                x1: e.x1.min(roi.x1),
                y1: e.y1.min(roi.y1),
            };
            mask.crop_into(crop, &mut s.crop_a);
            bits::median_into(&s.crop_a, p.fruit_median_px, &mut s.crop_b);
            bits::erode_into(&s.crop_b, p.fruit_erode_px, p.fruit_erode_px, &mut s.crop_a);
            bits::dilate_into(
                &s.crop_a,
                p.fruit_dilate_px,
                p.fruit_dilate_px,
                &mut s.crop_b,
            );
            let frame = FrameRef {
                z,
                plane_m: if z.is_none() { out.plane_depth_m } else { None },
                width: w,
                roi: crop,
            };
            let (x0, y0) = (crop.x0, crop.y0);
            let found = detect_in_mask(&s.crop_b, &Support { x0, y0, ..support }, &frame, fruit, p);
            out.counts[fruit.index()] += found.len();
            out.fruits.extend(found);
        }
        Ok(out)
    }
}

/// Where and how far a plant plane's fruit can be.
type PlacedRegion = (Rect, PlaneSource, Option<f32>);
/// Why a frame has no bed region, and how far its plane was placed when it had one.
type NoRegion = (EmptyReason, Option<PlaneSource>, Option<f32>);

/// Phases 2–5 of a bed scene, on the classes in `s`: the kept bed region into `s.kept`, the
/// propellers into `s.props`, and the box around the kept region with the plane's source and
/// depth; or why there is none.
fn bed_region(
    z: Option<&[f32]>,
    p: &Params,
    s: &mut Scratch,
) -> std::result::Result<PlacedRegion, NoRegion> {
    let (w, h) = (s.classes.width(), s.classes.height());
    // 2. Bed region, from the plant's mask (`s.plant`; the propellers' colours are in `s.tmp`).
    let k = p.region_dilate_px;
    bits::dilate_into(&s.plant, k, k, &mut s.grown);
    bits::median_into(&s.grown, p.region_median_px, &mut s.region);

    // 3. Propellers: the components of their colours that enter from the frame's edge. A
    // few pixels of a fruit can have a propeller's colour too (an eggplant's bright shades
    // reach the blue blade's hue and saturation); cut out, grown, they would split it.
    if s.tmp.count() == 0 {
        s.props.reset(w, h);
    } else {
        let blades = Components::label_bits(&s.tmp);
        blades.select_into(|l| blades.touches_edge(l), &mut s.grown);
        let g = p.propeller_dilate_px;
        bits::dilate_into(&s.grown, g, g, &mut s.props);
    }
    s.region.and_not_assign(&s.props);

    // 4. Depth gate, or the reference distance without depth.
    let (source, depth) = match z {
        Some(z) => {
            let plane = nearest_plane(&s.region, &s.plant, z, p).map_err(|r| (r, None, None))?;
            gate(&mut s.region, z, &plane, p);
            (PlaneSource::Depth, plane.depth_m)
        }
        None => match card_distance(&s.classes, p) {
            Some(d) => (PlaneSource::Card, d),
            None => (PlaneSource::Reference, p.reference_depth_m as f32),
        },
    };
    let shown = (source != PlaneSource::Reference).then_some(depth);
    let regions = Components::label_bits(&s.region);
    if regions.stats.is_empty() {
        return Err((EmptyReason::NoPlantInView, Some(source), shown));
    }

    // 5. Region size.
    match keep_large_regions(&regions, f64::from(depth), p, &mut s.kept) {
        Some(roi) => Ok((roi, source, shown)),
        None => Err((EmptyReason::RegionsTooSmall, Some(source), shown)),
    }
}

/// Phase 4's cut: only region pixels within the plane's depth window stay (eight depths per
/// compare, on the words with region pixels only).
fn gate(region: &mut BitMask, z: &[f32], plane: &Plane, p: &Params) {
    let quantum = if p.depth_resolution_m > 0.0 {
        p.depth_resolution_m
    } else if plane.whole_metres {
        1.0
    } else {
        0.0
    };
    let near = plane.depth_m - p.plane_front_m - quantum;
    let far = plane.depth_m + p.plane_back_m + quantum;
    let (nv, fv) = (f32x8::splat(near), f32x8::splat(far));
    let w = region.width();
    for y in 0..region.height() {
        let zr = &z[y * w..(y + 1) * w];
        for (j, word) in region.row_mut(y).iter_mut().enumerate() {
            if *word == 0 {
                continue;
            }
            let x0 = 64 * j;
            let mut inside = 0u64;
            if let Some(d64) = zr.get(x0..x0 + 64) {
                for (q, d8) in d64.chunks_exact(8).enumerate() {
                    let d = f32x8::new(d8.try_into().unwrap_or([0.0; 8]));
                    // Ordered compares: NaN (no return) is outside.
                    let ok = d.simd_ge(nv) & d.simd_le(fv);
                    inside |= u64::from(ok.to_bitmask()) << (8 * q);
                }
            } else {
                for (i, &d) in zr[x0..].iter().enumerate() {
                    inside |= u64::from((d >= near) & (d <= far)) << i;
                }
            }
            *word &= inside;
        }
    }
}

/// Phase 5: the regions of at least `region_min_area_m2` at `depth_m` into `kept`, and the box
/// around them (None when none is kept). Without a distance (`depth_m` 0) every region is kept.
fn keep_large_regions(
    regions: &Components,
    depth_m: f64,
    p: &Params,
    kept: &mut BitMask,
) -> Option<Rect> {
    let px_area_m2 = depth_m * depth_m / (p.camera.fx * p.camera.fy);
    kept.reset(regions.width(), regions.height());
    let mut roi: Option<Rect> = None;
    for (l, st) in regions.stats.iter().enumerate() {
        if depth_m <= 0.0 || st.area as f64 * px_area_m2 >= f64::from(p.region_min_area_m2) {
            for r in regions.runs_of(l) {
                kept.fill_run(r.y as usize, r.x0 as usize, r.x1 as usize);
            }
            roi = Some(roi.map_or(st.bbox, |b| union(b, st.bbox)));
        }
    }
    roi
}

/// The frame-sized buffers of one detection, kept per thread so that a steady stream of frames
/// allocates (and page-faults) nothing.
#[derive(Default)]
struct Scratch {
    corrected: Vec<u8>,
    classes: Image<u8>,
    plant: BitMask,
    grown: BitMask,
    region: BitMask,
    props: BitMask,
    tmp: BitMask,
    kept: BitMask,
    keep: BitMask,
    /// Per species, in [`Fruit::index`] order.
    fruit: [BitMask; 3],
    crop_a: BitMask,
    crop_b: BitMask,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

fn union(a: Rect, b: Rect) -> Rect {
    Rect {
        x0: a.x0.min(b.x0),
        y0: a.y0.min(b.y0),
        x1: a.x1.max(b.x1),
        y1: a.y1.max(b.y1),
    }
}
