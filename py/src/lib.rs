//! `fruitcount._fruitcount`: the Python face of fruitcount, a thin layer over the Rust crates.
//!
//! Arrays are checked here (type, dtype, shape) so that every wrong input becomes a
//! `TypeError`/`ValueError` naming the argument; the computation runs with the GIL released.

use fruitcount::count::fruit_of;
use fruitcount::planner;
use fruitcount::sim::camera::{AisleSide, ViewParams};
use fruitcount::sim::{BedId, Camera, RenderOptions};
use fruitcount::view::{self, ViewPose, WorldSource};
use fruitcount::vision::{
    self, ChannelOrder, DepthView, Detector, Frame, FrameCount, Fruit, Params, RgbView,
};
use numpy::{
    IntoPyArray, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use rayon::prelude::*;
use std::borrow::Cow;

/// One detected fruit.
#[pyclass(frozen, get_all, module = "fruitcount")]
#[derive(Clone)]
struct Detection {
    /// "tomato", "pepper" or "eggplant".
    species: String,
    /// Pixel centroid (u, v).
    center_px: (f64, f64),
    /// Number of pixels.
    area_px: usize,
    /// Bounding box (x0, y0, x1, y1), half-open.
    bbox: (usize, usize, usize, usize),
    /// Median depth of its pixels, metres (None without depth).
    depth_m: Option<f32>,
    /// Position in the camera's optical frame (x right, y down, z forward), metres.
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

/// The fruit counted in one frame.
#[pyclass(frozen, module = "fruitcount")]
struct FrameResult {
    counts: Vec<(&'static str, usize)>,
    fruits: Vec<Detection>,
    plane_depth_m: Option<f32>,
}

#[pymethods]
impl FrameResult {
    /// Fruit per species counted (only the species asked for).
    #[getter]
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.counts {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Every detection.
    #[getter]
    fn fruits(&self) -> Vec<Detection> {
        self.fruits.clone()
    }

    /// Sum of the counts.
    #[getter]
    fn total(&self) -> usize {
        self.counts.iter().map(|(_, n)| n).sum()
    }

    /// Depth of the nearest plant plane, metres (None if no plant was found).
    #[getter]
    fn plane_depth_m(&self) -> Option<f32> {
        self.plane_depth_m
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
    }
}

/// A colour image read from numpy: the array's own buffer when it is C-contiguous (no copy),
/// else a packed copy.
struct RgbIn<'a> {
    width: usize,
    height: usize,
    data: Cow<'a, [u8]>,
}

/// A depth image in metres: the array's buffer when it is C-contiguous float32, else a
/// converted copy.
struct DepthIn<'a> {
    width: usize,
    height: usize,
    data: Cow<'a, [f32]>,
}

/// The numpy arrays of one frame, kept borrowed (read-only) while the detector runs.
enum DepthArray<'py> {
    Metres(PyReadonlyArrayDyn<'py, f32>),
    MetresF64(PyReadonlyArrayDyn<'py, f64>),
    Millimetres(PyReadonlyArrayDyn<'py, u16>),
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string())
}

fn as_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    what: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    obj.cast::<PyUntypedArray>().cloned().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name}: expected a numpy.ndarray {what}, got {}",
            type_name(obj)
        ))
    })
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn rgb_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArrayDyn<'py, u8>> {
    let what = "of shape (H, W, 3) and dtype uint8";
    let arr = as_array(obj, "rgb", what)?;
    let shape = arr.shape().to_vec();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(PyValueError::new_err(format!(
            "rgb: expected shape (H, W, 3), got {}",
            shape_text(&shape)
        )));
    }
    let dtype = arr.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<u8>(obj.py())) {
        return Err(PyTypeError::new_err(format!(
            "rgb: expected dtype uint8, got {dtype}"
        )));
    }
    Ok(arr.cast::<PyArrayDyn<u8>>()?.readonly())
}

fn rgb_in<'a>(a: &'a PyReadonlyArrayDyn<'_, u8>) -> RgbIn<'a> {
    let shape = a.shape();
    let (height, width) = (shape[0], shape[1]);
    let data = match a.as_slice().ok().filter(|_| a.is_c_contiguous()) {
        Some(s) => Cow::Borrowed(s),
        // Not C-contiguous (a view, or Fortran order): packed in logical (row-major) order.
        None => Cow::Owned(a.as_array().iter().copied().collect()),
    };
    RgbIn {
        width,
        height,
        data,
    }
}

fn depth_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<DepthArray<'py>> {
    let what = "of shape (H, W) and dtype float32 (metres) or uint16 (millimetres)";
    let arr = as_array(obj, "depth", what)?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "depth: expected shape (H, W), got {}",
            shape_text(&shape)
        )));
    }
    let py = obj.py();
    let dtype = arr.dtype();
    if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        Ok(DepthArray::Metres(
            arr.cast::<PyArrayDyn<f32>>()?.readonly(),
        ))
    } else if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        Ok(DepthArray::MetresF64(
            arr.cast::<PyArrayDyn<f64>>()?.readonly(),
        ))
    } else if dtype.is_equiv_to(&numpy::dtype::<u16>(py)) {
        Ok(DepthArray::Millimetres(
            arr.cast::<PyArrayDyn<u16>>()?.readonly(),
        ))
    } else {
        Err(PyTypeError::new_err(format!(
            "depth: expected dtype float32 (metres, NaN = no return) or uint16 (millimetres, 0 = no return), got {dtype}"
        )))
    }
}

fn depth_in<'a>(a: &'a DepthArray<'_>) -> DepthIn<'a> {
    let (shape, data) = match a {
        DepthArray::Metres(a) => (
            a.shape().to_vec(),
            match a.as_slice().ok().filter(|_| a.is_c_contiguous()) {
                Some(s) => Cow::Borrowed(s),
                None => Cow::Owned(a.as_array().iter().copied().collect()),
            },
        ),
        DepthArray::MetresF64(a) => (
            a.shape().to_vec(),
            Cow::Owned(a.as_array().iter().map(|&d| d as f32).collect()),
        ),
        // The ROS 16UC1 convention: millimetres, 0 = no return.
        DepthArray::Millimetres(a) => (
            a.shape().to_vec(),
            Cow::Owned(
                a.as_array()
                    .iter()
                    .map(|&mm| {
                        if mm == 0 {
                            f32::NAN
                        } else {
                            f32::from(mm) / 1000.0
                        }
                    })
                    .collect(),
            ),
        ),
    };
    DepthIn {
        width: shape[1],
        height: shape[0],
        data,
    }
}

fn parse_species(fruit: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Fruit>> {
    let Some(obj) = fruit.filter(|o| !o.is_none()) else {
        return Ok(Fruit::ALL.to_vec());
    };
    let s = obj.cast::<PyString>().map_err(|_| {
        PyTypeError::new_err(format!(
            "fruit: expected None or a str (tomato, pepper, eggplant), got {}",
            type_name(obj)
        ))
    })?;
    let name = s.to_str()?;
    let f: Fruit = name
        .parse()
        .map_err(|e: vision::VisionError| PyValueError::new_err(format!("fruit: {e}")))?;
    Ok(vec![f])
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

/// The detector of `params`: one of the last few built (a detector compiles its colour tables
/// over its first frames, so a stream of calls with the same parameters must share one).
fn detector_for(params: Params) -> PyResult<Detector> {
    use std::sync::Mutex;
    static RECENT: Mutex<Vec<Detector>> = Mutex::new(Vec::new());
    const KEEP: usize = 4;
    let mut recent = RECENT
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(i) = recent.iter().position(|d| *d.params() == params) {
        let d = recent.remove(i);
        recent.push(d.clone());
        return Ok(d);
    }
    let d = Detector::new(params).map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
    if recent.len() >= KEEP {
        recent.remove(0);
    }
    recent.push(d.clone());
    Ok(d)
}

fn parse_params(params: Option<&Bound<'_, PyAny>>) -> PyResult<Detector> {
    let Some(obj) = params.filter(|o| !o.is_none()) else {
        return detector_for(Params::default());
    };
    let py = obj.py();
    if obj.is_instance_of::<PyDict>() {
        let json = py.import("json")?.call_method1("dumps", (obj,))?;
        let over: serde_json::Value = serde_json::from_str(json.cast::<PyString>()?.to_str()?)
            .map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
        let mut value = serde_json::to_value(Params::default())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        merge(&mut value, over);
        let p: Params = serde_json::from_value(value)
            .map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
        return detector_for(p);
    }
    let os = py.import("os")?;
    if obj.is_instance_of::<PyString>() || obj.is_instance(&os.getattr("PathLike")?)? {
        let path: String = os.call_method1("fspath", (obj,))?.extract()?;
        let p = fruitcount::count::load_params(Some(std::path::Path::new(&path)))
            .map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
        return detector_for(p);
    }
    Err(PyTypeError::new_err(format!(
        "params: expected None, a dict of detector parameters or the path of a TOML file, got {}",
        type_name(obj)
    )))
}

fn check_sizes(rgb: &RgbIn<'_>, depth: &DepthIn<'_>) -> PyResult<()> {
    if rgb.width == 0 || rgb.height == 0 {
        return Err(PyValueError::new_err(format!(
            "rgb: the image is empty ({}x{})",
            rgb.width, rgb.height
        )));
    }
    if (rgb.height, rgb.width) != (depth.height, depth.width) {
        return Err(PyValueError::new_err(format!(
            "depth: shape ({}, {}) does not match rgb's ({}, {})",
            depth.height, depth.width, rgb.height, rgb.width
        )));
    }
    Ok(())
}

fn run(
    rgb: &RgbIn<'_>,
    depth: &DepthIn<'_>,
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
    let dview = DepthView::new(depth.width, depth.height, &depth.data)?;
    detector.count_species(&Frame::new(view, Some(dview))?, species)
}

/// Counts fruit in one RGB-D frame. See the type stub for the full description.
#[pyfunction]
#[pyo3(signature = (rgb, depth, *, fruit=None, params=None, bgr=false))]
fn count_fruits(
    py: Python<'_>,
    rgb: &Bound<'_, PyAny>,
    depth: &Bound<'_, PyAny>,
    fruit: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'_, PyAny>>,
    bgr: bool,
) -> PyResult<FrameResult> {
    let species = parse_species(fruit)?;
    let params = parse_params(params)?;
    let rgb_a = rgb_array(rgb)?;
    let depth_a = depth_array(depth)?;
    let (rgb, depth) = (rgb_in(&rgb_a), depth_in(&depth_a));
    check_sizes(&rgb, &depth)?;
    let result = py
        .detach(|| run(&rgb, &depth, &params, &species, bgr))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(frame_result(result, &species))
}

/// Counts fruit in many frames, spread over all cores. See the type stub.
#[pyfunction]
#[pyo3(signature = (rgbs, depths, *, fruit=None, params=None, bgr=false))]
fn count_fruits_batch(
    py: Python<'_>,
    rgbs: &Bound<'_, PyAny>,
    depths: &Bound<'_, PyAny>,
    fruit: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'_, PyAny>>,
    bgr: bool,
) -> PyResult<Vec<FrameResult>> {
    let species = parse_species(fruit)?;
    let params = parse_params(params)?;
    let rgbs = as_list(rgbs, "rgbs")?;
    let depths = as_list(depths, "depths")?;
    if rgbs.len() != depths.len() {
        return Err(PyValueError::new_err(format!(
            "depths: {} depth images for {} colour images",
            depths.len(),
            rgbs.len()
        )));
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
    let mut arrays = Vec::with_capacity(rgbs.len());
    for (i, (r, d)) in rgbs.iter().zip(&depths).enumerate() {
        arrays.push((
            rgb_array(r).map_err(prefix(i))?,
            depth_array(d).map_err(prefix(i))?,
        ));
    }
    let mut frames = Vec::with_capacity(arrays.len());
    for (i, (r, d)) in arrays.iter().enumerate() {
        let (rgb, depth) = (rgb_in(r), depth_in(d));
        check_sizes(&rgb, &depth).map_err(prefix(i))?;
        frames.push((rgb, depth));
    }
    let results: Vec<vision::Result<FrameCount>> = py.detach(|| {
        frames
            .par_iter()
            .map(|(r, d)| run(r, d, &params, &species, bgr))
            .collect()
    });
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.map(|r| frame_result(r, &species))
                .map_err(|e| PyValueError::new_err(format!("frame {i}: {e}")))
        })
        .collect()
}

fn as_list<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a sequence of arrays, got str"
        )));
    }
    obj.try_iter()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{name}: expected a sequence of arrays, got {}",
                type_name(obj)
            ))
        })?
        .collect()
}

/// The detector's default parameters, as a dict (the same fields as data/detector.toml).
#[pyfunction]
fn default_params(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let text = serde_json::to_string(&Params::default())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A frame rendered by the project's simulator, with its ground truth.
#[pyclass(frozen, module = "fruitcount")]
struct RenderedView {
    rgb: Py<PyAny>,
    depth: Py<PyAny>,
    truth: Py<PyAny>,
    bed_truth: Vec<(&'static str, usize)>,
    pose: ([f64; 3], [f64; 3]),
}

#[pymethods]
impl RenderedView {
    /// The UAV body pose of the view: ((x, y, z) metres, (roll, pitch, yaw) radians, ZYX).
    #[getter]
    fn pose(&self) -> ([f64; 3], [f64; 3]) {
        self.pose
    }

    /// Colour, (480, 640, 3) uint8.
    #[getter]
    fn rgb(&self, py: Python<'_>) -> Py<PyAny> {
        self.rgb.clone_ref(py)
    }

    /// Depth, (480, 640) float32 metres, NaN = no return.
    #[getter]
    fn depth(&self, py: Python<'_>) -> Py<PyAny> {
        self.depth.clone_ref(py)
    }

    /// What the frame shows: every visible fruit (id, species, bed, pixels, box, depth, world
    /// position) and pixel counts per kind of surface, as `fruitcount render --truth` writes.
    #[getter]
    fn truth(&self, py: Python<'_>) -> Py<PyAny> {
        self.truth.clone_ref(py)
    }

    /// Visible fruit of the viewed bed per species.
    #[getter]
    fn bed_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.bed_truth {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
}

/// Renders the standard view of one side of a bed. See the type stub.
#[pyfunction]
#[pyo3(signature = (bed, side, *, scenario=None, seed=None, procedural=false, standoff_m=3.0, height_m=0.7, noise_seed=0, noise=true, propellers=true))]
fn render_bed(
    py: Python<'_>,
    bed: i64,
    side: &str,
    scenario: Option<String>,
    seed: Option<u64>,
    procedural: bool,
    standoff_m: f64,
    height_m: f64,
    noise_seed: u64,
    noise: bool,
    propellers: bool,
) -> PyResult<RenderedView> {
    let source = match (scenario, seed) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("give scenario or seed, not both")),
        (Some(s), None) => WorldSource::Scenario(s),
        (None, Some(s)) if procedural => WorldSource::Procedural(s),
        (None, Some(s)) => WorldSource::Random(s),
        (None, None) => WorldSource::Scenario("default".into()),
    };
    let bed_id = BedId::new(bed).map_err(|e| PyValueError::new_err(format!("bed: {e}")))?;
    let side: AisleSide = side
        .parse()
        .map_err(|e| PyValueError::new_err(format!("side: {e}")))?;
    if !(standoff_m.is_finite() && standoff_m > 0.0 && height_m.is_finite()) {
        return Err(PyValueError::new_err(
            "standoff_m must be positive and height_m finite",
        ));
    }
    let pose = ViewPose::Bed {
        bed: bed_id,
        side,
        view: ViewParams {
            standoff_m,
            height_above_plant_m: height_m,
        },
    };
    let options = RenderOptions {
        noise_sigma: if noise {
            RenderOptions::default().noise_sigma
        } else {
            0.0
        },
        seed: noise_seed,
        propellers,
    };
    let v = py
        .detach(|| -> fruitcount::Result<view::View> {
            let world = source.build()?;
            view::render_view(&world, &Camera::default(), &pose, &options)
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let f = &v.frame;
    let rgb = numpy::ndarray::Array3::from_shape_vec((f.height, f.width, 3), f.rgb.clone())
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .into_pyarray(py);
    let depth = numpy::ndarray::Array2::from_shape_vec((f.height, f.width), f.depth.clone())
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .into_pyarray(py);
    let text = serde_json::to_string(&v.truth).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let truth = py.import("json")?.call_method1("loads", (text,))?;
    let mut bed_truth: Vec<(&'static str, usize)> =
        Fruit::ALL.iter().map(|f| (f.name(), 0)).collect();
    for t in v.truth.fruits.iter().filter(|t| t.bed == bed_id) {
        bed_truth[fruit_of(t.species).index()].1 += 1;
    }
    Ok(RenderedView {
        rgb: rgb.into_any().unbind(),
        depth: depth.into_any().unbind(),
        truth: truth.unbind(),
        bed_truth,
        pose: (
            [v.pose.position.x, v.pose.position.y, v.pose.position.z],
            [v.pose.roll, v.pose.pitch, v.pose.yaw],
        ),
    })
}

fn matrix(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(usize, usize, Vec<f64>)> {
    let arr = as_array(obj, name, "of dtype float64 or an integer type")?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected a 2-D array, got shape {}",
            shape_text(&shape)
        )));
    }
    let py = obj.py();
    let data: Vec<f64> = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (obj, "float64"))?
        .cast::<PyArrayDyn<f64>>()?
        .readonly()
        .as_array()
        .iter()
        .copied()
        .collect();
    Ok((shape[0], shape[1], data))
}

/// The planner's tour over a cost matrix (node 0 is the start). See the type stub.
#[pyfunction]
#[pyo3(signature = (costs, *, seed=0x5eed, exact_max=15))]
fn solve_tsp(
    py: Python<'_>,
    costs: &Bound<'_, PyAny>,
    seed: u64,
    exact_max: usize,
) -> PyResult<(Vec<usize>, f64)> {
    let (n, m, data) = matrix(costs, "costs")?;
    if n != m {
        return Err(PyValueError::new_err(format!(
            "costs: expected a square matrix, got ({n}, {m})"
        )));
    }
    let cm = planner::CostMatrix::new(n, data).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let params = planner::TspParams {
        seed,
        exact_max,
        ..planner::TspParams::default()
    };
    let tour = py
        .detach(|| planner::tsp::solve(&cm, &params))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((tour.order, tour.cost))
}

/// TOPP-RA on the natural cubic spline through `waypoints`. See the type stub.
#[pyfunction]
#[pyo3(signature = (waypoints, velocity, acceleration, *, sample_hz=1000.0))]
fn parametrize_path<'py>(
    py: Python<'py>,
    waypoints: &Bound<'py, PyAny>,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    sample_hz: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (n, d, data) = matrix(waypoints, "waypoints")?;
    let rows: Vec<Vec<f64>> = data.chunks(d.max(1)).take(n).map(<[f64]>::to_vec).collect();
    if !(sample_hz.is_finite() && sample_hz > 0.0) {
        return Err(PyValueError::new_err("sample_hz must be positive"));
    }
    let limits = planner::Limits {
        velocity,
        acceleration,
    };
    let result = py.detach(|| -> planner::Result<_> {
        let spline = planner::CubicSpline::new(&rows)?;
        let started = std::time::Instant::now();
        let prof = planner::parametrize(&spline, &limits, &planner::ToppraParams::default())?;
        let seconds = started.elapsed().as_secs_f64();
        let steps = (prof.duration() * sample_hz).ceil() as usize;
        let (mut p, mut dp, mut ddp) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
        let (mut vel, mut acc) = (Vec::with_capacity(steps + 1), Vec::with_capacity(steps + 1));
        for k in 0..=steps {
            let (s, sd, sdd) = prof.at((k as f64 / sample_hz).min(prof.duration()));
            planner::GeometricPath::eval(&spline, s, &mut p, &mut dp, &mut ddp);
            vel.push((0..d).map(|j| dp[j] * sd).collect::<Vec<f64>>());
            acc.push(
                (0..d)
                    .map(|j| dp[j] * sdd + ddp[j] * sd * sd)
                    .collect::<Vec<f64>>(),
            );
        }
        Ok((prof.duration(), seconds, spline.knots().to_vec(), vel, acc))
    });
    let (duration, seconds, knots, vel, acc) =
        result.map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("duration_s", duration)?;
    out.set_item("compute_s", seconds)?;
    out.set_item("knots", knots)?;
    out.set_item("velocity", vel)?;
    out.set_item("acceleration", acc)?;
    Ok(out)
}

/// Plans a mission in the ICUAS greenhouse; the report of `fruitcount plan --json` plus the cost
/// matrix of its tour (seconds, node 0 the start, then the viewpoints in bed order).
#[pyfunction]
fn plan_mission<'py>(py: Python<'py>, plant: &str, beds: Vec<i64>) -> PyResult<Bound<'py, PyAny>> {
    let text = py
        .detach(|| -> fruitcount::Result<String> {
            let mission = fruitcount::plan::MissionSpec::new(plant, &beds)?;
            let g = fruitcount::sim::Greenhouse::icuas24()?;
            let cam = Camera::default();
            let view = ViewParams::default();
            let plan = fruitcount::plan::plan_mission(
                &g,
                &cam,
                &mission,
                &view,
                &planner::PlanParams::default(),
            )?;
            // The matrix the tour was solved on (not computed a second time).
            let costs = fruitcount::plan::cost_rows(&plan.costs);
            let mut v = serde_json::to_value(fruitcount::plan::PlanReport::new(&mission, &plan))
                .map_err(|e| fruitcount::Error::Usage(e.to_string()))?;
            v["costs"] = serde_json::json!(costs);
            serde_json::to_string(&v).map_err(|e| fruitcount::Error::Usage(e.to_string()))
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A mission flown in the simulator: the report of `fruitcount mission --json` as attributes,
/// and the 50 Hz flight trace.
#[pyclass(frozen, module = "fruitcount")]
struct MissionResult {
    report: fruitcount::mission::MissionReport,
    json: String,
    trace: Vec<f64>,
    trace_rows: usize,
}

fn loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))
}

#[pymethods]
impl MissionResult {
    /// The species counted (`"Tomato"`).
    #[getter]
    fn plant(&self) -> &'static str {
        self.report.plant
    }
    /// The beds, ascending.
    #[getter]
    fn beds(&self) -> Vec<u32> {
        // As ints: a Vec<u8> would become bytes.
        self.report.beds.iter().map(|&b| u32::from(b)).collect()
    }
    /// The world flown in (`"scenario eval_4"`, `"random seed 3"`).
    #[getter]
    fn world(&self) -> String {
        self.report.world.clone()
    }
    /// Fruit counted.
    #[getter]
    fn count(&self) -> usize {
        self.report.count
    }
    /// True fruit.
    #[getter]
    fn truth(&self) -> usize {
        self.report.truth
    }
    /// Per bed: `bed`, `count`, `truth`, `west`, `east`, `merged`.
    #[getter]
    fn per_bed<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        loads(py, &to_json(&self.report.per_bed)?)
    }
    /// Mission time, seconds (start to return, measured by the referee).
    #[getter]
    fn time_s(&self) -> f64 {
        self.report.time_s
    }
    /// Path length flown, metres.
    #[getter]
    fn distance_m(&self) -> f64 {
        self.report.distance_m
    }
    /// Number of collision events.
    #[getter]
    fn collisions(&self) -> usize {
        self.report.collisions
    }
    /// Why the run is void, or None.
    #[getter]
    fn void(&self) -> Option<String> {
        self.report.void.clone()
    }
    /// The score terms: `fruit`, `time`, `distance`, `collision`, `total`.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        loads(py, &to_json(&self.report.points)?)
    }
    /// The flight at 50 Hz, (N, 14) float64; the columns are `trace_columns`.
    #[getter]
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let a = self.trace.clone().into_pyarray(py);
        Ok(
            a.reshape([self.trace_rows, fruitcount::mission::TRACE_COLUMNS.len()])?
                .into_any(),
        )
    }
    /// The names of the trace's columns.
    #[getter]
    fn trace_columns(&self) -> Vec<&'static str> {
        fruitcount::mission::TRACE_COLUMNS.to_vec()
    }
    /// The whole report as a dict (what `fruitcount mission --json` prints).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        loads(py, &self.json)
    }
    fn __repr__(&self) -> String {
        let r = &self.report;
        format!(
            "MissionResult({} {:?}: counted {} of {}, {:.1} s, {:.1} m, {} collisions, total {:.2})",
            r.plant, r.beds, r.count, r.truth, r.time_s, r.distance_m, r.collisions, r.points.total
        )
    }
}

/// Flies a whole mission in the simulator. See the type stub.
#[pyfunction]
#[pyo3(signature = (mission, *, seed = 0, scenario = None, procedural = false, wind_n = 0.0, odometry_noise_m = 0.0, strategy = "default", record = None))]
fn run_mission(
    py: Python<'_>,
    mission: &str,
    seed: u64,
    scenario: Option<String>,
    procedural: bool,
    wind_n: f64,
    odometry_noise_m: f64,
    strategy: &str,
    record: Option<std::path::PathBuf>,
) -> PyResult<MissionResult> {
    let strategy: fruitcount::eval::Strategy = strategy
        .parse()
        .map_err(|e: fruitcount::Error| PyValueError::new_err(e.to_string()))?;
    use fruitcount::mission::MissionOptions;
    for (name, v) in [("wind_n", wind_n), ("odometry_noise_m", odometry_noise_m)] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{name} must be a finite value >= 0, not {v}"
            )));
        }
    }
    py.detach(move || -> fruitcount::Result<MissionResult> {
        let spec = fruitcount::plan::MissionSpec::parse(mission)?;
        let mut options = MissionOptions::of_choices(
            scenario.as_deref(),
            procedural,
            seed,
            wind_n,
            odometry_noise_m,
        );
        strategy.apply(&mut options);
        if let Some(path) = &record {
            fruitcount::io::check_parent_dir(path)?;
            options.keep_images = true;
        }
        let m = fruitcount::mission::run_mission(&spec, &options)?;
        if let Some(path) = &record {
            fruitcount::record::record(&m, path)?;
        }
        let json = serde_json::to_string(&m.report)
            .map_err(|e| fruitcount::Error::Usage(e.to_string()))?;
        let trace: Vec<f64> = fruitcount::mission::trace_rows(&m.flight)
            .into_iter()
            .flatten()
            .collect();
        Ok(MissionResult {
            trace_rows: m.flight.trace.len(),
            report: m.report,
            json,
            trace,
        })
    })
    .map_err(py_err)
}

/// Flies missions 0..n of the paper's scheduler for `seed` in parallel. See the type stub.
#[pyfunction]
#[pyo3(signature = (n, *, seed = 0, strategy = "default", jobs = None))]
fn evaluate<'py>(
    py: Python<'py>,
    n: u64,
    seed: u64,
    strategy: &str,
    jobs: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    use fruitcount::eval::{self, EvalSpec, Strategy, Summary};
    if n == 0 {
        return Err(PyValueError::new_err("n must be at least 1"));
    }
    if jobs == Some(0) {
        return Err(PyValueError::new_err("jobs must be at least 1"));
    }
    let strategy: Strategy = strategy
        .parse()
        .map_err(|e: fruitcount::Error| PyValueError::new_err(e.to_string()))?;
    let text = py
        .detach(move || -> fruitcount::Result<String> {
            let spec = EvalSpec {
                missions: n,
                seed,
                strategy,
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(jobs.unwrap_or(0))
                .build()
                .map_err(|e| fruitcount::Error::Usage(e.to_string()))?;
            let mut lines: Vec<(u64, String)> = Vec::new();
            let mut records = Vec::new();
            pool.install(|| {
                eval::run(&spec, &[], &mut |line: &str, r: &eval::Record| {
                    lines.push((r.index, line.to_string()));
                    records.push(r.clone());
                    Ok(())
                })
            })?;
            lines.sort_by_key(|l| l.0);
            let summary = serde_json::to_string(&Summary::of(&records)?)
                .map_err(|e| fruitcount::Error::Usage(e.to_string()))?;
            let all: Vec<&str> = lines.iter().map(|l| l.1.as_str()).collect();
            Ok(format!(
                "{{\"summary\":{summary},\"records\":[{}]}}",
                all.join(",")
            ))
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    loads(py, &text)
}

/// A library error as the Python exception a user expects: FileNotFoundError for a missing
/// file, OSError for other I/O failures, ValueError for everything else.
fn py_err(e: fruitcount::Error) -> PyErr {
    use fruitcount::ros::BagError;
    let io = match &e {
        fruitcount::Error::Io { source, .. }
        | fruitcount::Error::Bag(BagError::Io { source, .. }) => Some(source.kind()),
        _ => None,
    };
    match io {
        Some(std::io::ErrorKind::NotFound) => {
            pyo3::exceptions::PyFileNotFoundError::new_err(e.to_string())
        }
        Some(_) => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        None => PyValueError::new_err(e.to_string()),
    }
}

/// Counts fruit in a ROS 2 recording (MCAP). See the type stub.
#[pyfunction]
#[pyo3(signature = (path, *, rgb_topic = None, depth_topic = None, odom_topic = None, fruit = None, pair_tolerance_s = 0.02, partial_ok = false, sheet = None))]
fn replay<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    rgb_topic: Option<String>,
    depth_topic: Option<String>,
    odom_topic: Option<String>,
    fruit: Option<&str>,
    pair_tolerance_s: f64,
    partial_ok: bool,
    sheet: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    use fruitcount::replay::{self, ReplayOptions};
    let fruit = fruit
        .map(str::parse::<Fruit>)
        .transpose()
        .map_err(|e: vision::VisionError| PyValueError::new_err(format!("fruit: {e}")))?;
    if !(pair_tolerance_s >= 0.0 && pair_tolerance_s.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "pair_tolerance_s must be a finite time >= 0, not {pair_tolerance_s}"
        )));
    }
    let options = ReplayOptions {
        rgb_topic,
        depth_topic,
        odom_topic,
        fruit,
        pair_tolerance_s,
        thumbnails: sheet.is_some(),
        ..ReplayOptions::default()
    };
    let report = py
        .detach(|| -> fruitcount::Result<replay::ReplayReport> {
            if let Some(s) = &sheet {
                fruitcount::io::check_parent_dir(s)?;
            }
            let report = replay::replay(&path, &options)?;
            if let Some(s) = &sheet {
                replay::write_sheet(&report, s)?;
            }
            Ok(report)
        })
        .map_err(py_err)?;
    if let (Some(s), false) = (&report.stopped, partial_ok) {
        return Err(PyValueError::new_err(format!(
            "{}: {s} (partial_ok=True returns what was read)",
            path.display()
        )));
    }
    let text = serde_json::to_string(&report).map_err(|e| PyValueError::new_err(e.to_string()))?;
    loads(py, &text)
}

/// The names of the built-in scenarios.
#[pyfunction]
fn scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    PyList::new(py, fruitcount::sim::PlantConfig::builtin_names())
}

/// The Python module.
#[pymodule]
fn _fruitcount(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Detection>()?;
    m.add_class::<FrameResult>()?;
    m.add_class::<RenderedView>()?;
    m.add_class::<MissionResult>()?;
    m.add_function(wrap_pyfunction!(count_fruits, m)?)?;
    m.add_function(wrap_pyfunction!(count_fruits_batch, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_function(wrap_pyfunction!(render_bed, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(solve_tsp, m)?)?;
    m.add_function(wrap_pyfunction!(parametrize_path, m)?)?;
    m.add_function(wrap_pyfunction!(plan_mission, m)?)?;
    m.add_function(wrap_pyfunction!(run_mission, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
