//! Experiment configs: the budget of the memory and work a config implies, checked before
//! anything is built; a period longer than the trajectory and control characters in a name are
//! errors; TOML errors name the line and the dotted field.

use cram_core::budget;
use cram_core::controller::Scheme;
use cram_core::experiment::{ExperimentConfig, ExperimentError};
use cram_core::trajectory::{CatchingTaskConfig, TrajectoryConfig};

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
