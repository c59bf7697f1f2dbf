//! The weight side of a network: the output `Γŵ` and the update (88) over a site's active
//! cells. Every path sums in the order of [`split_sum`] and updates with the same operations,
//! so the general, the fixed-size and the AVX2 paths give the same bits.

use super::{LeakTarget, Memory, Site};

pub(super) fn output_into(mem: &Memory, site: &Site, out: &mut [f64]) {
    if !site.valid {
        out.fill(0.0);
        return;
    }
    match out.len() {
        1 => output_n::<1>(mem, site, out),
        2 => output_2(mem, site, out),
        3 => output_n::<3>(mem, site, out),
        4 => output_n::<4>(mem, site, out),
        _ => {
            for (k, o) in out.iter_mut().enumerate() {
                *o = split_sum(&site.cells, &site.basis, |id, b| b * mem.weights(id)[k]);
            }
        }
    }
}

/// `Σ_j term(cells[j], basis[j])` with even and odd layers in two partial sums (half the
/// dependency chain of a sequential sum), added at the end. Deterministic; every output and
/// leak-target path uses this same order, so they give the same bits.
#[inline(always)]
fn split_sum(cells: &[u32], basis: &[f64], term: impl Fn(u32, f64) -> f64) -> f64 {
    let (mut even, mut odd) = (0.0, 0.0);
    let (mut c, mut b) = (cells.chunks_exact(2), basis.chunks_exact(2));
    for (c, b) in (&mut c).zip(&mut b) {
        even += term(c[0], b[0]);
        odd += term(c[1], b[1]);
    }
    if let (&[c], &[b]) = (c.remainder(), b.remainder()) {
        even += term(c, b);
    }
    even + odd
}

/// [`output_into`] for `O` outputs, accumulating in registers, in the order of [`split_sum`]
/// (a cell's `O` weights are one small array, so the products and sums are packed vector ops).
#[inline(always)]
fn output_n<const O: usize>(mem: &Memory, site: &Site, out: &mut [f64]) {
    let (mut even, mut odd) = ([0.0; O], [0.0; O]);
    let weights = mem.weights_n::<O>();
    let (mut c, mut b) = (site.cells.chunks_exact(2), site.basis.chunks_exact(2));
    for (c, b) in (&mut c).zip(&mut b) {
        let (w0, w1) = (&weights[c[0] as usize], &weights[c[1] as usize]);
        for k in 0..O {
            even[k] += b[0] * w0[k];
            odd[k] += b[1] * w1[k];
        }
    }
    if let (&[c], &[b]) = (c.remainder(), b.remainder()) {
        let w0 = &weights[c as usize];
        for k in 0..O {
            even[k] += b * w0[k];
        }
    }
    for k in 0..O {
        out[k] = even[k] + odd[k];
    }
}

pub(super) fn update_cells(
    mem: &mut Memory,
    alpha: &mut [f64],
    site: &Site,
    gradient: &[f64],
    leak: f64,
    target: LeakTarget,
    dt: f64,
) {
    if !site.valid || !leak.is_finite() || !dt.is_finite() || !gradient.iter().all(|g| g.is_finite()) {
        return;
    }
    let mean = leak != 0.0 && target == LeakTarget::ActiveMean;
    match gradient.len() {
        1 => update_n::<1>(mem, site, gradient, leak, mean, dt),
        2 => update_2(mem, site, gradient, leak, mean, dt),
        3 => update_n::<3>(mem, site, gradient, leak, mean, dt),
        4 => update_n::<4>(mem, site, gradient, leak, mean, dt),
        _ => {
            let inv = 1.0 / site.cells.len() as f64;
            for (k, a) in alpha.iter_mut().enumerate() {
                *a = if mean { split_sum(&site.cells, &site.basis, |id, _| mem.weights(id)[k]) * inv } else { 0.0 };
            }
            for (&id, &b) in site.cells.iter().zip(&site.basis) {
                for ((w, &g), &a) in mem.weights_mut(id).iter_mut().zip(gradient).zip(alpha.iter()) {
                    let next = *w + dt * (b * g - leak * (*w - a));
                    if next.is_finite() {
                        *w = next;
                    }
                }
            }
        }
    }
}

/// [`update_cells`] for `O` outputs with the leak target in registers (same operations and
/// order as the general path, so the same bits). Branch-free per weight, so a cell's `O`
/// weights update as one packed vector.
#[inline(always)]
fn update_n<const O: usize>(mem: &mut Memory, site: &Site, gradient: &[f64], leak: f64, mean: bool, dt: f64) {
    let g: &[f64; O] = gradient.try_into().expect("O outputs");
    let mut alpha = [0.0; O];
    if mean {
        let weights = mem.weights_n::<O>();
        let (mut even, mut odd) = ([0.0; O], [0.0; O]);
        let mut c = site.cells.chunks_exact(2);
        for c in &mut c {
            let (w0, w1) = (&weights[c[0] as usize], &weights[c[1] as usize]);
            for k in 0..O {
                even[k] += w0[k];
                odd[k] += w1[k];
            }
        }
        if let &[c] = c.remainder() {
            let w0 = &weights[c as usize];
            for k in 0..O {
                even[k] += w0[k];
            }
        }
        let inv = 1.0 / site.cells.len() as f64;
        for k in 0..O {
            alpha[k] = (even[k] + odd[k]) * inv;
        }
    }
    // In registers: the compiler cannot tell that `gradient` does not alias the weights.
    let g = *g;
    let weights = mem.weights_n_mut::<O>();
    for (&id, &b) in site.cells.iter().zip(&site.basis) {
        let w = &mut weights[id as usize];
        let mut next = [0.0; O];
        for k in 0..O {
            next[k] = w[k] + dt * (b * g[k] - leak * (w[k] - alpha[k]));
        }
        for k in 0..O {
            // An update that would overflow leaves the weight as it was: never a non-finite
            // weight (`x − x` is 0 exactly when `x` is finite: two vector ops, no branch).
            #[allow(clippy::eq_op)] // `x − x` on purpose: NaN for ±∞ and NaN, else 0
            let finite = next[k] - next[k] == 0.0;
            w[k] = if finite { next[k] } else { w[k] };
        }
    }
}

/// [`output_n`] for two outputs (the controllers of a two-link arm), with an AVX2 path.
fn output_2(mem: &Memory, site: &Site, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if super::basis::avx2() {
        // SAFETY: the CPU supports AVX2 (checked at run time).
        return unsafe { avx2::output_2(mem, site, out) };
    }
    output_n::<2>(mem, site, out)
}

/// [`update_n`] for two outputs, with an AVX2 path.
fn update_2(mem: &mut Memory, site: &Site, gradient: &[f64], leak: f64, mean: bool, dt: f64) {
    #[cfg(target_arch = "x86_64")]
    if super::basis::avx2() {
        // SAFETY: the CPU supports AVX2 (checked at run time).
        return unsafe { avx2::update_2(mem, site, gradient, leak, mean, dt) };
    }
    update_n::<2>(mem, site, gradient, leak, mean, dt)
}

/// Two-output kernels over pairs of layers: the even layer's two weights in the low half of a
/// 256-bit vector, the odd layer's in the high half, which is exactly the even and odd partial
/// sums of [`split_sum`] side by side; the update's operations are those of [`update_n`].
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::{
        __m128d, __m256d, _mm256_add_pd, _mm256_blendv_pd, _mm256_castpd128_pd256, _mm256_castpd256_pd128,
        _mm256_cmp_pd, _mm256_extractf128_pd, _mm256_insertf128_pd, _mm256_mul_pd, _mm256_permute4x64_pd,
        _mm256_set1_pd, _mm256_setzero_pd, _mm256_sub_pd, _mm_add_pd, _mm_blendv_pd, _mm_cmp_pd, _mm_loadu_pd,
        _mm_mul_pd, _mm_set1_pd, _mm_setr_pd, _mm_storeu_pd, _mm_sub_pd, _CMP_EQ_OQ,
    };

    use super::{Memory, Site};

    /// `[a0, a1, b0, b1]` from the weights at `a` and `b`.
    ///
    /// # Safety
    /// AVX enabled; `a` and `b` point to two readable `f64` each.
    #[inline(always)]
    unsafe fn pair(a: *const [f64; 2], b: *const [f64; 2]) -> __m256d {
        // SAFETY: as the caller guarantees.
        unsafe { _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(a.cast())), _mm_loadu_pd(b.cast()), 1) }
    }

    /// Panic unless every cell id of `site` indexes `weights` (a site of another network), so
    /// that the loops below index without a check per cell. Known without looking when the
    /// site's last evaluation was on this memory (cells are never removed).
    #[inline(always)]
    fn assert_in_range(mem_token: u64, weights: &[[f64; 2]], site: &Site) {
        if site.evaluated_on(mem_token) {
            return;
        }
        let largest = site.cells.iter().fold(0, |m, &c| m.max(c));
        assert!(site.cells.is_empty() || (largest as usize) < weights.len(), "cell id out of range of the network");
    }

    /// `[b0, b0, b1, b1]` from two consecutive basis values.
    #[inline(always)]
    unsafe fn spread(b: &[f64; 2]) -> __m256d {
        // SAFETY: AVX2 is enabled by the callers; the load is of a whole `[f64; 2]`.
        unsafe { _mm256_permute4x64_pd(_mm256_castpd128_pd256(_mm_loadu_pd(b.as_ptr())), 0b01_01_00_00) }
    }

    /// `Σ_j F̄_j w_j` (`basis = None`: `Σ_j w_j`) in the order of `split_sum`: the even and odd
    /// partial sums.
    #[inline(always)]
    unsafe fn sums(mem: &Memory, site: &Site, basis: Option<&[f64]>) -> (__m128d, __m128d) {
        let (weights, cells) = (mem.weights_n::<2>(), &site.cells[..]);
        assert_in_range(mem.token(), weights, site);
        let w = weights.as_ptr();
        // SAFETY (all intrinsics and pointers): AVX2 is enabled by the callers; every cell id
        // is in range of `weights` (asserted above).
        unsafe {
            let mut acc = _mm256_setzero_pd();
            let (cell_pairs, last) = cells.as_chunks::<2>();
            match basis {
                Some(basis) => {
                    for (c, b) in cell_pairs.iter().zip(basis.as_chunks::<2>().0) {
                        let pair = pair(w.add(c[0] as usize), w.add(c[1] as usize));
                        acc = _mm256_add_pd(acc, _mm256_mul_pd(spread(b), pair));
                    }
                }
                None => {
                    for c in cell_pairs {
                        acc = _mm256_add_pd(acc, pair(w.add(c[0] as usize), w.add(c[1] as usize)));
                    }
                }
            }
            let (mut even, odd) = (_mm256_castpd256_pd128(acc), _mm256_extractf128_pd(acc, 1));
            if let &[c] = last {
                let wc = _mm_loadu_pd(w.add(c as usize).cast());
                even = match basis {
                    Some(b) => _mm_add_pd(even, _mm_mul_pd(_mm_set1_pd(b[cells.len() - 1]), wc)),
                    None => _mm_add_pd(even, wc),
                };
            }
            (even, odd)
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn output_2(mem: &Memory, site: &Site, out: &mut [f64]) {
        // SAFETY: AVX2 is enabled here; the store is of two elements (checked by the slice).
        unsafe {
            let (even, odd) = sums(mem, site, Some(&site.basis));
            _mm_storeu_pd(out[..2].as_mut_ptr(), _mm_add_pd(even, odd));
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn update_2(mem: &mut Memory, site: &Site, gradient: &[f64], leak: f64, mean: bool, dt: f64) {
        let (cells, basis) = (&site.cells[..], &site.basis[..]);
        // SAFETY (all intrinsics and pointers): AVX2 is enabled here; each cell id is in range of
        // the weights (asserted below), and loads and stores are of whole `[f64; 2]`.
        unsafe {
            let alpha = if mean {
                let (even, odd) = sums(mem, site, None);
                _mm_mul_pd(_mm_add_pd(even, odd), _mm_set1_pd(1.0 / cells.len() as f64))
            } else {
                _mm_set1_pd(0.0)
            };
            let g = _mm_setr_pd(gradient[0], gradient[1]);
            let (g4, alpha4) = (
                _mm256_insertf128_pd(_mm256_castpd128_pd256(g), g, 1),
                _mm256_insertf128_pd(_mm256_castpd128_pd256(alpha), alpha, 1),
            );
            let (leak4, dt4) = (_mm256_set1_pd(leak), _mm256_set1_pd(dt));
            let token = mem.token();
            let weights = mem.weights_n_mut::<2>();
            assert_in_range(token, weights, site);
            // In range (asserted). Distinct for every site an evaluation wrote (its cells are of
            // distinct layers); a hand-made site repeating a cell updates it once per pair, not
            // twice, which is no unsafety, only another result for malformed input.
            let w = weights.as_mut_ptr();
            let (cell_pairs, _) = cells.as_chunks::<2>();
            for (c, b) in cell_pairs.iter().zip(basis.as_chunks::<2>().0) {
                let (w0, w1) = (w.add(c[0] as usize), w.add(c[1] as usize));
                let wv = pair(w0, w1);
                // w + dt · (F̄ g − leak · (w − α)), as `update_n`; kept only where finite.
                let step = _mm256_sub_pd(_mm256_mul_pd(spread(b), g4), _mm256_mul_pd(leak4, _mm256_sub_pd(wv, alpha4)));
                let next = _mm256_add_pd(wv, _mm256_mul_pd(dt4, step));
                let finite = _mm256_cmp_pd::<_CMP_EQ_OQ>(_mm256_sub_pd(next, next), _mm256_setzero_pd());
                let kept = _mm256_blendv_pd(wv, next, finite);
                _mm_storeu_pd(w0.cast(), _mm256_castpd256_pd128(kept));
                _mm_storeu_pd(w1.cast(), _mm256_extractf128_pd(kept, 1));
            }
            if cells.len() % 2 == 1 {
                let last = cells.len() - 1;
                let w = &mut weights[cells[last] as usize];
                let wv = _mm_loadu_pd(w.as_ptr());
                let step = _mm_sub_pd(
                    _mm_mul_pd(_mm_set1_pd(basis[last]), g),
                    _mm_mul_pd(_mm_set1_pd(leak), _mm_sub_pd(wv, alpha)),
                );
                let next = _mm_add_pd(wv, _mm_mul_pd(_mm_set1_pd(dt), step));
                let finite = _mm_cmp_pd::<_CMP_EQ_OQ>(_mm_sub_pd(next, next), _mm_set1_pd(0.0));
                _mm_storeu_pd(w.as_mut_ptr(), _mm_blendv_pd(wv, next, finite));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A memory of `cells` cells with two outputs and a valid site over `layers` of them,
    /// weights spread over many magnitudes (and, with `huge`, near `f64::MAX`, so that some
    /// updates overflow and must be refused).
    fn fixture(cells: usize, layers: usize, huge: bool) -> (Memory, Site) {
        let mut mem = Memory::new(1, 1, 2, 1 << 10, cells);
        for id in 0..cells {
            let x = id as f64;
            let scale = if huge && id % 3 == 0 { f64::MAX / 2.0 } else { 10f64.powi(id as i32 % 7 - 3) };
            let w = [(x * 0.77).sin() * scale, (x * 1.31).cos() * scale];
            mem.push_cell(0, &[id as i64], &w, &[0.0]).unwrap();
        }
        let mut site = Site::new(layers, 1, 1);
        for j in 0..layers {
            site.cells[j] = ((j * 7 + 3) % cells) as u32;
            site.basis[j] = 1.0 / (1.0 + j as f64 * 0.37);
        }
        site.valid = true;
        (mem, site)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn every_two_output_path_gives_the_same_bits() {
        for (layers, huge) in [(25, false), (24, false), (1, false), (25, true), (8, true)] {
            let (mem, site) = fixture(40, layers, huge);
            let general = |mem: &Memory| -> Vec<f64> {
                (0..2).map(|k| split_sum(&site.cells, &site.basis, |id, b| b * mem.weights(id)[k])).collect()
            };
            let (mut fixed, mut dispatched) = ([0.0; 2], [0.0; 2]);
            output_n::<2>(&mem, &site, &mut fixed);
            output_2(&mem, &site, &mut dispatched);
            assert_eq!(bits(&fixed), bits(&general(&mem)), "{layers} layers: output_n");
            assert_eq!(bits(&dispatched), bits(&fixed), "{layers} layers: output_2");

            for (leak, mean) in [(0.0, false), (0.3, false), (0.3, true), (f64::MAX, true)] {
                // With huge weights, a gradient that overflows some updates and not others.
                let (gradient, dt) = if huge { ([1.7e308, -1.7e308], 1.0) } else { ([1.5e3, -2.5e-2], 1e-3) };
                let (mut a, mut b, mut c) = (mem.clone(), mem.clone(), mem.clone());
                update_n::<2>(&mut a, &site, &gradient, leak, mean, dt);
                update_2(&mut b, &site, &gradient, leak, mean, dt);
                // The general path, as `update_cells` runs it for other output counts.
                let inv = 1.0 / site.cells.len() as f64;
                let alpha: Vec<f64> =
                    (0..2)
                        .map(|k| {
                            if mean {
                                split_sum(&site.cells, &site.basis, |id, _| c.weights(id)[k]) * inv
                            } else {
                                0.0
                            }
                        })
                        .collect();
                for (&id, &basis) in site.cells.iter().zip(&site.basis) {
                    for ((w, &g), &al) in c.weights_mut(id).iter_mut().zip(&gradient).zip(&alpha) {
                        let next = *w + dt * (basis * g - leak * (*w - al));
                        if next.is_finite() {
                            *w = next;
                        }
                    }
                }
                assert_eq!(bits(&a.weights), bits(&c.weights), "{layers} layers, leak {leak}: update_n");
                assert_eq!(bits(&b.weights), bits(&a.weights), "{layers} layers, leak {leak}: update_2");
                assert!(b.weights.iter().all(|w| w.is_finite()));
                if huge && leak == 0.0 {
                    let changed = b.weights.iter().zip(&mem.weights).filter(|(x, y)| x != y).count();
                    let active = 2 * layers.min(40);
                    assert!(
                        changed > 0 && changed < active,
                        "{changed} of {active} weights changed: some updates kept, some refused"
                    );
                }
            }
        }
    }
}
