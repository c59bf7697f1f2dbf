//! Python bindings of `cram-core`: conversion and error mapping only. Every long computation
//! (a simulation, a whole trial) runs in Rust with the GIL released. A `Controller` is also
//! stepped one control period at a time from Python, against any plant, by the same core
//! function the built-in trial calls.

use pyo3::prelude::*;

mod arm;
mod controller;
mod convert;
mod errors;
mod experiment;
mod interrupt;
mod learner;
mod network;
mod robot;
mod sizes;
mod trajectory;

#[pymodule]
fn _cram(m: &Bound<'_, PyModule>) -> PyResult<()> {
    convert::load_numpy(m.py())?;
    errors::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Names defined once in the core, read by Python.
    let schemes: Vec<&str> = cram_core::controller::Scheme::ALL.iter().map(|s| s.label()).collect();
    m.add("SCHEMES", pyo3::types::PyTuple::new(m.py(), schemes)?)?;
    let paper: Vec<&str> = cram_core::controller::Scheme::PAPER.iter().map(|s| s.label()).collect();
    m.add("PAPER_SCHEMES", pyo3::types::PyTuple::new(m.py(), paper)?)?;
    let kinds = cram_core::experiment::ControllerConfig::KINDS;
    m.add("CONTROLLER_KINDS", pyo3::types::PyTuple::new(m.py(), kinds.iter().map(|k| (k.kind, k.arm)))?)?;
    m.add("CONTROLLER_LABELS", pyo3::types::PyTuple::new(m.py(), kinds.iter().map(|k| (k.kind, k.label)))?)?;
    let renamed = cram_core::experiment::ExperimentConfig::DEPRECATED_PRESETS;
    m.add("RENAMED_PRESETS", pyo3::types::PyTuple::new(m.py(), renamed)?)?;
    let metrics: Vec<_> =
        cram_core::trial::TrialMetrics::FIELDS.iter().map(|f| (f.name, f.unit, f.count, f.display)).collect();
    m.add("METRIC_FIELDS", pyo3::types::PyTuple::new(m.py(), metrics)?)?;
    m.add("LOG_FIELDS", pyo3::types::PyTuple::new(m.py(), cram_core::trial::TrialLog::COLUMNS)?)?;
    m.add("PRESETS", pyo3::types::PyTuple::new(m.py(), cram_core::experiment::ExperimentConfig::preset_names())?)?;
    m.add_class::<arm::PyElasticArm>()?;
    m.add_class::<arm::PyRigidArm>()?;
    m.add_class::<robot::PyUrdfArm>()?;
    m.add_class::<network::PyCram>()?;
    m.add_class::<trajectory::PyTrajectory>()?;
    m.add_class::<learner::PyLearner>()?;
    m.add_class::<controller::PyController>()?;
    m.add_function(wrap_pyfunction!(experiment::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::config_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::config_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::configs_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::configs_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::normalize_config, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::write_atomic, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::trial_steps, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::experiments_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::builds, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::check_controller, m)?)?;
    m.add_class::<experiment::PyExperimentConfig>()?;
    Ok(())
}
