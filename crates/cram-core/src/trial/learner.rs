//! One trial, and the learner that runs trials back to back.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::log::Row;
use super::metrics::Accumulator;
use super::{Arm, Bounds, TrialConfig, TrialLog, TrialMetrics, TrialStatus};
use crate::controller::Controller;
use crate::trajectory::Trajectory;

/// Number of control periods in a trial over `trajectory` at period `h`.
pub fn trial_steps<const N: usize, T: Trajectory<N>>(trajectory: &T, h: f64) -> usize {
    (trajectory.duration() / h).round().max(1.0) as usize
}

/// The first bound the sample breaks, as a message naming signal, bound, value and time.
#[inline]
fn check<const N: usize>(
    t: f64,
    bounds: &Bounds,
    finite: bool,
    joint_error: &SVector<f64, N>,
    rates: [&SVector<f64, N>; 2],
    u: &SVector<f64, N>,
) -> Option<String> {
    if !finite {
        return Some(format!("state became non-finite at t = {t:.4} s"));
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
    None
}

/// Run one trial from rest at the trajectory's start. The controller keeps what it learns.
/// With `log`, every period is written into it (preallocate it with
/// [`TrialLog::with_capacity`] for [`trial_steps`] rows); the loop itself allocates nothing
/// except to format the message of a trial that diverges or fails.
pub fn run_trial<const N: usize, A, C, T>(
    arm: &A,
    controller: &mut C,
    trajectory: &T,
    config: &TrialConfig,
    mut log: Option<&mut TrialLog>,
) -> TrialMetrics
where
    A: Arm<N>,
    C: Controller<N, State = A::State>,
    T: Trajectory<N>,
{
    let h = config.period;
    let steps = trial_steps(trajectory, h);
    let hold_start = trajectory.hold_start().unwrap_or(f64::INFINITY);
    let chain = arm.chain();
    let mut x = arm.at_rest(trajectory.sample(0.0).theta);
    let mut acc = Accumulator::default();
    let mut u_prev = SVector::<f64, N>::zeros();
    controller.begin_trial();
    if let Some(log) = log.as_deref_mut() {
        log.len = 0;
    }
    let mut status = TrialStatus::Completed;
    for k in 0..steps {
        let t = k as f64 * h;
        let d = trajectory.sample(t);
        let (theta, theta_dot) = A::links(&x);
        let u = match controller.control(t, &x, &d, trajectory, h) {
            Ok(u) => u,
            Err(e) => {
                status = TrialStatus::Failed { time: t, message: e.to_string() };
                break;
            }
        };
        let motors = A::motors(&x);
        let motor_rate = motors.map_or(theta_dot, |(_, r)| r);
        if let Some(message) =
            check(t, &config.bounds, A::is_finite(&x), &(theta - d.theta), [&theta_dot, &motor_rate], &u)
        {
            status = TrialStatus::Diverged { time: t, message };
            break;
        }
        let signals = controller.signals();
        if !signals.z_norm.iter().chain(&signals.r_norm).all(|v| v.is_finite()) {
            let message = format!("controller errors ‖z‖, ‖r‖ became non-finite at t = {t:.4} s");
            status = TrialStatus::Diverged { time: t, message };
            break;
        }
        let tip = chain.tip(&theta);
        let tip_d = chain.tip(&d.theta);
        let velocity = chain.jacobian(&theta) * theta_dot;
        let velocity_d = chain.jacobian(&d.theta) * d.theta_dot;
        acc.add(t >= hold_start, &tip, &tip_d, &velocity, &velocity_d, &u, &u_prev);
        if let Some(log) = log.as_deref_mut() {
            log.record(&Row {
                t,
                theta: &theta,
                theta_dot: &theta_dot,
                motors,
                theta_d: &d.theta,
                theta_dot_d: &d.theta_dot,
                theta_ddot_d: &d.theta_ddot,
                tip: &tip,
                tip_d: &tip_d,
                tip_velocity: &velocity,
                tip_velocity_d: &velocity_d,
                torque: &u,
                signals: &signals,
            });
        }
        arm.advance(&mut x, &u, h, config.substeps);
        u_prev = u;
    }
    // Forget the per-trial memory now (it is cleared before the next trial anyway), so a
    // checkpoint taken after a diverged trial holds no non-finite leftovers.
    controller.begin_trial();
    acc.finish(status, controller.stored_cells(), controller.weight_norm())
}

/// Runs trials back to back: the plant is reset each time, the controller's learning carries
/// over, and every trial's metrics are kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Learner<A, C, T> {
    /// The plant.
    pub arm: A,
    /// The controller, with everything it has learned.
    pub controller: C,
    /// The desired trajectory of every trial.
    pub trajectory: T,
    /// How each trial is run.
    pub config: TrialConfig,
    /// Metrics of every trial run so far, in order.
    pub history: Vec<TrialMetrics>,
}

impl<A, C, T> Learner<A, C, T> {
    /// A learner that has run no trial yet.
    pub fn new(arm: A, controller: C, trajectory: T, config: TrialConfig) -> Self {
        Self { arm, controller, trajectory, config, history: Vec::new() }
    }

    /// Trials run so far.
    pub fn trials_run(&self) -> usize {
        self.history.len()
    }

    /// Run one more trial, optionally logging it, and keep its metrics.
    pub fn run_trial<const N: usize>(&mut self, log: Option<&mut TrialLog>) -> &TrialMetrics
    where
        A: Arm<N>,
        C: Controller<N, State = A::State>,
        T: Trajectory<N>,
    {
        let metrics = run_trial(&self.arm, &mut self.controller, &self.trajectory, &self.config, log);
        self.history.push(metrics);
        self.history.last().expect("just pushed")
    }

    /// A log with room for one whole trial of this learner.
    pub fn new_log<const N: usize>(&self) -> TrialLog
    where
        T: Trajectory<N>,
    {
        TrialLog::with_capacity(N, trial_steps(&self.trajectory, self.config.period))
    }
}
