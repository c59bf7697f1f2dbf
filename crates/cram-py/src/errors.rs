//! The binding's exceptions (re-exported by `cram.errors`), and the one bridge from the core's
//! typed errors to them: invalid parameters and configs → `ConfigError` (a `ValueError`), damaged or
//! foreign files → `CheckpointError` (a `ValueError`), a full network memory →
//! `CapacityError` (a `RuntimeError`), file-system failures → `OSError`; a learner used by
//! another thread's trial → `BusyError` (a `RuntimeError`).

use cram_core::container::ContainerError;
use cram_core::controller::ControllerError;
use cram_core::experiment::{ExperimentError, FieldError, Key};
use cram_core::network::NetworkError;
use cram_core::plant::PlantError;
use cram_core::trajectory::TrajectoryError;
use pyo3::exceptions::{PyException, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use pyo3::PyErr;

/// The module's exception classes, made once at import: each needs two bases (`CramError`
/// and the builtin it also is), which `create_exception!` cannot give.
macro_rules! exceptions {
    ($($(#[$doc:meta])* $name:ident($($base:ident),+) = $text:literal;)+) => {
        $(
            $(#[$doc])*
            pub struct $name;

            // Not every class is raised directly (`CramError` is a base).
            #[allow(dead_code)]
            impl $name {
                fn cell() -> &'static PyOnceLock<Py<PyType>> {
                    static CELL: PyOnceLock<Py<PyType>> = PyOnceLock::new();
                    &CELL
                }

                /// The error with `message` (a `RuntimeError` if the module was never imported,
                /// which cannot happen where an error is raised).
                pub fn new_err(message: impl Into<String>) -> PyErr {
                    let message = message.into();
                    Python::attach(|py| match Self::cell().get(py) {
                        Some(ty) => PyErr::from_type(ty.bind(py).clone(), message),
                        None => PyRuntimeError::new_err(message),
                    })
                }
            }
        )+

        /// Make the classes and add them to the module (bases first: the list is in order).
        pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
            let py = m.py();
            let make = py.import("builtins")?.getattr("type")?;
            $(
                let bases: Vec<Bound<'_, PyAny>> = vec![$(exceptions!(@base py, $base)),+];
                let namespace = PyDict::new(py);
                namespace.set_item("__module__", "cram._cram")?;
                namespace.set_item("__doc__", $text)?;
                if stringify!($name) == "ConfigError" {
                    // Where the fault is, when it is one field's (set on each error raised).
                    namespace.set_item("loc", PyTuple::empty(py))?;
                    namespace.set_item("line", py.None())?;
                }
                let ty = make.call1((stringify!($name), PyTuple::new(py, bases)?, namespace))?.cast_into::<PyType>()?;
                $name::cell().get_or_init(py, || ty.clone().unbind());
                m.add(stringify!($name), ty)?;
            )+
            Ok(())
        }
    };
    (@base $py:ident, Exception) => { $py.get_type::<PyException>().into_any() };
    (@base $py:ident, ValueError) => { $py.get_type::<PyValueError>().into_any() };
    (@base $py:ident, RuntimeError) => { $py.get_type::<PyRuntimeError>().into_any() };
    (@base $py:ident, $own:ident) => {
        $own::cell().get($py).expect("bases are made first").bind($py).clone().into_any()
    };
}

exceptions! {
    /// Base of everything cram raises on purpose.
    CramError(Exception) = "Base class of cram's errors.";
    /// An invalid parameter, config or input value.
    ConfigError(CramError, ValueError) =
        "A parameter, config field or input value is out of range; the message names it.";
    /// A damaged, foreign or future-version file.
    CheckpointError(CramError, ValueError) =
        "A saved network or learner checkpoint is truncated, corrupted or of a newer format.";
    /// A network's memory is full.
    CapacityError(CramError, RuntimeError) = "A network's memory reached its ``max_cells``.";
    /// A learner running a trial in another thread.
    BusyError(CramError, RuntimeError) =
        "A learner is running a trial in another thread: it cannot run another or be saved now (its read-only calls still answer).";
}

/// Map a core error to its Python exception.
pub trait IntoPyErr {
    fn into_py_err(self) -> PyErr;
}

impl IntoPyErr for PlantError {
    fn into_py_err(self) -> PyErr {
        ConfigError::new_err(self.to_string())
    }
}

impl IntoPyErr for TrajectoryError {
    fn into_py_err(self) -> PyErr {
        ConfigError::new_err(self.to_string())
    }
}

impl IntoPyErr for ContainerError {
    fn into_py_err(self) -> PyErr {
        match self {
            // errno, text, file name: Python's OSError then reads as `[Errno 28] …: 'path'`.
            ContainerError::Io { path, reason, errno: Some(errno) } => PyOSError::new_err((errno, reason, path)),
            ContainerError::Io { .. } => PyOSError::new_err(self.to_string()),
            other => CheckpointError::new_err(other.to_string()),
        }
    }
}

impl IntoPyErr for NetworkError {
    fn into_py_err(self) -> PyErr {
        match &self {
            NetworkError::MemoryFull { .. } => CapacityError::new_err(self.to_string()),
            NetworkError::OutOfMemory { .. } => pyo3::exceptions::PyMemoryError::new_err(self.to_string()),
            NetworkError::Format(_) => CheckpointError::new_err(self.to_string()),
            NetworkError::Io(_) => PyOSError::new_err(self.to_string()),
            _ => ConfigError::new_err(self.to_string()),
        }
    }
}

impl IntoPyErr for ControllerError {
    fn into_py_err(self) -> PyErr {
        match self {
            ControllerError::Network { source, .. } => source.into_py_err(),
            other => ConfigError::new_err(other.to_string()),
        }
    }
}

impl ConfigError {
    /// The error with `message`, at the field `loc` (keys from the top of the config; Python
    /// sees `.loc`, a tuple of names and indices) and, when read from a file, its `line`.
    pub fn located(message: impl Into<String>, loc: &[Key], line: Option<usize>) -> PyErr {
        let err = Self::new_err(message);
        Python::attach(|py| {
            let keys: Vec<Bound<'_, PyAny>> = loc
                .iter()
                .map(|k| match k {
                    Key::Field(f) => pyo3::types::PyString::new(py, f).into_any(),
                    Key::Index(i) => pyo3::types::PyInt::new(py, *i).into_any(),
                })
                .collect();
            let value = err.value(py);
            value.setattr("loc", PyTuple::new(py, keys)?)?;
            value.setattr("line", line)?;
            Ok::<_, PyErr>(())
        })
        .err()
        .unwrap_or(err)
    }

    /// A located field error of the core, as it reads.
    pub fn from_field(e: &FieldError) -> PyErr {
        Self::located(e.to_string(), &e.loc, e.line())
    }
}

impl IntoPyErr for ExperimentError {
    fn into_py_err(self) -> PyErr {
        match self {
            ExperimentError::Checkpoint(e) => e.into_py_err(),
            other => ConfigError::located(other.to_string(), &other.loc(), other.line()),
        }
    }
}

impl IntoPyErr for cram_core::experiment::StepError {
    fn into_py_err(self) -> PyErr {
        match self {
            Self::State(e) => e.into_py_err(),
            Self::Controller(e) => e.into_py_err(),
        }
    }
}

/// `result.map_err(IntoPyErr::into_py_err)`, shorter.
pub trait OrPyErr<T> {
    fn or_py(self) -> pyo3::PyResult<T>;
}

impl<T, E: IntoPyErr> OrPyErr<T> for Result<T, E> {
    fn or_py(self) -> pyo3::PyResult<T> {
        self.map_err(IntoPyErr::into_py_err)
    }
}
