//! Model-based backstepping: the laws (66)–(68) with each network term `Γ_i w_i` replaced by
//! the true function (63)–(65) computed from a model of the arm — the tracking a perfect
//! network would give.
//!
//! The virtual controls are differentiated along the model's own flow, by central differences
//! in `(t, x)` along `(1, f(x, u))` (`docs/controllers.md`), never by backward differences over the
//! control period, which would feed back at gain 1/h and 1/h². The joint damping couples the
//! link equation to the motor rate, so `f` depends on `u` through `ẋ4`; the flow is taken with
//! the torque of the previous period, an error of order `K⁻¹D` (≈ 6e-4 on the paper's arm).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::{check_period, ControllerError, FeedbackLaw, Signals};
use crate::integrator::{Dynamics, StateSpace};
use crate::plant::{ElasticArm, ElasticArmConfig, ElasticState};
use crate::trajectory::{Desired, Trajectory};
use crate::validate;

/// Gains of model-based backstepping. `Default`: the paper's Λ = G1 = G2 = G3 = 2I.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelBasedConfig<const N: usize> {
    /// Λ (diagonal) of `z1 = Λe1 + e2`.
    #[serde(default = "model_based_elastic_config_defaults::lambda::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "1/s"))]
    pub lambda: SVector<f64, N>,
    /// G1 (diagonal), feedback on z1 in x3*.
    #[serde(default = "model_based_elastic_config_defaults::g1::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "s"))]
    pub g1: SVector<f64, N>,
    /// G2 (diagonal), feedback on z2 in x4*.
    #[serde(default = "model_based_elastic_config_defaults::g2::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "1/s"))]
    pub g2: SVector<f64, N>,
    /// G3 (diagonal), feedback on z3 in u.
    #[serde(default = "model_based_elastic_config_defaults::g3::<N>")]
    #[schemars(with = "Vec<f64>")]
    #[schemars(extend("unit" = "N·m·s/rad"))]
    pub g3: SVector<f64, N>,
    /// Time step δ of the central differences along the flow, s.
    #[serde(default = "model_based_elastic_config_defaults::derivative_step")]
    pub derivative_step: f64,
    /// The arm the controller believes it drives; absent: exactly the plant. A model that
    /// differs from the plant (or a payload the model does not know) shows what model error
    /// costs the baseline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ElasticArmConfig<N>>,
}

crate::field_defaults!(model_based_elastic_config_defaults, ModelBasedConfig { lambda: SVector<f64, N>, g1: SVector<f64, N>, g2: SVector<f64, N>, g3: SVector<f64, N> } { derivative_step: f64 });

impl<const N: usize> Default for ModelBasedConfig<N> {
    fn default() -> Self {
        let two = SVector::repeat(2.0);
        Self { lambda: two, g1: two, g2: two, g3: two, derivative_step: 1e-4, model: None }
    }
}

impl<const N: usize> ModelBasedConfig<N> {
    /// Reject out-of-range gains, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        validate::all_positive("lambda", &self.lambda)?;
        validate::all_positive("g1", &self.g1)?;
        validate::all_positive("g2", &self.g2)?;
        validate::all_positive("g3", &self.g3)?;
        validate::positive("derivative_step", self.derivative_step)?;
        Ok(())
    }
}

/// Model-based backstepping on a model of the arm (which may differ from the plant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelBased<const N: usize> {
    config: ModelBasedConfig<N>,
    model: ElasticArm<N>,
    previous_torque: SVector<f64, N>,
    #[serde(skip)]
    signals: Signals,
}

impl<const N: usize> ModelBased<N> {
    /// Build the controller on `model`.
    pub fn new(config: ModelBasedConfig<N>, model: ElasticArm<N>) -> Result<Self, ControllerError> {
        config.validate()?;
        Ok(Self { config, model, previous_torque: SVector::zeros(), signals: Signals::default() })
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &ModelBasedConfig<N> {
        &self.config
    }

    fn z1(&self, x: &ElasticState<N>, d: &Desired<N>) -> SVector<f64, N> {
        self.config.lambda.component_mul(&(x.theta - d.theta)) + (x.theta_dot - d.theta_dot)
    }

    /// x3* of (66) with the true Γ1w1 of (63):
    /// `K⁻¹[M(Λe2 − θ̈_d) − f1] + ½K⁻¹Ṁz1`, `f1` the bias forces plus joint damping.
    fn x3_star<T: Trajectory<N>>(&self, t: f64, x: &ElasticState<N>, trajectory: &T) -> SVector<f64, N> {
        let p = self.model.params();
        let d = trajectory.sample(t);
        let e2 = x.theta_dot - d.theta_dot;
        let z1 = self.z1(x, &d);
        let (m, bias) = self.model.chain().mass_and_bias(&x.theta, &x.theta_dot);
        let m_dot = self.model.chain().mass_matrix_dot(&x.theta, &x.theta_dot);
        let f1 = bias + (x.theta_dot - x.phi_dot).component_mul(&p.damping);
        let gamma1_w1 = (m * (self.config.lambda.component_mul(&e2) - d.theta_ddot) - f1 + m_dot * z1 * 0.5)
            .component_div(&p.stiffness);
        -gamma1_w1 + x.theta - self.config.g1.component_mul(&z1)
    }

    /// Central difference of `g` along `(1, f(x, u_prev))`.
    fn along_flow<F>(&self, t: f64, x: &ElasticState<N>, g: F) -> SVector<f64, N>
    where
        F: Fn(f64, &ElasticState<N>) -> SVector<f64, N>,
    {
        let dt = self.config.derivative_step;
        let flow = self.model.derivative(x, &self.previous_torque);
        (g(t + dt, &x.add_scaled(dt, &flow)) - g(t - dt, &x.add_scaled(-dt, &flow))) / (2.0 * dt)
    }

    /// x4* of (67) with the true Γ2w2 = −ẋ3* + x2 of (64): `ẋ3* − z1 − G2z2`.
    fn x4_star<T: Trajectory<N>>(&self, t: f64, x: &ElasticState<N>, trajectory: &T) -> SVector<f64, N> {
        let d = trajectory.sample(t);
        let z1 = self.z1(x, &d);
        let z2 = x.phi - self.x3_star(t, x, trajectory);
        let x3_star_dot = self.along_flow(t, x, |t, x| self.x3_star(t, x, trajectory));
        x3_star_dot - z1 - self.config.g2.component_mul(&z2)
    }
}

impl<const N: usize> FeedbackLaw<N> for ModelBased<N> {
    type State = ElasticState<N>;

    fn begin_trial(&mut self) {
        self.previous_torque = SVector::zeros();
        self.signals = Signals::default();
    }

    fn control<T: Trajectory<N>>(
        &mut self,
        t: f64,
        x: &ElasticState<N>,
        desired: &Desired<N>,
        trajectory: &T,
        h: f64,
    ) -> Result<SVector<f64, N>, ControllerError> {
        check_period(h)?;
        let p = self.model.params();
        let z1 = self.z1(x, desired);
        let z2 = x.phi - self.x3_star(t, x, trajectory);
        let x4_star = self.x4_star(t, x, trajectory);
        let z3 = x.phi_dot - x4_star;
        let x4_star_dot = self.along_flow(t, x, |t, x| self.x4_star(t, x, trajectory));
        // True Γ3w3 of (65): −Jẋ4* − f2 + K(x1 − x3), with f2 = −D(x2 − x4).
        let j = SMatrix::<f64, N, N>::from_diagonal(&p.motor_inertias);
        let gamma3_w3 = -(j * x4_star_dot)
            + (x.theta_dot - x.phi_dot).component_mul(&p.damping)
            + (x.theta - x.phi).component_mul(&p.stiffness);
        let u = -gamma3_w3 - z2 - self.config.g3.component_mul(&z3);
        self.previous_torque = u;
        self.signals = Signals { z_norm: [z1.norm(), z2.norm(), z3.norm()], r_norm: [0.0; 3] };
        Ok(u)
    }

    fn signals(&self) -> Signals {
        self.signals
    }
}
