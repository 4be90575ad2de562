//! The live ROS 2 counter from Python: `Node`, `fruitcount node` on a thread of its own.

use crate::detect::params_source;
use crate::error::Result;
use crate::serve::Background;
use fruitcount::node::NodeStatus;
use fruitcount::replay::Level;
use fruitcount::request::NodeRequest;
use pyo3::prelude::*;
use std::sync::Arc;
use std::time::{Duration, Instant};

// py-doc: Node
/// ``fruitcount node`` from Python: the live counter as a ROS 2 node over DDS, on a thread of
/// its own, with no ROS installation.
///
/// It subscribes to the competition's camera, odometry and mission topics, counts every
/// colour/depth pair as ``replay`` does, and publishes the detections, the running count and
/// ``/fruit_count`` once every bed face of the mission is seen (see ``docs/ros2.md``).
///
/// Args:
///     domain_id: the ROS 2 domain, 0..232 (default: ``ROS_DOMAIN_ID``, else 0); DDS, or
///         Zenoh with ``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` in the environment.
///     remap: topic remappings, ROS 2's ``"from:=to"``.
///     use_sim_time: take time from ``/clock``.
///     no_depth: count colour alone (no depth camera).
///     mission: the mission, e.g. ``"Tomato 2 3 8"`` (default: the first valid one on
///         ``/red/plants_beds``).
///     fruit: count only this species (default: the mission's).
///     params: detector parameters: a dict, or the path of a TOML file.
///     pair_tolerance_s: the largest stamp difference of a colour/depth pair, seconds.
///     record: record what the node takes and publishes into this ROS 2 bag (MCAP, as
///         ``fruitcount node --record``); it appears when the node stops.
///
/// Raises:
///     ValueError: an argument out of its rules (the same as the command line's).
///
/// Example:
///     >>> with fruitcount.Node(mission="Tomato 2 3 8") as node:
///     ...     count = node.wait(timeout=60)
#[pyclass(module = "fruitcount")]
pub(crate) struct Node {
    status: Arc<NodeStatus>,
    run: Background,
}

#[pymethods]
impl Node {
    #[new]
    #[pyo3(signature = (*, domain_id = None, remap = None, use_sim_time = false, no_depth = false, mission = None, fruit = None, params = None, pair_tolerance_s = 0.02, record = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        domain_id: Option<i64>,
        remap: Option<Vec<String>>,
        use_sim_time: bool,
        no_depth: bool,
        mission: Option<String>,
        fruit: Option<String>,
        params: Option<&Bound<'_, PyAny>>,
        pair_tolerance_s: f64,
        record: Option<std::path::PathBuf>,
    ) -> Result<Self> {
        let job = NodeRequest {
            domain_id: domain_id.map(|d| d.to_string()),
            remap: remap.unwrap_or_default(),
            use_sim_time,
            no_depth,
            mission,
            fruit,
            params: params_source(params)?,
            pair_tolerance_s: Some(pair_tolerance_s),
            duration_s: None,
            exit_after_count: false,
            record,
        }
        .validate()?;
        let status = Arc::new(NodeStatus::new());
        let shared = Arc::clone(&status);
        let run = Background::start("fruitcount-node", move |stop, say| {
            let mut log = |level: Level, line: &str| say("fruitcount_node", level, line);
            fruitcount::to_json(&fruitcount::node::run(&job, stop, &shared, &mut log)?)
        })?;
        Ok(Self { status, run })
    }

    // py-doc: Node.count
    /// The count so far: the distinct fruit of the species counted (None before the first
    /// frame is placed).
    #[getter]
    fn count(&self) -> Option<i32> {
        self.status.count()
    }

    // py-doc: Node.frames
    /// Colour/depth pairs counted so far.
    #[getter]
    fn frames(&self) -> usize {
        self.status.frames()
    }

    // py-doc: Node.published
    /// Whether ``/fruit_count`` has been published.
    #[getter]
    fn published(&self) -> bool {
        self.status.published()
    }

    // py-doc: Node.running
    /// Whether the node is running (it stops on ``stop()`` or on an error).
    #[getter]
    fn running(&self) -> bool {
        self.run.running()
    }

    // py-doc: Node.log
    /// The node's log lines so far (``[INFO] …``, ``[WARN] …``), oldest first.
    #[getter]
    fn log(&self) -> Vec<String> {
        self.run.log()
    }

    // py-doc: Node.wait
    /// Wait until ``/fruit_count`` is published and return the count; None when ``timeout``
    /// seconds pass first. The GIL is released while waiting, and Ctrl-C interrupts it.
    ///
    /// Raises:
    ///     ValueError: the node stopped on an error (the domain could not be joined).
    #[pyo3(signature = (timeout = None))]
    fn wait(&mut self, py: Python<'_>, timeout: Option<f64>) -> Result<Option<i32>> {
        let started = Instant::now();
        loop {
            if self.status.published() {
                return Ok(self.status.count());
            }
            if !self.running() {
                // Its error, if it had one.
                self.run.wait(py, None)?;
                return Ok(None);
            }
            if timeout.is_some_and(|t| started.elapsed().as_secs_f64() >= t) {
                return Ok(None);
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(10)));
            py.check_signals()?;
        }
    }

    // py-doc: Node.stop
    /// Stop the node and return its summary as a dict: ``mission``, ``frames``, ``unpaired``
    /// (``[colour, depth]`` images taken without a partner), ``dropped`` (colour images that
    /// did not count), ``count``, ``published``, ``latency_median_ms``, ``latency_p95_ms``,
    /// ``stopped``.
    ///
    /// Raises:
    ///     ValueError: the node stopped on an error.
    fn stop<'py>(&mut self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        self.run.stop(py)
    }

    // py-doc: Node.__enter__
    /// The node itself (``with fruitcount.Node(...) as node:``).
    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    // py-doc: Node.__exit__
    /// Stop the node (as ``stop()``); exceptions are not suppressed.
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
            "Node({}, {} frames, count {}{})",
            if self.running() { "running" } else { "stopped" },
            self.frames(),
            self.count().map_or("none".into(), |c| c.to_string()),
            if self.published() { ", published" } else { "" }
        )
    }
}
