//! ROS 2 recordings from Python: `replay`.

use crate::detect::params_source;
use crate::error::Result;
use fruitcount::request::ReplayRequest;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

// py-doc: replay
/// Count fruit in a ROS 2 recording (MCAP with CDR messages), as ``fruitcount replay``.
///
/// Colour (``sensor_msgs/msg/Image`` rgb8, bgr8, rgba8, bgra8, or a JPEG/PNG
/// ``CompressedImage``) and depth (32FC1 metres, 16UC1 millimetres, or ``compressedDepth``) are
/// paired by stamp (mutual nearest) and every pair is counted. With ``nav_msgs/msg/Odometry``
/// each frame's fruit are located in the greenhouse (the camera mount from ``/tf_static``,
/// else the ICUAS airframe's; the intrinsics from ``camera_info``) and views of one fruit
/// merged.
///
/// Args:
///     path: the recording.
///     rgb_topic: the colour topic (default: the first of its kind).
///     depth_topic: the depth topic (default: the first of its kind).
///     no_depth: count the colour images alone, for a recording without a depth camera (the
///         plant plane's distance from the cards' width).
///     odom_topic: the odometry topic (default: ``/red/odometry``, else the only one).
///     fruit: count only this species (default: the recording's ``/red/plants_beds``
///         mission, else all three).
///     params: detector parameters: the path of a TOML file like ``data/detector.toml``.
///     pair_tolerance_s: the largest stamp difference of a colour/depth pair, seconds.
///     partial_ok: return what was read from a damaged file, with ``stopped`` saying where
///         it ended, instead of raising.
///     sheet: also write a PNG of the frames (up to about 48) with their detections boxed.
///
/// Returns:
///     The report as a dict: ``frames``, ``count``, ``per_bed``, ``recorded_count``,
///     ``stopped``, ...
///
/// Raises:
///     FileNotFoundError: a file that does not exist.
///     ValueError: a file that is not MCAP, a topic that does not exist, an unsupported
///         encoding, colour without depth (unless ``no_depth``), a damaged file (unless
///         ``partial_ok``).
///
/// The GIL is released while the recording is read.
///
/// Example:
///     >>> fruitcount.run_mission("Tomato 2 3", record="m.mcap").count
///     4
///     >>> fruitcount.replay("m.mcap")["count"]
///     4
#[pyfunction]
#[pyo3(signature = (path, *, rgb_topic = None, depth_topic = None, no_depth = false, odom_topic = None, fruit = None, params = None, pair_tolerance_s = 0.02, partial_ok = false, sheet = None))]
pub(crate) fn replay<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    rgb_topic: Option<String>,
    depth_topic: Option<String>,
    no_depth: bool,
    odom_topic: Option<String>,
    fruit: Option<String>,
    params: Option<&Bound<'py, PyAny>>,
    pair_tolerance_s: f64,
    partial_ok: bool,
    sheet: Option<std::path::PathBuf>,
) -> Result<Bound<'py, PyAny>> {
    let request = ReplayRequest {
        file: path.clone(),
        rgb_topic,
        depth_topic,
        no_depth,
        odom_topic,
        fruit,
        params: params_source(params)?,
        pair_tolerance_s,
        sheet,
    };
    let report = py.detach(|| request.validate()?.run())?;
    if let (Some(s), false) = (&report.stopped, partial_ok) {
        return Err(PyValueError::new_err(format!(
            "{}: {s} (partial_ok=True returns what was read)",
            path.display()
        ))
        .into());
    }
    crate::convert::loads(py, &fruitcount::to_json(&report)?)
}
