//! Minimum-of-batches timer for noisy machines: one CRAM evaluation + output + update along the
//! path of `benches/network.rs` (400 batches of 500), and whole scheme-E paper trials (20, after
//! 3 warm-up trials). Prints ns per step: the minimum, 10th percentile and median over batches.
//!
//! `cargo run --release --example step_timer -- all` (or `net`, `trial`). It uses only the public
//! API, so the same file builds against an older commit (copied into a worktree) and the two
//! binaries can be run alternately; docs/benchmarks.md says how the fourth pass did it.
use cram_core::controller::Scheme;
use cram_core::network::{Cram, CramConfig, LeakTarget};
use cram_core::trial::ExperimentConfig;
use std::hint::black_box;
use std::time::Instant;

const STEPS: usize = 12_566;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "net".into());
    if which == "net" || which == "all" {
        let mut cfg = CramConfig::new(6, 8, 2, vec![3.0, 3.0, 0.2, 0.2, 1.0, 1.0]);
        cfg.reserve_cells = 1 << 18;
        let mut net = Cram::new(cfg).unwrap();
        let dt = 4.0 * std::f64::consts::PI / STEPS as f64;
        let points: Vec<([f64; 6], [f64; 8])> = (0..STEPS)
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
            .collect();
        let mut site = net.new_site();
        for (v, x) in &points {
            net.evaluate(&mut site, v, x).unwrap();
            net.learn(&site, &[v[4], v[5]], 0.5);
        }
        let mut out = [0.0; 2];
        let mut times = Vec::new();
        let mut i = 0;
        for _ in 0..400 {
            let start = Instant::now();
            for _ in 0..500 {
                let (v, x) = &points[i];
                i = if i + 1 == STEPS { 0 } else { i + 1 };
                net.evaluate(&mut site, black_box(v), black_box(x)).unwrap();
                net.output(&site, &mut out);
                let g = [out[0] * 1e-3, -out[1] * 1e-3];
                net.update(&site, black_box(&g), 0.01, LeakTarget::ActiveMean, 1e-3);
            }
            times.push(start.elapsed().as_secs_f64() * 1e9 / 500.0);
        }
        report("eval+output+update", &mut times);
    }
    if which == "trial" || which == "all" {
        let mut learner = ExperimentConfig::scheme(Scheme::E).build().unwrap();
        let mut times = Vec::new();
        for _ in 0..3 {
            learner.run_trial(None);
        }
        for _ in 0..20 {
            let start = Instant::now();
            black_box(learner.run_trial(None));
            times.push(start.elapsed().as_secs_f64() * 1e9 / 7550.0);
        }
        report("scheme-E step", &mut times);
    }
}

fn report(name: &str, t: &mut [f64]) {
    t.sort_by(f64::total_cmp);
    println!("{name}: min {:.1} ns  p10 {:.1}  median {:.1}", t[0], t[t.len() / 10], t[t.len() / 2]);
}
