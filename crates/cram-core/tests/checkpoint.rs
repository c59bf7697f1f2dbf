//! Learner checkpoints: resuming gives results bitwise identical to never stopping;
//! damaged files give clear errors.

use cram_core::container::ContainerError;
use cram_core::controller::Scheme;
use cram_core::experiment::{AnyLearner, ArmConfig, ControllerConfig, ExperimentConfig, ExperimentError};
use cram_core::trial::TrialMetrics;

fn resume_matches(config: ExperimentConfig) {
    let mut straight = config.build().unwrap();
    let mut stopped = config.build().unwrap();
    for _ in 0..2 {
        straight.run_trial(None);
        stopped.run_trial(None);
    }
    let bytes = stopped.checkpoint_bytes(&config);
    drop(stopped);
    let (restored_config, mut resumed) = AnyLearner::from_checkpoint_bytes(&bytes).unwrap();
    assert_eq!(restored_config, config);
    assert_eq!(resumed.history(), straight.history());
    let mut log_a = straight.new_log();
    let mut log_b = resumed.new_log();
    for _ in 0..2 {
        let a = straight.run_trial(Some(&mut log_a));
        let b = resumed.run_trial(Some(&mut log_b));
        assert_eq!(a, b, "{}", config.name);
        assert_eq!(a.rms_tip_error.to_bits(), b.rms_tip_error.to_bits());
    }
    assert_eq!(log_a, log_b);
}

#[test]
fn resumed_learners_match_uninterrupted_ones() {
    resume_matches(ExperimentConfig::scheme(Scheme::E));
    resume_matches(ExperimentConfig::scheme(Scheme::C));
    resume_matches(ExperimentConfig::with_controller("mb", ControllerConfig::ModelBased(Default::default())));
    resume_matches(ExperimentConfig {
        name: "rigid".into(),
        arm: ArmConfig::Rigid(Default::default()),
        controller: ControllerConfig::RigidNeuroadaptive(Default::default()),
        ..Default::default()
    });
}

#[test]
fn networks_of_different_index_geometry_share_nothing_and_resume() {
    use cram_core::controller::NeuroadaptiveConfig;
    use cram_core::trial::TrialStatus;
    // Γ2 with other cell sizes, Γ3 with other layers: neither may take Γ1's positions (which
    // would fail the evaluation), before and after a reload.
    let mut c = NeuroadaptiveConfig::<2>::paper(Scheme::E);
    c.networks[1].cell_rate *= 1.5;
    c.networks[2].layers = 17;
    let config = ExperimentConfig::with_controller("mixed", ControllerConfig::Neuroadaptive(c));
    let mut learner = config.build().unwrap();
    let m = learner.run_trial(None);
    assert_eq!(m.status, TrialStatus::Completed, "{:?}", m.status);
    resume_matches(config);
}

#[test]
fn damaged_checkpoints_are_named() {
    let config = ExperimentConfig::scheme(Scheme::E);
    let mut learner = config.build().unwrap();
    learner.run_trial(None);
    let bytes = learner.checkpoint_bytes(&config);
    let err = |b: &[u8]| match AnyLearner::from_checkpoint_bytes(b) {
        Err(ExperimentError::Checkpoint(e)) => e,
        Err(other) => panic!("expected a checkpoint error, got {other}"),
        Ok(_) => panic!("damaged checkpoint loaded"),
    };
    assert!(matches!(err(&bytes[..bytes.len() / 2]), ContainerError::Truncated { .. }));
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    assert!(matches!(err(&flipped), ContainerError::Checksum { .. }));
    let mut future = bytes.clone();
    future[8..12].copy_from_slice(&99u32.to_le_bytes());
    let e = err(&future);
    assert!(matches!(e, ContainerError::Version { found: 99, .. }), "{e}");
    assert!(e.to_string().contains("99"));
    assert!(matches!(err(b"not a checkpoint at all"), ContainerError::Magic { .. }));
}

#[test]
fn save_is_atomic_and_load_round_trips() {
    let dir = std::env::temp_dir().join(format!("cram-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("learner.ckpt");
    let config = ExperimentConfig::scheme(Scheme::D);
    let mut learner = config.build().unwrap();
    learner.run_trial(None);
    learner.save(&config, &path).unwrap();
    let (_, loaded) = AnyLearner::load(&path).unwrap();
    assert_eq!(loaded.history(), learner.history());
    // Only the checkpoint is left: the temporary file was renamed over it.
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("learner.ckpt")]);
    // A failed save leaves the old checkpoint intact.
    let bad = dir.join("missing-dir").join("learner.ckpt");
    assert!(learner.save(&config, &bad).is_err());
    assert!(AnyLearner::load(&path).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The history of a run that never stopped as a checkpoint written before the RMS joint error
/// existed holds it: that metric undefined (NaN) in every trial, the others as they were.
fn as_written_before_the_joint_error(history: &[TrialMetrics]) -> Vec<TrialMetrics> {
    history.iter().map(|m| TrialMetrics { rms_joint_error: f64::NAN, ..m.clone() }).collect()
}

/// Checkpoints written by the first checkpoint format (version 1, FNV-1a checksum), kept as
/// fixtures: each still loads, and resuming it gives the trial a run that never stopped gives.
#[test]
fn version_1_checkpoints_still_load_and_resume_bitwise() {
    for file in ["old_E.ckpt", "old_F.ckpt"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(file);
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 1, "{file} is a version 1 file");
        let (config, mut resumed) = AnyLearner::load(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(resumed.trials_run(), 2, "{file}");
        let mut straight = config.build().unwrap();
        for _ in 0..2 {
            straight.run_trial(None);
        }
        // The file's own config (a preset may have changed since): a neuroadaptive scheme.
        assert!(matches!(config.controller, ControllerConfig::Neuroadaptive(_)), "{file}");
        assert!(straight.history().iter().all(|m| m.rms_joint_error > 0.0), "{file}");
        assert_eq!(resumed.history(), as_written_before_the_joint_error(straight.history()), "{file}");
        let (a, b) = (straight.run_trial(None), resumed.run_trial(None));
        assert_eq!(a.rms_tip_error.to_bits(), b.rms_tip_error.to_bits(), "{file}");
        assert_eq!(a, b, "{file}");
    }
    // A controller's checkpoint (no history) of the same format.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/old_E.ctl");
    let (config, controller) = cram_core::experiment::AnyController::load(&path).unwrap();
    assert_eq!(controller.kind(), "neuroadaptive");
    assert!(controller.stored_cells() > 0);
    // Written before configs carried the scheme: the label is absent, the rest is scheme E.
    let mut e = ExperimentConfig::scheme(Scheme::E).controller;
    if let ControllerConfig::Neuroadaptive(c) = &mut e {
        c.scheme = None;
    }
    assert_eq!(config.controller, e);
}

/// Checkpoints of an elastic and a rigid arm with every link parameter off its default,
/// written before the link parameters were one struct held flattened in each arm's config:
/// they load to those values, resume as a run that never stopped, and save the same bytes
/// (the config's shape in files did not change).
#[test]
fn checkpoints_written_before_the_link_fields_were_folded_still_load() {
    use cram_core::plant::LinkConfig;
    use nalgebra::Vector2;
    let links = LinkConfig {
        link_masses: Vector2::new(1.2, 0.9),
        tip_masses: Vector2::new(1.5, 0.5),
        lengths: Vector2::new(0.9, 0.8),
        gravity: 0.5,
    };
    for file in ["links_elastic.ckpt", "links_rigid.ckpt"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(file);
        let bytes = std::fs::read(&path).unwrap();
        let (config, mut resumed) = AnyLearner::load(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        match &config.arm {
            ArmConfig::Elastic(a) => {
                assert_eq!(a.links, links, "{file}");
                assert_eq!(a.stiffness, Vector2::new(30.0, 20.0), "{file}");
            }
            ArmConfig::Rigid(a) => {
                assert_eq!(a.links, links, "{file}");
                assert_eq!(a.motor_inertias, Vector2::new(0.3, 0.1), "{file}");
            }
        }
        assert_eq!(resumed.checkpoint_bytes(&config), bytes, "{file}");
        assert_eq!(resumed.trials_run(), 1, "{file}");
        let mut straight = config.build().unwrap();
        straight.run_trial(None);
        assert_eq!(resumed.history(), as_written_before_the_joint_error(straight.history()), "{file}");
        assert_eq!(straight.run_trial(None), resumed.run_trial(None), "{file}");
    }
}

#[test]
fn checkpoints_are_written_as_version_2_closed_by_crc32c() {
    let config = ExperimentConfig::scheme(Scheme::E);
    let bytes = config.build().unwrap().checkpoint_bytes(&config);
    assert_eq!(&bytes[8..12], &2u32.to_le_bytes());
    let (version, payload) = cram_core::container::unframe("learner checkpoint", b"CRAMLRN\0", 2, &bytes).unwrap();
    assert_eq!(version, 2);
    assert_eq!(bytes.len(), cram_core::container::HEADER_LEN + payload.len() + 4);
    assert_eq!(&bytes[bytes.len() - 4..], &cram_core::container::Checksum::Crc32c.compute(payload).to_le_bytes()[..4]);
    // The same payload closed as version 1 (FNV-1a 64) still loads, to the same config.
    let old = cram_core::container::frame(b"CRAMLRN\0", 1, payload);
    assert_eq!(AnyLearner::from_checkpoint_bytes(&old).unwrap().0, config);
}

#[test]
fn a_flipped_bit_in_an_old_fixture_is_detected() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/old_E.ckpt");
    let mut bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[8..12], &1u32.to_le_bytes());
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x01;
    match AnyLearner::from_checkpoint_bytes(&bytes) {
        Err(ExperimentError::Checkpoint(ContainerError::Checksum { checksum, .. })) => {
            assert_eq!(checksum, "FNV-1a 64 checksum")
        }
        Err(other) => panic!("expected a checksum error, got {other}"),
        Ok(_) => panic!("a damaged checkpoint loaded"),
    }
}
