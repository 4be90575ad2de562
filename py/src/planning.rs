//! The planner from Python: `solve_tsp`, `parametrize_path` and `plan_mission`.

use crate::arrays::matrix;
use crate::error::Result;
use fruitcount::planner;
use fruitcount::request::PlanRequest;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

// py-doc: solve_tsp
/// The planner's closed tour from node 0 through every node of a square cost matrix:
/// Held–Karp up to ``exact_max`` nodes besides node 0, else the seeded iterated 2-opt/Or-opt
/// local search. Returns the visiting order (starting with 0) and the tour's cost.
#[pyfunction]
#[pyo3(signature = (costs, *, seed=0x5eed, exact_max=15))]
pub(crate) fn solve_tsp(
    py: Python<'_>,
    costs: &Bound<'_, PyAny>,
    seed: u64,
    exact_max: usize,
) -> Result<(Vec<usize>, f64)> {
    let (n, m, data) = matrix(costs, "costs")?;
    if n != m {
        return Err(PyValueError::new_err(format!(
            "costs: expected a square matrix, got ({n}, {m})"
        ))
        .into());
    }
    let cm = planner::CostMatrix::new(n, data).map_err(fruitcount::Error::from)?;
    let params = planner::TspParams {
        seed,
        exact_max,
        ..planner::TspParams::default()
    };
    let tour = py
        .detach(|| planner::tsp::solve(&cm, &params))
        .map_err(fruitcount::Error::from)?;
    Ok((tour.order, tour.cost))
}

// py-doc: parametrize_path
/// TOPP-RA on the natural cubic spline through ``waypoints`` (N, D) under per-coordinate
/// limits, from rest to rest. Returns ``duration_s``, ``compute_s`` (the parametrisation
/// alone), ``knots`` (the spline's chord-length parameters) and the ``velocity`` and
/// ``acceleration`` of every coordinate sampled at ``sample_hz``.
#[pyfunction]
#[pyo3(signature = (waypoints, velocity, acceleration, *, sample_hz=1000.0))]
pub(crate) fn parametrize_path<'py>(
    py: Python<'py>,
    waypoints: &Bound<'py, PyAny>,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    sample_hz: f64,
) -> Result<Bound<'py, PyAny>> {
    let (n, d, data) = matrix(waypoints, "waypoints")?;
    let rows: Vec<Vec<f64>> = data.chunks(d.max(1)).take(n).map(<[f64]>::to_vec).collect();
    let limits = planner::Limits {
        velocity,
        acceleration,
    };
    let sampled = py.detach(|| fruitcount::plan::sample_parametrized(&rows, &limits, sample_hz))?;
    crate::convert::loads(py, &fruitcount::to_json(&sampled)?)
}

// py-doc: plan_mission
/// Plans a mission in the ICUAS greenhouse: the report of ``fruitcount plan --json``
/// (order, length_m, duration_s, viewpoints, waypoints, trajectory, bound, and ``uncovered``
/// when some face no pose covers) plus ``costs``, the tour's cost matrix in seconds: each leg's
/// estimated flight time plus 1.5 s per metre of it (node 0 the start, then the viewpoints in
/// bed order).
///
/// Args:
///     plant: Tomato, Pepper or Eggplant.
///     beds: the beds (1..27, no repeats).
///     camera: the camera the views are fitted to and chosen for, as for ``run_mission``: a
///         shipped profile's name (``"realsense_d435"``), a profile file, or a dict; None for
///         the ideal camera.
///
/// Raises:
///     ValueError: a bad mission or camera profile.
///     TypeError: a camera of another type.
#[pyfunction]
#[pyo3(signature = (plant, beds, *, camera=None))]
pub(crate) fn plan_mission<'py>(
    py: Python<'py>,
    plant: String,
    beds: Vec<i64>,
    camera: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyAny>> {
    let request = PlanRequest {
        plant,
        beds,
        camera: crate::convert::camera_source(camera)?,
        ..PlanRequest::default()
    };
    let text = py.detach(|| request.run()?.report_json(true))?;
    crate::convert::loads(py, &text)
}
