//! The experiment as plain data: the tagged sections and the whole config, read from and
//! written to TOML.

use serde::{Deserialize, Serialize};

use super::toml_errors;
use super::ExperimentError;
use crate::controller::{
    JointPdConfig, ModelBasedConfig, MotorPdConfig, NeuroadaptiveConfig, RigidNeuroadaptiveConfig, Scheme,
};
use crate::plant::{ElasticArmConfig, RigidArmConfig};
use crate::trajectory::TrajectoryConfig;
use crate::trial::TrialConfig;

/// The plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ArmConfig<const N: usize = 2> {
    /// The elastic-joint arm (Section 3).
    Elastic(ElasticArmConfig<N>),
    /// The rigid arm (Section 2).
    Rigid(RigidArmConfig<N>),
}

impl<const N: usize> Default for ArmConfig<N> {
    fn default() -> Self {
        Self::Elastic(ElasticArmConfig::default())
    }
}

/// The controller: the neuroadaptive schemes for either arm, and the baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerConfig<const N: usize = 2> {
    /// Neuroadaptive backstepping (85)–(88) on the elastic arm; schemes A–E are presets.
    Neuroadaptive(NeuroadaptiveConfig<N>),
    /// Model-based backstepping on the elastic arm, with the plant itself as the model.
    ModelBased(ModelBasedConfig<N>),
    /// PD on the motor angles of the elastic arm.
    MotorPd(MotorPdConfig<N>),
    /// Neuroadaptive control of the rigid arm (Section 2).
    RigidNeuroadaptive(RigidNeuroadaptiveConfig<N>),
    /// PD on the joint angles of the rigid arm.
    JointPd(JointPdConfig<N>),
}

/// One controller kind, described: a row of [`ControllerConfig::KINDS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControllerKind {
    /// The TOML `kind` (and the preset's name).
    pub kind: &'static str,
    /// The arm it drives: `"elastic"` or `"rigid"`.
    pub arm: &'static str,
    /// Its label in plots and tables.
    pub label: &'static str,
}

impl<const N: usize> Default for ControllerConfig<N> {
    fn default() -> Self {
        Self::Neuroadaptive(NeuroadaptiveConfig::default())
    }
}

impl ControllerConfig {
    /// `kind` of [`Neuroadaptive`](Self::Neuroadaptive).
    pub const NEUROADAPTIVE: &'static str = "neuroadaptive";
    /// `kind` of [`ModelBased`](Self::ModelBased).
    pub const MODEL_BASED: &'static str = "model_based";
    /// `kind` of [`MotorPd`](Self::MotorPd).
    pub const MOTOR_PD: &'static str = "motor_pd";
    /// `kind` of [`RigidNeuroadaptive`](Self::RigidNeuroadaptive).
    pub const RIGID_NEUROADAPTIVE: &'static str = "rigid_neuroadaptive";
    /// `kind` of [`JointPd`](Self::JointPd).
    pub const JOINT_PD: &'static str = "joint_pd";
    /// Every kind, in declaration order: its TOML `kind`, the arm it drives and its label in
    /// plots and tables.
    pub const KINDS: [ControllerKind; 5] = [
        ControllerKind { kind: Self::NEUROADAPTIVE, arm: "elastic", label: "neuroadaptive" },
        ControllerKind { kind: Self::MODEL_BASED, arm: "elastic", label: "model-based" },
        ControllerKind { kind: Self::MOTOR_PD, arm: "elastic", label: "PD" },
        ControllerKind { kind: Self::RIGID_NEUROADAPTIVE, arm: "rigid", label: "rigid neuroadaptive" },
        ControllerKind { kind: Self::JOINT_PD, arm: "rigid", label: "rigid PD" },
    ];
}

impl<const N: usize> ControllerConfig<N> {
    /// This controller's row of [`KINDS`](ControllerConfig::KINDS).
    pub fn kind_info(&self) -> &'static ControllerKind {
        let kind = self.kind();
        ControllerConfig::KINDS.iter().find(|k| k.kind == kind).expect("every kind is in KINDS")
    }

    /// The arm this controller drives: `"elastic"` or `"rigid"` (from [`KINDS`](ControllerConfig::KINDS)).
    pub fn arm_kind(&self) -> &'static str {
        self.kind_info().arm
    }

    /// The label of this controller's kind in plots and tables ("PD", "model-based", …), from
    /// [`KINDS`](ControllerConfig::KINDS).
    pub fn label(&self) -> &'static str {
        self.kind_info().label
    }

    /// The paper's arm of the kind this controller drives (for `N ≠ 2`, extra links copy
    /// link 2).
    pub fn paper_arm(&self) -> ArmConfig<N> {
        match self.arm_kind() {
            "rigid" => ArmConfig::Rigid(Default::default()),
            _ => ArmConfig::Elastic(Default::default()),
        }
    }

    /// Short name of the kind, as in the TOML `kind` key.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Neuroadaptive(_) => ControllerConfig::NEUROADAPTIVE,
            Self::ModelBased(_) => ControllerConfig::MODEL_BASED,
            Self::MotorPd(_) => ControllerConfig::MOTOR_PD,
            Self::RigidNeuroadaptive(_) => ControllerConfig::RIGID_NEUROADAPTIVE,
            Self::JointPd(_) => ControllerConfig::JOINT_PD,
        }
    }
}

/// A whole experiment of an arm of `N` joints. Every section is optional in TOML and defaults
/// to the paper's setup (elastic arm of Table I, catching task, scheme E, h = 1 ms, 100 trials;
/// for `N ≠ 2` extra links copy link 2 and a joint-space trajectory must be given).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
// Per-field defaults: serde derives no container default for const generics.
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig<const N: usize = 2> {
    /// Label used in plots and tables.
    #[serde(default = "experiment_config_defaults::name")]
    pub name: String,
    /// Number of learning trials.
    #[serde(default = "experiment_config_defaults::trials")]
    pub trials: usize,
    /// Independent realizations to run, 1 to 1000: realization k repeats the experiment with
    /// `trial.realization.index = k`, a perturbation of the initial states far below any
    /// sensor, so the results of a chaotic scheme come as a median and a band (1: one run).
    #[serde(default = "experiment_config_defaults::realizations")]
    pub realizations: usize,
    /// The plant.
    #[serde(default = "experiment_config_defaults::arm::<N>")]
    pub arm: ArmConfig<N>,
    /// The desired trajectory of every trial.
    #[serde(default = "experiment_config_defaults::trajectory::<N>")]
    pub trajectory: TrajectoryConfig<N>,
    /// The controller.
    #[serde(default = "experiment_config_defaults::controller::<N>")]
    pub controller: ControllerConfig<N>,
    /// Control period, RK4 substeps and divergence bounds.
    #[serde(default = "experiment_config_defaults::trial")]
    pub trial: TrialConfig,
}

crate::field_defaults!(experiment_config_defaults, ExperimentConfig { arm: ArmConfig<N>, trajectory: TrajectoryConfig<N>, controller: ControllerConfig<N> } { name: String, trials: usize, realizations: usize, trial: TrialConfig });

impl<const N: usize> Default for ExperimentConfig<N> {
    fn default() -> Self {
        Self::with_scheme(Scheme::E)
    }
}

impl ExperimentConfig {
    /// Parse TOML of a two-joint experiment (see [`read_toml`](ExperimentConfig::read_toml)
    /// for `N` joints); errors give the line and the field.
    pub fn from_toml(text: &str) -> Result<Self, ExperimentError> {
        Self::read_toml(text)
    }
}

impl<const N: usize> ExperimentConfig<N> {
    /// The paper's experiment with neuroadaptive scheme `scheme`, on an arm of `N` joints
    /// (extra links copy link 2; for `N ≠ 2` the catching task must be replaced by a
    /// joint-space trajectory).
    pub fn with_scheme(scheme: Scheme) -> Self {
        Self {
            name: scheme.label().to_string(),
            trials: 100,
            realizations: 1,
            arm: ArmConfig::default(),
            trajectory: TrajectoryConfig::default(),
            controller: ControllerConfig::Neuroadaptive(NeuroadaptiveConfig::paper(scheme)),
            trial: TrialConfig::default(),
        }
    }

    /// Parse TOML of an experiment of `N` joints; errors give the line and the field.
    pub fn read_toml(text: &str) -> Result<Self, ExperimentError> {
        let root = toml_errors::parse(text).map_err(ExperimentError::Field)?;
        toml_errors::decode::<N, Self>(text, &root).map_err(ExperimentError::Field)
    }

    /// Every section, kind and field of the config, with doc lines and units, as plain data
    /// ([`schema::describe`](super::schema::describe)).
    pub fn schema() -> serde_json::Value {
        super::schema::describe::<Self>()
    }

    /// Write TOML that [`from_toml`](Self::from_toml) reads back to an equal config.
    pub fn to_toml(&self) -> String {
        toml_text(self)
    }
}

/// Several experiments in one file: `[[experiment]]` tables, each an [`ExperimentConfig`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSet<const N: usize = 2> {
    /// The experiments, run in order.
    pub experiment: Vec<ExperimentConfig<N>>,
}

impl<const N: usize> ExperimentSet<N> {
    /// Parse either one experiment or a set of `[[experiment]]` tables; errors give the line
    /// and the field.
    pub fn from_toml(text: &str) -> Result<Vec<ExperimentConfig<N>>, ExperimentError> {
        let root = toml_errors::parse(text).map_err(ExperimentError::Field)?;
        let read = if root.get_ref().contains_key("experiment") {
            toml_errors::decode::<N, ExperimentSet<N>>(text, &root).map(|set| set.experiment)
        } else {
            toml_errors::decode::<N, ExperimentConfig<N>>(text, &root).map(|config| vec![config])
        };
        read.map_err(ExperimentError::Field)
    }

    /// Write a set as `[[experiment]]` tables.
    pub fn to_toml(experiments: &[ExperimentConfig<N>]) -> String {
        toml_text(&ExperimentSet { experiment: experiments.to_vec() })
    }
}

/// `config` as TOML, written from its value tree ([`crate::value`]): the config types meet
/// one serializer, and the tree's entries keep the types' field order.
fn toml_text<T: Serialize>(config: &T) -> String {
    let tree = crate::value::to_value(config).expect("configs always serialise");
    toml::to_string_pretty(&tree).expect("configs always serialise")
}
