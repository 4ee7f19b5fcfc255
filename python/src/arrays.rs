//! numpy in and out: any array-like becomes a contiguous `float64` array, checked for shape and
//! finiteness with the field named in the error.

use numpy::{PyArray1, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors;

/// `numpy.ascontiguousarray(obj, dtype=float64)`.
fn as_float_array<'py>(obj: &Bound<'py, PyAny>, field: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.getattr("ascontiguousarray")?
        .call1((obj, "float64"))
        .map_err(|e| errors::input(format!("`{field}`: not an array of numbers: {e}")))
}

/// A one-dimensional array of numbers as a `Vec` (NaN and infinities are kept; see
/// [`finite_vec`]).
pub(crate) fn vec_f64(obj: &Bound<'_, PyAny>, field: &str) -> PyResult<Vec<f64>> {
    let arr = as_float_array(obj, field)?;
    let arr: PyReadonlyArray1<'_, f64> = arr.extract().map_err(|_| {
        let shape = arr
            .getattr("shape")
            .map(|s| s.to_string())
            .unwrap_or_default();
        errors::input(format!(
            "`{field}`: expected a one-dimensional array, got shape {shape}"
        ))
    })?;
    match arr.as_slice() {
        Ok(s) => Ok(s.to_vec()),
        Err(_) => Ok(arr.as_array().iter().copied().collect()),
    }
}

/// As [`vec_f64`], and every value finite (the error names the first bad index).
pub(crate) fn finite_vec(obj: &Bound<'_, PyAny>, field: &str) -> PyResult<Vec<f64>> {
    let v = vec_f64(obj, field)?;
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(errors::input(format!(
            "`{field}`[{i}] is {x}: expected a finite number"
        )));
    }
    Ok(v)
}

/// A float or an array of floats in; the same shape out, `f` applied element-wise.
pub(crate) fn map_f64<'py>(
    obj: &Bound<'py, PyAny>,
    field: &str,
    f: impl Fn(f64) -> f64,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(x) = obj.extract::<f64>()
        && !obj.hasattr("shape")?
    {
        return Ok(pyo3::types::PyFloat::new(obj.py(), f(x)).into_any());
    }
    let arr = as_float_array(obj, field)?;
    let shape = arr.getattr("shape")?;
    let flat = arr.call_method1("reshape", (-1,))?;
    let flat: PyReadonlyArray1<'_, f64> = flat.extract()?;
    let out: Vec<f64> = flat.as_array().iter().map(|&x| f(x)).collect();
    debug_assert_eq!(out.len(), flat.len());
    PyArray1::from_vec(obj.py(), out)
        .into_any()
        .call_method1("reshape", (shape,))
}

/// As [`map_f64`] for a fallible `f`: the first element it refuses is an error naming its
/// index (flat, row-major) and `f`'s reason.
pub(crate) fn try_map_f64<'py, E: std::fmt::Display>(
    obj: &Bound<'py, PyAny>,
    field: &str,
    f: impl Fn(f64) -> Result<f64, E>,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(x) = obj.extract::<f64>()
        && !obj.hasattr("shape")?
    {
        let y = f(x).map_err(|e| errors::input(format!("`{field}`: {e}")))?;
        return Ok(pyo3::types::PyFloat::new(obj.py(), y).into_any());
    }
    let arr = as_float_array(obj, field)?;
    let shape = arr.getattr("shape")?;
    let flat = arr.call_method1("reshape", (-1,))?;
    let flat: PyReadonlyArray1<'_, f64> = flat.extract()?;
    let mut out = Vec::with_capacity(flat.len());
    for (i, &x) in flat.as_array().iter().enumerate() {
        out.push(f(x).map_err(|e| errors::input(format!("`{field}`[{i}]: {e}")))?);
    }
    PyArray1::from_vec(obj.py(), out)
        .into_any()
        .call_method1("reshape", (shape,))
}

/// A `Vec` as a new numpy array.
pub(crate) fn to_np<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}
