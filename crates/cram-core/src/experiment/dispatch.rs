//! The built experiment of either arm: the controllers of each arm as one type (matched every
//! step, no dynamic dispatch), and the learner and the stand-alone controller they make.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::build::mismatch_kind;
use super::config::ControllerConfig;
use super::ExperimentError;
use crate::controller::{
    Controller, ControllerError, JointPd, ModelBasedElastic, MotorPd, NeuroadaptiveElastic, NeuroadaptiveRigid, Signals,
};
use crate::network::Cram;
use crate::plant::{ElasticArm, ElasticState, RigidArm, RigidState};
use crate::trajectory::{AnyTrajectory, Desired, Trajectory};
use crate::trial::{Learner, TaskController, TrialLog, TrialMetrics};

macro_rules! dispatch_controller {
    ($(#[$doc:meta])* $name:ident, $state:ident, { $($(#[$vdoc:meta])* $variant:ident($inner:ty) = $kind:ident),+ }) => {
        $(#[$doc])*
        // Built once per experiment and matched every step: the variants stay inline (boxing the
        // large ones would add an indirection to the hot loop).
        #[allow(clippy::large_enum_variant)]
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub enum $name {
            $($(#[$vdoc])* $variant($inner),)+
        }

        impl $name {
            /// The kind, as in the config's `kind` key.
            pub fn kind(&self) -> &'static str {
                match self { $(Self::$variant(_) => ControllerConfig::$kind,)+ }
            }
        }

        impl Controller<2> for $name {
            type State = $state<2>;
            fn begin_trial(&mut self) {
                match self { $(Self::$variant(c) => c.begin_trial(),)+ }
            }
            #[inline]
            fn control<T: Trajectory<2>>(
                &mut self,
                t: f64,
                x: &$state<2>,
                desired: &Desired<2>,
                trajectory: &T,
                h: f64,
            ) -> Result<SVector<f64, 2>, ControllerError> {
                match self { $(Self::$variant(c) => c.control(t, x, desired, trajectory, h),)+ }
            }
            #[inline]
            fn actuated(&mut self, applied: &SVector<f64, 2>, torque_limit: &SVector<f64, 2>) {
                match self { $(Self::$variant(c) => c.actuated(applied, torque_limit),)+ }
            }
            fn signals(&self) -> Signals {
                match self { $(Self::$variant(c) => c.signals(),)+ }
            }
            fn stored_cells(&self) -> usize {
                match self { $(Self::$variant(c) => c.stored_cells(),)+ }
            }
            fn weight_norm(&self) -> f64 {
                match self { $(Self::$variant(c) => c.weight_norm(),)+ }
            }
            fn networks(&self) -> &[Cram] {
                match self { $(Self::$variant(c) => c.networks(),)+ }
            }
        }
    };
}

dispatch_controller!(
    /// Any controller of the elastic arm.
    ElasticController, ElasticState, {
        /// Neuroadaptive backstepping.
        Neuroadaptive(NeuroadaptiveElastic<2>) = NEUROADAPTIVE,
        /// Model-based backstepping.
        ModelBased(ModelBasedElastic<2>) = MODEL_BASED,
        /// PD on the motor angles.
        MotorPd(MotorPd<2>) = MOTOR_PD
    }
);

dispatch_controller!(
    /// Any controller of the rigid arm.
    RigidController, RigidState, {
        /// Neuroadaptive control of Section 2.
        Neuroadaptive(NeuroadaptiveRigid<2>) = RIGID_NEUROADAPTIVE,
        /// PD on the joint angles.
        JointPd(JointPd<2>) = JOINT_PD
    }
);

/// A learner of either arm, as built from an [`ExperimentConfig`](super::ExperimentConfig).
#[allow(clippy::large_enum_variant)] // one per experiment; inline keeps the trial loop direct
#[derive(Debug, Clone, PartialEq)]
pub enum AnyLearner {
    /// On the elastic arm.
    Elastic(Learner<ElasticArm<2>, ElasticController, AnyTrajectory>),
    /// On the rigid arm.
    Rigid(Learner<RigidArm<2>, RigidController, AnyTrajectory>),
}

impl AnyLearner {
    /// Run one more trial, optionally logging it, and return its metrics.
    pub fn run_trial(&mut self, log: Option<&mut TrialLog>) -> TrialMetrics {
        match self {
            Self::Elastic(l) => l.run_trial(log).clone(),
            Self::Rigid(l) => l.run_trial(log).clone(),
        }
    }

    /// [`run_trial`](Self::run_trial) with an interrupt hook, called every few milliseconds
    /// of work; a trial it stops is not kept (see [`Learner::run_trial_interruptible`]).
    pub fn run_trial_interruptible(
        &mut self,
        log: Option<&mut TrialLog>,
        interrupt: &mut dyn FnMut() -> bool,
    ) -> TrialMetrics {
        match self {
            Self::Elastic(l) => l.run_trial_interruptible(log, interrupt),
            Self::Rigid(l) => l.run_trial_interruptible(log, interrupt),
        }
    }

    /// A log with room for one whole trial.
    pub fn new_log(&self) -> TrialLog {
        match self {
            Self::Elastic(l) => l.new_log(),
            Self::Rigid(l) => l.new_log(),
        }
    }

    /// Metrics of every trial so far.
    pub fn history(&self) -> &[TrialMetrics] {
        match self {
            Self::Elastic(l) => &l.history,
            Self::Rigid(l) => &l.history,
        }
    }

    /// Trials run so far.
    pub fn trials_run(&self) -> usize {
        self.history().len()
    }

    /// Cells stored over all the controller's networks.
    pub fn stored_cells(&self) -> usize {
        match self {
            Self::Elastic(l) => l.controller.stored_cells(),
            Self::Rigid(l) => l.controller.stored_cells(),
        }
    }

    /// Norm of all the controller's weights.
    pub fn weight_norm(&self) -> f64 {
        match self {
            Self::Elastic(l) => l.controller.weight_norm(),
            Self::Rigid(l) => l.controller.weight_norm(),
        }
    }

    /// The learned state of `controller` in place of this learner's (arm, trajectory and
    /// trial settings stay); fails if it drives the other kind of arm.
    pub fn adopt(&mut self, controller: &AnyTaskController) -> Result<(), ExperimentError> {
        match (self, controller) {
            (Self::Elastic(l), AnyTaskController::Elastic(c)) => l.controller = c.controller.clone(),
            (Self::Rigid(l), AnyTaskController::Rigid(c)) => l.controller = c.controller.clone(),
            (Self::Elastic(_), c) => return Err(mismatch_kind(c.kind(), "rigid", "elastic")),
            (Self::Rigid(_), c) => return Err(mismatch_kind(c.kind(), "elastic", "rigid")),
        }
        Ok(())
    }
}

/// A controller of either arm bound to its task and period, as built from an
/// [`ExperimentConfig`](super::ExperimentConfig) by [`build_controller`](super::ExperimentConfig::build_controller).
#[allow(clippy::large_enum_variant)] // one per controller; inline keeps the step direct
#[derive(Debug, Clone)]
pub enum AnyTaskController {
    /// Of the elastic arm; state `(θ, θ̇, φ, φ̇)`.
    Elastic(TaskController<2, ElasticArm<2>, ElasticController, AnyTrajectory>),
    /// Of the rigid arm; state `(θ, θ̇)`.
    Rigid(TaskController<2, RigidArm<2>, RigidController, AnyTrajectory>),
}

impl AnyTaskController {
    /// The controller's kind, as in the config's `kind` key.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Elastic(c) => c.controller.kind(),
            Self::Rigid(c) => c.controller.kind(),
        }
    }

    /// Begin a trial, keeping what is learned.
    pub fn reset(&mut self) {
        match self {
            Self::Elastic(c) => c.reset(),
            Self::Rigid(c) => c.reset(),
        }
    }

    /// The metrics of the trial so far.
    pub fn metrics(&self) -> TrialMetrics {
        match self {
            Self::Elastic(c) => c.metrics(),
            Self::Rigid(c) => c.metrics(),
        }
    }

    /// Control periods in one trial.
    pub fn steps(&self) -> usize {
        match self {
            Self::Elastic(c) => c.steps(),
            Self::Rigid(c) => c.steps(),
        }
    }

    /// The networks, in the controller's order (none for the baselines).
    pub fn networks(&self) -> &[Cram] {
        match self {
            Self::Elastic(c) => c.controller.networks(),
            Self::Rigid(c) => c.controller.networks(),
        }
    }

    /// Cells stored over all networks.
    pub fn stored_cells(&self) -> usize {
        match self {
            Self::Elastic(c) => c.controller.stored_cells(),
            Self::Rigid(c) => c.controller.stored_cells(),
        }
    }

    /// Norm of all weights.
    pub fn weight_norm(&self) -> f64 {
        match self {
            Self::Elastic(c) => c.controller.weight_norm(),
            Self::Rigid(c) => c.controller.weight_norm(),
        }
    }
}
