//! One trial, and the learner that runs trials back to back.

use nalgebra::{SVector, Vector3};

use super::controller::Controller;
use super::estimator::{Estimator, ModelObserver};
use super::hardware::{DelayLine, Sensors};
use super::log::Row;
use super::period::{DesiredSample, TrialMonitor};
use super::{Arm, PayloadTime, TrialConfig, TrialLog, TrialMetrics, TrialStatus};
use crate::controller::FeedbackLaw;
use crate::plant::SerialChain;
use crate::trajectory::{Desired, Trajectory};

/// Number of control periods in a trial over `trajectory` at period `h`.
pub fn trial_steps<const N: usize, T: Trajectory<N>>(trajectory: &T, h: f64) -> usize {
    steps_in(trajectory.duration(), h)
}

/// Number of control periods in `duration` at period `h`: the ratio rounded half away from
/// zero (2.5 periods are 3), and at least one. Every loop that counts a trial's periods (the
/// learner, a task controller, the Gymnasium environment) counts them with this.
pub fn steps_in(duration: f64, h: f64) -> usize {
    (duration / h).round().max(1.0) as usize
}

/// Run one trial from rest at the trajectory's start. The controller keeps what it learns.
/// With `log`, every period is written into it (preallocate it with
/// [`TrialLog::with_capacity`] for [`trial_steps`] rows); the loop itself allocates nothing
/// except to format the message of a trial that diverges or fails.
///
/// Each period the simulated sensors measure the state (noise, quantisation and delay of
/// `config.sensors`), the controller computes its command from the measurement, the actuator
/// limits it (`config.actuator`), and the plant advances with the applied torque held (with
/// the payload of `config.payload` from its time on). The metrics and the log hold the true
/// state and the applied torque. The sensor noise is the stream of trial 0; [`Learner`] gives
/// each of its trials its own.
pub fn run_trial<const N: usize, A, L, T>(
    arm: &A,
    controller: &mut L,
    trajectory: &T,
    config: &TrialConfig,
    log: Option<&mut TrialLog>,
) -> TrialMetrics
where
    A: Arm<N>,
    L: FeedbackLaw<N, State = A::State>,
    T: Trajectory<N>,
{
    run_trial_with(arm, controller, trajectory, config, log, None, 0, &mut || false)
}

/// RK4 steps between two calls of a trial's interrupt hook (a few milliseconds of work).
pub const POLL_STEPS: usize = 1024;

/// [`run_trial`], calling `interrupt` every [`POLL_STEPS`] RK4 steps (at least once a
/// period): when it returns true the trial stops there with [`TrialStatus::Interrupted`], its
/// metrics covering the periods run.
pub fn run_trial_interruptible<const N: usize, A, L, T>(
    arm: &A,
    controller: &mut L,
    trajectory: &T,
    config: &TrialConfig,
    log: Option<&mut TrialLog>,
    interrupt: &mut dyn FnMut() -> bool,
) -> TrialMetrics
where
    A: Arm<N>,
    L: FeedbackLaw<N, State = A::State>,
    T: Trajectory<N>,
{
    run_trial_with(arm, controller, trajectory, config, log, None, 0, interrupt)
}

/// [`run_trial`], taking the desired samples from `table` (if it holds them for this trial)
/// instead of evaluating the trajectory and its kinematics at every period (bitwise the same
/// metrics and log), with the sensor noise of trial number `trial`.
// The loop's inputs, passed straight through from the public wrappers (a struct would only
// rename them).
#[allow(clippy::too_many_arguments)]
fn run_trial_with<const N: usize, A, L, T>(
    arm: &A,
    controller: &mut L,
    trajectory: &T,
    config: &TrialConfig,
    mut log: Option<&mut TrialLog>,
    table: Option<&DesiredTable<T>>,
    trial: usize,
    interrupt: &mut dyn FnMut() -> bool,
) -> TrialMetrics
where
    A: Arm<N>,
    L: FeedbackLaw<N, State = A::State>,
    T: Trajectory<N>,
{
    let h = config.period;
    let steps = trial_steps(trajectory, h);
    let chain = arm.chain();
    let mut x = arm.at_rest(trajectory.sample(0.0).theta);
    let realization = &config.realization;
    if !realization.is_exact() {
        // Every component of the initial state moved by a deviate of `size`: the realization's
        // own perturbation of this trial.
        let mut normal = realization.stream(trial);
        x = A::measured(&x, |_, value| value + realization.size * normal.next());
    }
    let mut monitor = TrialMonitor::new(config, trajectory);
    let ideal_sensors = config.sensors.is_ideal();
    let mut estimator = Estimator::<N>::new(&config.estimator, &config.sensors, h);
    let mut observer = ModelObserver::new(&config.estimator, &config.sensors, h, x);
    let mut sensors = Sensors::new(&config.sensors, trial, config.realization.index);
    let mut delay_line = DelayLine::new(x, config.sensors.delay);
    // The arm with its payload, and from when (never without one).
    let payload = &config.payload;
    let loaded = if payload.mass > 0.0 { arm.with_payload(payload.mass).ok() } else { None };
    let payload_time = match payload.at {
        PayloadTime::Stop => trajectory.stop_command(),
        PayloadTime::Time(t) => Some(t),
    }
    .filter(|_| loaded.is_some())
    .unwrap_or(f64::INFINITY);
    controller.begin_trial();
    if let Some(log) = log.as_deref_mut() {
        log.len = 0;
    }
    let poll_every = (POLL_STEPS / config.substeps.max(1)).max(1);
    for k in 0..steps {
        let t = k as f64 * h;
        if k % poll_every == poll_every - 1 && interrupt() {
            monitor.interrupt(t);
            break;
        }
        let desired = match table {
            Some(table) => table.row(k),
            None => DesiredSample::at(trajectory, chain, t),
        };
        let measured = if ideal_sensors {
            x
        } else {
            delay_line.push(A::measured(&x, |signal, value| sensors.measure(signal, value)))
        };
        let measured = match (estimator.as_mut(), observer.as_mut()) {
            (Some(estimator), _) => estimator.estimate::<A>(&measured),
            (_, Some(observer)) => observer.estimate::<N, A>(&measured),
            _ => measured,
        };
        // The control period every loop shares (an external plant's too): torque, actuator
        // limits, checks, metrics.
        let Ok(period) = monitor.step_measured(arm, controller, trajectory, t, &x, &measured, &desired) else {
            break;
        };
        if !monitor.is_running() {
            break;
        }
        if let Some(log) = log.as_deref_mut() {
            let d = &desired.joints;
            log.record(&Row {
                t,
                theta: &period.theta,
                theta_dot: &period.theta_dot,
                motors: period.motors,
                theta_d: &d.theta,
                theta_dot_d: &d.theta_dot,
                theta_ddot_d: &d.theta_ddot,
                tip: &period.tip,
                tip_d: &desired.tip,
                tip_velocity: &period.tip_velocity,
                tip_velocity_d: &desired.tip_velocity,
                torque: &period.torque,
                torque_command: &period.command,
                signals: &period.signals,
            });
        }
        if let Some(observer) = observer.as_mut() {
            observer.advance::<N, A>(arm, &period.torque, h);
        }
        match &loaded {
            Some(loaded) if t >= payload_time => loaded.advance(&mut x, &period.torque, h, config.substeps),
            _ => arm.advance(&mut x, &period.torque, h, config.substeps),
        }
    }
    // Forget the per-trial memory now (it is cleared before the next trial anyway), so a
    // checkpoint taken after a diverged trial holds no non-finite leftovers.
    controller.begin_trial();
    monitor.metrics(controller)
}

/// Trials longer than this many control periods are not tabulated (the table would take
/// 80 bytes a period for the paper's arm); they evaluate the trajectory as they go.
pub(crate) const MAX_TABLE_STEPS: usize = 1 << 18;

/// The desired samples of every control period of a trial, `(θ_d, θ̇_d, θ̈_d, tip_d,
/// tip velocity_d)` row by row, computed once and reused by every trial of a learner: all
/// its trials follow the same trajectory at the same period. Remembers what it was computed
/// from, so a changed trajectory, period or arm is noticed and the table rebuilt.
#[derive(Debug, Clone)]
pub(crate) struct DesiredTable<T> {
    /// Joints of the rows.
    joints: usize,
    /// The period (its bits), trajectory and tip kinematics (a fingerprint) it was computed for (`None`:
    /// nothing tabulated).
    key: Option<(u64, T, u64)>,
    /// `3 N + 6` values a row.
    rows: Vec<f64>,
}

impl<T> Default for DesiredTable<T> {
    fn default() -> Self {
        Self { joints: 0, key: None, rows: Vec::new() }
    }
}

impl<T> DesiredTable<T> {
    /// Row `k` as the sample [`DesiredSample::at`] gives.
    #[inline(always)]
    fn row<const N: usize>(&self, k: usize) -> DesiredSample<N> {
        let r = &self.rows[k * (3 * N + 6)..][..3 * N + 6];
        let v = |i: usize| SVector::<f64, N>::from_fn(|j, _| r[i * N + j]);
        let d = Desired { theta: v(0), theta_dot: v(1), theta_ddot: v(2) };
        DesiredSample {
            joints: d,
            tip: Vector3::new(r[3 * N], r[3 * N + 1], r[3 * N + 2]),
            tip_velocity: Vector3::new(r[3 * N + 3], r[3 * N + 4], r[3 * N + 5]),
        }
    }
}

impl<T: Clone + PartialEq> DesiredTable<T> {
    /// Make the table hold `trajectory` at `period` for `chain`, unless the trial is too long
    /// for it; whether it now does. Allocates only when (re)building.
    fn prepare<const N: usize>(&mut self, trajectory: &T, chain: &SerialChain<N>, period: f64) -> bool
    where
        T: Trajectory<N>,
    {
        let kinematics = chain.kinematic_key();
        if let Some((p, t, l)) = &self.key {
            if self.joints == N && *p == period.to_bits() && t == trajectory && *l == kinematics {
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
        self.rows.reserve_exact(steps * (3 * N + 6));
        for k in 0..steps {
            let DesiredSample { joints: d, tip, tip_velocity } =
                DesiredSample::at(trajectory, chain, k as f64 * period);
            for v in [&d.theta, &d.theta_dot, &d.theta_ddot] {
                self.rows.extend_from_slice(v.as_slice());
            }
            self.rows.extend_from_slice(tip.as_slice());
            self.rows.extend_from_slice(tip_velocity.as_slice());
        }
        self.joints = N;
        self.key = Some((period.to_bits(), trajectory.clone(), kinematics));
        true
    }
}

/// The next trial of a learner built on `controller` (trial number `trial`): over the
/// trajectory tabulated in `table`, with `interrupt` polled if given. A trial cut short is not
/// kept: the controller goes back to what it was before the trial (see
/// [`Learner::run_trial_interruptible`]). The one trial of every learner, generic or built
/// from a config.
pub(crate) fn run_learning_trial<const N: usize, A, L, T>(
    controller: &mut Controller<N, A, L, T>,
    table: &mut DesiredTable<T>,
    trial: usize,
    log: Option<&mut TrialLog>,
    interrupt: Option<&mut dyn FnMut() -> bool>,
) -> TrialMetrics
where
    A: Arm<N>,
    L: FeedbackLaw<N, State = A::State> + Clone,
    T: Trajectory<N> + Clone + PartialEq,
{
    let c = controller;
    let tabulated = table.prepare(&c.trajectory, c.arm.chain(), c.config.period);
    let table = tabulated.then_some(&*table);
    let Some(interrupt) = interrupt else {
        return run_trial_with(&c.arm, &mut c.law, &c.trajectory, &c.config, log, table, trial, &mut || false);
    };
    let before = c.law.clone();
    let metrics = run_trial_with(&c.arm, &mut c.law, &c.trajectory, &c.config, log, table, trial, interrupt);
    if let TrialStatus::Interrupted { .. } = metrics.status {
        c.law = before;
    }
    metrics
}

/// Runs trials back to back: a [`Controller`] (its arm model serves as the plant, reset
/// each time), with the simulated hardware of its trial settings and the metrics of every
/// trial kept. The controller's learning carries over.
///
/// The trajectory's samples are tabulated at the first trial and reused by the next ones
/// (bitwise what evaluating them again would give); changing `trajectory`, `config.period`
/// or the arm between trials rebuilds the table.
#[derive(Debug, Clone)]
pub struct Learner<const N: usize, A, L, T> {
    /// The plant, the controller with everything it has learned, the trajectory and the
    /// trial settings.
    pub controller: Controller<N, A, L, T>,
    /// Metrics of every trial run so far, in order.
    pub history: Vec<TrialMetrics>,
    /// The trajectory tabulated for the trials (derived data: not saved).
    table: DesiredTable<T>,
}

impl<const N: usize, A, L, T> Learner<N, A, L, T>
where
    A: Arm<N>,
    L: FeedbackLaw<N, State = A::State> + Clone,
    T: Trajectory<N> + Clone + PartialEq,
{
    /// A learner that has run no trial yet.
    pub fn new(arm: A, controller: L, trajectory: T, config: TrialConfig) -> Self {
        Self::around(Controller::new(arm, controller, trajectory, config), Vec::new())
    }

    /// A learner around `controller` that has run the trials of `history`.
    pub fn around(controller: Controller<N, A, L, T>, history: Vec<TrialMetrics>) -> Self {
        Self { controller, history, table: DesiredTable::default() }
    }

    /// Trials run so far.
    pub fn trials_run(&self) -> usize {
        self.history.len()
    }

    /// Run one more trial, optionally logging it, and keep its metrics.
    pub fn run_trial(&mut self, log: Option<&mut TrialLog>) -> &TrialMetrics {
        let trial = self.history.len();
        let metrics = run_learning_trial(&mut self.controller, &mut self.table, trial, log, None);
        self.history.push(metrics);
        self.history.last().expect("just pushed")
    }

    /// [`run_trial`](Self::run_trial) with an interrupt hook (see [`run_trial_interruptible`]).
    /// A trial cut short is not kept: the controller goes back to what it was before the
    /// trial and the history is unchanged, so everything finished stays as it was and a run
    /// resumed later is the same as one never interrupted. Its metrics are returned with
    /// [`TrialStatus::Interrupted`].
    pub fn run_trial_interruptible(
        &mut self,
        log: Option<&mut TrialLog>,
        interrupt: &mut dyn FnMut() -> bool,
    ) -> TrialMetrics {
        let trial = self.history.len();
        let metrics = run_learning_trial(&mut self.controller, &mut self.table, trial, log, Some(interrupt));
        if !matches!(metrics.status, TrialStatus::Interrupted { .. }) {
            self.history.push(metrics.clone());
        }
        metrics
    }

    /// A log with room for one whole trial of this learner.
    pub fn new_log(&self) -> TrialLog {
        let c = &self.controller;
        TrialLog::with_tip_dims(N, c.arm.chain().tip_dims(), c.steps())
    }
}
