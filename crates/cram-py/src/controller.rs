//! `Controller`: a controller bound to its trajectory and period, stepped from Python against any
//! plant. Each `step` runs the core's control period (the one the built-in trial runs).

use std::path::PathBuf;

use cram_core::experiment::{
    checkpoint_joints, fit_controller, section_error, AnyController, ArmConfig, ControllerConfig, ExperimentConfig,
};
use cram_core::trajectory::Desired;
use cram_core::trial::TrialConfig;
use nalgebra::SVector;
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::{ElasticArms, PyElasticArm, PyRigidArm, RigidArms, MAX_STATE};
use crate::convert::{array1, array2, decode, from_python, positive, read_joints, scalar, to_json, to_python};
use crate::errors::{ConfigError, OrPyErr};
use crate::learner::metrics_dict;
use crate::network::PyCram;
use crate::robot::PyUrdfArm;
use crate::sizes::{each_size, sized, with_joints};
use crate::trajectory::{PyTrajectory, Trajectories};

/// The desired sample `(θ_d, θ̇_d, θ̈_d)` passed in flat (3 N numbers), or none.
fn read_desired<const N: usize>(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Desired<N>>> {
    let Some(obj) = obj else { return Ok(None) };
    let mut v = [0.0; 3 * cram_core::experiment::MAX_JOINTS];
    read_joints("desired", obj, &mut v[..3 * N], N)?;
    Ok(Some(Desired {
        theta: SVector::from_column_slice(&v[..N]),
        theta_dot: SVector::from_column_slice(&v[N..2 * N]),
        theta_ddot: SVector::from_column_slice(&v[2 * N..3 * N]),
    }))
}

/// Never a silent NaN: a torque that is not finite is an error naming the time.
fn torque_out<'py, const N: usize>(py: Python<'py>, t: f64, u: SVector<f64, N>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !u.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "the torque at t = {t} s is not finite: the controller diverged (see metrics())"
        )));
    }
    Ok(array1(py, u.as_slice()))
}

/// A built controller of `N` joints with the config that built it.
#[derive(Clone)]
pub struct Built<const N: usize> {
    /// The experiment this controller would run on its own arm model.
    pub config: ExperimentConfig<N>,
    /// The controller.
    pub controller: AnyController<N>,
}

sized!(
    /// A built controller of one of the seven sizes.
    #[derive(Clone)]
    Builts,
    Built
);

impl<const N: usize> Built<N> {
    /// `t` if the trajectory has a sample there: from 0 to its end (one trial). A time past
    /// the end (or before 0) is an error unless the caller gives the desired sample itself.
    fn trajectory_time(&self, t: f64, desired_given: bool) -> PyResult<f64> {
        let period = self.config.trial.period;
        let end = self.controller.steps() as f64 * period;
        if !desired_given && !(0.0..=end + 1e-9 * end.max(1.0)).contains(&t) {
            return Err(PyValueError::new_err(format!(
                "`t` = {t} s is outside the trajectory, which runs from 0 to {end} s ({} control periods \
                 of {period} s); begin the next trial with reset(), or pass `desired` to step past its end",
                self.controller.steps()
            )));
        }
        Ok(t)
    }

    /// The time, the flat state (in `buffer`) and the desired sample of a call from Python.
    fn inputs<'b>(
        &self,
        t: f64,
        x: &Bound<'_, PyAny>,
        desired: Option<&Bound<'_, PyAny>>,
        buffer: &'b mut [f64; MAX_STATE],
    ) -> PyResult<(f64, &'b [f64], Option<Desired<N>>)> {
        let t = self.trajectory_time(scalar("t", t)?, desired.is_some())?;
        let d = read_desired::<N>(desired)?;
        let x_flat = &mut buffer[..self.controller.state_len()];
        read_joints("x", x, x_flat, N)?;
        Ok((t, x_flat, d))
    }

    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        desired: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut buffer = [0.0; MAX_STATE];
        let (t, x, d) = self.inputs(t, x, desired, &mut buffer)?;
        torque_out(py, t, self.controller.step_flat(t, x, d.as_ref()).or_py()?)
    }

    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        desired: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut buffer = [0.0; MAX_STATE];
        let (t, x, d) = self.inputs(t, x, desired, &mut buffer)?;
        torque_out(py, t, self.controller.evaluate_flat(t, x, d.as_ref()).or_py()?)
    }
}

/// The arm config of a native arm object (`ElasticArm`, `RigidArm` or `robots.UrdfArm`), of
/// whichever size it has.
#[allow(clippy::large_enum_variant)] // transient (building)
pub enum ArmConfigs {
    /// Of an elastic arm.
    Elastic(ElasticArms),
    /// Of a rigid arm.
    Rigid(RigidArms),
}

impl ArmConfigs {
    /// The number of joints.
    pub fn joints(&self) -> usize {
        match self {
            Self::Elastic(a) => a.joints(),
            Self::Rigid(a) => a.joints(),
        }
    }

    /// The arm section at `N` joints (`N` must be [`joints`](Self::joints)).
    pub fn at<const N: usize>(&self) -> PyResult<ArmConfig<N>> {
        let value = match self {
            Self::Elastic(a) => each_size!(a, ElasticArms, arm => cram_core::value::to_json(arm.params())),
            Self::Rigid(a) => each_size!(a, RigidArms, arm => cram_core::value::to_json(arm.params())),
        }
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let kind = match self {
            Self::Elastic(_) => "elastic",
            Self::Rigid(_) => "rigid",
        };
        let mut value = value;
        if let serde_json::Value::Object(map) = &mut value {
            map.insert("kind".into(), kind.into());
        }
        cram_core::value::from_json(&value).map_err(|e| {
            PyValueError::new_err(format!("`arm` has {} joints, but {N} are needed here ({e})", self.joints()))
        })
    }
}

/// The arm config of a native arm object.
pub fn arm_config(arm: &Bound<'_, PyAny>) -> PyResult<ArmConfigs> {
    if let Ok(a) = arm.cast::<PyElasticArm>() {
        return Ok(ArmConfigs::Elastic(a.get().inner.clone()));
    }
    if let Ok(a) = arm.cast::<PyRigidArm>() {
        return Ok(ArmConfigs::Rigid(a.get().inner.clone()));
    }
    if let Ok(a) = arm.cast::<PyUrdfArm>() {
        return Ok(ArmConfigs::Elastic(a.get().elastic()));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "`arm` must be an ElasticArm, a RigidArm or a robots.UrdfArm, got {}",
        arm.get_type().name()?
    )))
}

/// `trial` with the limits the arm object brings (a `robots.UrdfArm`'s effort and velocity
/// limits, [`PyUrdfArm::torque_limit`], [`PyUrdfArm::speed_limit`]) as its actuator's, each
/// where it sets none of its own.
pub fn with_arm_limits(mut trial: TrialConfig, arm: Option<&Bound<'_, PyAny>>) -> TrialConfig {
    let Some(urdf) = arm.and_then(|a| a.cast::<PyUrdfArm>().ok()) else { return trial };
    let urdf = urdf.get();
    if trial.actuator.torque_limit.is_empty() {
        if let Some(limit) = urdf.torque_limit() {
            trial.actuator.torque_limit = limit;
        }
    }
    if trial.actuator.speed_limit.is_empty() {
        if let Some(limit) = urdf.speed_limit() {
            trial.actuator.speed_limit = limit;
        }
    }
    trial
}

/// A controller config of `N` joints from a Python dict (with its `kind`): gains given as one
/// number, as equal numbers or left at their two-joint defaults fit the arm
/// ([`fit_controller`]); an error names the field at
/// fault inside it ([`section_error`]) and the joint count.
pub fn controller_from_python<const N: usize>(config: &Bound<'_, PyAny>) -> PyResult<ControllerConfig<N>> {
    let mut value = to_json(config)?;
    fit_controller::<N>(&mut value);
    decode("controller", &value).map_err(|err| match section_error::<N>("controller", &value) {
        Some(mut e) => {
            e.message = format!("{} (a controller of an arm of {N} joints)", e.message);
            ConfigError::from_field(&e)
        }
        None => err,
    })
}

/// The trial section given to a constructor, with the control period given beside it.
pub fn trial_config(period: Option<f64>, trial: Option<&Bound<'_, PyAny>>) -> PyResult<TrialConfig> {
    let in_trial = match trial.and_then(|t| t.cast::<PyDict>().ok()) {
        Some(d) => d.get_item("period")?.map(|p| p.extract::<f64>()).transpose()?,
        None => None,
    };
    let mut config: TrialConfig = match trial {
        Some(t) => from_python("trial", t)?,
        None => TrialConfig::default(),
    };
    config.period = match (period, in_trial) {
        (Some(p), Some(q)) if p.to_bits() != q.to_bits() => {
            return Err(ConfigError::new_err(format!(
                "`period` = {p} s and `trial.period` = {q} s disagree: give the control period once"
            )))
        }
        (Some(p), _) | (None, Some(p)) => positive("period", p)?,
        (None, None) => TrialConfig::default().period,
    };
    Ok(config)
}

/// The number of joints of a trajectory and an optional arm, which must agree.
/// The `trajectory` argument of a native constructor, also given as `task` (its deprecated
/// name: warns); both or neither is a `TypeError`, as in the Python wrappers.
pub fn renamed_trajectory<'py>(
    py: Python<'py>,
    place: &str,
    trajectory: Option<PyRef<'py, PyTrajectory>>,
    task: Option<PyRef<'py, PyTrajectory>>,
) -> PyResult<PyRef<'py, PyTrajectory>> {
    match (trajectory, task) {
        (Some(t), None) => Ok(t),
        (None, Some(t)) => {
            let message = std::ffi::CString::new(format!(
                "{place}: the argument `task` is deprecated, use `trajectory` (the old name goes in cram 0.2)"
            ))
            .expect("no NUL in the message");
            PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyDeprecationWarning>(), &message, 1)?;
            Ok(t)
        }
        (Some(_), Some(_)) => {
            Err(PyTypeError::new_err(format!("{place}: give `trajectory` only (`task` is its deprecated name)")))
        }
        (None, None) => Err(PyTypeError::new_err(format!("{place}: missing the argument `trajectory`"))),
    }
}

pub fn joints_of_parts(trajectory: &Trajectories, arm: Option<&ArmConfigs>) -> PyResult<usize> {
    let n = trajectory.joints();
    match arm {
        Some(a) if a.joints() != n => Err(PyValueError::new_err(format!(
            "the arm has {} joints but the trajectory {n}: give a trajectory of one angle per joint",
            a.joints()
        ))),
        _ => Ok(n),
    }
}

/// The experiment of a controller built from parts, at `N` joints.
#[allow(clippy::too_many_arguments)]
pub fn experiment_of_parts<const N: usize>(
    name: Option<String>,
    arm: Option<&ArmConfigs>,
    trajectory: &Trajectories,
    controller: ControllerConfig<N>,
    trial: TrialConfig,
) -> PyResult<ExperimentConfig<N>> {
    let arm = match arm {
        Some(a) => a.at::<N>()?,
        None => controller.paper_arm(),
    };
    let trajectory = each_size!(trajectory, Trajectories, t => cram_core::value::to_json(&t.config()))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let trajectory = cram_core::value::from_json(&trajectory).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(ExperimentConfig {
        name: name.unwrap_or_else(|| controller.kind().to_string()),
        arm,
        trajectory,
        controller,
        trial,
        ..ExperimentConfig::default()
    })
}

/// A controller bound to its trajectory and control period, stepped from any loop that
/// integrates a plant, for an arm of 1 to 7 joints.
///
/// Built by `ControllerConfig.build` (or from a config dict here). State `x` of an arm of N
/// joints: elastic `(θ, θ̇, φ, φ̇)` (4 N numbers: links, then motors), rigid `(θ, θ̇)` (2 N).
/// `step` learns; `evaluate` changes nothing; `reset` begins a trial and keeps what is
/// learned. On the same plant, a loop of `step` and the arm's `step` reproduces `Learner.run`
/// bit for bit.
///
/// Args:
///     config: A controller config dict with its `kind` (a `[controller]` section); per-joint
///         gains given as one number, or as equal numbers (the presets'), fit any arm.
///     trajectory: The trajectory to follow (`Trajectory.native`): its joints are the arm's.
///     period: The control period, s: the torque is held that long.
///     arm: The controller's model of the plant: the tip kinematics of the metrics, the
///         starting state, the model of model-based control (the paper's arm by default).
///     trial: A `[trial]` section: divergence bounds, RK4 substeps.
///     name: A label for plots and tables.
///     task: The deprecated name of `trajectory` (warns).
///
/// Raises:
///     ConfigError: An invalid config, naming the field; a controller for the other kind of
///         arm.
///     ValueError: An arm and a trajectory of different joint counts; a per-joint gain of
///         another length.
#[pyclass(name = "Controller", module = "cram._cram")]
pub struct PyController {
    inner: Builts,
}

impl PyController {
    /// The built controller with its config.
    pub fn built(&self) -> &Builts {
        &self.inner
    }

    /// Wrap a built controller.
    pub fn wrap(inner: Builts) -> Self {
        Self { inner }
    }
}

fn build_n<const N: usize>(
    config: &Bound<'_, PyAny>,
    trajectory: &Trajectories,
    arm: Option<&ArmConfigs>,
    trial: TrialConfig,
    name: Option<String>,
) -> PyResult<Builts>
where
    Builts: From<Built<N>>,
{
    let controller = controller_from_python::<N>(config)?;
    let config = experiment_of_parts::<N>(name, arm, trajectory, controller, trial)?;
    let controller = config.build_controller().or_py()?;
    Ok(Built { config, controller }.into())
}

#[pymethods]
impl PyController {
    /// Build `config` (a controller config dict with its `kind`) for `trajectory` at control period
    /// `period` (1 ms unless given here or as `trial["period"]`; the two disagreeing is an
    /// error); `arm` is the controller's model of the plant (tip kinematics for the metrics,
    /// the starting state, and the model of model-based control), the paper's arm by default;
    /// `trial` sets the divergence bounds, actuator and RK4 substeps (`[trial]` section).
    #[new]
    #[pyo3(signature = (config, trajectory = None, period = None, arm = None, trial = None, name = None, *, task = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        config: &Bound<'_, PyAny>,
        trajectory: Option<PyRef<'_, PyTrajectory>>,
        period: Option<f64>,
        arm: Option<&Bound<'_, PyAny>>,
        trial: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
        task: Option<PyRef<'_, PyTrajectory>>,
    ) -> PyResult<Self> {
        let trajectory = renamed_trajectory(config.py(), "Controller", trajectory, task)?;
        let trial = with_arm_limits(trial_config(period, trial)?, arm);
        let arm = arm.map(arm_config).transpose()?;
        let joints = joints_of_parts(&trajectory.inner, arm.as_ref())?;
        let inner = with_joints!(joints, N => build_n::<N>(config, &trajectory.inner, arm.as_ref(), trial, name))?;
        Ok(Self { inner })
    }

    /// Begin a trial: forget the previous period and restart the metrics; keep what is learned.
    fn reset(&mut self) {
        each_size!(&mut self.inner, Builts, b => b.controller.reset())
    }

    /// The torque for the control period starting at `t`, learning from it.
    ///
    /// The period counts in `metrics()`. The desired motion is the trajectory's at `t`, or
    /// `desired` when given.
    ///
    /// Args:
    ///     t: The time in the trial, s, from 0 to the trajectory's end.
    ///     x: The measured state (4 N numbers elastic, 2 N rigid; links first, then motors).
    ///     desired: `(θ_d, θ̇_d, θ̈_d)` flat (3 N numbers) to use in place of the trajectory's
    ///         sample; with it, `t` may lie past the trajectory's end.
    ///
    /// Returns:
    ///     The torque, one per joint, N·m, to hold for one period.
    ///
    /// Raises:
    ///     ValueError: A wrong shape (naming the argument and the joint count) or a non-finite
    ///         number; a `t` outside the trajectory without `desired`; a torque that is not
    ///         finite.
    ///     CapacityError: A network's memory is full.
    #[pyo3(signature = (t, x, desired = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        desired: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        each_size!(&mut self.inner, Builts, b => b.step(py, t, x, desired))
    }

    /// The torque `step` would return, changing nothing: no learning, no memory of the period, no
    /// metrics.
    ///
    /// The same control period as `step` (the actuator's limits included) on a copy. Copies the
    /// networks: slower than `step`.
    ///
    /// Args:
    ///     t: The time in the trial, s, from 0 to the trajectory's end.
    ///     x: The measured state (4 N numbers elastic, 2 N rigid).
    ///     desired: The desired sample to use in place of the trajectory's, as for `step`.
    ///
    /// Returns:
    ///     The torque, one per joint, N·m.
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
        each_size!(&self.inner, Builts, b => b.evaluate(py, t, x, desired))
    }

    /// Where a trial begins: the arm model at rest at the trajectory's first sample (motors at `φ
    /// = θ` with no gravity).
    ///
    /// Returns:
    ///     The state, 4 N numbers (elastic) or 2 N (rigid).
    fn initial_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        each_size!(&self.inner, Builts, b => array1(py, &b.controller.initial_state_flat()))
    }

    /// The metrics of the trial since `reset()`.
    ///
    /// Returns:
    ///     A dict with the keys of `Learner.history()` entries: `status`, `message` and every
    ///     metric of `cram.METRICS`.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        each_size!(&self.inner, Builts, b => metrics_dict(py, &b.controller.metrics()))
    }

    /// The control period, s.
    #[getter]
    fn period(&self) -> f64 {
        each_size!(&self.inner, Builts, b => b.config.trial.period)
    }

    /// Control periods in one trial of the trajectory.
    #[getter]
    fn steps(&self) -> usize {
        each_size!(&self.inner, Builts, b => b.controller.steps())
    }

    /// The controller kind (`kind` of its config).
    #[getter]
    fn kind(&self) -> &'static str {
        each_size!(&self.inner, Builts, b => b.controller.kind())
    }

    /// The label given at build time.
    #[getter]
    fn name(&self) -> String {
        each_size!(&self.inner, Builts, b => b.config.name.clone())
    }

    /// The number of joints of the arm it drives.
    #[getter]
    fn joints(&self) -> usize {
        self.inner.joints()
    }

    /// Length of the state vector `x`: 4 N for the elastic arm, 2 N for the rigid arm.
    #[getter]
    fn state_size(&self) -> usize {
        each_size!(&self.inner, Builts, b => b.controller.state_len())
    }

    /// Cells stored over all networks.
    #[getter]
    fn stored_cells(&self) -> usize {
        each_size!(&self.inner, Builts, b => b.controller.stored_cells())
    }

    /// The norm of all weights.
    #[getter]
    fn weight_norm(&self) -> f64 {
        each_size!(&self.inner, Builts, b => b.controller.weight_norm())
    }

    /// Copies of the networks, to inspect with `Cram.predict`, `basis` and `stored_cells`.
    ///
    /// Returns:
    ///     Γ1, Γ2, Γ3 for the elastic schemes; Γ for the rigid one; none for the baselines.
    fn networks(&self) -> Vec<PyCram> {
        each_size!(&self.inner, Builts, b => b.controller.networks().iter().map(|n| PyCram::from_network(n.clone())).collect())
    }

    /// The weights of each network.
    ///
    /// Returns:
    ///     One array per network, shape (stored cells, outputs), cells in the order they were
    ///     created.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, numpy::PyArray2<f64>>>> {
        each_size!(&self.inner, Builts, b => b.controller
            .networks()
            .iter()
            .map(|n| {
                let outputs = n.config().outputs;
                let cells = u32::try_from(n.stored_cells()).expect("cell ids fit u32");
                let flat: Vec<f64> = (0..cells).flat_map(|c| n.cell_weights(c).iter().copied()).collect();
                array2(py, flat, outputs)
            })
            .collect())
    }

    /// The controller's config.
    ///
    /// Returns:
    ///     A dict with its `kind`: the `[controller]` section.
    fn controller_config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each_size!(&self.inner, Builts, b => to_python(py, &b.config.controller))
    }

    /// The whole experiment config this controller was built from (its arm is the controller's
    /// model).
    ///
    /// Returns:
    ///     A complete experiment config dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each_size!(&self.inner, Builts, b => to_python(py, &b.config))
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
        let bytes = each_size!(slf.built(), Builts, b => b.controller.checkpoint_bytes(&b.config));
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
        let bytes = py.detach(|| cram_core::container::read(&path)).or_py()?;
        let joints = checkpoint_joints(&bytes).or_py()?;
        let inner = with_joints!(joints, N => {
            let (config, controller) = py.detach(|| AnyController::<N>::restore(&bytes)).or_py()?;
            Ok(Builts::from(Built { config, controller }))
        })?;
        Ok(Self { inner })
    }

    fn __repr__(&self) -> String {
        each_size!(&self.inner, Builts, b => format!(
            "Controller(name={:?}, kind={}, joints={}, period={}, stored_cells={})",
            b.config.name,
            b.controller.kind(),
            self.inner.joints(),
            b.config.trial.period,
            b.controller.stored_cells()
        ))
    }
}
