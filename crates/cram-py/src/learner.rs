//! `Learner` (the native learner behind `cram.Learner`): it owns its controller, runs one
//! whole trial per call with the GIL released, and saves or restores checkpoints.

use std::path::PathBuf;
use std::sync::Mutex;

use std::any::Any;

use cram_core::experiment::{checkpoint_joints, AnyLearner};
use cram_core::trial::{MetricValue, TrialConfig, TrialLog, TrialMetrics, TrialStatus};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::controller::{
    arm_config, controller_from_python, experiment_of_parts, joints_of_parts, trial_config, with_arm_limits, Built,
    Builts, PyController,
};
use crate::convert::{array2, from_python, to_python};
use crate::errors::{BusyError, OrPyErr};
use crate::experiment::{experiment_from_python, AnyConfig, AnyLearners};
use crate::interrupt::{detach_interruptible, Stopped};
use crate::sizes::{each_size, each_size_pair, with_joints};
use crate::trajectory::PyTrajectory;

pub fn metrics_dict<'py>(py: Python<'py>, m: &TrialMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("status", m.status.label())?;
    d.set_item("message", m.status.message())?;
    d.set_item("status_time", m.status.time())?;
    for (field, value) in TrialMetrics::FIELDS.iter().zip(m.values()) {
        match value {
            MetricValue::Count(n) => d.set_item(field.name, n)?,
            MetricValue::Real(x) => d.set_item(field.name, x)?,
        }
    }
    Ok(d)
}

fn log_dict(py: Python<'_>, log: TrialLog) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, values, width) in log.into_columns() {
        // `t` is one column; every other series is 2-D, also with one joint: (T, 1).
        if name == "t" {
            d.set_item(name, numpy::PyArray1::from_vec(py, values))?;
        } else {
            d.set_item(name, array2(py, values, width)?)?;
        }
    }
    Ok(d)
}

/// What read-only calls see of a learner: updated after every trial, so they answer at once
/// while a trial runs in another thread.
struct View {
    trials_run: usize,
    stored_cells: usize,
    weight_norm: f64,
    history: Vec<TrialMetrics>,
}

impl View {
    fn of<const N: usize>(learner: &AnyLearner<N>) -> Self {
        Self {
            trials_run: learner.trials_run(),
            stored_cells: learner.stored_cells(),
            weight_norm: learner.weight_norm(),
            history: learner.history().to_vec(),
        }
    }
}

/// A learner: arm, trajectory and controller of one experiment, with what it has learned.
/// Read-only calls (config, counts, history) work at any time, also while a trial runs in
/// another thread; a second trial or a save meanwhile raises `BusyError`.
#[pyclass(name = "Learner", module = "cram._cram", frozen)]
pub struct PyLearner {
    config: AnyConfig,
    inner: Mutex<AnyLearners>,
    view: Mutex<View>,
}

impl PyLearner {
    fn wrap(config: AnyConfig, inner: AnyLearners) -> Self {
        let view = Mutex::new(each_size!(&inner, AnyLearners, l => View::of(l)));
        Self { config, inner: Mutex::new(inner), view }
    }

    /// The learner, unless a trial holds it.
    fn learner(&self, what: &str) -> PyResult<std::sync::MutexGuard<'_, AnyLearners>> {
        match self.inner.try_lock() {
            Ok(guard) => Ok(guard),
            // A panic cannot happen while the lock is held (trials report failures as statuses).
            Err(std::sync::TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => Err(BusyError::new_err(format!(
                "the learner is busy: a trial is running in another thread, so it cannot {what} now"
            ))),
        }
    }

    fn view(&self) -> std::sync::MutexGuard<'_, View> {
        self.view.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl PyLearner {
    /// Build from an `ExperimentConfig` (taken as it is) or a config dict (missing fields take
    /// the paper's defaults).
    #[new]
    fn new(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let config = experiment_from_python(config)?;
        let inner = config.build()?;
        Ok(Self::wrap(config, inner))
    }

    /// Build from native objects, with no config round-trip: the plant `arm`, the desired
    /// trajectory `trajectory`, and `controller`, either a config dict (with its `kind`) or a
    /// built `Controller`, whose learned memory the learner takes over (and, unless `trial` is
    /// given, its period and bounds).
    #[staticmethod]
    #[pyo3(signature = (arm, trajectory, controller, trial = None, name = None))]
    fn from_parts(
        arm: &Bound<'_, PyAny>,
        trajectory: PyRef<'_, PyTrajectory>,
        controller: &Bound<'_, PyAny>,
        trial: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<Self> {
        let native = controller.cast::<PyController>().ok().map(|c| c.borrow());
        let arm_object = arm;
        let arm = arm_config(arm)?;
        let joints = joints_of_parts(&trajectory.inner, Some(&arm))?;
        let given_trial = trial.map(|t| from_python::<TrialConfig>("trial", t)).transpose()?;
        let _ = trial_config; // the period of a learner is its trial section's
        with_joints!(joints, N => {
            let (controller_config, default_trial, default_name, learned) = match &native {
                Some(c) => {
                    let Some(built) = built_at::<N>(c.built()) else {
                        return Err(PyValueError::new_err(format!(
                            "`controller` drives an arm of {} joints, but the arm has {N}",
                            c.built().joints()
                        )));
                    };
                    (
                        built.config.controller.clone(),
                        built.config.trial.clone(),
                        built.config.name.clone(),
                        Some(built.controller.clone()),
                    )
                }
                None => {
                    let c = controller_from_python::<N>(controller)?;
                    let kind = c.kind().to_string();
                    (c, TrialConfig::default(), kind, None)
                }
            };
            let trial = with_arm_limits(given_trial.unwrap_or(default_trial), Some(arm_object));
            let config = experiment_of_parts::<N>(Some(name.unwrap_or(default_name)), Some(&arm), &trajectory.inner, controller_config, trial)?;
            let mut inner = config.build().or_py()?;
            if let Some(learned) = &learned {
                inner.adopt(learned).or_py()?;
            }
            Ok(Self::wrap(config.into(), inner.into()))
        })
    }

    /// Run one whole trial in Rust with the GIL released. Returns the trial's metrics and,
    /// with `log=True`, its time series as NumPy arrays (allocated once, before the trial).
    /// Every 50 ms the trial looks at Python's signals and at `stop` (anything with an
    /// `is_set()`): Ctrl-C or a set `stop` end it within a fraction of a second, the learner
    /// left as before the trial. Ctrl-C then raises `KeyboardInterrupt`; a set `stop` returns
    /// metrics with status "interrupted" (and no log).
    #[pyo3(signature = (log = false, stop = None))]
    fn run_trial<'py>(
        &self,
        py: Python<'py>,
        log: bool,
        stop: Option<Py<PyAny>>,
    ) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
        let mut guard = self.learner("run a trial")?;
        let (metrics, stopped, buffer) = each_size!(&mut *guard, AnyLearners, inner => {
            let mut buffer = log.then(|| inner.new_log());
            let (metrics, stopped) =
                detach_interruptible(py, stop, |hook| inner.run_trial_interruptible(buffer.as_mut(), hook));
            *self.view() = View::of(inner);
            (metrics, stopped, buffer)
        });
        drop(guard);
        if let Some(Stopped::Raised(e)) = stopped {
            return Err(e);
        }
        let interrupted = matches!(metrics.status, TrialStatus::Interrupted { .. });
        let metrics = metrics_dict(py, &metrics)?;
        let log = match buffer {
            Some(mut b) if !interrupted => {
                b.truncate_to_len();
                Some(log_dict(py, b)?)
            }
            _ => None,
        };
        Ok((metrics, log))
    }

    /// The complete experiment config.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each_size!(&self.config, AnyConfig, c => to_python(py, c))
    }

    /// The number of joints of the arm.
    #[getter]
    fn joints(&self) -> usize {
        self.config.joints()
    }

    /// The experiment config as TOML.
    fn config_toml(&self) -> String {
        self.config.to_toml()
    }

    /// Trials run so far.
    #[getter]
    fn trials_run(&self) -> usize {
        self.view().trials_run
    }

    /// Cells stored over all networks.
    #[getter]
    fn stored_cells(&self) -> usize {
        self.view().stored_cells
    }

    /// Norm of all weights.
    #[getter]
    fn weight_norm(&self) -> f64 {
        self.view().weight_norm
    }

    /// Metrics of every trial so far, oldest first.
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let history = self.view().history.clone();
        let items = history.iter().map(|m| metrics_dict(py, m)).collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// Save a checkpoint (config, networks, controller memory, history) atomically.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let guard = self.learner("save")?;
        let bytes = each_size_pair!(&*guard, AnyLearners, &self.config, AnyConfig, l, c => l.checkpoint_bytes(c),
            unreachable!("a learner and its config have one size"));
        drop(guard);
        py.detach(|| cram_core::container::write_atomic(&path, &bytes)).or_py()
    }

    /// Restore a learner from a checkpoint.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        crate::convert::existing_file(&path)?;
        let bytes = py.detach(|| cram_core::container::read(&path)).or_py()?;
        let joints = checkpoint_joints(&bytes).or_py()?;
        with_joints!(joints, N => {
            let (config, inner) = py.detach(|| AnyLearner::<N>::restore(&bytes)).or_py()?;
            Ok(Self::wrap(config.into(), inner.into()))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Learner(name={:?}, controller={}, trials_run={})",
            self.config.name(),
            self.config.kind(),
            self.view().trials_run
        )
    }
}

/// The built controller of `N` joints, if `b` has that size.
fn built_at<const N: usize>(b: &Builts) -> Option<&Built<N>> {
    each_size!(b, Builts, x => (x as &dyn Any).downcast_ref::<Built<N>>())
}
