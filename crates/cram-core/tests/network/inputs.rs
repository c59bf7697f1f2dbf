//! Inputs far from the trained region, non-finite and huge inputs, and a property test of
//! arbitrary inputs (`fuzz_…`).

use super::*;

// Far states, non-finite and huge inputs.

#[test]
fn far_states_give_a_finite_normalised_basis() {
    let mut net = Cram::new(controller_config()).unwrap();
    let mut site = net.new_site();
    // Walk a path so that the centres of the active cells differ.
    for n in 0..2000 {
        let v = path(n as f64 * 0.01);
        let x = state_of(&v);
        net.evaluate(&mut site, &v, &x).unwrap();
        net.learn(&site, &target(&v), 0.5);
    }
    let v = path(19.99);
    let reference = {
        net.evaluate(&mut site, &v, &state_of(&v)).unwrap();
        out(&net, &site)
    };
    let centres: Vec<Vec<f64>> = site.cells().iter().map(|&c| net.cell_centre(c).to_vec()).collect();
    assert!(centres.iter().any(|c| c != &centres[0]), "centres expected to differ");
    for far in [1e6, -1e6, 1e150, 1e300, f64::MAX] {
        let x = state_of(&v).map(|x| x + far);
        net.evaluate(&mut site, &v, &x).unwrap();
        assert_partition(site.basis());
        let y = out(&net, &site);
        assert!(y.iter().all(|y| y.is_finite()), "far = {far}: {y:?}");
        // A convex combination of the active weights.
        let bound = site.cells().iter().flat_map(|&c| net.cell_weights(c)).fold(0.0f64, |m, w| m.max(w.abs()));
        assert!(y.iter().all(|y| y.abs() <= bound * (1.0 + 1e-12)));
        // Same cells, no centre moved.
        let now: Vec<Vec<f64>> = site.cells().iter().map(|&c| net.cell_centre(c).to_vec()).collect();
        assert_eq!(now, centres);
    }
    // At 1e6 away the nearest centre dominates instead of the sum underflowing to the fallback.
    let x = state_of(&v).map(|x| x + 1e6);
    net.evaluate(&mut site, &v, &x).unwrap();
    let max = site.basis().iter().fold(0.0f64, |m, &b| m.max(b));
    assert!(max > 0.999, "nearest centre should take the whole mass, max basis {max}");
    // And back near the path the output is what it was.
    net.evaluate(&mut site, &v, &state_of(&v)).unwrap();
    assert_eq!(out(&net, &site), reference);
}

#[test]
fn non_finite_and_out_of_range_inputs_are_refused() {
    let mut net = Cram::new(controller_config()).unwrap();
    let mut site = net.new_site();
    let v = [0.1, 0.2, 0.01, 0.02, 0.3, 0.4];
    let x = [0.0; 8];
    net.evaluate(&mut site, &v, &x).unwrap();
    net.learn(&site, &[1.0, 2.0], 1.0);
    let before = (net.clone(), site.clone(), out(&net, &site));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut vb = v;
        vb[3] = bad;
        assert_eq!(net.evaluate(&mut site, &vb, &x), Err(NetworkError::NonFinite { field: "index" }));
        let mut xb = x;
        xb[7] = bad;
        assert_eq!(net.evaluate(&mut site, &v, &xb), Err(NetworkError::NonFinite { field: "state" }));
    }
    let mut vb = v;
    vb[2] = 1e300;
    match net.evaluate(&mut site, &vb, &x) {
        Err(NetworkError::OutOfRange { field: "index", component: 2, value, limit }) => {
            assert_eq!(value, 1e300);
            assert_eq!(limit, INDEX_LIMIT * 0.2);
        }
        other => panic!("expected OutOfRange, got {other:?}"),
    }
    // A finite index that overflows to infinity once divided by a small cell size.
    let mut cfg = controller_config();
    cfg.cell_sizes[0] = 1e-10;
    let mut tiny = Cram::new(cfg).unwrap();
    let mut s = tiny.new_site();
    assert!(matches!(
        tiny.evaluate(&mut s, &[f64::MAX, 0.0, 0.0, 0.0, 0.0, 0.0], &x),
        Err(NetworkError::OutOfRange { component: 0, .. })
    ));
    // Wrong lengths.
    assert_eq!(
        net.evaluate(&mut site, &v[..5], &x),
        Err(NetworkError::Dimension { field: "index", expected: 6, actual: 5 })
    );
    assert_eq!(
        net.evaluate(&mut site, &v, &[0.0; 9]),
        Err(NetworkError::Dimension { field: "state", expected: 8, actual: 9 })
    );
    let mut small = CramConfig::new(6, 8, 2, vec![1.0; 6]);
    small.layers = 3;
    let foreign = Cram::new(small).unwrap().new_site();
    let mut foreign = foreign;
    assert_eq!(
        net.evaluate(&mut foreign, &v, &x),
        Err(NetworkError::Dimension { field: "site", expected: 25, actual: 3 })
    );
    // Refused inputs changed nothing.
    assert_eq!((net.clone(), site.clone(), out(&net, &site)), before);
    // Huge but accepted inputs give a finite output.
    let vh = [1e10, -1e10, 1e9, -1e9, 1e11, -1e11];
    net.evaluate(&mut site, &vh, &[f64::MAX, -f64::MAX, 1e300, -1e300, 0.0, 0.0, 0.0, 0.0]).unwrap();
    assert_partition(site.basis());
    assert!(out(&net, &site).iter().all(|y| y.is_finite()));
}

// ---------------------------------------------------------------------------------------------
// Property: arbitrary inputs never panic and never give a non-finite output.

fn any_input() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        -1e300..1e300f64,
        -1e12..1e12f64,
        -10.0..10.0f64,
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(-0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn fuzz_evaluate_never_panics_nor_outputs_non_finite(
        index in proptest::collection::vec(any_input(), 6),
        state in proptest::collection::vec(any_input(), 8),
        basis in prop_oneof![Just(BasisKind::Cram), Just(BasisKind::Cmac)],
        offsets in prop_oneof![Just(OffsetScheme::Uniform), Just(OffsetScheme::Asymmetric)],
    ) {
        let mut cfg = controller_config();
        cfg.basis = basis;
        cfg.offsets = offsets;
        let mut net = Cram::new(cfg).unwrap();
        let mut site = net.new_site();
        // Some trained weights near the origin, and a previous evaluation at the site.
        let v0 = [0.1, 0.2, 0.01, 0.02, 0.3, 0.4];
        net.evaluate(&mut site, &v0, &[0.0; 8]).unwrap();
        net.learn(&site, &[1.0, -3.0], 1.0);
        match net.evaluate(&mut site, &index, &state) {
            Ok(()) => {
                let b = site.basis();
                prop_assert!(b.iter().all(|b| b.is_finite() && (0.0..=1.0).contains(b)));
                prop_assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                let mut y = [0.0; 2];
                net.output(&site, &mut y);
                prop_assert!(y.iter().all(|y| y.is_finite()));
                net.learn(&site, &[0.5, 0.5], 1.0);
                net.output(&site, &mut y);
                prop_assert!(y.iter().all(|y| y.is_finite()));
            }
            Err(NetworkError::NonFinite { .. }) => {
                prop_assert!(index.iter().chain(&state).any(|x| !x.is_finite()));
            }
            Err(NetworkError::OutOfRange { component, .. }) => {
                prop_assert!((index[component] / net.config().cell_sizes[component]).abs() > INDEX_LIMIT);
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
        // The site still works afterwards.
        net.evaluate(&mut site, &v0, &[0.0; 8]).unwrap();
        let mut y = [0.0; 2];
        net.output(&site, &mut y);
        prop_assert!(y.iter().all(|y| y.is_finite()));
    }
}
