//! Scheme F on a trajectory its written gains were not made for: the paper's arm moving
//! joint 1 by 0.5 rad in 1 s (7× the catching task's peak rate). With the gains and cells
//! fitted to the trajectory (F's default) it tracks to a few millimetres; as written it
//! diverges in the first trial.

use cram_core::controller::Fit;
use cram_core::experiment::{ControllerConfig, ExperimentConfig};
use cram_core::trajectory::{PointToPointConfig, TrajectoryConfig};
use cram_core::trial::TrialStatus;
use nalgebra::Vector2;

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
