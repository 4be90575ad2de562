//! The served world and the strategy's stack from Python: `Sim` (`fruitcount sim --ros2`) and
//! `Stack` (`fruitcount mission --ros2`), each on a thread of its own.

use crate::error::Result;
use fruitcount::replay::Level;
use fruitcount::request::{MissionRequest, SimRequest, StackRequest};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A live run on a thread of its own: its stop flag, its log, and its summary once done.
pub(crate) struct Background {
    name: String,
    stop: Arc<AtomicBool>,
    log: Arc<Mutex<Vec<String>>>,
    thread: Option<JoinHandle<fruitcount::Result<String>>>,
    summary: Option<String>,
}

impl Background {
    /// Starts `run` on a thread named `name`; it gets the stop flag and a log, and returns its
    /// summary as JSON.
    pub(crate) fn start(
        name: &str,
        run: impl FnOnce(&AtomicBool, &(dyn Fn(&str, Level, &str) + Sync)) -> fruitcount::Result<String>
        + Send
        + 'static,
    ) -> Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let log: Arc<Mutex<Vec<String>>> = Arc::new(Mutex::new(Vec::new()));
        let (s, l) = (Arc::clone(&stop), Arc::clone(&log));
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                let say = |who: &str, level: Level, line: &str| {
                    if let Ok(mut l) = l.lock() {
                        l.push(format!("[{}] [{who}]: {line}", level.word()));
                    }
                };
                run(&s, &say)
            })
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start {name}: {e}")))?;
        Ok(Self {
            name: name.into(),
            stop,
            log,
            thread: Some(thread),
            summary: None,
        })
    }

    /// Whether the thread still runs.
    pub(crate) fn running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// The log lines so far.
    pub(crate) fn log(&self) -> Vec<String> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Joins the thread once it is done, keeping its summary (its error, if it failed).
    fn join(&mut self, py: Python<'_>) -> Result<()> {
        if let Some(t) = self.thread.take() {
            let outcome = py.detach(|| t.join());
            let summary = outcome.map_err(|_| {
                PyRuntimeError::new_err(format!("{}'s thread panicked", self.name))
            })??;
            self.summary = Some(summary);
        }
        Ok(())
    }

    /// The summary once the run ends by itself; None when `timeout` seconds pass first. The
    /// GIL is released while waiting, and Ctrl-C interrupts it.
    pub(crate) fn wait<'py>(
        &mut self,
        py: Python<'py>,
        timeout: Option<f64>,
    ) -> Result<Option<Bound<'py, PyAny>>> {
        let started = Instant::now();
        while self.running() {
            if timeout.is_some_and(|t| started.elapsed().as_secs_f64() >= t) {
                return Ok(None);
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(10)));
            py.check_signals()?;
        }
        self.join(py)?;
        self.summary(py).map(Some)
    }

    /// Stops the run and returns its summary.
    pub(crate) fn stop<'py>(&mut self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        self.stop.store(true, Ordering::Relaxed);
        self.join(py)?;
        self.summary(py)
    }

    fn summary<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::convert::loads(py, self.summary.as_deref().unwrap_or("null"))
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

// py-doc: Sim
/// ``fruitcount sim --ros2`` from Python: the simulated greenhouse served over ROS 2 (DDS)
/// the way the competition served its Gazebo world, on a thread of its own, with no ROS
/// installation.
///
/// It publishes the camera, odometry, ``/tf``, ``/clock``, the mission (latched) and
/// ``/red/challenge_started``; it takes the organisers' tracker inputs and ``/fruit_count``;
/// the referee ends the run when the UAV is back at the start and publishes the score on
/// ``/referee/score`` (see ``docs/ros2.md``). It stops by itself a second after the score.
///
/// Args:
///     mission: the mission, e.g. ``"Tomato 2 3 8"`` (default: the scenario's own).
///     scenario: a built-in scenario (``eval_1`` .. ``eval_6``, ``default``) or a scenario
///         TOML file.
///     seed: the seed of a generated world (without ``scenario``).
///     world: how a seeded world is made: ``"organisers"`` (the default), ``"uniform"``, or
///         a generator TOML file.
///     procedural: procedurally generated plants instead of the 22 ICUAS models.
///     wind_n: wind gusts, the standard deviation of the gust force, N.
///     odometry_noise_m: the odometry's position noise, m.
///     camera: the camera: a shipped profile's name, a profile TOML file, or a dict of
///         profile settings.
///     faults: faults to inject: a fault profile TOML file, or a dict ``{"frame_drop": 0.3,
///         "odometry_freeze.duration_s": 2}`` (see ``docs/reliability.md``).
///     domain_id: the ROS 2 domain, 0..232 (default: ``ROS_DOMAIN_ID``, else 0); DDS, or
///         Zenoh with ``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` in the environment.
///     remap: topic remappings, ROS 2's ``"from:=to"``.
///     rate: sim seconds per wall second (sim time on ``/clock``).
///     camera_hz: camera frames per second of sim time (0: no camera).
///     record: record everything published and taken into this ROS 2 bag (MCAP).
///
/// Raises:
///     ValueError: an argument out of its rules (the same as the command line's).
///     FileNotFoundError: a scenario file, a fault profile or a ``record`` folder that does
///         not exist.
///
/// Example:
///     >>> with fruitcount.Sim(scenario="eval_4", rate=10, camera_hz=5) as sim:
///     ...     summary = sim.wait(timeout=120)
#[pyclass(module = "fruitcount")]
pub(crate) struct Sim {
    run: Background,
}

#[pymethods]
impl Sim {
    #[new]
    #[pyo3(signature = (mission = None, *, scenario = None, seed = 0, world = None, procedural = false, wind_n = 0.0, odometry_noise_m = 0.0, camera = None, faults = None, domain_id = None, remap = None, rate = 1.0, camera_hz = 30.0, record = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        mission: Option<String>,
        scenario: Option<String>,
        seed: u64,
        world: Option<String>,
        procedural: bool,
        wind_n: f64,
        odometry_noise_m: f64,
        camera: Option<&Bound<'_, PyAny>>,
        faults: Option<&Bound<'_, PyAny>>,
        domain_id: Option<i64>,
        remap: Option<Vec<String>>,
        rate: f64,
        camera_hz: f64,
        record: Option<std::path::PathBuf>,
    ) -> Result<Self> {
        let (faults, fault) = crate::convert::fault_source(faults)?;
        let job = SimRequest {
            world: MissionRequest {
                mission: mission.into_iter().collect(),
                scenario,
                seed,
                world,
                procedural,
                wind_n,
                odometry_noise_m,
                camera: crate::convert::camera_source(camera)?,
                faults,
                fault,
                ..MissionRequest::default()
            },
            domain_id: domain_id.map(|d| d.to_string()),
            remap: remap.unwrap_or_default(),
            rate,
            camera_hz,
            duration_s: None,
            record,
        }
        .validate()?;
        let run = Background::start("fruitcount-sim", move |stop, say| {
            let mut log = |level: Level, line: &str| say("fruitcount_sim", level, line);
            fruitcount::to_json(&fruitcount::serve::run(&job, stop, &mut log)?)
        })?;
        Ok(Self { run })
    }

    // py-doc: Sim.running
    /// Whether the world is being served (it stops when the run ends, on ``stop()``, or on
    /// an error).
    #[getter]
    fn running(&self) -> bool {
        self.run.running()
    }

    // py-doc: Sim.log
    /// The world's log lines so far (``[INFO] [fruitcount_sim]: …``), oldest first.
    #[getter]
    fn log(&self) -> Vec<String> {
        self.run.log()
    }

    // py-doc: Sim.wait
    /// Wait until the run ends and return the world's summary as a dict (``mission``,
    /// ``sim_time_s``, ``wall_s``, ``real_time_factor``, ``frames``, ``commands``, ``score``,
    /// ``stopped``, ``recording``, ``faults``); None when ``timeout`` seconds pass first. The
    /// GIL is released while waiting, and Ctrl-C interrupts it.
    ///
    /// Raises:
    ///     ValueError: the world stopped on an error (the domain could not be joined).
    #[pyo3(signature = (timeout = None))]
    fn wait<'py>(
        &mut self,
        py: Python<'py>,
        timeout: Option<f64>,
    ) -> Result<Option<Bound<'py, PyAny>>> {
        self.run.wait(py, timeout)
    }

    // py-doc: Sim.stop
    /// Stop serving and return the summary (as ``wait``).
    ///
    /// Raises:
    ///     ValueError: the world stopped on an error.
    fn stop<'py>(&mut self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        self.run.stop(py)
    }

    // py-doc: Sim.__enter__
    /// The world itself (``with fruitcount.Sim(...) as sim:``).
    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    // py-doc: Sim.__exit__
    /// Stop serving (as ``stop()``); exceptions are not suppressed.
    fn __exit__(
        &mut self,
        py: Python<'_>,
        _kind: Option<&Bound<'_, PyAny>>,
        _value: Option<&Bound<'_, PyAny>>,
        _traceback: Option<&Bound<'_, PyAny>>,
    ) -> Result<bool> {
        self.run.stop(py)?;
        Ok(false)
    }

    fn __repr__(&self) -> String {
        format!(
            "Sim({})",
            if self.running() { "running" } else { "stopped" }
        )
    }
}

// py-doc: Stack
/// ``fruitcount mission --ros2`` from Python: the project's strategy as a ROS 2 stack, a
/// client of ``Sim`` (or of any world on the competition's topics), on a thread of its own.
///
/// It takes the mission from ``/red/plants_beds`` unless given, flies it through the
/// organisers' tracker inputs, counts with ``Node``'s counter on sim time, and waits for the
/// referee's score (see ``docs/ros2.md``).
///
/// Args:
///     mission: the mission, e.g. ``"Tomato 2 3 8"`` (default: the first valid one on
///         ``/red/plants_beds``).
///     domain_id: the ROS 2 domain, 0..232 (default: ``ROS_DOMAIN_ID``, else 0); DDS, or
///         Zenoh with ``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` in the environment.
///     camera: the camera the world has (its intrinsics fit the viewpoints), as for ``Sim``.
///     remap: topic remappings, ROS 2's ``"from:=to"``, of the stack's topics and its
///         counter's.
///     record: record what the stack and its counter take and send into this ROS 2 bag
///         (MCAP); it appears when the stack stops.
///
/// Raises:
///     ValueError: an argument out of its rules (the same as the command line's).
///     FileNotFoundError: a ``record`` folder that does not exist.
///
/// Example:
///     >>> with fruitcount.Sim(scenario="eval_4", rate=10, camera_hz=5) as sim:
///     ...     with fruitcount.Stack() as stack:
///     ...         flown = stack.wait(timeout=120)
#[pyclass(module = "fruitcount")]
pub(crate) struct Stack {
    run: Background,
}

#[pymethods]
impl Stack {
    #[new]
    #[pyo3(signature = (mission = None, *, domain_id = None, camera = None, remap = None, record = None))]
    fn new(
        mission: Option<String>,
        domain_id: Option<i64>,
        camera: Option<&Bound<'_, PyAny>>,
        remap: Option<Vec<String>>,
        record: Option<std::path::PathBuf>,
    ) -> Result<Self> {
        let job = StackRequest {
            mission: mission.into_iter().collect(),
            domain_id: domain_id.map(|d| d.to_string()),
            camera: crate::convert::camera_source(camera)?,
            remap: remap.unwrap_or_default(),
            record,
        }
        .validate()?;
        let run = Background::start("fruitcount-stack", move |stop, say| {
            fruitcount::to_json(&fruitcount::serve::stack::run(&job, stop, say)?)
        })?;
        Ok(Self { run })
    }

    // py-doc: Stack.running
    /// Whether the stack is flying (it stops at home with the score, on ``stop()``, or on
    /// an error).
    #[getter]
    fn running(&self) -> bool {
        self.run.running()
    }

    // py-doc: Stack.log
    /// The stack's and its counter's log lines so far (``[INFO] [fruitcount_mission]: …``),
    /// oldest first.
    #[getter]
    fn log(&self) -> Vec<String> {
        self.run.log()
    }

    // py-doc: Stack.wait
    /// Wait until the stack is home and scored and return its summary as a dict
    /// (``mission``, ``legs``, ``triggered``, ``node``, ``score``, ``wall_s``, ``stopped``);
    /// None when ``timeout`` seconds pass first. The GIL is released while waiting, and
    /// Ctrl-C interrupts it.
    ///
    /// Raises:
    ///     ValueError: the stack stopped on an error (no mission, the world did not answer).
    #[pyo3(signature = (timeout = None))]
    fn wait<'py>(
        &mut self,
        py: Python<'py>,
        timeout: Option<f64>,
    ) -> Result<Option<Bound<'py, PyAny>>> {
        self.run.wait(py, timeout)
    }

    // py-doc: Stack.stop
    /// Stop the stack and return its summary (as ``wait``).
    ///
    /// Raises:
    ///     ValueError: the stack stopped on an error.
    fn stop<'py>(&mut self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        self.run.stop(py)
    }

    // py-doc: Stack.__enter__
    /// The stack itself (``with fruitcount.Stack() as stack:``).
    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    // py-doc: Stack.__exit__
    /// Stop the stack (as ``stop()``); exceptions are not suppressed.
    fn __exit__(
        &mut self,
        py: Python<'_>,
        _kind: Option<&Bound<'_, PyAny>>,
        _value: Option<&Bound<'_, PyAny>>,
        _traceback: Option<&Bound<'_, PyAny>>,
    ) -> Result<bool> {
        self.run.stop(py)?;
        Ok(false)
    }

    fn __repr__(&self) -> String {
        format!(
            "Stack({})",
            if self.running() { "running" } else { "stopped" }
        )
    }
}
