//! The basis functions: the cell spline (eq. 95), the RBF factor (eq. 96) and the guarded
//! normalisation `F̄_j = F_j / Σ_k F_k`.

/// The spline factor of a cell, `f = Π_i h_i²(1 − h_i)²` (eq. 95, written there as
/// `h² − 2h³ + h⁴`), for the normalised position `h ∈ [0, 1)^d` inside the cell.
///
/// It is 0 on the cell's faces, peaks at `16^−d` in the centre, and is C¹ across faces
/// (value and first derivative vanish there), which makes the normalised CMAC output continuous.
#[inline]
pub fn spline_factor(h: &[f64]) -> f64 {
    h.iter().fold(1.0, |f, &h| {
        let g = h * (1.0 - h);
        f * (g * g)
    })
}

/// `floor(s)` as an integer, for `|s| < 2^62`, without a libm call (`f64::floor` is a
/// function call on baseline x86-64). Exact: truncation toward zero, then one step down for
/// negative non-integers.
#[inline(always)]
pub(crate) fn floor_i64(s: f64) -> i64 {
    let t = s as i64;
    t - i64::from((t as f64) > s)
}

/// Normalise the spline factors alone: `F̄_j = f_j / Σ f_k`; if that sum is zero or not a
/// normal number, every layer gets `1 / L`.
pub(crate) fn normalise_spline(spline: &[f64], out: &mut [f64]) {
    let sum: f64 = spline.iter().sum();
    if sum.is_normal() {
        for (o, &f) in out.iter_mut().zip(spline) {
            *o = f / sum;
        }
    } else {
        out.fill(1.0 / out.len() as f64);
    }
}

/// Normalise the CRAM basis `F_j = f_j · exp(−d_j² / (2σ²))`, given the spline factors `f_j`,
/// the squared state distances `d_j² = ‖x − c_j‖²` and `inv_two_sigma2 = 1 / (2σ²)`.
///
/// The RBF factor is computed as `exp(−(d_j² − d_min²) / (2σ²))` where `d_min²` is the
/// smallest `d_j²` among the cells whose spline factor is nonzero: identical after
/// normalisation, and the nearest such cell gets the factor exactly 1, so the sum cannot
/// underflow merely because the state is far from every centre. Cells with `f_j = 0`
/// contribute 0 without evaluating the exponential.
///
/// Fallbacks, in order: if no cell has a nonzero spline factor with a finite distance, or the
/// sum is still zero or not normal, the spline-only normalisation [`normalise_spline`] is
/// used; if that sum is not normal either, the basis is uniform `1 / L`. So the result is
/// always finite, in `[0, 1]`, and sums to 1 up to rounding.
pub(crate) fn normalise_cram(spline: &[f64], d2: &[f64], inv_two_sigma2: f64, out: &mut [f64]) {
    let mut d_min = f64::INFINITY;
    for (&f, &d) in spline.iter().zip(d2) {
        if f > 0.0 && d < d_min {
            d_min = d;
        }
    }
    if d_min.is_finite() {
        let mut sum = 0.0;
        for ((o, &f), &d) in out.iter_mut().zip(spline).zip(d2) {
            let v = if f > 0.0 { f * (-(d - d_min) * inv_two_sigma2).exp() } else { 0.0 };
            *o = v;
            sum += v;
        }
        if sum.is_normal() {
            for o in out.iter_mut() {
                *o /= sum;
            }
            return;
        }
    }
    normalise_spline(spline, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_matches_std() {
        for &s in &[0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999, -2.999, 1e15 + 0.5, -1e15 - 0.5, -1e-300] {
            assert_eq!(floor_i64(s), s.floor() as i64, "s = {s}");
        }
    }

    #[test]
    fn far_state_does_not_underflow() {
        let spline = [0.5, 0.25, 0.0];
        let d2 = [1e12, 1e12 + 1e-3, 0.0];
        let mut out = [0.0; 3];
        normalise_cram(&spline, &d2, 1.0 / (2.0 * 0.01), &mut out);
        assert!(out[0] > 0.99 && out[2] == 0.0, "{out:?}");
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn all_zero_spline_gives_uniform() {
        let mut out = [0.0; 4];
        normalise_cram(&[0.0; 4], &[1.0; 4], 1.0, &mut out);
        assert_eq!(out, [0.25; 4]);
    }
}
