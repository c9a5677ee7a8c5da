//! NumPy arrays in: contiguous float64 arrays are read in place (no copy), float32 and strided
//! arrays are converted once, anything else is a TypeError naming the argument.

use numpy::{
    PyArray1, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray1, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// One per-particle array as the renderer reads it.
pub enum Column<'py> {
    /// The caller's own memory.
    Borrowed(PyReadonlyArray1<'py, f64>),
    /// A converted copy (float32, or a strided view).
    Owned(Vec<f64>),
}

impl Column<'_> {
    pub fn as_slice(&self) -> &[f64] {
        match self {
            // Only built for contiguous arrays (checked in `column`).
            Column::Borrowed(a) => a.as_slice().unwrap_or(&[]),
            Column::Owned(v) => v,
        }
    }

    pub fn is_borrowed(&self) -> bool {
        matches!(self, Column::Borrowed(_))
    }
}

/// `obj` (an array, or anything `numpy.asarray` takes) as a 1-D float column named `name`.
pub fn column<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Column<'py>> {
    let py = obj.py();
    let array = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => {
            let converted = py
                .import("numpy")?
                .call_method1("asarray", (obj,))
                .map_err(|e| {
                    PyTypeError::new_err(format!(
                        "{name}: cannot be read as an array of numbers ({e})"
                    ))
                })?;
            converted.cast_into::<PyUntypedArray>()?
        }
    };
    if array.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected a 1-D array (one value per particle), got shape {:?}",
            array.shape()
        )));
    }
    let dtype = array.dtype();
    if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        let a = array.cast::<PyArray1<f64>>()?.readonly();
        if a.as_slice().is_ok() {
            return Ok(Column::Borrowed(a));
        }
        return Ok(Column::Owned(a.as_array().iter().copied().collect()));
    }
    if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        let a = array.cast::<PyArray1<f32>>()?.readonly();
        return Ok(Column::Owned(
            a.as_array().iter().map(|&v| f64::from(v)).collect(),
        ));
    }
    Err(PyTypeError::new_err(format!(
        "{name}: arrays of {} are not accepted; pass float64 (read without copying) or float32",
        dtype.str()?
    )))
}

/// An optional column: `None` stays `None`.
pub fn optional<'py>(name: &str, obj: Option<&Bound<'py, PyAny>>) -> PyResult<Option<Column<'py>>> {
    obj.filter(|o| !o.is_none())
        .map(|o| column(name, o))
        .transpose()
}

/// A per-particle quantity must be finite: a NaN would spread over its footprint silently.
pub fn check_finite(name: &str, a: &[f64]) -> PyResult<()> {
    match a.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(PyValueError::new_err(format!(
            "{name}: particle {i} has the value {} (not finite)",
            a[i]
        ))),
        None => Ok(()),
    }
}
