//! Neuroadaptive backstepping for the elastic-joint arm, (85)–(88) of the paper read with the
//! corrections written in `docs/controllers.md`: three CRAM networks Γ1, Γ2, Γ3 indexed by the desired
//! trajectory `v = (θ_d, θ̇_d, θ̈_d)`, with Γ'1, Γ'3 the same memories indexed by the actual
//! `(x1, x2, ẋ2)` for on-line learning.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::{
    check_period, optimal_factor, robust_term, ControllerError, FeedbackLaw, Fit, Modifications, Scheme, Signals,
    TrajectoryExtent,
};
use crate::network::{BasisKind, Cram, CramConfig, LeakTarget, OffsetScheme, Positions, Site};
use crate::plant::{ElasticArm, ElasticState};
use crate::trajectory::{Desired, Trajectory};
use crate::validate;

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
    /// arm's [`spring_factors`]: Λ, G2, G3 × s; G1_i × s·f_i; `k1` of `robust_gain_limit`
    /// × min_i f_i ÷ s; every network's `cell_theta`, `cell_rate` at least the trajectory's
    /// range and peak rate, `cell_accel` widened by `1/√(min_i f_i)` and at least the peak
    /// acceleration. On the paper's arm and catching task every value stays as written.
    pub fn fitted<T: Trajectory<N>>(&self, arm: &ElasticArm<N>, trajectory: &T, period: f64) -> Self {
        let mut c = self.clone();
        if self.fit == Fit::AsWritten {
            return c;
        }
        let extent = TrajectoryExtent::of(trajectory, period);
        let s = extent.speed_factor();
        let f = spring_factors(arm, &trajectory.sample(0.0).theta);
        c.lambda *= s;
        c.g1 = c.g1.component_mul(&f) * s;
        c.g2 *= s;
        c.g3 *= s;
        c.robust_gain_limit[0] = c.robust_gain_limit[0] * f.min() / s;
        // The measured accelerations of a stiff joint carry its vibration, of a size that grows
        // with the spring rate √(K/M): the acceleration cells widen by the stiffest joint's
        // spring rate over the reference, 1/√(min f) (1 on the paper's arm).
        let widen = 1.0 / f.min().sqrt();
        for net in &mut c.networks {
            net.cell_theta = net.cell_theta.max(extent.range);
            net.cell_rate = net.cell_rate.max(extent.peak_rate);
            net.cell_accel = (net.cell_accel * widen).max(extent.peak_acceleration);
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
    /// [`Neuroadaptive::new`] checks, allocating no network.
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

/// Per joint `f_i = min(1, (M_ii / K_i)·ω_ref²)` at the configuration `theta`, with
/// `ω_ref` = [`REFERENCE_SPRING_RATE`](super::REFERENCE_SPRING_RATE): 1 on a joint whose
/// spring is as soft against its link as the paper's (`√(K/M)` ≤ 2 rad/s), less on a stiffer
/// one, so that G1 scaled by it keeps the link loop's rate `G1·K/M` (non-finite factors are 1).
pub fn spring_factors<const N: usize>(arm: &ElasticArm<N>, theta: &SVector<f64, N>) -> SVector<f64, N> {
    let m = arm.chain().mass_matrix(theta);
    let k = &arm.params().stiffness;
    let w2 = super::REFERENCE_SPRING_RATE * super::REFERENCE_SPRING_RATE;
    SVector::from_fn(|i, _| {
        let f = m[(i, i)] / k[i] * w2;
        if f.is_finite() && f > 0.0 {
            f.min(1.0)
        } else {
            1.0
        }
    })
}

/// Evaluation sites: where each of the five network evaluations was last, so RBF centres move
/// only when a cell is entered at that site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Sites {
    gamma1: Site,
    gamma1_actual: Site,
    gamma2: Site,
    gamma3: Site,
    gamma3_actual: Site,
}

/// What the controller remembers from the previous control period: the samples the backward
/// differences need, the torque it applied (which produced the acceleration measured over the
/// period), and the filter states of scheme F's low-passes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Previous<const N: usize> {
    /// False at the first period of a trial: no backward differences yet.
    valid: bool,
    theta_dot: SVector<f64, N>,
    x3_star: SVector<f64, N>,
    torque: SVector<f64, N>,
    /// The robust part `‖r3‖z3/(‖z3‖ + ε)` of `torque`.
    #[serde(default = "SVector::zeros")]
    torque_robust: SVector<f64, N>,
    /// Low-passed `ẋ2` and `ẋ3*` (with `filtered_differences`).
    #[serde(default = "SVector::zeros")]
    acceleration: SVector<f64, N>,
    #[serde(default = "SVector::zeros")]
    x3_star_dot: SVector<f64, N>,
    /// The robust gains used in the previous period (low-passed with `filtered_robust_gain`).
    r_norm: [f64; 3],
    /// The torque the actuator applied in the previous period (`torque` unless the loop
    /// reported otherwise).
    #[serde(default = "SVector::zeros")]
    applied: SVector<f64, N>,
    /// The actuator's torque limit per joint as last reported (`f64::MAX` where none).
    #[serde(default = "unlimited")]
    torque_limit: SVector<f64, N>,
}

/// No torque limit (as a finite number, so the state stays encodable).
fn unlimited<const N: usize>() -> SVector<f64, N> {
    SVector::repeat(f64::MAX)
}

impl<const N: usize> Previous<N> {
    fn cleared() -> Self {
        Self {
            valid: false,
            theta_dot: SVector::zeros(),
            x3_star: SVector::zeros(),
            torque: SVector::zeros(),
            torque_robust: SVector::zeros(),
            acceleration: SVector::zeros(),
            x3_star_dot: SVector::zeros(),
            r_norm: [0.0; 3],
            applied: SVector::zeros(),
            torque_limit: unlimited(),
        }
    }
}

/// One step of the first-order low-pass `y' = (x − y)/τ` discretised at period `h` (backward
/// Euler, stable for every τ ≥ 0; τ = 0 passes `x` through).
#[inline]
fn low_pass<const N: usize>(previous: &SVector<f64, N>, input: &SVector<f64, N>, tau: f64, h: f64) -> SVector<f64, N> {
    previous + (input - previous) * (h / (tau + h))
}

/// Scratch for the index positions shared between networks (recomputed at every control
/// period, so not part of the controller's value).
#[derive(Debug, Clone, Default)]
struct SharedPositions {
    /// Of the desired index `(θ_d, θ̇_d, θ̈_d)`, for Γ1, Γ2, Γ3.
    desired: Positions,
    /// Of the actual index `(x1, x2, ẋ2)`, for Γ'1, Γ'3.
    actual: Positions,
}

impl PartialEq for SharedPositions {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The neuroadaptive backstepping controller (85)–(88) with its three networks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Neuroadaptive<const N: usize> {
    config: NeuroadaptiveConfig<N>,
    networks: [Cram; 3],
    sites: Sites,
    previous: Previous<N>,
    #[serde(skip)]
    signals: Signals,
    #[serde(skip)]
    positions: SharedPositions,
}

const NETWORK_NAMES: [&str; 3] = ["gamma1", "gamma2", "gamma3"];

impl<const N: usize> Neuroadaptive<N> {
    /// Build the controller and its (empty) networks.
    pub fn new(config: NeuroadaptiveConfig<N>) -> Result<Self, ControllerError> {
        // Every network's config and their memory together, before anything is allocated.
        config.check()?;
        let mut networks = Vec::with_capacity(3);
        for (i, p) in config.networks.iter().enumerate() {
            let net = Cram::new(p.cram_config(N, (i + 2) * N))
                .map_err(|source| ControllerError::Network { network: NETWORK_NAMES[i], source })?;
            networks.push(net);
        }
        let networks: [Cram; 3] = networks.try_into().expect("three networks");
        let sites = Sites {
            gamma1: networks[0].new_site(),
            gamma1_actual: networks[0].new_site(),
            gamma2: networks[1].new_site(),
            gamma3: networks[2].new_site(),
            gamma3_actual: networks[2].new_site(),
        };
        let positions = SharedPositions { desired: networks[0].new_positions(), actual: networks[0].new_positions() };
        Ok(Self { config, networks, sites, previous: Previous::cleared(), signals: Signals::default(), positions })
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &NeuroadaptiveConfig<N> {
        &self.config
    }

    /// The networks Γ1, Γ2, Γ3.
    pub fn networks(&self) -> &[Cram; 3] {
        &self.networks
    }

    /// Largest |weight| over the three networks.
    pub fn max_abs_weight(&self) -> f64 {
        self.networks.iter().map(Cram::max_abs_weight).fold(0.0, f64::max)
    }
}

/// Whether two networks have the same index geometry (layers, offsets, cell sizes), so that
/// the positions of an index computed by one serve the other.
fn same_geometry(a: &Cram, b: &Cram) -> bool {
    let (a, b) = (a.config(), b.config());
    a.layers == b.layers && a.offsets == b.offsets && a.cell_sizes == b.cell_sizes
}

/// Evaluate `net` at `site` with the index's positions computed by `owner` if `ok` (the
/// positions are valid and `net` has the geometry of the network that computed them),
/// otherwise from the index itself (which also reports any input error exactly as
/// [`Cram::evaluate`] does); bitwise the same either way.
#[inline]
fn evaluate_shared<const N: usize>(
    net: &mut Cram,
    site: &mut Site,
    positions: Option<&Positions>,
    index: &[f64],
    state: &[f64],
    which: usize,
) -> Result<SVector<f64, N>, ControllerError> {
    match positions {
        Some(p) => net
            .evaluate_at(site, p, state)
            .map_err(|source| ControllerError::Network { network: NETWORK_NAMES[which], source })?,
        None => net
            .evaluate(site, index, state)
            .map_err(|source| ControllerError::Network { network: NETWORK_NAMES[which], source })?,
    }
    let mut out = SVector::<f64, N>::zeros();
    net.output(site, out.as_mut_slice());
    Ok(out)
}

impl<const N: usize> FeedbackLaw<N> for Neuroadaptive<N> {
    type State = ElasticState<N>;

    fn begin_trial(&mut self) {
        for site in [
            &mut self.sites.gamma1,
            &mut self.sites.gamma1_actual,
            &mut self.sites.gamma2,
            &mut self.sites.gamma3,
            &mut self.sites.gamma3_actual,
        ] {
            site.reset();
        }
        self.previous = Previous::cleared();
        self.signals = Signals::default();
    }

    fn control<T: Trajectory<N>>(
        &mut self,
        _t: f64,
        x: &ElasticState<N>,
        desired: &Desired<N>,
        _trajectory: &T,
        h: f64,
    ) -> Result<SVector<f64, N>, ControllerError> {
        check_period(h)?;
        let c = &self.config;
        let m = c.modifications;
        let prev = self.previous;
        let [net1, net2, net3] = &mut self.networks;
        let sites = &mut self.sites;
        let shared = &mut self.positions;
        let share2 = same_geometry(net1, net2);
        let share3 = same_geometry(net1, net3);
        // Column-major, so the slices are (θ_d, θ̇_d, θ̈_d) and (x1, x2, x3, x4) back to back.
        let index = SMatrix::<f64, N, 3>::from_columns(&[desired.theta, desired.theta_dot, desired.theta_ddot]);
        let state = SMatrix::<f64, N, 4>::from_columns(&[x.theta, x.theta_dot, x.phi, x.phi_dot]);
        let (index, state) = (index.as_slice(), state.as_slice());
        let factor = |z: &SVector<f64, N>, y: &SVector<f64, N>, gamma: f64| {
            if !m.optimal_factor {
                1.0
            } else if m.smooth_factor {
                let scale = z.norm() * y.norm();
                if scale > 0.0 {
                    optimal_factor(z.dot(y) / scale, c.factor_width)
                } else {
                    1.0
                }
            } else {
                optimal_factor(z.dot(y), gamma)
            }
        };
        let robust = |r_norm: f64, z: &SVector<f64, N>, stage: usize| {
            if !m.robust_term {
                SVector::zeros()
            } else if m.gain_limited_robust {
                robust_term(r_norm, z, c.epsilon + r_norm / c.robust_gain_limit[stage])
            } else {
                robust_term(r_norm, z, c.epsilon)
            }
        };
        // The robust gain of stage i in this period: ‖r_i(k)‖, low-passed with scheme F.
        let gain = |stage: usize, r: &SVector<f64, N>| {
            let r_norm = r.norm();
            if m.filtered_robust_gain {
                let a = h / (c.robust_filter + h);
                prev.r_norm[stage] + (r_norm - prev.r_norm[stage]) * a
            } else {
                r_norm
            }
        };
        // The on-line learning errors of period k need the samples of k − 1: the paper's one
        // period of delay. Without them (the first period) there is no error to learn from.
        let needs_r = (m.online_learning || m.robust_term) && prev.valid;
        let mut r = [SVector::<f64, N>::zeros(); 3];
        let mut rho = [0.0; 3];

        // z1 = Λe1 + e2 and Γ1 at the desired index. The index positions are computed once for
        // Γ1, Γ2, Γ3 (an input error is then reported by Γ1's own evaluation, as without sharing).
        let z1 = c.lambda.component_mul(&(x.theta - desired.theta)) + (x.theta_dot - desired.theta_dot);
        let desired_ok = net1.positions(&mut shared.desired, index).is_ok();
        let pos = desired_ok.then_some(&shared.desired);
        let y1 = evaluate_shared::<N>(net1, &mut sites.gamma1, pos, index, &state[..2 * N], 0)?;

        // r1 (78): Γ'1 at the actual index (x1, x2, ẋ2), ẋ2 the backward difference over [k−1, k].
        let mut acceleration = SVector::<f64, N>::zeros();
        let mut actual_pos = None;
        let mut actual = SMatrix::<f64, N, 3>::zeros();
        if needs_r {
            acceleration = (x.theta_dot - prev.theta_dot) / h;
            if m.filtered_differences {
                acceleration = low_pass(&prev.acceleration, &acceleration, c.difference_filter, h);
            }
            actual = SMatrix::<f64, N, 3>::from_columns(&[x.theta, x.theta_dot, acceleration]);
            let actual_ok = net1.positions(&mut shared.actual, actual.as_slice()).is_ok();
            actual_pos = actual_ok.then_some(&shared.actual);
            let y1_actual = evaluate_shared::<N>(
                net1,
                &mut sites.gamma1_actual,
                actual_pos,
                actual.as_slice(),
                &state[..2 * N],
                0,
            )?;
            r[0] = (x.theta - x.phi) - y1_actual;
            rho[0] = gain(0, &r[0]);
        }
        // Virtual control x3* (85).
        let x3_star = -y1 * factor(&z1, &y1, c.gamma[0]) - robust(rho[0], &z1, 0) + x.theta - c.g1.component_mul(&z1);

        // z2 = x3 − x3*, Γ2 at the desired index, and r2 (83) from ẋ3* over [k−1, k].
        let z2 = x.phi - x3_star;
        let y2 = evaluate_shared::<N>(net2, &mut sites.gamma2, pos.filter(|_| share2), index, &state[..3 * N], 1)?;
        let mut x3_star_dot = SVector::<f64, N>::zeros();
        if needs_r {
            x3_star_dot = (x3_star - prev.x3_star) / h;
            if m.filtered_differences {
                x3_star_dot = low_pass(&prev.x3_star_dot, &x3_star_dot, c.difference_filter, h);
            }
            r[1] = (x.theta_dot - x3_star_dot) - y2;
            rho[1] = gain(1, &r[1]);
        }
        // Virtual control x4* (86).
        let x4_star =
            -y2 * factor(&z2, &y2, c.gamma[1]) - robust(rho[1], &z2, 1) + x.theta_dot - z1 - c.g2.component_mul(&z2);

        // z3 = x4 − x4*, Γ3 at the desired index, and r3 (81) from the torque of period k − 1.
        let z3 = x.phi_dot - x4_star;
        let y3 = evaluate_shared::<N>(net3, &mut sites.gamma3, pos.filter(|_| share3), index, state, 2)?;
        if needs_r {
            let y3_actual = evaluate_shared::<N>(
                net3,
                &mut sites.gamma3_actual,
                actual_pos.filter(|_| share3),
                actual.as_slice(),
                state,
                2,
            )?;
            let torque = if m.applied_torque_error { prev.applied } else { prev.torque };
            let applied = if m.robust_free_torque_error { torque - prev.torque_robust } else { torque };
            r[2] = -applied - y3_actual;
            rho[2] = gain(2, &r[2]);
        }
        // Torque u (87).
        let mut torque_robust = robust(rho[2], &z3, 2);
        if m.limited_robust_torque {
            let nominal = -y3 * factor(&z3, &y3, c.gamma[2]) - z2 - c.g3.component_mul(&z3);
            // u = nominal − robust within ±L where the nominal part leaves room, never pushing
            // further out where it does not (max/min rather than clamp: no panic on NaN).
            let limit = &prev.torque_limit;
            torque_robust = SVector::from_fn(|i, _| {
                torque_robust[i].max(-(limit[i] - nominal[i]).max(0.0)).min((limit[i] + nominal[i]).max(0.0))
            });
        }
        let u = -y3 * factor(&z3, &y3, c.gamma[2]) - torque_robust - z2 - c.g3.component_mul(&z3);

        // Weight update (88), forward Euler over the period, on the active cells only.
        let target = if m.alpha_leakage { LeakTarget::ActiveMean } else { LeakTarget::Zero };
        let learn_online = m.online_learning && prev.valid;
        let z = [z1, z2, z3];
        for i in 0..3 {
            let z_norm = z[i].norm();
            let leak = c.beta * c.nu * z_norm;
            let online = c.beta * c.eta * z_norm;
            let (net, site, site_actual) = match i {
                0 => (&mut *net1, &sites.gamma1, Some(&sites.gamma1_actual)),
                1 => (&mut *net2, &sites.gamma2, None),
                _ => (&mut *net3, &sites.gamma3, Some(&sites.gamma3_actual)),
            };
            let mut gradient = z[i] * c.beta;
            if learn_online && site_actual.is_none() {
                // Γ2 learns its error at the desired index: Γ'2 is Γ2 (82)–(83).
                gradient += r[i] * online;
            }
            net.update(site, gradient.as_slice(), leak, target, h);
            if let (true, Some(site_actual)) = (learn_online, site_actual) {
                net.update(site_actual, (r[i] * online).as_slice(), leak, target, h);
            }
        }

        self.previous = Previous {
            valid: true,
            theta_dot: x.theta_dot,
            x3_star,
            torque: u,
            torque_robust,
            acceleration,
            x3_star_dot,
            r_norm: rho,
            applied: u,
            torque_limit: prev.torque_limit,
        };
        self.signals =
            Signals { z_norm: [z1.norm(), z2.norm(), z3.norm()], r_norm: [r[0].norm(), r[1].norm(), r[2].norm()] };
        Ok(u)
    }

    fn actuated(&mut self, applied: &SVector<f64, N>, torque_limit: &SVector<f64, N>) {
        self.previous.applied = *applied;
        self.previous.torque_limit = torque_limit.map(|l| l.min(f64::MAX));
    }

    fn signals(&self) -> Signals {
        self.signals
    }

    fn stored_cells(&self) -> usize {
        self.networks.iter().map(Cram::stored_cells).sum()
    }

    fn weight_norm(&self) -> f64 {
        self.networks.iter().map(Cram::weight_norm).fold(0.0, f64::hypot)
    }

    fn networks(&self) -> &[Cram] {
        &self.networks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::budget::{BudgetError, MEMORY_BYTES};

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
