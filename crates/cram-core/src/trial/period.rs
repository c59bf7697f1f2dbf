//! One control period of a trial, the single step shared by the built-in trial loop and by
//! any loop that drives its own plant: the controller's torque for the measured state, the
//! divergence checks, and the metrics. Whoever integrates the plant, the same functions run
//! in the same order, so an external loop over the same plant reproduces a built-in trial
//! bitwise.

use nalgebra::{SVector, Vector3};

use super::hardware::Actuator;
use super::metrics::Accumulator;
use super::{Arm, Bounds, TrialConfig, TrialMetrics, TrialStatus};
use crate::controller::{ControllerError, FeedbackLaw, Signals};
use crate::plant::SerialChain;
use crate::trajectory::{Desired, Trajectory};

/// The desired sample of one control period and the tip motion it implies (for the metrics).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredSample<const N: usize> {
    /// `(θ_d, θ̇_d, θ̈_d)`.
    pub joints: Desired<N>,
    /// Desired tip position, m (`z = 0` on a planar arm).
    pub tip: Vector3<f64>,
    /// Desired tip velocity, m/s.
    pub tip_velocity: Vector3<f64>,
}

impl<const N: usize> DesiredSample<N> {
    /// The tip motion of `joints` on `chain`.
    #[inline(always)]
    pub fn new(chain: &SerialChain<N>, joints: Desired<N>) -> Self {
        let (tip, tip_velocity) = tip_motion(chain, &joints.theta, &joints.theta_dot);
        Self { joints, tip, tip_velocity }
    }

    /// The sample of `trajectory` at `t`.
    #[inline(always)]
    pub fn at<T: Trajectory<N>>(trajectory: &T, chain: &SerialChain<N>, t: f64) -> Self {
        Self::new(chain, trajectory.sample(t))
    }
}

/// Tip position and velocity of `chain` at link angles `theta` moving at `theta_dot`: the
/// forward kinematics the desired sample and the measured record share.
#[inline(always)]
fn tip_motion<const N: usize>(
    chain: &SerialChain<N>,
    theta: &SVector<f64, N>,
    theta_dot: &SVector<f64, N>,
) -> (Vector3<f64>, Vector3<f64>) {
    (chain.tip(theta), chain.jacobian(theta) * theta_dot)
}

/// What one control period measured, for the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord<const N: usize> {
    /// The torque to hold over the period, N·m: the controller's command within the
    /// actuator's torque and rate limits.
    pub torque: SVector<f64, N>,
    /// The torque the controller commanded, N·m (equal to `torque` unless a limit acted).
    pub command: SVector<f64, N>,
    /// Whether a limit of the actuator changed the command.
    pub limited: bool,
    /// Link angles θ measured.
    pub theta: SVector<f64, N>,
    /// Link rates θ̇ measured.
    pub theta_dot: SVector<f64, N>,
    /// Motor angles and rates measured, where the arm has elastic joints.
    pub motors: Option<(SVector<f64, N>, SVector<f64, N>)>,
    /// Tip position, m (`z = 0` on a planar arm).
    pub tip: Vector3<f64>,
    /// Tip velocity, m/s.
    pub tip_velocity: Vector3<f64>,
    /// The controller's internal error norms.
    pub signals: Signals,
}

/// What a trial that stops on a non-finite state says, under every controller.
fn non_finite_state(t: f64) -> String {
    format!("state became non-finite at t = {t:.4} s")
}

/// The first bound the sample breaks, as a message naming signal, bound, value and time; the
/// controller's error norms `signals` must stay finite too.
#[inline]
fn check<const N: usize>(
    t: f64,
    bounds: &Bounds,
    finite: bool,
    joint_error: &SVector<f64, N>,
    rates: [&SVector<f64, N>; 2],
    u: &SVector<f64, N>,
    signals: &Signals,
) -> Option<String> {
    if !finite {
        return Some(non_finite_state(t));
    }
    if !u.iter().all(|v| v.is_finite()) {
        return Some(format!("torque became non-finite at t = {t:.4} s"));
    }
    let e = joint_error.amax();
    if e > bounds.max_joint_error {
        return Some(format!(
            "joint error |θ − θ_d| = {e:.4e} rad left the bound {} rad at t = {t:.4} s",
            bounds.max_joint_error
        ));
    }
    let rate = rates[0].amax().max(rates[1].amax());
    if rate > bounds.max_rate {
        return Some(format!("joint rate {rate:.4e} rad/s left the bound {} rad/s at t = {t:.4} s", bounds.max_rate));
    }
    let torque = u.amax();
    if torque > bounds.max_torque {
        return Some(format!("torque {torque:.4e} N·m left the bound {} N·m at t = {t:.4} s", bounds.max_torque));
    }
    if !signals.z_norm.iter().chain(&signals.r_norm).all(|v| v.is_finite()) {
        return Some(format!("controller errors ‖z‖, ‖r‖ became non-finite at t = {t:.4} s"));
    }
    None
}

/// How a controller's error ends a trial: the one place that tells a diverged trial from a
/// failed one. A trial *diverged* when the plant's state left the finite numbers or the
/// controller's inputs left every range it can represent (a non-finite or out-of-range network
/// input: the state blew up, whatever the controller); it *failed* when the controller could
/// not run for another reason (a full network memory, an invalid parameter), which a rerun
/// with other settings may fix. So a non-finite state is "diverged" under every controller.
fn stopped_by(t: f64, state_finite: bool, error: &ControllerError) -> TrialStatus {
    use crate::network::NetworkError;
    let blew_up = !state_finite
        || matches!(
            error,
            ControllerError::Network { source: NetworkError::NonFinite { .. } | NetworkError::OutOfRange { .. }, .. }
        );
    if !state_finite {
        // Word for word what the bounds check says of a non-finite state.
        TrialStatus::Diverged { time: t, message: non_finite_state(t) }
    } else if blew_up {
        let message = format!("the controller's inputs left its range at t = {t:.4} s ({error})");
        TrialStatus::Diverged { time: t, message }
    } else {
        TrialStatus::Failed { time: t, message: error.to_string() }
    }
}

/// The running part of one trial: its metrics so far, the previous torque, and how it ended.
/// [`step`](Self::step) is the control period of every trial, built-in or external.
#[derive(Debug, Clone)]
pub struct TrialMonitor<const N: usize> {
    period: f64,
    bounds: Bounds,
    hold_start: f64,
    acc: Accumulator,
    actuator: Actuator<N>,
    u_prev: SVector<f64, N>,
    status: TrialStatus,
}

impl<const N: usize> TrialMonitor<N> {
    /// A trial about to start, with the period and bounds of `config` and the hold phase of
    /// `trajectory`.
    pub fn new<T: Trajectory<N>>(config: &TrialConfig, trajectory: &T) -> Self {
        Self {
            period: config.period,
            bounds: config.bounds,
            hold_start: trajectory.hold_start().unwrap_or(f64::INFINITY),
            acc: Accumulator::default(),
            actuator: Actuator::new(&config.actuator, config.period),
            u_prev: SVector::zeros(),
            status: TrialStatus::Completed,
        }
    }

    /// Whether no period has diverged or failed yet.
    #[inline]
    pub fn is_running(&self) -> bool {
        matches!(self.status, TrialStatus::Completed)
    }

    /// Stop the trial at `t` on request ([`TrialStatus::Interrupted`]), unless it already ended.
    pub fn interrupt(&mut self, t: f64) {
        if self.is_running() {
            self.status = TrialStatus::Interrupted { time: t };
        }
    }

    /// How the trial stands: completed so far, or how and when it stopped.
    pub fn status(&self) -> &TrialStatus {
        &self.status
    }

    /// One control period (of the monitor's length) starting at `t` with the measured state
    /// `x` and the desired sample `desired`: the controller's torque (it learns) within the
    /// actuator's limits, then the divergence checks, then the metrics. A period that breaks a
    /// bound (or a controller that fails) ends the trial: its status is recorded, nothing more
    /// is added to the metrics, and [`is_running`](Self::is_running) turns false; the torque is
    /// still returned for a loop that goes on. Allocates nothing except the message of a trial
    /// that stops.
    #[inline]
    pub fn step<A, L, T>(
        &mut self,
        arm: &A,
        controller: &mut L,
        trajectory: &T,
        t: f64,
        x: &A::State,
        desired: &DesiredSample<N>,
    ) -> Result<StepRecord<N>, ControllerError>
    where
        A: Arm<N>,
        L: FeedbackLaw<N, State = A::State>,
        T: Trajectory<N>,
    {
        self.step_measured(arm, controller, trajectory, t, x, x, desired)
    }

    /// [`step`](Self::step) where the controller sees `measured` (simulated sensors) while the
    /// checks and metrics judge the true state `x`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn step_measured<A, L, T>(
        &mut self,
        arm: &A,
        controller: &mut L,
        trajectory: &T,
        t: f64,
        x: &A::State,
        measured: &A::State,
        desired: &DesiredSample<N>,
    ) -> Result<StepRecord<N>, ControllerError>
    where
        A: Arm<N>,
        L: FeedbackLaw<N, State = A::State>,
        T: Trajectory<N>,
    {
        let d = &desired.joints;
        let (theta, theta_dot) = A::links(x);
        let command = match controller.control(t, measured, d, trajectory, self.period) {
            Ok(u) => u,
            Err(e) => {
                if self.is_running() {
                    self.status = stopped_by(t, A::is_finite(x) && A::is_finite(measured), &e);
                }
                return Err(e);
            }
        };
        let motors = A::motors(x);
        let motor_rate = motors.map_or(theta_dot, |(_, r)| r);
        let (u, limited) = self.actuator.apply(&command, &self.u_prev, &motor_rate);
        controller.actuated(&u, self.actuator.torque_limit());
        let (tip, tip_velocity) = tip_motion(arm.chain(), &theta, &theta_dot);
        let signals = controller.signals();
        let out = StepRecord { torque: u, command, limited, theta, theta_dot, motors, tip, tip_velocity, signals };
        if !self.is_running() {
            return Ok(out);
        }
        let joint_error = theta - d.theta;
        if let Some(message) =
            check(t, &self.bounds, A::is_finite(x), &joint_error, [&theta_dot, &motor_rate], &command, &signals)
        {
            self.status = TrialStatus::Diverged { time: t, message };
            return Ok(out);
        }
        self.acc.add(
            t >= self.hold_start,
            &tip,
            &desired.tip,
            &tip_velocity,
            &desired.tip_velocity,
            &joint_error,
            &u,
            &self.u_prev,
            limited,
        );
        self.u_prev = u;
        Ok(out)
    }

    /// The metrics of the trial so far, with the networks of `controller` as they are now.
    pub fn metrics<L: FeedbackLaw<N>>(&self, controller: &L) -> TrialMetrics {
        self.acc.finish(self.status.clone(), controller.stored_cells(), controller.weight_norm())
    }
}
