//! A periodic excitation: a finite Fourier series per joint, the standard excitation of
//! identification, faded in from rest.
//!
//! `θ_d(t) = center + w(t) · f(t)`, `f(t) = Σ_{l=1..L} a_l sin(l ω t) + b_l cos(l ω t)` with
//! `ω = 2π / base_period` and the fade-in `w(t) = s(t / ramp_time)`, `s` the septic blend
//! (`w = 1` after the ramp). Both factors are smooth and `s` has zero rate, acceleration and
//! jerk at its ends, so `θ_d` is C³ everywhere (C^∞ outside `t = ramp_time`) and a trial starts
//! at rest at `center` with zero acceleration and jerk, as backstepping needs. After the last
//! period it holds `θ_d(duration)` with zero rates.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::poly::{eval3, SEPTIC};
use super::{Desired, Trajectory, TrajectoryError};
use crate::validate;

/// Most harmonics of a [`Periodic`] trajectory.
pub const MAX_HARMONICS: usize = 32;

fn default_ramp_time() -> f64 {
    1.0
}

fn default_cycles() -> f64 {
    1.0
}

/// Parameters of a [`Periodic`] excitation trajectory (a finite Fourier series per joint).
/// `Default` (any number of joints): 0.2 rad sine amplitude on the first harmonic of a 5 s
/// period about θ = 0, one period after a 1 s fade-in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PeriodicConfig<const N: usize> {
    /// The joint angles the excitation oscillates about (and starts from, at rest), rad.
    #[schemars(with = "Vec<f64>")]
    pub center: SVector<f64, N>,
    /// The period of the first harmonic, s: harmonic `l` has frequency `l / base_period`.
    pub base_period: f64,
    /// Sine amplitudes, one row of `N` joints per harmonic `l = 1, 2, …`, rad.
    #[schemars(with = "Vec<Vec<f64>>")]
    pub sine: Vec<SVector<f64, N>>,
    /// Cosine amplitudes, as many rows as `sine` (or none: all zero), rad.
    #[serde(default)]
    #[schemars(with = "Vec<Vec<f64>>")]
    pub cosine: Vec<SVector<f64, N>>,
    /// Length of the fade-in from rest, s (0: none, the trial starts with a rate error).
    #[serde(default = "default_ramp_time")]
    pub ramp_time: f64,
    /// Number of base periods after the fade-in (any positive real).
    #[serde(default = "default_cycles")]
    pub cycles: f64,
}

impl<const N: usize> Default for PeriodicConfig<N> {
    fn default() -> Self {
        Self {
            center: SVector::zeros(),
            base_period: 5.0,
            sine: vec![SVector::repeat(0.2)],
            cosine: Vec::new(),
            ramp_time: default_ramp_time(),
            cycles: default_cycles(),
        }
    }
}

impl<const N: usize> PeriodicConfig<N> {
    /// Reject non-finite or out-of-range values and mismatched amplitude rows, naming the field.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        for &c in self.center.iter() {
            validate::within("center", c, -1e3, 1e3)?;
        }
        validate::within("base_period", self.base_period, 1e-3, 1e5)?;
        validate::within("ramp_time", self.ramp_time, 0.0, 1e5)?;
        validate::within("cycles", self.cycles, 1e-6, 1e6)?;
        if self.sine.is_empty() || self.sine.len() > MAX_HARMONICS {
            return Err(TrajectoryError::OutOfRange {
                field: "sine",
                value: self.sine.len() as f64,
                min: 1.0,
                max: MAX_HARMONICS as f64,
            });
        }
        if !self.cosine.is_empty() && self.cosine.len() != self.sine.len() {
            return Err(TrajectoryError::Length {
                field: "cosine",
                expected: self.sine.len(),
                actual: self.cosine.len(),
            });
        }
        for (field, rows) in [("sine", &self.sine), ("cosine", &self.cosine)] {
            for (sample, row) in rows.iter().enumerate() {
                for (joint, &value) in row.iter().enumerate() {
                    if !value.is_finite() || value.abs() > 1e3 {
                        return Err(TrajectoryError::NotFiniteSample { field, sample, joint, value });
                    }
                }
            }
        }
        Ok(())
    }
}

/// A periodic excitation trajectory, built from validated parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Periodic<const N: usize> {
    params: PeriodicConfig<N>,
    /// Sine and cosine amplitudes per harmonic (cosine zero when not given).
    harmonics: Vec<(SVector<f64, N>, SVector<f64, N>)>,
}

impl<const N: usize> Periodic<N> {
    /// Validate the parameters.
    pub fn new(params: PeriodicConfig<N>) -> Result<Self, TrajectoryError> {
        params.validate()?;
        let harmonics = params
            .sine
            .iter()
            .enumerate()
            .map(|(l, a)| (*a, params.cosine.get(l).copied().unwrap_or_else(SVector::zeros)))
            .collect();
        Ok(Self { params, harmonics })
    }

    /// The parameters.
    pub fn params(&self) -> &PeriodicConfig<N> {
        &self.params
    }

    /// `[θ, θ̇, θ̈, θ⃛]` at `t` inside the trajectory.
    fn jet(&self, t: f64) -> [SVector<f64, N>; 4] {
        let omega = std::f64::consts::TAU / self.params.base_period;
        // f and its first three derivatives.
        let mut f = [SVector::<f64, N>::zeros(); 4];
        for (l, (a, b)) in self.harmonics.iter().enumerate() {
            let w = omega * (l + 1) as f64;
            let (s, c) = (w * t).sin_cos();
            f[0] += a * s + b * c;
            f[1] += (a * c - b * s) * w;
            f[2] -= (a * s + b * c) * (w * w);
            f[3] -= (a * c - b * s) * (w * w * w);
        }
        let ramp = self.params.ramp_time;
        let [w0, w1, w2, w3] = if ramp > 0.0 && t < ramp {
            let [s0, s1, s2, s3] = eval3(&SEPTIC, t / ramp);
            [s0, s1 / ramp, s2 / (ramp * ramp), s3 / (ramp * ramp * ramp)]
        } else {
            [1.0, 0.0, 0.0, 0.0]
        };
        // Leibniz: (w f)^(k) = Σ C(k, j) w^(j) f^(k−j).
        [
            self.params.center + f[0] * w0,
            f[1] * w0 + f[0] * w1,
            f[2] * w0 + f[1] * (2.0 * w1) + f[0] * w2,
            f[3] * w0 + f[2] * (3.0 * w1) + f[1] * (3.0 * w2) + f[0] * w3,
        ]
    }

    /// Desired joint jerk `θ⃛_d` at `t`, rad/s³ (zero outside the trajectory).
    pub fn jerk(&self, t: f64) -> SVector<f64, N> {
        if t.is_nan() || t <= 0.0 || t >= self.duration() {
            return SVector::zeros();
        }
        self.jet(t)[3]
    }
}

impl<const N: usize> Trajectory<N> for Periodic<N> {
    /// `ramp_time + cycles · base_period`.
    fn duration(&self) -> f64 {
        self.params.ramp_time + self.params.cycles * self.params.base_period
    }

    #[inline]
    fn sample(&self, t: f64) -> Desired<N> {
        if t.is_nan() || t <= 0.0 {
            return Desired::at_rest(self.params.center);
        }
        let end = self.duration();
        if t >= end {
            return Desired::at_rest(self.jet(end)[0]);
        }
        let [theta, theta_dot, theta_ddot, _] = self.jet(t);
        Desired { theta, theta_dot, theta_ddot }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn excitation() -> Periodic<3> {
        Periodic::new(PeriodicConfig {
            center: Vector3::new(0.1, -0.2, 0.3),
            base_period: 2.0,
            sine: vec![Vector3::new(0.2, 0.1, -0.1), Vector3::new(0.05, 0.0, 0.02)],
            cosine: vec![Vector3::new(0.0, 0.1, 0.0), Vector3::new(-0.03, 0.01, 0.0)],
            ramp_time: 0.5,
            cycles: 1.5,
        })
        .unwrap()
    }

    #[test]
    fn starts_at_rest_at_the_center_and_lasts_ramp_plus_cycles() {
        let p = excitation();
        assert_eq!(p.duration(), 0.5 + 1.5 * 2.0);
        let d = p.sample(0.0);
        assert_eq!(d.theta, Vector3::new(0.1, -0.2, 0.3));
        assert_eq!(d.theta_dot, Vector3::zeros());
        let early = p.sample(1e-4);
        assert!((early.theta - d.theta).norm() < 1e-12 && early.theta_dot.norm() < 1e-8);
        // The jerk is continuous: zero at the start, linear in t there.
        assert!(p.jerk(1e-7).norm() < 1e-3 && p.jerk(1e-7).norm() < 0.1 * p.jerk(1e-4).norm());
    }

    #[test]
    fn derivatives_match_central_differences_across_the_ramp_end() {
        let p = excitation();
        let h = 1e-5;
        for &t in &[0.1, 0.3, 0.5 - 2e-5, 0.5 + 2e-5, 1.2, 3.0] {
            let (a, b) = (p.sample(t - h), p.sample(t + h));
            let rate = (b.theta - a.theta) / (2.0 * h);
            let accel = (b.theta_dot - a.theta_dot) / (2.0 * h);
            let jerk = (b.theta_ddot - a.theta_ddot) / (2.0 * h);
            let d = p.sample(t);
            assert!((rate - d.theta_dot).norm() < 1e-6, "rate at {t}");
            assert!((accel - d.theta_ddot).norm() < 1e-5, "accel at {t}");
            assert!((jerk - p.jerk(t)).norm() < 1e-3 * (1.0 + p.jerk(t).norm()), "jerk at {t}");
        }
    }

    #[test]
    fn after_the_ramp_it_is_the_fourier_series() {
        let p = excitation();
        let t = 1.7;
        let omega = std::f64::consts::TAU / 2.0;
        let expect = Vector3::new(
            0.1 + 0.2 * (omega * t).sin() + 0.05 * (2.0 * omega * t).sin() - 0.03 * (2.0 * omega * t).cos(),
            -0.2 + 0.1 * (omega * t).sin() + 0.1 * (omega * t).cos() + 0.01 * (2.0 * omega * t).cos(),
            0.3 - 0.1 * (omega * t).sin() + 0.02 * (2.0 * omega * t).sin(),
        );
        assert!((p.sample(t).theta - expect).norm() < 1e-14);
        // It holds its end with zero rates.
        let end = p.sample(10.0);
        assert_eq!(end.theta_dot, Vector3::zeros());
        assert!((end.theta - p.sample(p.duration() - 1e-9).theta).norm() < 1e-6);
    }

    #[test]
    fn refuses_bad_rows_naming_the_field() {
        let c = PeriodicConfig::<2> { cosine: vec![SVector::zeros(), SVector::zeros()], ..Default::default() };
        assert!(matches!(Periodic::new(c), Err(TrajectoryError::Length { field: "cosine", .. })));
        let mut c = PeriodicConfig::<2>::default();
        c.sine.clear();
        assert!(matches!(Periodic::new(c), Err(TrajectoryError::OutOfRange { field: "sine", .. })));
        let mut c = PeriodicConfig::<2>::default();
        c.sine[0][1] = f64::NAN;
        assert!(matches!(Periodic::new(c), Err(TrajectoryError::NotFiniteSample { field: "sine", joint: 1, .. })));
        let c = PeriodicConfig::<2> { base_period: 0.0, ..Default::default() };
        assert!(Periodic::new(c).is_err());
    }
}
