//! `UrdfArm`: an elastic-joint arm of 1 to 7 joints from a URDF file (spatial chain, Spong's
//! elastic model on every joint). It is an `ElasticArm` of its size ([`ElasticArms`]): the
//! methods the arm classes share (mass matrix, tip, energy, simulation) are theirs; only what
//! a URDF adds (its limits and names, the rigid-link dynamics, the equilibrium) is written here.

use cram_core::plant::{ElasticArm, ElasticArmConfig, UrdfChain};
use nalgebra::{SVector, Vector3};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arm::{energy_n, mass_matrix_n, simulate_n, tip_n, ElasticArms};
use crate::convert::{array1, array2, joint_vector, vector};
use crate::errors::{ConfigError, OrPyErr};
use crate::sizes::{each_size, with_joints};

/// Most joints a `UrdfArm` takes.
pub const MAX_JOINTS: usize = 7;

/// One value for every joint, or one per joint.
fn per_joint(name: &str, obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(vec![x; n]);
    }
    let v = vector(name, obj)?;
    match v.len() {
        1 => Ok(vec![v[0]; n]),
        len if len == n => Ok(v),
        len => Err(PyValueError::new_err(format!("`{name}` must hold 1 or {n} values (one per joint), got {len}"))),
    }
}

fn build<const N: usize>(
    chain: &UrdfChain,
    gravity: Vector3<f64>,
    stiffness: &[f64],
    motor_inertia: &[f64],
    damping: &[f64],
) -> PyResult<ElasticArm<N>> {
    let spatial = chain.config::<N>(gravity).map_err(|e| ConfigError::new_err(e.to_string()))?;
    let v = |s: &[f64]| SVector::<f64, N>::from_column_slice(s);
    let params = ElasticArmConfig {
        stiffness: v(stiffness),
        motor_inertias: v(motor_inertia),
        damping: v(damping),
        spatial: Some(spatial),
        ..Default::default()
    };
    ElasticArm::new(params).or_py()
}

/// An elastic-joint arm of 1 to 7 joints read from a URDF: the revolute and continuous joints
/// from `base` to `tip` (fixed joints merged, side branches locked at zero), each with a spring of
/// stiffness K, a motor of inertia J after the gear and a joint damper D (Spong's model).
#[pyclass(name = "UrdfArm", module = "cram._cram", frozen)]
pub struct PyUrdfArm {
    inner: ElasticArms,
    chain: UrdfChain,
    /// Whether the file's effort limits are the actuator's torque limits by default.
    effort_limits: bool,
    /// Whether the file's velocity limits are the actuator's speed limits by default.
    velocity_limits: bool,
}

impl PyUrdfArm {
    /// The arm as an `ElasticArm` of its size (for controllers and learners).
    pub fn elastic(&self) -> crate::arm::ElasticArms {
        self.inner.clone()
    }

    /// The torque limits the arm brings for its actuator, N·m per joint: the file's effort
    /// limits, unless built with `effort_limits=False` or some joint has none (as a TOML
    /// config's `[arm] urdf` does).
    pub fn torque_limit(&self) -> Option<Vec<f64>> {
        let efforts: Vec<f64> = self.chain.joints.iter().map(|j| j.effort).collect();
        (self.effort_limits && efforts.iter().all(|e| e.is_finite() && *e > 0.0)).then_some(efforts)
    }

    /// The speed limits the arm brings for its actuator, rad/s per joint: the file's velocity
    /// limits, unless built with `velocity_limits=False` or some joint has none.
    pub fn speed_limit(&self) -> Option<Vec<f64>> {
        let velocities: Vec<f64> = self.chain.joints.iter().map(|j| j.velocity).collect();
        (self.velocity_limits && velocities.iter().all(|v| v.is_finite() && *v > 0.0)).then_some(velocities)
    }

    fn make(
        chain: UrdfChain,
        stiffness: &Bound<'_, PyAny>,
        motor_inertia: &Bound<'_, PyAny>,
        damping: &Bound<'_, PyAny>,
        gravity: (f64, f64, f64),
        effort_limits: bool,
        velocity_limits: bool,
    ) -> PyResult<Self> {
        let n = chain.joints.len();
        if n > MAX_JOINTS {
            return Err(ConfigError::new_err(format!(
                "the chain from `{}` to `{}` has {n} joints; at most {MAX_JOINTS} are supported",
                chain.base, chain.tip
            )));
        }
        let k = per_joint("stiffness", stiffness, n)?;
        let j = per_joint("motor_inertia", motor_inertia, n)?;
        let d = per_joint("damping", damping, n)?;
        let g = Vector3::new(gravity.0, gravity.1, gravity.2);
        let inner = with_joints!(n, N => build::<N>(&chain, g, &k, &j, &d).map(ElasticArms::from))?;
        Ok(Self { inner, chain, effort_limits, velocity_limits })
    }
}

#[pymethods]
impl PyUrdfArm {
    /// The arm of the URDF file at `path` from link `base` (default: the root) to link `tip`
    /// (default: follow the chain from the base while exactly one child joint is revolute or
    /// continuous or leads to one, then on through a single line of fixed links; its origin is
    /// the tip point). `stiffness` (N·m/rad),
    /// `motor_inertia` (kg·m², after the gear) and `damping` (N·m·s/rad) take one value or one
    /// per joint; `gravity` is in the base frame, m/s². With `effort_limits` (the default), the
    /// file's effort limits are the actuator's torque limits of a `Learner` or `Controller` on
    /// this arm whose `trial` sets none ([`torque_limit`]); with `velocity_limits` (the
    /// default), its velocity limits are their motors' speed limits ([`speed_limit`]).
    #[staticmethod]
    #[pyo3(signature = (path, base=None, tip=None, *, stiffness, motor_inertia, damping=None, gravity=(0.0, 0.0, -9.81), effort_limits=true, velocity_limits=true))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf(
        py: Python<'_>,
        path: std::path::PathBuf,
        base: Option<&str>,
        tip: Option<&str>,
        stiffness: &Bound<'_, PyAny>,
        motor_inertia: &Bound<'_, PyAny>,
        damping: Option<&Bound<'_, PyAny>>,
        gravity: (f64, f64, f64),
        effort_limits: bool,
        velocity_limits: bool,
    ) -> PyResult<Self> {
        crate::convert::existing_file(&path)?;
        let chain = UrdfChain::from_file(&path, base, tip).map_err(|e| ConfigError::new_err(e.to_string()))?;
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        Self::make(chain, stiffness, motor_inertia, damping.unwrap_or(&zero), gravity, effort_limits, velocity_limits)
    }

    /// [`from_urdf`] on URDF text instead of a file.
    #[staticmethod]
    #[pyo3(signature = (text, base=None, tip=None, *, stiffness, motor_inertia, damping=None, gravity=(0.0, 0.0, -9.81), effort_limits=true, velocity_limits=true))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf_string(
        py: Python<'_>,
        text: &str,
        base: Option<&str>,
        tip: Option<&str>,
        stiffness: &Bound<'_, PyAny>,
        motor_inertia: &Bound<'_, PyAny>,
        damping: Option<&Bound<'_, PyAny>>,
        gravity: (f64, f64, f64),
        effort_limits: bool,
        velocity_limits: bool,
    ) -> PyResult<Self> {
        let chain = UrdfChain::from_str(text, base, tip).map_err(|e| ConfigError::new_err(e.to_string()))?;
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        Self::make(chain, stiffness, motor_inertia, damping.unwrap_or(&zero), gravity, effort_limits, velocity_limits)
    }

    /// Number of joints.
    #[getter]
    fn joints(&self) -> usize {
        self.chain.joints.len()
    }

    /// The joints' names in the file, base to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.chain.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// The base and tip links.
    #[getter]
    fn links(&self) -> (String, String) {
        (self.chain.base.clone(), self.chain.tip.clone())
    }

    /// URDF effort limits, N·m (inf where the file has none).
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.chain.joints.iter().map(|j| j.effort).collect::<Vec<_>>())
    }

    /// The actuator's torque limits this arm brings, N·m per joint: the URDF effort limits, or
    /// None when built with `effort_limits=False` or when a joint has no effort limit.
    #[getter(torque_limit)]
    fn torque_limit_py<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.torque_limit().map(|l| array1(py, &l))
    }

    /// URDF velocity limits, rad/s (inf where the file has none).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.chain.joints.iter().map(|j| j.velocity).collect::<Vec<_>>())
    }

    /// The actuator's speed limits this arm brings, rad/s per joint (motor side, on the link's
    /// scale): the URDF velocity limits, or None when built with `velocity_limits=False` or
    /// when a joint has no velocity limit.
    #[getter(speed_limit)]
    fn speed_limit_py<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.speed_limit().map(|l| array1(py, &l))
    }

    /// URDF position limits (N, 2), rad (±inf for a continuous joint).
    #[getter]
    fn position_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, self.chain.joints.iter().flat_map(|j| [j.range.0, j.range.1]).collect(), 2)
    }

    /// Mass matrix `M(θ)` (N, N) of the links, by CRBA.
    fn mass_matrix<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        each_size!(&self.inner, ElasticArms, arm => mass_matrix_n(py, arm, theta))
    }

    /// Bias forces `f(θ, θ̇)` (Coriolis, centrifugal, gravity) so that `M θ̈ + f = τ`, by RNEA.
    fn bias_forces<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        theta_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        each_size!(&self.inner, ElasticArms, arm => {
            let (_, f) = arm.chain().mass_and_bias(&joint_vector("theta", theta)?, &joint_vector("theta_dot", theta_dot)?);
            Ok(array1(py, f.as_slice()))
        })
    }

    /// Link-side inverse dynamics `M(θ)θ̈ + f(θ, θ̇)` (rigid links, no springs), by RNEA.
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        theta_dot: &Bound<'py, PyAny>,
        theta_ddot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        each_size!(&self.inner, ElasticArms, arm => {
            let (q, qd, qdd) = (joint_vector("theta", theta)?, joint_vector("theta_dot", theta_dot)?, joint_vector("theta_ddot", theta_ddot)?);
            let (m, f) = arm.chain().mass_and_bias(&q, &qd);
            Ok(array1(py, (m * qdd + f).as_slice()))
        })
    }

    /// Link-side forward dynamics: `θ̈` of the rigid links under joint torques `torque`
    /// (Cholesky solve of `M θ̈ = τ − f`).
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        theta_dot: &Bound<'py, PyAny>,
        torque: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        each_size!(&self.inner, ElasticArms, arm => {
            let (q, qd, tau) = (joint_vector("theta", theta)?, joint_vector("theta_dot", theta_dot)?, joint_vector("torque", torque)?);
            let (m, f) = arm.chain().mass_and_bias(&q, &qd);
            let a = m.cholesky().map(|c| c.solve(&(tau - f))).ok_or_else(|| {
                PyValueError::new_err("the mass matrix is not positive definite at this configuration")
            })?;
            Ok(array1(py, a.as_slice()))
        })
    }

    /// Tip position in the base frame, m.
    fn tip<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        each_size!(&self.inner, ElasticArms, arm => tip_n(py, arm, theta))
    }

    /// The state at rest at `theta` against gravity (motors at `θ + K⁻¹g(θ)`), flat (4N,):
    /// `(θ, θ̇, φ, φ̇)`.
    fn equilibrium<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        each_size!(&self.inner, ElasticArms, arm => Ok(array1(py, &arm.equilibrium(&joint_vector("theta", theta)?).to_vec())))
    }

    /// Total energy of the flat state (4N,), J.
    fn energy(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        each_size!(&self.inner, ElasticArms, arm => energy_n(arm, state))
    }

    /// Open-loop RK4 simulation: the torques (T, N) held one `period` each (in `substeps` RK4
    /// steps) from the flat state `x0` (4N,); returns the T + 1 states (T + 1, 4N).
    #[pyo3(signature = (x0, torques, period, substeps=1))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        x0: &Bound<'py, PyAny>,
        torques: &Bound<'py, PyAny>,
        period: f64,
        substeps: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let substeps = i128::try_from(substeps).unwrap_or(i128::MAX);
        each_size!(&self.inner, ElasticArms, arm => simulate_n(py, arm, x0, torques, period, substeps, ["x0", "period"]))
    }

    fn __repr__(&self) -> String {
        format!(
            "UrdfArm(robot={:?}, base={:?}, tip={:?}, joints={})",
            self.chain.robot,
            self.chain.base,
            self.chain.tip,
            self.joints()
        )
    }
}
