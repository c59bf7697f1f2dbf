//! Same-process timing of one or several builds of `cram-core` (see `ab.sh`, which generates
//! the crate around this file and `builds.rs`). Batches of each build alternate at millisecond
//! granularity, in a rotating order, so the slow phases of a shared machine hit every build
//! alike; each round's time of a build is divided by the first build's in that round, and the
//! median of those ratios is printed with its quartiles. Only the public API is used, so the
//! same file builds against older commits.
//!
//! `abbench [net|trial|all] [rounds]`: `net` is one CRAM evaluation + output + update along the
//! path of `benches/network.rs` (batches of 500); `trial` is a whole scheme-E paper trial.

use std::hint::black_box;
use std::time::Instant;

/// One build's two workloads.
pub trait Bench {
    /// ns per evaluation + output + update, over one batch of 500.
    fn net_batch(&mut self) -> f64;
    /// ns per scheme-E control step (controller and plant), over one paper trial.
    fn trial(&mut self) -> f64;
}

const STEPS: usize = 12_566;

/// `harness!(module, crate)`: a module whose `new()` builds the workloads of `crate`.
macro_rules! harness {
    ($h:ident, $m:ident) => {
        mod $h {
            use super::*;
            use ::$m::controller::Scheme;
            use ::$m::network::{Cram, CramConfig, LeakTarget, Site};
            use ::$m::trial::{AnyLearner, ExperimentConfig};

            struct Workloads {
                net: Cram,
                site: Site,
                points: Vec<([f64; 6], [f64; 8])>,
                i: usize,
                learner: AnyLearner,
            }

            pub fn new() -> Box<dyn Bench> {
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
                let mut learner = ExperimentConfig::scheme(Scheme::E).build().unwrap();
                for _ in 0..3 {
                    learner.run_trial(None);
                }
                Box::new(Workloads { net, site, points, i: 0, learner })
            }

            impl Bench for Workloads {
                fn net_batch(&mut self) -> f64 {
                    let mut out = [0.0; 2];
                    let start = Instant::now();
                    for _ in 0..500 {
                        let (v, x) = &self.points[self.i];
                        self.i = if self.i + 1 == STEPS { 0 } else { self.i + 1 };
                        self.net.evaluate(&mut self.site, black_box(v), black_box(x)).unwrap();
                        self.net.output(&self.site, &mut out);
                        let g = [out[0] * 1e-3, -out[1] * 1e-3];
                        self.net.update(&self.site, black_box(&g), 0.01, LeakTarget::ActiveMean, 1e-3);
                    }
                    start.elapsed().as_secs_f64() * 1e9 / 500.0
                }

                fn trial(&mut self) -> f64 {
                    let start = Instant::now();
                    let metrics = black_box(self.learner.run_trial(None));
                    start.elapsed().as_secs_f64() * 1e9 / metrics.steps.max(1) as f64
                }
            }
        }
    };
}

// `harness!` for every build, and `fn builds() -> Vec<(&'static str, Box<dyn Bench>)>`.
include!("builds.rs");

fn quartiles(mut v: Vec<f64>) -> [f64; 3] {
    v.sort_by(f64::total_cmp);
    [v[v.len() / 4], v[v.len() / 2], v[3 * v.len() / 4]]
}

fn summarise(name: &str, labels: &[&str], times: &[Vec<f64>]) {
    for (k, label) in labels.iter().enumerate() {
        let ratios = times[k].iter().zip(&times[0]).map(|(a, b)| a / b).collect();
        let [lo, median, hi] = quartiles(ratios);
        let [_, t, _] = quartiles(times[k].clone());
        let least = times[k].iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "{name:20} {label:12} median {t:8.1} ns  min {least:8.1} ns  / {}: {median:.3} (quartiles {lo:.3}-{hi:.3})",
            labels[0]
        );
    }
}

/// `rounds` rounds of every build's `run`, in a rotating order; the first `warm` are dropped.
fn rounds(
    builds: &mut [(&str, Box<dyn Bench>)],
    rounds: usize,
    warm: usize,
    run: fn(&mut dyn Bench) -> f64,
) -> Vec<Vec<f64>> {
    let n = builds.len();
    let mut times = vec![Vec::with_capacity(rounds); n];
    for r in 0..rounds + warm {
        let mut this = vec![0.0; n];
        for k in 0..n {
            let b = (k + r) % n;
            this[b] = run(builds[b].1.as_mut());
        }
        if r >= warm {
            for (t, x) in times.iter_mut().zip(this) {
                t.push(x);
            }
        }
    }
    times
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "all".into());
    let n: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(600);
    if !["net", "trial", "all"].contains(&which.as_str()) {
        eprintln!("abbench: the mode is net, trial or all, not {which:?}");
        std::process::exit(2);
    }
    let mut builds = builds();
    let labels: Vec<&str> = builds.iter().map(|b| b.0).collect();
    if which == "net" || which == "all" {
        let times = rounds(&mut builds, n, 20, |b| b.net_batch());
        summarise("eval+output+update", &labels, &times);
    }
    if which == "trial" || which == "all" {
        let times = rounds(&mut builds, (n / 10).max(8), 1, |b| b.trial());
        summarise("scheme-E step", &labels, &times);
    }
}
