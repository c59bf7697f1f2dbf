//! PD baselines: the industrial default the learning controllers are measured against.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::{ControllerError, FeedbackLaw};
use crate::plant::{per_joint, ElasticState, RigidState};
use crate::trajectory::{Desired, Trajectory};
use crate::validate;

/// Gains of PD on the motor angles, `u = Kp(θ_d − φ) + Kd(θ̇_d − φ̇)`. `Default` for the
/// paper's arm: a motor-side bandwidth of about 1.7 Hz on joint 1 and 1.6 Hz on joint 2 with
/// damping ratio 0.7 on the motor inertia alone — stiff enough to track, soft enough not to
/// fight the 0.8–1 Hz joint modes hard (see `docs/controllers.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MotorPdConfig<const N: usize> {
    /// Proportional gain per joint, N·m/rad.
    #[serde(default = "motor_pd_config_defaults::kp::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub kp: SVector<f64, N>,
    /// Derivative gain per joint, N·m·s/rad.
    #[serde(default = "motor_pd_config_defaults::kd::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub kd: SVector<f64, N>,
}

crate::field_defaults!(motor_pd_config_defaults, MotorPdConfig { kp: SVector<f64, N>, kd: SVector<f64, N> } {  });

impl<const N: usize> Default for MotorPdConfig<N> {
    fn default() -> Self {
        Self { kp: per_joint([45.0, 20.0]), kd: per_joint([6.0, 2.8]) }
    }
}

impl<const N: usize> MotorPdConfig<N> {
    /// Reject negative or non-finite gains, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        validate::all_non_negative("kp", &self.kp)?;
        validate::all_non_negative("kd", &self.kd)?;
        Ok(())
    }
}

/// PD on the motor angles of the elastic arm (collocated, so stable for any positive gains).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotorPd<const N: usize> {
    config: MotorPdConfig<N>,
}

impl<const N: usize> MotorPd<N> {
    /// Build the controller.
    pub fn new(config: MotorPdConfig<N>) -> Result<Self, ControllerError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The gains.
    pub fn config(&self) -> &MotorPdConfig<N> {
        &self.config
    }
}

impl<const N: usize> FeedbackLaw<N> for MotorPd<N> {
    type State = ElasticState<N>;

    fn begin_trial(&mut self) {}

    fn control<T: Trajectory<N>>(
        &mut self,
        _t: f64,
        x: &ElasticState<N>,
        d: &Desired<N>,
        _trajectory: &T,
        _h: f64,
    ) -> Result<SVector<f64, N>, ControllerError> {
        Ok(self.config.kp.component_mul(&(d.theta - x.phi)) + self.config.kd.component_mul(&(d.theta_dot - x.phi_dot)))
    }
}

/// Gains of PD on the joint angles of the rigid arm, `u = Kp(θ_d − θ) + Kd(θ̇_d − θ̇)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointPdConfig<const N: usize> {
    /// Proportional gain per joint, N·m/rad.
    #[serde(default = "joint_pd_config_defaults::kp::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub kp: SVector<f64, N>,
    /// Derivative gain per joint, N·m·s/rad.
    #[serde(default = "joint_pd_config_defaults::kd::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub kd: SVector<f64, N>,
}

crate::field_defaults!(joint_pd_config_defaults, JointPdConfig { kp: SVector<f64, N>, kd: SVector<f64, N> } {  });

impl<const N: usize> Default for JointPdConfig<N> {
    fn default() -> Self {
        Self { kp: per_joint([100.0, 40.0]), kd: per_joint([20.0, 8.0]) }
    }
}

/// PD on the joint angles of the rigid arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointPd<const N: usize> {
    config: JointPdConfig<N>,
}

impl<const N: usize> JointPd<N> {
    /// Build the controller.
    pub fn new(config: JointPdConfig<N>) -> Result<Self, ControllerError> {
        validate::all_non_negative("kp", &config.kp)?;
        validate::all_non_negative("kd", &config.kd)?;
        Ok(Self { config })
    }
}

impl<const N: usize> FeedbackLaw<N> for JointPd<N> {
    type State = RigidState<N>;

    fn begin_trial(&mut self) {}

    fn control<T: Trajectory<N>>(
        &mut self,
        _t: f64,
        x: &RigidState<N>,
        d: &Desired<N>,
        _trajectory: &T,
        _h: f64,
    ) -> Result<SVector<f64, N>, ControllerError> {
        Ok(self.config.kp.component_mul(&(d.theta - x.theta))
            + self.config.kd.component_mul(&(d.theta_dot - x.theta_dot)))
    }
}
