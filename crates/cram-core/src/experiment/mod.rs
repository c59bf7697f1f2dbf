//! The composition root: an experiment as plain data (arm, trajectory, controller, trial
//! settings and the number of trials, read from and written to TOML so a file reproduces a
//! run), the named presets, and what it builds: a learner, or a controller bound to its task
//! for a loop that drives its own plant. Generic over the number of joints `N` (the paper's
//! two-link arm is `N = 2`, the default); [`joints_of`] reads `N` from a config's data.
//!
//! One file per job: `config` (the plain data), `presets`
//! (the named experiments), `build` (config → built parts, checked and within
//! the budget), `dispatch` (the built learner and controller of either arm),
//! `checkpoint` (saving and restoring what was learned),
//! `toml_errors` (config-file errors that name the line and the field) and `joints` (the
//! number of joints a config describes, so a front end picks the size to build).

mod build;
mod checkpoint;
mod config;
mod dispatch;
mod joints;
mod presets;
pub mod schema;
mod toml_errors;
#[cfg(feature = "urdf")]
mod urdf_arm;

pub use build::builds;
pub use checkpoint::checkpoint_joints;
pub use config::{ArmConfig, ControllerConfig, ControllerKind, ExperimentConfig, ExperimentSet};
pub use dispatch::{AnyController, AnyLearner, ElasticLaw, RigidLaw, StepError};
pub use joints::{fit_controller, fit_experiment, joints_of, joints_of_toml, JointsError, MAX_JOINTS};
pub use schema::Key;
pub use toml_errors::{section_error, FieldError};
#[cfg(feature = "urdf")]
pub use urdf_arm::{expand_urdf, experiments_with_urdf};

use crate::budget::BudgetError;
use crate::container::ContainerError;
use crate::controller::ControllerError;
use crate::plant::PlantError;
use crate::trajectory::TrajectoryError;
use crate::validate::ValueError;

/// Why an experiment could not be read, built or restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    /// A field does not decode (from TOML or plain data): its keys, its line in the file,
    /// what is wrong.
    #[error("{0}")]
    Field(FieldError),
    /// The arm parameters are invalid.
    #[error("arm: {0}")]
    Arm(#[from] PlantError),
    /// The model-based controller's model of the arm is invalid.
    #[error("controller.model: {0}")]
    Model(PlantError),
    /// The trajectory parameters are invalid.
    #[error("trajectory: {0}")]
    Trajectory(#[from] TrajectoryError),
    /// The controller parameters are invalid.
    #[error("controller: {0}")]
    Controller(#[from] ControllerError),
    /// The trial settings are invalid.
    #[error("trial: {0}")]
    Trial(#[from] ValueError),
    /// The trial would have more control periods than a log can hold.
    #[error("trial.period: a trial of this trajectory would take {steps:.3e} control periods (at most {max})")]
    TooLong { steps: f64, max: usize },
    /// A payload is to be picked up at the stop command of a trajectory that has none.
    #[error(
        "trial.payload.at: \"stop\" needs a trajectory with a stop command (the catching task); give a time instead"
    )]
    PayloadWithoutStop,
    /// The trial's memory or work exceeds the budget (see [`crate::budget`]).
    #[error("{0}")]
    Budget(#[from] BudgetError),
    /// The control period is longer than the task, so a trial would measure nothing.
    #[error("trial.period = {period} s is longer than the task ({duration} s)")]
    PeriodTooLong { period: f64, duration: f64 },
    /// The name holds a character that files and tables cannot carry.
    #[error("name: {0}")]
    Name(String),
    /// The controller does not drive this kind of arm.
    #[error("controller `{controller}` drives the {needs} arm, but the arm is {arm}")]
    Mismatch { controller: &'static str, needs: &'static str, arm: &'static str },
    /// The number of realizations is out of range.
    #[error("realizations = {0}: expected 1 to {MAX_REALIZATIONS}")]
    Realizations(usize),
    /// The number of joints cannot be read, or per-joint fields disagree about it.
    #[error("{0}")]
    Joints(#[from] JointsError),
    /// A checkpoint could not be read or written.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] ContainerError),
}

impl ExperimentError {
    /// The keys of the config field at fault, from the top of the experiment config
    /// (`["controller", "beta"]`); empty when the error is not one field's.
    pub fn loc(&self) -> Vec<Key> {
        use crate::validate::ValueError as V;
        let field = |v: &V| match v {
            V::NotFinite { field, .. }
            | V::NotPositive { field, .. }
            | V::OutOfRange { field, .. }
            | V::Negative { field, .. }
            | V::Length { field, .. } => *field,
        };
        let under = |section: &str, field: &str| {
            let mut loc = vec![Key::from(section)];
            loc.extend(schema::parse_dotted(field));
            loc
        };
        match self {
            Self::Field(e) => e.loc.clone(),
            Self::Arm(PlantError::Parameter(v)) => under("arm", field(v)),
            Self::Arm(PlantError::Length { field, .. }) => under("arm", field),
            Self::Model(PlantError::Parameter(v)) => under("controller.model", field(v)),
            Self::Trajectory(TrajectoryError::Value(v)) => under("trajectory", field(v)),
            Self::Trajectory(TrajectoryError::Unreachable { field, .. }) => under("trajectory", field),
            Self::Controller(ControllerError::Parameter(v)) => under("controller", field(v)),
            Self::Controller(ControllerError::Network { network, .. }) => under("controller", network),
            Self::Trial(v) => under("trial", field(v)),
            Self::TooLong { .. } | Self::PeriodTooLong { .. } => under("trial", "period"),
            Self::PayloadWithoutStop => under("trial", "payload.at"),
            Self::Name(_) => vec![Key::from("name")],
            Self::Mismatch { .. } => under("controller", "kind"),
            Self::Realizations(_) => vec![Key::from("realizations")],
            _ => Vec::new(),
        }
    }

    /// The line in the config file of the field at fault, when read from one.
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::Field(e) => e.line(),
            _ => None,
        }
    }
}

/// Most control periods in one trial (10⁷: 2.8 h at 1 ms; a full log is then ~3 GB).
pub const MAX_TRIAL_STEPS: usize = 10_000_000;

/// Most realizations of one experiment.
pub const MAX_REALIZATIONS: usize = 1000;
