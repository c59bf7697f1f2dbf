//! Benchmarks of the CRAM network hot path, in the controller's shape: 25 layers, 6 index
//! inputs (θ_d, θ̇_d, θ̈_d of two joints), 8 state inputs, 2 outputs, Table III cell sizes.
//!
//! The index follows a smooth periodic path sampled at the control period (1 ms), so that some
//! layer enters a new cell every few steps, as in the controller. The `1e5 extra cells`
//! variants first fill the memory with 10^5 cells elsewhere, to show that the per-evaluation
//! cost does not depend on the number of stored cells.

use std::f64::consts::PI;
use std::hint::black_box;

use cram_core::network::{Cram, CramConfig, LeakTarget, Site};
use criterion::{criterion_group, criterion_main, Criterion};

/// Steps in one period of the path (4π s at 1 ms).
const STEPS: usize = 12_566;

fn config() -> CramConfig {
    let mut cfg = CramConfig::new(6, 8, 2, vec![3.0, 3.0, 0.2, 0.2, 1.0, 1.0]);
    cfg.reserve_cells = 1 << 18;
    cfg
}

/// (index, state) samples.
type Path = Vec<([f64; 6], [f64; 8])>;

/// (index, state) along a smooth periodic joint trajectory.
fn path() -> Path {
    let dt = 4.0 * PI / STEPS as f64;
    (0..STEPS)
        .map(|n| {
            let t = n as f64 * dt;
            let (a1, w1, a2, w2) = (0.6, 1.0, 0.8, 0.5);
            let th = [a1 * (w1 * t).sin(), 1.2 + a2 * (w2 * t).sin()];
            let thd = [a1 * w1 * (w1 * t).cos(), a2 * w2 * (w2 * t).cos()];
            let thdd = [-a1 * w1 * w1 * (w1 * t).sin(), -a2 * w2 * w2 * (w2 * t).sin()];
            let v = [th[0], th[1], thd[0], thd[1], thdd[0], thdd[1]];
            let x = [th[0] + 0.01, th[1] - 0.01, thd[0], thd[1], th[0], th[1], thd[0] * 0.9, thd[1] * 0.9];
            (v, x)
        })
        .collect()
}

/// A network that has seen the path once (so its cells exist), with `extra` cells elsewhere.
fn network(extra: usize) -> (Cram, Site, Path) {
    let mut net = Cram::new(config()).unwrap();
    let points = path();
    let mut site = net.new_site();
    for (v, x) in &points {
        net.evaluate(&mut site, v, x).unwrap();
        net.learn(&site, &[v[4], v[5]], 0.5);
    }
    let mut other = net.new_site();
    let mut k = 0u64;
    let target = net.stored_cells() + extra;
    while net.stored_cells() < target {
        // Far from the path, on a coarse lattice: every evaluation creates new cells.
        k += 1;
        let v = [100.0 + 7.0 * (k % 1000) as f64, 100.0 + 7.0 * (k / 1000) as f64, 0.0, 0.0, 0.0, 0.0];
        net.evaluate(&mut other, &v, &[0.0; 8]).unwrap();
    }
    (net, site, points)
}

fn bench_evaluate(c: &mut Criterion) {
    for (name, extra) in [("evaluate/path", 0), ("evaluate/path, 1e5 extra cells", 100_000)] {
        let (mut net, mut site, points) = network(extra);
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                let (v, x) = &points[i];
                i = if i + 1 == STEPS { 0 } else { i + 1 };
                net.evaluate(&mut site, black_box(v), black_box(x)).unwrap();
                black_box(site.basis()[0])
            })
        });
    }
}

fn bench_step(c: &mut Criterion) {
    for (name, extra) in [("evaluate+output+update/path", 0), ("evaluate+output+update/path, 1e5 extra cells", 100_000)]
    {
        let (mut net, mut site, points) = network(extra);
        let mut y = [0.0; 2];
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                let (v, x) = &points[i];
                i = if i + 1 == STEPS { 0 } else { i + 1 };
                net.evaluate(&mut site, black_box(v), black_box(x)).unwrap();
                net.output(&site, &mut y);
                let g = [1e-3 * (v[4] - y[0]), 1e-3 * (v[5] - y[1])];
                net.update(&site, black_box(&g), 1e-4, LeakTarget::ActiveMean, 1e-3);
                black_box(y)
            })
        });
    }
}

fn bench_parts(c: &mut Criterion) {
    let (mut net, mut site, points) = network(0);
    let (v, x) = points[1000];
    net.evaluate(&mut site, &v, &x).unwrap();
    let mut y = [0.0; 2];
    c.bench_function("output", |b| {
        b.iter(|| {
            net.output(black_box(&site), &mut y);
            black_box(y)
        })
    });
    c.bench_function("update (active mean)", |b| {
        b.iter(|| net.update(black_box(&site), black_box(&[1e-6, -1e-6]), 1e-4, LeakTarget::ActiveMean, 1e-3))
    });
    c.bench_function("evaluate/fixed point", |b| {
        b.iter(|| net.evaluate(&mut site, black_box(&v), black_box(&x)).unwrap())
    });
    // The part that three networks of one geometry share (Cram::positions), and the rest of
    // an evaluation at a site given those positions (Cram::evaluate_at).
    let mut positions = net.new_positions();
    let mut i = 0;
    c.bench_function("positions/path (shared part)", |b| {
        b.iter(|| {
            let (v, _) = &points[i];
            i = if i + 1 == STEPS { 0 } else { i + 1 };
            net.positions(&mut positions, black_box(v)).unwrap();
            black_box(positions.spline()[0])
        })
    });
    net.positions(&mut positions, &v).unwrap();
    c.bench_function("evaluate_at/fixed point (given positions)", |b| {
        b.iter(|| net.evaluate_at(&mut site, black_box(&positions), black_box(&x)).unwrap())
    });
    c.bench_function("key_hash (6 coords)", |b| {
        b.iter(|| Cram::key_hash(black_box(17), black_box(&[3, -1, 0, 2, -5, 1])))
    });
}

criterion_group!(benches, bench_evaluate, bench_step, bench_parts);
criterion_main!(benches);
