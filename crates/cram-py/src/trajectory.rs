//! `Trajectory`: any desired joint trajectory of the two-link arm, built from a config dict.

use cram_core::trajectory::{AnyTrajectory, SampledTrajectory, Trajectory, TrajectoryConfig};
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{array2, from_python, matrix, positive, to_python, vector, with_capacity};
use crate::errors::OrPyErr;

/// A desired joint trajectory (θ_d, θ̇_d, θ̈_d) of the two-link arm.
#[pyclass(name = "Trajectory", module = "cram._cram", frozen)]
#[derive(Clone)]
pub struct PyTrajectory {
    pub inner: AnyTrajectory,
}

#[pymethods]
impl PyTrajectory {
    /// Build from a config dict with a `kind` key: "catching", "point_to_point" or "sampled".
    #[staticmethod]
    fn from_config(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c: TrajectoryConfig = from_python("trajectory", config)?;
        Ok(Self { inner: c.build().or_py()? })
    }

    /// A trajectory sampled every `sample_period` seconds: arrays (T, 2) of θ_d, θ̇_d, θ̈_d.
    #[staticmethod]
    #[pyo3(signature = (sample_period, theta, theta_dot, theta_ddot, hold_start=None))]
    fn sampled(
        sample_period: f64,
        theta: &Bound<'_, PyAny>,
        theta_dot: &Bound<'_, PyAny>,
        theta_ddot: &Bound<'_, PyAny>,
        hold_start: Option<f64>,
    ) -> PyResult<Self> {
        let (th, _) = matrix("theta", theta, 2)?;
        let (thd, _) = matrix("theta_dot", theta_dot, 2)?;
        let (thdd, _) = matrix("theta_ddot", theta_ddot, 2)?;
        let mut s =
            SampledTrajectory::<2>::from_flat(positive("sample_period", sample_period)?, &th, &thd, &thdd).or_py()?;
        if let Some(t) = hold_start {
            s = s.with_hold_start(t).or_py()?;
        }
        Ok(Self { inner: AnyTrajectory::Sampled(s) })
    }

    /// Length in seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// Start of the final hold phase, s, if any.
    #[getter]
    fn hold_start(&self) -> Option<f64> {
        self.inner.hold_start()
    }

    /// The config dict (with `kind`) that rebuilds this trajectory.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.config())
    }

    /// Sample at `times` (1-D): (θ_d, θ̇_d, θ̈_d), each (len(times), 2).
    #[allow(clippy::type_complexity)]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let ts = vector("times", times)?;
        let n = ts.len().saturating_mul(2);
        let (mut a, mut b, mut c) =
            (with_capacity("times", n)?, with_capacity("times", n)?, with_capacity("times", n)?);
        for &t in &ts {
            let d = self.inner.sample(t);
            a.extend_from_slice(d.theta.as_slice());
            b.extend_from_slice(d.theta_dot.as_slice());
            c.extend_from_slice(d.theta_ddot.as_slice());
        }
        Ok((array2(py, a, 2)?, array2(py, b, 2)?, array2(py, c, 2)?))
    }

    fn __repr__(&self) -> String {
        format!("Trajectory({:?})", self.inner.config()).chars().take(300).collect()
    }
}
