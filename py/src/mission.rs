//! Missions from Python: `run_mission`, `evaluate` and `MissionResult`.

use crate::error::Result;
use fruitcount::request::{EvalRequest, MissionRequest};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;

// py-doc: MissionResult
/// A mission flown in the project's simulator: the referee's figures, the count and the
/// score (what ``fruitcount mission --json`` prints), and the flight at 50 Hz.
#[pyclass(frozen, module = "fruitcount")]
pub(crate) struct MissionResult {
    report: fruitcount::mission::MissionReport,
    json: String,
    trace: Vec<f64>,
    trace_rows: usize,
}

#[pymethods]
impl MissionResult {
    // py-doc: MissionResult.plant
    /// The species counted, capitalised (``"Tomato"``).
    #[getter]
    fn plant(&self) -> &'static str {
        self.report.plant
    }
    // py-doc: MissionResult.beds
    /// The beds, ascending.
    #[getter]
    fn beds(&self) -> Vec<u32> {
        // As ints: a Vec<u8> would become bytes.
        self.report.beds.iter().map(|&b| u32::from(b)).collect()
    }
    // py-doc: MissionResult.world
    /// The world flown in (``"scenario eval_4"``, ``"random seed 3"``).
    #[getter]
    fn world(&self) -> String {
        self.report.world.clone()
    }
    // py-doc: MissionResult.count
    /// Fruit counted (both sides of every bed fused).
    #[getter]
    fn count(&self) -> usize {
        self.report.count
    }
    // py-doc: MissionResult.truth
    /// True fruit of the species on the beds.
    #[getter]
    fn truth(&self) -> usize {
        self.report.truth
    }
    // py-doc: MissionResult.complete
    /// Whether every bed was counted from both sides with usable frames; when False the
    /// count is not to be trusted (see ``incomplete_beds``).
    #[getter]
    fn complete(&self) -> bool {
        self.report.complete
    }
    // py-doc: MissionResult.incomplete_beds
    /// The beds not counted from both sides (empty when ``complete``).
    #[getter]
    fn incomplete_beds(&self) -> Vec<u32> {
        self.report
            .incomplete_beds
            .iter()
            .map(|&b| u32::from(b))
            .collect()
    }
    // py-doc: MissionResult.faults
    /// The faults: ``injected`` (per-mission faults drawn at take-off) and ``noticed``
    /// (what the mission saw and did, with times); None without faults.
    #[getter]
    fn faults<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::convert::loads(py, &fruitcount::to_json(&self.report.faults)?)
    }
    // py-doc: MissionResult.per_bed
    /// Per bed: ``bed``, ``count``, ``truth``, ``west``, ``east``, ``merged``.
    #[getter]
    fn per_bed<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::convert::loads(py, &fruitcount::to_json(&self.report.per_bed)?)
    }
    // py-doc: MissionResult.time_s
    /// Mission time, from the start to the return within 0.2 m after the report.
    #[getter]
    fn time_s(&self) -> f64 {
        self.report.time_s
    }
    // py-doc: MissionResult.distance_m
    /// 3-D path length flown (the simulated pose, not the plan).
    #[getter]
    fn distance_m(&self) -> f64 {
        self.report.distance_m
    }
    // py-doc: MissionResult.collisions
    /// Collision events (new contacts with trays, posts, pipes; leaving the arena).
    #[getter]
    fn collisions(&self) -> usize {
        self.report.collisions
    }
    // py-doc: MissionResult.void
    /// Why the run is void (over a shelf unit, crashed, time limit), or None.
    #[getter]
    fn void(&self) -> Option<String> {
        self.report.void.clone()
    }
    // py-doc: MissionResult.points
    /// The score terms ``fruit``, ``time``, ``distance``, ``collision`` and ``total``.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::convert::loads(py, &fruitcount::to_json(&self.report.points)?)
    }
    // py-doc: MissionResult.bound
    /// The best this mission could score: ``views`` (no flight through the plan's views) and
    /// ``anywhere`` (no flight from anywhere a frame counts) each with ``distance_m``,
    /// ``time_s`` (lower bounds) and ``best`` (an exact count at those); None when a bed face
    /// has no view.
    #[getter]
    fn bound<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::convert::loads(py, &fruitcount::to_json(&self.report.bound)?)
    }
    // py-doc: MissionResult.trace
    /// The flight at 50 Hz, (N, 14): see ``trace_columns``.
    #[getter]
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let a = self.trace.clone().into_pyarray(py);
        Ok(
            a.reshape([self.trace_rows, fruitcount::mission::TRACE_COLUMNS.len()])?
                .into_any(),
        )
    }
    // py-doc: MissionResult.trace_columns
    /// ``t_s``, position, roll/pitch/yaw, velocity, the tracked reference position and yaw.
    #[getter]
    fn trace_columns(&self) -> Vec<&'static str> {
        fruitcount::mission::TRACE_COLUMNS.to_vec()
    }
    // py-doc: MissionResult.to_dict
    /// The whole report (with ``collision_events``, ``flight`` and ``frames``).
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::convert::loads(py, &self.json)
    }
    fn __repr__(&self) -> String {
        let r = &self.report;
        format!(
            "MissionResult({} {:?}: counted {} of {}, {:.1} s, {:.1} m, {} collisions, total {:.2})",
            r.plant, r.beds, r.count, r.truth, r.time_s, r.distance_m, r.collisions, r.points.total
        )
    }
}

// py-doc: run_mission
/// Fly a whole mission in the simulator: plan, fly (rapier, the cascaded controller), take
/// frames at the actual pose, count, fuse both sides, return, score.
///
/// Args:
///     mission: ``"<Plant> <bed>..."``, e.g. ``"Tomato 2 3 8"``; None for the scenario's own.
///     seed: seeds the generated world (without ``scenario``), the image noise and the
///         disturbances.
///     scenario: a built-in scenario or a scenario file instead of a generated world.
///     world: how the world is generated: ``"organisers"`` (like the organisers' evaluation
///         worlds, made for this mission; the default), ``"uniform"`` (the 22 models
///         uniformly in random slots), or an organisers-generator TOML file.
///     procedural: procedurally generated plants instead of the 22 ICUAS models.
///     wind_n: wind gusts, the standard deviation of the gust force, newtons.
///     odometry_noise_m: the standard deviation of the odometry's position error, metres.
///     strategy: ``"default"``, or ``"paper"`` (stop and hover at each viewpoint).
///     record: also write the mission as a ROS 2 bag (MCAP; see ``replay``).
///     camera: the camera, as for ``render_bed`` (its sensor and effects; motion blur follows
///         the UAV's true motion at each frame).
///     faults: faults to inject: a fault profile file (``data/faults/field.toml``) or a dict
///         of ``kind`` or ``kind.key`` to a number (``{"frame_drop": 0.5}``); see
///         docs/reliability.md.
///     stream_hz: fly-through capture: also take the camera's frames at this rate along the
///         whole flight (up to the 50 Hz control rate; 0: the views' frames alone), with
///         the camera's faults; those that hold a mission bed face are counted, and each
///         bed is fused in 3-D from all its frames (the report's ``stream``).
///
/// Returns:
///     A ``MissionResult``: the count, the referee's figures, the score and the 50 Hz trace.
///
/// Raises:
///     ValueError: a mission that does not parse, no mission without a scenario of its own,
///         an unknown scenario, world or strategy, negative disturbances, a scenario with
///         procedural plants or a world, a camera that is not a valid profile, an unknown fault kind or
///         a rate outside 0..1, a ``stream_hz`` outside 0..50.
///     FileNotFoundError: a scenario file, a fault profile or a ``record`` folder that does
///         not exist.
///     OSError: an unwritable ``record``.
///
/// The GIL is released while the mission flies.
///
/// Example:
///     >>> m = fruitcount.run_mission(scenario="eval_4")
///     >>> (m.plant, m.count == m.truth, m.collisions)
///     ('Tomato', True, 0)
#[pyfunction]
#[pyo3(signature = (mission = None, *, seed = 0, scenario = None, world = None, procedural = false, wind_n = 0.0, odometry_noise_m = 0.0, strategy = "default".to_string(), record = None, camera = None, faults = None, stream_hz = 0.0))]
pub(crate) fn run_mission(
    py: Python<'_>,
    mission: Option<String>,
    seed: u64,
    scenario: Option<String>,
    world: Option<String>,
    procedural: bool,
    wind_n: f64,
    odometry_noise_m: f64,
    strategy: String,
    record: Option<std::path::PathBuf>,
    camera: Option<&Bound<'_, PyAny>>,
    faults: Option<&Bound<'_, PyAny>>,
    stream_hz: f64,
) -> Result<MissionResult> {
    let (faults, fault) = crate::convert::fault_source(faults)?;
    let request = MissionRequest {
        stream_hz,
        faults,
        fault,
        camera: crate::convert::camera_source(camera)?,
        mission: mission.into_iter().collect(),
        scenario,
        world,
        procedural,
        seed,
        wind_n,
        odometry_noise_m,
        strategy,
        record,
        ..MissionRequest::default()
    };
    let result = py.detach(move || -> fruitcount::Result<MissionResult> {
        let m = request.validate()?.run()?.mission;
        let json = fruitcount::to_json(&m.report)?;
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
    })?;
    Ok(result)
}

// py-doc: _evaluate
/// The in-process evaluation behind ``fruitcount.evaluate`` without an executor: missions
/// 0..n of ``seed`` on ``jobs`` threads of this process (default all cores), the GIL released,
/// ``out`` appended to and resumed from as ``fruitcount eval --out`` does. Returns
/// ``{"summary", "lines"}``: the tables, and the record lines of missions 0..n by index as
/// written (``evaluate`` parses them).
#[pyfunction]
#[pyo3(name = "_evaluate", signature = (n, *, seed = 0, settings = None, jobs = None, out = None))]
pub(crate) fn evaluate<'py>(
    py: Python<'py>,
    n: u64,
    seed: u64,
    settings: Option<&Bound<'py, PyAny>>,
    jobs: Option<usize>,
    out: Option<std::path::PathBuf>,
) -> Result<Bound<'py, PyAny>> {
    let settings = crate::scale::settings_of(settings, None)?;
    let request = EvalRequest {
        missions: n,
        seed,
        jobs,
        strategy: settings.strategy.name().to_string(),
        settings: Some(settings),
        out: out.clone(),
        ..EvalRequest::default()
    };
    let text = py.detach(move || -> fruitcount::Result<String> {
        let job = request.validate()?;
        let done = job.run(&mut |_| {})?;
        // Every mission of 0..n: those flown now, and those already in the results file.
        let mut lines: Vec<(u64, String)> = done.lines;
        if let Some(path) = &out {
            let flown: std::collections::BTreeSet<u64> = lines.iter().map(|l| l.0).collect();
            for (index, line) in fruitcount::eval::read_lines(path)? {
                if index < n && !flown.contains(&index) {
                    lines.push((index, line));
                }
            }
            lines.sort_by_key(|l| l.0);
        }
        // The lines go to Python as written: Python's json reads them exactly (serde_json's
        // default float parsing may differ from the written digits in the last place).
        let raw: Vec<&str> = lines.iter().map(|(_, l)| l.as_str()).collect();
        fruitcount::to_json(&serde_json::json!({
            "summary": done.summary,
            "lines": raw,
        }))
    })?;
    crate::convert::loads(py, &text)
}
