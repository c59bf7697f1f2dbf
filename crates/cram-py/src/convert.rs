//! Checked conversions between Python values and the core's static-size types. Every
//! rejection names the argument: wrong shape or non-finite → `ValueError`, not numeric →
//! `TypeError` (NumPy's own conversion error).

use nalgebra::SVector;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A 1-D float array of any length.
pub fn vector(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let arr: PyArrayLike1<'_, f64, AllowTypeChange> =
        obj.extract().map_err(|_| PyValueError::new_err(format!("`{name}` must be a 1-D array of numbers")))?;
    let v = arr.as_array().to_vec();
    finite(name, &v)?;
    Ok(v)
}

/// A 1-D float array of exactly `len` entries.
pub fn vector_len(name: &str, obj: &Bound<'_, PyAny>, len: usize) -> PyResult<Vec<f64>> {
    let v = vector(name, obj)?;
    if v.len() != len {
        return Err(PyValueError::new_err(format!("`{name}` must have shape ({len},), got ({},)", v.len())));
    }
    Ok(v)
}

/// A static-size vector.
pub fn svector<const N: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<SVector<f64, N>> {
    Ok(SVector::from_column_slice(&vector_len(name, obj, N)?))
}

/// A 2-D float array with `cols` columns, row-major, and its row count.
pub fn matrix(name: &str, obj: &Bound<'_, PyAny>, cols: usize) -> PyResult<(Vec<f64>, usize)> {
    let arr: PyArrayLike2<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|_| PyValueError::new_err(format!("`{name}` must be a 2-D array of numbers with {cols} columns")))?;
    let shape = arr.shape();
    if shape[1] != cols {
        return Err(PyValueError::new_err(format!("`{name}` must have shape (T, {cols}), got {shape:?}")));
    }
    let v: Vec<f64> = arr.as_array().iter().copied().collect();
    finite(name, &v)?;
    Ok((v, shape[0]))
}

/// A 1-D or 2-D float array with `cols` columns; returns rows, row count and whether it was 2-D.
pub fn rows(name: &str, obj: &Bound<'_, PyAny>, cols: usize) -> PyResult<(Vec<f64>, usize, bool)> {
    let ndim = obj.getattr("ndim").and_then(|n| n.extract::<usize>()).ok();
    let is_2d = match ndim {
        Some(n) => n == 2,
        None => obj.extract::<Vec<Vec<f64>>>().is_ok(),
    };
    if is_2d {
        let (v, n) = matrix(name, obj, cols)?;
        Ok((v, n, true))
    } else {
        Ok((vector_len(name, obj, cols)?, 1, false))
    }
}

/// Reject NaN and infinities.
pub fn finite(name: &str, v: &[f64]) -> PyResult<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(PyValueError::new_err(format!("`{name}` must be finite, got {} at index {i}", v[i]))),
        None => Ok(()),
    }
}

/// A finite scalar.
pub fn scalar(name: &str, x: f64) -> PyResult<f64> {
    finite(name, &[x]).map(|_| x)
}

/// A finite scalar > 0.
pub fn positive(name: &str, x: f64) -> PyResult<f64> {
    scalar(name, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(PyValueError::new_err(format!("`{name}` must be > 0, got {x}")))
    }
}

/// Two NumPy arrays returned together.
pub type ArrayPair<'py, A, B> = PyResult<(Bound<'py, PyArray1<A>>, Bound<'py, PyArray1<B>>)>;

/// A 1-D NumPy array.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A 2-D NumPy array from a row-major vector, without copying it again.
pub fn array2<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = v.len().checked_div(cols).unwrap_or(0);
    PyArray1::from_vec(py, v).reshape([rows, cols])
}

/// A serde value as a Python object (through JSON; for configs, not hot paths).
pub fn to_python<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python object as a serde value (through JSON), naming `what` in the error.
pub fn from_python<T: serde::de::DeserializeOwned>(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<T> {
    let text: String = obj.py().import("json")?.call_method1("dumps", (obj,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| crate::errors::ConfigError::new_err(format!("{what}: {e}")))
}
