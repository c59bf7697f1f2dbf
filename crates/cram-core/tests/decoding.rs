//! Fuzzing crafted files with valid checksums (proptest): network files whose every stored size
//! and count is varied to extremes, and learner checkpoints whose config and state are edited
//! to disagree or to ask for huge sizes. Decoding gives a working object or an error — never a
//! panic — and the process's peak memory stays bounded (read from `/proc/self/status`; this
//! file holds one test, so its process is its own).

use std::cell::Cell;

use cram_core::container;
use cram_core::experiment::{AnyLearner, ExperimentConfig, ExperimentError};
use cram_core::network::{Cram, NetworkError};
use cram_core::trajectory::{CatchingTaskConfig, TrajectoryConfig};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};
use serde::Serialize;

/// The stored fields of a network file, with every size free (postcard encodes `u64` as the
/// varint it uses for `usize`, and `u32` as the varint of an enum's variant index).
#[derive(Serialize, Debug, Clone)]
struct RawConfig {
    layers: u64,
    index_dim: u64,
    state_dim: u64,
    outputs: u64,
    cell_sizes: Vec<f64>,
    offsets: u32,
    basis: u32,
    sigma: f64,
    max_cells: u64,
    reserve_cells: u64,
}

#[derive(Serialize, Debug, Clone)]
struct RawNetwork {
    config: RawConfig,
    layers: Vec<u32>,
    coords: Vec<i64>,
    weights: Vec<f64>,
    centres: Vec<f64>,
}

fn extreme() -> impl Strategy<Value = u64> {
    prop_oneof![
        prop::sample::select(vec![
            0,
            1,
            2,
            25,
            65_535,
            65_536,
            65_537,
            (1 << 31) - 1,
            (1 << 32) - 2,
            (1 << 32) - 1,
            1 << 32,
            1 << 40,
            (1 << 63) - 1,
            u64::MAX
        ]),
        0..64u64,
    ]
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![prop::sample::select(vec![0.0, -1.0, 1e-300, 1e300, f64::INFINITY, f64::NAN, 0.1, 1.0]), -10.0..10.0f64,]
}

prop_compose! {
    fn raw_network()(
        layers in extreme(), index_dim in extreme(), state_dim in extreme(), outputs in extreme(),
        n_sizes in 0..8usize, size in float(), offsets in 0..3u32, basis in 0..4u32, sigma in float(),
        max_cells in extreme(), reserve_cells in extreme(), cells in 0..6usize, layer in 0..4u32,
        coord in any::<i64>(), weight in float(), plausible in any::<bool>(),
    ) -> RawNetwork {
        // Half the cases keep the sizes consistent with each other (and so decode), varying
        // one extreme at a time.
        let (index_dim, state_dim, outputs, n_sizes, size, sigma, max_cells, reserve_cells) = if plausible {
            let d = n_sizes.max(1);
            (d as u64, state_dim % 9, outputs % 5 + 1, d, if size.is_finite() { size.abs().clamp(0.1, 1e6) } else { 1.0 }, 0.1, max_cells.max(64), reserve_cells % 64)
        } else {
            (index_dim, state_dim, outputs, n_sizes, size, sigma, max_cells, reserve_cells)
        };
        let layers = if plausible { layers % 70_000 } else { layers };
        let coord = if plausible { coord % 1000 } else { coord };
        let per = |n: u64| cells * n.min(8) as usize;
        RawNetwork {
            config: RawConfig {
                layers, index_dim, state_dim, outputs, cell_sizes: vec![size; n_sizes], offsets, basis,
                sigma, max_cells, reserve_cells,
            },
            layers: vec![layer; cells],
            coords: vec![coord; per(index_dim)],
            weights: vec![weight; per(outputs)],
            centres: vec![weight; per(state_dim)],
        }
    }
}

fn network_file(raw: &RawNetwork) -> Vec<u8> {
    container::frame(&cram_core::network::io::MAGIC, 1, &postcard::to_stdvec(raw).unwrap())
}

fn base_checkpoint() -> serde_json::Value {
    let config = ExperimentConfig {
        trials: 1,
        trajectory: TrajectoryConfig::Catching(CatchingTaskConfig { hold_time: 0.1, ..Default::default() }),
        ..ExperimentConfig::<2>::default()
    };
    let mut learner = config.build().unwrap();
    learner.run_trial(None);
    let bytes = learner.checkpoint_bytes(&config);
    serde_json::from_slice(&bytes[container::HEADER_LEN..bytes.len() - container::TRAILER_LEN]).unwrap()
}

/// Paths into a checkpoint's JSON to edit.
const PATHS: &[&str] = &[
    "/config/trials",
    "/config/trial/substeps",
    "/config/trial/period",
    "/config/controller/beta",
    "/config/controller/networks/0/layers",
    "/config/controller/networks/1/max_cells",
    "/config/controller/networks/2/reserve_cells",
    "/state/Elastic/Neuroadaptive/config/beta",
    "/state/Elastic/Neuroadaptive/networks/0/config/layers",
    "/state/Elastic/Neuroadaptive/networks/0/config/outputs",
    "/state/Elastic/Neuroadaptive/networks/1/config/index_dim",
    "/state/Elastic/Neuroadaptive/networks/2/config/max_cells",
    "/state/Elastic/Neuroadaptive/networks/2/config/reserve_cells",
    "/state/Elastic/Neuroadaptive/networks/0/layers",
    "/state/Elastic/Neuroadaptive/networks/1/weights",
    "/state/Elastic/Neuroadaptive/sites/gamma1/cells",
    "/state/Elastic/Neuroadaptive/previous/theta_dot",
    "/history",
];

fn json_value() -> impl Strategy<Value = serde_json::Value> {
    prop_oneof![
        extreme().prop_map(serde_json::Value::from),
        (-1e6..1e6f64).prop_map(serde_json::Value::from),
        any::<bool>().prop_map(serde_json::Value::from),
        Just(serde_json::Value::Null),
        prop::collection::vec(extreme(), 0..30).prop_map(serde_json::Value::from),
        "[a-z]{0,4}".prop_map(serde_json::Value::from),
    ]
}

/// A runner with a fixed seed (the same cases on every run, in CI too).
fn seeded_runner(cases: u32) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let rng = TestRng::deterministic_rng(config.rng_algorithm);
    TestRunner::new_with_rng(config, rng)
}

/// Peak resident memory of this process, bytes (`VmHWM`), where Linux reports it.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

#[test]
fn fuzz_crafted_files_decode_or_fail_cleanly_within_bounded_memory() {
    let mut runner = seeded_runner(300);
    let (loaded, refused) = (Cell::new(0), Cell::new(0));
    runner
        .run(&raw_network(), |raw| {
            match Cram::from_bytes(&network_file(&raw)) {
                Ok(mut net) => {
                    let c = net.config().clone();
                    if c.index_dim <= 64 && c.state_dim <= 64 {
                        let mut site = net.new_site();
                        let _ = net.evaluate(&mut site, &vec![0.0; c.index_dim], &vec![0.0; c.state_dim]);
                    }
                    loaded.set(loaded.get() + 1);
                }
                Err(NetworkError::Format(m)) => {
                    prop_assert!(!m.is_empty());
                    refused.set(refused.get() + 1);
                }
                Err(other) => prop_assert!(false, "not a format error: {other}"),
            }
            Ok(())
        })
        .unwrap();
    assert!(loaded.get() > 0 && refused.get() > 0, "loaded {}, refused {}", loaded.get(), refused.get());

    let base = base_checkpoint();
    let edits = prop::collection::vec((prop::sample::select(PATHS), json_value()), 1..4);
    let mut runner = seeded_runner(60);
    let (loaded, refused) = (Cell::new(0), Cell::new(0));
    runner
        .run(&edits, |edits| {
            let mut doc = base.clone();
            for (path, value) in edits {
                if let Some(slot) = doc.pointer_mut(path) {
                    *slot = value;
                }
            }
            let bytes = container::frame(b"CRAMLRN\0", 1, &serde_json::to_vec(&doc).unwrap());
            match AnyLearner::from_checkpoint_bytes(&bytes) {
                Ok((_, mut learner)) => {
                    learner.run_trial(None);
                    loaded.set(loaded.get() + 1);
                }
                Err(ExperimentError::Checkpoint(_)) | Err(ExperimentError::Budget(_)) => refused.set(refused.get() + 1),
                Err(other) => {
                    // The stored config is checked like any config: a named error.
                    prop_assert!(!other.to_string().is_empty());
                    refused.set(refused.get() + 1);
                }
            }
            Ok(())
        })
        .unwrap();
    assert!(loaded.get() > 0 && refused.get() > 0, "loaded {}, refused {}", loaded.get(), refused.get());
    if let Some(peak) = peak_rss() {
        assert!(peak < 1 << 30, "peak RSS {} MiB", peak >> 20);
        println!("peak RSS {} MiB", peak >> 20);
    }
}
