//! numpy arrays in and out: every check of type, dtype and shape, so that a wrong input becomes a
//! `TypeError`/`ValueError` naming the argument, and the views the detector reads without a
//! copy where the layout allows.

use numpy::{
    PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;
use std::borrow::Cow;

/// A colour image read from numpy: the array's own buffer when it is C-contiguous (no copy),
/// else a packed copy.
pub(crate) struct RgbIn<'a> {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) data: Cow<'a, [u8]>,
}

/// A depth image in metres: the array's buffer when it is C-contiguous float32, else a
/// converted copy.
pub(crate) struct DepthIn<'a> {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) data: Cow<'a, [f32]>,
}

/// The numpy arrays of one frame, kept borrowed (read-only) while the detector runs.
pub(crate) enum DepthArray<'py> {
    Metres(PyReadonlyArrayDyn<'py, f32>),
    MetresF64(PyReadonlyArrayDyn<'py, f64>),
    Millimetres(PyReadonlyArrayDyn<'py, u16>),
}

pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string())
}

pub(crate) fn as_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    what: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    obj.cast::<PyUntypedArray>().cloned().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name}: expected a numpy.ndarray {what}, got {}",
            type_name(obj)
        ))
    })
}

pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

pub(crate) fn rgb_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArrayDyn<'py, u8>> {
    let what = "of shape (H, W, 3) and dtype uint8";
    let arr = as_array(obj, "rgb", what)?;
    let shape = arr.shape().to_vec();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(PyValueError::new_err(format!(
            "rgb: expected shape (H, W, 3), got {}",
            shape_text(&shape)
        )));
    }
    let dtype = arr.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<u8>(obj.py())) {
        return Err(PyTypeError::new_err(format!(
            "rgb: expected dtype uint8, got {dtype}"
        )));
    }
    Ok(arr.cast::<PyArrayDyn<u8>>()?.readonly())
}

pub(crate) fn rgb_in<'a>(a: &'a PyReadonlyArrayDyn<'_, u8>) -> RgbIn<'a> {
    let shape = a.shape();
    let (height, width) = (shape[0], shape[1]);
    let data = match a.as_slice().ok().filter(|_| a.is_c_contiguous()) {
        Some(s) => Cow::Borrowed(s),
        // Not C-contiguous (a view, or Fortran order): packed in logical (row-major) order.
        None => Cow::Owned(a.as_array().iter().copied().collect()),
    };
    RgbIn {
        width,
        height,
        data,
    }
}

pub(crate) fn depth_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<DepthArray<'py>> {
    let what = "of shape (H, W) and dtype float32 (metres) or uint16 (millimetres)";
    let arr = as_array(obj, "depth", what)?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "depth: expected shape (H, W), got {}",
            shape_text(&shape)
        )));
    }
    let py = obj.py();
    let dtype = arr.dtype();
    if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        Ok(DepthArray::Metres(
            arr.cast::<PyArrayDyn<f32>>()?.readonly(),
        ))
    } else if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        Ok(DepthArray::MetresF64(
            arr.cast::<PyArrayDyn<f64>>()?.readonly(),
        ))
    } else if dtype.is_equiv_to(&numpy::dtype::<u16>(py)) {
        Ok(DepthArray::Millimetres(
            arr.cast::<PyArrayDyn<u16>>()?.readonly(),
        ))
    } else {
        Err(PyTypeError::new_err(format!(
            "depth: expected dtype float32 (metres, NaN = no return) or uint16 (millimetres, 0 = no return), got {dtype}"
        )))
    }
}

pub(crate) fn depth_in<'a>(a: &'a DepthArray<'_>) -> DepthIn<'a> {
    let (shape, data) = match a {
        DepthArray::Metres(a) => (
            a.shape().to_vec(),
            match a.as_slice().ok().filter(|_| a.is_c_contiguous()) {
                Some(s) => Cow::Borrowed(s),
                None => Cow::Owned(a.as_array().iter().copied().collect()),
            },
        ),
        DepthArray::MetresF64(a) => (
            a.shape().to_vec(),
            Cow::Owned(a.as_array().iter().map(|&d| d as f32).collect()),
        ),
        // The ROS 16UC1 convention: millimetres, 0 = no return.
        DepthArray::Millimetres(a) => (
            a.shape().to_vec(),
            Cow::Owned(
                a.as_array()
                    .iter()
                    .map(|&mm| {
                        if mm == 0 {
                            f32::NAN
                        } else {
                            f32::from(mm) / 1000.0
                        }
                    })
                    .collect(),
            ),
        ),
    };
    DepthIn {
        width: shape[1],
        height: shape[0],
        data,
    }
}

pub(crate) fn check_sizes(rgb: &RgbIn<'_>, depth: Option<&DepthIn<'_>>) -> PyResult<()> {
    if rgb.width == 0 || rgb.height == 0 {
        return Err(PyValueError::new_err(format!(
            "rgb: the image is empty ({}x{})",
            rgb.width, rgb.height
        )));
    }
    let Some(depth) = depth else { return Ok(()) };
    if (rgb.height, rgb.width) != (depth.height, depth.width) {
        return Err(PyValueError::new_err(format!(
            "depth: shape ({}, {}) does not match rgb's ({}, {})",
            depth.height, depth.width, rgb.height, rgb.width
        )));
    }
    Ok(())
}

pub(crate) fn as_list<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a sequence of arrays, got str"
        )));
    }
    obj.try_iter()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{name}: expected a sequence of arrays, got {}",
                type_name(obj)
            ))
        })?
        .collect()
}

pub(crate) fn matrix(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(usize, usize, Vec<f64>)> {
    let arr = as_array(obj, name, "of dtype float64 or an integer type")?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected a 2-D array, got shape {}",
            shape_text(&shape)
        )));
    }
    let py = obj.py();
    let data: Vec<f64> = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (obj, "float64"))?
        .cast::<PyArrayDyn<f64>>()?
        .readonly()
        .as_array()
        .iter()
        .copied()
        .collect();
    Ok((shape[0], shape[1], data))
}
