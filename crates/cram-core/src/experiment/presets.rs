//! The named experiments: the paper's setup with each scheme, and the baselines.

use super::config::{ArmConfig, ControllerConfig, ExperimentConfig};
use crate::controller::Scheme;

impl ExperimentConfig {
    /// The paper's experiment with neuroadaptive scheme `scheme`.
    pub fn scheme(scheme: Scheme) -> Self {
        Self::with_scheme(scheme)
    }

    /// The named presets besides the schemes' labels ([`Scheme::ALL`]): each is the kind of
    /// controller it runs ([`ControllerConfig::KINDS`]), and the experiment's default name.
    pub const BASELINE_PRESETS: [&'static str; 4] = [
        ControllerConfig::MODEL_BASED,
        ControllerConfig::MOTOR_PD,
        ControllerConfig::RIGID_NEUROADAPTIVE,
        ControllerConfig::JOINT_PD,
    ];

    /// Former preset names, still read for one release (`old → new`); the Python binding warns
    /// (`DeprecationWarning`) when one is used.
    pub const DEPRECATED_PRESETS: [(&'static str, &'static str); 3] = [
        ("pd", ControllerConfig::MOTOR_PD),
        ("rigid", ControllerConfig::RIGID_NEUROADAPTIVE),
        ("rigid_pd", ControllerConfig::JOINT_PD),
    ];

    /// Every preset name: the schemes' labels, then [`BASELINE_PRESETS`](Self::BASELINE_PRESETS).
    pub fn preset_names() -> Vec<&'static str> {
        Scheme::ALL.iter().map(|s| s.label()).chain(Self::BASELINE_PRESETS).collect()
    }

    /// The current name of preset `name` if it is a former one
    /// ([`DEPRECATED_PRESETS`](Self::DEPRECATED_PRESETS)).
    pub fn renamed_preset(name: &str) -> Option<&'static str> {
        Self::DEPRECATED_PRESETS.iter().find(|(old, _)| *old == name).map(|(_, new)| *new)
    }

    /// The paper's experiment with a named preset controller, named after the preset: a
    /// scheme's label ("A", "E", any case), "model_based", "motor_pd" (PD on the motor
    /// angles), "rigid_neuroadaptive" (the rigid arm's neuroadaptive controller) or "joint_pd"
    /// (PD on the joint angles of the rigid arm). The former names "pd", "rigid" and
    /// "rigid_pd" are still read, as the presets they became.
    pub fn preset(name: &str) -> Option<Self> {
        if let Some(scheme) = Scheme::from_label(name) {
            return Some(Self::scheme(scheme));
        }
        let name = Self::renamed_preset(name).unwrap_or(name);
        let rigid = |name: &str, controller| Self {
            name: name.into(),
            arm: ArmConfig::Rigid(Default::default()),
            controller,
            ..Default::default()
        };
        Some(match name {
            ControllerConfig::MODEL_BASED => {
                Self::with_controller(name, ControllerConfig::ModelBased(Default::default()))
            }
            ControllerConfig::MOTOR_PD => Self::with_controller(name, ControllerConfig::MotorPd(Default::default())),
            ControllerConfig::RIGID_NEUROADAPTIVE => {
                rigid(name, ControllerConfig::RigidNeuroadaptive(Default::default()))
            }
            ControllerConfig::JOINT_PD => rigid(name, ControllerConfig::JointPd(Default::default())),
            _ => return None,
        })
    }

    /// The paper's experiment with another controller, named `name`.
    pub fn with_controller(name: &str, controller: ControllerConfig) -> Self {
        Self { name: name.to_string(), controller, ..Self::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_baseline_preset_is_its_kind_and_names_its_experiment() {
        for name in ExperimentConfig::BASELINE_PRESETS {
            let config = ExperimentConfig::preset(name).unwrap();
            assert_eq!(config.controller.kind(), name);
            assert_eq!(config.name, name);
            assert_eq!(config.arm, config.controller.paper_arm(), "{name}");
        }
        for (old, new) in ExperimentConfig::DEPRECATED_PRESETS {
            assert_eq!(ExperimentConfig::preset(old), ExperimentConfig::preset(new), "{old}");
            assert!(!ExperimentConfig::preset_names().contains(&old));
        }
        assert_eq!(ExperimentConfig::preset("motor_pd").unwrap().controller.label(), "PD");
        assert_eq!(ExperimentConfig::preset("nope"), None);
    }

    #[test]
    fn a_scheme_preset_stores_its_scheme_and_a_toml_file_keeps_it() {
        for scheme in Scheme::ALL {
            let config = ExperimentConfig::scheme(scheme);
            let ControllerConfig::Neuroadaptive(c) = &config.controller else { panic!("{scheme:?}") };
            assert_eq!(c.scheme, Some(scheme));
            let back = ExperimentConfig::from_toml(&config.to_toml()).unwrap();
            assert_eq!(back, config);
        }
        // Absent: a controller that is no preset.
        let text = "[controller]\nkind = \"neuroadaptive\"\n";
        let ControllerConfig::Neuroadaptive(c) = ExperimentConfig::from_toml(text).unwrap().controller else {
            panic!("neuroadaptive")
        };
        assert_eq!(c.scheme, None);
    }
}
