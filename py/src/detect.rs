//! The detector from Python: `count_fruits`, `count_fruits_batch`, `default_params`, and the
//! classes of their results.

use crate::arrays::{
    DepthArray, DepthIn, RgbIn, as_list, check_sizes, depth_array, depth_in, rgb_array, rgb_in,
    type_name,
};
use crate::error::{Result, prefixed};
use fruitcount::count::ParamsSource;
use fruitcount::vision::{
    self, ChannelOrder, DepthView, Detector, EmptyReason, Frame, FrameCount, Fruit, Params,
    PlaneSource, RgbView, simd,
};
use numpy::PyReadonlyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rayon::prelude::*;

// py-doc: Detection
/// One detected fruit: its species, where it is in the image, and where in front of the
/// camera.
#[pyclass(frozen, get_all, module = "fruitcount")]
#[derive(Clone)]
pub(crate) struct Detection {
    // py-doc: Detection.species
    /// ``"tomato"``, ``"pepper"`` or ``"eggplant"``.
    species: String,
    // py-doc: Detection.center_px
    /// Pixel centroid (u, v), image index coordinates.
    center_px: (f64, f64),
    // py-doc: Detection.area_px
    /// Number of pixels.
    area_px: usize,
    // py-doc: Detection.bbox
    /// (x0, y0, x1, y1), half-open.
    bbox: (usize, usize, usize, usize),
    // py-doc: Detection.depth_m
    /// Median depth of the fruit's pixels with a return, metres (None without depth).
    depth_m: Option<f32>,
    // py-doc: Detection.position_m
    /// The centroid back-projected at the median depth, in the camera's optical frame
    /// (x right, y down, z forward), metres.
    position_m: Option<(f64, f64, f64)>,
}

#[pymethods]
impl Detection {
    fn __repr__(&self) -> String {
        let depth = self
            .depth_m
            .map_or("None".to_string(), |d| format!("{d:.3}"));
        format!(
            "Detection(species='{}', center_px=({:.1}, {:.1}), area_px={}, depth_m={depth})",
            self.species, self.center_px.0, self.center_px.1, self.area_px
        )
    }
}

// py-doc: FrameResult
/// The fruit counted in one frame.
#[pyclass(frozen, module = "fruitcount")]
pub(crate) struct FrameResult {
    counts: Vec<(&'static str, usize)>,
    fruits: Vec<Detection>,
    plane_depth_m: Option<f32>,
    plane_source: Option<&'static str>,
    white_gains: Option<(f32, f32, f32)>,
    empty_reason: Option<&'static str>,
}

#[pymethods]
impl FrameResult {
    // py-doc: FrameResult.counts
    /// Fruit per species (only the species counted).
    #[getter]
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.counts {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    // py-doc: FrameResult.fruits
    /// Every detection, by species then raster order.
    #[getter]
    fn fruits(&self) -> Vec<Detection> {
        self.fruits.clone()
    }

    // py-doc: FrameResult.total
    /// Sum of the counts.
    #[getter]
    fn total(&self) -> usize {
        self.counts.iter().map(|(_, n)| n).sum()
    }

    // py-doc: FrameResult.plane_depth_m
    /// Depth of the nearest plant plane, metres (without depth: from the cards' width); None
    /// when the frame shows no plant within ``plane_max_depth_m``, or has neither depth nor a
    /// card to measure.
    #[getter]
    fn plane_depth_m(&self) -> Option<f32> {
        self.plane_depth_m
    }

    // py-doc: FrameResult.plane_source
    /// Where the plant plane came from: ``"depth"`` (measured), ``"card"`` (no depth: from the
    /// plant cards' apparent width), ``"reference"`` (no depth and no card seen: taken at
    /// ``reference_depth_m``), ``"open_scene"`` (``scene = "open"``: no bed region or plane),
    /// or None when a frame with depth shows no plant plane.
    #[getter]
    fn plane_source(&self) -> Option<&'static str> {
        self.plane_source
    }

    // py-doc: FrameResult.white_gains
    /// The per-channel gains (red, green, blue) the colour constancy applied to the frame, or
    /// None when it left the frame as it was.
    #[getter]
    fn white_gains(&self) -> Option<(f32, f32, f32)> {
        self.white_gains
    }

    // py-doc: FrameResult.empty_reason
    /// Why the frame gave no fruit before any was looked for: ``"no_plant_in_view"`` (no plant
    /// card or leaves), ``"no_plane_in_depth"`` or ``"regions_too_small"``; None otherwise.
    #[getter]
    fn empty_reason(&self) -> Option<&'static str> {
        self.empty_reason
    }

    fn __repr__(&self) -> String {
        let counts: Vec<String> = self
            .counts
            .iter()
            .map(|(k, v)| format!("'{k}': {v}"))
            .collect();
        format!(
            "FrameResult(counts={{{}}}, total={})",
            counts.join(", "),
            self.total()
        )
    }
}

fn frame_result(r: FrameCount, species: &[Fruit]) -> FrameResult {
    FrameResult {
        counts: species.iter().map(|f| (f.name(), r.count(*f))).collect(),
        fruits: r
            .fruits
            .into_iter()
            .map(|d| Detection {
                species: d.fruit.name().to_string(),
                center_px: (d.center_px[0], d.center_px[1]),
                area_px: d.area_px,
                bbox: (d.bbox.x0, d.bbox.y0, d.bbox.x1, d.bbox.y1),
                depth_m: d.depth_m,
                position_m: d.position_m.map(|p| (p[0], p[1], p[2])),
            })
            .collect(),
        plane_depth_m: r.plane_depth_m,
        plane_source: r.plane_source.map(|s| match s {
            PlaneSource::Depth => "depth",
            PlaneSource::Card => "card",
            PlaneSource::Reference => "reference",
            PlaneSource::OpenScene => "open_scene",
        }),
        empty_reason: r.empty_reason.map(|e| match e {
            EmptyReason::NoPlantInView => "no_plant_in_view",
            EmptyReason::NoPlaneInDepth => "no_plane_in_depth",
            EmptyReason::RegionsTooSmall => "regions_too_small",
        }),
        white_gains: r.white_gains.map(|g| (g[0], g[1], g[2])),
    }
}

/// `fruit=`: None for all three species, else one.
pub(crate) fn parse_species(fruit: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Fruit>> {
    let Some(obj) = fruit.filter(|o| !o.is_none()) else {
        return Ok(Fruit::ALL.to_vec());
    };
    let s = obj.cast::<PyString>().map_err(|_| {
        PyTypeError::new_err(format!(
            "fruit: expected None or a str (tomato, pepper, eggplant), got {}",
            type_name(obj)
        ))
    })?;
    let f =
        fruitcount::request::parse_fruit(Some(s.to_str()?)).map_err(crate::error::Error::from)?;
    Ok(f.into_iter().collect())
}

/// `params=`: None, a dict of fields over the defaults, or the path of a TOML file.
pub(crate) fn params_source(params: Option<&Bound<'_, PyAny>>) -> PyResult<ParamsSource> {
    let Some(obj) = params.filter(|o| !o.is_none()) else {
        return Ok(ParamsSource::Default);
    };
    let py = obj.py();
    if obj.is_instance_of::<PyDict>() {
        let json = py.import("json")?.call_method1("dumps", (obj,))?;
        let over: serde_json::Value = serde_json::from_str(json.cast::<PyString>()?.to_str()?)
            .map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
        let p = fruitcount::count::params_over_defaults(over)
            .map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
        return Ok(ParamsSource::Given(Box::new(p)));
    }
    let os = py.import("os")?;
    if obj.is_instance_of::<PyString>() || obj.is_instance(&os.getattr("PathLike")?)? {
        let path: std::path::PathBuf = os.call_method1("fspath", (obj,))?.extract()?;
        return Ok(ParamsSource::File(path));
    }
    Err(PyTypeError::new_err(format!(
        "params: expected None, a dict of detector parameters or the path of a TOML file, got {}",
        type_name(obj)
    )))
}

/// The detector of `params=`: one of the last few built (a detector compiles its colour tables
/// over its first frames, so a stream of calls with the same parameters must share one).
fn detector_for(params: Option<&Bound<'_, PyAny>>) -> PyResult<Detector> {
    use std::sync::Mutex;
    static RECENT: Mutex<Vec<Detector>> = Mutex::new(Vec::new());
    const KEEP: usize = 4;
    let wanted = params_source(params)?
        .params()
        .map_err(|e| prefixed("params", e))?;
    let mut recent = RECENT
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(i) = recent.iter().position(|d| *d.params() == wanted) {
        let d = recent.remove(i);
        recent.push(d.clone());
        return Ok(d);
    }
    let d = Detector::new(wanted).map_err(|e| prefixed("params", e.into()))?;
    if recent.len() >= KEEP {
        recent.remove(0);
    }
    recent.push(d.clone());
    Ok(d)
}

fn run(
    rgb: &RgbIn<'_>,
    depth: Option<&DepthIn<'_>>,
    detector: &Detector,
    species: &[Fruit],
    bgr: bool,
) -> vision::Result<FrameCount> {
    let order = if bgr {
        ChannelOrder::Bgr
    } else {
        ChannelOrder::Rgb
    };
    let view = RgbView::new(rgb.width, rgb.height, &rgb.data)?.with_order(order);
    let dview = depth
        .map(|d| DepthView::new(d.width, d.height, &d.data))
        .transpose()?;
    detector.count_species(&Frame::new(view, dview)?, species)
}

/// `depth=`: an array, or None for a colour-only frame.
fn optional_depth<'py>(depth: Option<&Bound<'py, PyAny>>) -> PyResult<Option<DepthArray<'py>>> {
    depth.filter(|d| !d.is_none()).map(depth_array).transpose()
}

// py-doc: count_fruits
/// Count the fruit of the plant bed nearest to the camera in one frame.
///
/// Args:
///     rgb: ``(H, W, 3) uint8``, C- or non-contiguous; red, green, blue (``bgr=True`` for
///         OpenCV's channel order).
///     depth: ``(H, W)`` depth along the optical axis, registered to ``rgb``: float32 or
///         float64 metres with NaN (or 0) for no return, or uint16 millimetres with 0 for no
///         return (ROS ``16UC1``). None for a colour-only camera: the plant plane is then
///         taken at the detector's ``reference_depth_m`` and the detections have no depth.
///     fruit: count only this species (case-insensitive); None counts all three.
///     params: detector parameters: a dict of fields to override (see ``default_params()``;
///         nested ranges merge field by field), or the path of a TOML file like
///         ``data/detector.toml``.
///     bgr: the colour channels are blue, green, red.
///
/// Returns:
///     A ``FrameResult``: ``counts`` per species, every detection, the plant plane's depth.
///
/// Raises:
///     TypeError: an argument of the wrong type or dtype.
///     ValueError: wrong shapes, sizes that differ, an empty image, an unknown fruit or an
///         invalid parameter.
///     FileNotFoundError: a ``params`` file that does not exist.
///
/// The GIL is released while the detector runs.
///
/// Example:
///     >>> view = fruitcount.render_bed(14, "west", scenario="eval_4")
///     >>> fruitcount.count_fruits(view.rgb, view.depth).counts
///     {'tomato': 0, 'pepper': 2, 'eggplant': 2}
#[pyfunction]
#[pyo3(signature = (rgb, depth=None, *, fruit=None, params=None, bgr=false))]
pub(crate) fn count_fruits(
    py: Python<'_>,
    rgb: &Bound<'_, PyAny>,
    depth: Option<&Bound<'_, PyAny>>,
    fruit: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'_, PyAny>>,
    bgr: bool,
) -> Result<FrameResult> {
    let species = parse_species(fruit)?;
    let detector = detector_for(params)?;
    let rgb_a = rgb_array(rgb)?;
    let depth_a = optional_depth(depth)?;
    let (rgb, depth) = (rgb_in(&rgb_a), depth_a.as_ref().map(depth_in));
    check_sizes(&rgb, depth.as_ref())?;
    let result = py.detach(|| run(&rgb, depth.as_ref(), &detector, &species, bgr))?;
    Ok(frame_result(result, &species))
}

// py-doc: count_fruits_batch
/// ``count_fruits`` over many frames, spread over all cores (GIL released).
///
/// Args:
///     rgbs: the colour images, as for ``count_fruits``.
///     depths: one depth image per colour image (None for a colour-only frame).
///     fruit: count only this species; None counts all three.
///     params: detector parameters, as for ``count_fruits``.
///     bgr: the colour channels are blue, green, red.
///
/// Returns:
///     One ``FrameResult`` per frame, in input order.
///
/// Raises:
///     TypeError, ValueError: as ``count_fruits``, the message naming the frame's index.
#[pyfunction]
#[pyo3(signature = (rgbs, depths, *, fruit=None, params=None, bgr=false))]
pub(crate) fn count_fruits_batch(
    py: Python<'_>,
    rgbs: &Bound<'_, PyAny>,
    depths: &Bound<'_, PyAny>,
    fruit: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'_, PyAny>>,
    bgr: bool,
) -> Result<Vec<FrameResult>> {
    let species = parse_species(fruit)?;
    let detector = detector_for(params)?;
    let rgbs = as_list(rgbs, "rgbs")?;
    let depths = as_list(depths, "depths")?;
    if rgbs.len() != depths.len() {
        return Err(PyValueError::new_err(format!(
            "depths: {} depth images for {} colour images",
            depths.len(),
            rgbs.len()
        ))
        .into());
    }
    let prefix = |i: usize| {
        move |e: PyErr| {
            let rebuilt = format!("frame {i}: {}", e.value(py));
            if e.is_instance_of::<PyTypeError>(py) {
                PyTypeError::new_err(rebuilt)
            } else {
                PyValueError::new_err(rebuilt)
            }
        }
    };
    let mut arrays: Vec<(PyReadonlyArrayDyn<'_, u8>, Option<DepthArray<'_>>)> =
        Vec::with_capacity(rgbs.len());
    for (i, (r, d)) in rgbs.iter().zip(&depths).enumerate() {
        arrays.push((
            rgb_array(r).map_err(prefix(i))?,
            optional_depth(Some(d)).map_err(prefix(i))?,
        ));
    }
    let mut frames = Vec::with_capacity(arrays.len());
    for (i, (r, d)) in arrays.iter().enumerate() {
        let (rgb, depth) = (rgb_in(r), d.as_ref().map(depth_in));
        check_sizes(&rgb, depth.as_ref()).map_err(prefix(i))?;
        frames.push((rgb, depth));
    }
    let results: Vec<vision::Result<FrameCount>> = py.detach(|| {
        frames
            .par_iter()
            .map(|(r, d)| run(r, d.as_ref(), &detector, &species, bgr))
            .collect()
    });
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.map(|r| frame_result(r, &species))
                .map_err(|e| prefixed(&format!("frame {i}"), e.into()).into())
        })
        .collect()
}

// py-doc: simd_path
/// The vector instructions the detector's kernels run on in this process.
///
/// ``"avx2"`` on an x86-64 CPU that has AVX2, else ``"portable"`` (plain code for any CPU).
/// The environment variable ``FRUITCOUNT_SIMD=portable``, set before the first frame is
/// counted, forces the portable code. Both give the same results.
///
/// Example:
///     >>> fruitcount.simd_path() in ("avx2", "portable")
///     True
#[pyfunction]
pub(crate) fn simd_path() -> &'static str {
    simd::Isa::active().name()
}

// py-doc: default_params
/// The detector's default parameters, as a dict (the fields of ``data/detector.toml``).
///
/// Example:
///     >>> fruitcount.default_params()["fruit_min_area_px"]
///     100.0
#[pyfunction]
pub(crate) fn default_params(py: Python<'_>) -> Result<Bound<'_, PyAny>> {
    crate::convert::loads(py, &fruitcount::to_json(&Params::default())?)
}
