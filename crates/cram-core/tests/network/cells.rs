//! Cells and basis functions: coordinates, offsets, the normalised basis, continuity across
//! cell boundaries, golden keys, centres and evaluation sites.

use super::*;

// Cells and basis.

#[test]
fn one_cell_per_layer_at_hand_computed_coordinates() {
    let mut cfg = CramConfig::new(3, 2, 1, vec![0.5, 2.0, 0.25]);
    cfg.layers = 5;
    cfg.basis = BasisKind::Cmac;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    // v / cell_size = (0.7, -0.55, 2.25); uniform offsets 0, 0.2, 0.4, 0.6, 0.8.
    let v = [0.35, -1.1, 0.5625];
    net.evaluate(&mut site, &v, &[0.0, 0.0]).unwrap();
    // By hand: s = (0.7 + o, -0.55 + o, 2.25 + o), k = floor(s), h = s - k.
    let expected_k: [[i64; 3]; 5] = [[0, -1, 2], [0, -1, 2], [1, -1, 2], [1, 0, 2], [1, 0, 3]];
    let expected_h: [[f64; 3]; 5] =
        [[0.7, 0.45, 0.25], [0.9, 0.65, 0.45], [0.1, 0.85, 0.65], [0.3, 0.05, 0.85], [0.5, 0.25, 0.05]];
    assert_eq!(site.cells().len(), 5);
    assert_eq!(net.stored_cells(), 5);
    for (j, &cell) in site.cells().iter().enumerate() {
        let (layer, coords) = net.cell_key(cell);
        assert_eq!(layer, j, "cell {cell} is in layer {layer}, expected {j}");
        assert_eq!(coords, expected_k[j], "layer {j}");
    }
    // Spline factor by hand, Π h²(1-h)², and the normalised basis is f_j / Σ f.
    let f: Vec<f64> = expected_h.iter().map(|h| h.iter().map(|&h| h * h * (1.0 - h) * (1.0 - h)).product()).collect();
    let sum: f64 = f.iter().sum();
    for j in 0..5 {
        let b = site.basis()[j];
        assert!((b - f[j] / sum).abs() < 1e-9 * (f[j] / sum), "layer {j}: basis {b} vs {}", f[j] / sum);
        assert!((spline_factor(&expected_h[j]) - f[j]).abs() <= 1e-15 * f[j]);
    }
    assert_partition(site.basis());
    assert_eq!(spline_factor(&[0.5]), 1.0 / 16.0);
    assert_eq!(spline_factor(&[0.0, 0.5]), 0.0);
    assert_eq!(spline_factor(&[]), 1.0);
}

#[test]
fn offsets_follow_the_documented_schemes() {
    let mut cfg = CramConfig::new(3, 0, 1, vec![1.0; 3]);
    cfg.layers = 8;
    let net = Cram::new(cfg.clone()).unwrap();
    for j in 0..8 {
        for i in 0..3 {
            assert_eq!(net.offset(j, i), j as f64 / 8.0);
        }
    }
    cfg.offsets = OffsetScheme::Asymmetric;
    let net = Cram::new(cfg).unwrap();
    // ((j (2i + 1)) mod L) / L: displacement 1, 3, 5.
    assert_eq!(net.offset(1, 0), 1.0 / 8.0);
    assert_eq!(net.offset(1, 1), 3.0 / 8.0);
    assert_eq!(net.offset(1, 2), 5.0 / 8.0);
    assert_eq!(net.offset(3, 2), 7.0 / 8.0); // 15 mod 8
    assert_eq!(net.offset(5, 1), 7.0 / 8.0); // 15 mod 8
    assert_eq!(net.offset(0, 2), 0.0);
    assert_eq!(OffsetScheme::Asymmetric.offset(2, 2, 25), 10.0 / 25.0);
    assert_eq!(OffsetScheme::Asymmetric.offset(5, 2, 25), 0.0);
}

#[test]
fn asymmetric_cells_match_floor_division() {
    let mut cfg = controller_config();
    cfg.offsets = OffsetScheme::Asymmetric;
    let mut net = Cram::new(cfg.clone()).unwrap();
    let mut site = net.new_site();
    let mut rng = Rng(7);
    let mut v = [0.0; 6];
    let x = [0.0; 8];
    for _ in 0..50 {
        rng.fill(&mut v, -5.0, 5.0);
        net.evaluate(&mut site, &v, &x).unwrap();
        for (j, &cell) in site.cells().iter().enumerate() {
            let (layer, coords) = net.cell_key(cell);
            assert_eq!(layer, j);
            for i in 0..6 {
                let o = ((j * (2 * i + 1)) % 25) as f64 / 25.0;
                assert_eq!(coords[i], (v[i] / cfg.cell_sizes[i] + o).floor() as i64, "layer {j} input {i}");
            }
        }
        assert_partition(site.basis());
    }
}

#[test]
fn normalised_basis_is_a_partition_of_unity() {
    for basis in [BasisKind::Cram, BasisKind::Cmac] {
        for offsets in [OffsetScheme::Uniform, OffsetScheme::Asymmetric] {
            let mut cfg = controller_config();
            cfg.basis = basis;
            cfg.offsets = offsets;
            let mut net = Cram::new(cfg).unwrap();
            let mut site = net.new_site();
            let mut rng = Rng(11);
            let (mut v, mut x) = ([0.0; 6], [0.0; 8]);
            for _ in 0..300 {
                rng.fill(&mut v, -2.0, 2.0);
                rng.fill(&mut x, -1.0, 1.0);
                net.evaluate(&mut site, &v, &x).unwrap();
                assert_partition(site.basis());
                let distinct: std::collections::HashSet<u32> = site.cells().iter().copied().collect();
                assert_eq!(distinct.len(), 25, "{basis:?} {offsets:?}: cells not distinct");
            }
        }
    }
}

#[test]
fn exactly_zero_spline_falls_back_to_uniform() {
    // One layer, index on a cell face: h = 0, so f = 0 and the only fallback is 1/L.
    let mut cfg = CramConfig::new(2, 1, 1, vec![1.0, 1.0]);
    cfg.layers = 1;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    net.evaluate(&mut site, &[2.0, 0.5], &[0.3]).unwrap();
    assert_eq!(site.basis(), &[1.0]);
    // With 4 layers and uniform offsets 0, 1/4, 1/2, 3/4, v = (0, 0) puts layer 0 on a face and
    // the others inside: layer 0 gets 0 and the rest share the mass.
    let mut cfg = CramConfig::new(2, 0, 1, vec![1.0, 1.0]);
    cfg.layers = 4;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    net.evaluate(&mut site, &[0.0, 0.0], &[]).unwrap();
    assert_eq!(site.basis()[0], 0.0);
    assert_partition(site.basis());
}

// ---------------------------------------------------------------------------------------------
// Continuity across cell boundaries.

#[test]
fn output_is_continuous_across_cell_boundaries() {
    for offsets in [OffsetScheme::Uniform, OffsetScheme::Asymmetric] {
        for basis in [BasisKind::Cmac, BasisKind::Cram] {
            let mut cfg = CramConfig::new(3, 2, 2, vec![0.5, 0.7, 1.1]);
            cfg.offsets = offsets;
            cfg.basis = basis;
            let mut net = Cram::new(cfg.clone()).unwrap();
            let mut rng = Rng(99);
            // Random weights around the point, with varied centres.
            let mut site = net.new_site();
            let (mut v, mut x) = ([0.0; 3], [0.0; 2]);
            for _ in 0..3000 {
                rng.fill(&mut v, -1.0, 2.0);
                rng.fill(&mut x, -0.2, 0.2);
                net.evaluate(&mut site, &v, &x).unwrap();
                net.update(&site, &[rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)], 0.0, LeakTarget::Zero, 1.0);
            }
            assert!(net.max_abs_weight() > 0.1);
            for (layer, input) in [(7usize, 0usize), (13, 1), (24, 2), (0, 1)] {
                // The face of layer `layer` along `input` nearest to 0.5 · cell size.
                let c = cfg.cell_sizes[input];
                let o = net.offset(layer, input);
                let mut v = [0.41, 0.63, 0.87];
                v[input] = (1.0 - o) * c;
                let x = [0.05, -0.03];
                let (mut below, mut above) = (v, v);
                below[input] -= 1e-9;
                above[input] += 1e-9;
                let mut s = net.new_site();
                net.evaluate(&mut s, &below, &x).unwrap();
                net.evaluate(&mut s, &below, &x).unwrap();
                let y0 = out(&net, &s);
                let cells0 = s.cells().to_vec();
                net.evaluate(&mut s, &above, &x).unwrap();
                let y1 = out(&net, &s);
                assert_ne!(cells0[layer], s.cells()[layer], "{offsets:?}: no boundary crossed in layer {layer}");
                for k in 0..2 {
                    assert!(
                        (y0[k] - y1[k]).abs() < 1e-6,
                        "{offsets:?} {basis:?} layer {layer} input {input}: {} -> {}",
                        y0[k],
                        y1[k]
                    );
                }
                assert!(y0[0].abs() > 1e-3, "trained weights expected near the boundary");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Golden keys: pin the cell coordinates and the hash across releases.

#[test]
fn golden_keys_and_hashes() {
    let mut net = Cram::new(controller_config()).unwrap();
    let mut site = net.new_site();
    net.evaluate(&mut site, &[-0.9273, 1.8546, 0.013, -0.021, 0.47, -0.91], &[0.0; 8]).unwrap();
    let keys: Vec<(usize, Vec<i64>, u64)> = [0usize, 1, 12, 24]
        .iter()
        .map(|&j| {
            let (layer, coords) = net.cell_key(site.cells()[j]);
            (layer, coords.to_vec(), Cram::key_hash(layer, coords))
        })
        .collect();
    // v / cell_size = (-0.3091, 0.6182, 0.065, -0.105, 0.47, -0.91), + j/25 in layer j.
    // The hashes were computed once (and checked against an independent Python transcription
    // of the documented formula); they must never change.
    let golden: Vec<(usize, Vec<i64>, u64)> = vec![
        (0, vec![-1, 0, 0, -1, 0, -1], 0xda07_d18b_d42b_1e1d),
        (1, vec![-1, 0, 0, -1, 0, -1], 0x2545_8893_3b71_0cf4),
        (12, vec![0, 1, 0, 0, 0, -1], 0xe2ab_e70b_d63f_603c),
        (24, vec![0, 1, 1, 0, 1, 0], 0x111b_96d1_99ad_9fe4),
    ];
    assert_eq!(keys, golden);
    assert_eq!(Cram::key_hash(0, &[]), 0xd824_9115_f7ec_4372);
    assert_eq!(Cram::key_hash(0, &[0, 0, 0, 0, 0, 0]), 0x8753_0f19_f44f_dce6);
    assert_eq!(Cram::key_hash(3, &[1, -1, 2, -2, 1 << 40, i64::MIN]), 0xd498_47d5_029b_d8ab);
    // Cell ids are creation order: the first evaluation of a fresh network creates layer j's
    // cell as id j.
    assert_eq!(site.cells(), (0..25).collect::<Vec<u32>>());
}

// ---------------------------------------------------------------------------------------------
// Centres and evaluation sites.

#[test]
fn centres_move_only_when_a_cell_is_entered_at_that_site() {
    let mut net = Cram::new(controller_config()).unwrap();
    let v = [0.1, 0.2, 0.01, 0.02, 0.3, 0.4];
    let far = [10.1, -20.2, 5.01, 5.02, 8.3, -7.4];
    let xs: Vec<[f64; 8]> = (0..6).map(|k| [k as f64 + 1.0; 8]).collect();
    let centres = |net: &Cram, site: &Site| -> Vec<Vec<f64>> {
        site.cells().iter().map(|&c| net.cell_centre(c).to_vec()).collect()
    };
    let mut a = net.new_site();
    let mut b = net.new_site();
    // A enters its cells: centres := x0.
    net.evaluate(&mut a, &v, &xs[0]).unwrap();
    assert!(centres(&net, &a).iter().all(|c| c == &xs[0]));
    let cells_v = a.cells().to_vec();
    // A again at the same cells: not entered, centres stay.
    net.evaluate(&mut a, &v, &xs[1]).unwrap();
    assert!(centres(&net, &a).iter().all(|c| c == &xs[0]));
    // B goes far away (all other cells): A's cells untouched.
    net.evaluate(&mut b, &far, &xs[2]).unwrap();
    assert!(b.cells().iter().all(|c| !cells_v.contains(c)));
    assert!(centres(&net, &a).iter().all(|c| c == &xs[0]));
    // A again: its history is its own, so B's move elsewhere does not make A's cells entered.
    net.evaluate(&mut a, &v, &xs[3]).unwrap();
    assert!(centres(&net, &a).iter().all(|c| c == &xs[0]), "A's cells were not entered at A");
    // B enters A's cells (B's previous cells differ): their centres follow B.
    net.evaluate(&mut b, &v, &xs[4]).unwrap();
    assert_eq!(b.cells(), &cells_v[..]);
    assert!(centres(&net, &a).iter().all(|c| c == &xs[4]));
    // A moves a little: only the layers whose cell changed are entered.
    let mut v2 = v;
    v2[0] += 0.5; // 1/6 of a 3.0 cell: about 1/6 of the layers change cell in input 0.
    let before = a.cells().to_vec();
    net.evaluate(&mut a, &v2, &xs[5]).unwrap();
    let mut changed = 0;
    for (j, &c) in a.cells().iter().enumerate() {
        if c == before[j] {
            assert_eq!(net.cell_centre(c), &xs[4], "layer {j} kept its cell, centre must stay");
        } else {
            changed += 1;
            assert_eq!(net.cell_centre(c), &xs[5], "layer {j} entered a cell, centre must follow");
        }
    }
    assert!(changed > 0 && changed < 25, "{changed} layers changed cell");
    // Reset: every cell counts as entered.
    a.reset();
    net.evaluate(&mut a, &v2, &xs[0]).unwrap();
    assert!(centres(&net, &a).iter().all(|c| c == &xs[0]));
    // A fresh site never reuses a history.
    assert_eq!(net.new_site().cells(), &[NO_CELL; 25]);
    assert!(!net.new_site().is_valid());
}
