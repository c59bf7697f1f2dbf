//! The configuration of the neuroadaptive backstepping controller: its gains (84)–(88), the
//! modifications switched on, the layout of its three networks, and the fit of gains and cell
//! sizes to an arm and a trajectory.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::controller::{
    link_loop_rate, robust_link_cap, spring_mode_rate_squared, torque_limit_factor, ControllerError, Fit,
    Modifications, Scheme, TrajectoryExtent, REFERENCE_MODE_RATE, REFERENCE_SPRING_RATE,
};
use crate::network::{BasisKind, CramConfig, OffsetScheme};
use crate::plant::ElasticArm;
use crate::trajectory::Trajectory;
use crate::validate;

/// The names of the networks Γ1, Γ2, Γ3 in errors and files.
pub(super) const NETWORK_NAMES: [&str; 3] = ["gamma1", "gamma2", "gamma3"];

/// CMAC layout of one network; the index and state dimensions follow from its place in the
/// controller. Defaults: the cell sizes known to work with the paper's gains (`docs/controllers.md`),
/// inside Table III's ranges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Cell size along each θ_d input, rad (Table III: 0.4–3.0).
    pub cell_theta: f64,
    /// Cell size along each θ̇_d input, rad/s (Table III: 0.15–0.2).
    pub cell_rate: f64,
    /// Cell size along each θ̈_d input, rad/s² (Table III: 0.4–1.0).
    pub cell_accel: f64,
    /// Number of CMAC layers L (the paper: 25).
    pub layers: usize,
    /// How the layers are displaced.
    pub offsets: OffsetScheme,
    /// CRAM (spline × RBF) or the plain CMAC spline basis.
    pub basis: BasisKind,
    /// RBF width σ_s over the state input.
    pub sigma: f64,
    /// Most cells the memory may store before an evaluation fails.
    pub max_cells: usize,
    /// Cells preallocated so that learning allocates nothing until that many exist.
    pub reserve_cells: usize,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            cell_theta: 3.0,
            cell_rate: 0.2,
            cell_accel: 1.0,
            layers: 25,
            offsets: OffsetScheme::Uniform,
            basis: BasisKind::Cram,
            sigma: 0.1,
            max_cells: 1 << 20,
            reserve_cells: 4096,
        }
    }
}

impl NetworkConfig {
    /// The network configuration for `joints` joints with `state_dim` state inputs and
    /// `joints` outputs, indexed by `(θ_d, θ̇_d, θ̈_d)`.
    pub fn cram_config(&self, joints: usize, state_dim: usize) -> CramConfig {
        let mut cell_sizes = vec![self.cell_theta; joints];
        cell_sizes.extend(std::iter::repeat_n(self.cell_rate, joints));
        cell_sizes.extend(std::iter::repeat_n(self.cell_accel, joints));
        CramConfig {
            layers: self.layers,
            offsets: self.offsets,
            basis: self.basis,
            sigma: self.sigma,
            max_cells: self.max_cells,
            reserve_cells: self.reserve_cells,
            ..CramConfig::new(3 * joints, state_dim, joints, cell_sizes)
        }
    }
}

/// Gains and options of the elastic-joint neuroadaptive controller. Every symbol of (84)–(88).
/// `Default` is scheme E with the paper's gains (`docs/controllers.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NeuroadaptiveConfig<const N: usize> {
    /// The scheme of Table II (or our F) this controller is the preset of, the label plots and
    /// tables give it; none for a controller built otherwise. A label only: `modifications`
    /// decide what the controller does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scheme: Option<Scheme>,
    /// Which performance modifications are on (Table II).
    #[serde(default = "neuroadaptive_elastic_config_defaults::modifications")]
    pub modifications: Modifications,
    /// Λ (diagonal) of `z1 = Λe1 + e2`.
    #[serde(default = "neuroadaptive_elastic_config_defaults::lambda::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "1/s"))]
    pub lambda: SVector<f64, N>,
    /// G1 (diagonal), feedback on z1 in the virtual control x3* (85).
    #[serde(default = "neuroadaptive_elastic_config_defaults::g1::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "s"))]
    pub g1: SVector<f64, N>,
    /// G2 (diagonal), feedback on z2 in the virtual control x4* (86).
    #[serde(default = "neuroadaptive_elastic_config_defaults::g2::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "1/s"))]
    pub g2: SVector<f64, N>,
    /// G3 (diagonal), feedback on z3 in the torque u (87).
    #[serde(default = "neuroadaptive_elastic_config_defaults::g3::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "N·m·s/rad"))]
    pub g3: SVector<f64, N>,
    /// β, the adaptation gain of (88).
    #[serde(default = "neuroadaptive_elastic_config_defaults::beta")]
    pub beta: f64,
    /// ν, the leakage (e-modification) gain of (88).
    #[serde(default = "neuroadaptive_elastic_config_defaults::nu")]
    pub nu: f64,
    /// η, the on-line learning gain of (88).
    #[serde(default = "neuroadaptive_elastic_config_defaults::eta")]
    pub eta: f64,
    /// γ_i of the optimal factor (84), one per network.
    #[serde(default = "neuroadaptive_elastic_config_defaults::gamma")]
    pub gamma: [f64; 3],
    /// ε of the robust terms `‖r‖z/(‖z‖ + ε)`.
    #[serde(default = "neuroadaptive_elastic_config_defaults::epsilon")]
    pub epsilon: f64,
    /// Layout of the networks Γ1, Γ2, Γ3.
    #[serde(default = "neuroadaptive_elastic_config_defaults::networks")]
    pub networks: [NetworkConfig; 3],
    /// `k_i`, the largest gain `‖r_i‖/(‖z_i‖ + ε + ‖r_i‖/k_i)` of each robust term, per stage
    /// (rad per unit z1, rad/s per rad, N·m per rad/s); used with `gain_limited_robust`.
    #[serde(default = "neuroadaptive_elastic_config_defaults::robust_gain_limit")]
    pub robust_gain_limit: [f64; 3],
    /// Time constant of the low-pass on the backward differences `ẋ2`, `ẋ3*`, s; used with
    /// `filtered_differences`.
    #[serde(default = "neuroadaptive_elastic_config_defaults::difference_filter")]
    pub difference_filter: f64,
    /// Time constant of the low-pass on the robust gains `‖r_i‖`, s; used with
    /// `filtered_robust_gain`.
    #[serde(default = "neuroadaptive_elastic_config_defaults::robust_filter")]
    pub robust_filter: f64,
    /// Width of the smooth optimal factor's ramp in the cosine between `z_i` and `Γ_iŵ_i`
    /// (0 < width ≤ 1); used with `smooth_factor`.
    #[serde(default = "neuroadaptive_elastic_config_defaults::factor_width")]
    pub factor_width: f64,
    /// Whether the gains and cell sizes above are used as written (`as_written`, the default
    /// of a config file) or, written for the paper's catching task, fitted to the trajectory
    /// the controller is built for (`trajectory`, scheme F's preset): see [`Fit`].
    #[serde(default)]
    pub fit: Fit,
}

crate::field_defaults!(neuroadaptive_elastic_config_defaults, NeuroadaptiveConfig { lambda: SVector<f64, N>, g1: SVector<f64, N>, g2: SVector<f64, N>, g3: SVector<f64, N> } { modifications: Modifications, beta: f64, nu: f64, eta: f64, gamma: [f64; 3], epsilon: f64, networks: [NetworkConfig; 3], robust_gain_limit: [f64; 3], difference_filter: f64, robust_filter: f64, factor_width: f64 });

impl<const N: usize> NeuroadaptiveConfig<N> {
    /// The preset of `scheme`. For A–E, the paper's gains with that scheme's modifications:
    /// Λ = G1 = G2 = G3 = 2I, β = ν = η = 1, γ_i = 1e-6, ε = 0.01, σ_s = 0.1, L = 25. F is ours,
    /// not the paper's: E's modifications and our five, with Λ = G1 = G2 = G3 = 3I and ν = 2
    /// (the gain-limited robust terms leave room for stiffer feedback and more leakage). The
    /// parameters of our modifications take F's values in every preset, so switching one of
    /// them on in A–E is one flag.
    pub fn paper(scheme: Scheme) -> Self {
        let paper_gain = SVector::repeat(2.0);
        let base = Self {
            scheme: Some(scheme),
            modifications: scheme.modifications(),
            lambda: paper_gain,
            g1: paper_gain,
            g2: paper_gain,
            g3: paper_gain,
            beta: 1.0,
            nu: 1.0,
            eta: 1.0,
            gamma: [1e-6; 3],
            epsilon: 0.01,
            networks: [NetworkConfig::default(), NetworkConfig::default(), NetworkConfig::default()],
            robust_gain_limit: [100.0, 300.0, 60.0],
            difference_filter: 0.01,
            robust_filter: 0.005,
            factor_width: 1.0,
            fit: Fit::AsWritten,
        };
        match scheme {
            Scheme::F => {
                let stiffer = SVector::repeat(3.0);
                Self { lambda: stiffer, g1: stiffer, g2: stiffer, g3: stiffer, nu: 2.0, fit: Fit::Trajectory, ..base }
            }
            _ => base,
        }
    }

    /// The config the controller is built with for `arm` following `trajectory` at control
    /// period `period`: itself with [`Fit::AsWritten`]; with [`Fit::Trajectory`], the gains
    /// and cell sizes fitted to the trajectory's [`TrajectoryExtent`] and to the arm's joint
    /// springs (and `fit` set to `as_written`, so fitting the result again changes nothing).
    /// With `s` the extent's [`speed_factor`](TrajectoryExtent::speed_factor) and `f_i` the
    /// arm's [`spring_factors`]: Λ, G2, G3 × s; G1_i × s·f_i, all of them less where the
    /// coupled link loop would outrun the reference ([`link_gain_factors`]); `k1` of
    /// `robust_gain_limit` × min_i f_i ÷ s, and off the catching task's references (s > 1, some
    /// f_i < 1, or the arm's fastest spring mode λ_max(M⁻¹K) above [`REFERENCE_MODE_RATE`]²) at
    /// most [`robust_link_cap`]; every network's `cell_theta`, `cell_rate` at least the trajectory's
    /// range and peak rate, `cell_accel` widened by `1/√(min_i f_i)` and at least the peak
    /// acceleration. On the paper's arm and catching task every value stays as written.
    pub fn fitted<T: Trajectory<N>>(&self, arm: &ElasticArm<N>, trajectory: &T, period: f64) -> Self {
        self.fitted_within(arm, trajectory, period, &[])
    }

    /// [`fitted`](Self::fitted) for an actuator with the torque limit `torque_limit` (empty:
    /// none; one value: every joint; else one per joint, as `ActuatorConfig::torque_limit`):
    /// with [`Fit::Trajectory`], on an arm whose fastest spring mode `λ_max(M⁻¹K)` is past
    /// [`REFERENCE_MODE_RATE`]², the feedback gains Λ, G1, G2, G3 are also multiplied by
    /// [`torque_limit_factor`] (at most 1; 1 without a limit or where the limit exceeds
    /// [`FEEDBACK_TORQUE_MARGIN`](crate::controller::FEEDBACK_TORQUE_MARGIN) times the
    /// trajectory's [`inversion_torque`](crate::controller::inversion_torque)). The paper's arm
    /// (slower spring modes, and F measured to cope with clipping there) keeps `fitted`'s values.
    pub fn fitted_within<T: Trajectory<N>>(
        &self,
        arm: &ElasticArm<N>,
        trajectory: &T,
        period: f64,
        torque_limit: &[f64],
    ) -> Self {
        let mut c = self.clone();
        if self.fit == Fit::AsWritten {
            return c;
        }
        let extent = TrajectoryExtent::of(trajectory, period);
        let s = extent.speed_factor();
        let theta = trajectory.sample(0.0).theta;
        let f = spring_factors(arm, &theta);
        c.lambda *= s;
        c.g1 = c.g1.component_mul(&link_gain_factors(arm, &theta, &f)) * s;
        c.g2 *= s;
        c.g3 *= s;
        c.robust_gain_limit[0] = c.robust_gain_limit[0] * f.min() / s;
        let bound = REFERENCE_MODE_RATE * REFERENCE_MODE_RATE;
        let coupled = spring_mode_rate_squared(arm, &theta).is_some_and(|rate| rate > bound);
        if s > 1.0 || f.min() < 1.0 || coupled {
            // Off the catching task's references, the first robust term at its steepest keeps
            // the link loop within half the bandwidth of the differences that feed ẋ3* to
            // stage 2 (`docs/controllers.md`).
            let lag = if self.modifications.filtered_differences { self.difference_filter.max(period) } else { period };
            let cap = robust_link_cap(arm, &theta, lag);
            c.robust_gain_limit[0] = c.robust_gain_limit[0].min(cap);
        }
        // The measured accelerations of a stiff joint carry its vibration, of a size that grows
        // with the spring rate √(K/M): the acceleration cells widen by the stiffest joint's
        // spring rate over the reference, 1/√(min f) (1 on the paper's arm).
        let widen = 1.0 / f.min().sqrt();
        for net in &mut c.networks {
            net.cell_theta = net.cell_theta.max(extent.range);
            net.cell_rate = net.cell_rate.max(extent.peak_rate);
            net.cell_accel = (net.cell_accel * widen).max(extent.peak_acceleration);
        }
        // Under a torque limit the task's own torque leaves too little headroom for, the
        // feedback is scaled down so that its first-trial torque stays near the limit
        // (`docs/controllers.md`); 1 without a limit.
        // Only on arms whose fastest spring mode is past the paper arm's (the mode the clipped
        // motor loops let run away): the paper's arm copes with clipping as written.
        let budget = if coupled { torque_limit_factor(arm, trajectory, period, torque_limit) } else { 1.0 };
        if budget < 1.0 {
            c.lambda *= budget;
            c.g1 *= budget;
            c.g2 *= budget;
            c.g3 *= budget;
        }
        c.fit = Fit::AsWritten;
        c
    }

    /// Reject out-of-range gains, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        validate::all_positive("lambda", &self.lambda)?;
        validate::all_positive("g1", &self.g1)?;
        validate::all_positive("g2", &self.g2)?;
        validate::all_positive("g3", &self.g3)?;
        validate::positive("beta", self.beta)?;
        validate::non_negative("nu", self.nu)?;
        validate::non_negative("eta", self.eta)?;
        for g in self.gamma {
            validate::positive("gamma", g)?;
        }
        validate::positive("epsilon", self.epsilon)?;
        for k in self.robust_gain_limit {
            validate::positive("robust_gain_limit", k)?;
        }
        validate::non_negative("difference_filter", self.difference_filter)?;
        validate::non_negative("robust_filter", self.robust_filter)?;
        validate::within("factor_width", self.factor_width, 1e-6, 1.0)?;
        Ok(())
    }

    /// [`validate`](Self::validate) and the networks' configs: everything
    /// [`Neuroadaptive::new`](super::Neuroadaptive::new) checks, allocating no network.
    pub fn check(&self) -> Result<(), ControllerError> {
        self.validate()?;
        for (i, p) in self.networks.iter().enumerate() {
            p.cram_config(N, (i + 2) * N)
                .validate()
                .map_err(|source| ControllerError::Network { network: NETWORK_NAMES[i], source })?;
        }
        let bytes = self.footprint();
        crate::budget::check_memory(
            "networks",
            || {
                format!(
                    "three networks for {N} joints at their max_cells ({:?})",
                    self.networks.iter().map(|p| p.max_cells).collect::<Vec<_>>()
                )
            },
            bytes,
        )?;
        Ok(())
    }

    /// Bytes the three networks Γ1, Γ2, Γ3 of an `N`-joint arm may hold at most, together:
    /// each at its `max_cells`, with `3N` index inputs, `2N`, `3N`, `4N` state inputs and `N`
    /// outputs ([`CramConfig::footprint`]).
    pub fn footprint(&self) -> u128 {
        self.networks
            .iter()
            .enumerate()
            .fold(0u128, |sum, (i, p)| sum.saturating_add(p.cram_config(N, (i + 2) * N).footprint()))
    }
}

impl<const N: usize> Default for NeuroadaptiveConfig<N> {
    fn default() -> Self {
        Self::paper(Scheme::E)
    }
}

/// The factors G1 is multiplied by (before the speed factor): the [`spring_factors`] `f` at
/// `theta`, and all of them times `Ω²/λ` where the coupled link loop they close is faster than
/// the reference, `λ = λ_max(M⁻¹K·diag(f))` ([`link_loop_rate`]) above `Ω²`, `Ω` =
/// [`REFERENCE_MODE_RATE`]. The per-joint factors read each joint's own inertia `M_ii`; on a
/// chain whose outer links are light the coupling makes the link loop faster than every
/// `K_i/M_ii` says (a three-link arm of 0.5, 0.4, 0.3 m: λ = 58 (rad/s)² against a largest
/// `f_i K_i/M_ii` of 4), and this brings it back. 1 on the paper's arm in every configuration.
pub fn link_gain_factors<const N: usize>(
    arm: &ElasticArm<N>,
    theta: &SVector<f64, N>,
    f: &SVector<f64, N>,
) -> SVector<f64, N> {
    let bound = REFERENCE_MODE_RATE * REFERENCE_MODE_RATE;
    match link_loop_rate(arm, theta, f) {
        Some(rate) if rate > bound => f * (bound / rate),
        _ => *f,
    }
}

/// Per joint `f_i = min(1, (M_ii / K_i)·ω_ref²)` at the configuration `theta`, with
/// `ω_ref` = [`REFERENCE_SPRING_RATE`]: 1 on a joint whose spring is as soft against its link
/// as the paper's (`√(K/M)` ≤ 2 rad/s), less on a stiffer one, so that G1 scaled by it keeps
/// the link loop's rate `G1·K/M` (non-finite factors are 1).
pub fn spring_factors<const N: usize>(arm: &ElasticArm<N>, theta: &SVector<f64, N>) -> SVector<f64, N> {
    let m = arm.chain().mass_matrix(theta);
    let k = &arm.params().stiffness;
    let w2 = REFERENCE_SPRING_RATE * REFERENCE_SPRING_RATE;
    SVector::from_fn(|i, _| {
        let f = m[(i, i)] / k[i] * w2;
        if f.is_finite() && f > 0.0 {
            f.min(1.0)
        } else {
            1.0
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::budget::{BudgetError, MEMORY_BYTES};
    use crate::controller::Neuroadaptive;

    /// The three networks are checked together before any is allocated: at seven joints the
    /// defaults fit the budget, while twice their `max_cells` passes each network's own check
    /// and not the sum (a per-network check alone lets it through and fails here).
    #[test]
    fn the_networks_memory_is_checked_together_before_allocating() {
        let config = NeuroadaptiveConfig::<7>::paper(Scheme::F);
        assert!(config.footprint() <= MEMORY_BYTES as u128, "{}", config.footprint());
        config.check().unwrap();
        let mut big = config.clone();
        for p in &mut big.networks {
            p.max_cells *= 2;
        }
        for (i, p) in big.networks.iter().enumerate() {
            p.cram_config(7, (i + 2) * 7).validate().unwrap();
        }
        assert!(matches!(big.check(), Err(ControllerError::Budget(BudgetError::Memory { field: "networks", .. }))));
        assert!(matches!(Neuroadaptive::new(big), Err(ControllerError::Budget(_))));
        // Two joints keep the paper's headroom.
        assert!(NeuroadaptiveConfig::<2>::paper(Scheme::F).footprint() < MEMORY_BYTES as u128 / 4);
    }
}
