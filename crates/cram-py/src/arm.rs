//! `ElasticArm` and `RigidArm`: the plants, with whole simulations run with the GIL released.

use cram_core::integrator::{rk4_hold, Dynamics};
use cram_core::plant::{ElasticArm, ElasticArmConfig, ElasticState, RigidArm, RigidArmConfig, RigidState};
use nalgebra::{SVector, Vector2};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, array2, matrix, positive, read_flat, svector, to_python, ArrayPair};
use crate::errors::{ConfigError, OrPyErr};
use crate::interrupt::{detach_interruptible, Stopped};
use cram_core::budget;
use cram_core::trial::{MAX_SUBSTEPS, POLL_STEPS};

fn param(name: &str, obj: Option<&Bound<'_, PyAny>>, default: Vector2<f64>) -> PyResult<Vector2<f64>> {
    obj.map_or(Ok(default), |o| svector::<2>(name, o))
}

/// RK4 steps per control period, 1 to the trial loop's [`MAX_SUBSTEPS`], naming the argument.
fn substeps_checked(substeps: i128) -> PyResult<usize> {
    let n = crate::convert::size("substeps", substeps)?;
    if !(1..=MAX_SUBSTEPS).contains(&n) {
        return Err(ConfigError::new_err(format!("`substeps` must be in 1..={MAX_SUBSTEPS}, got {n}")));
    }
    Ok(n)
}

/// Shared by both arms: run `torques` (T, 2) from `x0`, writing T+1 flat states; stops early
/// (`None`) when `interrupt` says so.
fn simulate_flat<A, const W: usize>(
    arm: &A,
    mut x: A::State,
    torques: &[f64],
    h: f64,
    substeps: usize,
    interrupt: &mut dyn FnMut() -> bool,
    mut out: Vec<f64>,
) -> Option<Vec<f64>>
where
    A: Dynamics<Input = SVector<f64, 2>>,
    A::State: Flat<W>,
{
    debug_assert_eq!(out.len(), (torques.len() / 2 + 1) * W);
    x.write(&mut out[..W]);
    let poll_every = (POLL_STEPS / substeps).max(1);
    for (k, u) in torques.chunks_exact(2).enumerate() {
        if k % poll_every == poll_every - 1 && interrupt() {
            return None;
        }
        rk4_hold(arm, &mut x, &Vector2::new(u[0], u[1]), h, substeps);
        x.write(&mut out[(k + 1) * W..(k + 2) * W]);
    }
    Some(out)
}

/// A parameter dict's optional `kind` must name this arm; it is then removed.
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

/// A state with a flat form of `W` numbers.
trait Flat<const W: usize>: Sized {
    fn read(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Self>;
    fn write(&self, out: &mut [f64]);
}

impl Flat<8> for ElasticState<2> {
    fn read(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        ElasticState::from_flat(&read_flat::<8>(name, obj)?).or_py()
    }
    fn write(&self, out: &mut [f64]) {
        self.write_flat(out).expect("length 8");
    }
}

impl Flat<4> for RigidState<2> {
    fn read(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        RigidState::from_flat(&read_flat::<4>(name, obj)?).or_py()
    }
    fn write(&self, out: &mut [f64]) {
        self.write_flat(out).expect("length 4");
    }
}

fn flat<'py, S: Flat<W>, const W: usize>(py: Python<'py>, x: &S, what: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mut v = [0.0; W];
    x.write(&mut v);
    finite_result(what, &v)?;
    Ok(array1(py, &v))
}

/// Never a silent NaN: a result that overflowed is an error naming the call.
fn finite_result(what: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("{what} is not finite: the inputs are out of the model's range")))
    }
}

macro_rules! arm_methods {
    ($ty:ident, $state:ident, $width:literal, { $($extra:tt)* }) => {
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
                let x = <$state<2> as Flat<$width>>::read("state", state)?;
                let u = svector::<2>("torque", torque)?;
                flat(py, &self.inner.derivative(&x, &u), "derivative")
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
                let mut x = <$state<2> as Flat<$width>>::read("state", state)?;
                let u = svector::<2>("torque", torque)?;
                rk4_hold(&self.inner, &mut x, &u, positive("h", h)?, substeps_checked(substeps)?);
                flat(py, &x, "the stepped state")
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
                let x0 = <$state<2> as Flat<$width>>::read("state0", state0)?;
                let (u, rows) = matrix("torques", torques, 2)?;
                let (h, substeps) = (positive("h", h)?, substeps_checked(substeps)?);
                let what = || format!("{rows} torque rows × {substeps} substeps");
                budget::check_work("substeps", what, rows as f64 * substeps as f64)
                    .and_then(|()| budget::check_memory("torques", || format!("{rows} states"), budget::bytes(&[(rows + 1, 8 * $width)])))
                    .map_err(|e| ConfigError::new_err(e.to_string()))?;
                let arm = self.inner;
                let buffer = crate::convert::zeros("torques", rows + 1, $width)?;
                let (out, stopped) = detach_interruptible(py, None, move |hook| {
                    simulate_flat::<_, $width>(&arm, x0, &u, h, substeps, hook, buffer)
                });
                let out = match (out, stopped) {
                    (Some(out), None) => out,
                    (_, Some(Stopped::Raised(e))) => return Err(e),
                    _ => return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err("simulation interrupted")),
                };
                if let Some(k) = out.iter().position(|v| !v.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "the simulation became non-finite at step {}: the inputs are out of the model's range",
                        k / $width
                    )));
                }
                array2(py, out, $width)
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
                let m = self.mass(&svector::<2>("theta", theta)?);
                finite_result("the mass matrix", m.as_slice())?;
                array2(py, m.transpose().as_slice().to_vec(), 2)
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
                let chain = self.inner.chain();
                let tip = chain.tip(&svector::<2>("theta", theta)?);
                let tip = &tip.as_slice()[..chain.tip_dims()];
                finite_result("the tip position", tip)?;
                Ok(array1(py, tip))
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
                let chain = self.inner.chain();
                let j = chain.jacobian(&svector::<2>("theta", theta)?);
                finite_result("the Jacobian", j.as_slice())?;
                let rows: Vec<f64> = (0..chain.tip_dims()).flat_map(|r| (0..2).map(move |c| j[(r, c)])).collect();
                array2(py, rows, 2)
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
                let e = self.inner.energy(&<$state<2> as Flat<$width>>::read("state", state)?);
                finite_result("the energy", &[e])?;
                Ok(e)
            }

            /// The arm's parameters, the `[arm]` section of an experiment config.
            ///
            /// Returns:
            ///     A dict with `kind` and every parameter; `ElasticArm(**arm.params())` (or `RigidArm`)
            ///     rebuilds the arm, and so does `from_params`.
            fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                let dict = to_python(py, self.inner.params())?;
                dict.cast::<PyDict>()?.set_item("kind", self.kind())?;
                Ok(dict)
            }

            fn __repr__(&self) -> String {
                let p = self.inner.params();
                format!(
                    "{}(link_masses={:?}, tip_masses={:?}, lengths={:?}, motor_inertias={:?}, gravity={})",
                    stringify!($ty).trim_start_matches("Py"),
                    p.link_masses.as_slice(),
                    p.tip_masses.as_slice(),
                    p.lengths.as_slice(),
                    p.motor_inertias.as_slice(),
                    p.gravity
                )
            }
        }
    };
}

/// The planar two-link elastic-joint arm: Spong's model, each joint a spring between motor
/// and link.
///
/// State `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)`: link angles and rates, then motor angles
/// (after the gear) and rates, rad and rad/s. Every parameter defaults to the paper's arm
/// (Table I); each is one number per link.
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
///
/// Raises:
///     ConfigError: A parameter out of range (a mass or length ≤ 0, …), naming it.
///     ValueError: A parameter of the wrong shape.
#[pyclass(name = "ElasticArm", module = "cram._cram", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyElasticArm {
    pub inner: ElasticArm<2>,
}

impl PyElasticArm {
    fn mass(&self, theta: &Vector2<f64>) -> nalgebra::Matrix2<f64> {
        self.inner.chain().mass_matrix(theta)
    }
    fn kind(&self) -> &'static str {
        "elastic"
    }
}

arm_methods!(PyElasticArm, ElasticState, 8, {
    #[new]
    #[pyo3(signature = (link_masses=None, tip_masses=None, lengths=None, motor_inertias=None, stiffness=None, damping=None, gravity=0.0, kind=None))]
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
    ) -> PyResult<Self> {
        check_kind_arg(kind, "elastic")?;
        let d = ElasticArmConfig::<2>::default();
        let params = ElasticArmConfig {
            link_masses: param("link_masses", link_masses, d.link_masses)?,
            tip_masses: param("tip_masses", tip_masses, d.tip_masses)?,
            lengths: param("lengths", lengths, d.lengths)?,
            gravity,
            motor_inertias: param("motor_inertias", motor_inertias, d.motor_inertias)?,
            stiffness: param("stiffness", stiffness, d.stiffness)?,
            damping: param("damping", damping, d.damping)?,
            spatial: None,
        };
        Ok(Self { inner: ElasticArm::new(params).or_py()? })
    }

    /// The paper's arm (Table I), with the joint damping that gives both elastic modes a damping
    /// ratio of 0.0015.
    ///
    /// Returns:
    ///     The arm.
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: ElasticArm::paper() }
    }

    /// The arm of a parameter dict.
    ///
    /// Args:
    ///     params: A dict as `params()` returns it (its `kind`, if there, must be `"elastic"`).
    ///
    /// Returns:
    ///     The arm.
    ///
    /// Raises:
    ///     ConfigError: An unknown or invalid field, naming it.
    #[staticmethod]
    fn from_params(params: &Bound<'_, PyAny>) -> PyResult<Self> {
        let dict = params.cast::<PyDict>()?.copy()?;
        check_kind(&dict, "elastic")?;
        let p: ElasticArmConfig<2> = crate::convert::from_python("arm", dict.as_any())?;
        Ok(Self { inner: ElasticArm::new(p).or_py()? })
    }

    /// The elastic modes of the arm linearised about rest at `theta`.
    ///
    /// Args:
    ///     theta: The joint angles `(θ1, θ2)`, rad, at rest.
    ///
    /// Returns:
    ///     `(frequencies, damping_ratios)`: two arrays, Hz and dimensionless, one entry per elastic
    ///     mode (rigid-body modes left out).
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number.
    ///     ConfigError: A configuration where the linearisation is not finite.
    fn modes<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> ArrayPair<'py, f64, f64> {
        let modes = self.inner.modes(&svector::<2>("theta", theta)?).or_py()?;
        let f: Vec<f64> = modes.iter().map(|m| m.frequency_hz).collect();
        let z: Vec<f64> = modes.iter().map(|m| m.damping_ratio).collect();
        Ok((array1(py, &f), array1(py, &z)))
    }
});

/// The planar two-link arm with rigid joints (the paper's Section 2).
///
/// State `(θ1, θ2, θ̇1, θ̇2)`, rad and rad/s; the equations are `(M(θ) + J) θ̈ + f(θ, θ̇) =
/// u`. Every parameter defaults to the paper's arm; each is one number per link.
///
/// Args:
///     link_masses: Rod masses, kg.
///     tip_masses: Point masses at each link's end, kg.
///     lengths: Link lengths, m.
///     motor_inertias: Motor inertias after the gear, kg·m² (they add to `M`).
///     gravity: Gravity along −y, m/s².
///     kind: `"rigid"` or absent, so that `RigidArm(**arm.params())` works.
///
/// Raises:
///     ConfigError: A parameter out of range, naming it.
///     ValueError: A parameter of the wrong shape.
#[pyclass(name = "RigidArm", module = "cram._cram", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyRigidArm {
    pub inner: RigidArm<2>,
}

impl PyRigidArm {
    fn mass(&self, theta: &Vector2<f64>) -> nalgebra::Matrix2<f64> {
        self.inner.mass_matrix(theta)
    }
    fn kind(&self) -> &'static str {
        "rigid"
    }
}

arm_methods!(PyRigidArm, RigidState, 4, {
    #[new]
    #[pyo3(signature = (link_masses=None, tip_masses=None, lengths=None, motor_inertias=None, gravity=0.0, kind=None))]
    fn new(
        link_masses: Option<&Bound<'_, PyAny>>,
        tip_masses: Option<&Bound<'_, PyAny>>,
        lengths: Option<&Bound<'_, PyAny>>,
        motor_inertias: Option<&Bound<'_, PyAny>>,
        gravity: f64,
        kind: Option<&str>,
    ) -> PyResult<Self> {
        check_kind_arg(kind, "rigid")?;
        let d = RigidArmConfig::<2>::default();
        let params = RigidArmConfig {
            link_masses: param("link_masses", link_masses, d.link_masses)?,
            tip_masses: param("tip_masses", tip_masses, d.tip_masses)?,
            lengths: param("lengths", lengths, d.lengths)?,
            gravity,
            motor_inertias: param("motor_inertias", motor_inertias, d.motor_inertias)?,
            spatial: None,
        };
        Ok(Self { inner: RigidArm::new(params).or_py()? })
    }

    /// The paper's arm (Table I) with stiff joints; the motor inertias add to `M`.
    ///
    /// Returns:
    ///     The arm.
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: RigidArm::paper() }
    }

    /// The arm of a parameter dict.
    ///
    /// Args:
    ///     params: A dict as `params()` returns it (its `kind`, if there, must be `"rigid"`).
    ///
    /// Returns:
    ///     The arm.
    ///
    /// Raises:
    ///     ConfigError: An unknown or invalid field, naming it.
    #[staticmethod]
    fn from_params(params: &Bound<'_, PyAny>) -> PyResult<Self> {
        let dict = params.cast::<PyDict>()?.copy()?;
        check_kind(&dict, "rigid")?;
        let p: RigidArmConfig<2> = crate::convert::from_python("arm", dict.as_any())?;
        Ok(Self { inner: RigidArm::new(p).or_py()? })
    }
});
