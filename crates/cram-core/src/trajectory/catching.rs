//! The paper's catching task (Section 5, Fig. 5), as reconstructed in `docs/experiment.md`.
//!
//! Three phases:
//! 1. **Cartesian** `0 ≤ t < t_s`: the tip moves along +y at `x = start.x`. Its speed rises from
//!    0 to `speed` with the quintic blend `ẏ = v·s(t/T)`, `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`, over the
//!    ramp time `T`, so `y = y0 + vT(2.5τ⁴ − 3τ⁵ + τ⁶)` during the ramp and
//!    `y = y0 + v(t − T/2)` after it. The joint trajectory is the closed-form inverse
//!    kinematics of the two-link arm, and its derivatives are exact: with `q = (θ1, θ1 + θ2)`
//!    the absolute link angles, `e_i = (cos q_i, sin q_i)`, `n_i = (−sin q_i, cos q_i)` and the
//!    tip Jacobian `J = [l1 n1 + l2 n2, l2 n2]`,
//!    - `J θ̇ = ṗ`,
//!    - `J θ̈ = p̈ + Σ l_i q̇_i² e_i` (i.e. `θ̈ = J⁻¹(p̈ − J̇θ̇)`),
//!    - `J θ⃛ = p⃛ + Σ l_i (3 q̇_i q̈_i e_i + q̇_i³ n_i)` (`θ⃛ = J⁻¹(p⃛ − J̈θ̇ − 2J̇θ̈)`).
//! 2. **Stop** `t_s ≤ t < t_s + stop_time`, commanded in joint coordinates when `y` reaches
//!    `stop_y`: each joint follows the degree-6 polynomial in time with that joint's position,
//!    rate, acceleration and (analytic) jerk at `t_s`, ending with zero rate, acceleration and
//!    jerk. The end position is free.
//! 3. **Hold** for `hold_time` at the stop's end position.
//!
//! The trajectory is C³ in t everywhere (the Cartesian blend has zero acceleration and jerk at
//! both ends of the ramp, and the stop matches the jerk at `t_s`), which model-based
//! backstepping needs: it differentiates the virtual controls, built from `θ̈_d`, once more.
//! Before `t = 0` it holds the start at rest, after the end the rest position.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::poly::{eval3, stop_poly, QUINTIC_INTEGRAL};
use super::{Desired, Trajectory, TrajectoryError};
use crate::validate;

/// Parameters of the catching task. `Default` is the paper's task (`docs/experiment.md`). In a config
/// file every field may be omitted (it takes the default); unknown fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CatchingTaskConfig {
    /// Tip position at rest at `t = 0`, `(x, y)` in m; the path runs along +y at this x.
    pub start: [f64; 2],
    /// Tip speed along +y after the ramp, m/s (the object's speed, 15 cm/s).
    pub speed: f64,
    /// Duration of the quintic speed ramp from rest to `speed`, s.
    pub ramp_time: f64,
    /// Tip height `y` at which the stop is commanded, m (absolute, not relative to `start`).
    pub stop_y: f64,
    /// Duration of the joint-space stop, s.
    pub stop_time: f64,
    /// Duration of the final hold at rest (residual vibration shows here), s.
    pub hold_time: f64,
    /// Link lengths `(l1, l2)` of the arm whose inverse kinematics define θ_d, m.
    pub lengths: [f64; 2],
    /// Elbow branch of the inverse kinematics: `true` takes θ2 > 0 (the paper's start
    /// θ(0) ≈ (−0.9273, 1.8546) rad), `false` takes θ2 < 0.
    pub elbow_up: bool,
}

impl Default for CatchingTaskConfig {
    fn default() -> Self {
        Self {
            start: [1.2, 0.0],
            speed: 0.15,
            ramp_time: 0.5,
            stop_y: 0.75,
            stop_time: 0.3,
            hold_time: 2.0,
            lengths: [1.0, 1.0],
            elbow_up: true,
        }
    }
}

impl CatchingTaskConfig {
    /// Reject parameters that give no valid task, naming the field: non-finite values,
    /// non-positive speed, times or lengths, a negative hold, a stop inside the speed ramp, or
    /// a Cartesian path that leaves the open annulus `|l1 − l2| < r < l1 + l2` where the arm's
    /// Jacobian is non-singular.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        validate::finite("start", self.start[0])?;
        validate::finite("start", self.start[1])?;
        // Durations below 1 ms make the blend polynomials overflow; above 10⁵ s a trial cannot run.
        validate::within("speed", self.speed, 1e-6, 1e3)?;
        validate::within("ramp_time", self.ramp_time, 1e-3, 1e5)?;
        validate::finite("stop_y", self.stop_y)?;
        validate::within("stop_time", self.stop_time, 1e-3, 1e5)?;
        validate::within("hold_time", self.hold_time, 0.0, 1e5)?;
        validate::positive("lengths", self.lengths[0])?;
        validate::positive("lengths", self.lengths[1])?;

        let ramp_end_y = self.start[1] + 0.5 * self.speed * self.ramp_time;
        if self.stop_y <= ramp_end_y {
            return Err(TrajectoryError::StopInRamp { stop_y: self.stop_y, ramp_end_y });
        }

        // r² = x² + y² is convex in y along the path y ∈ [y0, stop_y]: the largest radius is at
        // an end, the smallest at y = 0 if the path crosses it, else at an end.
        let [x, y0] = self.start;
        let [l1, l2] = self.lengths;
        let (min, max) = ((l1 - l2).abs(), l1 + l2);
        let check = |field: &'static str, y: f64| {
            let radius = x.hypot(y);
            if radius > min && radius < max {
                Ok(())
            } else {
                Err(TrajectoryError::Unreachable { field, y, radius, min, max })
            }
        };
        check("start", y0)?;
        check("stop_y", self.stop_y)?;
        if y0 < 0.0 && 0.0 < self.stop_y {
            check("start", 0.0)?;
        }
        Ok(())
    }

    /// Time at which the tip reaches `stop_y` (after the ramp): `T/2 + (stop_y − y0)/v`, s.
    pub fn stop_start(&self) -> f64 {
        0.5 * self.ramp_time + (self.stop_y - self.start[1]) / self.speed
    }
}

/// The catching task, built from validated parameters. Implements [`Trajectory<2>`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatchingTask {
    params: CatchingTaskConfig,
    /// `t_s`, when the stop is commanded.
    stop_start: f64,
    /// Per joint, the stop polynomial's coefficients in `σ = t − t_s`, s.
    stop: [[f64; 7]; 2],
    /// θ(0).
    initial: Vector2<f64>,
    /// θ at the end of the stop, held after it.
    rest: Vector2<f64>,
}

impl Default for CatchingTask {
    /// The paper's task, [`CatchingTask::paper`].
    fn default() -> Self {
        Self::paper()
    }
}

impl CatchingTask {
    /// Validate the parameters and precompute the stop polynomials.
    pub fn new(params: CatchingTaskConfig) -> Result<Self, TrajectoryError> {
        params.validate()?;
        let stop_start = params.stop_start();
        let mut task =
            Self { params, stop_start, stop: [[0.0; 7]; 2], initial: Vector2::zeros(), rest: Vector2::zeros() };
        task.initial = task.cartesian_jet(0.0)[0];
        let [p, v, a, j] = task.cartesian_jet(stop_start);
        for i in 0..2 {
            task.stop[i] = stop_poly(p[i], v[i], a[i], j[i], params.stop_time);
        }
        task.rest = task.stop_jet(params.stop_time)[0];
        Ok(task)
    }

    /// The paper's catching task (`docs/experiment.md`).
    pub fn paper() -> Self {
        Self::new(CatchingTaskConfig::default()).expect("the paper's catching task is valid")
    }

    /// The parameters.
    pub fn params(&self) -> &CatchingTaskConfig {
        &self.params
    }

    /// `t_s`: end of the Cartesian phase, when `y` reaches `stop_y` and the joint-space stop
    /// begins, s (5.25 s for the paper's task).
    pub fn stop_start(&self) -> f64 {
        self.stop_start
    }

    /// End of the speed ramp, s.
    pub fn ramp_end(&self) -> f64 {
        self.params.ramp_time
    }

    /// Desired joint angles at `t = 0`, rad.
    pub fn initial_theta(&self) -> Vector2<f64> {
        self.initial
    }

    /// Desired joint angles at rest after the stop, rad.
    pub fn rest_theta(&self) -> Vector2<f64> {
        self.rest
    }

    /// Desired tip position at `t`, by forward kinematics of θ_d(t), m. During the Cartesian
    /// phase this is the planned straight path; during the stop it leaves it slightly.
    pub fn tip_path(&self, t: f64) -> Vector2<f64> {
        self.forward_kinematics(&self.sample(t).theta)
    }

    /// Desired tip velocity `J(θ_d) θ̇_d` at `t`, m/s.
    pub fn tip_velocity(&self, t: f64) -> Vector2<f64> {
        let d = self.sample(t);
        self.jacobian(&d.theta) * d.theta_dot
    }

    /// Desired joint jerk `θ⃛_d` at `t`, rad/s³ (analytic, continuous everywhere).
    pub fn jerk(&self, t: f64) -> Vector2<f64> {
        self.jet(t)[3]
    }

    /// Tip position `(l1 cos q1 + l2 cos q2, l1 sin q1 + l2 sin q2)`, `q = (θ1, θ1 + θ2)`.
    pub fn forward_kinematics(&self, theta: &Vector2<f64>) -> Vector2<f64> {
        let [l1, l2] = self.params.lengths;
        let (q1, q2) = (theta[0], theta[0] + theta[1]);
        Vector2::new(l1 * q1.cos() + l2 * q2.cos(), l1 * q1.sin() + l2 * q2.sin())
    }

    /// Tip Jacobian `∂p/∂θ`.
    pub fn jacobian(&self, theta: &Vector2<f64>) -> nalgebra::Matrix2<f64> {
        let [l1, l2] = self.params.lengths;
        let (q1, q2) = (theta[0], theta[0] + theta[1]);
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        nalgebra::Matrix2::new(-l1 * s1 - l2 * s2, -l2 * s2, l1 * c1 + l2 * c2, l2 * c2)
    }

    /// Closed-form inverse kinematics on the configured elbow branch. The base angle of `p` is
    /// taken continuous along the path (in `(−π/2, π/2]` for `x ≥ 0`, in `(π/2, 3π/2)` for
    /// `x < 0`), so the path never wraps.
    fn inverse_kinematics(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let [l1, l2] = self.params.lengths;
        let c2 = ((p.norm_squared() - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
        let theta2 = if self.params.elbow_up { c2.acos() } else { -c2.acos() };
        let base = if p.x >= 0.0 { p.y.atan2(p.x) } else { (-p.y).atan2(-p.x) + std::f64::consts::PI };
        let theta1 = base - (l2 * theta2.sin()).atan2(l1 + l2 * theta2.cos());
        Vector2::new(theta1, theta2)
    }

    /// Tip position and its first three time derivatives on the planned Cartesian path,
    /// `t` clamped to `≥ 0`.
    fn tip_jet(&self, t: f64) -> [Vector2<f64>; 4] {
        let p = &self.params;
        let (v, ramp) = (p.speed, p.ramp_time);
        let t = t.max(0.0);
        let (y, yd, ydd, yddd) = if t < ramp {
            let [s0, s1, s2, s3] = eval3(&QUINTIC_INTEGRAL, t / ramp);
            (p.start[1] + v * ramp * s0, v * s1, v * s2 / ramp, v * s3 / (ramp * ramp))
        } else {
            (p.start[1] + v * (t - 0.5 * ramp), v, 0.0, 0.0)
        };
        [Vector2::new(p.start[0], y), Vector2::new(0.0, yd), Vector2::new(0.0, ydd), Vector2::new(0.0, yddd)]
    }

    /// `(θ, θ̇, θ̈, θ⃛)` of the Cartesian phase, exact (see the module doc).
    fn cartesian_jet(&self, t: f64) -> [Vector2<f64>; 4] {
        let [p, pd, pdd, pddd] = self.tip_jet(t);
        let theta = self.inverse_kinematics(&p);
        let [l1, l2] = self.params.lengths;
        let (q1, q2) = (theta[0], theta[0] + theta[1]);
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        let (e1, e2) = (Vector2::new(c1, s1), Vector2::new(c2, s2));
        let (n1, n2) = (Vector2::new(-s1, c1), Vector2::new(-s2, c2));
        // J = [a, b]; det J = l1 l2 sin θ2, non-zero on a validated path.
        let a = l1 * n1 + l2 * n2;
        let b = l2 * n2;
        let det = a.x * b.y - a.y * b.x;
        let solve = |r: Vector2<f64>| Vector2::new(b.y * r.x - b.x * r.y, a.x * r.y - a.y * r.x) / det;

        let theta_dot = solve(pd);
        let (w1, w2) = (theta_dot[0], theta_dot[0] + theta_dot[1]);
        let theta_ddot = solve(pdd + l1 * w1 * w1 * e1 + l2 * w2 * w2 * e2);
        let (a1, a2) = (theta_ddot[0], theta_ddot[0] + theta_ddot[1]);
        let jerk =
            solve(pddd + l1 * (3.0 * w1 * a1 * e1 + w1 * w1 * w1 * n1) + l2 * (3.0 * w2 * a2 * e2 + w2 * w2 * w2 * n2));
        [theta, theta_dot, theta_ddot, jerk]
    }

    /// `(θ, θ̇, θ̈, θ⃛)` of the stop, `sigma = t − t_s`.
    fn stop_jet(&self, sigma: f64) -> [Vector2<f64>; 4] {
        let [a, b] = [eval3(&self.stop[0], sigma), eval3(&self.stop[1], sigma)];
        [0, 1, 2, 3].map(|k| Vector2::new(a[k], b[k]))
    }

    /// `(θ, θ̇, θ̈, θ⃛)` at any `t`.
    fn jet(&self, t: f64) -> [Vector2<f64>; 4] {
        if t < self.stop_start {
            self.cartesian_jet(t)
        } else if t < self.stop_start + self.params.stop_time {
            self.stop_jet(t - self.stop_start)
        } else {
            [self.rest, Vector2::zeros(), Vector2::zeros(), Vector2::zeros()]
        }
    }
}

impl Trajectory<2> for CatchingTask {
    /// `t_s + stop_time + hold_time` (≈ 7.55 s for the paper's task).
    fn duration(&self) -> f64 {
        self.stop_start + self.params.stop_time + self.params.hold_time
    }

    #[inline]
    fn sample(&self, t: f64) -> Desired<2> {
        let [theta, theta_dot, theta_ddot, _] = self.jet(t);
        Desired { theta, theta_dot, theta_ddot }
    }

    /// End of the stop, `t_s + stop_time`.
    fn hold_start(&self) -> Option<f64> {
        Some(self.stop_start + self.params.stop_time)
    }

    /// `t_s`, when the tip reaches `stop_y`: the catch.
    fn stop_command(&self) -> Option<f64> {
        Some(self.stop_start)
    }
}
