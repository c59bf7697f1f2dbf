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

#[pymodule]
fn _cram(m: &Bound<'_, PyModule>) -> PyResult<()> {
    convert::load_numpy(m.py())?;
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
