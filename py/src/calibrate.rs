//! Calibration from Python: `calibrate`.

use crate::detect::params_source;
use crate::error::Result;
use fruitcount::request::CalibrateRequest;
use pyo3::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

// py-doc: calibrate
/// Learn the detector's colours, sizes and scene from labelled photos, as ``fruitcount
/// calibrate``.
///
/// The labels are COCO boxes (what Roboflow, CVAT and Label Studio export). Each species'
/// HSV range is learned from the pixels inside its boxes against those around and outside
/// them; the scene (the greenhouse's beds, or an open scene without white cards or beds), the
/// colour constancy and the least fruit size are chosen by counting the photos. Boxes with
/// ``iscrowd`` 1 may be counted or not.
///
/// Args:
///     images: the folder of the photos (PNG or JPEG); the labels' ``file_name`` are relative
///         to it.
///     labels: the COCO JSON file.
///     map: ``{category: species}`` for categories not named after a species (``"tomato"``,
///         ``"pepper"``, ``"eggplant"``, or ``"ignore"`` to leave a category out).
///     params: the parameters to start from (a dict over the defaults or a TOML path).
///     out: also write the calibrated parameters to this TOML file.
///
/// Returns:
///     The report as a dict: ``params`` (the calibrated parameters, for
///     ``count_fruits(params=...)``), ``scene``, ``colour_constancy``, ``learned``, ``photos``
///     (per photo: ``labelled``, ``before``, ``counted``), ``mean_error_before``,
///     ``mean_error``.
///
/// Raises:
///     FileNotFoundError: a labels file or photo that does not exist.
///     ValueError: labels that are not COCO, name no photo or a photo not in the folder, a
///         box outside its photo, a category that maps to no species, a photo without a box.
///         Nothing is written then.
///
/// The GIL is released while calibrating.
///
/// Example:
///     >>> r = fruitcount.calibrate("photos", "labels.json", map={"ripe": "tomato"})
///     >>> fruitcount.count_fruits(rgb, params=r["params"]).total
///     3
#[pyfunction]
#[pyo3(signature = (images, labels, *, map = None, params = None, out = None))]
pub(crate) fn calibrate<'py>(
    py: Python<'py>,
    images: PathBuf,
    labels: PathBuf,
    map: Option<BTreeMap<String, String>>,
    params: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
) -> Result<Bound<'py, PyAny>> {
    let request = CalibrateRequest {
        images,
        labels,
        map: map
            .unwrap_or_default()
            .into_iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect(),
        params: params_source(params)?,
        out,
    };
    let report = py.detach(|| request.validate()?.run())?;
    crate::convert::loads(py, &fruitcount::to_json(&report)?)
}
