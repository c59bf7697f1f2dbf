//! Fitting the neuroadaptive controller's gains and cell sizes to the trajectory it is built
//! for (`docs/controllers.md`, "Gains for other trajectories").
//!
//! The paper's gains and cell sizes are made for its catching task: desired joint
//! accelerations below 1 rad/s², rates below 0.2 rad/s, angles within 3 rad. A faster move on
//! the same arm needs spring deflections `M θ̈_d / K` several times larger; with the paper's
//! feedback the first trial lags by centimetres, the robust terms' gains (the size of the
//! unlearned deflection, per unit `z1`) make the link loop faster than the motor loops it
//! commands, and the motor loops fall into a 10 Hz oscillation of hundreds of N·m that
//! diverges. The rule, with `s = max(1, v / v_ref)`, `v` the largest desired joint rate of
//! the trajectory and `v_ref` = [`REFERENCE_RATE`]:
//!
//! - the feedback gains Λ, G1, G2, G3 are multiplied by `s` (a trajectory followed with a lag
//!   `1/ω` is missed by `v/ω`: feedback `s` times faster keeps the error of a move `s` times
//!   faster);
//! - the cap `k1` of the first robust term is divided by `s` (so the link loop stays slower
//!   than the motor loops under it);
//! - on an arm whose joint springs are stiffer against their links than the paper's
//!   (`√(K_i/M_ii)` above [`REFERENCE_SPRING_RATE`]), G1_i is multiplied by
//!   `f_i = (M_ii/K_i)·ω_ref²` and `k1` by the smallest `f_i`, so the link loop keeps the
//!   paper's rate `G1·K/M` instead of outrunning the control period;
//! - where the coupled link loop of those gains, `λ_max(M⁻¹K·diag f)`, is faster than the
//!   paper's arm ever is ([`REFERENCE_MODE_RATE`]², its spring mode stretched out), every G1_i
//!   is scaled down by the same factor to it: light outer links couple into a faster loop than
//!   any `K_i/M_ii` says;
//! - off the catching task's references (`s > 1`, some `f_i < 1`, or the arm's fastest spring
//!   mode `λ_max(M⁻¹K)` past [`REFERENCE_MODE_RATE`]²), `k1` is at most
//!   [`robust_link_cap`], `1/(2·τ·λ_max)`: the link loop the first robust term closes at its
//!   steepest stays within half the bandwidth of the differences (scheme F's low-pass `τ`)
//!   that give stage 2 the rate of `x3*`, `λ_max` the arm's fastest spring mode;
//! - on such an arm the acceleration cells widen by `1/√(min_i f_i)`, the stiffest joint's
//!   spring rate over the reference: the accelerations it measures carry its vibration;
//! - each network's cell sizes are at least the trajectory's extent along that input: the
//!   angle range, the largest rate, the largest acceleration of any joint (so the index
//!   spans about as many cells as the catching task's does);
//! - under an actuator torque limit `L_i` (`NeuroadaptiveConfig::fitted_within`), on an arm
//!   whose fastest spring mode is past the paper arm's, Λ, G1, G2, G3 are multiplied by [`torque_limit_factor`], `min(1, min_i L_i / (2.5·u_i))` with `u_i`
//!   the trajectory's [`inversion_torque`]: the feedback's first-trial torque, which grows with
//!   its gains, stays near the limit instead of being clipped far past it.
//!
//! Every factor is exactly 1 (and every `max` keeps the written value) on the catching task,
//! so the paper's results keep every bit.

use serde::{Deserialize, Serialize};

use crate::trajectory::Trajectory;

/// The desired joint rate the written gains are made for, rad/s (the catching task peaks at
/// 0.15; the paper's rate cells are 0.2 wide).
pub const REFERENCE_RATE: f64 = 0.2;

/// The link-side spring rate `√(K_i/M_ii)` the written G1 and `k1` are made for, rad/s (the
/// paper's arm: 1.8–1.9 rad/s on either joint, in every configuration).
pub const REFERENCE_SPRING_RATE: f64 = 2.0;

/// The rate of the arm's fastest coupled link-side spring mode, `√λ_max(M⁻¹K)`, the written G1
/// is made for, rad/s: the paper's arm reaches λ_max = 15.1 (rad/s)² stretched out (1.9–3.9
/// rad/s over its configurations, 2.2–2.4 on the catching task). The fit keeps the link loop
/// `M⁻¹K·G1` at most this fast per unit G1 ([`link_loop_rate`]).
pub const REFERENCE_MODE_RATE: f64 = 4.0;

/// Most samples taken of a trajectory to measure it (longer trajectories are sampled at a
/// multiple of the control period).
const MAX_SAMPLES: usize = 1 << 20;

/// Whether the gains and cell sizes of a neuroadaptive config are used as written or fitted
/// to the trajectory the controller is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Fit {
    /// As written.
    #[default]
    AsWritten,
    /// Written for the paper's arm and catching task, fitted to the arm and the trajectory by
    /// the rule of `docs/controllers.md`: feedback gains × s and the first robust cap ÷ s,
    /// with `s = max(1, peak |θ̇_d| / 0.2 rad/s)`; G1 and the first cap also × `(M/K)·(2 rad/s)²`
    /// on joints stiffer than the paper's, G1 scaled down where the coupled link loop
    /// `M⁻¹K·G1` is faster per unit gain than the paper's arm's fastest spring mode (4 rad/s)²,
    /// and the first cap at most `1/(2·τ·λ_max)` off the catching task (`τ` the difference
    /// filter, `λ_max` the arm's fastest spring mode); cell sizes at least the trajectory's angle
    /// range, peak rate and peak acceleration; under a torque limit, on an arm whose fastest
    /// spring mode is past the paper arm's, the feedback gains also ×
    /// `min(1, L/(2.5·u_inv))`, `u_inv` the exact inversion's peak torque along the trajectory.
    /// The same values on the paper's arm and catching task.
    Trajectory,
}

/// How far and fast a trajectory moves: what the fit rule reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryExtent {
    /// Largest `max θ_d − min θ_d` of any joint, rad.
    pub range: f64,
    /// Largest `|θ̇_d|` of any joint, rad/s.
    pub peak_rate: f64,
    /// Largest `|θ̈_d|` of any joint, rad/s².
    pub peak_acceleration: f64,
}

impl TrajectoryExtent {
    /// Measured at the times the controller samples it: every control period `period` over
    /// the trajectory's duration (at most 2^20 samples, evenly spread).
    pub fn of<const N: usize, T: Trajectory<N>>(trajectory: &T, period: f64) -> Self {
        let duration = trajectory.duration();
        let periods = if period > 0.0 && duration.is_finite() { (duration / period).ceil().max(0.0) } else { 0.0 };
        let periods = if periods.is_finite() { periods as usize } else { 0 };
        let stride = periods.div_ceil(MAX_SAMPLES).max(1);
        let first = trajectory.sample(0.0);
        let (mut lo, mut hi) = (first.theta, first.theta);
        let (mut rate, mut acceleration) = (0.0f64, 0.0f64);
        for k in (0..=periods).step_by(stride) {
            let d = trajectory.sample(k as f64 * period);
            lo = lo.inf(&d.theta);
            hi = hi.sup(&d.theta);
            rate = rate.max(d.theta_dot.amax());
            acceleration = acceleration.max(d.theta_ddot.amax());
        }
        let range = (hi - lo).amax();
        Self { range, peak_rate: rate, peak_acceleration: acceleration }
    }

    /// The rule's factor `s = max(1, peak_rate / REFERENCE_RATE)` (1 for a non-finite
    /// extent).
    pub fn speed_factor(&self) -> f64 {
        let s = self.peak_rate / REFERENCE_RATE;
        if s.is_finite() {
            s.max(1.0)
        } else {
            1.0
        }
    }
}

/// The fastest link-side spring mode of `arm` at `theta` with the motors held: the largest
/// eigenvalue `λ_max` of `M(θ)⁻¹K`, (rad/s)² (the largest of `K^½M⁻¹K^½`, by power iteration;
/// coupling makes it exceed every `K_i/M_ii`: 15.1 against 3.75 on the paper's arm stretched
/// out). `None` for a singular or non-finite mass matrix.
pub fn spring_mode_rate_squared<const N: usize>(
    arm: &crate::plant::ElasticArm<N>,
    theta: &nalgebra::SVector<f64, N>,
) -> Option<f64> {
    link_loop_rate(arm, theta, &nalgebra::SVector::repeat(1.0))
}

/// The fastest mode of the link loop `M(θ) ż = −K·diag(g)·z` that a diagonal link gain `g`
/// (s) closes through the springs with the motors following: the largest eigenvalue of
/// `M⁻¹K·diag(g)`, 1/s (the largest of the symmetric `(Kg)^½M⁻¹(Kg)^½`, by power iteration);
/// with `g = 1` the arm's [`spring_mode_rate_squared`]. `None` for a singular or non-finite
/// mass matrix or a gain that is not positive.
pub fn link_loop_rate<const N: usize>(
    arm: &crate::plant::ElasticArm<N>,
    theta: &nalgebra::SVector<f64, N>,
    gain: &nalgebra::SVector<f64, N>,
) -> Option<f64> {
    if !gain.iter().all(|g| g.is_finite() && *g > 0.0) {
        return None;
    }
    let m_inv = arm.chain().mass_matrix(theta).try_inverse()?;
    let k_half =
        nalgebra::SMatrix::<f64, N, N>::from_diagonal(&arm.params().stiffness.component_mul(gain).map(f64::sqrt));
    let a = k_half * m_inv * k_half;
    let mut v = nalgebra::SVector::<f64, N>::from_fn(|i, _| 1.0 + 0.1 * i as f64);
    for _ in 0..1000 {
        let w = a * v;
        let norm = w.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        v = w / norm;
    }
    let rate = (a * v).dot(&v);
    (rate.is_finite() && rate > 0.0).then_some(rate)
}

/// The cap of the first robust term's gain `k1` off the catching task: `1 / (2·lag·λ_max)`,
/// so that the link loop the term closes at its steepest, `k1·λ_max` (`λ_max` of
/// [`spring_mode_rate_squared`]), stays within half the bandwidth `1/lag` of the differences
/// that give stage 2 the rate of `x3*` (scheme F's `difference_filter`, else the control
/// period). Past it the motor loops follow `x3*` late and the robust terms of stages 2 and 3
/// feed on the lag. Infinite where the mode rate is undefined.
pub fn robust_link_cap<const N: usize>(
    arm: &crate::plant::ElasticArm<N>,
    theta: &nalgebra::SVector<f64, N>,
    lag: f64,
) -> f64 {
    match spring_mode_rate_squared(arm, theta) {
        Some(rate) if lag > 0.0 => 1.0 / (2.0 * lag * rate),
        _ => f64::INFINITY,
    }
}

/// How many times the exact inversion's peak torque the fitted feedback may ask for in a first
/// trial before the actuator's torque limit clips it into instability: the fit scales Λ, G1,
/// G2, G3 down so that `FEEDBACK_TORQUE_MARGIN · peak |u_inv|` fits inside the limit
/// ([`torque_limit_factor`]). Measured on the three-link arm of 0.5, 0.4, 0.3 m: F's first trial,
/// unlimited, peaks at 2.3× the exact inversion's torque (4.6 against 2.0 N·m).
pub const FEEDBACK_TORQUE_MARGIN: f64 = 2.5;

/// Peak `|u|` per joint, N·m, of the exact inversion of `arm` along `trajectory`: the motor
/// torque `u = J·φ̈ + K(φ − θ)` with the motor angle `φ = θ + K⁻¹(M θ̈ + f)` (`f` the bias
/// forces; joint damping left out), `φ̈` by central second differences at the control period
/// (coarser for trajectories of more than 2^20 periods). What any controller that tracks the
/// trajectory closely must deliver. Zero for a trajectory of fewer than three samples; NaN
/// where the arm or trajectory gives non-finite values.
pub fn inversion_torque<const N: usize, T: Trajectory<N>>(
    arm: &crate::plant::ElasticArm<N>,
    trajectory: &T,
    period: f64,
) -> nalgebra::SVector<f64, N> {
    let duration = trajectory.duration();
    let periods = if period > 0.0 && duration.is_finite() { (duration / period).ceil().max(0.0) } else { 0.0 };
    let periods = if periods.is_finite() { periods as usize } else { 0 };
    let stride = periods.div_ceil(MAX_SAMPLES).max(1);
    let dt = period * stride as f64;
    let params = arm.params();
    let sample = |t: f64| {
        let d = trajectory.sample(t);
        let (m, f) = arm.chain().mass_and_bias(&d.theta, &d.theta_dot);
        let link = m * d.theta_ddot + f;
        (d.theta + link.component_div(&params.stiffness), link)
    };
    let mut peak = nalgebra::SVector::<f64, N>::zeros();
    let mut window: [Option<(nalgebra::SVector<f64, N>, nalgebra::SVector<f64, N>)>; 2] = [None, None];
    for k in (0..=periods).step_by(stride) {
        let (phi, link) = sample(k as f64 * period);
        if let [Some((phi0, _)), Some((phi1, link1))] = window {
            let phi_ddot = (phi - phi1 * 2.0 + phi0) / (dt * dt);
            let u = params.motor_inertias.component_mul(&phi_ddot) + link1;
            peak = peak.zip_map(&u, |p, u| if u.is_nan() || p.is_nan() { f64::NAN } else { p.max(u.abs()) });
        }
        window = [window[1], Some((phi, link))];
    }
    peak
}

/// The factor (at most 1) the fit multiplies the feedback gains Λ, G1, G2, G3 by under the
/// actuator's torque limit `torque_limit` (empty: none; one value: every joint; else one per
/// joint): `min_i L_i / (FEEDBACK_TORQUE_MARGIN · peak |u_inv,i|)` with `u_inv` of
/// [`inversion_torque`], 1 where that is above 1, where there is no limit, or where the
/// inversion torque is zero or not finite. The feedback's torque in a first trial grows with
/// its gains; clipped far past the limit, the motor loops under the link loop lose their
/// authority and the arm's spring modes run away.
pub fn torque_limit_factor<const N: usize, T: Trajectory<N>>(
    arm: &crate::plant::ElasticArm<N>,
    trajectory: &T,
    period: f64,
    torque_limit: &[f64],
) -> f64 {
    if torque_limit.is_empty() || !(torque_limit.len() == 1 || torque_limit.len() == N) {
        return 1.0;
    }
    let need = inversion_torque(arm, trajectory, period);
    let limit = crate::trial::per_joint_limits::<N>(torque_limit);
    let ratios = limit.zip_map(&need, |l, u| l / (FEEDBACK_TORQUE_MARGIN * u));
    ratios.iter().filter(|r| r.is_finite() && **r > 0.0).fold(1.0, |factor, &r| factor.min(r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{NeuroadaptiveConfig, Scheme};
    use crate::plant::{ElasticArm, ElasticArmConfig};
    use crate::trajectory::{CatchingTask, PointToPoint, PointToPointConfig};
    use nalgebra::Vector2;

    fn one_second_move() -> PointToPoint<2> {
        PointToPoint::new(PointToPointConfig {
            start: Vector2::new(-0.93, 1.85),
            goal: Vector2::new(-0.43, 1.85),
            move_time: 1.0,
            ..Default::default()
        })
        .unwrap()
    }

    /// The catching task lies inside the references, so every preset fits it to itself: a
    /// rule that moved any value there would change the paper's results and fails here.
    #[test]
    fn the_catching_task_keeps_every_written_value() {
        let task = CatchingTask::paper();
        let arm = ElasticArm::paper();
        assert_eq!(crate::controller::spring_factors(&arm, &task.sample(0.0).theta), Vector2::repeat(1.0));
        let extent = TrajectoryExtent::of(&task, 1e-3);
        assert!(extent.peak_rate < REFERENCE_RATE, "{extent:?}");
        assert!(extent.peak_rate > 0.1, "{extent:?}");
        assert!(extent.peak_acceleration < 1.0 && extent.range < 3.0, "{extent:?}");
        assert_eq!(extent.speed_factor(), 1.0);
        for scheme in Scheme::ALL {
            let config = NeuroadaptiveConfig::<2>::paper(scheme);
            let fitted = config.fitted(&arm, &task, 1e-3);
            assert_eq!(fitted, NeuroadaptiveConfig { fit: Fit::AsWritten, ..config }, "{scheme:?}");
        }
    }

    /// The 1 s move of joint 1 by 0.5 rad peaks at 0.5·2.1875 rad/s and 0.5·7.513 rad/s² (the
    /// septic blend): F's gains scale by 5.47, its first robust cap shrinks by it, and its
    /// cells cover the move.
    #[test]
    fn a_fast_move_scales_gains_and_cells() {
        let task = one_second_move();
        let arm = ElasticArm::paper();
        let extent = TrajectoryExtent::of(&task, 1e-3);
        assert!((extent.peak_acceleration - 0.5 * 7.5132).abs() < 1e-3, "{extent:?}");
        assert!((extent.peak_rate - 0.5 * 2.1875).abs() < 1e-3, "{extent:?}");
        assert!((extent.range - 0.5).abs() < 1e-12, "{extent:?}");
        let s = extent.speed_factor();
        assert_eq!(s, extent.peak_rate / REFERENCE_RATE);
        let config = NeuroadaptiveConfig::<2>::paper(Scheme::F);
        let fitted = config.fitted(&arm, &task, 1e-3);
        assert_eq!(fitted.lambda, config.lambda * s);
        assert_eq!(fitted.g1, config.g1 * s);
        assert_eq!(fitted.g2, config.g2 * s);
        assert_eq!(fitted.g3, config.g3 * s);
        // k1 ÷ s = 18.3 s is past the cap 1/(2·0.01 s·λ_max) = 10.3 s of the folded arm's
        // fastest spring mode (λ_max = 4.86 (rad/s)²): the cap binds.
        let cap = robust_link_cap(&arm, &task.sample(0.0).theta, config.difference_filter);
        assert!((cap - 10.3).abs() < 0.1, "{cap}");
        assert_eq!(fitted.robust_gain_limit[0], (config.robust_gain_limit[0] / s).min(cap));
        assert_eq!(fitted.robust_gain_limit[0], cap);
        assert_eq!(fitted.robust_gain_limit[1..], config.robust_gain_limit[1..]);
        for net in &fitted.networks {
            assert_eq!(
                (net.cell_theta, net.cell_rate, net.cell_accel),
                (3.0, extent.peak_rate, extent.peak_acceleration)
            );
        }
        assert_eq!(fitted.fit, Fit::AsWritten);
        assert_eq!(fitted.fitted(&arm, &task, 1e-3), fitted, "fitting twice changes nothing");
        // The paper's schemes keep their published gains unless asked.
        let e = NeuroadaptiveConfig::<2>::paper(Scheme::E);
        assert_eq!(e.fitted(&arm, &task, 1e-3), e);
    }

    /// The paper's arm stretched out (θ = 0) moving both joints 0.3 rad in 2 s: coupling puts
    /// its fastest spring mode at λ_max = 15.1 (rad/s)², four times the largest K_i/M_ii, and
    /// k1 is capped at 1/(2·0.01 s·λ_max) = 3.3 s (the speed rule alone gives 61 s, with
    /// which F diverges in trial 1).
    #[test]
    fn a_stretched_arm_caps_the_first_robust_gain_by_its_spring_mode() {
        let arm = ElasticArm::paper();
        let task = PointToPoint::new(PointToPointConfig {
            start: Vector2::zeros(),
            goal: Vector2::repeat(0.3),
            move_time: 2.0,
            hold_time: 1.0,
            ..Default::default()
        })
        .unwrap();
        let rate = spring_mode_rate_squared(&arm, &Vector2::zeros()).unwrap();
        let m = arm.chain().mass_matrix(&Vector2::zeros());
        let diagonal = (0..2).map(|i| arm.params().stiffness[i] / m[(i, i)]).fold(0.0, f64::max);
        assert!((rate - 15.13).abs() < 0.01 && rate > 4.0 * diagonal * 0.99, "{rate} {diagonal}");
        // The largest eigenvalue: M⁻¹K − λ_max has a zero determinant.
        let k = nalgebra::Matrix2::from_diagonal(&arm.params().stiffness);
        let det = (m.try_inverse().unwrap() * k - nalgebra::Matrix2::identity() * rate).determinant();
        assert!(det.abs() < 1e-9 * rate * rate, "{det}");
        let config = NeuroadaptiveConfig::<2>::paper(Scheme::F);
        let fitted = config.fitted(&arm, &task, 1e-3);
        let cap = 1.0 / (2.0 * config.difference_filter * rate);
        assert!((fitted.robust_gain_limit[0] - cap).abs() < 1e-12 * cap);
        assert!(fitted.robust_gain_limit[0] < config.robust_gain_limit[0] / task_speed(&task) / 10.0);
    }

    fn task_speed<T: Trajectory<2>>(task: &T) -> f64 {
        TrajectoryExtent::of(task, 1e-3).speed_factor()
    }

    /// A stiffer arm: springs 1000× the paper's make G1 and k1 shrink by M/K·(2 rad/s)², so
    /// the link loop's rate G1·K/M stays what it was, and widen the acceleration cells by the
    /// spring rate's ratio; a softer arm keeps them.
    #[test]
    fn stiff_springs_scale_the_link_gain_down() {
        let task = CatchingTask::paper();
        let theta = task.sample(0.0).theta;
        let paper = ElasticArm::paper();
        let stiff =
            ElasticArm::new(ElasticArmConfig { stiffness: paper.params().stiffness * 1e3, ..*paper.params() }).unwrap();
        let soft =
            ElasticArm::new(ElasticArmConfig { stiffness: paper.params().stiffness * 0.5, ..*paper.params() }).unwrap();
        let config = NeuroadaptiveConfig::<2>::paper(Scheme::F);
        let fitted = config.fitted(&stiff, &task, 1e-3);
        let m = stiff.chain().mass_matrix(&theta);
        for i in 0..2 {
            let expected = m[(i, i)] / stiff.params().stiffness[i] * REFERENCE_SPRING_RATE * REFERENCE_SPRING_RATE;
            assert!(expected < 1e-2);
            assert_eq!(fitted.g1[i], config.g1[i] * expected);
            // The link loop's rate is the paper's arm's.
            let rate = fitted.g1[i] * stiff.params().stiffness[i] / m[(i, i)];
            assert!((rate - config.g1[i] * REFERENCE_SPRING_RATE.powi(2)).abs() < 1e-9 * rate, "{rate}");
        }
        let smallest = crate::controller::spring_factors(&stiff, &theta).min();
        let cap = robust_link_cap(&stiff, &theta, config.difference_filter);
        assert_eq!(fitted.robust_gain_limit[0], (config.robust_gain_limit[0] * smallest).min(cap));
        assert_eq!((fitted.g2, fitted.g3), (config.g2, config.g3));
        for net in &fitted.networks {
            assert_eq!(net.cell_accel, config.networks[0].cell_accel / smallest.sqrt());
            assert!(net.cell_accel > 10.0);
        }
        assert_eq!(config.fitted(&soft, &task, 1e-3), NeuroadaptiveConfig { fit: Fit::AsWritten, ..config });
    }

    /// The exact inversion's torque: holding still it is the gravity torque; on the
    /// three-joints example's move 2.0 N·m on joint 1, which its ±1.5 N·m limit turns into a
    /// gain factor of 1.5 / (2.5 · 1.99) = 0.30 on Λ, G1, G2, G3; no limit, a limit with room, or
    /// the catching task leave every fitted value as it was.
    #[test]
    fn the_torque_limit_scales_the_feedback_by_the_inversion_torque() {
        use crate::plant::LinkConfig;
        let rod = ElasticArm::new(ElasticArmConfig::<1> {
            links: LinkConfig {
                link_masses: nalgebra::Vector1::new(1.0),
                tip_masses: nalgebra::Vector1::new(0.0),
                lengths: nalgebra::Vector1::new(1.0),
                gravity: 9.81,
            },
            motor_inertias: nalgebra::Vector1::new(0.5),
            stiffness: nalgebra::Vector1::new(100.0),
            damping: nalgebra::Vector1::zeros(),
            spatial: None,
        })
        .unwrap();
        let at = nalgebra::Vector1::new(0.4);
        let hold = PointToPoint::new(PointToPointConfig { start: at, goal: at, move_time: 1.0, ..Default::default() })
            .unwrap();
        let need = inversion_torque(&rod, &hold, 1e-3)[0];
        let gravity = rod.chain().gravity_torque(&at)[0].abs();
        assert!(gravity > 1.0 && (need - gravity).abs() < 1e-9 * gravity, "{need} {gravity}");
        let arm = ElasticArm::new(ElasticArmConfig::<3> {
            links: LinkConfig { lengths: nalgebra::Vector3::new(0.5, 0.4, 0.3), ..Default::default() },
            ..Default::default()
        })
        .unwrap();
        let task = PointToPoint::new(PointToPointConfig {
            start: nalgebra::Vector3::new(-0.3, 0.6, 0.4),
            goal: nalgebra::Vector3::new(0.0, 0.4, 0.6),
            move_time: 2.0,
            hold_time: 1.0,
            ..Default::default()
        })
        .unwrap();
        let need = inversion_torque(&arm, &task, 1e-3);
        assert!((need[0] - 1.99).abs() < 0.01 && need[0] > need[1] && need[1] > need[2], "{need:?}");
        let factor = torque_limit_factor(&arm, &task, 1e-3, &[1.5]);
        assert!((factor - 1.5 / (FEEDBACK_TORQUE_MARGIN * need[0])).abs() < 1e-15, "{factor}");
        assert!((factor - 0.30).abs() < 0.005, "{factor}");
        let config = NeuroadaptiveConfig::<3>::paper(Scheme::F);
        let free = config.fitted(&arm, &task, 1e-3);
        let limited = config.fitted_within(&arm, &task, 1e-3, &[1.5]);
        assert_eq!(limited.lambda, free.lambda * factor);
        assert_eq!(limited.g1, free.g1 * factor);
        assert_eq!(limited.g2, free.g2 * factor);
        assert_eq!(limited.g3, free.g3 * factor);
        assert_eq!(limited.robust_gain_limit, free.robust_gain_limit);
        assert_eq!(limited.networks, free.networks);
        assert_eq!(torque_limit_factor(&arm, &task, 1e-3, &[]), 1.0);
        assert_eq!(config.fitted_within(&arm, &task, 1e-3, &[50.0, 50.0, 50.0]), free);
        // The paper's arm (spring modes below the reference) keeps its fitted values under a
        // limit, though 40 N·m is below 2.5 times the catching task's inversion torque.
        let catching = CatchingTask::paper();
        let paper = NeuroadaptiveConfig::<2>::paper(Scheme::F);
        assert!(torque_limit_factor(&ElasticArm::paper(), &catching, 1e-3, &[40.0]) < 1.0);
        assert_eq!(
            paper.fitted_within(&ElasticArm::paper(), &catching, 1e-3, &[40.0]),
            paper.fitted(&ElasticArm::paper(), &catching, 1e-3)
        );
    }

    /// G1 keeps the coupled link loop at the paper arm's fastest spring mode: the paper's arm
    /// never reaches it (factor exactly 1 in every configuration), the three-link arm of 0.5,
    /// 0.4, 0.3 m has its per-joint factors scaled so that λ_max(M⁻¹K·G1/g1) is 16 (rad/s)².
    #[test]
    fn the_link_gain_keeps_the_coupled_spring_mode_of_the_paper_arm() {
        use crate::controller::{link_gain_factors, spring_factors};
        use crate::plant::LinkConfig;
        let paper = ElasticArm::paper();
        for k in 0..=72 {
            let theta = Vector2::new(0.3, -std::f64::consts::PI + k as f64 * std::f64::consts::PI / 36.0);
            let f = spring_factors(&paper, &theta);
            assert_eq!(link_gain_factors(&paper, &theta, &f), f);
            assert!(spring_mode_rate_squared(&paper, &theta).unwrap() < REFERENCE_MODE_RATE.powi(2));
        }
        let arm = ElasticArm::new(ElasticArmConfig::<3> {
            links: LinkConfig { lengths: nalgebra::Vector3::new(0.5, 0.4, 0.3), ..Default::default() },
            ..Default::default()
        })
        .unwrap();
        let theta = nalgebra::Vector3::new(0.0, 0.5, 0.3);
        let f = spring_factors(&arm, &theta);
        let before = link_loop_rate(&arm, &theta, &f).unwrap();
        assert!((before - 57.8).abs() < 0.1, "{before}");
        let g = link_gain_factors(&arm, &theta, &f);
        let after = link_loop_rate(&arm, &theta, &g).unwrap();
        assert!((after - 16.0).abs() < 1e-9, "{after}");
        assert!((g / g[0] - f / f[0]).amax() < 1e-15, "a common factor: {g:?} {f:?}");
    }
}
