//! Rust values to Python objects by way of JSON (the reports are serde types).

use pyo3::prelude::*;

/// `text` (JSON) as Python objects.
pub(crate) fn loads<'py>(py: Python<'py>, text: &str) -> crate::error::Result<Bound<'py, PyAny>> {
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}
