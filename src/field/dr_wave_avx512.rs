//! Dead reckoning's vectors with AVX-512: the wavefront's sixteen lanes (`dr_wave` runs the
//! sweeps on them), the AVX2 set's operations lane by lane with masks for its blends, so the same
//! bits. Owns the instructions only; the bands and buffers are `dr_wave`'s. Only called after
//! `is_x86_feature_detected!("avx512f")` and `("avx512bw")`.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::dead_reckoning::NONE_P;
use super::dr_wave::{Lanes, MAX_L, Offer, Planes};

/// The wavefront's band buffers with AVX-512's lanes.
pub(super) type Wave = super::dr_wave::Wave<Avx512>;

/// Both full sweeps as a wavefront of sixteen rows (see `dr_wave`).
#[target_feature(enable = "avx512f,avx512bw")]
pub(super) fn sweeps(wave: &mut Wave, pl: &mut Planes<'_>) {
    // SAFETY: this function is compiled for AVX-512 F and BW, and called only where they are.
    unsafe { wave.sweeps(pl) }
}

/// AVX-512's sixteen lanes.
pub(super) struct Avx512;

impl Lanes for Avx512 {
    const L: usize = 16;
    type I = __m512i;
    type F = __m512;

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn splat(x: i32) -> __m512i {
        _mm512_set1_epi32(x)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn splat_f(x: f32) -> __m512 {
        _mm512_set1_ps(x)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn from_array(v: &[i32; MAX_L]) -> __m512i {
        // SAFETY: `v` holds the sixteen entries read.
        unsafe { _mm512_loadu_si512(v.as_ptr().cast()) }
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn load(p: *const u32) -> __m512i {
        // SAFETY: the caller's: sixteen entries from `p` on.
        unsafe { _mm512_loadu_si512(p.cast()) }
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn store(p: *mut u32, v: __m512i) {
        // SAFETY: the caller's: sixteen entries from `p` on.
        unsafe { _mm512_storeu_si512(p.cast(), v) }
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn add16(a: __m512i, b: __m512i) -> __m512i {
        _mm512_add_epi16(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn add32(a: __m512i, b: __m512i) -> __m512i {
        _mm512_add_epi32(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn f_bits(v: __m512) -> __m512i {
        _mm512_castps_si512(v)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn bits_f(v: __m512i) -> __m512 {
        _mm512_castsi512_ps(v)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn shift_up(v: __m512i, first: i32) -> __m512i {
        // (v above a broadcast of `first`) moved down fifteen lanes: lane 0 is the broadcast's
        // last, lane r is v's r - 1. One instruction, where AVX2 takes a permute and a blend.
        _mm512_alignr_epi32::<15>(v, _mm512_set1_epi32(first))
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn shift_down(v: __m512i, last: i32) -> __m512i {
        _mm512_alignr_epi32::<1>(_mm512_set1_epi32(last), v)
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn transpose(r: &mut [__m512i; MAX_L]) {
        // Euclid 3×3's transpose of f32: the same moves of the same bits.
        let mut f = [_mm512_setzero_ps(); MAX_L];
        for (f, r) in f.iter_mut().zip(r.iter()) {
            *f = _mm512_castsi512_ps(*r);
        }
        super::euclid_wave_avx512::transpose16(&mut f);
        for (r, f) in r.iter_mut().zip(f) {
            *r = _mm512_castps_si512(f);
        }
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn consider<const CUT: bool>(
        (bd, bp): (&mut __m512, &mut __m512i),
        o: &Offer<Avx512>,
        (xy, c): (__m512i, __m512i),
        (me, wt): (__m512i, f32),
        cutoff: __m512,
    ) {
        let opp = _mm512_cmpeq_epi32_mask(_mm512_xor_si512(o.c, c), _mm512_set1_epi32(1));
        // The neighbour itself, when it is of the other class, at distance 0.
        let nd = _mm512_maskz_mov_ps(!opp, o.d);
        let q = _mm512_mask_blend_epi32(opp, o.p, me);
        let test = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_add_ps(nd, _mm512_set1_ps(wt)), *bd);
        // As with AVX2: no lane passes, no square root.
        if test == 0 {
            return;
        }
        let diff = _mm512_sub_epi16(xy, q);
        let e = _mm512_sqrt_ps(_mm512_cvtepi32_ps(_mm512_madd_epi16(diff, diff)));
        let take = if CUT { test & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(e, cutoff) } else { test };
        *bd = _mm512_mask_blend_ps(take, *bd, e);
        *bp = _mm512_mask_blend_epi32(take, *bp, q);
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn distance_of(xy: __m512i, p: __m512i) -> __m512 {
        let diff = _mm512_sub_epi16(xy, p);
        let e = _mm512_sqrt_ps(_mm512_cvtepi32_ps(_mm512_madd_epi16(diff, diff)));
        let none = _mm512_cmpeq_epi32_mask(p, _mm512_set1_epi32(NONE_P as i32));
        _mm512_mask_blend_ps(none, e, _mm512_set1_ps(f32::INFINITY))
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn where_eq(
        c: __m512i,
        c0: __m512i,
        (d, p): (__m512, __m512i),
        (od, op): (__m512, __m512i),
    ) -> (__m512, __m512i) {
        let eq = _mm512_cmpeq_epi32_mask(c, c0);
        (_mm512_mask_blend_ps(eq, d, od), _mm512_mask_blend_epi32(eq, p, op))
    }
}
