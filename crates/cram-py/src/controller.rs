//! `Controller`: a controller bound to its task and period, stepped from Python against any
//! plant. Each `step` runs the core's control period (the one the built-in trial runs).

use std::path::PathBuf;

use cram_core::experiment::{section_error, AnyController, ArmConfig, ControllerConfig, ExperimentConfig};
use cram_core::trajectory::Desired;
use cram_core::trial::TrialConfig;
use nalgebra::{SVector, Vector2};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::{PyElasticArm, PyRigidArm};
use crate::convert::{array1, array2, from_python, positive, read_flat, scalar, to_json, to_python, vector_len};
use crate::errors::{ConfigError, OrPyErr};
use crate::experiment::metrics_dict;
use crate::network::PyCram;
use crate::trajectory::PyTrajectory;

/// The desired sample `(θ_d, θ̇_d, θ̈_d)` passed in flat, or none.
fn read_desired(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Desired<2>>> {
    let Some(obj) = obj else { return Ok(None) };
    let v = read_flat::<6>("desired", obj)?;
    Ok(Some(Desired {
        theta: Vector2::new(v[0], v[1]),
        theta_dot: Vector2::new(v[2], v[3]),
        theta_ddot: Vector2::new(v[4], v[5]),
    }))
}

/// The longest state vector of any arm (the elastic arm of seven joints).
const MAX_STATE: usize = 28;

/// The measured state `x` of `len` entries, read into `buffer` (no allocation for a contiguous
/// float64 array: the per-period path of a loop driven from Python).
fn read_state<'b>(x: &Bound<'_, PyAny>, len: usize, buffer: &'b mut [f64; MAX_STATE]) -> PyResult<&'b [f64]> {
    let out = &mut buffer[..len];
    match len {
        8 => out.copy_from_slice(&read_flat::<8>("x", x)?),
        4 => out.copy_from_slice(&read_flat::<4>("x", x)?),
        _ => out.copy_from_slice(&vector_len("x", x, len)?),
    }
    Ok(out)
}

/// Never a silent NaN: a torque that is not finite is an error naming the time.
fn torque_out<'py>(py: Python<'py>, t: f64, u: SVector<f64, 2>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !u.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "the torque at t = {t} s is not finite: the controller diverged (see metrics())"
        )));
    }
    Ok(array1(py, u.as_slice()))
}

/// A controller bound to its trajectory and control period, stepped from any loop that
/// integrates a plant.
///
/// Built by `ControllerConfig.build` (or from a config dict here). State `x`: elastic arm
/// `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)` (links, then motors), rigid arm `(θ1, θ2, θ̇1,
/// θ̇2)`. `step` learns; `evaluate` changes nothing; `reset` begins a trial and keeps what is
/// learned. On the same plant, a loop of `step` and the arm's `step` reproduces `Learner.run`
/// bit for bit.
///
/// Args:
///     config: A controller config dict with its `kind` (a `[controller]` section).
///     task: The trajectory to follow (`Task.native`).
///     period: The control period, s: the torque is held that long.
///     arm: The controller's model of the plant: the tip kinematics of the metrics, the
///         starting state, the model of model-based control (the paper's arm by default).
///     trial: A `[trial]` section: divergence bounds, RK4 substeps.
///     name: A label for plots and tables.
///
/// Raises:
///     ConfigError: An invalid config, naming the field; a controller for the other kind of
///         arm.
#[pyclass(name = "Controller", module = "cram._cram")]
pub struct PyController {
    config: ExperimentConfig,
    inner: AnyController,
}

impl PyController {
    /// The experiment this controller would run on its own arm model.
    pub fn experiment(&self) -> &ExperimentConfig {
        &self.config
    }

    /// `t` if the trajectory has a sample there: from 0 to its end (one trial). A time past
    /// the end (or before 0) is an error unless the caller gives the desired sample itself.
    fn trajectory_time(&self, t: f64, desired_given: bool) -> PyResult<f64> {
        let period = self.config.trial.period;
        let end = self.inner.steps() as f64 * period;
        if !desired_given && !(0.0..=end + 1e-9 * end.max(1.0)).contains(&t) {
            return Err(PyValueError::new_err(format!(
                "`t` = {t} s is outside the trajectory, which runs from 0 to {end} s ({} control periods \
                 of {period} s); begin the next trial with reset(), or pass `desired` to step past its end",
                self.inner.steps()
            )));
        }
        Ok(t)
    }

    /// The built controller.
    pub fn built(&self) -> &AnyController {
        &self.inner
    }
}

/// The arm config of a native arm object.
pub fn arm_config(arm: &Bound<'_, PyAny>) -> PyResult<ArmConfig> {
    if let Ok(a) = arm.cast::<PyElasticArm>() {
        return Ok(ArmConfig::Elastic(*a.get().inner.params()));
    }
    if let Ok(a) = arm.cast::<PyRigidArm>() {
        return Ok(ArmConfig::Rigid(*a.get().inner.params()));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "`arm` must be an ElasticArm or a RigidArm, got {}",
        arm.get_type().name()?
    )))
}

/// A controller config from a Python dict (with its `kind`); an error names the field at
/// fault inside it ([`section_error`]).
pub fn controller_from_python(config: &Bound<'_, PyAny>) -> PyResult<ControllerConfig> {
    from_python("controller", config).map_err(|err| {
        match to_json(config).ok().and_then(|v| section_error("controller", &v)) {
            Some(e) => ConfigError::from_field(&e),
            None => err,
        }
    })
}

#[pymethods]
impl PyController {
    /// Build `config` (a controller config dict with its `kind`) for `task` at control period
    /// `period` (1 ms unless given here or as `trial["period"]`; the two disagreeing is an
    /// error); `arm` is the controller's model of the plant (tip kinematics for the metrics,
    /// the starting state, and the model of model-based control), the paper's arm by default;
    /// `trial` sets the divergence bounds, actuator and RK4 substeps (`[trial]` section).
    #[new]
    #[pyo3(signature = (config, task, period = None, arm = None, trial = None, name = None))]
    fn new(
        config: &Bound<'_, PyAny>,
        task: PyRef<'_, PyTrajectory>,
        period: Option<f64>,
        arm: Option<&Bound<'_, PyAny>>,
        trial: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<Self> {
        let controller = controller_from_python(config)?;
        let arm = match arm {
            Some(a) => arm_config(a)?,
            None => controller.paper_arm(),
        };
        let in_trial = match trial.and_then(|t| t.cast::<PyDict>().ok()) {
            Some(d) => d.get_item("period")?.map(|p| p.extract::<f64>()).transpose()?,
            None => None,
        };
        let mut trial: TrialConfig = match trial {
            Some(t) => from_python("trial", t)?,
            None => TrialConfig::default(),
        };
        trial.period = match (period, in_trial) {
            (Some(p), Some(q)) if p.to_bits() != q.to_bits() => {
                return Err(ConfigError::new_err(format!(
                    "`period` = {p} s and `trial.period` = {q} s disagree: give the control period once"
                )))
            }
            (Some(p), _) | (None, Some(p)) => positive("period", p)?,
            (None, None) => TrialConfig::default().period,
        };
        let config = ExperimentConfig {
            name: name.unwrap_or_else(|| controller.kind().to_string()),
            arm,
            trajectory: task.inner.config(),
            controller,
            trial,
            ..ExperimentConfig::default()
        };
        let inner = config.build_controller().or_py()?;
        Ok(Self { config, inner })
    }

    /// Begin a trial: forget the previous period and restart the metrics; keep what is learned.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The torque for the control period starting at `t`, learning from it.
    ///
    /// The period counts in `metrics()`. The desired motion is the trajectory's at `t`, or
    /// `desired` when given.
    ///
    /// Args:
    ///     t: The time in the trial, s, from 0 to the trajectory's end.
    ///     x: The measured state (8 numbers elastic, 4 rigid; links first, then motors).
    ///     desired: `(θ_d1, θ_d2, θ̇_d1, θ̇_d2, θ̈_d1, θ̈_d2)` to use in place of the trajectory's
    ///         sample; with it, `t` may lie past the trajectory's end.
    ///
    /// Returns:
    ///     The torque `(u1, u2)`, N·m, to hold for one period.
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number, naming the argument; a `t` outside
    ///         the trajectory without `desired`; a torque that is not finite.
    ///     CapacityError: A network's memory is full.
    #[pyo3(signature = (t, x, desired = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        desired: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self.trajectory_time(scalar("t", t)?, desired.is_some())?;
        let d = read_desired(desired)?;
        let mut buffer = [0.0; MAX_STATE];
        let x = read_state(x, self.inner.state_len(), &mut buffer)?;
        torque_out(py, t, self.inner.step_flat(t, x, d.as_ref()).or_py()?)
    }

    /// The torque `step` would return, changing nothing: no learning, no memory of the period, no
    /// metrics.
    ///
    /// The same control period as `step` (the actuator's limits included) on a copy. Copies the
    /// networks: slower than `step`.
    ///
    /// Args:
    ///     t: The time in the trial, s, from 0 to the trajectory's end.
    ///     x: The measured state (8 numbers elastic, 4 rigid).
    ///     desired: The desired sample to use in place of the trajectory's, as for `step`.
    ///
    /// Returns:
    ///     The torque `(u1, u2)`, N·m.
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number, naming the argument; a `t` outside
    ///         the trajectory without `desired`.
    #[pyo3(signature = (t, x, desired = None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        desired: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self.trajectory_time(scalar("t", t)?, desired.is_some())?;
        let d = read_desired(desired)?;
        let mut buffer = [0.0; MAX_STATE];
        let x = read_state(x, self.inner.state_len(), &mut buffer)?;
        torque_out(py, t, self.inner.evaluate_flat(t, x, d.as_ref()).or_py()?)
    }

    /// Where a trial begins: the arm model at rest at the trajectory's first sample (motors at `φ
    /// = θ` with no gravity).
    ///
    /// Returns:
    ///     The state, 8 numbers (elastic) or 4 (rigid).
    fn initial_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.inner.initial_state_flat())
    }

    /// The metrics of the trial since `reset()`.
    ///
    /// Returns:
    ///     A dict with the keys of `Learner.history()` entries: `status`, `message` and every
    ///     metric of `cram.METRICS`.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, &self.inner.metrics())
    }

    /// The control period, s.
    #[getter]
    fn period(&self) -> f64 {
        self.config.trial.period
    }

    /// Control periods in one trial of the trajectory.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }

    /// The controller kind (`kind` of its config).
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }

    /// The label given at build time.
    #[getter]
    fn name(&self) -> String {
        self.config.name.clone()
    }

    /// Length of the state vector `x`: 8 for the elastic arm, 4 for the rigid arm.
    #[getter]
    fn state_size(&self) -> usize {
        self.inner.state_len()
    }

    /// Cells stored over all networks.
    #[getter]
    fn stored_cells(&self) -> usize {
        self.inner.stored_cells()
    }

    /// The norm of all weights.
    #[getter]
    fn weight_norm(&self) -> f64 {
        self.inner.weight_norm()
    }

    /// Copies of the networks, to inspect with `Cram.predict`, `basis` and `stored_cells`.
    ///
    /// Returns:
    ///     Γ1, Γ2, Γ3 for the elastic schemes; Γ for the rigid one; none for the baselines.
    fn networks(&self) -> Vec<PyCram> {
        self.inner.networks().iter().map(|n| PyCram::from_network(n.clone())).collect()
    }

    /// The weights of each network.
    ///
    /// Returns:
    ///     One array per network, shape (stored cells, outputs), cells in the order they were
    ///     created.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, numpy::PyArray2<f64>>>> {
        self.inner
            .networks()
            .iter()
            .map(|n| {
                let outputs = n.config().outputs;
                let cells = u32::try_from(n.stored_cells()).expect("cell ids fit u32");
                let flat: Vec<f64> = (0..cells).flat_map(|c| n.cell_weights(c).iter().copied()).collect();
                array2(py, flat, outputs)
            })
            .collect()
    }

    /// The controller's config.
    ///
    /// Returns:
    ///     A dict with its `kind`: the `[controller]` section.
    fn controller_config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.config.controller)
    }

    /// The whole experiment config this controller was built from (its arm is the controller's
    /// model).
    ///
    /// Returns:
    ///     A complete experiment config dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.config)
    }

    /// Write the config and everything learned, atomically (the learner's checkpoint format,
    /// without history). The bytes are taken first and the controller let go before the file
    /// is written (with the GIL released), so another thread may step it meanwhile: the file
    /// holds the state at the call.
    ///
    /// Args:
    ///     path: The file to write.
    ///
    /// Raises:
    ///     OSError: The file cannot be written.
    fn save(slf: PyRef<'_, Self>, path: PathBuf) -> PyResult<()> {
        let py = slf.py();
        let bytes = slf.inner.checkpoint_bytes(&slf.config);
        drop(slf);
        py.detach(|| cram_core::container::write_atomic(&path, &bytes)).or_py()
    }

    /// A controller restored from `save` (or from a learner's checkpoint), exactly; it begins a
    /// trial.
    ///
    /// Args:
    ///     path: The file to read.
    ///
    /// Returns:
    ///     The controller.
    ///
    /// Raises:
    ///     CheckpointError: A damaged, foreign or future-version file, or one whose config does
    ///         not match its contents.
    ///     OSError: The file cannot be read.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        crate::convert::existing_file(&path)?;
        let (config, inner) = py.detach(|| AnyController::load(&path)).or_py()?;
        Ok(Self { config, inner })
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(name={:?}, kind={}, period={}, stored_cells={})",
            self.config.name,
            self.inner.kind(),
            self.config.trial.period,
            self.inner.stored_cells()
        )
    }
}
