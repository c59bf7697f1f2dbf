//! A user-supplied desired trajectory: θ_d, θ̇_d and θ̈_d given at a fixed sample period.
//!
//! [`Trajectory::sample`] interpolates each of the three arrays **linearly and independently**
//! between samples; it does not differentiate anything. Keeping θ̇_d and θ̈_d consistent with
//! θ_d (θ̇_d ≈ dθ_d/dt, θ̈_d ≈ dθ̇_d/dt) is the user's responsibility, and so is smoothness:
//! a linear interpolant has kinks at the samples, so a controller that differentiates θ̈_d in
//! t sees a piecewise-constant derivative. Sample at the control period and such a controller
//! steps exactly on the samples. Before the first sample it holds the first sample, after the
//! last sample the last sample, both **as given** (rates not zeroed).

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::{Desired, Trajectory, TrajectoryError};
use crate::validate;

/// The data of a [`SampledTrajectory`] trajectory, serialisable with its arrays (`theta = [[θ1, θ2], …]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SampledTrajectoryConfig<const N: usize> {
    /// Spacing of the samples, s; sample `k` is at `t = k·sample_period` (TOML also reads the
    /// older name `dt`).
    #[serde(alias = "dt")]
    pub sample_period: f64,
    /// Desired joint angles at each sample, rad.
    #[schemars(with = "Vec<Vec<f64>>")]
    pub theta: Vec<SVector<f64, N>>,
    /// Desired joint rates at each sample, rad/s.
    #[schemars(with = "Vec<Vec<f64>>")]
    pub theta_dot: Vec<SVector<f64, N>>,
    /// Desired joint accelerations at each sample, rad/s².
    #[schemars(with = "Vec<Vec<f64>>")]
    pub theta_ddot: Vec<SVector<f64, N>>,
    /// Start of the final rest phase, s, if the trajectory has one (for the residual-vibration
    /// metric); within `[0, (len − 1)·sample_period]`.
    #[serde(default)]
    pub hold_start: Option<f64>,
}

impl<const N: usize> SampledTrajectoryConfig<N> {
    /// Reject a non-positive or non-finite `sample_period`, arrays of unequal length or with fewer than
    /// two samples, non-finite values and an out-of-range `hold_start`, naming the field.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        validate::positive("sample_period", self.sample_period)?;
        let len = self.theta.len();
        if len < 2 {
            return Err(TrajectoryError::TooFewSamples { field: "theta", min: 2, actual: len });
        }
        for (field, data) in [("theta", &self.theta), ("theta_dot", &self.theta_dot), ("theta_ddot", &self.theta_ddot)]
        {
            if data.len() != len {
                return Err(TrajectoryError::Length { field, expected: len, actual: data.len() });
            }
            for (sample, row) in data.iter().enumerate() {
                if let Some((joint, &value)) = row.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                    return Err(TrajectoryError::NotFiniteSample { field, sample, joint, value });
                }
            }
        }
        if let Some(h) = self.hold_start {
            let max = (len - 1) as f64 * self.sample_period;
            if !(0.0..=max).contains(&h) {
                return Err(TrajectoryError::OutOfRange { field: "hold_start", value: h, min: 0.0, max });
            }
        }
        Ok(())
    }
}

/// A sampled trajectory, built from validated data; see the module doc for how it is
/// interpolated.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTrajectory<const N: usize> {
    params: SampledTrajectoryConfig<N>,
}

/// Split a flat row-major `T × N` array into rows.
fn rows<const N: usize>(field: &'static str, flat: &[f64]) -> Result<Vec<SVector<f64, N>>, TrajectoryError> {
    if N == 0 || !flat.len().is_multiple_of(N) {
        return Err(TrajectoryError::NotRows { field, len: flat.len(), joints: N });
    }
    Ok(flat.chunks_exact(N).map(SVector::from_column_slice).collect())
}

impl<const N: usize> SampledTrajectory<N> {
    /// Build from per-sample vectors spaced `sample_period` apart, with no hold phase.
    pub fn new(
        sample_period: f64,
        theta: Vec<SVector<f64, N>>,
        theta_dot: Vec<SVector<f64, N>>,
        theta_ddot: Vec<SVector<f64, N>>,
    ) -> Result<Self, TrajectoryError> {
        Self::from_params(SampledTrajectoryConfig { sample_period, theta, theta_dot, theta_ddot, hold_start: None })
    }

    /// Build from flat row-major `T × N` arrays (sample `k`, joint `i` at index `k·N + i`), as
    /// NumPy's C-ordered `(T, N)` arrays arrive from Python.
    pub fn from_flat(
        sample_period: f64,
        theta: &[f64],
        theta_dot: &[f64],
        theta_ddot: &[f64],
    ) -> Result<Self, TrajectoryError> {
        Self::new(sample_period, rows("theta", theta)?, rows("theta_dot", theta_dot)?, rows("theta_ddot", theta_ddot)?)
    }

    /// Validate the data and build.
    pub fn from_params(params: SampledTrajectoryConfig<N>) -> Result<Self, TrajectoryError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The same trajectory with a final rest phase starting at `hold_start`, s.
    pub fn with_hold_start(mut self, hold_start: f64) -> Result<Self, TrajectoryError> {
        self.params.hold_start = Some(hold_start);
        self.params.validate()?;
        Ok(self)
    }

    /// The data.
    pub fn params(&self) -> &SampledTrajectoryConfig<N> {
        &self.params
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.params.theta.len()
    }

    /// Always `false`: a valid trajectory has at least two samples.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Spacing of the samples, s.
    pub fn sample_period(&self) -> f64 {
        self.params.sample_period
    }

    fn at(&self, k: usize) -> Desired<N> {
        let p = &self.params;
        Desired { theta: p.theta[k], theta_dot: p.theta_dot[k], theta_ddot: p.theta_ddot[k] }
    }
}

impl<const N: usize> Trajectory<N> for SampledTrajectory<N> {
    /// `(len − 1)·sample_period`, the time of the last sample.
    fn duration(&self) -> f64 {
        (self.len() - 1) as f64 * self.params.sample_period
    }

    fn sample(&self, t: f64) -> Desired<N> {
        let last = self.len() - 1;
        let x = t / self.params.sample_period;
        if x.is_nan() || x <= 0.0 {
            return self.at(0);
        }
        if x >= last as f64 {
            return self.at(last);
        }
        // 0 < x < last, so 0 <= k <= last − 1.
        let k = (x.floor() as usize).min(last - 1);
        let f = x - k as f64;
        let p = &self.params;
        let lerp = |v: &[SVector<f64, N>]| v[k] + (v[k + 1] - v[k]) * f;
        Desired { theta: lerp(&p.theta), theta_dot: lerp(&p.theta_dot), theta_ddot: lerp(&p.theta_ddot) }
    }

    fn hold_start(&self) -> Option<f64> {
        self.params.hold_start
    }
}
