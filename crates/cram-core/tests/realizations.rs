//! Results as distributions, torque limits by design, position-only sensing:
//! - realizations: realization 0 is the single run's bits; the others differ from it and from
//!   each other by a perturbation far below any sensor, and their band is pinned loosely;
//! - anti-windup: under a torque limit, scheme F learns from the applied torque, logs both
//!   torques, stays bounded and keeps its commands' robust part inside the limit;
//! - estimators: every kind runs a trial from quantised, noisy, delayed angles alone.
//!
//! The long studies behind the documented figures (3000 trials, K = 10) are not run here; a
//! slow variant (`cargo test --release --test realizations -- --ignored`) pins the bands at
//! trial 100.

use cram_core::controller::Scheme;
use cram_core::experiment::{ExperimentConfig, ExperimentError};
use cram_core::trial::{
    EstimatorConfig, HighGainConfig, KalmanConfig, LevantConfig, ModelObserverConfig, Quantization, SignalNoise,
    TrialMetrics,
};

fn run(config: &ExperimentConfig, trials: usize) -> Vec<TrialMetrics> {
    let mut learner = config.build().expect("valid config");
    (0..trials).map(|_| learner.run_trial(None)).collect()
}

fn realization(scheme: Scheme, k: u64) -> ExperimentConfig {
    let mut config = ExperimentConfig::scheme(scheme);
    config.trial.realization.index = k;
    config
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[test]
fn realization_zero_is_the_single_run_and_the_others_differ_slightly() {
    let single = run(&ExperimentConfig::scheme(Scheme::E), 2);
    let mut zero = realization(Scheme::E, 0);
    zero.trial.realization.seed = 12345; // the seed is irrelevant to realization 0
    assert_eq!(run(&zero, 2), single, "realization 0 keeps the single run's bits");
    let runs: Vec<Vec<TrialMetrics>> = (1..=4).map(|k| run(&realization(Scheme::E, k), 2)).collect();
    for (i, a) in runs.iter().enumerate() {
        assert_ne!(a[0], single[0], "realization {} is perturbed", i + 1);
        // 1e-12 on the initial state: trial 1 agrees with the exact run to better than 1e-5.
        let rel = (a[0].rms_tip_error / single[0].rms_tip_error - 1.0).abs();
        assert!(rel < 1e-5 && rel > 0.0, "realization {}: relative change {rel:e}", i + 1);
        for b in &runs[i + 1..] {
            assert_ne!(a[1], b[1], "two realizations with the same bits are not independent");
        }
    }
    // The same realization is reproducible.
    assert_eq!(run(&realization(Scheme::E, 3), 2), runs[2]);
}

/// K = 8 realizations of E over 5 trials: all distinct, the band tight around the single
/// run (a realization that shared state with another, or ran with other gains, would fall
/// outside it), and different seeds give different sets.
#[test]
fn realizations_of_e_form_a_tight_band_of_distinct_runs() {
    let k = 8;
    let runs: Vec<Vec<TrialMetrics>> = (0..k).map(|i| run(&realization(Scheme::E, i), 5)).collect();
    let last: Vec<f64> = runs.iter().map(|r| r[4].rms_tip_error).collect();
    let inc: Vec<f64> = runs.iter().map(|r| r[4].rms_torque_increment).collect();
    let mut distinct = last.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    assert_eq!(distinct.len(), k as usize, "every realization is its own run: {last:?}");
    let m = median(last.clone());
    // Measured (K = 10, trials 1-100): E's median RMS error is 3.0-3.4 mm at trial 5 and its
    // spread there well under 1 %; the loose pins leave room for platforms.
    assert!((2.8e-3..3.8e-3).contains(&m), "median RMS error at trial 5: {m}");
    for v in &last {
        assert!((v / m - 1.0).abs() < 0.05, "a realization far from the others: {v} vs median {m}");
    }
    let mi = median(inc);
    assert!((1.0..20.0).contains(&mi), "median RMS increment at trial 5: {mi}");
    let mut other_seed = realization(Scheme::E, 1);
    other_seed.trial.realization.seed = 99;
    assert_ne!(run(&other_seed, 5)[4], runs[1][4], "the seed chooses the perturbations");
}

#[test]
fn bad_realization_settings_name_the_field() {
    let mut config = ExperimentConfig::scheme(Scheme::E);
    config.realizations = 0;
    assert_eq!(config.validate().unwrap_err(), ExperimentError::Realizations(0));
    config.realizations = 3;
    config.validate().unwrap();
    config.trial.realization.size = 1.0;
    let e = config.validate().unwrap_err().to_string();
    assert!(e.contains("realization.size"), "{e}");
    let text = "realizations = 5\n[trial.realization]\nindex = 2\nseed = 7\n";
    let read = ExperimentConfig::from_toml(text).unwrap();
    assert_eq!((read.realizations, read.trial.realization.index, read.trial.realization.seed), (5, 2, 7));
    assert_eq!(ExperimentConfig::from_toml(&read.to_toml()).unwrap(), read);
}

fn limited(limit: f64) -> ExperimentConfig {
    let mut config = ExperimentConfig::scheme(Scheme::F);
    config.trial.actuator.torque_limit = vec![limit];
    config
}

/// Under a 40 N·m limit F saturates, logs what it commanded beside what was applied, never
/// applies more than the limit, and its robust term never pushes the command out: every
/// command beyond the limit comes from the rest of the law.
#[test]
fn f_under_a_torque_limit_logs_both_torques_and_stays_bounded() {
    let config = limited(40.0);
    let mut learner = config.build().unwrap();
    for _ in 0..2 {
        learner.run_trial(None);
    }
    let mut log = learner.new_log();
    let m = learner.run_trial(Some(&mut log)).clone();
    assert_eq!(m.status.label(), "completed", "{:?}", m.status);
    assert!(m.saturated_fraction > 0.0 && m.saturated_fraction < 0.2, "saturated {}", m.saturated_fraction);
    assert!(m.peak_torque <= 40.0);
    let n = log.len * 2;
    let (applied, command) = (&log.torque[..n], &log.torque_command[..n]);
    assert!(applied.iter().all(|u| u.abs() <= 40.0));
    let over = command.iter().filter(|u| u.abs() > 40.0).count();
    assert!(over > 0, "the command exceeds the limit somewhere (the log shows it)");
    for (a, c) in applied.iter().zip(command) {
        if c.abs() <= 40.0 {
            assert_eq!(a, c, "within the limit the command is applied as it is");
        }
    }
    // Bounded learning: the same number of trials without the limit learns weights of the
    // same order (no wind-up of Γ3 against a torque the plant never received).
    let free = run(&ExperimentConfig::scheme(Scheme::F), 3);
    assert!(m.weight_norm < 5.0 * free[2].weight_norm.max(1.0), "{} vs {}", m.weight_norm, free[2].weight_norm);
    assert!(m.rms_tip_error < 1.5 * free[2].rms_tip_error, "{} vs {}", m.rms_tip_error, free[2].rms_tip_error);
}

/// The anti-windup flags change nothing without a limit, and with one, r3 from the applied
/// torque is what keeps Γ3 from winding up (the flags off: larger weights at the same trial).
#[test]
fn anti_windup_acts_only_under_saturation() {
    let mut off = ExperimentConfig::scheme(Scheme::F);
    if let cram_core::experiment::ControllerConfig::Neuroadaptive(c) = &mut off.controller {
        c.modifications.applied_torque_error = false;
        c.modifications.limited_robust_torque = false;
    }
    assert_eq!(run(&off, 2), run(&ExperimentConfig::scheme(Scheme::F), 2), "no limit: the same bits");
    let mut off_limited = off.clone();
    off_limited.trial.actuator.torque_limit = vec![40.0];
    let with = run(&limited(40.0), 10);
    let without = run(&off_limited, 10);
    assert!(
        with[9].weight_norm < without[9].weight_norm,
        "anti-windup keeps the weights smaller: {} vs {}",
        with[9].weight_norm,
        without[9].weight_norm
    );
}

fn encoders(estimator: EstimatorConfig) -> ExperimentConfig {
    let mut config = ExperimentConfig::scheme(Scheme::F);
    let step = std::f64::consts::TAU / f64::from(1u32 << 17);
    let sensors = &mut config.trial.sensors;
    sensors.seed = 3;
    sensors.noise = SignalNoise { theta: 1e-5, phi: 1e-5, ..Default::default() };
    sensors.quantization = Quantization { theta: step, phi: step };
    sensors.delay = 1;
    config.trial.estimator = estimator;
    config
}

/// Position-only sensing: every estimator runs F from 2^17-count encoders with noise and one
/// period of delay; the observer on the arm's model tracks like the ideal sensors, the
/// kinematic estimators chatter (Levant's differentiator diverges at 1 ms).
#[test]
fn every_estimator_drives_f_from_encoders_alone() {
    let ideal = run(&ExperimentConfig::scheme(Scheme::F), 1)[0].clone();
    let kinds = [
        EstimatorConfig::Kalman(KalmanConfig::default()),
        EstimatorConfig::Levant(LevantConfig::default()),
        EstimatorConfig::HighGain(HighGainConfig::default()),
        EstimatorConfig::Model(ModelObserverConfig::default()),
    ];
    for kind in kinds {
        let m = run(&encoders(kind), 1)[0].clone();
        println!("{kind:?}: {m:?}");
        assert!(m.rms_tip_error.is_finite() && m.rms_torque_increment.is_finite(), "{kind:?}");
        if let EstimatorConfig::Model(_) = kind {
            assert_eq!(m.status.label(), "completed", "{kind:?}: {:?}", m.status);
            assert!(m.rms_tip_error < 1.5 * ideal.rms_tip_error, "{} vs {}", m.rms_tip_error, ideal.rms_tip_error);
            assert!(m.rms_torque_increment < 2.0, "increment {}", m.rms_torque_increment);
        } else {
            assert!(m.rms_torque_increment > 2.0, "{kind:?}: increment {}", m.rms_torque_increment);
        }
    }
    let text = "[trial.estimator]\nkind = \"model\"\nbandwidth = 30.0\n";
    let read = ExperimentConfig::from_toml(text).unwrap();
    assert_eq!(read.trial.estimator, EstimatorConfig::Model(ModelObserverConfig { bandwidth: 30.0 }));
    let bad = ExperimentConfig::from_toml("[trial.estimator]\nkind = \"model\"\nbandwidth = 1e4\n").unwrap();
    assert!(bad.validate().unwrap_err().to_string().contains("estimator.bandwidth"));
}

/// The slow variant: K = 10 realizations of E and F over 100 trials, bands pinned loosely
/// around the study's figures (`docs/experiment.md`).
#[test]
#[ignore = "slow: 2000 trials; run with --ignored in release"]
fn bands_at_trial_100_match_the_study() {
    // The study (K = 10): E 2.44 [2.44, 2.47] mm, 8.5 [6.6, 9.9] N·m; F 2.32 [2.31, 2.32] mm,
    // 0.69 [0.68, 0.69] N·m.
    for (scheme, error_mm, increment) in [(Scheme::E, (2.3, 2.6), (5.0, 12.0)), (Scheme::F, (2.2, 2.45), (0.6, 0.8))] {
        let runs: Vec<Vec<TrialMetrics>> = (0..10).map(|k| run(&realization(scheme, k), 100)).collect();
        let e = median(runs.iter().map(|r| r[99].rms_tip_error * 1e3).collect());
        let i = median(runs.iter().map(|r| r[99].rms_torque_increment).collect());
        println!("{scheme:?}: median error {e} mm, increment {i} N·m");
        assert!((error_mm.0..error_mm.1).contains(&e), "{scheme:?} error {e}");
        assert!((increment.0..increment.1).contains(&i), "{scheme:?} increment {i}");
    }
}

/// Remove every key named in `names` from a JSON tree.
fn strip(value: &mut serde_json::Value, names: &[&str]) {
    match value {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| !names.contains(&k.as_str()));
            map.values_mut().for_each(|v| strip(v, names));
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(|v| strip(v, names)),
        _ => {}
    }
}

/// A checkpoint written before the anti-windup fields and the realization settings existed
/// (the same checkpoint with those keys removed) still loads, and resumes as the scheme it
/// was: F without the two flags, bit for bit.
#[test]
fn checkpoints_from_before_the_new_fields_still_load() {
    use cram_core::container;
    use cram_core::experiment::AnyLearner;
    let mut config = ExperimentConfig::scheme(Scheme::F);
    config.trials = 3;
    let mut learner = config.build().unwrap();
    learner.run_trial(None);
    let bytes = learner.checkpoint_bytes(&config);
    let mut doc: serde_json::Value =
        serde_json::from_slice(&bytes[container::HEADER_LEN..bytes.len() - container::TRAILER_LEN]).unwrap();
    let added = ["applied_torque_error", "limited_robust_torque", "applied", "torque_limit", "realizations"];
    strip(&mut doc, &added);
    strip(&mut doc, &["realization", "estimator", "torque_command"]);
    let old = container::frame(b"CRAMLRN\0", 1, &serde_json::to_vec(&doc).unwrap());
    let (read, mut resumed) = AnyLearner::from_checkpoint_bytes(&old).expect("an older checkpoint loads");
    assert_eq!(read.realizations, 1);
    let mut expected = config.clone();
    if let cram_core::experiment::ControllerConfig::Neuroadaptive(c) = &mut expected.controller {
        c.modifications.applied_torque_error = false;
        c.modifications.limited_robust_torque = false;
    }
    assert_eq!(read, expected, "the old file's scheme: F without the anti-windup flags");
    let mut fresh = expected.build().unwrap();
    fresh.run_trial(None);
    assert_eq!(resumed.run_trial(None), fresh.run_trial(None));
}

/// On encoders that round the 1e-12 perturbation away, realizations still differ: each draws
/// its own sensor noise (realization 0 keeps the single run's noise).
#[test]
fn realizations_on_noisy_encoders_draw_their_own_noise() {
    let base = encoders(EstimatorConfig::Model(ModelObserverConfig::default()));
    let single = run(&base, 1);
    let mut r0 = base.clone();
    r0.trial.realization.seed = 5;
    assert_eq!(run(&r0, 1), single, "realization 0: the single run's noise");
    let mut r1 = base.clone();
    r1.trial.realization.index = 1;
    let mut r2 = base.clone();
    r2.trial.realization.index = 2;
    let (a, b) = (run(&r1, 1), run(&r2, 1));
    assert_ne!(a, single);
    assert_ne!(a, b, "two realizations on the same noisy encoders are not independent");
    let mut exact = r1.clone();
    exact.trial.realization.size = 0.0;
    assert_ne!(run(&exact, 1), single, "the noise differs even without the perturbation");
}
