//! Python bindings of `cram-core`: conversion and error mapping only. Every long computation
//! (a simulation, a whole trial) runs in Rust with the GIL released; Python never drives
//! single control steps.

use pyo3::prelude::*;

mod arm;
mod convert;
mod errors;
mod experiment;
mod network;
mod trajectory;

/// Load rust-numpy's array API now, at import, not when a trial first returns an array: its
/// loading runs Python code (NumPy's version check), where a Ctrl-C pending from the trial
/// would be raised and turned into a panic. NumPy's own Python part runs first, here, so that
/// an interrupt or a broken NumPy comes back as an ordinary import error.
fn load_numpy(py: Python<'_>) -> PyResult<()> {
    let numpy = py.import("numpy")?;
    let version = numpy.getattr("__version__")?;
    py.import("numpy.lib")?.getattr("NumpyVersion")?.call1((version,))?;
    numpy::PyArray1::<f64>::zeros(py, 0, false);
    Ok(())
}

#[pymodule]
fn _cram(m: &Bound<'_, PyModule>) -> PyResult<()> {
    load_numpy(m.py())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<arm::PyElasticArm>()?;
    m.add_class::<arm::PyRigidArm>()?;
    m.add_class::<network::PyCram>()?;
    m.add_class::<trajectory::PyTrajectory>()?;
    m.add_class::<experiment::PyLearner>()?;
    m.add_function(wrap_pyfunction!(experiment::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::config_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::config_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::configs_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::configs_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::normalize_config, m)?)?;
    Ok(())
}
