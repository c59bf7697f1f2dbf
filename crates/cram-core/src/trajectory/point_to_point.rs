//! A joint-space rest-to-rest move: `θ_d(t) = start + (goal − start)·s(t/T)` over the move time
//! `T`, then a hold at `goal`. Before `t = 0` it holds `start`.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::poly::{eval3, QUINTIC, SEPTIC};
use super::{Desired, Trajectory, TrajectoryError};
use crate::validate;

/// Shape `s(τ)` of a rest-to-rest move, `s(0) = 0`, `s(1) = 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Blend {
    /// `10τ³ − 15τ⁴ + 6τ⁵`: zero rate and acceleration at the ends; the jerk jumps there (C²).
    Quintic,
    /// `35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷`: zero rate, acceleration and jerk at the ends (C³), which
    /// model-based backstepping needs.
    #[default]
    Septic,
}

impl Blend {
    fn coefficients(self) -> &'static [f64] {
        match self {
            Self::Quintic => &QUINTIC,
            Self::Septic => &SEPTIC,
        }
    }

    /// `[s, s', s'', s''']` at `tau` (derivatives in τ).
    pub fn eval(self, tau: f64) -> [f64; 4] {
        eval3(self.coefficients(), tau)
    }
}

fn default_hold_time() -> f64 {
    2.0
}

/// Parameters of a [`PointToPoint`] move. `Default` moves from the straight arm θ = 0 (where
/// `docs/model.md` gives the paper arm's modal frequencies) to 0.5 rad on every joint in 3 s and
/// holds 2 s: peak rate ≈ 0.36 rad/s and acceleration ≈ 0.42 rad/s² per joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PointToPointConfig<const N: usize> {
    /// Joint angles at the start, rad.
    #[schemars(with = "Vec<f64>")]
    pub start: SVector<f64, N>,
    /// Joint angles at the end of the move, rad.
    #[schemars(with = "Vec<f64>")]
    pub goal: SVector<f64, N>,
    /// Duration of the move, s (the trajectory's [`Trajectory::duration`] adds `hold_time`).
    pub move_time: f64,
    /// Duration of the hold at `goal` after the move, s.
    #[serde(default = "default_hold_time")]
    pub hold_time: f64,
    /// Shape of the move.
    #[serde(default)]
    pub blend: Blend,
}

impl<const N: usize> Default for PointToPointConfig<N> {
    fn default() -> Self {
        Self {
            start: SVector::zeros(),
            goal: SVector::repeat(0.5),
            move_time: 3.0,
            hold_time: default_hold_time(),
            blend: Blend::Septic,
        }
    }
}

impl<const N: usize> PointToPointConfig<N> {
    /// Reject non-finite angles, a non-positive move time or a negative hold, naming the field.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        // Joint angles beyond ±10³ rad and moves shorter than 1 ms overflow the blend's derivatives.
        for (&a, &b) in self.start.iter().zip(self.goal.iter()) {
            validate::within("start", a, -1e3, 1e3)?;
            validate::within("goal", b, -1e3, 1e3)?;
        }
        validate::within("move_time", self.move_time, 1e-3, 1e5)?;
        validate::within("hold_time", self.hold_time, 0.0, 1e5)?;
        Ok(())
    }
}

/// A joint-space rest-to-rest move and hold, built from validated parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPoint<const N: usize> {
    params: PointToPointConfig<N>,
}

impl<const N: usize> PointToPoint<N> {
    /// Validate the parameters.
    pub fn new(params: PointToPointConfig<N>) -> Result<Self, TrajectoryError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &PointToPointConfig<N> {
        &self.params
    }

    /// Desired joint jerk `θ⃛_d` at `t`, rad/s³.
    pub fn jerk(&self, t: f64) -> SVector<f64, N> {
        self.jet(t)[3]
    }

    fn jet(&self, t: f64) -> [SVector<f64, N>; 4] {
        let p = &self.params;
        let z = SVector::zeros();
        if t.is_nan() || t <= 0.0 {
            return [p.start, z, z, z];
        }
        if t >= p.move_time {
            return [p.goal, z, z, z];
        }
        let big_t = p.move_time;
        let [s0, s1, s2, s3] = p.blend.eval(t / big_t);
        let delta = p.goal - p.start;
        [
            p.start + delta * s0,
            delta * (s1 / big_t),
            delta * (s2 / (big_t * big_t)),
            delta * (s3 / (big_t * big_t * big_t)),
        ]
    }
}

impl<const N: usize> Trajectory<N> for PointToPoint<N> {
    /// `move_time + hold_time`.
    fn duration(&self) -> f64 {
        self.params.move_time + self.params.hold_time
    }

    #[inline]
    fn sample(&self, t: f64) -> Desired<N> {
        let [theta, theta_dot, theta_ddot, _] = self.jet(t);
        Desired { theta, theta_dot, theta_ddot }
    }

    /// `move_time`.
    fn hold_start(&self) -> Option<f64> {
        Some(self.params.move_time)
    }
}
