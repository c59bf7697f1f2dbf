//! Learning: the weight update (88) and LMS function approximation.

use super::*;

// Weight update.

#[test]
fn update_follows_equation_88_with_both_leak_targets() {
    let mut net = Cram::new(controller_config()).unwrap();
    let mut site = net.new_site();
    let v = [0.3, -0.2, 0.05, 0.01, 0.4, -0.3];
    let x = [0.1; 8];
    net.evaluate(&mut site, &v, &x).unwrap();
    // Give the active cells distinct weights.
    net.update(&site, &[1.0, -2.0], 0.0, LeakTarget::Zero, 1.0);
    let mut rng = Rng(3);
    for _ in 0..5 {
        net.update(&site, &[rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)], 0.0, LeakTarget::Zero, 1.0);
        net.evaluate(&mut site, &[rng.uniform(-1.0, 1.0), 0.0, 0.0, 0.0, 0.0, 0.0], &x).unwrap();
    }
    net.evaluate(&mut site, &v, &x).unwrap();
    let before: Vec<[f64; 2]> =
        site.cells().iter().map(|&c| [net.cell_weights(c)[0], net.cell_weights(c)[1]]).collect();
    let mean = [0, 1].map(|k| before.iter().map(|w| w[k]).sum::<f64>() / 25.0);
    assert!(mean[0] != 0.0 && mean[1] != 0.0);
    let (g, leak, dt) = ([0.7, -0.4], 0.3, 0.01);
    for (target, alpha) in [(LeakTarget::Zero, [0.0, 0.0]), (LeakTarget::ActiveMean, mean)] {
        let mut n2 = net.clone();
        n2.update(&site, &g, leak, target, dt);
        for (j, &c) in site.cells().iter().enumerate() {
            for k in 0..2 {
                let w = before[j][k];
                let expected = w + dt * (site.basis()[j] * g[k] - leak * (w - alpha[k]));
                assert!((n2.cell_weights(c)[k] - expected).abs() < 1e-15, "{target:?} layer {j} output {k}");
            }
        }
    }
    // Leaking toward the active mean (no gradient) keeps the mean of the active weights.
    let mut n2 = net.clone();
    n2.update(&site, &[0.0, 0.0], 1.0, LeakTarget::ActiveMean, 0.5);
    let after = [0, 1].map(|k| site.cells().iter().map(|&c| n2.cell_weights(c)[k]).sum::<f64>() / 25.0);
    assert!((after[0] - mean[0]).abs() < 1e-14 && (after[1] - mean[1]).abs() < 1e-14);
    // Non-finite arguments are refused without touching the weights.
    let mut n2 = net.clone();
    n2.update(&site, &[f64::NAN, 0.0], 0.0, LeakTarget::Zero, 1.0);
    n2.update(&site, &[0.0, 0.0], f64::INFINITY, LeakTarget::Zero, 1.0);
    n2.learn(&site, &[f64::NAN, 1.0], 0.5);
    assert_eq!(n2, net);
}

#[test]
fn learn_is_an_lms_step() {
    let mut net = Cram::new(controller_config()).unwrap();
    let mut site = net.new_site();
    let v = [0.3, -0.2, 0.05, 0.01, 0.4, -0.3];
    net.evaluate(&mut site, &v, &[0.0; 8]).unwrap();
    assert_eq!(out(&net, &site), [0.0, 0.0]);
    net.learn(&site, &[1.0, -1.0], 1.0);
    // One step of rate 1 from zero moves the output by Σ F̄² of the error.
    let s2: f64 = site.basis().iter().map(|b| b * b).sum();
    let y = out(&net, &site);
    assert!((y[0] - s2).abs() < 1e-12 && (y[1] + s2).abs() < 1e-12, "{y:?} vs {s2}");
    for _ in 0..200 {
        net.learn(&site, &[1.0, -1.0], 1.0);
    }
    let y = out(&net, &site);
    assert!((y[0] - 1.0).abs() < 1e-6 && (y[1] + 1.0).abs() < 1e-6, "{y:?}");
}

#[test]
fn many_outputs_match_single_output_networks_bitwise() {
    // Outputs are independent: a 6-output network (general code path) must give, bit for bit,
    // what six 1-output networks (specialised path) give on the same data.
    let make = |outputs: usize| {
        let mut cfg = CramConfig::new(3, 2, outputs, vec![0.5, 0.5, 0.5]);
        cfg.layers = 7;
        Cram::new(cfg).unwrap()
    };
    let mut wide = make(6);
    let mut narrow: Vec<Cram> = (0..6).map(|_| make(1)).collect();
    let mut ws = wide.new_site();
    let mut ns: Vec<Site> = narrow.iter().map(|n| n.new_site()).collect();
    let mut rng = Rng(5);
    let (mut v, mut x) = ([0.0; 3], [0.0; 2]);
    for step in 0..400 {
        rng.fill(&mut v, -1.0, 1.0);
        rng.fill(&mut x, -0.3, 0.3);
        let t: Vec<f64> = (0..6).map(|k| (v[0] * (k as f64 + 1.0)).sin() + x[1]).collect();
        wide.evaluate(&mut ws, &v, &x).unwrap();
        let g: Vec<f64> = t.iter().map(|t| 0.1 * t).collect();
        if step % 2 == 0 {
            wide.learn(&ws, &t, 0.7);
        } else {
            wide.update(&ws, &g, 0.2, LeakTarget::ActiveMean, 0.5);
        }
        let y = out(&wide, &ws);
        for k in 0..6 {
            narrow[k].evaluate(&mut ns[k], &v, &x).unwrap();
            if step % 2 == 0 {
                narrow[k].learn(&ns[k], &t[k..=k], 0.7);
            } else {
                narrow[k].update(&ns[k], &g[k..=k], 0.2, LeakTarget::ActiveMean, 0.5);
            }
            assert_eq!(y[k].to_bits(), out(&narrow[k], &ns[k])[0].to_bits(), "step {step} output {k}");
        }
    }
    assert!(wide.max_abs_weight() > 0.1);
}

// ---------------------------------------------------------------------------------------------
// LMS function approximation.

fn lms_rms(
    basis: BasisKind,
    offsets: OffsetScheme,
    sizes: f64,
    sigma: f64,
    samples: usize,
    rate: f64,
) -> (f64, f64, usize) {
    let mut cfg = CramConfig::new(6, 8, 2, vec![sizes; 6]);
    cfg.basis = basis;
    cfg.offsets = offsets;
    cfg.sigma = sigma;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    let mut rng = Rng(2024);
    let mut v = [0.0; 6];
    for _ in 0..samples {
        rng.fill(&mut v, -1.0, 1.0);
        net.evaluate(&mut site, &v, &state_of(&v)).unwrap();
        net.learn(&site, &target(&v), rate);
    }
    let (mut se, mut var, mut mean) = (0.0, 0.0, [0.0; 2]);
    let mut held = Rng(77);
    let n = 2000;
    let mut ys = Vec::new();
    for _ in 0..n {
        held.fill(&mut v, -1.0, 1.0);
        net.evaluate(&mut site, &v, &state_of(&v)).unwrap();
        let y = out(&net, &site);
        let t = target(&v);
        se += (y[0] - t[0]).powi(2) + (y[1] - t[1]).powi(2);
        mean[0] += t[0] / n as f64;
        mean[1] += t[1] / n as f64;
        ys.push(t);
    }
    for t in &ys {
        var += (t[0] - mean[0]).powi(2) + (t[1] - mean[1]).powi(2);
    }
    ((se / (2 * n) as f64).sqrt(), (var / (2 * n) as f64).sqrt(), net.stored_cells())
}

fn path_rms(basis: BasisKind, offsets: OffsetScheme, sizes: f64, sigma: f64, passes: usize, rate: f64) -> (f64, usize) {
    let mut cfg = CramConfig::new(6, 8, 2, vec![sizes; 6]);
    cfg.basis = basis;
    cfg.offsets = offsets;
    cfg.sigma = sigma;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    let (dt, steps) = (0.01, 3000);
    for _ in 0..passes {
        site.reset();
        for n in 0..steps {
            let v = path(n as f64 * dt);
            net.evaluate(&mut site, &v, &state_of(&v)).unwrap();
            net.learn(&site, &target(&v), rate);
        }
    }
    let mut held = net.new_site();
    let mut se = 0.0;
    for n in 0..steps {
        let v = path((n as f64 + 0.5) * dt);
        net.evaluate(&mut held, &v, &state_of(&v)).unwrap();
        let y = out(&net, &held);
        let t = target(&v);
        se += (y[0] - t[0]).powi(2) + (y[1] - t[1]).powi(2);
    }
    ((se / (2 * steps) as f64).sqrt(), net.stored_cells())
}

#[test]
fn lms_learns_a_smooth_function_over_a_box() {
    // 100 000 random samples of [-1, 1]^6, rate 1, cell size 1, held-out RMS over 2000 other
    // random points (both outputs). Achieved (this build): the target's own RMS about its mean is
    // 0.482; Cmac/asymmetric 0.0728, Cram/asymmetric 0.0733, Cmac/uniform 0.136 (Albus's diagonal
    // offsets resolve a 6-D function poorly off the diagonal).
    let (cmac, sd, _) = lms_rms(BasisKind::Cmac, OffsetScheme::Asymmetric, 1.0, 0.1, 100_000, 1.0);
    let (cram, _, cells) = lms_rms(BasisKind::Cram, OffsetScheme::Asymmetric, 1.0, 0.1, 100_000, 1.0);
    let (uniform, _, _) = lms_rms(BasisKind::Cmac, OffsetScheme::Uniform, 1.0, 0.1, 100_000, 1.0);
    assert!(sd > 0.45, "target spread {sd}");
    assert!(cmac < 0.085, "CMAC held-out RMS {cmac}");
    assert!(cram < 0.085, "CRAM held-out RMS {cram}");
    assert!(uniform < 0.15, "uniform-offset CMAC held-out RMS {uniform}");
    assert!(cells > 10_000 && cells < 20_000, "{cells} cells");
}

#[test]
fn lms_learns_along_a_trajectory() {
    // The controller's situation: the index follows a smooth 6-D path, the state is a function
    // of it, one site, 20 passes of 3000 steps (the site reset at the start of each, like a
    // trial); held-out points are the midpoints between training steps. Uniform offsets, cell
    // size 0.5, σ = 0.1. Achieved (this build): Cmac 0.0243, Cram 0.0145 RMS (target spread
    // about 0.5).
    let (cmac, _) = path_rms(BasisKind::Cmac, OffsetScheme::Uniform, 0.5, 0.1, 20, 0.5);
    let (cram, cells) = path_rms(BasisKind::Cram, OffsetScheme::Uniform, 0.5, 0.1, 20, 0.5);
    assert!(cmac < 0.03, "CMAC held-out RMS {cmac}");
    assert!(cram < 0.02, "CRAM held-out RMS {cram}");
    assert!(cells < 5000, "{cells} cells");
}
