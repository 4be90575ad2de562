//! What the detector takes and gives: the species, the depth view, a frame (colour with optional
//! depth), and the per-frame result.

use crate::error::{Result, VisionError};
use crate::image::{Image, Rect, RgbView};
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
    /// y down, z forward), metres; in a frame without depth, at the plant plane measured from
    /// the cards ([`PlaneSource::Card`]), else None.
    pub position_m: Option<[f64; 3]>,
}

/// How a frame's plant plane was placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneSource {
    /// Measured in the depth image.
    Depth,
    /// Without depth: from the plant cards' apparent width (`card_width_m` over their width in
    /// pixels, times the focal length).
    Card,
    /// Without depth, and no card measured: taken at `reference_depth_m`, where the pixel
    /// thresholds are given.
    Reference,
    /// An open scene ([`Scene::Open`](super::Scene::Open)): no bed region and no plane; the
    /// pixel thresholds hold as given (or per image width).
    OpenScene,
}

impl PlaneSource {
    /// What a report says of it.
    pub fn describe(self) -> &'static str {
        match self {
            PlaneSource::Depth => "from depth",
            PlaneSource::Card => "colour only: from the cards' width",
            PlaneSource::Reference => "colour only: assumed at the reference distance",
            PlaneSource::OpenScene => "open scene: no bed region or plane",
        }
    }
}

/// Why a frame gave no fruit before its fruit were looked for: the count is 0 for a known
/// reason, not by a guess.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EmptyReason {
    /// No white plant card and no leaves in view: there is no bed to count.
    NoPlantInView,
    /// The depth image shows no plant plane nearer than `plane_max_depth_m`.
    NoPlaneInDepth,
    /// Every plant region is smaller than `region_min_area_m2` at the plane's distance.
    RegionsTooSmall,
}

impl EmptyReason {
    /// What a report says of it.
    pub fn describe(self) -> &'static str {
        match self {
            EmptyReason::NoPlantInView => "no plant card or leaves in view",
            EmptyReason::NoPlaneInDepth => "no plant plane within reach in the depth image",
            EmptyReason::RegionsTooSmall => "every plant region is too small to be a bed",
        }
    }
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
    /// Where the plant plane's distance came from (None: no plant plane was found).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane_source: Option<PlaneSource>,
    /// The gains (RGB) the colour-constancy step applied to the frame, when it corrected it
    /// (see [`Params::colour_constancy`](super::Params::colour_constancy)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub white_gains: Option<[f32; 3]>,
    /// Why no fruit were looked for, when the frame shows no bed to count in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub empty_reason: Option<EmptyReason>,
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

/// One frame to detect in: a colour image and, when the camera has one, its registered depth.
///
/// Building it checks that the images are not empty and have the same size, so that every
/// detector can rely on it.
///
/// ```
/// use fruitcount_vision::{DepthView, Frame, RgbView};
/// let (rgb, depth) = (vec![0u8; 4 * 3 * 3], vec![f32::NAN; 4 * 3]);
/// let rgb = RgbView::new(4, 3, &rgb)?;
/// let frame = Frame::new(rgb, Some(DepthView::new(4, 3, &depth)?))?;
/// assert!(frame.depth().is_some());
/// // Without depth:
/// assert!(Frame::new(rgb, None)?.depth().is_none());
/// // Of different sizes:
/// assert!(Frame::new(rgb, Some(DepthView::new(3, 4, &depth)?)).is_err());
/// # Ok::<(), fruitcount_vision::VisionError>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    rgb: RgbView<'a>,
    depth: Option<DepthView<'a>>,
}

impl<'a> Frame<'a> {
    /// A frame of `rgb` and, if given, `depth` (metres along the optical axis).
    ///
    /// # Errors
    /// [`VisionError::Empty`] for an image without pixels, [`VisionError::SizeMismatch`] when
    /// the depth image's size differs from the colour image's.
    pub fn new(rgb: RgbView<'a>, depth: Option<DepthView<'a>>) -> Result<Self> {
        let (w, h) = (rgb.width(), rgb.height());
        if w == 0 || h == 0 {
            return Err(VisionError::Empty {
                name: "rgb",
                width: w,
                height: h,
            });
        }
        if let Some(d) = &depth
            && (d.width() != w || d.height() != h)
        {
            return Err(VisionError::SizeMismatch {
                name: "depth",
                width: w,
                height: h,
                actual_w: d.width(),
                actual_h: d.height(),
            });
        }
        Ok(Self { rgb, depth })
    }

    /// The colour image.
    pub fn rgb(&self) -> &RgbView<'a> {
        &self.rgb
    }

    /// The depth image, if the frame has one.
    pub fn depth(&self) -> Option<&DepthView<'a>> {
        self.depth.as_ref()
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.rgb.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.rgb.height()
    }
}
