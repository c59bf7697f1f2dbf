//! Helpers shared by the network test files.

/// (index, state) along a smooth path that crosses many cells.
pub fn sample(n: usize) -> ([f64; 6], [f64; 8]) {
    let t = n as f64 * 2e-3;
    let th = [0.6 * t.sin(), 1.2 + 0.8 * (0.5 * t).sin()];
    let thd = [0.6 * t.cos(), 0.4 * (0.5 * t).cos()];
    let thdd = [-0.6 * t.sin(), -0.2 * (0.5 * t).sin()];
    let v = [th[0], th[1], thd[0], thd[1], thdd[0], thdd[1]];
    let x = [th[0] + 0.01, th[1] - 0.01, thd[0], thd[1], th[0], th[1], thd[0] * 0.9, thd[1] * 0.9];
    (v, x)
}

/// The bit patterns, for bitwise comparisons with a readable diff.
pub fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
