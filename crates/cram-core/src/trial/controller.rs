//! A controller bound to its task and control period, stepped by a loop that integrates its
//! own plant (a user's model, another simulator, a real arm). The conventions of ros2_control
//! and Drake: an explicit [`reset`](Controller::reset) begins a trial, the period is
//! fixed, and the desired sample is taken from the task at `t` (or passed in).

use nalgebra::SVector;

use super::period::{DesiredSample, StepRecord, TrialMonitor};
use super::{trial_steps, Arm, TrialConfig, TrialMetrics};
use crate::controller::{ControllerError, FeedbackLaw};
use crate::trajectory::{Desired, Trajectory};

/// A controller, its task, its period and a model of the arm (for the tip kinematics of the
/// metrics and the task's starting state), one trial at a time.
///
/// [`step`](Self::step) runs the same control period as the built-in trial loop
/// ([`TrialMonitor::step`]), so a loop of `step` and [`Arm::advance`] reproduces
/// [`run_trial`](super::run_trial) bitwise.
#[derive(Debug, Clone)]
pub struct Controller<const N: usize, A, L, T> {
    /// The arm model: kinematics for the metrics, and the state at rest for
    /// [`initial_state`](Self::initial_state).
    pub arm: A,
    /// The feedback law, with everything it has learned.
    pub law: L,
    /// The desired trajectory of every trial.
    pub trajectory: T,
    /// The control period and the divergence bounds.
    pub config: TrialConfig,
    monitor: TrialMonitor<N>,
}

impl<const N: usize, A, L, T> Controller<N, A, L, T>
where
    A: Arm<N>,
    L: FeedbackLaw<N, State = A::State> + Clone,
    T: Trajectory<N>,
{
    /// Bind the feedback `law` to `trajectory` at `config.period`; the first trial begins now.
    pub fn new(arm: A, mut law: L, trajectory: T, config: TrialConfig) -> Self {
        law.begin_trial();
        let monitor = TrialMonitor::new(&config, &trajectory);
        Self { arm, law, trajectory, config, monitor }
    }

    /// Begin a trial: the controller forgets the previous period and the metrics start anew;
    /// what it learned stays.
    pub fn reset(&mut self) {
        self.law.begin_trial();
        self.monitor = TrialMonitor::new(&self.config, &self.trajectory);
    }

    /// The control period, s.
    pub fn period(&self) -> f64 {
        self.config.period
    }

    /// Control periods in one trial of the task.
    pub fn steps(&self) -> usize {
        trial_steps(&self.trajectory, self.config.period)
    }

    /// The arm model at rest at the task's start: where the built-in trial begins.
    pub fn initial_state(&self) -> A::State {
        self.arm.at_rest(self.trajectory.sample(0.0).theta)
    }

    /// The torque for the period starting at `t` from the measured state `x`, with the
    /// desired sample from the task at `t` (or `desired`). The controller learns, and the
    /// period counts in the trial's metrics.
    #[inline]
    pub fn step(
        &mut self,
        t: f64,
        x: &A::State,
        desired: Option<&Desired<N>>,
    ) -> Result<SVector<f64, N>, ControllerError> {
        self.step_record(t, x, desired).map(|p| p.torque)
    }

    /// [`step`](Self::step), returning everything the period measured.
    #[inline]
    pub fn step_record(
        &mut self,
        t: f64,
        x: &A::State,
        desired: Option<&Desired<N>>,
    ) -> Result<StepRecord<N>, ControllerError> {
        let chain = self.arm.chain();
        let desired = match desired {
            Some(d) => DesiredSample::new(chain, *d),
            None => DesiredSample::at(&self.trajectory, chain, t),
        };
        self.monitor.step(&self.arm, &mut self.law, &self.trajectory, t, x, &desired)
    }

    /// The torque [`step`](Self::step) would return, changing nothing: the same control period
    /// (the actuator's torque and rate limits included) run on a copy of the controller and of
    /// the trial's state, so no learning, no memory of the period, no metrics. Costs a copy of
    /// the controller (its networks included).
    pub fn evaluate(
        &self,
        t: f64,
        x: &A::State,
        desired: Option<&Desired<N>>,
    ) -> Result<SVector<f64, N>, ControllerError> {
        let chain = self.arm.chain();
        let desired = match desired {
            Some(d) => DesiredSample::new(chain, *d),
            None => DesiredSample::at(&self.trajectory, chain, t),
        };
        let mut controller = self.law.clone();
        let mut monitor = self.monitor.clone();
        monitor.step(&self.arm, &mut controller, &self.trajectory, t, x, &desired).map(|p| p.torque)
    }

    /// The metrics of the trial so far (status, errors, torques, cells and weights now).
    pub fn metrics(&self) -> TrialMetrics {
        self.monitor.metrics(&self.law)
    }
}
