//! Neuroadaptive backstepping for the elastic-joint arm, (85)–(88) of the paper read with the
//! corrections written in `docs/controllers.md`: three CRAM networks Γ1, Γ2, Γ3 indexed by the desired
//! trajectory `v = (θ_d, θ̇_d, θ̈_d)`, with Γ'1, Γ'3 the same memories indexed by the actual
//! `(x1, x2, ẋ2)` for on-line learning. The gains and network layouts are in [`config`], the
//! terms the modifications switch in [`modifications`]; this module is the law itself.

mod config;
mod modifications;

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use config::NETWORK_NAMES;
pub use config::{link_gain_factors, spring_factors, NetworkConfig, NeuroadaptiveConfig};
use modifications::Terms;

use super::{check_period, ControllerError, FeedbackLaw, Signals};
use crate::network::{Cram, LeakTarget, Positions, Site};
use crate::plant::ElasticState;
use crate::trajectory::{Desired, Trajectory};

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
pub(crate) struct Previous<const N: usize> {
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
        let terms = Terms::new(c, h);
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
            acceleration = terms.difference(&prev.acceleration, (x.theta_dot - prev.theta_dot) / h);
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
            rho[0] = terms.gain(prev.r_norm[0], &r[0]);
        }
        // Virtual control x3* (85).
        let x3_star =
            -y1 * terms.factor(&z1, &y1, c.gamma[0]) - terms.robust(rho[0], &z1, 0) + x.theta - c.g1.component_mul(&z1);

        // z2 = x3 − x3*, Γ2 at the desired index, and r2 (83) from ẋ3* over [k−1, k].
        let z2 = x.phi - x3_star;
        let y2 = evaluate_shared::<N>(net2, &mut sites.gamma2, pos.filter(|_| share2), index, &state[..3 * N], 1)?;
        let mut x3_star_dot = SVector::<f64, N>::zeros();
        if needs_r {
            x3_star_dot = terms.difference(&prev.x3_star_dot, (x3_star - prev.x3_star) / h);
            r[1] = (x.theta_dot - x3_star_dot) - y2;
            rho[1] = terms.gain(prev.r_norm[1], &r[1]);
        }
        // Virtual control x4* (86).
        let x4_star = -y2 * terms.factor(&z2, &y2, c.gamma[1]) - terms.robust(rho[1], &z2, 1) + x.theta_dot
            - z1
            - c.g2.component_mul(&z2);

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
            r[2] = -terms.previous_torque(&prev) - y3_actual;
            rho[2] = terms.gain(prev.r_norm[2], &r[2]);
        }
        // Torque u (87).
        let torque_robust = terms.torque_robust(
            terms.robust(rho[2], &z3, 2),
            || -y3 * terms.factor(&z3, &y3, c.gamma[2]) - z2 - c.g3.component_mul(&z3),
            &prev.torque_limit,
        );
        let u = -y3 * terms.factor(&z3, &y3, c.gamma[2]) - torque_robust - z2 - c.g3.component_mul(&z3);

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
