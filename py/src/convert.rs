//! Rust values to Python objects by way of JSON (the reports are serde types).

use pyo3::prelude::*;

/// `text` (JSON) as Python objects.
pub(crate) fn loads<'py>(py: Python<'py>, text: &str) -> crate::error::Result<Bound<'py, PyAny>> {
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}

/// `camera=`: None (the ideal camera), a shipped profile's name or a profile file (str or
/// path), or a dict of profile fields over the ideal camera's.
/// A fault profile from Python: None, a profile file, or a dict of ``kind`` (or
/// ``kind.key``) to a number; as (file, `kind=value` items).
pub(crate) fn fault_source(
    faults: Option<&Bound<'_, PyAny>>,
) -> crate::error::Result<(Option<std::path::PathBuf>, Vec<String>)> {
    use pyo3::types::PyDict;
    let Some(obj) = faults.filter(|o| !o.is_none()) else {
        return Ok((None, Vec::new()));
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut items = Vec::new();
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value: f64 = v.extract().map_err(|_| {
                fruitcount::Error::Usage(format!(
                    "faults: `{key}` must be a number, got {}",
                    crate::arrays::type_name(&v)
                ))
            })?;
            items.push(format!("{key}={value}"));
        }
        return Ok((None, items));
    }
    if let Ok(path) = obj.extract::<std::path::PathBuf>() {
        return Ok((Some(path), Vec::new()));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "faults: expected None, a fault profile file, or a dict of kind to rate, got {}",
        crate::arrays::type_name(obj)
    ))
    .into())
}

pub(crate) fn camera_source(
    camera: Option<&Bound<'_, PyAny>>,
) -> crate::error::Result<fruitcount::cameras::CameraSource> {
    use fruitcount::cameras::{self, CameraSource};
    use pyo3::types::PyDict;
    let Some(obj) = camera.filter(|o| !o.is_none()) else {
        return Ok(CameraSource::Ideal);
    };
    if obj.is_instance_of::<PyDict>() {
        let text: String = obj
            .py()
            .import("json")?
            .call_method1("dumps", (obj,))?
            .extract()?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| fruitcount::Error::Usage(format!("camera: {e}")))?;
        return Ok(CameraSource::Given(cameras::from_json(v)?));
    }
    if let Ok(path) = obj.extract::<std::path::PathBuf>() {
        return Ok(CameraSource::Named(path.display().to_string()));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "camera: expected None, a profile name or file, or a dict, got {}",
        crate::arrays::type_name(obj)
    ))
    .into())
}
