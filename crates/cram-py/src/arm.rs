//! `ElasticArm` and `RigidArm`: the plants of 1 to 7 joints, with whole simulations run with
//! the GIL released. One generic implementation per method; each arm holds one of the seven
//! monomorphised sizes and a call matches on it once.

use cram_core::integrator::{rk4_hold, Dynamics};
use cram_core::plant::{ElasticArm, ElasticArmConfig, ElasticState, RigidArm, RigidArmConfig, RigidState};
use cram_core::plant::{LinkConfig, PlantError, SerialChain};
use nalgebra::{SMatrix, SVector};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, array2, joint_vector, matrix, positive, read_joints, to_json, to_python, ArrayPair};
use crate::errors::{ConfigError, OrPyErr};
use crate::interrupt::{detach_interruptible, Stopped};
use crate::sizes::{each_size, sized, with_joints};
use cram_core::budget;
use cram_core::trial::{MAX_SUBSTEPS, POLL_STEPS};

/// RK4 steps per control period, 1 to the trial loop's [`MAX_SUBSTEPS`], naming the argument.
fn substeps_checked(substeps: i128) -> PyResult<usize> {
    let n = crate::convert::size("substeps", substeps)?;
    if !(1..=MAX_SUBSTEPS).contains(&n) {
        return Err(ConfigError::new_err(format!("`substeps` must be in 1..={MAX_SUBSTEPS}, got {n}")));
    }
    Ok(n)
}

/// The longest state of any arm: the elastic arm of seven joints.
pub const MAX_STATE: usize = 28;

/// What the two arms share, generic over their size, for the methods below.
pub trait Arm<const N: usize>: Dynamics<Input = SVector<f64, N>> + Copy + Send + 'static
where
    Self::State: Send,
{
    /// `"elastic"` or `"rigid"`.
    const KIND: &'static str;
    /// Length of the flat state.
    const LEN: usize;
    /// The state from its flat form.
    fn state(flat: &[f64]) -> Result<Self::State, PlantError>;
    /// The flat form of a state.
    fn write(x: &Self::State, out: &mut [f64]);
    /// The links' chain.
    fn links(&self) -> &SerialChain<N>;
    /// The mass matrix of the equations (for the rigid arm, with the motor inertias).
    fn mass(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// The total energy.
    fn energy_of(&self, x: &Self::State) -> f64;
    /// The parameters, as plain data.
    fn params_value(&self) -> serde_json::Value;
    /// The parameters as a Python dict, in their fields' order.
    fn params_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>>;
}

impl<const N: usize> Arm<N> for ElasticArm<N> {
    const KIND: &'static str = "elastic";
    const LEN: usize = ElasticState::<N>::LEN;
    fn state(flat: &[f64]) -> Result<Self::State, PlantError> {
        ElasticState::from_flat(flat)
    }
    fn write(x: &Self::State, out: &mut [f64]) {
        x.write_flat(out).expect("length matches");
    }
    fn links(&self) -> &SerialChain<N> {
        self.chain()
    }
    fn mass(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.chain().mass_matrix(theta)
    }
    fn energy_of(&self, x: &Self::State) -> f64 {
        self.energy(x)
    }
    fn params_value(&self) -> serde_json::Value {
        serde_json::to_value(self.params()).expect("arm parameters serialise")
    }
    fn params_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.params())
    }
}

impl<const N: usize> Arm<N> for RigidArm<N> {
    const KIND: &'static str = "rigid";
    const LEN: usize = RigidState::<N>::LEN;
    fn state(flat: &[f64]) -> Result<Self::State, PlantError> {
        RigidState::from_flat(flat)
    }
    fn write(x: &Self::State, out: &mut [f64]) {
        x.write_flat(out).expect("length matches");
    }
    fn links(&self) -> &SerialChain<N> {
        self.chain()
    }
    fn mass(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.mass_matrix(theta)
    }
    fn energy_of(&self, x: &Self::State) -> f64 {
        self.energy(x)
    }
    fn params_value(&self) -> serde_json::Value {
        serde_json::to_value(self.params()).expect("arm parameters serialise")
    }
    fn params_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.params())
    }
}

/// The state `obj` of an arm `A` of `N` joints (no allocation for a contiguous float64 array).
fn read_state<const N: usize, A: Arm<N>>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<A::State>
where
    A::State: Send,
{
    let mut buffer = [0.0; MAX_STATE];
    let flat = &mut buffer[..A::LEN];
    read_joints(name, obj, flat, N)?;
    A::state(flat).or_py()
}

fn flat<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    x: &A::State,
    what: &str,
) -> PyResult<Bound<'py, PyArray1<f64>>>
where
    A::State: Send,
{
    let mut buffer = [0.0; MAX_STATE];
    let v = &mut buffer[..A::LEN];
    A::write(x, v);
    finite_result(what, v)?;
    Ok(array1(py, v))
}

/// Never a silent NaN: a result that overflowed is an error naming the call.
fn finite_result(what: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("{what} is not finite: the inputs are out of the model's range")))
    }
}

/// Run `torques` (T, N) from `x0`, writing T+1 flat states; stops early (`None`) when
/// `interrupt` says so.
fn simulate_flat<const N: usize, A: Arm<N>>(
    arm: &A,
    mut x: A::State,
    torques: &[f64],
    h: f64,
    substeps: usize,
    interrupt: &mut dyn FnMut() -> bool,
    mut out: Vec<f64>,
) -> Option<Vec<f64>>
where
    A::State: Send,
{
    let w = A::LEN;
    debug_assert_eq!(out.len(), (torques.len() / N + 1) * w);
    A::write(&x, &mut out[..w]);
    let poll_every = (POLL_STEPS / substeps).max(1);
    for (k, u) in torques.chunks_exact(N).enumerate() {
        if k % poll_every == poll_every - 1 && interrupt() {
            return None;
        }
        rk4_hold(arm, &mut x, &SVector::from_column_slice(u), h, substeps);
        A::write(&x, &mut out[(k + 1) * w..(k + 2) * w]);
    }
    Some(out)
}

fn derivative_n<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    arm: &A,
    state: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>>
where
    A::State: Send,
{
    let x = read_state::<N, A>("state", state)?;
    let u = joint_vector::<N>("torque", torque)?;
    flat::<N, A>(py, &arm.derivative(&x, &u), "derivative")
}

fn step_n<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    arm: &A,
    state: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    h: f64,
    substeps: i128,
) -> PyResult<Bound<'py, PyArray1<f64>>>
where
    A::State: Send,
{
    let mut x = read_state::<N, A>("state", state)?;
    let u = joint_vector::<N>("torque", torque)?;
    rk4_hold(arm, &mut x, &u, positive("h", h)?, substeps_checked(substeps)?);
    flat::<N, A>(py, &x, "the stepped state")
}

/// Open-loop simulation of `arm` (the `simulate` of every arm class): the torques (T, N) held
/// one period `h` each from `state0`; `names` are the arguments' names for `state0` and `h`.
pub(crate) fn simulate_n<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    arm: &A,
    state0: &Bound<'py, PyAny>,
    torques: &Bound<'py, PyAny>,
    h: f64,
    substeps: i128,
    names: [&str; 2],
) -> PyResult<Bound<'py, PyArray2<f64>>>
where
    A::State: Send,
{
    let width = A::LEN;
    let x0 = read_state::<N, A>(names[0], state0)?;
    let (u, rows) = matrix("torques", torques, N)?;
    let (h, substeps) = (positive(names[1], h)?, substeps_checked(substeps)?);
    let what = || format!("{rows} torque rows × {substeps} substeps");
    budget::check_work("substeps", what, rows as f64 * substeps as f64)
        .and_then(|()| {
            budget::check_memory("torques", || format!("{rows} states"), budget::bytes(&[(rows + 1, 8 * width)]))
        })
        .map_err(|e| ConfigError::new_err(e.to_string()))?;
    let arm = *arm;
    let buffer = crate::convert::zeros("torques", rows + 1, width)?;
    let (out, stopped) =
        detach_interruptible(py, None, move |hook| simulate_flat::<N, A>(&arm, x0, &u, h, substeps, hook, buffer));
    let out = match (out, stopped) {
        (Some(out), None) => out,
        (_, Some(Stopped::Raised(e))) => return Err(e),
        _ => return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err("simulation interrupted")),
    };
    if let Some(k) = out.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "the simulation became non-finite at step {}: the inputs are out of the model's range",
            k / width
        )));
    }
    array2(py, out, width)
}

pub(crate) fn mass_matrix_n<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    arm: &A,
    theta: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>>
where
    A::State: Send,
{
    let m = arm.mass(&joint_vector::<N>("theta", theta)?);
    finite_result("the mass matrix", m.as_slice())?;
    array2(py, m.transpose().as_slice().to_vec(), N)
}

pub(crate) fn tip_n<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    arm: &A,
    theta: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>>
where
    A::State: Send,
{
    let chain = arm.links();
    let tip = chain.tip(&joint_vector::<N>("theta", theta)?);
    let tip = &tip.as_slice()[..chain.tip_dims()];
    finite_result("the tip position", tip)?;
    Ok(array1(py, tip))
}

fn jacobian_n<'py, const N: usize, A: Arm<N>>(
    py: Python<'py>,
    arm: &A,
    theta: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>>
where
    A::State: Send,
{
    let chain = arm.links();
    let j = chain.jacobian(&joint_vector::<N>("theta", theta)?);
    finite_result("the Jacobian", j.as_slice())?;
    let rows: Vec<f64> = (0..chain.tip_dims()).flat_map(|r| (0..N).map(move |c| j[(r, c)])).collect();
    array2(py, rows, N)
}

pub(crate) fn energy_n<const N: usize, A: Arm<N>>(arm: &A, state: &Bound<'_, PyAny>) -> PyResult<f64>
where
    A::State: Send,
{
    let e = arm.energy_of(&read_state::<N, A>("state", state)?);
    finite_result("the energy", &[e])?;
    Ok(e)
}

fn params_n<'py, const N: usize, A: Arm<N>>(py: Python<'py>, arm: &A) -> PyResult<Bound<'py, PyAny>>
where
    A::State: Send,
{
    let dict = arm.params_py(py)?;
    dict.cast::<PyDict>()?.set_item("kind", A::KIND)?;
    Ok(dict)
}

fn repr_n<const N: usize, A: Arm<N>>(name: &str, arm: &A) -> String
where
    A::State: Send,
{
    let p = arm.params_value();
    let field = |k: &str| p.get(k).map_or_else(|| "None".to_string(), |v| v.to_string());
    format!(
        "{name}(joints={N}, link_masses={}, tip_masses={}, lengths={}, motor_inertias={}, gravity={})",
        field("link_masses"),
        field("tip_masses"),
        field("lengths"),
        field("motor_inertias"),
        field("gravity")
    )
}

/// The `kind` argument of a constructor: absent, or the arm's own kind (so that
/// `ElasticArm(**arm.params())` rebuilds the arm).
fn check_kind_arg(kind: Option<&str>, expected: &str) -> PyResult<()> {
    match kind {
        Some(k) if k != expected => {
            Err(ConfigError::new_err(format!("arm: `kind` must be {expected:?} for this arm, got {k:?}")))
        }
        _ => Ok(()),
    }
}

/// A parameter dict's optional `kind` must name this arm; it is then removed.
fn check_kind(dict: &Bound<'_, PyDict>, expected: &str) -> PyResult<()> {
    if let Some(kind) = dict.get_item("kind")? {
        let kind: Option<String> = kind.extract().ok();
        if kind.as_deref() != Some(expected) {
            let got = kind.map_or_else(|| "a non-string".to_string(), |k| format!("{k:?}"));
            return Err(ConfigError::new_err(format!("arm: `kind` must be {expected:?} for this arm, got {got}")));
        }
        dict.del_item("kind")?;
    }
    Ok(())
}

/// The number of joints of constructor arguments: the length of the first per-joint array
/// given (`joints` when given must agree), else 2 (the paper's arm).
fn joints_of_args(joints: Option<usize>, args: &[(&str, Option<&Bound<'_, PyAny>>)]) -> PyResult<usize> {
    let mut found: Option<(usize, &str)> = joints.map(|n| (n, "joints"));
    for (name, value) in args {
        let Some(value) = value else { continue };
        let len = crate::convert::vector(name, value)?.len();
        match found {
            None => found = Some((len, name)),
            Some((n, from)) if n != len => {
                return Err(PyValueError::new_err(format!(
                    "`{name}` has {len} values, but `{from}` gives the arm {n} joints: give one value per joint"
                )))
            }
            Some(_) => {}
        }
    }
    Ok(found.map_or(2, |(n, _)| n))
}

/// A per-joint parameter of an arm of `N` joints, or its default.
fn param<const N: usize>(
    name: &str,
    obj: Option<&Bound<'_, PyAny>>,
    default: SVector<f64, N>,
) -> PyResult<SVector<f64, N>> {
    obj.map_or(Ok(default), |o| joint_vector::<N>(name, o))
}

sized!(
    /// An elastic arm of one of the seven sizes.
    #[derive(Clone)]
    ElasticArms,
    ElasticArm
);

sized!(
    /// A rigid arm of one of the seven sizes.
    #[derive(Clone)]
    RigidArms,
    RigidArm
);

macro_rules! arm_methods {
    ($ty:ident, $sized:ident, { $($extra:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($extra)*

            /// The state derivative `ẋ = f(x, u)` of the arm's equations of motion.
            ///
            /// Args:
            ///     state: The arm's state: 8 numbers `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)` for the elastic
            ///         arm, 4 numbers `(θ1, θ2, θ̇1, θ̇2)` for the rigid arm (rad, rad/s).
            ///     torque: The motor torques `(u1, u2)`, N·m.
            ///
            /// Returns:
            ///     The derivative, of the state's shape.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number, naming the argument; a result that
            ///         is not finite.
            fn derivative<'py>(
                &self,
                py: Python<'py>,
                state: &Bound<'py, PyAny>,
                torque: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                each_size!(&self.inner, $sized, arm => derivative_n(py, arm, state, torque))
            }

            /// One step of the arm's RK4 integrator with the torque held over it (zero-order hold).
            ///
            /// Args:
            ///     state: The arm's state (8 numbers elastic, 4 rigid; links first, then motors).
            ///     torque: The motor torques `(u1, u2)`, N·m, held for the whole step.
            ///     h: The step length, s (> 0): the control period in a control loop.
            ///     substeps: RK4 steps within `h` (1 to 65536), for a stiff plant at a long period.
            ///
            /// Returns:
            ///     The state after `h`, of the state's shape.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number, naming the argument; a result that
            ///         overflowed.
            ///     ConfigError: `substeps` out of range.
            #[pyo3(signature = (state, torque, h, substeps = 1))]
            fn step<'py>(
                &self,
                py: Python<'py>,
                state: &Bound<'py, PyAny>,
                torque: &Bound<'py, PyAny>,
                h: f64,
                substeps: i128,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                each_size!(&self.inner, $sized, arm => step_n(py, arm, state, torque, h, substeps))
            }

            /// Simulate from `state0` under a sequence of torques, each held for `h`.
            ///
            /// The whole run is in Rust with the GIL released; equal, bit for bit, to repeated `step`.
            ///
            /// Args:
            ///     state0: The starting state (8 numbers elastic, 4 rigid).
            ///     torques: The torques, shape (T, 2), N·m: row k is held over step k.
            ///     h: The step length, s (> 0).
            ///     substeps: RK4 steps within each `h` (1 to 65536).
            ///
            /// Returns:
            ///     The states, shape (T + 1, 8) or (T + 1, 4): `state0` first.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number, naming the argument; a result that
            ///         overflowed.
            ///     ConfigError: `substeps` out of range.
            #[pyo3(signature = (state0, torques, h, substeps = 1))]
            fn simulate<'py>(
                &self,
                py: Python<'py>,
                state0: &Bound<'py, PyAny>,
                torques: &Bound<'py, PyAny>,
                h: f64,
                substeps: i128,
            ) -> PyResult<Bound<'py, PyArray2<f64>>> {
                each_size!(&self.inner, $sized, arm => simulate_n(py, arm, state0, torques, h, substeps, ["state0", "h"]))
            }

            /// The links' mass matrix `M(θ)`.
            ///
            /// Args:
            ///     theta: The joint angles `(θ1, θ2)`, rad (θ2 relative to link 1).
            ///
            /// Returns:
            ///     `M(θ)`, shape (2, 2), kg·m².
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn mass_matrix<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                each_size!(&self.inner, $sized, arm => mass_matrix_n(py, arm, theta))
            }

            /// The tip position of the arm at joint angles `theta`.
            ///
            /// Args:
            ///     theta: The joint angles `(θ1, θ2)`, rad.
            ///
            /// Returns:
            ///     The tip `(x, y)`, m, in the base frame.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn tip<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                each_size!(&self.inner, $sized, arm => tip_n(py, arm, theta))
            }

            /// The tip Jacobian `∂(x, y)/∂θ` at joint angles `theta`.
            ///
            /// Args:
            ///     theta: The joint angles `(θ1, θ2)`, rad.
            ///
            /// Returns:
            ///     The Jacobian, shape (2, 2), m/rad: the tip velocity is `J @ θ̇`.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn jacobian<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                each_size!(&self.inner, $sized, arm => jacobian_n(py, arm, theta))
            }

            /// The arm's total energy in `state`: kinetic, spring (elastic arm) and gravity.
            ///
            /// Args:
            ///     state: The arm's state (8 numbers elastic, 4 rigid).
            ///
            /// Returns:
            ///     The energy, J.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn energy(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
                each_size!(&self.inner, $sized, arm => energy_n(arm, state))
            }

            /// The arm's parameters, the `[arm]` section of an experiment config.
            ///
            /// Returns:
            ///     A dict with `kind` and every parameter; `ElasticArm(**arm.params())` (or `RigidArm`)
            ///     rebuilds the arm, and so does `from_params`.
            fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                each_size!(&self.inner, $sized, arm => params_n(py, arm))
            }

            /// The number of joints.
            #[getter]
            fn joints(&self) -> usize {
                self.inner.joints()
            }

            fn __repr__(&self) -> String {
                each_size!(&self.inner, $sized, arm => repr_n(stringify!($ty).trim_start_matches("Py"), arm))
            }
        }
    };
}

/// The planar elastic-joint arm of 1 to 7 links (two by default): Spong's model, each joint a
/// spring between motor and link.
///
/// State `(θ, θ̇, φ, φ̇)`: N link angles and N rates, then N motor angles (after the gear) and
/// N rates, rad and rad/s. Every parameter defaults to the paper's arm (Table I; extra links
/// copy link 2); each is one number per link, and the number of links is the length of the
/// arrays given (or `joints`).
///
/// Args:
///     link_masses: Rod masses, kg.
///     tip_masses: Point masses at each link's end, kg.
///     lengths: Link lengths, m.
///     motor_inertias: Motor inertias after the gear, kg·m².
///     stiffness: Joint stiffnesses, N·m/rad.
///     damping: Joint damping, N·m·s/rad.
///     gravity: Gravity along −y, m/s² (0: the horizontal plane, as in the paper).
///     kind: `"elastic"` or absent, so that `ElasticArm(**arm.params())` works.
///     joints: The number of links, 1 to 7, when no array gives it.
///
/// Raises:
///     ConfigError: A parameter out of range (a mass or length ≤ 0, …), naming it; more than 7
///         joints.
///     ValueError: Arrays of different lengths, naming the field and the joint count.
#[pyclass(name = "ElasticArm", module = "cram._cram", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyElasticArm {
    pub inner: ElasticArms,
}

/// The link parameters of an arm constructor (`link_masses`, `tip_masses`, `lengths`, each
/// absent for the default) and its `gravity`.
fn links_n<const N: usize>(args: [Option<&Bound<'_, PyAny>>; 3], gravity: f64) -> PyResult<LinkConfig<N>> {
    let d = LinkConfig::<N>::default();
    let [link_masses, tip_masses, lengths] = args;
    Ok(LinkConfig {
        link_masses: param("link_masses", link_masses, d.link_masses)?,
        tip_masses: param("tip_masses", tip_masses, d.tip_masses)?,
        lengths: param("lengths", lengths, d.lengths)?,
        gravity,
    })
}

fn elastic_n<const N: usize>(args: [Option<&Bound<'_, PyAny>>; 6], gravity: f64) -> PyResult<ElasticArms>
where
    ElasticArms: From<ElasticArm<N>>,
{
    let d = ElasticArmConfig::<N>::default();
    let [link_masses, tip_masses, lengths, motor_inertias, stiffness, damping] = args;
    let params = ElasticArmConfig {
        links: links_n([link_masses, tip_masses, lengths], gravity)?,
        motor_inertias: param("motor_inertias", motor_inertias, d.motor_inertias)?,
        stiffness: param("stiffness", stiffness, d.stiffness)?,
        damping: param("damping", damping, d.damping)?,
        spatial: None,
    };
    Ok(ElasticArm::new(params).or_py()?.into())
}

fn modes_n<'py, const N: usize>(
    py: Python<'py>,
    arm: &ElasticArm<N>,
    theta: &Bound<'py, PyAny>,
) -> ArrayPair<'py, f64, f64> {
    let modes = arm.modes(&joint_vector::<N>("theta", theta)?).or_py()?;
    let f: Vec<f64> = modes.iter().map(|m| m.frequency_hz).collect();
    let z: Vec<f64> = modes.iter().map(|m| m.damping_ratio).collect();
    Ok((array1(py, &f), array1(py, &z)))
}

/// The arm of a parameter dict (its joint count read from its per-joint arrays).
fn arm_from_dict<T: From<ElasticArms> + From<RigidArms>>(params: &Bound<'_, PyAny>, kind: &str) -> PyResult<T> {
    let dict = params.cast::<PyDict>()?.copy()?;
    check_kind(&dict, kind)?;
    let mut value = to_json(dict.as_any())?;
    if let serde_json::Value::Object(map) = &mut value {
        map.insert("kind".into(), kind.into());
    }
    let joints = cram_core::experiment::joints_of(&serde_json::json!({ "arm": value }))
        .map_err(|e| ConfigError::new_err(format!("arm: {e}")))?;
    with_joints!(joints, N => {
        if kind == "elastic" {
            let p: ElasticArmConfig<N> = crate::convert::from_python("arm", dict.as_any())?;
            Ok(T::from(ElasticArms::from(ElasticArm::new(p).or_py()?)))
        } else {
            let p: RigidArmConfig<N> = crate::convert::from_python("arm", dict.as_any())?;
            Ok(T::from(RigidArms::from(RigidArm::new(p).or_py()?)))
        }
    })
}

/// Either arm, for [`arm_from_dict`].
#[allow(clippy::large_enum_variant)] // transient
enum EitherArm {
    Elastic(ElasticArms),
    Rigid(RigidArms),
}

impl From<ElasticArms> for EitherArm {
    fn from(a: ElasticArms) -> Self {
        Self::Elastic(a)
    }
}

impl From<RigidArms> for EitherArm {
    fn from(a: RigidArms) -> Self {
        Self::Rigid(a)
    }
}

arm_methods!(PyElasticArm, ElasticArms, {
    #[new]
    #[pyo3(signature = (link_masses=None, tip_masses=None, lengths=None, motor_inertias=None, stiffness=None, damping=None, gravity=0.0, kind=None, joints=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        link_masses: Option<&Bound<'_, PyAny>>,
        tip_masses: Option<&Bound<'_, PyAny>>,
        lengths: Option<&Bound<'_, PyAny>>,
        motor_inertias: Option<&Bound<'_, PyAny>>,
        stiffness: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        gravity: f64,
        kind: Option<&str>,
        joints: Option<usize>,
    ) -> PyResult<Self> {
        check_kind_arg(kind, "elastic")?;
        let args = [link_masses, tip_masses, lengths, motor_inertias, stiffness, damping];
        let names = ["link_masses", "tip_masses", "lengths", "motor_inertias", "stiffness", "damping"];
        let given: Vec<_> = names.iter().copied().zip(args).collect();
        let n = joints_of_args(joints, &given)?;
        let inner = with_joints!(n, N => elastic_n::<N>(args, gravity))?;
        Ok(Self { inner })
    }

    /// The paper's arm (Table I), with the joint damping that gives both elastic modes a damping
    /// ratio of 0.0015.
    ///
    /// Returns:
    ///     The arm.
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: ElasticArm::paper().into() }
    }

    /// The arm of a parameter dict.
    ///
    /// Args:
    ///     params: A dict as `params()` returns it (its `kind`, if there, must be `"elastic"`);
    ///         the number of joints is the length of its per-joint arrays (2 if none is given).
    ///
    /// Returns:
    ///     The arm.
    ///
    /// Raises:
    ///     ConfigError: An unknown or invalid field, naming it; per-joint arrays of different
    ///         lengths, or more than 7 joints.
    #[staticmethod]
    fn from_params(params: &Bound<'_, PyAny>) -> PyResult<Self> {
        match arm_from_dict::<EitherArm>(params, "elastic")? {
            EitherArm::Elastic(inner) => Ok(Self { inner }),
            EitherArm::Rigid(_) => unreachable!("an elastic dict builds an elastic arm"),
        }
    }

    /// The elastic modes of the arm linearised about rest at `theta`.
    ///
    /// Args:
    ///     theta: The joint angles, one per joint, rad, at rest.
    ///
    /// Returns:
    ///     `(frequencies, damping_ratios)`: two arrays, Hz and dimensionless, one entry per elastic
    ///     mode (rigid-body modes left out).
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number.
    ///     ConfigError: A configuration where the linearisation is not finite.
    fn modes<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> ArrayPair<'py, f64, f64> {
        each_size!(&self.inner, ElasticArms, arm => modes_n(py, arm, theta))
    }
});

/// The planar arm with rigid joints (the paper's Section 2), of 1 to 7 links (two by default).
///
/// State `(θ, θ̇)`: N joint angles, then N rates, rad and rad/s; the equations are
/// `(M(θ) + J) θ̈ + f(θ, θ̇) = u`. Every parameter defaults to the paper's arm (extra links
/// copy link 2); each is one number per link, and the number of links is the length of the
/// arrays given (or `joints`).
///
/// Args:
///     link_masses: Rod masses, kg.
///     tip_masses: Point masses at each link's end, kg.
///     lengths: Link lengths, m.
///     motor_inertias: Motor inertias after the gear, kg·m² (they add to `M`).
///     gravity: Gravity along −y, m/s².
///     kind: `"rigid"` or absent, so that `RigidArm(**arm.params())` works.
///     joints: The number of links, 1 to 7, when no array gives it.
///
/// Raises:
///     ConfigError: A parameter out of range, naming it; more than 7 joints.
///     ValueError: Arrays of different lengths, naming the field and the joint count.
#[pyclass(name = "RigidArm", module = "cram._cram", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyRigidArm {
    pub inner: RigidArms,
}

fn rigid_n<const N: usize>(args: [Option<&Bound<'_, PyAny>>; 4], gravity: f64) -> PyResult<RigidArms>
where
    RigidArms: From<RigidArm<N>>,
{
    let d = RigidArmConfig::<N>::default();
    let [link_masses, tip_masses, lengths, motor_inertias] = args;
    let params = RigidArmConfig {
        links: links_n([link_masses, tip_masses, lengths], gravity)?,
        motor_inertias: param("motor_inertias", motor_inertias, d.motor_inertias)?,
        spatial: None,
    };
    Ok(RigidArm::new(params).or_py()?.into())
}

arm_methods!(PyRigidArm, RigidArms, {
    #[new]
    #[pyo3(signature = (link_masses=None, tip_masses=None, lengths=None, motor_inertias=None, gravity=0.0, kind=None, joints=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        link_masses: Option<&Bound<'_, PyAny>>,
        tip_masses: Option<&Bound<'_, PyAny>>,
        lengths: Option<&Bound<'_, PyAny>>,
        motor_inertias: Option<&Bound<'_, PyAny>>,
        gravity: f64,
        kind: Option<&str>,
        joints: Option<usize>,
    ) -> PyResult<Self> {
        check_kind_arg(kind, "rigid")?;
        let args = [link_masses, tip_masses, lengths, motor_inertias];
        let names = ["link_masses", "tip_masses", "lengths", "motor_inertias"];
        let given: Vec<_> = names.iter().copied().zip(args).collect();
        let n = joints_of_args(joints, &given)?;
        let inner = with_joints!(n, N => rigid_n::<N>(args, gravity))?;
        Ok(Self { inner })
    }

    /// The paper's arm (Table I) with stiff joints; the motor inertias add to `M`.
    ///
    /// Returns:
    ///     The arm.
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: RigidArm::paper().into() }
    }

    /// The arm of a parameter dict.
    ///
    /// Args:
    ///     params: A dict as `params()` returns it (its `kind`, if there, must be `"rigid"`);
    ///         the number of joints is the length of its per-joint arrays (2 if none is given).
    ///
    /// Returns:
    ///     The arm.
    ///
    /// Raises:
    ///     ConfigError: An unknown or invalid field, naming it; per-joint arrays of different
    ///         lengths, or more than 7 joints.
    #[staticmethod]
    fn from_params(params: &Bound<'_, PyAny>) -> PyResult<Self> {
        match arm_from_dict::<EitherArm>(params, "rigid")? {
            EitherArm::Rigid(inner) => Ok(Self { inner }),
            EitherArm::Elastic(_) => unreachable!("a rigid dict builds a rigid arm"),
        }
    }
});
