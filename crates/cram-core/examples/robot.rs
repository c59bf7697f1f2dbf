//! Learning curves of one controller on an elastic-joint arm read from a URDF file, in joint
//! space: a point-to-point move of every joint from the middle of its range.
//!
//! `cargo run --release --example robot -- PATH.urdf CONTROLLER TRIALS [STIFFNESS] [MOTOR_INERTIA] [MOVE] [TIP] [CELL_ACCEL] [REALIZATION]`
//! with CONTROLLER one of `pd` (the paper's gains), `pd_bandwidth` (the paper's PD bandwidth
//! on this arm's inertias), `model_based`, `A`…`F`; STIFFNESS in N·m/rad and MOTOR_INERTIA
//! in kg·m² (after the gear): one value for every joint or a comma-separated one per joint
//! (defaults 1e4 and 0.5); MOVE the joint excursion,
//! rad (default 0.3, over 2 s, then a 1 s hold); TIP the tip link (`-` for the default);
//! CELL_ACCEL the networks' acceleration cell size, rad/s² (0 or absent: F's fitted one);
//! REALIZATION the realization index (default 0: the exact initial state). Scheme
//! F's gains are fitted to the arm, the move and the effort limits (`NeuroadaptiveConfig::fitted_within`). The URDF's effort limits
//! are the actuator's torque limits. Prints per trial: status, RMS joint error (rad), RMS tip
//! error (m), RMS torque increment, peak |u|/effort limit, saturated fraction.

use cram_core::controller::{
    FeedbackLaw, ModelBased, ModelBasedConfig, MotorPd, MotorPdConfig, Neuroadaptive, NeuroadaptiveConfig, Scheme,
};
use cram_core::plant::{ElasticArm, ElasticArmConfig, ElasticState, UrdfChain};
use cram_core::trajectory::{PointToPoint, PointToPointConfig, Trajectory};
use cram_core::trial::{ActuatorConfig, Learner, TrialConfig};
use nalgebra::{SVector, Vector3};

struct Args {
    chain: UrdfChain,
    controller: String,
    trials: usize,
    stiffness: Vec<f64>,
    motor_inertia: Vec<f64>,
    excursion: f64,
    cell_accel: Option<f64>,
    realization: u64,
}

/// A move of every joint by `excursion` from the middle of its range (within it) in 2 s, then
/// a 1 s hold.
fn trajectory_of<const N: usize>(a: &Args) -> PointToPoint<N> {
    let start = SVector::<f64, N>::from_fn(|i, _| {
        let (lo, hi) = a.chain.joints[i].range;
        if lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            0.0
        }
    });
    let goal = SVector::<f64, N>::from_fn(|i, _| {
        let (lo, hi) = a.chain.joints[i].range;
        (start[i] + a.excursion).min(hi - 1e-3).max(lo + 1e-3)
    });
    PointToPoint::new(PointToPointConfig { start, goal, move_time: 2.0, hold_time: 1.0, blend: Default::default() })
        .expect("valid move")
}

fn run<const N: usize, L: FeedbackLaw<N, State = ElasticState<N>> + Clone>(
    a: &Args,
    arm: ElasticArm<N>,
    controller: L,
) {
    let trajectory = trajectory_of::<N>(a);
    let effort: Vec<f64> = a.chain.joints.iter().map(|j| j.effort).collect();
    let velocity: Vec<f64> = a.chain.joints.iter().map(|j| j.velocity).collect();
    // The file's limits where every joint has one, as a URDF arm in a config gets them.
    let all_finite = |v: &[f64]| if v.iter().all(|x| x.is_finite()) { v.to_vec() } else { vec![] };
    let mut config = TrialConfig {
        actuator: ActuatorConfig {
            torque_limit: all_finite(&effort),
            speed_limit: all_finite(&velocity),
            ..Default::default()
        },
        ..Default::default()
    };
    config.realization.index = a.realization;
    let mut learner = Learner::new(arm, controller, trajectory, config);
    let started = std::time::Instant::now();
    for k in 1..=a.trials {
        let mut log = learner.new_log();
        let m = learner.run_trial(Some(&mut log)).clone();
        let rows = log.len.max(1);
        let sq: f64 = log.theta.iter().zip(&log.theta_d).map(|(x, d)| (x - d).powi(2)).sum();
        let rms_joint = (sq / rows as f64).sqrt();
        let peak_ratio = (0..log.len)
            .flat_map(|r| (0..N).map(move |j| (r, j)))
            .map(|(r, j)| log.torque[r * N + j].abs() / effort[j])
            .fold(0.0, f64::max);
        println!(
            "{} {k} {} cells {} rms_joint_error {rms_joint:.4e} rms_tip_error {:.4e} rms_torque_increment {:.4e} peak_torque_over_limit {peak_ratio:.3} saturated_fraction {:.4} {}",
            a.controller,
            m.status.label(),
            m.stored_cells,
            m.rms_tip_error,
            m.rms_torque_increment,
            m.saturated_fraction,
            m.status.message().unwrap_or("")
        );
    }
    let steps = learner.history.iter().map(|m| m.steps).sum::<usize>().max(1);
    eprintln!(
        "{} trials in {:.2} s ({:.2} µs per control period, K = {:?}, J = {:?})",
        a.trials,
        started.elapsed().as_secs_f64(),
        started.elapsed().as_secs_f64() * 1e6 / steps as f64,
        a.stiffness,
        a.motor_inertia
    );
}

/// One value for every joint, or one per joint.
fn per_joint<const N: usize>(values: &[f64]) -> SVector<f64, N> {
    SVector::from_fn(|i, _| if values.len() == 1 { values[0] } else { values[i] })
}

fn params_j<const N: usize>(a: &Args) -> SVector<f64, N> {
    per_joint::<N>(&a.motor_inertia)
}

/// A comma-separated list of numbers (one, or one per joint).
fn list(arg: Option<&String>, default: f64) -> Vec<f64> {
    arg.map(|s| s.split(',').map(|v| v.parse().expect("a number")).collect()).unwrap_or_else(|| vec![default])
}

fn study<const N: usize>(a: &Args) {
    let spatial = a.chain.config::<N>(Vector3::new(0.0, 0.0, -9.81)).expect("joint count matches");
    let params = ElasticArmConfig::<N> {
        stiffness: per_joint::<N>(&a.stiffness),
        motor_inertias: per_joint::<N>(&a.motor_inertia),
        damping: SVector::zeros(),
        spatial: Some(spatial),
        ..Default::default()
    };
    let arm = ElasticArm::new(params).expect("valid arm");
    match a.controller.as_str() {
        "pd" => run(a, arm, MotorPd::new(MotorPdConfig::<N>::default()).unwrap()),
        "pd_bandwidth" => {
            // The paper's PD bandwidth (1.7 Hz, damping ratio 0.7) on this arm's motor and link
            // inertia at the start: Kp = (J + M_ii)·ω², Kd = 2·0.7·ω·(J + M_ii).
            let w = 2.0 * std::f64::consts::PI * 1.7;
            let m = arm.chain().mass_matrix(&trajectory_of::<N>(a).sample(0.0).theta);
            let inertia = SVector::<f64, N>::from_fn(|i, _| params_j::<N>(a)[i] + m[(i, i)]);
            let config = MotorPdConfig { kp: inertia * (w * w), kd: inertia * (2.0 * 0.7 * w) };
            run(a, arm, MotorPd::new(config).unwrap())
        }
        "model_based" => run(a, arm, ModelBased::new(ModelBasedConfig::<N>::default(), arm).unwrap()),
        s => {
            let scheme = Scheme::from_label(s).expect("pd, pd_bandwidth, model_based or A-F");
            // Scheme F's gains fitted to this arm, move and effort limits (the paper's schemes: as
            // published).
            let effort: Vec<f64> = a.chain.joints.iter().map(|j| j.effort).collect();
            let limit = if effort.iter().all(|e| e.is_finite()) { effort } else { vec![] };
            let trajectory = trajectory_of::<N>(a);
            let mut config = NeuroadaptiveConfig::<N>::paper(scheme).fitted_within(&arm, &trajectory, 1e-3, &limit);
            if scheme == Scheme::F {
                eprintln!(
                    "exact inversion's peak torque {:.3?} N·m, feedback gains × {:.3} for the effort limits",
                    cram_core::controller::inversion_torque(&arm, &trajectory, 1e-3).as_slice(),
                    cram_core::controller::torque_limit_factor(&arm, &trajectory, 1e-3, &limit)
                );
            }
            if let Some(size) = a.cell_accel {
                config.networks.iter_mut().for_each(|n| n.cell_accel = size);
            }
            run(a, arm, Neuroadaptive::new(config).unwrap())
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("a URDF path");
    let tip = args.get(7).map(String::as_str).filter(|t| *t != "-");
    let chain = UrdfChain::from_file(std::path::Path::new(path), None, tip).unwrap_or_else(|e| panic!("{e}"));
    let a = Args {
        controller: args.get(2).cloned().unwrap_or_else(|| "F".into()),
        trials: args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3),
        stiffness: list(args.get(4), 1e4),
        motor_inertia: list(args.get(5), 0.5),
        excursion: args.get(6).and_then(|s| s.parse().ok()).unwrap_or(0.3),
        cell_accel: args.get(8).and_then(|s| s.parse().ok()).filter(|&c: &f64| c > 0.0),
        realization: args.get(9).and_then(|s| s.parse().ok()).unwrap_or(0),
        chain,
    };
    let n = a.chain.joints.len();
    for (name, v) in [("STIFFNESS", &a.stiffness), ("MOTOR_INERTIA", &a.motor_inertia)] {
        assert!(v.len() == 1 || v.len() == n, "{name}: one value or {n} (one per joint), got {}", v.len());
    }
    match n {
        1 => study::<1>(&a),
        2 => study::<2>(&a),
        3 => study::<3>(&a),
        4 => study::<4>(&a),
        5 => study::<5>(&a),
        6 => study::<6>(&a),
        7 => study::<7>(&a),
        n => panic!("{n} joints; 1 to 7 are supported"),
    }
}
