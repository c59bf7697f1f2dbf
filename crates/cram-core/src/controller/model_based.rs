//! Model-based backstepping: the laws (66)–(68) with each network term `Γ_i w_i` replaced by
//! the true function (63)–(65) computed from a model of the arm — the tracking a perfect
//! network would give.
//!
//! The virtual controls are differentiated along the model's own flow, by central differences
//! in `(t, x)` along `(1, f(x, u))` (`docs/controllers.md`), never by backward differences over the
//! control period, which would feed back at gain 1/h and 1/h². The joint damping couples the
//! link equation to the motor rate, so `f` depends on `u` through `ẋ4`; the flow is taken with
//! the torque of the previous period, an error of order `K⁻¹D` (≈ 6e-4 on the paper's arm).
//!
//! G1 is written for springs as soft against their links as the paper's: the link loop it
//! closes, `M ż1 = −K·G1·z1 + …`, runs at the rate `G1_i·K_i/M_ii`, about 8 /s on the paper's
//! arm but 10⁶ /s on a harmonic-drive wrist (K = 10⁴ N·m/rad, M ≈ 10⁻³ kg·m²), where a loop
//! sampled at 1 kHz is unstable whatever the model's accuracy. So on a joint whose spring rate
//! `√(K_i/M_ii(θ))` is above [`REFERENCE_SPRING_RATE`](super::REFERENCE_SPRING_RATE) G1_i is
//! scaled by `(M_ii(θ)/K_i)·(2 rad/s)²` at the current configuration, which keeps the rate
//! the paper's arm has; on softer joints (the paper's, in every configuration) G1 is used as
//! written, bit for bit.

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
    /// G1 (diagonal), feedback on z1 in x3*; on joints whose springs are stiffer against their
    /// links than the paper's (`√(K_i/M_ii)` above 2 rad/s) scaled by `(M_ii/K_i)·(2 rad/s)²`
    /// at each configuration, so the link loop keeps the paper's rate.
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
        -gamma1_w1 + x.theta - self.link_gain(&m).component_mul(&z1)
    }

    /// G1 on this configuration's mass matrix `m`: `G1_i·min(1, (M_ii/K_i)·(2 rad/s)²)`, so the
    /// link loop's rate `G1_i·K_i/M_ii` never exceeds the one the paper's arm has.
    fn link_gain(&self, m: &SMatrix<f64, N, N>) -> SVector<f64, N> {
        let k = &self.model.params().stiffness;
        let w2 = super::REFERENCE_SPRING_RATE * super::REFERENCE_SPRING_RATE;
        SVector::from_fn(|i, _| {
            let f = m[(i, i)] / k[i] * w2;
            let f = if f.is_finite() && f > 0.0 { f.min(1.0) } else { 1.0 };
            self.config.g1[i] * f
        })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::ElasticArmConfig;
    use crate::trajectory::{CatchingTask, PointToPoint, PointToPointConfig};
    use crate::trial::{Learner, TrialConfig, TrialStatus};
    use nalgebra::{SVector, Vector1};

    /// A 1 kg, 1 m rod under gravity on a harmonic-drive-like spring (K = 10⁴ N·m/rad against
    /// M = 1/3 kg·m²): with G1 as written its link loop would run at G1·K/M = 6·10⁴ /s, 60
    /// times the 1 kHz control rate, and the exact model diverges within milliseconds.
    #[test]
    fn the_exact_model_tracks_a_stiff_joint() {
        let arm = ElasticArm::new(ElasticArmConfig::<1> {
            links: crate::plant::LinkConfig {
                link_masses: Vector1::new(1.0),
                tip_masses: Vector1::new(0.0),
                lengths: Vector1::new(1.0),
                gravity: 9.81,
            },
            motor_inertias: Vector1::new(0.5),
            stiffness: Vector1::new(1e4),
            damping: Vector1::zeros(),
            spatial: None,
        })
        .unwrap();
        let move_ = PointToPoint::new(PointToPointConfig {
            start: Vector1::new(0.0),
            goal: Vector1::new(0.3),
            move_time: 2.0,
            hold_time: 1.0,
            blend: Default::default(),
        })
        .unwrap();
        let controller = ModelBased::new(ModelBasedConfig::default(), arm).unwrap();
        let mut learner = Learner::new(arm, controller, move_, TrialConfig::default());
        let m = learner.run_trial(None).clone();
        assert_eq!(m.status, TrialStatus::Completed, "{:?}", m.status);
        assert!(m.rms_tip_error < 1e-3, "{}", m.rms_tip_error);
        assert!(m.rms_torque_increment < 0.1, "{}", m.rms_torque_increment);
    }

    /// On the paper's arm every configuration of the catching task is softer than the
    /// reference, so G1 is used exactly as written (the paper's model-based baseline keeps its
    /// bits).
    #[test]
    fn the_paper_arm_keeps_the_written_link_gain() {
        let arm = ElasticArm::paper();
        let controller = ModelBased::new(ModelBasedConfig::default(), arm).unwrap();
        let task = CatchingTask::paper();
        let mut t = 0.0;
        while t <= task.duration() {
            let m = arm.chain().mass_matrix(&task.sample(t).theta);
            assert_eq!(controller.link_gain(&m), controller.config.g1, "t = {t}");
            t += 0.01;
        }
        let stiff = ElasticArm::new(ElasticArmConfig { stiffness: SVector::repeat(1e4), ..*arm.params() }).unwrap();
        let controller = ModelBased::new(ModelBasedConfig::default(), stiff).unwrap();
        let m = stiff.chain().mass_matrix(&task.sample(0.0).theta);
        let g1 = controller.link_gain(&m);
        for i in 0..2 {
            let rate = g1[i] * 1e4 / m[(i, i)];
            assert!((rate - 2.0 * 4.0).abs() < 1e-9, "{rate}");
        }
    }
}
