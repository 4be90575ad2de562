//! One mapping from the library's errors to Python exceptions, as polars'
//! `crates/polars-python/src/error.rs` does: every binding returns [`PyResult`] built through
//! here, so a failure of one kind raises the same exception class from every function.
//!
//! | [`ErrorKind`] | exception |
//! |---|---|
//! | `Usage` (bad input) | `ValueError` |
//! | `NotFound` | `FileNotFoundError` |
//! | `PermissionDenied` | `PermissionError` |
//! | `Io` | `OSError` |
//! | `Internal` | `RuntimeError` |
//!
//! Wrong argument types are `TypeError`s raised where the arguments are converted
//! ([`crate::arrays`]).

use fruitcount::ErrorKind;
use pyo3::PyErr;
use pyo3::exceptions::{
    PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError,
};

/// A binding's failure: the library's, or Python's own.
pub(crate) enum Error {
    /// From the library.
    Core(fruitcount::Error),
    /// From Python (a conversion, a callback).
    Py(PyErr),
}

/// The bindings' result type.
pub(crate) type Result<T> = std::result::Result<T, Error>;

impl From<fruitcount::Error> for Error {
    fn from(e: fruitcount::Error) -> Self {
        Error::Core(e)
    }
}

impl From<fruitcount::vision::VisionError> for Error {
    fn from(e: fruitcount::vision::VisionError) -> Self {
        Error::Core(e.into())
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Py(e)
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> Self {
        match e {
            Error::Py(e) => e,
            Error::Core(e) => exception(e.kind(), e.to_string()),
        }
    }
}

/// The exception of `kind` with `message`.
pub(crate) fn exception(kind: ErrorKind, message: String) -> PyErr {
    match kind {
        ErrorKind::Usage => PyValueError::new_err(message),
        ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        ErrorKind::Io => PyOSError::new_err(message),
        ErrorKind::Internal => PyRuntimeError::new_err(message),
    }
}

/// `e` with `prefix: ` before its message (naming the argument or the frame it is about),
/// of the same kind.
pub(crate) fn prefixed(prefix: &str, e: fruitcount::Error) -> PyErr {
    exception(e.kind(), format!("{prefix}: {e}"))
}
