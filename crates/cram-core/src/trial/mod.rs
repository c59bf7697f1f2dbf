//! The closed loop: a controller at period h with zero-order hold, the plant by RK4, metrics
//! accumulated as the trial runs, an optional preallocated log, and the learner that runs
//! trials one after another with what the controller learned carried over. The control
//! period itself ([`TrialMonitor::step`]) is shared with loops that drive their own plant
//! ([`Controller`]).

mod arm;
mod controller;
mod estimator;
mod hardware;
mod learner;
mod log;
mod metrics;
mod period;

pub use arm::Arm;
pub use controller::Controller;
pub use estimator::{EstimatorConfig, HighGainConfig, KalmanConfig, LevantConfig, ModelObserverConfig};
pub(crate) use hardware::limits as per_joint_limits;
pub use hardware::{
    ActuatorConfig, PayloadConfig, PayloadTime, Quantization, RealizationConfig, SensorConfig, Signal, SignalNoise,
    MAX_DELAY,
};
pub(crate) use learner::{run_learning_trial, DesiredTable, MAX_TABLE_STEPS};
pub use learner::{run_trial, run_trial_interruptible, steps_in, trial_steps, Learner, POLL_STEPS};
pub use log::TrialLog;
pub use metrics::{MetricField, MetricValue, TrialMetrics, TrialStatus};
pub use period::{DesiredSample, StepRecord, TrialMonitor};

use serde::{Deserialize, Serialize};

use crate::validate::{self, ValueError};

/// Most RK4 steps per control period: one period stays a few milliseconds of work, so a
/// trial notices an interrupt between periods.
pub const MAX_SUBSTEPS: usize = 1 << 16;

/// When a trial counts as diverged. Any non-finite state or torque always does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Bounds {
    /// Largest |θ − θ_d| of any joint, rad.
    pub max_joint_error: f64,
    /// Largest |θ̇| or |φ̇| of any joint, rad/s.
    pub max_rate: f64,
    /// Largest |u| of any joint, N·m.
    pub max_torque: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Self { max_joint_error: 1.0, max_rate: 50.0, max_torque: 1.0e4 }
    }
}

/// How a trial is run: the control period, the integrator, the divergence bounds, and the
/// simulated hardware between controller and plant (ideal unless configured).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TrialConfig {
    /// Control period h, s: the controller runs once per period and its torque is held.
    pub period: f64,
    /// RK4 steps of the plant per control period, 1 to 65536 (so a period stays short).
    pub substeps: usize,
    /// Divergence bounds.
    pub bounds: Bounds,
    /// Torque and torque-rate limits of the motors.
    pub actuator: ActuatorConfig,
    /// Noise, quantisation and delay of the measurements.
    pub sensors: SensorConfig,
    /// The estimator between sensors and controller (none: the controller sees the
    /// measurements; otherwise position-only sensing, rates estimated from the angles).
    pub estimator: EstimatorConfig,
    /// A tip mass added during the trial.
    pub payload: PayloadConfig,
    /// Which realization this run is (a seeded perturbation of the initial states far below
    /// any sensor; realization 0 is exact).
    pub realization: RealizationConfig,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            period: 1e-3,
            substeps: 1,
            bounds: Bounds::default(),
            actuator: ActuatorConfig::default(),
            sensors: SensorConfig::default(),
            estimator: EstimatorConfig::default(),
            payload: PayloadConfig::default(),
            realization: RealizationConfig::default(),
        }
    }
}

impl TrialConfig {
    /// Reject out-of-range values for an arm of `joints` joints, naming the field.
    pub fn validate(&self, joints: usize) -> Result<(), ValueError> {
        validate::positive("period", self.period)?;
        validate::within("substeps", self.substeps as f64, 1.0, MAX_SUBSTEPS as f64)?;
        validate::positive("bounds.max_joint_error", self.bounds.max_joint_error)?;
        validate::positive("bounds.max_rate", self.bounds.max_rate)?;
        validate::positive("bounds.max_torque", self.bounds.max_torque)?;
        self.actuator.validate(joints)?;
        self.sensors.validate()?;
        self.estimator.validate(self.period)?;
        self.payload.validate()?;
        self.realization.validate()?;
        Ok(())
    }
}
