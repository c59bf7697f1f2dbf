//! Neuroadaptive control of the rigid arm (Section 2): one CRAM network Γ indexed by the
//! desired trajectory `(θ_d, θ̇_d, θ̈_d)` with RBFs over `(x1, x2)`, and every control and
//! weight-update variant of Sections 2.2–2.3 as an independent option.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::{check_period, optimal_factor, robust_term, ControllerError, FeedbackLaw, NetworkConfig, Signals};
use crate::network::{Cram, LeakTarget, Site};
use crate::plant::RigidState;
use crate::trajectory::{Desired, Trajectory};
use crate::validate;

/// The robust term added to the control `u = −sΓŵ − (robust) − Gz`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RobustTerm {
    /// None: (8), (24), (39).
    #[default]
    None,
    /// Min-max control `d_max z/‖z‖` (14).
    MinMax {
        /// Bound on the modelling error, N·m.
        d_max: f64,
    },
    /// Saturation-type control `d_max z/(‖z‖ + ε)` (18).
    Saturation {
        /// Bound on the modelling error, N·m.
        d_max: f64,
    },
    /// Smooth robust control `d_max² z/(d_max‖z‖ + ε)` (23).
    Smooth {
        /// Bound on the modelling error, N·m.
        d_max: f64,
    },
    /// Modelling-error robust term `‖r‖z/(‖z‖ + ε)` (46), `r` from on-line learning (44).
    ModellingError,
}

/// Gains and options of the rigid-arm neuroadaptive controller. `Default`: the paper's gains
/// with every performance modification on (optimal factor, on-line learning, modelling-error
/// robust term, leakage toward α) — the rigid counterpart of scheme E.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RigidNeuroadaptiveConfig<const N: usize> {
    /// Λ (diagonal) of `z = Λe1 + e2`.
    #[serde(default = "neuroadaptive_rigid_config_defaults::lambda::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "1/s"))]
    pub lambda: SVector<f64, N>,
    /// G (diagonal), the feedback on z.
    #[serde(default = "neuroadaptive_rigid_config_defaults::g::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "N·m·s/rad"))]
    pub g: SVector<f64, N>,
    /// β, the adaptation gain.
    #[serde(default = "neuroadaptive_rigid_config_defaults::beta")]
    pub beta: f64,
    /// ν, the e-modification leakage gain of (25); 0 turns leakage off.
    #[serde(default = "neuroadaptive_rigid_config_defaults::nu")]
    pub nu: f64,
    /// η, the on-line learning gain of (40).
    #[serde(default = "neuroadaptive_rigid_config_defaults::eta")]
    pub eta: f64,
    /// γ of the optimal factor (33).
    #[serde(default = "neuroadaptive_rigid_config_defaults::gamma")]
    pub gamma: f64,
    /// ε of the saturation-type and modelling-error robust terms.
    #[serde(default = "neuroadaptive_rigid_config_defaults::epsilon")]
    pub epsilon: f64,
    /// Smooth optimal factor `s` of (33)–(34) on the network term.
    #[serde(default = "neuroadaptive_rigid_config_defaults::optimal_factor")]
    pub optimal_factor: bool,
    /// On-line, direct learning (40).
    #[serde(default = "neuroadaptive_rigid_config_defaults::online_learning")]
    pub online_learning: bool,
    /// Leak toward the mean of the active weights instead of toward zero.
    #[serde(default = "neuroadaptive_rigid_config_defaults::alpha_leakage")]
    pub alpha_leakage: bool,
    /// The robust term in the control.
    #[serde(default = "neuroadaptive_rigid_config_defaults::robust")]
    pub robust: RobustTerm,
    /// Dead band (13): with `Some(d_max)`, no weight update while `‖z‖ ≤ d_max/λ_min(G)`.
    #[serde(default = "neuroadaptive_rigid_config_defaults::dead_band")]
    pub dead_band: Option<f64>,
    /// Layout of the network Γ.
    #[serde(default = "neuroadaptive_rigid_config_defaults::network")]
    pub network: NetworkConfig,
}

crate::field_defaults!(neuroadaptive_rigid_config_defaults, RigidNeuroadaptiveConfig { lambda: SVector<f64, N>, g: SVector<f64, N> } { beta: f64, nu: f64, eta: f64, gamma: f64, epsilon: f64, optimal_factor: bool, online_learning: bool, alpha_leakage: bool, robust: RobustTerm, dead_band: Option<f64>, network: NetworkConfig });

impl<const N: usize> Default for RigidNeuroadaptiveConfig<N> {
    fn default() -> Self {
        Self {
            lambda: SVector::repeat(2.0),
            g: SVector::repeat(2.0),
            beta: 1.0,
            nu: 1.0,
            eta: 1.0,
            gamma: 1e-6,
            epsilon: 0.01,
            optimal_factor: true,
            online_learning: true,
            alpha_leakage: true,
            robust: RobustTerm::ModellingError,
            dead_band: None,
            network: NetworkConfig::default(),
        }
    }
}

impl<const N: usize> RigidNeuroadaptiveConfig<N> {
    /// Reject out-of-range gains, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        validate::all_positive("lambda", &self.lambda)?;
        validate::all_positive("g", &self.g)?;
        validate::positive("beta", self.beta)?;
        validate::non_negative("nu", self.nu)?;
        validate::non_negative("eta", self.eta)?;
        validate::positive("gamma", self.gamma)?;
        validate::positive("epsilon", self.epsilon)?;
        match self.robust {
            RobustTerm::MinMax { d_max } | RobustTerm::Saturation { d_max } | RobustTerm::Smooth { d_max } => {
                validate::non_negative("robust.d_max", d_max)?;
            }
            RobustTerm::None | RobustTerm::ModellingError => {}
        }
        if let Some(d) = self.dead_band {
            validate::non_negative("dead_band", d)?;
        }
        Ok(())
    }

    /// [`validate`](Self::validate) and the network's config: everything
    /// [`RigidNeuroadaptive::new`] checks, allocating no network.
    pub fn check(&self) -> Result<(), ControllerError> {
        self.validate()?;
        self.network
            .cram_config(N, 2 * N)
            .validate()
            .map_err(|source| ControllerError::Network { network: "gamma", source })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Previous<const N: usize> {
    valid: bool,
    theta_dot: SVector<f64, N>,
    torque: SVector<f64, N>,
    r_norm: f64,
}

/// The rigid-arm neuroadaptive controller of Section 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidNeuroadaptive<const N: usize> {
    config: RigidNeuroadaptiveConfig<N>,
    network: Cram,
    site: Site,
    site_actual: Site,
    previous: Previous<N>,
    #[serde(skip)]
    signals: Signals,
}

impl<const N: usize> RigidNeuroadaptive<N> {
    /// Build the controller and its (empty) network.
    pub fn new(config: RigidNeuroadaptiveConfig<N>) -> Result<Self, ControllerError> {
        config.validate()?;
        let network = Cram::new(config.network.cram_config(N, 2 * N))
            .map_err(|source| ControllerError::Network { network: "gamma", source })?;
        let (site, site_actual) = (network.new_site(), network.new_site());
        Ok(Self { config, network, site, site_actual, previous: Self::cleared(), signals: Signals::default() })
    }

    fn cleared() -> Previous<N> {
        Previous { valid: false, theta_dot: SVector::zeros(), torque: SVector::zeros(), r_norm: 0.0 }
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &RigidNeuroadaptiveConfig<N> {
        &self.config
    }

    /// The network Γ.
    pub fn network(&self) -> &Cram {
        &self.network
    }
}

impl<const N: usize> FeedbackLaw<N> for RigidNeuroadaptive<N> {
    type State = RigidState<N>;

    fn begin_trial(&mut self) {
        self.site.reset();
        self.site_actual.reset();
        self.previous = Self::cleared();
        self.signals = Signals::default();
    }

    fn control<T: Trajectory<N>>(
        &mut self,
        _t: f64,
        x: &RigidState<N>,
        d: &Desired<N>,
        _trajectory: &T,
        h: f64,
    ) -> Result<SVector<f64, N>, ControllerError> {
        check_period(h)?;
        let c = &self.config;
        let prev = self.previous;
        let net_err = |source| ControllerError::Network { network: "gamma", source };
        let index = SMatrix::<f64, N, 3>::from_columns(&[d.theta, d.theta_dot, d.theta_ddot]);
        let state = SMatrix::<f64, N, 2>::from_columns(&[x.theta, x.theta_dot]);
        let z = c.lambda.component_mul(&(x.theta - d.theta)) + (x.theta_dot - d.theta_dot);
        let z_norm = z.norm();

        self.network.evaluate(&mut self.site, index.as_slice(), state.as_slice()).map_err(net_err)?;
        let mut y = SVector::<f64, N>::zeros();
        self.network.output(&self.site, y.as_mut_slice());
        let s = if c.optimal_factor { optimal_factor(z.dot(&y), c.gamma) } else { 1.0 };
        let robust = match c.robust {
            RobustTerm::None => SVector::zeros(),
            RobustTerm::MinMax { d_max } if z_norm > 0.0 => z * (d_max / z_norm),
            RobustTerm::MinMax { .. } => SVector::zeros(),
            RobustTerm::Saturation { d_max } => robust_term(d_max, &z, c.epsilon),
            RobustTerm::Smooth { d_max } => z * (d_max * d_max / (d_max * z_norm + c.epsilon)),
            RobustTerm::ModellingError => robust_term(prev.r_norm, &z, c.epsilon),
        };
        let u = -y * s - robust - c.g.component_mul(&z);

        // r = −u − Γ'ŵ (44) at the actual (x1, x2, ẋ2), with the previous period's torque.
        let needs_r = (c.online_learning || c.robust == RobustTerm::ModellingError) && prev.valid;
        let mut r = SVector::<f64, N>::zeros();
        if needs_r {
            let acceleration = (x.theta_dot - prev.theta_dot) / h;
            let actual = SMatrix::<f64, N, 3>::from_columns(&[x.theta, x.theta_dot, acceleration]);
            self.network.evaluate(&mut self.site_actual, actual.as_slice(), state.as_slice()).map_err(net_err)?;
            let mut y_actual = SVector::<f64, N>::zeros();
            self.network.output(&self.site_actual, y_actual.as_mut_slice());
            r = -prev.torque - y_actual;
        }

        // Weight update (13)/(25)/(40), forward Euler over the period.
        let frozen = c.dead_band.is_some_and(|d_max| z_norm <= d_max / c.g.min());
        if !frozen {
            let target = if c.alpha_leakage { LeakTarget::ActiveMean } else { LeakTarget::Zero };
            let leak = c.beta * c.nu * z_norm;
            self.network.update(&self.site, (z * c.beta).as_slice(), leak, target, h);
            if c.online_learning && prev.valid {
                let online = r * (c.beta * c.eta * z_norm);
                self.network.update(&self.site_actual, online.as_slice(), leak, target, h);
            }
        }

        self.previous =
            Previous { valid: true, theta_dot: x.theta_dot, torque: u, r_norm: if needs_r { r.norm() } else { 0.0 } };
        self.signals = Signals { z_norm: [z_norm, 0.0, 0.0], r_norm: [self.previous.r_norm, 0.0, 0.0] };
        Ok(u)
    }

    fn signals(&self) -> Signals {
        self.signals
    }

    fn stored_cells(&self) -> usize {
        self.network.stored_cells()
    }

    fn weight_norm(&self) -> f64 {
        self.network.weight_norm()
    }

    fn networks(&self) -> &[Cram] {
        std::slice::from_ref(&self.network)
    }
}
