//! Memory capacity, reserved cells, allocation on the hot path, config validation.

use super::*;
use cram_core::budget::MEMORY_BYTES;

// Memory capacity and allocation.

#[test]
fn memory_full_is_a_clear_error() {
    let mut cfg = controller_config();
    cfg.max_cells = 30;
    cfg.reserve_cells = 10;
    let mut net = Cram::new(cfg).unwrap();
    let mut a = net.new_site();
    let v = [0.1, 0.2, 0.01, 0.02, 0.3, 0.4];
    net.evaluate(&mut a, &v, &[0.0; 8]).unwrap();
    net.learn(&a, &[1.0, 1.0], 1.0);
    assert_eq!(net.stored_cells(), 25);
    let mut b = net.new_site();
    let far = [10.1, -20.2, 5.01, 5.02, 8.3, -7.4];
    assert_eq!(net.evaluate(&mut b, &far, &[0.0; 8]), Err(NetworkError::MemoryFull { max_cells: 30 }));
    assert_eq!(net.stored_cells(), 30);
    assert!(!b.is_valid());
    assert_eq!(out(&net, &b), [0.0, 0.0]);
    let norm = net.weight_norm();
    net.learn(&b, &[5.0, 5.0], 1.0); // no-op on an invalid site
    assert_eq!(net.weight_norm(), norm);
    assert!(NetworkError::MemoryFull { max_cells: 30 }.to_string().contains("30"));
    // Existing cells still work.
    net.evaluate(&mut b, &v, &[0.0; 8]).unwrap();
    assert_eq!(b.cells(), a.cells());
}

#[test]
fn reserve_cells_prevents_allocation_and_the_hot_path_never_allocates() {
    let mut cfg = controller_config();
    cfg.reserve_cells = 1000;
    let mut net = Cram::new(cfg).unwrap();
    let (capacity, slots) = (net.cell_capacity(), net.table_slots());
    assert!(capacity >= 1000 && slots >= 2000);
    let mut site = net.new_site();
    // 40 far-apart points × 25 layers = 1000 new cells.
    let points: Vec<[f64; 6]> = (0..40).map(|k| [k as f64 * 10.0, 0.0, 0.0, 0.0, 0.0, 0.0]).collect();
    let x = [0.5; 8];
    let mut y = [0.0; 2];
    let a0 = allocations();
    for p in &points {
        net.evaluate(&mut site, p, &x).unwrap();
        net.output(&site, &mut y);
        net.update(&site, &[0.1, -0.1], 0.01, LeakTarget::ActiveMean, 1e-3);
        net.learn(&site, &[0.3, 0.2], 0.5);
    }
    let a1 = allocations();
    assert_eq!(net.stored_cells(), 1000);
    assert_eq!(a1 - a0, 0, "creating cells within reserve_cells allocated");
    assert_eq!((net.cell_capacity(), net.table_slots()), (capacity, slots));
    // Existing cells, moving along a path: no allocation at all.
    for n in 0..500 {
        let t = n as f64 * 0.001;
        let p = [t.sin() * 0.5, t.cos() * 0.5, 0.0, 0.0, 0.0, 0.0];
        net.evaluate(&mut site, &points[n % 40], &x).unwrap();
        net.output(&site, &mut y);
        net.update(&site, &[p[0], p[1]], 0.01, LeakTarget::Zero, 1e-3);
    }
    assert_eq!(allocations() - a1, 0, "evaluate/output/update on existing cells allocated");
    // Beyond the reserve, storage and table grow (by doubling).
    let a2 = allocations();
    net.evaluate(&mut site, &[-1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], &x).unwrap();
    assert!(allocations() > a2, "the counting allocator must see the growth");
    assert!(net.cell_capacity() > capacity && net.table_slots() == 2 * slots);
    assert_eq!(net.stored_cells(), 1025);
}

#[test]
fn config_validation_names_the_field() {
    let good = controller_config();
    assert_eq!(good.validate(), Ok(()));
    let field = |c: CramConfig| match c.validate() {
        Err(NetworkError::Config { field, .. }) | Err(NetworkError::Dimension { field, .. }) => field,
        other => panic!("expected an error, got {other:?}"),
    };
    let with = |f: &dyn Fn(&mut CramConfig)| {
        let mut c = good.clone();
        f(&mut c);
        c
    };
    assert_eq!(field(with(&|c| c.layers = 0)), "layers");
    assert_eq!(field(with(&|c| c.index_dim = 0)), "index_dim");
    assert_eq!(field(with(&|c| c.outputs = 0)), "outputs");
    assert_eq!(field(with(&|c| c.cell_sizes.pop().map(|_| ()).unwrap())), "cell_sizes");
    assert_eq!(field(with(&|c| c.cell_sizes[1] = 0.0)), "cell_sizes");
    assert_eq!(field(with(&|c| c.cell_sizes[1] = f64::NAN)), "cell_sizes");
    assert_eq!(field(with(&|c| c.sigma = 0.0)), "sigma");
    assert_eq!(field(with(&|c| c.sigma = 1e-200)), "sigma");
    assert_eq!(field(with(&|c| c.sigma = f64::INFINITY)), "sigma");
    assert_eq!(field(with(&|c| c.max_cells = 0)), "max_cells");
    assert_eq!(field(with(&|c| c.max_cells = u32::MAX as usize)), "max_cells");
    assert_eq!(field(with(&|c| c.reserve_cells = c.max_cells + 1)), "reserve_cells");
    assert!(Cram::new(with(&|c| c.outputs = 0)).is_err());
    // state_dim = 0 is a pure CMAC.
    assert!(Cram::new(with(&|c| c.state_dim = 0)).is_ok());
}

#[test]
fn config_serde_uses_defaults_and_rejects_unknown_fields() {
    let json = r#"{"index_dim": 6, "state_dim": 8, "outputs": 2, "cell_sizes": [3, 3, 0.2, 0.2, 1, 1]}"#;
    let cfg: CramConfig = serde_json::from_str(json).unwrap();
    assert_eq!(cfg, controller_config());
    let json = r#"{"index_dim": 1, "state_dim": 0, "outputs": 1, "cell_sizes": [1], "offsets": "asymmetric",
                   "basis": "cmac", "layers": 8}"#;
    let cfg: CramConfig = serde_json::from_str(json).unwrap();
    assert_eq!((cfg.offsets, cfg.basis, cfg.layers), (OffsetScheme::Asymmetric, BasisKind::Cmac, 8));
    let json = r#"{"index_dim": 1, "state_dim": 0, "outputs": 1, "cell_sizes": [1], "sigmaa": 1}"#;
    assert!(serde_json::from_str::<CramConfig>(json).is_err());
    assert_eq!(serde_json::to_string(&OffsetScheme::Uniform).unwrap(), "\"uniform\"");
    assert_eq!(serde_json::to_string(&BasisKind::Cram).unwrap(), "\"cram\"");
    assert_eq!(serde_json::to_string(&LeakTarget::ActiveMean).unwrap(), "\"active_mean\"");
}

fn config_field(e: NetworkError) -> &'static str {
    match e {
        NetworkError::Config { field, .. } => field,
        other => panic!("not a config error: {other}"),
    }
}

#[test]
fn hardening_network_sizes_are_checked_together_before_allocating() {
    // Was: an allocation of 32 GB that aborted the process.
    let e = Cram::new(CramConfig::new(2, 2, 1_000_000, vec![1.0, 1.0])).unwrap_err();
    assert!(e.to_string().contains("budget") && e.to_string().contains("outputs 1000000"), "{e}");
    assert_eq!(config_field(e), "max_cells");
    // Each size plausible alone, too much together.
    let wide = CramConfig { max_cells: 1 << 22, ..CramConfig::new(6, 400, 400, vec![1.0; 6]) };
    assert!(wide.footprint() > MEMORY_BYTES as u128);
    assert_eq!(config_field(Cram::new(wide).unwrap_err()), "max_cells");
    // The paper's networks fit many times over.
    let paper = CramConfig::new(6, 8, 2, vec![1.0; 6]);
    assert!(paper.footprint() * 3 < MEMORY_BYTES as u128 / 4);
    Cram::new(paper).unwrap();
}
