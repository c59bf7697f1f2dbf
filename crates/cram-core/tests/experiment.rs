//! The experiment (`cram_core::experiment`): a config's memory and work are checked against the
//! budget before anything is built; a period longer than the trajectory and control characters
//! in a name are errors; TOML errors name the line and the dotted field; an interrupted trial
//! leaves the learner as it was before it; a checkpoint's state must agree with the config it is
//! rebuilt from.

use cram_core::budget;
use cram_core::container;
use cram_core::controller::Scheme;
use cram_core::experiment::{AnyLearner, ExperimentConfig, ExperimentError};
use cram_core::trajectory::{CatchingTaskConfig, TrajectoryConfig};
use cram_core::trial::TrialStatus;

/// The paper's experiment on the catching task with a short hold (5650 periods a trial).
fn short(scheme: Scheme) -> ExperimentConfig {
    ExperimentConfig {
        trajectory: TrajectoryConfig::Catching(CatchingTaskConfig { hold_time: 0.1, ..Default::default() }),
        ..ExperimentConfig::scheme(scheme)
    }
}

#[test]
fn hardening_experiment_budget_counts_all_networks_and_the_work_of_a_trial() {
    let mut config = ExperimentConfig::scheme(Scheme::E);
    config.trial.substeps = 60_000;
    config.trial.period = 1e-4;
    let e = config.build().unwrap_err();
    assert!(matches!(e, ExperimentError::Budget(budget::BudgetError::Work { field: "trial.substeps", .. })), "{e}");
    // Substeps per period are capped on their own as well (a period stays short).
    config.trial = Default::default();
    config.trial.substeps = 1 << 20;
    assert!(config.build().unwrap_err().to_string().contains("substeps"));
}

#[test]
fn hardening_period_longer_than_the_task_is_an_error() {
    let mut config = short(Scheme::E);
    config.trial.period = 10.0;
    assert!(matches!(config.build(), Err(ExperimentError::PeriodTooLong { .. })));
}

#[test]
fn hardening_control_characters_in_a_name_are_an_error() {
    let mut config = short(Scheme::E);
    config.name = "a\0b".into();
    assert!(matches!(config.build(), Err(ExperimentError::Name(_))));
}

fn toml_error(edit: impl FnOnce(&str) -> String) -> String {
    let text = edit(&short(Scheme::E).to_toml());
    ExperimentConfig::from_toml(&text).unwrap_err().to_string()
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.starts_with(needle)).unwrap() + 1
}

#[test]
fn hardening_toml_errors_name_the_line_and_the_dotted_field() {
    let text = short(Scheme::E).to_toml();
    let line = line_of(&text, "beta = ");
    let e = toml_error(|t| t.replace("beta = 1.0", "beta = \"one\""));
    assert!(e.contains(&format!("line {line},")) && e.contains("`controller.beta`"), "{e}");
    let e = toml_error(|t| t.replace("beta = 1.0", "beta = nan"));
    assert!(e.contains(&format!("line {line},")) && e.contains("`controller.beta`") && !e.contains("null"), "{e}");
    let line = line_of(&text, "trials = ");
    let e = toml_error(|t| t.replace("trials = 100", "trials = \"many\""));
    assert!(e.contains(&format!("line {line},")) && e.contains("`trials`"), "{e}");
    let e = toml_error(|t| t.replacen("max_joint_error = 1.0", "max_joint_error = inf", 1));
    assert!(e.contains("`trial.bounds.max_joint_error`"), "{e}");
}

#[test]
fn hardening_an_interrupted_trial_leaves_the_learner_as_before() {
    let config = short(Scheme::E);
    let mut straight = config.build().unwrap();
    let mut interrupted = config.build().unwrap();
    straight.run_trial(None);
    interrupted.run_trial(None);
    let mut calls = 0;
    let m = interrupted.run_trial_interruptible(None, &mut || {
        calls += 1;
        calls == 3
    });
    assert!(matches!(m.status, TrialStatus::Interrupted { .. }), "{:?}", m.status);
    assert_eq!(m.status.label(), "interrupted");
    // The hook runs every POLL_STEPS periods (one substep each); the third call stopped it.
    assert_eq!(m.steps, 3 * cram_core::trial::POLL_STEPS - 1);
    assert_eq!(interrupted.trials_run(), 1);
    // The interrupted trial left nothing: the next trials are bitwise the uninterrupted ones.
    for _ in 0..2 {
        assert_eq!(straight.run_trial(None), interrupted.run_trial_interruptible(None, &mut || false));
    }
    assert_eq!(straight.history(), interrupted.history());
}

fn edited_checkpoint(edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let config = short(Scheme::E);
    let mut learner = config.build().unwrap();
    learner.run_trial(None);
    let bytes = learner.checkpoint_bytes(&config);
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    edit(&mut doc);
    container::frame(b"CRAMLRN\0", 1, &serde_json::to_vec(&doc).unwrap())
}

fn controller(doc: &mut serde_json::Value) -> &mut serde_json::Value {
    &mut doc["state"]["Elastic"]["Neuroadaptive"]
}

#[test]
fn hardening_checkpoint_state_must_agree_with_its_config() {
    let untouched = edited_checkpoint(|_| {});
    let (config, loaded) = AnyLearner::from_checkpoint_bytes(&untouched).unwrap();
    // The rebuilt learner saves the same bytes (derived data is stored as a fresh build has it).
    let config_bytes = short(Scheme::E).build().map(|mut l| {
        l.run_trial(None);
        l.checkpoint_bytes(&config)
    });
    assert_eq!(loaded.checkpoint_bytes(&config), config_bytes.unwrap());
    for (edit, field) in [
        (
            Box::new(|d: &mut serde_json::Value| controller(d)["config"]["beta"] = 7.0.into()) as Box<dyn Fn(&mut _)>,
            "beta",
        ),
        (Box::new(|d| controller(d)["networks"][0]["config"]["layers"] = 7.into()), "layers"),
        (Box::new(|d| controller(d)["networks"][2]["config"]["outputs"] = 1_000_000.into()), "outputs"),
        (Box::new(|d| controller(d)["previous"]["theta_dot"] = serde_json::json!([1.0])), "theta_dot"),
        (Box::new(|d| controller(d)["extra"] = 1.into()), "extra"),
    ] {
        let e = AnyLearner::from_checkpoint_bytes(&edited_checkpoint(edit)).expect_err(field);
        assert!(matches!(e, ExperimentError::Checkpoint(_)), "{e}");
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
    // Derived data is rebuilt from the config: nonsense in it does not matter.
    let (_, mut learner) = AnyLearner::from_checkpoint_bytes(&edited_checkpoint(|d| {
        controller(d)["sites"]["gamma1"]["cells"] =
            serde_json::json!([4_000_000_000u32, 4_000_000_000u32, 4_000_000_000u32]);
    }))
    .unwrap();
    learner.run_trial(None);
}
