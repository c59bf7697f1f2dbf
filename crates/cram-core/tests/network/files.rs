//! Saving and loading networks: bitwise round trips, JSON, damaged files.

use super::*;

// Save and load.

fn trained(offsets: OffsetScheme) -> Cram {
    let mut cfg = controller_config();
    cfg.offsets = offsets;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    for n in 0..600 {
        let v = path(n as f64 * 0.05);
        net.evaluate(&mut site, &v, &state_of(&v)).unwrap();
        net.learn(&site, &target(&v), 0.7);
    }
    net
}

/// Outputs at held-out points, each through a fresh site, as bit patterns.
fn output_bits(net: &mut Cram) -> Vec<u64> {
    let mut site = net.new_site();
    let mut bits = Vec::new();
    for n in 0..300 {
        let v = path(n as f64 * 0.1 + 0.033);
        let x = state_of(&v).map(|x| x * 1.01);
        net.evaluate(&mut site, &v, &x).unwrap();
        bits.extend(out(net, &site).iter().map(|y| y.to_bits()));
    }
    bits
}

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("cram-network-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn save_load_round_trips_bitwise() {
    for offsets in [OffsetScheme::Uniform, OffsetScheme::Asymmetric] {
        let net = trained(offsets);
        assert!(net.stored_cells() > 100 && net.weight_norm() > 0.1);
        let path = temp_path(&format!("net-{offsets:?}.cram"));
        net.save(&path).unwrap();
        let loaded = Cram::load(&path).unwrap();
        assert_eq!(loaded, net);
        for c in 0..net.stored_cells() as u32 {
            assert_eq!(loaded.cell_key(c), net.cell_key(c));
            assert_eq!(loaded.find_cell(net.cell_key(c).0, net.cell_key(c).1), Some(c));
        }
        let (mut a, mut b) = (net.clone(), loaded);
        assert_eq!(output_bits(&mut a), output_bits(&mut b));
        assert_eq!(a, b, "identical evaluations keep the networks identical");
        // Overwriting is atomic and leaves no temporary file behind.
        a.save(&path).unwrap();
        assert_eq!(Cram::load(&path).unwrap(), a);
        let leftovers: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(cram_core::container::TEMP_PREFIX))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        std::fs::remove_file(&path).unwrap();
        // In-memory image and serde (postcard) agree.
        let bytes = net.to_bytes();
        assert_eq!(&bytes[..8], b"CRAMNET\0");
        assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), io::FORMAT_VERSION);
        assert_eq!(Cram::from_bytes(&bytes).unwrap(), net);
        let via_serde: Cram = postcard::from_bytes(&postcard::to_stdvec(&net).unwrap()).unwrap();
        assert_eq!(via_serde, net);
        assert_eq!(&bytes[io::HEADER_LEN..bytes.len() - io::TRAILER_LEN], &postcard::to_stdvec(&net).unwrap()[..]);
    }
    assert!(matches!(Cram::load(&temp_path("does-not-exist.cram")), Err(NetworkError::Io(_))));
}

#[test]
fn json_round_trip_keeps_cells_and_weights() {
    // serde_json (without `float_roundtrip`) is only ulp-exact for f64, so compare keys exactly
    // and numbers to 1e-15 relative; the postcard and file round trips above are bitwise.
    let net = trained(OffsetScheme::Asymmetric);
    let json = serde_json::to_string(&net).unwrap();
    let back: Cram = serde_json::from_str(&json).unwrap();
    assert_eq!(back.config(), net.config());
    assert_eq!(back.stored_cells(), net.stored_cells());
    for c in 0..net.stored_cells() as u32 {
        assert_eq!(back.cell_key(c), net.cell_key(c));
        for (a, b) in back
            .cell_weights(c)
            .iter()
            .chain(back.cell_centre(c))
            .zip(net.cell_weights(c).iter().chain(net.cell_centre(c)))
        {
            assert!((a - b).abs() <= 1e-15 * b.abs(), "cell {c}: {a} vs {b}");
        }
    }
    // Inconsistent serde data is refused with a message.
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["layers"].as_array_mut().unwrap().push(serde_json::json!(0));
    let err = serde_json::from_value::<Cram>(value).unwrap_err().to_string();
    assert!(err.contains("coords"), "{err}");
}

fn format_error(bytes: &[u8]) -> String {
    match Cram::from_bytes(bytes) {
        Err(NetworkError::Format(m)) => m,
        other => panic!("expected a Format error, got {other:?}"),
    }
}

#[test]
fn corrupted_files_give_format_errors() {
    let mut cfg = CramConfig::new(2, 1, 1, vec![1.0, 1.0]);
    cfg.layers = 4;
    let mut net = Cram::new(cfg).unwrap();
    let mut site = net.new_site();
    for k in 0..5 {
        net.evaluate(&mut site, &[k as f64 * 0.7, -0.3], &[0.1 * k as f64]).unwrap();
        net.learn(&site, &[1.0], 0.5);
    }
    let bytes = net.to_bytes();
    // Every truncation.
    for len in 0..bytes.len() {
        let m = format_error(&bytes[..len]);
        assert!(m.contains("truncated"), "len {len}: {m}");
    }
    // Every single flipped bit pattern (one per byte).
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        let m = format_error(&b);
        let expected = match i {
            0..=7 => "magic",
            8..=11 => "version",
            12..=19 => "",
            _ => "CRC-32C mismatch", // new files are closed by CRC-32C (format version 2)
        };
        assert!(m.contains(expected), "byte {i}: {m}");
    }
    // Future version.
    let mut b = bytes.clone();
    b[8..12].copy_from_slice(&(io::FORMAT_VERSION + 1).to_le_bytes());
    assert!(format_error(&b).contains(&format!("unsupported format version {}", io::FORMAT_VERSION + 1)));
    // Trailing bytes.
    let mut b = bytes.clone();
    b.push(0);
    assert!(format_error(&b).contains("trailing"));
    // Wrong magic.
    assert!(format_error(b"NOTACRAMFILE-at-all-definitely").contains("magic"));
    // A file whose checksum is right but whose contents are inconsistent.
    #[derive(serde::Serialize)]
    struct Raw<'a> {
        config: &'a CramConfig,
        layers: Vec<u32>,
        coords: Vec<i64>,
        weights: Vec<f64>,
        centres: Vec<f64>,
    }
    let image = |raw: &Raw| {
        let payload = postcard::to_stdvec(raw).unwrap();
        let mut b = b"CRAMNET\0".to_vec();
        b.extend_from_slice(&1u32.to_le_bytes());
        b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        b.extend_from_slice(&payload);
        b.extend_from_slice(&io::fnv1a64(&payload).to_le_bytes());
        b
    };
    let cfg = net.config();
    let ok = Raw {
        config: cfg,
        layers: vec![0, 1],
        coords: vec![0, 0, 1, 1],
        weights: vec![0.5, 0.25],
        centres: vec![0.0, 1.0],
    };
    assert!(Cram::from_bytes(&image(&ok)).is_ok());
    let dup = Raw { layers: vec![1, 1], coords: vec![1, 1, 1, 1], ..ok };
    assert!(format_error(&image(&dup)).contains("duplicate"));
    let bad_layer = Raw {
        config: cfg,
        layers: vec![0, 4],
        coords: vec![0, 0, 1, 1],
        weights: vec![0.5, 0.25],
        centres: vec![0.0, 1.0],
    };
    assert!(format_error(&image(&bad_layer)).contains("layer"));
    let short = Raw {
        config: cfg,
        layers: vec![0, 1],
        coords: vec![0, 0, 1],
        weights: vec![0.5, 0.25],
        centres: vec![0.0, 1.0],
    };
    assert!(format_error(&image(&short)).contains("coords"));
    let nan = Raw {
        config: cfg,
        layers: vec![0, 1],
        coords: vec![0, 0, 1, 1],
        weights: vec![0.5, f64::NAN],
        centres: vec![0.0, 1.0],
    };
    assert!(format_error(&image(&nan)).contains("non-finite"));
    assert_eq!(io::fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(io::fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
}
