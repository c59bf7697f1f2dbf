//! Tests of the CRAM network (`cram_core::network`), one module per part of it; the counting
//! allocator and the helpers here are shared by all of them.

mod cells;
mod files;
mod inputs;
mod learning;
mod memory;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use cram_core::network::{
    io, spline_factor, BasisKind, Cram, CramConfig, LeakTarget, NetworkError, OffsetScheme, Site, INDEX_LIMIT, NO_CELL,
};
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------------
// A counting allocator: counts the allocations made by the current thread, so a test can check
// that a section of code does not allocate (tests run on several threads at once).

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

// ---------------------------------------------------------------------------------------------
// Helpers.

/// splitmix64: a small deterministic generator, so the tests need no `rand`.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn fill(&mut self, v: &mut [f64], lo: f64, hi: f64) {
        for x in v {
            *x = self.uniform(lo, hi);
        }
    }
}

fn out(net: &Cram, site: &Site) -> Vec<f64> {
    let mut y = vec![0.0; net.config().outputs];
    net.output(site, &mut y);
    y
}

fn assert_partition(basis: &[f64]) {
    let sum: f64 = basis.iter().sum();
    assert!((sum - 1.0).abs() < 1e-12, "basis sums to {sum}: {basis:?}");
    assert!(basis.iter().all(|b| (0.0..=1.0).contains(b)), "basis outside [0,1]: {basis:?}");
}

/// The paper's controller shape: 6 index inputs (θ_d, θ̇_d, θ̈_d of two joints), 8 state
/// inputs, 2 outputs, 25 layers, Table III cell sizes.
fn controller_config() -> CramConfig {
    CramConfig::new(6, 8, 2, vec![3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
}

/// A smooth 6-input, 2-output target over the box [-1, 1]^6.
fn target(v: &[f64; 6]) -> [f64; 2] {
    [
        (1.3 * v[0]).sin() * (0.8 * v[1]).cos() + 0.5 * (v[2] + 0.5 * v[3]).sin() + 0.3 * (v[4] - v[5]).cos(),
        0.5 * (v[0] - v[2]).cos() + 0.4 * (v[1] * v[4]).sin() + 0.2 * v[5],
    ]
}

/// The state fed to the RBFs: a smooth function of the index (8 components).
fn state_of(v: &[f64; 6]) -> [f64; 8] {
    [v[0], v[1], v[2], v[3], v[4], v[5], (v[0] * v[1]).sin(), (v[2] - v[5]).cos()]
}

fn path(t: f64) -> [f64; 6] {
    [
        (0.7 * t).sin(),
        (0.5 * t + 0.3).cos(),
        0.8 * (1.1 * t + 1.0).sin(),
        (0.3 * t).sin() * (0.9 * t).cos(),
        0.6 * (1.7 * t + 2.0).sin(),
        (0.4 * t - 1.0).cos(),
    ]
}
