//! Checked conversions between Python values and the core's static-size types. Every
//! rejection names the argument: wrong shape or non-finite → `ValueError`, not numeric →
//! `TypeError` (NumPy's own conversion error).

use nalgebra::SVector;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Load rust-numpy's array API now, at import, not when a trial first returns an array: its
/// loading runs Python code (NumPy's version check), where a Ctrl-C pending from the trial
/// would be raised and turned into a panic. NumPy's own Python part runs first, here, so that
/// an interrupt or a broken NumPy comes back as an ordinary import error.
pub fn load_numpy(py: Python<'_>) -> PyResult<()> {
    let numpy = py.import("numpy")?;
    let version = numpy.getattr("__version__")?;
    py.import("numpy.lib")?.getattr("NumpyVersion")?.call1((version,))?;
    PyArray1::<f64>::zeros(py, 0, false);
    Ok(())
}

/// Refuse complex input (NumPy would drop the imaginary part with only a warning).
fn real(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    let complex = match obj.getattr("dtype").and_then(|d| d.getattr("kind")) {
        Ok(kind) => kind.extract::<String>().is_ok_and(|k| k == "c"),
        Err(_) => obj.py().import("numpy")?.getattr("iscomplexobj")?.call1((obj,))?.is_truthy()?,
    };
    if complex {
        return Err(PyValueError::new_err(format!("`{name}` must be real, got complex values")));
    }
    Ok(())
}

/// A non-negative size argument, as `usize`: a negative or huge one is a `ConfigError` (a
/// `ValueError`) naming it, not a bare `OverflowError`. (Taken as `i128` so that any
/// plausible integer reaches this check.)
pub fn size(name: &str, value: i128) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| {
        crate::errors::ConfigError::new_err(format!("`{name}` must be an integer in 0..={}, got {value}", usize::MAX))
    })
}

/// An empty buffer with room for `n` numbers, or `MemoryError` naming `what`. Every buffer
/// whose size a caller chooses is allocated through here (or [`zeros`]), never by an
/// infallible `vec!` or `to_vec`, which abort the whole process when the memory (say, an
/// address-space limit) runs out, where NumPy raises `MemoryError`.
pub fn with_capacity(what: &str, n: usize) -> PyResult<Vec<f64>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        let mib = n as f64 * std::mem::size_of::<f64>() as f64 / (1u64 << 20) as f64;
        pyo3::exceptions::PyMemoryError::new_err(format!("`{what}`: cannot allocate {n} numbers ({mib:.1} MiB)"))
    })?;
    Ok(v)
}

/// `n` zeros (`n` = `count × width`, checked), or `MemoryError` naming `what`.
pub fn zeros(what: &str, count: usize, width: usize) -> PyResult<Vec<f64>> {
    let n = count.checked_mul(width).ok_or_else(|| {
        pyo3::exceptions::PyMemoryError::new_err(format!("`{what}`: {count} × {width} numbers is too many"))
    })?;
    let mut v = with_capacity(what, n)?;
    v.resize(n, 0.0);
    Ok(v)
}

/// A 1-D float array of any length.
pub fn vector(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    real(name, obj)?;
    let arr: PyArrayLike1<'_, f64, AllowTypeChange> =
        obj.extract().map_err(|_| PyValueError::new_err(format!("`{name}` must be a 1-D array of numbers")))?;
    let view = arr.as_array();
    let mut v = with_capacity(name, view.len())?;
    v.extend(view.iter().copied());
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

/// Exactly `out.len()` finite numbers from a 1-D array into `out`. A contiguous float64 NumPy
/// array is copied straight out (the per-period path of a loop driven from Python); anything
/// else is converted and checked as [`vector_len`] does.
#[inline]
pub fn read_into(name: &str, obj: &Bound<'_, PyAny>, out: &mut [f64]) -> PyResult<()> {
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        // SAFETY: the GIL is held and no Python code runs until the copy below is done, so
        // nothing can write to or free the array's memory while the slice lives.
        if let Ok(s) = unsafe { arr.as_slice() } {
            if s.len() != out.len() {
                return Err(PyValueError::new_err(format!(
                    "`{name}` must have shape ({},), got ({},)",
                    out.len(),
                    s.len()
                )));
            }
            out.copy_from_slice(s);
            return finite(name, out);
        }
    }
    out.copy_from_slice(&vector_len(name, obj, out.len())?);
    Ok(())
}

/// [`read_into`] for an arm of `joints` joints: a wrong length names the joint count too.
pub fn read_joints(name: &str, obj: &Bound<'_, PyAny>, out: &mut [f64], joints: usize) -> PyResult<()> {
    let py = obj.py();
    read_into(name, obj, out).map_err(|e| {
        let message = e.value(py).to_string();
        if e.is_instance_of::<PyValueError>(py) && message.contains("must have shape") {
            PyValueError::new_err(format!("{message} (an arm of {joints} joints)"))
        } else {
            e
        }
    })
}

/// A vector of one value per joint of an arm of `N` joints (a wrong length names `N`).
pub fn joint_vector<const N: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<SVector<f64, N>> {
    let mut v = SVector::<f64, N>::zeros();
    read_joints(name, obj, v.as_mut_slice(), N)?;
    Ok(v)
}

/// A 2-D float array with `cols` columns, row-major, and its row count.
pub fn matrix(name: &str, obj: &Bound<'_, PyAny>, cols: usize) -> PyResult<(Vec<f64>, usize)> {
    real(name, obj)?;
    let arr: PyArrayLike2<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|_| PyValueError::new_err(format!("`{name}` must be a 2-D array of numbers with {cols} columns")))?;
    let shape = arr.shape();
    if shape[1] != cols {
        return Err(PyValueError::new_err(format!("`{name}` must have shape (T, {cols}), got {shape:?}")));
    }
    let view = arr.as_array();
    let mut v = with_capacity(name, view.len())?;
    v.extend(view.iter().copied());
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

/// `FileNotFoundError` for a missing file, before any format error.
pub fn existing_file(path: &std::path::Path) -> PyResult<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!("no such file: {}", path.display())))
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

/// A serde value as a Python object, through the core's one value tree (for configs, not hot
/// paths): maps as dicts in their field order, a non-finite float as `None` (as JSON has it).
pub fn to_python<'py, T: serde::Serialize + ?Sized>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let tree = cram_core::value::to_value(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    tree_to_python(py, &tree)
}

fn tree_to_python<'py>(py: Python<'py>, value: &cram_core::value::Value) -> PyResult<Bound<'py, PyAny>> {
    use cram_core::value::Value;
    use pyo3::types::{PyDict, PyList};
    use pyo3::IntoPyObjectExt;
    match value {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::I64(i) => i.into_bound_py_any(py),
        Value::U64(u) => u.into_bound_py_any(py),
        Value::F64(x) if x.is_finite() => x.into_bound_py_any(py),
        Value::F64(_) => Ok(py.None().into_bound(py)),
        Value::String(s) => s.into_bound_py_any(py),
        Value::Seq(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(tree_to_python(py, item)?)?;
            }
            Ok(list.into_any())
        }
        Value::Map(entries) => {
            let dict = PyDict::new(py);
            for (k, v) in entries {
                dict.set_item(k, tree_to_python(py, v)?)?;
            }
            Ok(dict.into_any())
        }
    }
}

/// A Python value as JSON, refusing non-finite floats with the path of the offending field.
pub fn to_json(obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    to_json_at(obj, "")
}

fn to_json_at(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
    let here = |p: &str| if p.is_empty() { "(top level)".to_string() } else { p.to_string() };
    if obj.is_none() {
        return Ok(serde_json::Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(serde_json::Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(i.into());
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(u.into());
        }
        return Err(crate::errors::ConfigError::new_err(format!("`{}`: integer out of range", here(path))));
    }
    if obj.is_instance_of::<PyFloat>() || obj.hasattr("__float__")? && !obj.is_instance_of::<PyString>() {
        if let Ok(x) = obj.extract::<f64>() {
            return serde_json::Number::from_f64(x).map(serde_json::Value::Number).ok_or_else(|| {
                crate::errors::ConfigError::new_err(format!("`{}` must be finite, got {x}", here(path)))
            });
        }
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(serde_json::Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k.str()?.extract()?;
            let sub = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            map.insert(key, to_json_at(&v, &sub)?);
        }
        return Ok(serde_json::Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() || obj.hasattr("tolist")? {
        let items = if obj.hasattr("tolist")? { obj.call_method0("tolist")? } else { obj.clone() };
        if let Ok(seq) = items.try_iter() {
            let mut out = Vec::new();
            for (i, v) in seq.enumerate() {
                out.push(to_json_at(&v?, &format!("{}[{i}]", here(path)))?);
            }
            return Ok(serde_json::Value::Array(out));
        }
    }
    Err(crate::errors::ConfigError::new_err(format!(
        "`{}`: unsupported value of type {}",
        here(path),
        obj.get_type().name()?
    )))
}

/// A Python object (dicts, lists, numbers, strings) as a serde value, naming `what` and the
/// path of the offending field in every error.
pub fn from_python<T: serde::de::DeserializeOwned>(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<T> {
    decode(what, &to_json(obj)?)
}

/// [`from_python`] of plain data already converted.
pub fn decode<T: serde::de::DeserializeOwned>(what: &str, value: &serde_json::Value) -> PyResult<T> {
    cram_core::value::from_json(value).map_err(|e| {
        // `what` is a section of the experiment config, or the whole of it.
        let mut loc = match what {
            "experiment config" => Vec::new(),
            section => cram_core::experiment::schema::parse_dotted(section),
        };
        loc.extend(e.loc());
        let field = cram_core::experiment::FieldError::at(loc, e.message());
        crate::errors::ConfigError::from_field(&field)
    })
}
