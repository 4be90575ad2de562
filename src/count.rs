//! Counting fruit in frames from files: the `fruitcount count` command and its JSON report.

use crate::io::{read_depth, read_rgb};
use crate::{Error, Result};
use fruitcount_vision::{
    self as vision, DepthView, Detector, EmptyReason, Frame, FrameCount, Fruit, Params, RgbView,
};
use serde::Serialize;
use std::path::Path;

/// Loads detector parameters from a TOML file, or the defaults when `path` is None.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; [`Error::Vision`] if it does not parse.
pub fn load_params(path: Option<&Path>) -> Result<Params> {
    let Some(path) = path else {
        return Ok(Params::default());
    };
    let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
    Params::from_toml_str(&text).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Where a detector's parameters come from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ParamsSource {
    /// The defaults.
    #[default]
    Default,
    /// A TOML file (absent fields keep their defaults).
    File(std::path::PathBuf),
    /// Given whole (e.g. a Python dict merged over the defaults).
    Given(Box<Params>),
}

impl ParamsSource {
    /// A file if given, else the defaults.
    pub fn file(path: Option<&Path>) -> Self {
        path.map_or(ParamsSource::Default, |p| {
            ParamsSource::File(p.to_path_buf())
        })
    }

    /// The parameters (a file is read and parsed).
    ///
    /// # Errors
    /// As [`load_params`].
    pub fn params(&self) -> Result<Params> {
        match self {
            ParamsSource::Default => Ok(Params::default()),
            ParamsSource::File(path) => load_params(Some(path)),
            ParamsSource::Given(p) => Ok((**p).clone()),
        }
    }

    /// The detector of these parameters.
    ///
    /// # Errors
    /// As [`ParamsSource::params`]; [`Error::Vision`] for invalid parameters.
    pub fn detector(&self) -> Result<Detector> {
        match self {
            ParamsSource::Default => Ok(Detector::default()),
            _ => Ok(Detector::new(self.params()?)?),
        }
    }
}

/// The default parameters with `over` (a JSON object of fields, as a Python dict or a
/// settings' `detector` table gives them) merged over them, field by field; not validated.
///
/// # Errors
/// serde's, for an unknown field or a value of the wrong type.
pub fn params_over_defaults(
    over: serde_json::Value,
) -> std::result::Result<Params, serde_json::Error> {
    let mut value = serde_json::to_value(Params::default())?;
    merge(&mut value, over);
    serde_json::from_value(value)
}

/// Deep-merges `over` into `base` (objects key by key, anything else replaced).
fn merge(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// Counts fruit in one frame given as a colour file and, when the camera has one, a depth
/// file.
///
/// # Errors
/// Unreadable files, unsupported encodings, or colour and depth of different sizes.
pub fn count_files(
    rgb_path: &Path,
    depth_path: Option<&Path>,
    fruit: Option<Fruit>,
    detector: &Detector,
) -> Result<FrameCount> {
    let rgb = read_rgb(rgb_path)?;
    let depth = depth_path.map(read_depth).transpose()?;
    if let (Some(depth), Some(depth_path)) = (&depth, depth_path)
        && (rgb.width, rgb.height) != (depth.width, depth.height)
    {
        return Err(Error::Usage(format!(
            "{} is {}x{} but {} is {}x{}: colour and depth must have the same size",
            rgb_path.display(),
            rgb.width,
            rgb.height,
            depth_path.display(),
            depth.width,
            depth.height
        )));
    }
    let view = RgbView::new(rgb.width, rgb.height, &rgb.rgb)?;
    let dview = depth
        .as_ref()
        .map(|d| DepthView::new(d.width, d.height, &d.depth_m))
        .transpose()?;
    let species: Vec<Fruit> = fruit.map_or(Fruit::ALL.to_vec(), |f| vec![f]);
    Ok(detector.count_species(&Frame::new(view, dview)?, &species)?)
}

/// The JSON report of `fruitcount count --json`.
#[derive(Debug, Serialize)]
pub struct CountReport<'a> {
    /// Fruit per species (only the counted species).
    pub counts: std::collections::BTreeMap<&'static str, usize>,
    /// Sum of `counts`.
    pub total: usize,
    /// Depth of the nearest plant plane, metres.
    pub plane_depth_m: Option<f32>,
    /// Where the plane came from (`depth`, `reference`), when there was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane_source: Option<vision::PlaneSource>,
    /// The gains the colour constancy applied, when it corrected the frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub white_gains: Option<[f32; 3]>,
    /// Why the frame gave no fruit before any was looked for, when it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub empty_reason: Option<EmptyReason>,
    /// Every detection.
    pub fruits: &'a [vision::Detection],
}

impl<'a> CountReport<'a> {
    /// The report of `result`, listing only `fruit` if given.
    pub fn new(result: &'a FrameCount, fruit: Option<Fruit>) -> Self {
        let counts = Fruit::ALL
            .into_iter()
            .filter(|f| fruit.is_none_or(|g| g == *f))
            .map(|f| (f.name(), result.count(f)))
            .collect();
        Self {
            counts,
            total: result.total(),
            plane_depth_m: result.plane_depth_m,
            plane_source: result.plane_source,
            white_gains: result.white_gains,
            empty_reason: result.empty_reason,
            fruits: &result.fruits,
        }
    }
}

/// The text report of `fruitcount count`: the counts of the species counted (`fruit`, or all)
/// and the plane (or that the frame had no depth), then one line per detection.
pub fn text_report(result: &FrameCount, fruit: Option<Fruit>, with_depth: bool) -> String {
    use std::fmt::Write;
    let counts: Vec<String> = Fruit::ALL
        .into_iter()
        .filter(|f| fruit.is_none_or(|g| g == *f))
        .map(|f| format!("{} {}", result.count(f), f.name()))
        .collect();
    let counts = counts.join(", ");
    let mut out = match (result.empty_reason, result.plane_depth_m, with_depth) {
        (Some(EmptyReason::NoPlaneInDepth), ..) => format!("{counts} (no plant plane found)\n"),
        (Some(why), ..) => format!("{counts} (nothing to count: {})\n", why.describe()),
        _ if result.plane_source == Some(vision::PlaneSource::OpenScene) => {
            format!("{counts} (open scene)\n")
        }
        _ if result.plane_source == Some(vision::PlaneSource::Card) => {
            let d = result.plane_depth_m.unwrap_or_default();
            format!("{counts} (colour only: plant plane at {d:.2} m from the cards' width)\n")
        }
        (None, Some(d), _) => format!("{counts} (plant plane at {d:.2} m)\n"),
        (None, None, true) => format!("{counts} (no plant plane found)\n"),
        (None, None, false) => format!("{counts} (colour only: no depth)\n"),
    };
    for f in &result.fruits {
        let depth = f
            .depth_m
            .map_or("no depth".to_string(), |d| format!("{d:.2} m"));
        let _ = writeln!(
            out,
            "  {:<8} at ({:6.1}, {:6.1}) px  {:5} px  box {}x{}  {depth}",
            f.fruit.name(),
            f.center_px[0],
            f.center_px[1],
            f.area_px,
            f.bbox.width(),
            f.bbox.height()
        );
    }
    out
}

/// The vision crate's name for a species of the world.
pub fn fruit_of(species: fruitcount_sim::Species) -> Fruit {
    match species {
        fruitcount_sim::Species::Tomato => Fruit::Tomato,
        fruitcount_sim::Species::Pepper => Fruit::Pepper,
        fruitcount_sim::Species::Eggplant => Fruit::Eggplant,
    }
}

/// The detector's camera model for the world's camera.
pub fn intrinsics_of(k: &fruitcount_sim::Intrinsics) -> vision::Intrinsics {
    vision::Intrinsics {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
    }
}

/// A rendered frame as the detector's input.
///
/// # Errors
/// None for a frame of the renderer (its buffers always match its size).
pub fn frame_of(frame: &fruitcount_sim::Frame) -> Result<Frame<'_>> {
    let rgb = RgbView::new(frame.width, frame.height, &frame.rgb)?;
    let depth = DepthView::new(frame.width, frame.height, &frame.depth)?;
    Ok(Frame::new(rgb, Some(depth))?)
}

/// Runs `detector` on a rendered frame, with the frame's own camera.
///
/// # Errors
/// None for a frame of the renderer.
pub fn count_frame(
    frame: &fruitcount_sim::Frame,
    intrinsics: &fruitcount_sim::Intrinsics,
    detector: &Detector,
) -> Result<FrameCount> {
    let detector = detector.with_camera(intrinsics_of(intrinsics));
    Ok(detector.count(&frame_of(frame)?)?)
}
