//! An experiment as plain data: arm, trajectory, controller, trial settings and the number of
//! trials, read from and written to TOML so a file reproduces a run. Concrete for the paper's
//! two-link arm; the generic pieces above serve any number of joints.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::{Learner, TrialConfig, TrialLog, TrialMetrics};
use crate::container::{self, ContainerError};
use crate::controller::{
    Controller, ControllerError, JointPd, JointPdConfig, ModelBasedElastic, ModelBasedElasticConfig, MotorPd,
    MotorPdConfig, NeuroadaptiveElastic, NeuroadaptiveElasticConfig, NeuroadaptiveRigid, NeuroadaptiveRigidConfig,
    Scheme, Signals,
};
use crate::plant::{ElasticArm, ElasticArmParams, ElasticState, PlantError, RigidArm, RigidArmParams, RigidState};
use crate::trajectory::{AnyTrajectory, Desired, Trajectory, TrajectoryConfig, TrajectoryError};
use crate::validate::ValueError;

/// Why an experiment could not be read, built or restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    /// The TOML text does not describe an experiment; the message gives line and field.
    #[error("{0}")]
    Toml(String),
    /// The arm parameters are invalid.
    #[error("arm: {0}")]
    Arm(#[from] PlantError),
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
    /// The controller does not drive this kind of arm.
    #[error("controller `{controller}` needs an {needs} arm, but the arm is {arm}")]
    Mismatch { controller: &'static str, needs: &'static str, arm: &'static str },
    /// A checkpoint could not be read or written.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] ContainerError),
}

/// Most control periods in one trial (10⁷: 2.8 h at 1 ms; a full log is then ~3 GB).
pub const MAX_TRIAL_STEPS: usize = 10_000_000;

/// The plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ArmConfig {
    /// The elastic-joint arm (Section 3).
    Elastic(ElasticArmParams<2>),
    /// The rigid arm (Section 2).
    Rigid(RigidArmParams<2>),
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self::Elastic(ElasticArmParams::default())
    }
}

/// The controller: the neuroadaptive schemes for either arm, and the baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerConfig {
    /// Neuroadaptive backstepping (85)–(88) on the elastic arm; schemes A–E are presets.
    Neuroadaptive(NeuroadaptiveElasticConfig<2>),
    /// Model-based backstepping on the elastic arm, with the plant itself as the model.
    ModelBased(ModelBasedElasticConfig<2>),
    /// PD on the motor angles of the elastic arm.
    MotorPd(MotorPdConfig<2>),
    /// Neuroadaptive control of the rigid arm (Section 2).
    RigidNeuroadaptive(NeuroadaptiveRigidConfig<2>),
    /// PD on the joint angles of the rigid arm.
    JointPd(JointPdConfig<2>),
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self::Neuroadaptive(NeuroadaptiveElasticConfig::default())
    }
}

impl ControllerConfig {
    /// Short name of the kind, as in the TOML `kind` key.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Neuroadaptive(_) => "neuroadaptive",
            Self::ModelBased(_) => "model_based",
            Self::MotorPd(_) => "motor_pd",
            Self::RigidNeuroadaptive(_) => "rigid_neuroadaptive",
            Self::JointPd(_) => "joint_pd",
        }
    }
}

/// A whole experiment. Every section is optional in TOML and defaults to the paper's setup
/// (elastic arm of Table I, catching task, scheme E, h = 1 ms, 100 trials).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Label used in plots and tables.
    pub name: String,
    /// Number of learning trials.
    pub trials: usize,
    /// The plant.
    pub arm: ArmConfig,
    /// The desired trajectory of every trial.
    pub trajectory: TrajectoryConfig,
    /// The controller.
    pub controller: ControllerConfig,
    /// Control period, RK4 substeps and divergence bounds.
    pub trial: TrialConfig,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self::scheme(Scheme::E)
    }
}

impl ExperimentConfig {
    /// The paper's experiment with neuroadaptive scheme `scheme`.
    pub fn scheme(scheme: Scheme) -> Self {
        Self {
            name: scheme.label().to_string(),
            trials: 100,
            arm: ArmConfig::default(),
            trajectory: TrajectoryConfig::default(),
            controller: ControllerConfig::Neuroadaptive(NeuroadaptiveElasticConfig::paper(scheme)),
            trial: TrialConfig::default(),
        }
    }

    /// The paper's experiment with another controller, named `name`.
    pub fn with_controller(name: &str, controller: ControllerConfig) -> Self {
        Self { name: name.to_string(), controller, ..Self::default() }
    }

    /// Parse TOML; errors give the line and the field.
    pub fn from_toml(text: &str) -> Result<Self, ExperimentError> {
        toml::from_str(text).map_err(|e| ExperimentError::Toml(e.to_string()))
    }

    /// Write TOML that [`from_toml`](Self::from_toml) reads back to an equal config.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("an experiment config always serialises")
    }

    /// Check every section without building anything that allocates networks.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        self.build().map(|_| ())
    }

    /// Build the learner this experiment describes.
    pub fn build(&self) -> Result<AnyLearner, ExperimentError> {
        self.trial.validate()?;
        let trajectory = self.trajectory.build()?;
        let steps = trajectory.duration() / self.trial.period;
        if steps.is_nan() || steps > MAX_TRIAL_STEPS as f64 {
            return Err(ExperimentError::TooLong { steps, max: MAX_TRIAL_STEPS });
        }
        match &self.arm {
            ArmConfig::Elastic(params) => {
                let arm = ElasticArm::new(*params)?;
                let controller = match &self.controller {
                    ControllerConfig::Neuroadaptive(c) => {
                        ElasticController::Neuroadaptive(NeuroadaptiveElastic::new(c.clone())?)
                    }
                    ControllerConfig::ModelBased(c) => ElasticController::ModelBased(ModelBasedElastic::new(*c, arm)?),
                    ControllerConfig::MotorPd(c) => ElasticController::MotorPd(MotorPd::new(*c)?),
                    other => return Err(mismatch(other, "rigid", "elastic")),
                };
                Ok(AnyLearner::Elastic(Learner::new(arm, controller, trajectory, self.trial)))
            }
            ArmConfig::Rigid(params) => {
                let arm = RigidArm::new(*params)?;
                let controller = match &self.controller {
                    ControllerConfig::RigidNeuroadaptive(c) => {
                        RigidController::Neuroadaptive(NeuroadaptiveRigid::new(c.clone())?)
                    }
                    ControllerConfig::JointPd(c) => RigidController::JointPd(JointPd::new(*c)?),
                    other => return Err(mismatch(other, "elastic", "rigid")),
                };
                Ok(AnyLearner::Rigid(Learner::new(arm, controller, trajectory, self.trial)))
            }
        }
    }
}

/// Several experiments in one file: `[[experiment]]` tables, each an [`ExperimentConfig`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSet {
    /// The experiments, run in order.
    pub experiment: Vec<ExperimentConfig>,
}

impl ExperimentSet {
    /// Parse either one experiment or a set of `[[experiment]]` tables; errors give the line
    /// and the field.
    pub fn from_toml(text: &str) -> Result<Vec<ExperimentConfig>, ExperimentError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ExperimentError::Toml(e.to_string()))?;
        if table.contains_key("experiment") {
            let set: ExperimentSet = toml::from_str(text).map_err(|e| ExperimentError::Toml(e.to_string()))?;
            Ok(set.experiment)
        } else {
            Ok(vec![ExperimentConfig::from_toml(text)?])
        }
    }

    /// Write a set as `[[experiment]]` tables.
    pub fn to_toml(experiments: &[ExperimentConfig]) -> String {
        toml::to_string_pretty(&ExperimentSet { experiment: experiments.to_vec() }).expect("configs always serialise")
    }
}

fn mismatch(c: &ControllerConfig, needs: &'static str, arm: &'static str) -> ExperimentError {
    ExperimentError::Mismatch { controller: c.kind(), needs, arm }
}

macro_rules! dispatch_controller {
    ($(#[$doc:meta])* $name:ident, $state:ident, { $($(#[$vdoc:meta])* $variant:ident($inner:ty)),+ }) => {
        $(#[$doc])*
        // Built once per experiment and matched every step: the variants stay inline (boxing the
        // large ones would add an indirection to the hot loop).
        #[allow(clippy::large_enum_variant)]
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub enum $name {
            $($(#[$vdoc])* $variant($inner),)+
        }

        impl Controller<2> for $name {
            type State = $state<2>;
            fn begin_trial(&mut self) {
                match self { $(Self::$variant(c) => c.begin_trial(),)+ }
            }
            #[inline]
            fn control<T: Trajectory<2>>(
                &mut self,
                t: f64,
                x: &$state<2>,
                desired: &Desired<2>,
                trajectory: &T,
                h: f64,
            ) -> Result<SVector<f64, 2>, ControllerError> {
                match self { $(Self::$variant(c) => c.control(t, x, desired, trajectory, h),)+ }
            }
            fn signals(&self) -> Signals {
                match self { $(Self::$variant(c) => c.signals(),)+ }
            }
            fn stored_cells(&self) -> usize {
                match self { $(Self::$variant(c) => c.stored_cells(),)+ }
            }
            fn weight_norm(&self) -> f64 {
                match self { $(Self::$variant(c) => c.weight_norm(),)+ }
            }
        }
    };
}

dispatch_controller!(
    /// Any controller of the elastic arm.
    ElasticController, ElasticState, {
        /// Neuroadaptive backstepping.
        Neuroadaptive(NeuroadaptiveElastic<2>),
        /// Model-based backstepping.
        ModelBased(ModelBasedElastic<2>),
        /// PD on the motor angles.
        MotorPd(MotorPd<2>)
    }
);

dispatch_controller!(
    /// Any controller of the rigid arm.
    RigidController, RigidState, {
        /// Neuroadaptive control of Section 2.
        Neuroadaptive(NeuroadaptiveRigid<2>),
        /// PD on the joint angles.
        JointPd(JointPd<2>)
    }
);

/// A learner of either arm, as built from an [`ExperimentConfig`].
#[allow(clippy::large_enum_variant)] // one per experiment; inline keeps the trial loop direct
#[derive(Debug, Clone, PartialEq)]
pub enum AnyLearner {
    /// On the elastic arm.
    Elastic(Learner<ElasticArm<2>, ElasticController, AnyTrajectory>),
    /// On the rigid arm.
    Rigid(Learner<RigidArm<2>, RigidController, AnyTrajectory>),
}

/// What a checkpoint holds besides the config: everything the learner changed.
#[derive(Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)] // transient (checkpoint encoding)
enum LearnedState {
    Elastic(ElasticController),
    Rigid(RigidController),
}

#[derive(Serialize, Deserialize)]
struct Checkpoint {
    config: ExperimentConfig,
    state: LearnedState,
    history: Vec<TrialMetrics>,
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"CRAMLRN\0";
const CHECKPOINT_VERSION: u32 = 1;

impl AnyLearner {
    /// Run one more trial, optionally logging it, and return its metrics.
    pub fn run_trial(&mut self, log: Option<&mut TrialLog>) -> TrialMetrics {
        match self {
            Self::Elastic(l) => l.run_trial(log).clone(),
            Self::Rigid(l) => l.run_trial(log).clone(),
        }
    }

    /// A log with room for one whole trial.
    pub fn new_log(&self) -> TrialLog {
        match self {
            Self::Elastic(l) => l.new_log(),
            Self::Rigid(l) => l.new_log(),
        }
    }

    /// Metrics of every trial so far.
    pub fn history(&self) -> &[TrialMetrics] {
        match self {
            Self::Elastic(l) => &l.history,
            Self::Rigid(l) => &l.history,
        }
    }

    /// Trials run so far.
    pub fn trials_run(&self) -> usize {
        self.history().len()
    }

    /// Cells stored over all the controller's networks.
    pub fn stored_cells(&self) -> usize {
        match self {
            Self::Elastic(l) => l.controller.stored_cells(),
            Self::Rigid(l) => l.controller.stored_cells(),
        }
    }

    /// Norm of all the controller's weights.
    pub fn weight_norm(&self) -> f64 {
        match self {
            Self::Elastic(l) => l.controller.weight_norm(),
            Self::Rigid(l) => l.controller.weight_norm(),
        }
    }

    /// Serialise config, learned state and history into a checkpoint.
    pub fn checkpoint_bytes(&self, config: &ExperimentConfig) -> Vec<u8> {
        let (state, history) = match self {
            Self::Elastic(l) => (LearnedState::Elastic(l.controller.clone()), l.history.clone()),
            Self::Rigid(l) => (LearnedState::Rigid(l.controller.clone()), l.history.clone()),
        };
        // JSON (exact floats): the config's tagged enums need a self-describing format.
        let payload =
            serde_json::to_vec(&Checkpoint { config: config.clone(), state, history }).expect("checkpoint serialises");
        container::frame(CHECKPOINT_MAGIC, CHECKPOINT_VERSION, &payload)
    }

    /// Restore a learner (and its config) from [`checkpoint_bytes`](Self::checkpoint_bytes).
    pub fn from_checkpoint_bytes(bytes: &[u8]) -> Result<(ExperimentConfig, Self), ExperimentError> {
        let (_, payload) = container::unframe("learner checkpoint", CHECKPOINT_MAGIC, CHECKPOINT_VERSION, bytes)?;
        let cp: Checkpoint = serde_json::from_slice(payload)
            .map_err(|e| ContainerError::Decode { kind: "learner checkpoint", reason: e.to_string() })?;
        let mut learner = cp.config.build()?;
        match (&mut learner, cp.state) {
            (Self::Elastic(l), LearnedState::Elastic(c)) => {
                l.controller = c;
                l.history = cp.history;
            }
            (Self::Rigid(l), LearnedState::Rigid(c)) => {
                l.controller = c;
                l.history = cp.history;
            }
            _ => {
                return Err(ContainerError::Decode {
                    kind: "learner checkpoint",
                    reason: "arm and controller disagree".into(),
                }
                .into())
            }
        }
        Ok((cp.config, learner))
    }

    /// Save a checkpoint atomically.
    pub fn save(&self, config: &ExperimentConfig, path: &std::path::Path) -> Result<(), ExperimentError> {
        Ok(container::write_atomic(path, &self.checkpoint_bytes(config))?)
    }

    /// Load a checkpoint.
    pub fn load(path: &std::path::Path) -> Result<(ExperimentConfig, Self), ExperimentError> {
        Self::from_checkpoint_bytes(&container::read(path)?)
    }
}
