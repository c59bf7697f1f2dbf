//! `ExperimentConfig` (the native, checked experiment config) and the config helpers: TOML
//! in and out, presets, the schema, and checks that allocate no network.

use std::path::{Path, PathBuf};

use std::any::Any;

use cram_core::experiment::{
    experiments_with_urdf, fit_experiment, joints_of, joints_of_toml, section_error, AnyLearner, ExperimentConfig,
    ExperimentError, ExperimentSet,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::controller::controller_from_python;
use crate::convert::{decode, from_python, to_json, to_python};
use crate::errors::ConfigError;
use crate::errors::{IntoPyErr, OrPyErr};
use crate::sizes::{each_size, sized, with_joints};

sized!(
    /// An experiment config of one of the seven sizes.
    #[derive(Clone, PartialEq)]
    AnyConfig,
    ExperimentConfig
);

sized!(
    /// A learner of one of the seven sizes.
    AnyLearners,
    AnyLearner
);

impl AnyConfig {
    /// The config of `N` joints, if it has that size.
    pub fn at<const N: usize>(&self) -> Option<&ExperimentConfig<N>> {
        each_size!(self, AnyConfig, c => (c as &dyn Any).downcast_ref::<ExperimentConfig<N>>())
    }

    /// The config as plain data.
    pub fn to_value(&self) -> serde_json::Value {
        each_size!(self, AnyConfig, c => cram_core::value::to_json(c).expect("configs serialise"))
    }

    pub fn to_toml(&self) -> String {
        each_size!(self, AnyConfig, c => c.to_toml())
    }

    pub fn name(&self) -> &str {
        each_size!(self, AnyConfig, c => &c.name)
    }

    pub fn trials(&self) -> usize {
        each_size!(self, AnyConfig, c => c.trials)
    }

    pub fn kind(&self) -> &'static str {
        each_size!(self, AnyConfig, c => c.controller.kind())
    }

    pub fn validate(&self) -> PyResult<()> {
        each_size!(self, AnyConfig, c => c.validate().or_py())
    }

    pub fn build(&self) -> PyResult<AnyLearners> {
        each_size!(self, AnyConfig, c => Ok(AnyLearners::from(c.build().or_py()?)))
    }
}

/// The config error of a joint count that cannot be read.
fn joints_error(e: cram_core::experiment::JointsError) -> PyErr {
    ConfigError::new_err(format!("experiment config: {e}"))
}

/// An experiment config of the size its data describes, from plain data (gains given as one
/// number or as equal numbers fitted to the arm).
fn experiment_from_value(mut value: serde_json::Value) -> PyResult<AnyConfig> {
    cram_core::experiment::expand_urdf(&mut value, std::path::Path::new(".")).or_py()?;
    let joints = joints_of(&value).map_err(joints_error)?;
    with_joints!(joints, N => {
        let mut value = value.clone();
        fit_experiment::<N>(&mut value);
        let config = decode::<ExperimentConfig<N>>("experiment config", &value)
            .map_err(|err| experiment_error::<N>(&value).unwrap_or(err))?;
        Ok(AnyConfig::from(config))
    })
}

/// An experiment config from a native `ExperimentConfig` (taken as it is) or a Python dict;
/// an error inside a tagged section (`arm`, `trajectory`, `controller`) of a dict names the
/// field at fault there ([`section_error`]).
pub fn experiment_from_python(obj: &Bound<'_, PyAny>) -> PyResult<AnyConfig> {
    if let Ok(native) = obj.cast::<PyExperimentConfig>() {
        return Ok(native.get().inner.clone());
    }
    if !obj.is_instance_of::<PyDict>() {
        // Not a dict: the decoder's own error names what is wrong.
        return from_python::<ExperimentConfig>("experiment config", obj).map(AnyConfig::from);
    }
    experiment_from_value(to_json(obj)?)
}

/// The error naming the field at fault inside a tagged section of `value`, if one is.
fn experiment_error<const N: usize>(value: &serde_json::Value) -> Option<PyErr> {
    cram_core::experiment::schema::SECTIONS.into_iter().find_map(|section| {
        let e = value.get(section).and_then(|v| section_error::<N>(section, v))?;
        Some(ConfigError::from_field(&e))
    })
}

/// `value` with `key` (dotted: `"controller.beta"`) set to `new`: a dict without its own
/// `kind` merges into the dict there field by field; anything else (a dict with a `kind`
/// replaces a tagged section whole) takes the place of the old value.
fn apply(value: &mut serde_json::Value, key: &str, new: serde_json::Value) -> PyResult<()> {
    let mut at = value;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let serde_json::Value::Object(map) = at else {
            return Err(ConfigError::new_err(format!("`{}` is not a section", parts[..i].join("."))));
        };
        if i + 1 == parts.len() {
            match (map.get_mut(*part), new) {
                (Some(old @ serde_json::Value::Object(_)), serde_json::Value::Object(fields))
                    if !fields.contains_key("kind") =>
                {
                    for (k, v) in fields {
                        apply(old, &k, v)?;
                    }
                }
                (_, new) => {
                    map.insert((*part).to_string(), new);
                }
            }
            return Ok(());
        }
        at = map.entry((*part).to_string()).or_insert_with(|| serde_json::Value::Object(Default::default()));
    }
    Ok(())
}

/// A complete, checked experiment: arm, trajectory, controller, trial settings and the number
/// of trials, every default filled in. Immutable; `replace` makes a changed copy. Checking it
/// allocates no network; a `Learner` built from it takes it as it is.
#[pyclass(name = "ExperimentConfig", module = "cram._cram", frozen)]
pub struct PyExperimentConfig {
    pub inner: AnyConfig,
}

impl PyExperimentConfig {
    fn checked(inner: AnyConfig) -> PyResult<Self> {
        inner.validate()?;
        Ok(Self { inner })
    }
}

/// The core's error of a TOML text read from `file` (if any): the file's name goes into the
/// message once, before the line and the field.
fn in_file(file: Option<&Path>, e: ExperimentError) -> PyErr {
    match (file, e) {
        (Some(file), ExperimentError::Field(f)) => ConfigError::from_field(&f.in_file(file.display().to_string())),
        (Some(file), e) => ConfigError::located(format!("{}: {e}", file.display()), &e.loc(), e.line()),
        (None, e) => e.into_py_err(),
    }
}

/// The joint count of TOML text: on per-joint fields that disagree, the count of the first, so
/// that decoding names the line and the field at fault.
fn toml_joints(text: &str) -> PyResult<usize> {
    match joints_of_toml(text) {
        None => Ok(2),
        Some(Ok(n)) => Ok(n),
        Some(Err(cram_core::experiment::JointsError::Mismatch { joints, .. })) => Ok(joints),
        Some(Err(e)) => Err(joints_error(e)),
    }
}

/// Experiments from TOML text read from `file` (if any, for messages), of the size the text
/// describes; a URDF arm's path (`arm.urdf`) is relative to `folder` (else the working folder).
fn configs_of_toml(text: &str, file: Option<&Path>, folder: Option<&Path>) -> PyResult<Vec<AnyConfig>> {
    let folder = folder.unwrap_or(Path::new("."));
    if let Some(values) = experiments_with_urdf(text, folder).map_err(|e| in_file(file, e))? {
        return values.into_iter().map(experiment_from_value).collect();
    }
    let joints = toml_joints(text)?;
    with_joints!(joints, N => Ok(ExperimentSet::<N>::from_toml(text).map_err(|e| in_file(file, e))?.into_iter().map(AnyConfig::from).collect()))
}

/// One experiment from TOML text, of the size the text describes; a URDF arm's path is
/// relative to `folder`.
fn config_of_toml(text: &str, folder: Option<&Path>) -> PyResult<AnyConfig> {
    let mut configs = configs_of_toml(text, None, folder)?;
    if configs.len() != 1 {
        return Err(ConfigError::new_err(format!(
            "expected one experiment, got {} `[[experiment]]` tables: read them with `configs_from_toml`",
            configs.len()
        )));
    }
    Ok(configs.remove(0))
}

#[pymethods]
impl PyExperimentConfig {
    /// From a config dict (missing fields take the paper's defaults), checked.
    #[new]
    #[pyo3(signature = (data = None))]
    fn new(data: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        match data {
            Some(d) => Self::checked(experiment_from_python(d)?),
            None => Ok(Self { inner: ExperimentConfig::<2>::default().into() }),
        }
    }

    /// The paper's experiment with a named preset (one of `PRESETS`).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        Ok(Self { inner: preset_config(name)?.into() })
    }

    /// One experiment from TOML text; errors name the line and the field. A URDF arm's file
    /// (`arm.urdf`) is read relative to `base_dir` (the working directory by default).
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = None))]
    fn from_toml(text: &str, base_dir: Option<PathBuf>) -> PyResult<Self> {
        Self::checked(config_of_toml(text, base_dir.as_deref())?)
    }

    /// The TOML that `from_toml` reads back to an equal config.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The number of joints of the arm.
    #[getter]
    fn joints(&self) -> usize {
        self.inner.joints()
    }

    /// The config as plain dicts and lists (a copy).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each_size!(&self.inner, AnyConfig, c => to_python(py, c))
    }

    /// A checked copy with fields replaced: keys are sections, fields or dotted paths
    /// (`trials=10`, `controller={"beta": 0.5}`, `**{"controller.beta": 0.5}`); a dict merges
    /// into the section field by field unless it carries its own `kind`.
    #[pyo3(signature = (**fields))]
    fn replace(&self, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut value = self.inner.to_value();
        if let Some(fields) = fields {
            for (k, v) in fields.iter() {
                let key: String = k.extract()?;
                apply(&mut value, &key, to_json(&v)?)?;
            }
        }
        let joints = joints_of(&value).map_err(joints_error)?;
        let inner = with_joints!(joints, N => {
            fit_experiment::<N>(&mut value);
            decode::<ExperimentConfig<N>>("experiment config", &value)
                .map(AnyConfig::from)
                .map_err(|err| experiment_error::<N>(&value).unwrap_or(err))
        })?;
        Self::checked(inner)
    }

    /// Check every section again (as building would, allocating no network).
    fn validate(&self) -> PyResult<()> {
        self.inner.validate()
    }

    /// Label used in plots, tables and result files.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// Number of learning trials.
    #[getter]
    fn trials(&self) -> usize {
        self.inner.trials()
    }

    /// The controller's kind (`controller.kind`).
    #[getter]
    fn controller_kind(&self) -> &'static str {
        self.inner.kind()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyExperimentConfig>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "ExperimentConfig(name={:?}, controller={:?}, trials={})",
            self.inner.name(),
            self.inner.kind(),
            self.inner.trials()
        )
    }
}

/// One or more experiments from TOML text (one experiment, or `[[experiment]]` tables), each
/// checked; errors name the file, the line and the field. A URDF arm's file (`arm.urdf`) is read
/// relative to the config file's folder (the working directory without a file).
#[pyfunction]
#[pyo3(signature = (text, file = None))]
pub fn experiments_from_toml(text: &str, file: Option<PathBuf>) -> PyResult<Vec<PyExperimentConfig>> {
    let folder = file.as_deref().and_then(Path::parent);
    let configs = configs_of_toml(text, file.as_deref(), folder)?;
    configs
        .into_iter()
        .map(|inner| {
            each_size!(&inner, AnyConfig, c => c.validate()).map_err(|e| in_file(file.as_deref(), e))?;
            Ok(PyExperimentConfig { inner })
        })
        .collect()
}

/// Every section, kind and field of the experiment config with its doc line and unit, as the
/// core describes them (see `cram.config_file`): `{"root": …, "structs": {type: {field: [type,
/// doc, unit]}}, "tagged": {type: {kind: [doc, payload]}}, "choices": {type: [values]}}`.
#[pyfunction]
pub fn config_schema(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_python(py, &ExperimentConfig::<2>::schema())
}

/// How many experiments this process has built (networks allocated): for tests that check a
/// run builds its experiment once.
#[pyfunction]
pub fn builds() -> usize {
    cram_core::experiment::builds()
}

/// The experiment config for a named preset (one of `PRESETS`).
#[pyfunction]
pub fn default_config<'py>(py: Python<'py>, preset: &str) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, &preset_config(preset)?)
}

/// The preset named `preset`; a former name ([`ExperimentConfig::DEPRECATED_PRESETS`]) warns.
pub(crate) fn preset_config(preset: &str) -> PyResult<ExperimentConfig> {
    if let Some(new) = ExperimentConfig::renamed_preset(preset) {
        Python::attach(|py| {
            let message = std::ffi::CString::new(format!(
                "preset `{preset}` is now `{new}`; the old name goes in the next release"
            ))
            .expect("no NUL in a preset name");
            PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyDeprecationWarning>(), &message, 1)
        })?;
    }
    ExperimentConfig::preset(preset).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown preset `{preset}`: expected one of {}",
            ExperimentConfig::preset_names().join(", ")
        ))
    })
}

/// Parse experiment TOML into a config dict (every default filled in). Errors name the line
/// and the field.
#[pyfunction]
pub fn config_from_toml<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    each_size!(&config_of_toml(text, None)?, AnyConfig, c => to_python(py, c))
}

/// Parse a TOML file holding one experiment or `[[experiment]]` tables: a list of complete
/// config dicts. Errors name the line and the field.
#[pyfunction]
pub fn configs_from_toml<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    let cs = configs_of_toml(text, None, None)?;
    let items = cs.iter().map(|c| each_size!(c, AnyConfig, c => to_python(py, c))).collect::<PyResult<Vec<_>>>()?;
    Ok(PyList::new(py, items)?.into_any())
}

/// Write several config dicts as `[[experiment]]` tables.
#[pyfunction]
pub fn configs_to_toml(configs: &Bound<'_, PyAny>) -> PyResult<String> {
    let cs = configs.try_iter()?.map(|c| experiment_from_python(&c?)).collect::<PyResult<Vec<_>>>()?;
    let Some(first) = cs.first() else { return Ok(ExperimentSet::<2>::to_toml(&[])) };
    with_joints!(first.joints(), N => {
        let same: Option<Vec<ExperimentConfig<N>>> = cs.iter().map(|c| c.at::<N>().cloned()).collect();
        same.map(|same| ExperimentSet::<N>::to_toml(&same)).ok_or_else(|| {
            ConfigError::new_err(format!("configs_to_toml: every experiment of one file drives the same number of joints (the first {N})"))
        })
    })
}

/// Write a config dict as TOML.
#[pyfunction]
pub fn config_to_toml(config: &Bound<'_, PyAny>) -> PyResult<String> {
    let c = experiment_from_python(config)?;
    Ok(c.to_toml())
}

/// Fill in defaults and check a config dict; returns the complete dict.
#[pyfunction]
pub fn normalize_config<'py>(py: Python<'py>, config: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let c = experiment_from_python(config)?;
    c.validate()?;
    each_size!(&c, AnyConfig, c => to_python(py, c))
}

/// Check a controller section (with its `kind`) as building would, on the paper's arm of its
/// kind with as many joints as its per-joint gains give (two when they fit any arm), allocating
/// no network; raises `ConfigError` naming the field.
#[pyfunction]
pub fn check_controller(config: &Bound<'_, PyAny>) -> PyResult<()> {
    let value = to_json(config)?;
    let joints = joints_of(&serde_json::json!({ "controller": value })).map_err(joints_error)?;
    with_joints!(joints, N => {
        let controller = controller_from_python::<N>(config)?;
        let config = ExperimentConfig::<N> {
            arm: controller.paper_arm(),
            trajectory: cram_core::trajectory::TrajectoryConfig::PointToPoint(Default::default()),
            controller,
            ..ExperimentConfig::default()
        };
        config.validate().or_py()
    })
}

/// Write `data` to `path` atomically (a short temporary name beside it, created with the
/// process umask, fsync when `durable`, rename; the temporary files of killed writers to that
/// path are removed first), for every file cram writes.
#[pyfunction]
#[pyo3(signature = (path, data, durable = true))]
pub fn write_atomic(py: Python<'_>, path: PathBuf, data: &[u8], durable: bool) -> PyResult<()> {
    py.detach(|| cram_core::container::write_atomic_with(&path, data, durable)).or_py()
}

/// Control periods in `duration` seconds at control period `period`, counted as every trial
/// counts them (rounded half away from zero, at least one).
#[pyfunction]
pub fn trial_steps(duration: f64, period: f64) -> PyResult<usize> {
    let duration = crate::convert::positive("duration", duration)?;
    let period = crate::convert::positive("period", period)?;
    Ok(cram_core::trial::steps_in(duration, period))
}
