//! Cost against the number of joints N: the plant step alone and scheme F's closed-loop control
//! period, on spatial chains of N = 1, 2, 3, 6, 7 joints (the planar rods of Table I, extra
//! links copying link 2, as a spatial chain with gravity: the general CRBA / RNEA / Cholesky
//! path, no closed form).
//!
//! `cargo bench --bench joints`. The closed-loop group reports throughput in control periods.

use std::hint::black_box;

use cram_core::controller::{Neuroadaptive, NeuroadaptiveConfig, Scheme};
use cram_core::plant::{ElasticArm, ElasticArmConfig, ElasticState, LinkConfig, SpatialChainConfig};
use cram_core::trajectory::{PointToPoint, PointToPointConfig};
use cram_core::trial::{Learner, TrialConfig};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::SVector;

fn arm<const N: usize>() -> ElasticArm<N> {
    let links = LinkConfig::<N> { gravity: 9.81, ..Default::default() };
    let params = ElasticArmConfig::<N> { spatial: Some(SpatialChainConfig::planar(&links)), ..Default::default() };
    ElasticArm::new(params).expect("valid arm")
}

fn plant_step<const N: usize>(c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    let arm = arm::<N>();
    let theta = SVector::<f64, N>::from_fn(|i, _| 0.3 + 0.1 * i as f64);
    let mut x = ElasticState { theta_dot: SVector::repeat(0.1), ..arm.equilibrium(&theta) };
    let u = SVector::<f64, N>::repeat(0.1);
    c.bench_function(BenchmarkId::from_parameter(N), |b| b.iter(|| arm.step(black_box(&mut x), black_box(&u), 1e-3)));
}

fn closed_loop<const N: usize>(c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    let arm = arm::<N>();
    let start = SVector::<f64, N>::from_fn(|i, _| 0.3 + 0.1 * i as f64);
    let trajectory = PointToPoint::new(PointToPointConfig {
        start,
        goal: start.add_scalar(0.3),
        move_time: 1.0,
        hold_time: 0.5,
        blend: Default::default(),
    })
    .expect("valid move");
    let controller = Neuroadaptive::new(NeuroadaptiveConfig::<N>::paper(Scheme::F)).expect("valid");
    let mut learner = Learner::new(arm, controller, trajectory, TrialConfig::default());
    learner.run_trial(None);
    let steps = learner.new_log().capacity() as u64;
    c.throughput(Throughput::Elements(steps));
    c.bench_function(BenchmarkId::from_parameter(N), |b| b.iter(|| black_box(learner.run_trial(None).rms_tip_error)));
}

fn joints(c: &mut Criterion) {
    let mut group = c.benchmark_group("spatial_plant_step");
    plant_step::<1>(&mut group);
    plant_step::<2>(&mut group);
    plant_step::<3>(&mut group);
    plant_step::<6>(&mut group);
    plant_step::<7>(&mut group);
    group.finish();
    let mut group = c.benchmark_group("scheme_f_period");
    group.sample_size(10);
    closed_loop::<1>(&mut group);
    closed_loop::<2>(&mut group);
    closed_loop::<3>(&mut group);
    closed_loop::<6>(&mut group);
    closed_loop::<7>(&mut group);
    group.finish();
}

criterion_group!(benches, joints);
criterion_main!(benches);
