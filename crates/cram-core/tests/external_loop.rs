//! A loop that integrates the plant itself, stepping the controller one period at a time,
//! reproduces the built-in trial bitwise, for every controller kind.

use cram_core::controller::{FeedbackLaw, Scheme};
use cram_core::experiment::{AnyController, ArmConfig, ControllerConfig, ExperimentConfig};
use cram_core::plant::ElasticState;
use cram_core::trajectory::{CatchingTaskConfig, TrajectoryConfig};
use cram_core::trial::{Arm, TrialMetrics};

/// Every controller kind, on a short task so the test stays fast.
fn configs() -> Vec<ExperimentConfig> {
    // The catching task with a shorter path and hold (1.6 s).
    let short = TrajectoryConfig::Catching(CatchingTaskConfig { stop_y: 0.1, hold_time: 0.3, ..Default::default() });
    let mut out: Vec<ExperimentConfig> = Scheme::ALL.iter().map(|&s| ExperimentConfig::scheme(s)).collect();
    out.push(ExperimentConfig::with_controller("mb", ControllerConfig::ModelBased(Default::default())));
    out.push(ExperimentConfig::with_controller("pd", ControllerConfig::MotorPd(Default::default())));
    for (name, c) in [
        ("rigid", ControllerConfig::RigidNeuroadaptive(Default::default())),
        ("rigid pd", ControllerConfig::JointPd(Default::default())),
    ] {
        out.push(ExperimentConfig {
            name: name.into(),
            arm: ArmConfig::Rigid(Default::default()),
            controller: c,
            ..Default::default()
        });
    }
    for c in &mut out {
        c.trajectory = short.clone();
    }
    out
}

/// One trial of `controller` against its own arm model, integrated here.
fn external_trial(controller: &mut AnyController) -> TrialMetrics {
    controller.reset();
    match controller {
        AnyController::Elastic(c) => {
            let arm = c.arm;
            let mut x: ElasticState<2> = c.initial_state();
            for k in 0..c.steps() {
                let u = c.step(k as f64 * c.period(), &x, None).expect("controller runs");
                arm.advance(&mut x, &u, c.period(), c.config.substeps);
            }
        }
        AnyController::Rigid(c) => {
            let arm = c.arm;
            let mut x = c.initial_state();
            for k in 0..c.steps() {
                let u = c.step(k as f64 * c.period(), &x, None).expect("controller runs");
                arm.advance(&mut x, &u, c.period(), c.config.substeps);
            }
        }
    }
    controller.metrics()
}

#[test]
fn an_external_loop_reproduces_the_built_in_trials_bitwise() {
    for config in configs() {
        let mut learner = config.build().unwrap();
        let mut controller = config.build_controller().unwrap();
        for trial in 1..=5 {
            let built_in = learner.run_trial(None);
            let external = external_trial(&mut controller);
            if trial == 1 || trial == 5 {
                assert_eq!(
                    built_in.status.label(),
                    "completed",
                    "{} trial {trial}: {:?}",
                    config.name,
                    built_in.status
                );
                assert!(built_in.steps > 1000, "{}: {} steps", config.name, built_in.steps);
                // Bitwise: `TrialMetrics` compares every float with ==.
                assert_eq!(external, built_in, "{} trial {trial}", config.name);
            }
        }
    }
}

#[test]
fn evaluate_changes_nothing_and_matches_step() {
    evaluate_matches_step(ExperimentConfig::scheme(Scheme::E), false);
}

/// With the actuator's torque and rate limits active, `evaluate` runs the same period as
/// `step`, limits included (it used to return the unlimited command).
#[test]
fn evaluate_matches_step_under_torque_and_rate_limits() {
    let mut config = ExperimentConfig::scheme(Scheme::E);
    config.trial.actuator.torque_limit = vec![2.0];
    config.trial.actuator.rate_limit = vec![200.0];
    evaluate_matches_step(config, true);
}

/// `evaluate` then `step` over 200 periods: equal torques, and `evaluate` changes nothing.
/// With `limited`, some period's torque must have been changed by the actuator's limits.
fn evaluate_matches_step(config: ExperimentConfig, limited: bool) {
    let mut controller = config.build_controller().unwrap();
    let AnyController::Elastic(c) = &mut controller else { panic!("elastic") };
    let arm = c.arm;
    let mut x = c.initial_state();
    let mut clipped = false;
    for k in 0..200 {
        let t = k as f64 * c.period();
        let before = (c.law.clone(), c.metrics());
        let evaluated = c.evaluate(t, &x, None).unwrap();
        assert_eq!(c.law, before.0, "evaluate changed the controller");
        // Bitwise (an undefined metric is NaN before the first step, and NaN != NaN).
        let bits =
            |m: &cram_core::trial::TrialMetrics| format!("{:?} {:?}", m.status, m.values().map(|v| format!("{v:?}")));
        assert_eq!(bits(&c.metrics()), bits(&before.1), "evaluate changed the metrics");
        let record = c.step_record(t, &x, None).unwrap();
        assert_eq!(evaluated, record.torque, "t = {t}");
        clipped |= record.limited;
        arm.advance(&mut x, &record.torque, c.period(), 1);
    }
    assert!(c.law.stored_cells() > 0);
    assert_eq!(clipped, limited, "whether a limit acted");
}
