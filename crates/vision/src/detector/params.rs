//! The detector's tunables: [`Params`] (every threshold, with the defaults fitted to the ICUAS
//! world) and the camera's [`Intrinsics`]; parsed from TOML and validated once, when a
//! [`Detector`](super::Detector) is built.

use super::types::Fruit;
use crate::error::{Result, VisionError};
use crate::hsv::HsvRange;
use serde::{Deserialize, Serialize};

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

impl Intrinsics {
    /// The longest focal length accepted, pixels: 50 times the ICUAS camera's (a 2° field of
    /// view at 640 pixels). Pixel sizes scale with the focal length, and the detector's windows
    /// stay within what its kernels take.
    pub const MAX_FOCAL_PX: f64 = 20_000.0;

    /// Checks that the focal lengths are positive and at most [`Intrinsics::MAX_FOCAL_PX`]
    /// and the principal point finite.
    ///
    /// ```
    /// use fruitcount_vision::Intrinsics;
    /// assert!(Intrinsics::default().validate().is_ok());
    /// let bad = Intrinsics { fx: 1e300, ..Intrinsics::default() };
    /// assert!(bad.validate().unwrap_err().contains("fx = 1e300"));
    /// ```
    ///
    /// # Errors
    /// A sentence naming the first bad value.
    pub fn validate(&self) -> std::result::Result<(), String> {
        for (name, f) in [("fx", self.fx), ("fy", self.fy)] {
            if !(f > 0.0 && f <= Self::MAX_FOCAL_PX) {
                return Err(format!(
                    "{name} = {f:?} is not a focal length (pixels, in (0, {}])",
                    Self::MAX_FOCAL_PX
                ));
            }
        }
        for (name, c) in [("cx", self.cx), ("cy", self.cy)] {
            if !c.is_finite() {
                return Err(format!("{name} = {c:?} is not a principal point"));
            }
        }
        Ok(())
    }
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

/// The longest window a scaling makes, pixels (beyond any image the detector takes).
const MAX_SCALED_PX: usize = 1 << 16;
/// The largest median window a scaling makes (odd; its k² counts fit 16 bits).
const MAX_SCALED_MEDIAN_PX: usize = 255;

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
    /// Growth of the propeller mask (the blade-coloured components that touch the frame's
    /// edge) before it is removed, pixels.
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
    /// Distance of that ring from the component's edge, pixels: the blend of a blurred fruit's
    /// edge with the plant is neither's colour.
    pub support_gap_px: usize,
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
    /// Focal length at which every pixel length and area above is given, pixels (the ICUAS
    /// camera's 381.362). A camera of focal length f sees everything f / this larger, so the
    /// detector scales the lengths by that ratio and the areas by its square. 0 takes the
    /// values as they are, for any camera.
    pub reference_focal_px: f64,
    /// Colour constancy: measure the frame's white from its brightest neutral pixels (the
    /// white plant cards) and map it to `constancy_white` before the colour classes.
    pub colour_constancy: bool,
    /// The balance the colour ranges were fitted on: red / green and blue / green of a frame's
    /// bright unclipped neutral pixels.
    pub constancy_chroma: [f32; 2],
    /// The level of the white cards the colour ranges were fitted on (95th percentile of the
    /// neutral pixels' green, 0..255).
    pub constancy_brightness: f32,
    /// Gains closer to 1 than this leave a frame as it is.
    pub constancy_tolerance: f32,
    /// Width of a plant card, metres (the ICUAS cards are 1 m × 1 m): a frame without depth
    /// takes its plant plane's distance from the cards' apparent width. 0 turns that off (the
    /// plane is then at `reference_depth_m`).
    pub card_width_m: f64,
    /// What the frames show, and so which steps run: [`Scene::Bed`] (the greenhouse's plant
    /// beds) or [`Scene::Open`] (any scene: fruit anywhere in the frame). `fruitcount
    /// calibrate` chooses it from the labelled photos.
    pub scene: Scene,
    /// Width of the images at which every pixel length and area above is given: a frame of
    /// another width scales them by its width over this (areas by the square), so one
    /// calibration holds for every size of the same camera's photos. 0 scales by the camera's
    /// focal length instead (`reference_focal_px`).
    pub reference_width_px: f64,
    /// The camera, for the 3-D positions.
    pub camera: Intrinsics,
}

/// The kind of scene a detector looks at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scene {
    /// The greenhouse's plant beds: fruit are counted inside the bed region (white cards and
    /// leaves, steps 2–5), on its nearest plant plane, with the UAV's propellers masked.
    #[default]
    Bed,
    /// Any scene (e.g. artificial fruit on real plants in a lab, no white cards): no bed region,
    /// no plane and no propeller mask; the fruit rules (size, shape, support, split) run on the
    /// whole frame.
    Open,
}

impl Scene {
    /// Its name in parameter files.
    pub fn name(self) -> &'static str {
        match self {
            Scene::Bed => "bed",
            Scene::Open => "open",
        }
    }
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
            support_gap_px: 4,
            fruit_min_support: 0.6,
            reference_depth_m: 3.0,
            split_fraction: 0.7,
            core_min_area_px: 10,
            reference_focal_px: 381.362,
            colour_constancy: true,
            constancy_chroma: [0.985, 0.978],
            constancy_brightness: 253.0,
            constancy_tolerance: 0.06,
            card_width_m: 1.0,
            scene: Scene::Bed,
            reference_width_px: 0.0,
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
            if k > MAX_SCALED_MEDIAN_PX {
                return bad(name, "a median window must be at most 255");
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
            ("reference_focal_px", self.reference_focal_px),
            ("reference_width_px", self.reference_width_px),
            ("card_width_m", self.card_width_m),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, "must be a finite number ≥ 0");
            }
        }
        if !self
            .constancy_chroma
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
        {
            return bad("constancy_chroma", "must be two positive ratios");
        }
        if !(self.constancy_brightness > 0.0 && self.constancy_brightness <= 255.0) {
            return bad("constancy_brightness", "must be in (0, 255]");
        }
        if !(self.constancy_tolerance.is_finite() && self.constancy_tolerance >= 0.0) {
            return bad("constancy_tolerance", "must be a finite number ≥ 0");
        }
        if self.split_fraction >= 1.0 {
            return bad("split_fraction", "must be below 1");
        }
        if let Err(message) = self.camera.validate() {
            return bad("camera", &message);
        }
        if self.reference_focal_px != 0.0 && self.reference_focal_px < 1.0 {
            return bad(
                "reference_focal_px",
                "must be 0 (sizes as given) or a focal length of at least 1 pixel",
            );
        }
        Ok(())
    }

    /// The parameters in the pixels of `self.camera`: every pixel length scaled by
    /// `fx / reference_focal_px` and every pixel area by its square ([`Params::scaled`]). The
    /// identity when the ratio is 1, the reference 0, or the sizes are given relative to the
    /// image width (`reference_width_px`, scaled per frame by [`Params::for_width`]).
    pub fn in_camera_pixels(&self) -> Params {
        if self.reference_focal_px <= 0.0 || self.reference_width_px > 0.0 {
            return self.clone();
        }
        self.scaled(self.camera.fx / self.reference_focal_px)
    }

    /// The parameters for a frame `width` pixels wide: when the sizes are given at
    /// `reference_width_px`, scaled by `width / reference_width_px`; else as they are.
    pub fn for_width(&self, width: usize) -> Params {
        if self.reference_width_px > 0.0 {
            self.scaled(width as f64 / self.reference_width_px)
        } else {
            self.clone()
        }
    }

    /// Every pixel length scaled by `s` (medians kept odd, nothing below 1 that was not 0) and
    /// every pixel area by `s²`; the identity for `s` = 1.
    ///
    /// ```
    /// use fruitcount_vision::Params;
    /// let p = Params::default().scaled(2.0);
    /// assert_eq!(p.region_dilate_px, 50);
    /// assert_eq!(p.region_median_px, 11); // 10, kept odd
    /// assert_eq!(p.fruit_min_area_px, 400.0);
    /// assert_eq!(Params::default().scaled(1.0), Params::default());
    /// ```
    pub fn scaled(&self, s: f64) -> Params {
        if s == 1.0 {
            return self.clone();
        }
        // At most MAX_SCALED_PX (MAX_SCALED_MEDIAN_PX for medians, whose counts are 16-bit).
        let len = |k: usize| -> usize {
            if k == 0 {
                0
            } else {
                ((k as f64 * s).round() as usize).clamp(1, MAX_SCALED_PX)
            }
        };
        let odd = |k: usize| -> usize {
            let n = len(k).min(MAX_SCALED_MEDIAN_PX);
            if n.is_multiple_of(2) { n + 1 } else { n }
        };
        Params {
            region_dilate_px: len(self.region_dilate_px),
            region_median_px: odd(self.region_median_px),
            propeller_dilate_px: len(self.propeller_dilate_px),
            fruit_median_px: odd(self.fruit_median_px),
            fruit_erode_px: len(self.fruit_erode_px),
            fruit_dilate_px: len(self.fruit_dilate_px),
            support_ring_px: len(self.support_ring_px),
            support_gap_px: len(self.support_gap_px),
            fruit_min_area_px: self.fruit_min_area_px * s * s,
            fruit_min_bbox_px: self.fruit_min_bbox_px * s * s,
            core_min_area_px: ((self.core_min_area_px as f64 * s * s).round() as usize),
            ..self.clone()
        }
    }

    /// The colour range of `fruit`.
    pub fn range_of(&self, fruit: Fruit) -> HsvRange {
        match fruit {
            Fruit::Tomato => self.tomato,
            Fruit::Pepper => self.pepper,
            Fruit::Eggplant => self.eggplant,
        }
    }

    /// The colour range of `fruit`, to change.
    pub fn range_of_mut(&mut self, fruit: Fruit) -> &mut HsvRange {
        match fruit {
            Fruit::Tomato => &mut self.tomato,
            Fruit::Pepper => &mut self.pepper,
            Fruit::Eggplant => &mut self.eggplant,
        }
    }

    /// Every colour range, in the classifier's bit order: white, green, the two propellers,
    /// then the species in [`Fruit::index`] order (what a
    /// [`RangeTable`](crate::hsv::RangeTable) of the detector's classes is compiled from).
    pub fn colour_ranges(&self) -> [HsvRange; 7] {
        [
            self.white,
            self.green,
            self.propeller_red,
            self.propeller_blue,
            self.tomato,
            self.pepper,
            self.eggplant,
        ]
    }
}
