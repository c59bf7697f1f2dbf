//! `Trajectory`: any desired joint trajectory of an arm of 1 to 7 joints, built from a config
//! dict; it holds one of the seven monomorphised sizes.

use cram_core::experiment::joints_of;
use cram_core::trajectory::{AnyTrajectory, SampledTrajectory, Trajectory, TrajectoryConfig};
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{array2, from_python, matrix, positive, to_json, to_python, vector, with_capacity};
use crate::errors::{ConfigError, OrPyErr};
use crate::sizes::{each_size, sized, with_joints};

sized!(
    /// A built trajectory of one of the seven sizes.
    #[derive(Clone, PartialEq)]
    Trajectories,
    AnyTrajectory
);

impl Trajectories {
    /// The config that rebuilds it, as plain data.
    pub fn config_value(&self) -> serde_json::Value {
        each_size!(self, Trajectories, t => cram_core::value::to_json(&t.config()).expect("trajectory configs serialise"))
    }
}

/// A desired joint trajectory (θ_d, θ̇_d, θ̈_d) of an arm of 1 to 7 joints.
#[pyclass(name = "Trajectory", module = "cram._cram", frozen)]
#[derive(Clone)]
pub struct PyTrajectory {
    pub inner: Trajectories,
}

fn sampled_n<const N: usize>(
    sample_period: f64,
    th: &[f64],
    thd: &[f64],
    thdd: &[f64],
    hold_start: Option<f64>,
) -> PyResult<Trajectories>
where
    Trajectories: From<AnyTrajectory<N>>,
{
    let mut s = SampledTrajectory::<N>::from_flat(sample_period, th, thd, thdd).or_py()?;
    if let Some(t) = hold_start {
        s = s.with_hold_start(t).or_py()?;
    }
    Ok(AnyTrajectory::Sampled(s).into())
}

#[allow(clippy::type_complexity)]
fn sample_n<'py, const N: usize>(
    py: Python<'py>,
    t: &AnyTrajectory<N>,
    ts: &[f64],
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let n = ts.len().saturating_mul(N);
    let (mut a, mut b, mut c) = (with_capacity("times", n)?, with_capacity("times", n)?, with_capacity("times", n)?);
    for &time in ts {
        let d = t.sample(time);
        a.extend_from_slice(d.theta.as_slice());
        b.extend_from_slice(d.theta_dot.as_slice());
        c.extend_from_slice(d.theta_ddot.as_slice());
    }
    Ok((array2(py, a, N)?, array2(py, b, N)?, array2(py, c, N)?))
}

#[pymethods]
impl PyTrajectory {
    /// Build from a config dict with a `kind` key: "catching", "point_to_point", "periodic" or
    /// "sampled"; the number of joints is the length of its joint vectors (2 for the catching
    /// task).
    #[staticmethod]
    fn from_config(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let value = to_json(config)?;
        let joints = joints_of(&serde_json::json!({ "trajectory": value }))
            .map_err(|e| ConfigError::new_err(format!("trajectory: {e}")))?;
        let inner = with_joints!(joints, N => {
            let c: TrajectoryConfig<N> = from_python("trajectory", config)?;
            Ok(Trajectories::from(c.build().or_py()?))
        })?;
        Ok(Self { inner })
    }

    /// A trajectory sampled every `sample_period` seconds: arrays (T, N) of θ_d, θ̇_d, θ̈_d for
    /// an arm of N joints (N from `theta`'s columns).
    #[staticmethod]
    #[pyo3(signature = (sample_period, theta, theta_dot, theta_ddot, hold_start=None))]
    fn sampled(
        sample_period: f64,
        theta: &Bound<'_, PyAny>,
        theta_dot: &Bound<'_, PyAny>,
        theta_ddot: &Bound<'_, PyAny>,
        hold_start: Option<f64>,
    ) -> PyResult<Self> {
        let joints = theta
            .getattr("shape")
            .and_then(|s| s.extract::<Vec<usize>>())
            .ok()
            .filter(|s| s.len() == 2)
            .map_or(2, |s| s[1]);
        let (th, _) = matrix("theta", theta, joints)?;
        let (thd, _) = matrix("theta_dot", theta_dot, joints)?;
        let (thdd, _) = matrix("theta_ddot", theta_ddot, joints)?;
        let period = positive("sample_period", sample_period)?;
        let inner = with_joints!(joints, N => sampled_n::<N>(period, &th, &thd, &thdd, hold_start))?;
        Ok(Self { inner })
    }

    /// Length in seconds.
    #[getter]
    fn duration(&self) -> f64 {
        each_size!(&self.inner, Trajectories, t => t.duration())
    }

    /// Start of the final hold phase, s, if any.
    #[getter]
    fn hold_start(&self) -> Option<f64> {
        each_size!(&self.inner, Trajectories, t => t.hold_start())
    }

    /// The number of joints.
    #[getter]
    fn joints(&self) -> usize {
        self.inner.joints()
    }

    /// The config dict (with `kind`) that rebuilds this trajectory.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        each_size!(&self.inner, Trajectories, t => to_python(py, &t.config()))
    }

    /// Sample at `times` (1-D): (θ_d, θ̇_d, θ̈_d), each (len(times), N).
    #[allow(clippy::type_complexity)]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let ts = vector("times", times)?;
        each_size!(&self.inner, Trajectories, t => sample_n(py, t, &ts))
    }

    fn __repr__(&self) -> String {
        format!("Trajectory({})", self.inner.config_value()).chars().take(300).collect()
    }
}
