//! The rigid-robot controller of Section 2 and its variants on the rigid arm.

use cram_core::controller::{JointPdConfig, RigidNeuroadaptiveConfig, RobustTerm};
use cram_core::experiment::{ArmConfig, ControllerConfig, ExperimentConfig};
use cram_core::trial::{TrialMetrics, TrialStatus};

fn rigid(name: &str, controller: ControllerConfig) -> ExperimentConfig {
    ExperimentConfig { name: name.into(), arm: ArmConfig::Rigid(Default::default()), controller, ..Default::default() }
}

fn run(config: &ExperimentConfig, trials: usize) -> Vec<TrialMetrics> {
    let mut learner = config.build().unwrap();
    (0..trials).map(|_| learner.run_trial(None)).collect()
}

#[test]
fn rigid_neuroadaptive_learns_and_beats_pd() {
    let runs = run(&rigid("rigid", ControllerConfig::RigidNeuroadaptive(Default::default())), 20);
    assert!(runs.iter().all(|m| m.status == TrialStatus::Completed));
    // With the paper's gains the rigid arm learns slowly (15.7 -> 15.0 mm over 20 trials).
    assert!(
        runs[19].rms_tip_error < 0.99 * runs[0].rms_tip_error,
        "{} -> {}",
        runs[0].rms_tip_error,
        runs[19].rms_tip_error
    );
    // Against PD with the same feedback (u = −G(Λe + ė) is PD with Kp = GΛ, Kd = G): what the
    // network adds. (The default JointPd is far stiffer than the paper's G = Λ = 2I.)
    let c = RigidNeuroadaptiveConfig::<2>::default();
    let same_feedback = JointPdConfig { kp: c.g.component_mul(&c.lambda), kd: c.g };
    let pd = run(&rigid("pd", ControllerConfig::JointPd(same_feedback)), 1);
    assert!(
        runs[19].rms_tip_error < pd[0].rms_tip_error,
        "learned {} vs PD {}",
        runs[19].rms_tip_error,
        pd[0].rms_tip_error
    );
}

#[test]
fn every_variant_of_section_2_stays_bounded() {
    let base = RigidNeuroadaptiveConfig::<2> {
        optimal_factor: false,
        online_learning: false,
        alpha_leakage: false,
        robust: RobustTerm::None,
        ..Default::default()
    };
    let variants: Vec<(&str, RigidNeuroadaptiveConfig<2>)> = vec![
        ("dead-band (13)", RigidNeuroadaptiveConfig { nu: 0.0, dead_band: Some(0.05), ..base.clone() }),
        ("min-max (14)", RigidNeuroadaptiveConfig { robust: RobustTerm::MinMax { d_max: 0.5 }, ..base.clone() }),
        ("saturation (18)", RigidNeuroadaptiveConfig { robust: RobustTerm::Saturation { d_max: 0.5 }, ..base.clone() }),
        ("smooth (23)", RigidNeuroadaptiveConfig { robust: RobustTerm::Smooth { d_max: 0.5 }, ..base.clone() }),
        ("e-modification (25)", base.clone()),
        ("optimal (34)", RigidNeuroadaptiveConfig { optimal_factor: true, ..base.clone() }),
        ("on-line (40)", RigidNeuroadaptiveConfig { online_learning: true, ..base.clone() }),
        (
            "modelling-error robust (46)",
            RigidNeuroadaptiveConfig { online_learning: true, robust: RobustTerm::ModellingError, ..base.clone() },
        ),
    ];
    let plain = run(&rigid("plain", ControllerConfig::RigidNeuroadaptive(base.clone())), 5)[4].rms_tip_error;
    for (name, c) in variants {
        let runs = run(&rigid(name, ControllerConfig::RigidNeuroadaptive(c)), 5);
        println!("{name:28} trial 1 {:.3e}  trial 5 {:.3e}", runs[0].rms_tip_error, runs[4].rms_tip_error);
        for m in &runs {
            assert_eq!(m.status, TrialStatus::Completed, "{name}");
            assert!(m.rms_tip_error < 0.2 && m.weight_norm.is_finite(), "{name}: {m:?}");
        }
        if name.contains("robust (46)") || name.starts_with("saturation") || name.starts_with("min-max") {
            // A robust term only ever helps tracking over the plain update.
            assert!(runs[4].rms_tip_error < plain, "{name}: {} vs plain {plain}", runs[4].rms_tip_error);
        }
    }
}

#[test]
fn rigid_controller_on_an_elastic_arm_is_rejected() {
    let config = ExperimentConfig::with_controller("x", ControllerConfig::RigidNeuroadaptive(Default::default()));
    let err = config.build().unwrap_err().to_string();
    assert!(err.contains("rigid") && err.contains("elastic"), "{err}");
}
