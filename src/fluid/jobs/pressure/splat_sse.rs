//! The splat's bilinear adds with SSE vectors: a particle's two shares on a row of a face lattice
//! ((velocity × weight, weight) for two nodes) are one 4-lane add, and its four cell weights are
//! one product split over two rows. The same products in the same order as the portable adds
//! (`add_bilinear`), so the same bits; the portable code built each vector from scalars, lane by
//! lane. Owns no data; touches only the lattice it is given.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

/// Adds `x` with bilinear weights around node (i, j) of a lattice of (value × weight, weight)
/// pairs with rows of `stride`; nodes (i + 1, j + 1) must exist.
#[inline(always)]
pub(super) fn add_pairs(val: &mut [[f32; 2]], stride: usize, (i, f): (usize, f32), (j, g): (usize, f32), x: f32) {
    let base = j * stride + i;
    // One bounds test for both rows' two nodes.
    let s = &mut val[base..base + stride + 2];
    let p = s.as_mut_ptr().cast::<f32>();
    // SAFETY: SSE is part of x86_64; the four floats at p and at p + 2·stride lie in `s`.
    unsafe {
        // [1 - f, 1 - f, f, f]: -f + 1 is 1 - f, and f + 0 is f, exactly.
        let a =
            _mm_add_ps(_mm_mul_ps(_mm_set1_ps(f), _mm_setr_ps(-1.0, -1.0, 1.0, 1.0)), _mm_setr_ps(1.0, 1.0, 0.0, 0.0));
        // [x, 1, x, 1], bit for bit.
        let keep_x = _mm_castsi128_ps(_mm_setr_epi32(-1, 0, -1, 0));
        let xv = _mm_or_ps(_mm_and_ps(_mm_set1_ps(x), keep_x), _mm_setr_ps(0.0, 1.0, 0.0, 1.0));
        // Weights first, then times the value, as the portable adds do.
        let top = _mm_mul_ps(_mm_mul_ps(a, _mm_set1_ps(1.0 - g)), xv);
        let bottom = _mm_mul_ps(_mm_mul_ps(a, _mm_set1_ps(g)), xv);
        _mm_storeu_ps(p, _mm_add_ps(_mm_loadu_ps(p), top));
        let q = p.add(2 * stride);
        _mm_storeu_ps(q, _mm_add_ps(_mm_loadu_ps(q), bottom));
    }
}

/// Adds the bilinear weights around node (i, j) of a lattice of weights with rows of `stride`;
/// nodes (i + 1, j + 1) must exist.
#[inline(always)]
pub(super) fn add_weights(val: &mut [f32], stride: usize, (i, f): (usize, f32), (j, g): (usize, f32)) {
    let base = j * stride + i;
    let s = &mut val[base..base + stride + 2];
    let p = s.as_mut_ptr();
    // SAFETY: SSE2 is part of x86_64; the two floats at p and at p + stride lie in `s`.
    unsafe {
        let af =
            _mm_add_ps(_mm_mul_ps(_mm_set1_ps(f), _mm_setr_ps(-1.0, 1.0, -1.0, 1.0)), _mm_setr_ps(1.0, 0.0, 1.0, 0.0));
        let ag =
            _mm_add_ps(_mm_mul_ps(_mm_set1_ps(g), _mm_setr_ps(-1.0, -1.0, 1.0, 1.0)), _mm_setr_ps(1.0, 1.0, 0.0, 0.0));
        // [(1 - f)(1 - g), f(1 - g), (1 - f)g, fg].
        let w = _mm_mul_ps(af, ag);
        let top = _mm_castpd_ps(_mm_load_sd(p.cast()));
        _mm_store_sd(p.cast(), _mm_castps_pd(_mm_add_ps(top, w)));
        let q = p.add(stride);
        let bottom = _mm_castpd_ps(_mm_load_sd(q.cast()));
        _mm_store_sd(q.cast(), _mm_castps_pd(_mm_add_ps(bottom, _mm_movehl_ps(w, w))));
    }
}
