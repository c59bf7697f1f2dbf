//! The named experiments: the paper's setup with each scheme, and the baselines.

use super::config::{ArmConfig, ControllerConfig, ExperimentConfig};
use crate::controller::{NeuroadaptiveConfig, Scheme};
use crate::trajectory::TrajectoryConfig;
use crate::trial::TrialConfig;

impl ExperimentConfig {
    /// The paper's experiment with neuroadaptive scheme `scheme`.
    pub fn scheme(scheme: Scheme) -> Self {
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

    /// The named presets besides the schemes' labels ([`Scheme::ALL`]), each with the
    /// controller kind it runs: [`preset`](Self::preset) takes either.
    pub const BASELINE_PRESETS: [&'static str; 4] = ["model_based", "pd", "rigid", "rigid_pd"];

    /// Every preset name: the schemes' labels, then [`BASELINE_PRESETS`](Self::BASELINE_PRESETS).
    pub fn preset_names() -> Vec<&'static str> {
        Scheme::ALL.iter().map(|s| s.label()).chain(Self::BASELINE_PRESETS).collect()
    }

    /// The paper's experiment with a named preset controller: a scheme's label ("A", "E", any
    /// case), "model_based", "pd" (motor PD), "rigid" (the rigid arm's neuroadaptive
    /// controller) or "rigid_pd" (joint PD on the rigid arm).
    pub fn preset(name: &str) -> Option<Self> {
        if let Some(scheme) = Scheme::from_label(name) {
            return Some(Self::scheme(scheme));
        }
        let rigid = |name: &str, controller| Self {
            name: name.into(),
            arm: ArmConfig::Rigid(Default::default()),
            controller,
            ..Default::default()
        };
        Some(match name {
            "model_based" => Self::with_controller("model-based", ControllerConfig::ModelBased(Default::default())),
            "pd" => Self::with_controller("PD", ControllerConfig::MotorPd(Default::default())),
            "rigid" => rigid("rigid", ControllerConfig::RigidNeuroadaptive(Default::default())),
            "rigid_pd" => rigid("rigid PD", ControllerConfig::JointPd(Default::default())),
            _ => return None,
        })
    }

    /// The paper's experiment with another controller, named `name`.
    pub fn with_controller(name: &str, controller: ControllerConfig) -> Self {
        Self { name: name.to_string(), controller, ..Self::default() }
    }
}
