//! Plant step, whole trials and the per-step cost of the closed loop.
//!
//! `cargo bench --bench trial`. Trials report throughput in control steps, so criterion's
//! "elem/s" is steps per second and its time per element is the cost of one closed-loop step
//! (controller + RK4 plant + metrics) inside a real trial.

use std::hint::black_box;

use cram_core::controller::Scheme;
use cram_core::experiment::{AnyController, ControllerConfig, ExperimentConfig};
use cram_core::integrator::rk4_step;
use cram_core::plant::{ElasticArm, ElasticState, RigidArm, RigidState};
use cram_core::trial::run_trial;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector2;

fn plant(c: &mut Criterion) {
    let arm = ElasticArm::paper();
    let mut x = ElasticState {
        theta: Vector2::new(-0.9, 1.8),
        theta_dot: Vector2::new(0.1, -0.1),
        phi: Vector2::new(-0.89, 1.79),
        phi_dot: Vector2::zeros(),
    };
    let u = Vector2::new(0.1, -0.05);
    c.bench_function("plant/elastic_rk4_step", |b| {
        b.iter(|| {
            arm.step(black_box(&mut x), black_box(&u), 1e-3);
        })
    });
    // The same step by the generic RK4 (what `step` was before its two-link closed form).
    let mut xg = x;
    c.bench_function("plant/elastic_rk4_generic", |b| {
        b.iter(|| {
            rk4_step(&arm, black_box(&mut xg), black_box(&u), 1e-3);
        })
    });
    let rigid = RigidArm::paper();
    let mut xr = RigidState { theta: Vector2::new(-0.9, 1.8), theta_dot: Vector2::new(0.1, -0.1) };
    c.bench_function("plant/rigid_rk4_step", |b| {
        b.iter(|| {
            rigid.step(black_box(&mut xr), black_box(&u), 1e-3);
        })
    });
    let mut xrg = xr;
    c.bench_function("plant/rigid_rk4_generic", |b| {
        b.iter(|| {
            rk4_step(&rigid, black_box(&mut xrg), black_box(&u), 1e-3);
        })
    });
}

fn trials(c: &mut Criterion) {
    let mut group = c.benchmark_group("trial");
    group.sample_size(20);
    let configs = [
        ("scheme_e", ExperimentConfig::scheme(Scheme::E)),
        ("scheme_a", ExperimentConfig::scheme(Scheme::A)),
        ("model_based", ExperimentConfig::with_controller("mb", ControllerConfig::ModelBased(Default::default()))),
        ("motor_pd", ExperimentConfig::with_controller("pd", ControllerConfig::MotorPd(Default::default()))),
    ];
    for (name, config) in configs {
        let mut learner = config.build().unwrap();
        // Warm up: the first trial creates the cells the trajectory visits (and the learner
        // tabulates the trajectory).
        learner.run_trial(None);
        let steps = learner.new_log().capacity() as u64;
        group.throughput(Throughput::Elements(steps));
        // As the learner runs its trials (trajectory tabulated once).
        group.bench_function(name, |b| b.iter(|| black_box(learner.run_trial(None).rms_tip_error)));
        if name == "scheme_e" {
            let AnyController::Elastic(l) = &mut learner.controller else { unreachable!() };
            // The same trial evaluating the trajectory and its kinematics at every period.
            group.bench_function("scheme_e (trajectory evaluated)", |b| {
                b.iter(|| black_box(run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, None)))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, plant, trials);
criterion_main!(benches);
