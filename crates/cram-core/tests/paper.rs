//! The paper's experiment (`docs/experiment.md`): schemes A–E over 100 learning trials of the
//! catching task, the baselines, the plain-CMAC claim, long runs, determinism, divergence.

use std::collections::HashMap;
use std::sync::OnceLock;

use cram_core::controller::{MotorPdConfig, NeuroadaptiveConfig, Scheme};
use cram_core::experiment::{ControllerConfig, ExperimentConfig};
use cram_core::network::BasisKind;
use cram_core::trial::{TrialMetrics, TrialStatus};

fn run(config: &ExperimentConfig, trials: usize) -> Vec<TrialMetrics> {
    let mut learner = config.build().expect("valid config");
    (0..trials).map(|_| learner.run_trial(None)).collect()
}

/// 100 trials of every scheme, computed once (in parallel) for all tests of this file.
fn paper_runs() -> &'static HashMap<Scheme, Vec<TrialMetrics>> {
    static RUNS: OnceLock<HashMap<Scheme, Vec<TrialMetrics>>> = OnceLock::new();
    RUNS.get_or_init(|| {
        std::thread::scope(|s| {
            let handles: Vec<_> = Scheme::ALL
                .iter()
                .map(|&scheme| s.spawn(move || (scheme, run(&ExperimentConfig::scheme(scheme), 100))))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        })
    })
}

fn rms(runs: &[TrialMetrics], trial: usize) -> f64 {
    runs[trial - 1].rms_tip_error
}

#[test]
fn every_scheme_stays_bounded_for_100_trials() {
    for (scheme, runs) in paper_runs() {
        for (k, m) in runs.iter().enumerate() {
            assert_eq!(m.status, TrialStatus::Completed, "scheme {scheme:?} trial {}", k + 1);
            assert!(m.rms_tip_error.is_finite() && m.rms_tip_error < 0.1, "scheme {scheme:?} trial {}: {m:?}", k + 1);
            assert!(m.weight_norm.is_finite());
        }
    }
}

#[test]
fn learning_curve_ordering_at_trial_100() {
    let r = paper_runs();
    let at = |s| rms(&r[&s], 100);
    for line in Scheme::ALL.map(|s| format!("{s:?}: {:.3e} {:.3e} {:.3e}", rms(&r[&s], 1), rms(&r[&s], 10), at(s))) {
        println!("{line}");
    }
    // The robust term's large drop (Fig. 6): D and E at least 5× below A, B and C.
    for robust in [Scheme::D, Scheme::E] {
        for plain in [Scheme::A, Scheme::B, Scheme::C] {
            assert!(5.0 * at(robust) < at(plain), "{robust:?} {} vs {plain:?} {}", at(robust), at(plain));
        }
    }
    assert!(at(Scheme::E) <= at(Scheme::D), "E {} > D {}", at(Scheme::E), at(Scheme::D));
    assert!(at(Scheme::B) <= at(Scheme::A), "B {} > A {}", at(Scheme::B), at(Scheme::A));
}

#[test]
fn scheme_e_improves_on_its_first_trial() {
    let e = &paper_runs()[&Scheme::E];
    assert!(rms(e, 100) < 0.8 * rms(e, 1), "first {} last {}", rms(e, 1), rms(e, 100));
}

#[test]
fn model_based_beats_e_on_trial_1_and_pd_is_worse_at_trial_100() {
    let mb = ExperimentConfig::with_controller("mb", ControllerConfig::ModelBased(Default::default()));
    let mb = run(&mb, 1);
    let e = &paper_runs()[&Scheme::E];
    assert!(
        mb[0].rms_tip_error < e[0].rms_tip_error,
        "model-based {} vs E {}",
        mb[0].rms_tip_error,
        e[0].rms_tip_error
    );
    // Model-based backstepping tracks the catching task well under 0.01 mm RMS (`docs/controllers.md`).
    assert!(mb[0].rms_tip_error < 2e-5, "model-based {}", mb[0].rms_tip_error);
    let pd = ExperimentConfig::with_controller("pd", ControllerConfig::MotorPd(MotorPdConfig::default()));
    let pd = run(&pd, 1);
    assert!(pd[0].rms_tip_error > rms(e, 100), "PD {} vs E {}", pd[0].rms_tip_error, rms(e, 100));
    // PD vibrates: its residual vibration in the hold phase is far above E's.
    assert!(pd[0].residual_vibration > 2.0 * e[99].residual_vibration);
}

#[test]
fn runs_are_bitwise_deterministic() {
    let config = ExperimentConfig::scheme(Scheme::E);
    let a = run(&config, 3);
    let b = run(&config, 3);
    assert_eq!(a, b);
    assert_eq!(a[2].rms_tip_error.to_bits(), b[2].rms_tip_error.to_bits());
}

#[test]
fn plain_cmac_basis_on_the_elastic_arm() {
    // The paper (Section 4) says hypercube CMAC bases destabilise an elastic robot. With the
    // spline basis of (95) (smooth, zero on cell boundaries) and the index taken from the
    // desired trajectory, scheme E without the RBF factor stays stable on the catching task:
    // the claim does not carry over to this network. This records that behaviour.
    let mut c = NeuroadaptiveConfig::<2>::paper(Scheme::E);
    for n in &mut c.networks {
        n.basis = BasisKind::Cmac;
    }
    let config = ExperimentConfig::with_controller("E-cmac", ControllerConfig::Neuroadaptive(c));
    let runs = run(&config, 30);
    let cram = &paper_runs()[&Scheme::E];
    println!(
        "plain spline CMAC, scheme E, trials 1/10/30: {:.3e} {:.3e} {:.3e} (CRAM {:.3e} {:.3e} {:.3e})",
        rms(&runs, 1),
        rms(&runs, 10),
        rms(&runs, 30),
        rms(cram, 1),
        rms(cram, 10),
        rms(cram, 30)
    );
    assert!(runs.iter().all(|m| m.status == TrialStatus::Completed));
    let ratio = rms(&runs, 30) / rms(cram, 30);
    assert!((0.5..2.0).contains(&ratio), "spline CMAC / CRAM at trial 30 = {ratio}");
}

#[test]
fn binary_hypercube_cmac_on_the_elastic_arm() {
    // Albus's hypercube CMAC (binary cells, F̄_j = 1/L): the paper (Section 4) claims such bases
    // destabilise an elastic robot, because the network output, hence the torque, jumps every
    // time a layer changes cell. Scheme E with the binary basis for 30 trials; this records
    // what happens (see the printed figures and the observation below).
    let mut c = NeuroadaptiveConfig::<2>::paper(Scheme::E);
    for n in &mut c.networks {
        n.basis = BasisKind::Binary;
    }
    let config = ExperimentConfig::with_controller("E-binary", ControllerConfig::Neuroadaptive(c));
    let runs = run(&config, 30);
    let cram = &paper_runs()[&Scheme::E];
    for k in [1, 2, 5, 10, 20, 30] {
        let (b, c) = (&runs[k - 1], &cram[k - 1]);
        println!(
            "binary CMAC, scheme E, trial {k}: {:?} rms tip {:.3e} (CRAM {:.3e}), rms du {:.3e} (CRAM {:.3e})",
            b.status, b.rms_tip_error, c.rms_tip_error, b.rms_torque_increment, c.rms_torque_increment
        );
    }
    // Observed: every trial completes; the binary network learns, more slowly than CRAM (trial
    // 30: 3.2e-3 m against 2.9e-3 m), and its RMS torque increment stays of CRAM's order (no
    // chatter): with the index taken from the desired trajectory and 25 layers, a cell change
    // moves the output by 1/25 of a weight difference, which the elastic joints filter. The
    // paper's claim is not reproduced here.
    assert!(runs.iter().all(|m| m.status == TrialStatus::Completed));
    let tip = rms(&runs, 30) / rms(cram, 30);
    assert!((0.8..1.5).contains(&tip), "binary / CRAM rms tip error at trial 30 = {tip}");
    assert!(rms(&runs, 30) < rms(&runs, 1), "the binary network still learns");
    let du = runs[29].rms_torque_increment / cram[29].rms_torque_increment;
    assert!((0.5..2.0).contains(&du), "binary / CRAM rms torque increment at trial 30 = {du}");
}

#[test]
fn unstable_config_ends_diverged_without_nan() {
    let mut c = NeuroadaptiveConfig::<2>::paper(Scheme::A);
    c.beta = 1e6;
    c.g3 *= 1e4;
    let config = ExperimentConfig::with_controller("unstable", ControllerConfig::Neuroadaptive(c));
    let mut learner = config.build().unwrap();
    let mut log = learner.new_log();
    let m = learner.run_trial(Some(&mut log));
    match &m.status {
        TrialStatus::Diverged { time, message } => {
            assert!(*time < 7.55, "{message}");
            assert!(message.contains("left the bound") || message.contains("non-finite"), "{message}");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    assert!(log.len < log.capacity(), "the trial stopped early");
    for v in [&log.theta, &log.torque, &log.tip, &log.z_norm] {
        assert!(v[..log.len * (v.len() / log.capacity().max(1)).max(1)].iter().all(|x| x.is_finite()));
    }
    assert!(m.rms_tip_error.is_finite());
}

#[test]
fn scheme_e_completes_1000_trials_but_its_chatter_and_weights_grow() {
    // Under the paper's one-period delay of the on-line errors, E completes 1000 trials and
    // keeps tracking, but its robust terms chatter more and more and its weights keep growing
    // (it diverges near trial 1330, past this test). The claim "weights stay bounded over
    // thousands of trials" holds for our scheme F (tests/smooth.rs), not for E. This pins
    // what E does.
    let config = ExperimentConfig::scheme(Scheme::E);
    let runs = run(&config, 1000);
    assert!(runs.iter().all(|m| m.status == TrialStatus::Completed));
    let w = |k: usize| runs[k - 1].weight_norm;
    println!("weight norm at 100/500/1000: {} {} {}", w(100), w(500), w(1000));
    let peak_first: f64 = runs[..500].iter().map(|m| m.weight_norm).fold(0.0, f64::max);
    let peak_second: f64 = runs[500..].iter().map(|m| m.weight_norm).fold(0.0, f64::max);
    assert!(peak_second > 1.25 * peak_first, "weights bounded: {peak_first} then {peak_second}");
    let chatter = |range: std::ops::Range<usize>| {
        runs[range.clone()].iter().map(|m| m.rms_torque_increment).sum::<f64>() / range.len() as f64
    };
    let (early, late) = (chatter(90..100), chatter(900..1000));
    println!("rms torque increment, trials 91-100: {early}, 901-1000: {late}");
    assert!(late > 5.0 * early, "chatter {early} then {late}");
    // The tracking itself keeps improving meanwhile.
    assert!(runs[999].rms_tip_error < runs[99].rms_tip_error);
}
