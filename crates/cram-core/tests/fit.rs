//! Scheme F on a trajectory its written gains were not made for: the paper's arm moving
//! joint 1 by 0.5 rad in 1 s (7× the catching task's peak rate). With the gains and cells
//! fitted to the trajectory (F's default) it tracks to a few millimetres; as written it
//! diverges in the first trial.

use cram_core::controller::{Fit, Neuroadaptive, NeuroadaptiveConfig, Scheme};
use cram_core::experiment::{ControllerConfig, ExperimentConfig};
use cram_core::plant::{ElasticArm, ElasticArmConfig, LinkConfig};
use cram_core::trajectory::{PointToPoint, PointToPointConfig, TrajectoryConfig};
use cram_core::trial::{Learner, TrialConfig, TrialStatus};
use nalgebra::{SVector, Vector2, Vector3, Vector6};

fn one_second_move(fit: Fit) -> ExperimentConfig {
    let mut config = ExperimentConfig::preset("F").unwrap();
    config.trajectory = TrajectoryConfig::PointToPoint(PointToPointConfig {
        start: Vector2::new(-0.93, 1.85),
        goal: Vector2::new(-0.43, 1.85),
        move_time: 1.0,
        ..Default::default()
    });
    match &mut config.controller {
        ControllerConfig::Neuroadaptive(c) => c.fit = fit,
        _ => unreachable!(),
    }
    config
}

#[test]
fn scheme_f_fitted_to_a_fast_move_tracks_it() {
    let mut learner = one_second_move(Fit::Trajectory).build().unwrap();
    for _ in 0..3 {
        let m = learner.run_trial(None);
        assert_eq!(m.status, TrialStatus::Completed, "{:?}", m.status);
        assert!(m.rms_tip_error < 5e-3, "{}", m.rms_tip_error);
    }
}

#[test]
fn scheme_f_as_written_diverges_on_a_fast_move() {
    let mut learner = one_second_move(Fit::AsWritten).build().unwrap();
    let m = learner.run_trial(None);
    assert!(matches!(m.status, TrialStatus::Diverged { .. }), "{:?}", m.status);
}

/// The paper's arm stretched out (θ = 0, where coupling makes its fastest spring mode four
/// times the diagonal's), both joints 0.3 rad in 2 s and a 1 s hold: with the speed rule alone
/// (k1 = 61 s) F diverged in trial 1 (t = 1.30 s here, 0.96 s without joint damping), a motor
/// running past 50 rad/s while the link error was mrad; with k1 capped by the spring mode it
/// completes and keeps its torque
/// increments below 1 N·m a period.
#[test]
fn scheme_f_fitted_to_the_stretched_arm_completes() {
    let mut config = ExperimentConfig::preset("F").unwrap();
    config.trajectory = TrajectoryConfig::PointToPoint(PointToPointConfig {
        start: Vector2::zeros(),
        goal: Vector2::repeat(0.3),
        move_time: 2.0,
        hold_time: 1.0,
        ..Default::default()
    });
    let mut learner = config.build().unwrap();
    for _ in 0..3 {
        let m = learner.run_trial(None);
        assert_eq!(m.status, TrialStatus::Completed, "{:?}", m.status);
        assert!(m.rms_torque_increment < 1.0, "{}", m.rms_torque_increment);
    }
}

/// Scheme F fitted to an N-joint planar chain and a point-to-point move, with its fitted
/// defaults as a Rust user builds them; asserts every trial completes and the last one's RMS
/// tip error is below the first's.
fn fitted_f_completes_and_learns<const N: usize>(
    arm: ElasticArm<N>,
    start: SVector<f64, N>,
    goal: SVector<f64, N>,
    move_time: f64,
    trials: usize,
) -> Vec<f64> {
    let trajectory =
        PointToPoint::new(PointToPointConfig { start, goal, move_time, hold_time: 0.5, ..Default::default() }).unwrap();
    let config = NeuroadaptiveConfig::<N>::paper(Scheme::F).fitted(&arm, &trajectory, 1e-3);
    let controller = Neuroadaptive::new(config).unwrap();
    let mut learner = Learner::new(arm, controller, trajectory, TrialConfig::default());
    let mut errors = Vec::new();
    for _ in 0..trials {
        let m = learner.run_trial(None);
        assert_eq!(m.status, TrialStatus::Completed, "{:?}", m.status);
        errors.push(m.rms_tip_error);
    }
    assert!(errors[trials - 1] < errors[0], "{errors:?}");
    errors
}

/// The three-link arm of `docs/arms.md` (links of 0.5, 0.4, 0.3 m, the rest the paper's link 2)
/// moving from (0, 0.5, 0.3) to (0.2, 0.4, 0.5) in 2 s. Its light outer links couple into a
/// link loop faster than any joint's own `K_i/M_ii` says (λ_max(M⁻¹K·diag f) = 58 (rad/s)²
/// against 4 (rad/s)² on the diagonal): with G1 fitted per joint only, F ran its link loop at
/// 190 /s and diverged at t = 1.061 s of trial 1 (joint rate past 50 rad/s, torques of ~970 N·m
/// on a move the exact model makes with 1.5 N·m); G1 scaled to the paper arm's fastest spring
/// mode, it completes.
#[test]
fn scheme_f_fitted_to_the_docs_three_link_arm_completes() {
    let arm = ElasticArm::new(ElasticArmConfig::<3> {
        links: LinkConfig { lengths: Vector3::new(0.5, 0.4, 0.3), ..Default::default() },
        ..Default::default()
    })
    .unwrap();
    fitted_f_completes_and_learns(arm, Vector3::new(0.0, 0.5, 0.3), Vector3::new(0.2, 0.4, 0.5), 2.0, 3);
}

/// The default three- and six-link arms (extra links copy the paper's link 2) moving every joint
/// from 0.3 rad by 0.1 rad, in 2 s and 4 s: slow moves (peak rates 0.11 and 0.055 rad/s, s = 1,
/// every spring factor 1) on chains whose coupled spring mode (λ_max(M⁻¹K) = 28 and 48 (rad/s)²)
/// is past the paper arm's 15: the first robust cap was not applied there (k1 = 100 s, the link
/// loop at k1·λ_max ≈ 2800 and 4800 /s) and F diverged in trial 1 (t = 0.94 s and 1.10 s).
#[test]
fn scheme_f_fitted_to_the_three_and_six_link_chains_completes() {
    let three = ElasticArm::new(ElasticArmConfig::<3>::default()).unwrap();
    fitted_f_completes_and_learns(three, Vector3::repeat(0.3), Vector3::repeat(0.4), 2.0, 3);
    let six = ElasticArm::new(ElasticArmConfig::<6>::default()).unwrap();
    fitted_f_completes_and_learns(six, Vector6::repeat(0.3), Vector6::repeat(0.4), 4.0, 2);
}

/// The one-link bench arm: a 1 kg, 1 m rod under gravity on one elastic joint (K = 100 N·m/rad,
/// J = 0.5 kg·m²), its motor limited to 50 N·m, moving 0.3 rad in 2 s and holding 1 s. On one
/// joint the cosine the smooth optimal factor ramps over is the sign of `z1·Γ1ŵ1`, so the factor
/// switched the whole learned deflection (0.05 rad) out of `x3*` each time `z1` crossed zero:
/// `z2` stepped by that much in one period, the motor loops kicked the torque into the limit
/// (first in trial 8, with ‖r3‖ at 50–90 N·m), the kicks taught the networks thousands of new
/// cells, and F diverged in trial 22. With the factor kept at 1 on one joint, F completes 100
/// trials, learns 0.039 → 0.0024 rad and never reaches the limit.
#[test]
fn scheme_f_fitted_to_the_one_link_bench_arm_stays_inside_its_torque_limit() {
    use cram_core::trial::ActuatorConfig;
    let arm = ElasticArm::new(ElasticArmConfig::<1> {
        links: LinkConfig {
            link_masses: SVector::from([1.0]),
            tip_masses: SVector::from([0.0]),
            lengths: SVector::from([1.0]),
            gravity: 9.81,
        },
        motor_inertias: SVector::from([0.5]),
        stiffness: SVector::from([100.0]),
        damping: SVector::zeros(),
        spatial: None,
    })
    .unwrap();
    let trajectory = PointToPoint::new(PointToPointConfig {
        start: SVector::from([0.0]),
        goal: SVector::from([0.3]),
        move_time: 2.0,
        hold_time: 1.0,
        ..Default::default()
    })
    .unwrap();
    let config = NeuroadaptiveConfig::<1>::paper(Scheme::F).fitted(&arm, &trajectory, 1e-3);
    let trial = TrialConfig {
        actuator: ActuatorConfig { torque_limit: vec![50.0], ..Default::default() },
        ..Default::default()
    };
    let mut learner = Learner::new(arm, Neuroadaptive::new(config).unwrap(), trajectory, trial);
    let mut errors = Vec::new();
    for k in 1..=100 {
        let m = learner.run_trial(None).clone();
        assert_eq!(m.status, TrialStatus::Completed, "trial {k}: {:?}", m.status);
        assert_eq!(m.saturated_fraction, 0.0, "trial {k}");
        assert!(m.peak_torque < 25.0, "trial {k}: {}", m.peak_torque);
        assert!(m.rms_torque_increment < 0.2, "trial {k}: {}", m.rms_torque_increment);
        errors.push(m.rms_joint_error);
    }
    assert!(errors[99] < 0.1 * errors[0], "{:?} {:?}", errors[0], errors[99]);
}

/// `examples/three-joints.toml`: the three-link arm of 0.5, 0.4, 0.3 m moving all three joints
/// in 2 s under ±1.5 N·m motors, with scheme F's preset in place of its controllers. The move
/// needs 2.0 N·m on joint 1 (the exact inversion), more than the limit; F fitted without reading
/// the limit ran its first trial 66 % saturated and diverged in trial 2. Fitted to the limit its
/// feedback gains are scaled by 1.5 / (2.5 · 2.0) = 0.30, and it completes and learns with the
/// torque clipped in under a tenth of the periods.
#[test]
fn scheme_f_fitted_to_the_three_joints_example_holds_under_its_torque_limit() {
    use cram_core::experiment::ExperimentSet;
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/three-joints.toml")).unwrap();
    let mut config = ExperimentSet::<3>::from_toml(&text).unwrap().remove(0);
    assert_eq!(config.trial.actuator.torque_limit, vec![1.5]);
    config.controller = ControllerConfig::Neuroadaptive(NeuroadaptiveConfig::<3>::paper(Scheme::F));
    let mut learner = config.build().unwrap();
    let mut errors = Vec::new();
    for k in 1..=10 {
        let m = learner.run_trial(None).clone();
        assert_eq!(m.status, TrialStatus::Completed, "trial {k}: {:?}", m.status);
        assert!(m.saturated_fraction < 0.12, "trial {k}: {}", m.saturated_fraction);
        assert!(m.rms_torque_increment < 0.2, "trial {k}: {}", m.rms_torque_increment);
        errors.push(m.rms_joint_error);
    }
    assert!(errors[9] < errors[0], "{errors:?}");
}
