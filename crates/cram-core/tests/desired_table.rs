//! A learner tabulates its trajectory once and reuses it in every trial: bitwise what
//! evaluating the trajectory at every period gives, and rebuilt when the trajectory changes.

use cram_core::controller::Scheme;
use cram_core::experiment::{AnyController, AnyLearner, ArmConfig, ControllerConfig, ElasticLaw, ExperimentConfig};
use cram_core::plant::ElasticArm;
use cram_core::trajectory::{AnyTrajectory, CatchingTask, CatchingTaskConfig};
use cram_core::trial::{run_trial, Controller, TrialMetrics};

/// Two trials through the learner (tabulated) and the same two through `run_trial` on a
/// copy of it (evaluated as they go), with logs: identical metrics, bits and logs.
fn tabulated_matches_evaluated(config: ExperimentConfig) {
    let mut learner = config.build().unwrap();
    let mut reference = config.build().unwrap();
    for _ in 0..2 {
        let mut log_a = learner.new_log();
        let mut log_b = reference.new_log();
        let a = learner.run_trial(Some(&mut log_a));
        let b: TrialMetrics = match &mut reference.controller {
            AnyController::Elastic(l) => run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, Some(&mut log_b)),
            AnyController::Rigid(l) => run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, Some(&mut log_b)),
        };
        assert_eq!(a, b, "{}", config.name);
        assert_eq!(a.rms_tip_error.to_bits(), b.rms_tip_error.to_bits());
        assert_eq!(a.rms_tip_velocity_error.to_bits(), b.rms_tip_velocity_error.to_bits());
        assert_eq!(log_a, log_b, "{}", config.name);
    }
}

#[test]
fn tabulated_trials_are_the_evaluated_ones() {
    tabulated_matches_evaluated(ExperimentConfig::scheme(Scheme::E));
    tabulated_matches_evaluated(ExperimentConfig::with_controller("pd", ControllerConfig::MotorPd(Default::default())));
    tabulated_matches_evaluated(ExperimentConfig {
        arm: ArmConfig::Rigid(Default::default()),
        ..ExperimentConfig::with_controller("rigid", ControllerConfig::RigidNeuroadaptive(Default::default()))
    });
}

/// The learner's controller of the elastic arm.
fn elastic(learner: &mut AnyLearner) -> &mut Controller<2, ElasticArm<2>, ElasticLaw, AnyTrajectory> {
    match &mut learner.controller {
        AnyController::Elastic(c) => c,
        AnyController::Rigid(_) => panic!("elastic"),
    }
}

#[test]
fn a_changed_trajectory_is_noticed() {
    let mut learner = ExperimentConfig::scheme(Scheme::E).build().unwrap();
    let AnyController::Elastic(mut reference) = learner.controller.clone() else { panic!("elastic") };
    learner.run_trial(None);
    run_trial(&reference.arm, &mut reference.law, &reference.trajectory, &reference.config, None);
    // A faster catch: a different desired path, so stale rows would give other metrics.
    let faster = CatchingTask::new(CatchingTaskConfig { speed: 0.6, ..Default::default() }).unwrap();
    elastic(&mut learner).trajectory = AnyTrajectory::from(faster);
    reference.trajectory = AnyTrajectory::from(faster);
    let a = learner.run_trial(None).clone();
    let b = run_trial(&reference.arm, &mut reference.law, &reference.trajectory, &reference.config, None);
    assert_eq!(a, b);
    // And a changed period.
    elastic(&mut learner).config.period = 2e-3;
    reference.config.period = 2e-3;
    let a = learner.run_trial(None).clone();
    let b = run_trial(&reference.arm, &mut reference.law, &reference.trajectory, &reference.config, None);
    assert_eq!(a, b);
}
