//! The simulated greenhouse from Python: `render_bed`, `scenarios` and `RenderedView`.

use crate::error::Result;
use fruitcount::request::RenderRequest;
use fruitcount::vision::Fruit;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

// py-doc: RenderedView
/// A frame of the project's simulator of the ICUAS 2024 greenhouse.
#[pyclass(frozen, module = "fruitcount")]
pub(crate) struct RenderedView {
    rgb: Py<PyAny>,
    depth: Py<PyAny>,
    truth: Py<PyAny>,
    bed_truth: Vec<(&'static str, usize)>,
    pose: ([f64; 3], [f64; 3]),
}

#[pymethods]
impl RenderedView {
    // py-doc: RenderedView.pose
    /// The UAV body pose: ((x, y, z) metres, (roll, pitch, yaw) radians, ZYX), in the
    /// world frame (ENU); the camera is mounted as ``fruitcount replay`` assumes by default.
    #[getter]
    fn pose(&self) -> ([f64; 3], [f64; 3]) {
        self.pose
    }

    // py-doc: RenderedView.rgb
    /// (480, 640, 3) uint8.
    #[getter]
    fn rgb(&self, py: Python<'_>) -> Py<PyAny> {
        self.rgb.clone_ref(py)
    }

    // py-doc: RenderedView.depth
    /// (480, 640) float32 metres, NaN = no return.
    #[getter]
    fn depth(&self, py: Python<'_>) -> Py<PyAny> {
        self.depth.clone_ref(py)
    }

    // py-doc: RenderedView.truth
    /// What ``fruitcount render --truth`` writes: the scenario, the pose, the camera, the
    /// visible fruit per species, every visible fruit and the pixels of each kind of surface.
    #[getter]
    fn truth(&self, py: Python<'_>) -> Py<PyAny> {
        self.truth.clone_ref(py)
    }

    // py-doc: RenderedView.bed_counts
    /// Visible fruit of the viewed bed, per species.
    #[getter]
    fn bed_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.bed_truth {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
}

// py-doc: render_bed
/// Render the standard view of one side of a bed with the project's simulated camera.
///
/// Args:
///     bed: the bed, 1..27.
///     side: the aisle the camera looks from, ``"west"`` or ``"east"``.
///     scenario: a built-in scenario (``scenarios()``) or a scenario file.
///     seed: or the seed of a generated world (not with ``scenario``).
///     world: with ``seed``, how the world is generated: ``"organisers"`` (the default; its
///         generator draws a mission for it too), ``"uniform"``, or a generator TOML file.
///     mission: with ``seed``, the mission the world is made for (``"Pepper 4 5 19"``), as
///         ``run_mission`` with the same seed flies it.
///     procedural: with ``seed``, procedurally generated plants.
///     standoff_m: camera distance from the plant plane, metres.
///     height_m: camera height above the plant centre, metres.
///     noise_seed: seed of the image noise.
///     noise: image noise on.
///     propellers: the UAV's propellers in the frame.
///     camera: the camera: a shipped profile (``"ideal"``, ``"realsense_d435"``,
///         ``"harsh"``), a camera profile TOML file, or a dict of profile fields (e.g.
///         ``{"exposure_gain": 0.6, "defocus_sigma_px": 1.5}``); None for the ideal camera.
///     velocity: the UAV's velocity during the exposure (world frame, m/s): motion blur with
///         a camera whose ``exposure_time_s`` is not 0.
///
/// Returns:
///     A ``RenderedView``: colour, depth, ground truth and pose. Without ``scenario`` and
///     ``seed``, the ``default`` scenario.
///
/// Raises:
///     ValueError: a bad bed or side, a scenario with a seed or a world, procedural plants
///         or a mission without a seed, an unknown scenario or world, a mission that does not
///         parse, a camera that is not a valid profile.
///     FileNotFoundError: a scenario file that does not exist.
///
/// Example:
///     >>> fruitcount.render_bed(14, "west", scenario="eval_4").bed_counts
///     {'tomato': 0, 'pepper': 2, 'eggplant': 2}
#[pyfunction]
#[pyo3(signature = (bed, side, *, scenario=None, seed=None, world=None, mission=None, procedural=false, standoff_m=3.0, height_m=0.7, noise_seed=0, noise=true, propellers=true, camera=None, velocity=(0.0, 0.0, 0.0)))]
pub(crate) fn render_bed(
    py: Python<'_>,
    bed: i64,
    side: String,
    scenario: Option<String>,
    seed: Option<u64>,
    world: Option<String>,
    mission: Option<String>,
    procedural: bool,
    standoff_m: f64,
    height_m: f64,
    noise_seed: u64,
    noise: bool,
    propellers: bool,
    camera: Option<&Bound<'_, PyAny>>,
    velocity: (f64, f64, f64),
) -> Result<RenderedView> {
    let request = RenderRequest {
        camera: crate::convert::camera_source(camera)?,
        velocity: [velocity.0, velocity.1, velocity.2],
        bed: Some(bed),
        side: Some(side),
        scenario,
        seed,
        world,
        mission,
        procedural,
        standoff_m,
        height_m,
        noise_seed,
        noise,
        propellers,
        ..RenderRequest::default()
    };
    let done = py.detach(|| request.run())?;
    let f = &done.view.frame;
    let rgb = numpy::ndarray::Array3::from_shape_vec((f.height, f.width, 3), f.rgb.clone())
        .map_err(fruitcount::Error::internal)?
        .into_pyarray(py);
    let depth = numpy::ndarray::Array2::from_shape_vec((f.height, f.width), f.depth.clone())
        .map_err(fruitcount::Error::internal)?
        .into_pyarray(py);
    let truth = crate::convert::loads(py, &fruitcount::to_json(&done.truth)?)?;
    let counts = done.bed_counts();
    let pose = &done.view.pose;
    Ok(RenderedView {
        rgb: rgb.into_any().unbind(),
        depth: depth.into_any().unbind(),
        truth: truth.unbind(),
        bed_truth: Fruit::ALL
            .iter()
            .map(|f| (f.name(), counts[f.index()]))
            .collect(),
        pose: (
            [pose.position.x, pose.position.y, pose.position.z],
            [pose.roll, pose.pitch, pose.yaw],
        ),
    })
}

// py-doc: scenarios
/// The built-in scenarios: eval_1 … eval_6 and default.
///
/// Example:
///     >>> fruitcount.scenarios()[:2]
///     ['eval_1', 'eval_2']
#[pyfunction]
pub(crate) fn scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    PyList::new(py, fruitcount::sim::PlantConfig::builtin_names())
}
