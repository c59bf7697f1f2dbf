//! Cost against the number of joints N: the plant step alone and scheme F's closed-loop control
//! period, on spatial chains of N = 1, 2, 3, 6, 7 joints (the planar rods of Table I, extra
//! links copying link 2, as a spatial chain with gravity: the general CRBA / RNEA / Cholesky
//! path, no closed form), and on the paper's two-link arm in the horizontal plane (the closed
//! form the catching experiment runs), for comparison at N = 2.
//!
//! Scheme F is built as the presets build it: its preset fitted to the arm and the task
//! ([`NeuroadaptiveConfig::fitted`]). The task is a 1.5 s hold at rest in the horizontal plane
//! (gravity off, as for the paper's arm): with the preset gains, F diverges in the first trial
//! of every move tried on the chains of three or more joints (0.05 to 0.3 rad on every joint, in
//! 1 or 3 s, with or without gravity) and of a hold under gravity, and a diverged trial stops
//! early and would time fewer periods. Every trial must complete (the bench stops otherwise). A
//! hold does the same arithmetic per period as a move (every layer of every network is read and
//! trained each period) but visits few cells, so it is a lower bound of a move's period; the
//! paper's catching task on the two-link arm (`paper_catching/2`) shows by how much.
//!
//! `cargo bench --bench joints`. The closed-loop group reports throughput in control periods:
//! criterion's time per element is one period (controller + RK4 plant + metrics).

use std::hint::black_box;

use cram_core::controller::{Neuroadaptive, NeuroadaptiveConfig, Scheme};
use cram_core::experiment::ExperimentConfig;
use cram_core::plant::{ElasticArm, ElasticArmConfig, ElasticState, LinkConfig, SpatialChainConfig};
use cram_core::trajectory::{PointToPoint, PointToPointConfig};
use cram_core::trial::{Learner, TrialConfig, TrialStatus};
use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput};
use nalgebra::SVector;

fn spatial<const N: usize>(gravity: f64) -> ElasticArm<N> {
    let links = LinkConfig::<N> { gravity, ..Default::default() };
    let params = ElasticArmConfig::<N> { spatial: Some(SpatialChainConfig::planar(&links)), ..Default::default() };
    ElasticArm::new(params).expect("valid arm")
}

fn start<const N: usize>() -> SVector<f64, N> {
    SVector::from_fn(|i, _| 0.3 + 0.1 * i as f64)
}

fn plant_step<const N: usize>(group: &mut BenchmarkGroup<'_, WallTime>, id: BenchmarkId, arm: ElasticArm<N>) {
    let mut x = ElasticState { theta_dot: SVector::repeat(0.1), ..arm.equilibrium(&start()) };
    let u = SVector::<f64, N>::repeat(0.1);
    group.bench_function(id, |b| b.iter(|| arm.step(black_box(&mut x), black_box(&u), 1e-3)));
}

fn closed_loop<const N: usize>(group: &mut BenchmarkGroup<'_, WallTime>, id: BenchmarkId, arm: ElasticArm<N>) {
    let start = start::<N>();
    let trajectory = PointToPoint::new(PointToPointConfig {
        start,
        goal: start,
        move_time: 1.0,
        hold_time: 0.5,
        blend: Default::default(),
    })
    .expect("valid move");
    let config = TrialConfig::default();
    let fitted = NeuroadaptiveConfig::<N>::paper(Scheme::F).fitted(&arm, &trajectory, config.period);
    let controller = Neuroadaptive::new(fitted).expect("valid");
    let mut learner = Learner::new(arm, controller, trajectory, config);
    // Warm up: the first trial creates the cells the task visits.
    let steps = learner.run_trial(None).steps as u64;
    group.throughput(Throughput::Elements(steps));
    group.bench_function(id, |b| {
        b.iter(|| {
            let m = learner.run_trial(None);
            assert!(m.status == TrialStatus::Completed, "scheme F, N = {N}: {:?}", m.status);
            black_box(m.rms_tip_error)
        })
    });
}

/// Scheme F on the paper's catching task, as `ExperimentConfig::scheme` builds it.
fn paper_catching(group: &mut BenchmarkGroup<'_, WallTime>) {
    let mut learner = ExperimentConfig::scheme(Scheme::F).build().expect("the paper's experiment");
    let steps = learner.run_trial(None).steps as u64;
    group.throughput(Throughput::Elements(steps));
    group.bench_function(BenchmarkId::new("paper_catching", 2), |b| {
        b.iter(|| {
            let m = learner.run_trial(None);
            assert!(m.status == TrialStatus::Completed, "scheme F, catching: {:?}", m.status);
            black_box(m.rms_tip_error)
        })
    });
}

fn joints(c: &mut Criterion) {
    let mut group = c.benchmark_group("spatial_plant_step");
    plant_step(&mut group, BenchmarkId::from_parameter(1), spatial::<1>(9.81));
    plant_step(&mut group, BenchmarkId::from_parameter(2), spatial::<2>(9.81));
    plant_step(&mut group, BenchmarkId::from_parameter(3), spatial::<3>(9.81));
    plant_step(&mut group, BenchmarkId::from_parameter(6), spatial::<6>(9.81));
    plant_step(&mut group, BenchmarkId::from_parameter(7), spatial::<7>(9.81));
    plant_step(&mut group, BenchmarkId::new("two_link_closed_form", 2), ElasticArm::paper());
    group.finish();
    let mut group = c.benchmark_group("scheme_f_period");
    group.sample_size(10);
    closed_loop(&mut group, BenchmarkId::from_parameter(1), spatial::<1>(0.0));
    closed_loop(&mut group, BenchmarkId::from_parameter(2), spatial::<2>(0.0));
    closed_loop(&mut group, BenchmarkId::from_parameter(3), spatial::<3>(0.0));
    closed_loop(&mut group, BenchmarkId::from_parameter(6), spatial::<6>(0.0));
    closed_loop(&mut group, BenchmarkId::from_parameter(7), spatial::<7>(0.0));
    closed_loop(&mut group, BenchmarkId::new("two_link_closed_form", 2), ElasticArm::paper());
    paper_catching(&mut group);
    group.finish();
}

criterion_group!(benches, joints);
criterion_main!(benches);
