//! The terms of (84)–(88) that the modifications switch (Table II and ours, see
//! [`Modifications`]): the optimal factor, the robust terms and their gains, the filtered
//! backward differences, the torque the error `r3` compares with (the anti-windup), and the
//! robust torque kept inside the actuator's headroom. Each term is written once here; the law
//! in the parent module only says where it enters.

use nalgebra::SVector;

use super::{NeuroadaptiveConfig, Previous};
use crate::controller::{optimal_factor, robust_term, Modifications};

/// The switched terms of one control period of length `h`, for the gains of `config`.
pub(super) struct Terms<'a, const N: usize> {
    config: &'a NeuroadaptiveConfig<N>,
    m: Modifications,
    h: f64,
}

impl<'a, const N: usize> Terms<'a, N> {
    #[inline(always)]
    pub(super) fn new(config: &'a NeuroadaptiveConfig<N>, h: f64) -> Self {
        Self { config, m: config.modifications, h }
    }

    /// The optimal factor `s_i` of (84) on the network term `y` of stage error `z`: 1 without
    /// `optimal_factor`; with `smooth_factor` ramped over the cosine between `z` and `y`
    /// (width `factor_width`), otherwise over `zᵀy` with `gamma`. On one joint the cosine of
    /// two scalars is their sign, so the ramp would be a switch that drops the whole network
    /// term each time `z` crosses zero: there the smooth factor is 1 (the term always on).
    #[inline(always)]
    pub(super) fn factor(&self, z: &SVector<f64, N>, y: &SVector<f64, N>, gamma: f64) -> f64 {
        if !self.m.optimal_factor || (self.m.smooth_factor && N == 1) {
            1.0
        } else if self.m.smooth_factor {
            let scale = z.norm() * y.norm();
            if scale > 0.0 {
                optimal_factor(z.dot(y) / scale, self.config.factor_width)
            } else {
                1.0
            }
        } else {
            optimal_factor(z.dot(y), gamma)
        }
    }

    /// The robust term `‖r‖z/(‖z‖ + ε)` of (85)–(87) at `stage` with gain `r_norm`: zero
    /// without `robust_term`; with `gain_limited_robust` the boundary layer widened to
    /// `ε + ‖r‖/k_i`, so its gain stays below `robust_gain_limit[stage]`.
    #[inline(always)]
    pub(super) fn robust(&self, r_norm: f64, z: &SVector<f64, N>, stage: usize) -> SVector<f64, N> {
        let c = self.config;
        if !self.m.robust_term {
            SVector::zeros()
        } else if self.m.gain_limited_robust {
            robust_term(r_norm, z, c.epsilon + r_norm / c.robust_gain_limit[stage])
        } else {
            robust_term(r_norm, z, c.epsilon)
        }
    }

    /// The robust gain of `stage` in this period: `‖r_i(k)‖`, low-passed (time constant
    /// `robust_filter`, from the previous period's gain `previous`) with `filtered_robust_gain`.
    #[inline(always)]
    pub(super) fn gain(&self, previous: f64, r: &SVector<f64, N>) -> f64 {
        let r_norm = r.norm();
        if self.m.filtered_robust_gain {
            let a = self.h / (self.config.robust_filter + self.h);
            previous + (r_norm - previous) * a
        } else {
            r_norm
        }
    }

    /// A backward difference (`ẋ2` of (78), `ẋ3*` of (83)) as it enters the law: `raw`, or
    /// with `filtered_differences` low-passed from its previous value `previous` (time
    /// constant `difference_filter`).
    #[inline(always)]
    pub(super) fn difference(&self, previous: &SVector<f64, N>, raw: SVector<f64, N>) -> SVector<f64, N> {
        if self.m.filtered_differences {
            low_pass(previous, &raw, self.config.difference_filter, self.h)
        } else {
            raw
        }
    }

    /// The torque of period k − 1 that `r3` (81) compares Γ'3 with: the command, or with
    /// `applied_torque_error` the torque the actuator applied (anti-windup: a saturated command
    /// does not teach Γ3 a torque the plant never received); with `robust_free_torque_error`
    /// less the robust part of the command, so the robust term does not feed its own gain.
    #[inline(always)]
    pub(super) fn previous_torque(&self, prev: &Previous<N>) -> SVector<f64, N> {
        let torque = if self.m.applied_torque_error { prev.applied } else { prev.torque };
        if self.m.robust_free_torque_error {
            torque - prev.torque_robust
        } else {
            torque
        }
    }

    /// The robust part of the torque u (87), with `limited_robust_torque` kept inside the
    /// headroom the nominal part `nominal` leaves under the actuator's torque limit `limit`:
    /// `u = nominal − robust` within ±L where the nominal part leaves room, never pushing
    /// further out where it does not (max/min rather than clamp: no panic on NaN).
    #[inline(always)]
    pub(super) fn torque_robust(
        &self,
        robust: SVector<f64, N>,
        nominal: impl FnOnce() -> SVector<f64, N>,
        limit: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        if !self.m.limited_robust_torque {
            return robust;
        }
        let nominal = nominal();
        SVector::from_fn(|i, _| robust[i].max(-(limit[i] - nominal[i]).max(0.0)).min((limit[i] + nominal[i]).max(0.0)))
    }
}

/// One step of the first-order low-pass `y' = (x − y)/τ` discretised at period `h` (backward
/// Euler, stable for every τ ≥ 0; τ = 0 passes `x` through).
#[inline]
fn low_pass<const N: usize>(previous: &SVector<f64, N>, input: &SVector<f64, N>, tau: f64, h: f64) -> SVector<f64, N> {
    previous + (input - previous) * (h / (tau + h))
}
