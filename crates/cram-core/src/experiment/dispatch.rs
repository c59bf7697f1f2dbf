//! The built experiment of either arm, generic over the number of joints `N`: the feedback
//! laws of each arm as one type (matched every step, no dynamic dispatch), the controller bound
//! to its trajectory and period ([`AnyController`], the one forwarding layer), and the
//! learner built on it ([`AnyLearner`]: that controller, the plant it models, and the history).
//! [`ExperimentConfig::build`](super::ExperimentConfig::build) instantiates them for `N = 2`.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::build::mismatch_kind;
use super::config::ControllerConfig;
use super::ExperimentError;
use crate::controller::{
    ControllerError, FeedbackLaw, JointPd, ModelBased, MotorPd, Neuroadaptive, RigidNeuroadaptive, Signals,
};
use crate::network::Cram;
use crate::plant::{ElasticArm, ElasticState, PlantError, RigidArm, RigidState};
use crate::trajectory::{AnyTrajectory, Desired, Trajectory};
use crate::trial::{run_learning_trial, Controller, DesiredTable, TrialLog, TrialMetrics};

macro_rules! dispatch_controller {
    ($(#[$doc:meta])* $name:ident, $state:ident, { $($(#[$vdoc:meta])* $variant:ident($inner:ident) = $kind:ident),+ }) => {
        $(#[$doc])*
        // Built once per experiment and matched every step: the variants stay inline (boxing the
        // large ones would add an indirection to the hot loop).
        #[allow(clippy::large_enum_variant)]
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub enum $name<const N: usize = 2> {
            $($(#[$vdoc])* $variant($inner<N>),)+
        }

        impl<const N: usize> $name<N> {
            /// The kind, as in the config's `kind` key.
            pub fn kind(&self) -> &'static str {
                match self { $(Self::$variant(_) => ControllerConfig::$kind,)+ }
            }
        }

        impl<const N: usize> FeedbackLaw<N> for $name<N> {
            type State = $state<N>;
            fn begin_trial(&mut self) {
                match self { $(Self::$variant(c) => c.begin_trial(),)+ }
            }
            #[inline]
            fn control<T: Trajectory<N>>(
                &mut self,
                t: f64,
                x: &$state<N>,
                desired: &Desired<N>,
                trajectory: &T,
                h: f64,
            ) -> Result<SVector<f64, N>, ControllerError> {
                match self { $(Self::$variant(c) => c.control(t, x, desired, trajectory, h),)+ }
            }
            #[inline]
            fn actuated(&mut self, applied: &SVector<f64, N>, torque_limit: &SVector<f64, N>) {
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
    ElasticLaw, ElasticState, {
        /// Neuroadaptive backstepping.
        Neuroadaptive(Neuroadaptive) = NEUROADAPTIVE,
        /// Model-based backstepping.
        ModelBased(ModelBased) = MODEL_BASED,
        /// PD on the motor angles.
        MotorPd(MotorPd) = MOTOR_PD
    }
);

dispatch_controller!(
    /// Any controller of the rigid arm.
    RigidLaw, RigidState, {
        /// Neuroadaptive control of Section 2.
        Neuroadaptive(RigidNeuroadaptive) = RIGID_NEUROADAPTIVE,
        /// PD on the joint angles.
        JointPd(JointPd) = JOINT_PD
    }
);

/// A controller of either arm bound to its trajectory and period, as built from an
/// [`ExperimentConfig`](super::ExperimentConfig) by
/// [`build_controller`](super::ExperimentConfig::build_controller): the one type that matches
/// on the arm's kind. Everything else (the learner, checkpoints, the bindings) goes through it.
#[allow(clippy::large_enum_variant)] // one per controller; inline keeps the step direct
#[derive(Debug, Clone)]
pub enum AnyController<const N: usize = 2, T = AnyTrajectory<N>> {
    /// Of the elastic arm; state `(θ, θ̇, φ, φ̇)`.
    Elastic(Controller<N, ElasticArm<N>, ElasticLaw<N>, T>),
    /// Of the rigid arm; state `(θ, θ̇)`.
    Rigid(Controller<N, RigidArm<N>, RigidLaw<N>, T>),
}

/// Why a period could not be stepped from a flat state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The state vector has the wrong length.
    #[error(transparent)]
    State(#[from] PlantError),
    /// The controller failed.
    #[error(transparent)]
    Controller(#[from] ControllerError),
}

/// `$body` with `$c` bound to the task controller of whichever arm `$self` holds.
macro_rules! each {
    ($self:expr, $c:ident => $body:expr) => {
        match $self {
            AnyController::Elastic($c) => $body,
            AnyController::Rigid($c) => $body,
        }
    };
}

impl<const N: usize, T: Trajectory<N> + Clone + PartialEq> AnyController<N, T> {
    /// The controller's kind, as in the config's `kind` key.
    pub fn kind(&self) -> &'static str {
        each!(self, c => c.law.kind())
    }

    /// Begin a trial, keeping what is learned.
    pub fn reset(&mut self) {
        each!(self, c => c.reset())
    }

    /// The metrics of the trial so far.
    pub fn metrics(&self) -> TrialMetrics {
        each!(self, c => c.metrics())
    }

    /// Control periods in one trial.
    pub fn steps(&self) -> usize {
        each!(self, c => c.steps())
    }

    /// The control period, s.
    pub fn period(&self) -> f64 {
        each!(self, c => c.period())
    }

    /// Length of the flat state vector: `4 N` for the elastic arm, `2 N` for the rigid arm.
    pub fn state_len(&self) -> usize {
        match self {
            Self::Elastic(_) => ElasticState::<N>::LEN,
            Self::Rigid(_) => RigidState::<N>::LEN,
        }
    }

    /// The networks, in the controller's order (none for the baselines).
    pub fn networks(&self) -> &[Cram] {
        each!(self, c => c.law.networks())
    }

    /// [`Controller::step`] from the state as a flat vector (the arm's field order, of
    /// [`state_len`](Self::state_len)).
    #[inline]
    pub fn step_flat(&mut self, t: f64, x: &[f64], desired: Option<&Desired<N>>) -> Result<SVector<f64, N>, StepError> {
        Ok(match self {
            Self::Elastic(c) => c.step(t, &ElasticState::from_flat(x)?, desired)?,
            Self::Rigid(c) => c.step(t, &RigidState::from_flat(x)?, desired)?,
        })
    }

    /// [`Controller::evaluate`] from the state as a flat vector.
    pub fn evaluate_flat(&self, t: f64, x: &[f64], desired: Option<&Desired<N>>) -> Result<SVector<f64, N>, StepError> {
        Ok(match self {
            Self::Elastic(c) => c.evaluate(t, &ElasticState::from_flat(x)?, desired)?,
            Self::Rigid(c) => c.evaluate(t, &RigidState::from_flat(x)?, desired)?,
        })
    }

    /// [`Controller::initial_state`] as a flat vector.
    pub fn initial_state_flat(&self) -> Vec<f64> {
        each!(self, c => c.initial_state().to_vec())
    }

    /// Cells stored over all networks.
    pub fn stored_cells(&self) -> usize {
        each!(self, c => c.law.stored_cells())
    }

    /// Norm of all weights.
    pub fn weight_norm(&self) -> f64 {
        each!(self, c => c.law.weight_norm())
    }

    /// The learned state of `other` in place of this controller's (arm, trajectory and trial
    /// settings stay); fails if it drives the other kind of arm.
    pub fn adopt(&mut self, other: &Self) -> Result<(), ExperimentError> {
        match (self, other) {
            (Self::Elastic(c), Self::Elastic(o)) => c.law = o.law.clone(),
            (Self::Rigid(c), Self::Rigid(o)) => c.law = o.law.clone(),
            (Self::Elastic(_), o) => return Err(mismatch_kind(o.kind(), "rigid", "elastic")),
            (Self::Rigid(_), o) => return Err(mismatch_kind(o.kind(), "elastic", "rigid")),
        }
        Ok(())
    }

    /// One trial of the learner built on this controller (see [`AnyLearner`]).
    fn run_learning_trial(
        &mut self,
        table: &mut DesiredTable<T>,
        trial: usize,
        log: Option<&mut TrialLog>,
        interrupt: Option<&mut dyn FnMut() -> bool>,
    ) -> TrialMetrics {
        each!(self, c => run_learning_trial(c, table, trial, log, interrupt))
    }
}

/// A learner of either arm, as built from an [`ExperimentConfig`](super::ExperimentConfig):
/// the task controller (whose arm model is the simulated plant, with the sensors, actuator and
/// payload of its trial settings) and the metrics of every trial run. It forwards to the
/// controller; nothing here matches on the arm.
#[derive(Debug, Clone)]
pub struct AnyLearner<const N: usize = 2, T = AnyTrajectory<N>> {
    /// The controller with everything it has learned, its trajectory, arm and trial settings.
    pub controller: AnyController<N, T>,
    /// Metrics of every trial so far, in order.
    pub history: Vec<TrialMetrics>,
    /// The trajectory tabulated for the trials (derived: rebuilt when needed, never saved).
    table: DesiredTable<T>,
}

impl<const N: usize, T: Trajectory<N> + Clone + PartialEq> AnyLearner<N, T> {
    /// A learner around `controller` that has run the trials of `history`.
    pub fn around(controller: AnyController<N, T>, history: Vec<TrialMetrics>) -> Self {
        Self { controller, history, table: DesiredTable::default() }
    }

    /// Run one more trial, optionally logging it, and return its metrics.
    pub fn run_trial(&mut self, log: Option<&mut TrialLog>) -> TrialMetrics {
        let metrics = self.controller.run_learning_trial(&mut self.table, self.history.len(), log, None);
        self.history.push(metrics.clone());
        metrics
    }

    /// [`run_trial`](Self::run_trial) with an interrupt hook, called every few milliseconds
    /// of work; a trial it stops is not kept (see
    /// [`Learner::run_trial_interruptible`](crate::trial::Learner::run_trial_interruptible)).
    pub fn run_trial_interruptible(
        &mut self,
        log: Option<&mut TrialLog>,
        interrupt: &mut dyn FnMut() -> bool,
    ) -> TrialMetrics {
        let metrics = self.controller.run_learning_trial(&mut self.table, self.history.len(), log, Some(interrupt));
        if !matches!(metrics.status, crate::trial::TrialStatus::Interrupted { .. }) {
            self.history.push(metrics.clone());
        }
        metrics
    }

    /// A log with room for one whole trial.
    pub fn new_log(&self) -> TrialLog {
        each!(&self.controller, c => TrialLog::with_tip_dims(N, c.arm.chain().tip_dims(), c.steps()))
    }

    /// Metrics of every trial so far.
    pub fn history(&self) -> &[TrialMetrics] {
        &self.history
    }

    /// Trials run so far.
    pub fn trials_run(&self) -> usize {
        self.history.len()
    }

    /// Cells stored over all the controller's networks.
    pub fn stored_cells(&self) -> usize {
        self.controller.stored_cells()
    }

    /// Norm of all the controller's weights.
    pub fn weight_norm(&self) -> f64 {
        self.controller.weight_norm()
    }

    /// The learned state of `controller` in place of this learner's (arm, trajectory and
    /// trial settings stay); fails if it drives the other kind of arm.
    pub fn adopt(&mut self, controller: &AnyController<N, T>) -> Result<(), ExperimentError> {
        self.controller.adopt(controller)
    }
}
