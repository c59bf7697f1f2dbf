//! `ElasticArm` and `RigidArm`: the plants of 1 to 7 joints, with whole simulations run with
//! the GIL released. One generic implementation per method (here, and the methods both arms
//! share in `arm_methods!`); each arm holds one of the seven monomorphised sizes and a call
//! matches on it once. The classes themselves are in `elastic` and `rigid`.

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

/// A parameter dict of an arm of `kind` (its `kind`, if there, checked) and its joint count,
/// read from its per-joint arrays.
fn dict_and_joints<'py>(params: &Bound<'py, PyAny>, kind: &str) -> PyResult<(Bound<'py, PyDict>, usize)> {
    let dict = params.cast::<PyDict>()?.copy()?;
    check_kind(&dict, kind)?;
    let mut value = to_json(dict.as_any())?;
    if let serde_json::Value::Object(map) = &mut value {
        map.insert("kind".into(), kind.into());
    }
    let joints = cram_core::experiment::joints_of(&serde_json::json!({ "arm": value }))
        .map_err(|e| ConfigError::new_err(format!("arm: {e}")))?;
    Ok((dict, joints))
}

/// The elastic arm of a parameter dict.
fn elastic_from_dict(params: &Bound<'_, PyAny>) -> PyResult<ElasticArms> {
    let (dict, joints) = dict_and_joints(params, "elastic")?;
    with_joints!(joints, N => {
        let p: ElasticArmConfig<N> = crate::convert::from_python("arm", dict.as_any())?;
        Ok(ElasticArms::from(ElasticArm::new(p).or_py()?))
    })
}

/// The rigid arm of a parameter dict.
fn rigid_from_dict(params: &Bound<'_, PyAny>) -> PyResult<RigidArms> {
    let (dict, joints) = dict_and_joints(params, "rigid")?;
    with_joints!(joints, N => {
        let p: RigidArmConfig<N> = crate::convert::from_python("arm", dict.as_any())?;
        Ok(RigidArms::from(RigidArm::new(p).or_py()?))
    })
}

#[macro_use]
mod methods;
mod elastic;
mod rigid;

pub use elastic::PyElasticArm;
pub use rigid::PyRigidArm;
