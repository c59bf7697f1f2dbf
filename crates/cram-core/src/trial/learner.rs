//! One trial, and the learner that runs trials back to back.

use nalgebra::{SVector, Vector2};
use serde::{Deserialize, Serialize};

use super::log::Row;
use super::metrics::Accumulator;
use super::{Arm, Bounds, TrialConfig, TrialLog, TrialMetrics, TrialStatus};
use crate::controller::Controller;
use crate::plant::SerialChain;
use crate::trajectory::{Desired, Trajectory};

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
    log: Option<&mut TrialLog>,
) -> TrialMetrics
where
    A: Arm<N>,
    C: Controller<N, State = A::State>,
    T: Trajectory<N>,
{
    run_trial_with(arm, controller, trajectory, config, log, None)
}

/// The desired samples of one control period: what the trajectory asks for and the tip
/// position and velocity it implies (for the metrics).
#[inline(always)]
fn desired_at<const N: usize, T: Trajectory<N>>(
    trajectory: &T,
    chain: &SerialChain<N>,
    t: f64,
) -> (Desired<N>, Vector2<f64>, Vector2<f64>) {
    let d = trajectory.sample(t);
    let tip_d = chain.tip(&d.theta);
    let velocity_d = chain.jacobian(&d.theta) * d.theta_dot;
    (d, tip_d, velocity_d)
}

/// [`run_trial`], taking the desired samples from `table` (if it holds them for this trial)
/// instead of evaluating the trajectory and its kinematics at every period: bitwise the same
/// metrics and log.
fn run_trial_with<const N: usize, A, C, T>(
    arm: &A,
    controller: &mut C,
    trajectory: &T,
    config: &TrialConfig,
    mut log: Option<&mut TrialLog>,
    table: Option<&DesiredTable<T>>,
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
        let (d, tip_d, velocity_d) = match table {
            Some(table) => table.row(k),
            None => desired_at(trajectory, chain, t),
        };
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
        let velocity = chain.jacobian(&theta) * theta_dot;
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

/// Trials longer than this many control periods are not tabulated (the table would take
/// 80 bytes a period for the paper's arm); they evaluate the trajectory as they go.
const MAX_TABLE_STEPS: usize = 1 << 18;

/// The desired samples of every control period of a trial, `(θ_d, θ̇_d, θ̈_d, tip_d,
/// tip velocity_d)` row by row, computed once and reused by every trial of a learner: all
/// its trials follow the same trajectory at the same period. Remembers what it was computed
/// from, so a changed trajectory, period or arm is noticed and the table rebuilt.
#[derive(Debug, Clone)]
struct DesiredTable<T> {
    /// Joints of the rows.
    joints: usize,
    /// The period (its bits), trajectory and link lengths it was computed for (`None`:
    /// nothing tabulated).
    key: Option<(u64, T, Vec<f64>)>,
    /// `3 N + 4` values a row.
    rows: Vec<f64>,
}

impl<T> Default for DesiredTable<T> {
    fn default() -> Self {
        Self { joints: 0, key: None, rows: Vec::new() }
    }
}

impl<T> DesiredTable<T> {
    /// Row `k` as the samples of [`desired_at`].
    #[inline(always)]
    fn row<const N: usize>(&self, k: usize) -> (Desired<N>, Vector2<f64>, Vector2<f64>) {
        let r = &self.rows[k * (3 * N + 4)..][..3 * N + 4];
        let v = |i: usize| SVector::<f64, N>::from_fn(|j, _| r[i * N + j]);
        let d = Desired { theta: v(0), theta_dot: v(1), theta_ddot: v(2) };
        (d, Vector2::new(r[3 * N], r[3 * N + 1]), Vector2::new(r[3 * N + 2], r[3 * N + 3]))
    }
}

impl<T: Clone + PartialEq> DesiredTable<T> {
    /// Make the table hold `trajectory` at `period` for `chain`, unless the trial is too long
    /// for it; whether it now does. Allocates only when (re)building.
    fn prepare<const N: usize>(&mut self, trajectory: &T, chain: &SerialChain<N>, period: f64) -> bool
    where
        T: Trajectory<N>,
    {
        let lengths = chain.lengths().as_slice();
        if let Some((p, t, l)) = &self.key {
            if self.joints == N && *p == period.to_bits() && t == trajectory && l.as_slice() == lengths {
                return true;
            }
        }
        let steps = trial_steps(trajectory, period);
        self.key = None;
        self.rows.clear();
        if steps > MAX_TABLE_STEPS {
            self.rows.shrink_to_fit();
            return false;
        }
        self.rows.reserve_exact(steps * (3 * N + 4));
        for k in 0..steps {
            let (d, tip_d, velocity_d) = desired_at(trajectory, chain, k as f64 * period);
            for v in [&d.theta, &d.theta_dot, &d.theta_ddot] {
                self.rows.extend_from_slice(v.as_slice());
            }
            self.rows.extend_from_slice(&[tip_d.x, tip_d.y, velocity_d.x, velocity_d.y]);
        }
        self.joints = N;
        self.key = Some((period.to_bits(), trajectory.clone(), lengths.to_vec()));
        true
    }
}

/// Runs trials back to back: the plant is reset each time, the controller's learning carries
/// over, and every trial's metrics are kept.
///
/// The trajectory's samples are tabulated at the first trial and reused by the next ones
/// (bitwise what evaluating them again would give); changing `trajectory`, `config.period`
/// or the arm between trials rebuilds the table.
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
    /// The trajectory tabulated for the trials (derived data: not saved, not compared).
    #[serde(skip)]
    table: DesiredTable<T>,
}

impl<T> PartialEq for DesiredTable<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<A, C, T> Learner<A, C, T> {
    /// A learner that has run no trial yet.
    pub fn new(arm: A, controller: C, trajectory: T, config: TrialConfig) -> Self {
        Self { arm, controller, trajectory, config, history: Vec::new(), table: DesiredTable::default() }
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
        T: Trajectory<N> + Clone + PartialEq,
    {
        let tabulated = self.table.prepare(&self.trajectory, self.arm.chain(), self.config.period);
        let table = tabulated.then_some(&self.table);
        let metrics = run_trial_with(&self.arm, &mut self.controller, &self.trajectory, &self.config, log, table);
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
