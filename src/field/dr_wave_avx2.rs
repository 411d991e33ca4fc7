//! Dead reckoning's vectors with AVX2: the wavefront's eight lanes (`dr_wave` runs the sweeps on
//! them) and the row sweeps' three taps ([`taps3_chunks`]), eight pixels of a row at a time, with
//! the wavefront's step. Owns the instructions only; the bands and buffers are `dr_wave`'s. Only
//! called after `is_x86_feature_detected!("avx2")`.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::dead_reckoning::{NONE_P, S2};
use super::dr_wave::{Lanes, MAX_L, Offer, Planes};

/// Lanes of a vector: pixels a row's chunk holds, rows a band sweeps at once.
const L: usize = 8;

/// The wavefront's band buffers with AVX2's lanes.
pub(super) type Wave = super::dr_wave::Wave<Avx2>;

/// Both full sweeps as a wavefront of eight rows (see `dr_wave`).
#[target_feature(enable = "avx2")]
pub(super) fn sweeps(wave: &mut Wave, pl: &mut Planes<'_>) {
    // SAFETY: this function is compiled for AVX2, and called only where it is present.
    unsafe { wave.sweeps(pl) }
}

/// AVX2's eight lanes.
pub(super) struct Avx2;

impl Lanes for Avx2 {
    const L: usize = L;
    type I = __m256i;
    type F = __m256;

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn splat(x: i32) -> __m256i {
        _mm256_set1_epi32(x)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn splat_f(x: f32) -> __m256 {
        _mm256_set1_ps(x)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn from_array(v: &[i32; MAX_L]) -> __m256i {
        // SAFETY: `v` holds more than the eight entries read.
        unsafe { _mm256_loadu_si256(v.as_ptr().cast()) }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn load(p: *const u32) -> __m256i {
        // SAFETY: the caller's: eight entries from `p` on.
        unsafe { _mm256_loadu_si256(p.cast()) }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn store(p: *mut u32, v: __m256i) {
        // SAFETY: the caller's: eight entries from `p` on.
        unsafe { _mm256_storeu_si256(p.cast(), v) }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add16(a: __m256i, b: __m256i) -> __m256i {
        _mm256_add_epi16(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add32(a: __m256i, b: __m256i) -> __m256i {
        _mm256_add_epi32(a, b)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn f_bits(v: __m256) -> __m256i {
        _mm256_castps_si256(v)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn bits_f(v: __m256i) -> __m256 {
        _mm256_castsi256_ps(v)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn shift_up(v: __m256i, first: i32) -> __m256i {
        let rot = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(7, 0, 1, 2, 3, 4, 5, 6));
        _mm256_blend_epi32::<1>(rot, _mm256_set1_epi32(first))
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn shift_down(v: __m256i, last: i32) -> __m256i {
        let rot = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(1, 2, 3, 4, 5, 6, 7, 0));
        _mm256_blend_epi32::<0x80>(rot, _mm256_set1_epi32(last))
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn transpose(r: &mut [__m256i; MAX_L]) {
        // 32-bit interleaves of row pairs, then 64-bit interleaves of those pairs' results: 4×4
        // transposes inside each 128-bit lane; one round of 128-bit lane swaps assembles them.
        let mut t = [_mm256_setzero_si256(); L];
        for m in 0..4 {
            t[2 * m] = _mm256_unpacklo_epi32(r[2 * m], r[2 * m + 1]);
            t[2 * m + 1] = _mm256_unpackhi_epi32(r[2 * m], r[2 * m + 1]);
        }
        let mut u = [_mm256_setzero_si256(); L];
        for (m, (x, y)) in [(0, 2), (1, 3), (4, 6), (5, 7)].into_iter().enumerate() {
            u[2 * m] = _mm256_unpacklo_epi64(t[x], t[y]);
            u[2 * m + 1] = _mm256_unpackhi_epi64(t[x], t[y]);
        }
        for k in 0..4 {
            r[k] = _mm256_permute2x128_si256::<0x20>(u[k], u[k + 4]);
            r[k + 4] = _mm256_permute2x128_si256::<0x31>(u[k], u[k + 4]);
        }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn consider<const CUT: bool>(
        (bd, bp): (&mut __m256, &mut __m256i),
        o: &Offer<Avx2>,
        (xy, c): (__m256i, __m256i),
        (me, wt): (__m256i, f32),
        cutoff: __m256,
    ) {
        let opp = _mm256_cmpeq_epi32(_mm256_xor_si256(o.c, c), _mm256_set1_epi32(1));
        // The neighbour itself, when it is of the other class, at distance 0.
        let nd = _mm256_andnot_ps(_mm256_castsi256_ps(opp), o.d);
        let q = _mm256_blendv_epi8(o.p, me, opp);
        let test = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_add_ps(nd, _mm256_set1_ps(wt)), *bd);
        // No lane passes: nothing can change, and the square root (the step's costliest part,
        // four a step) is skipped. Which taps pass repeats from step to step (the same tap's
        // outcome matched the step before's nine times in ten, on the cave), so the branch
        // predicts well.
        if _mm256_movemask_ps(test) == 0 {
            return;
        }
        // dx² + dy² on the packed points, as two 16-bit differences and one multiply-add: the
        // square root's input sooner than by unpacking (a chain through it bounds the
        // wavefront's step). The same integer as `dist`'s wherever a take can use it: a taken
        // point lies in the map (at most `MAX_SIDE` across), so each difference fits an i16, and
        // the sum is below 2³¹.
        let diff = _mm256_sub_epi16(xy, q);
        let sq = _mm256_madd_epi16(diff, diff);
        let e = _mm256_sqrt_ps(_mm256_cvtepi32_ps(sq));
        let take = if CUT { _mm256_and_ps(test, _mm256_cmp_ps::<_CMP_LE_OQ>(e, cutoff)) } else { test };
        *bd = _mm256_blendv_ps(*bd, e, take);
        *bp = _mm256_blendv_epi8(*bp, q, _mm256_castps_si256(take));
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn distance_of(xy: __m256i, p: __m256i) -> __m256 {
        let diff = _mm256_sub_epi16(xy, p);
        let e = _mm256_sqrt_ps(_mm256_cvtepi32_ps(_mm256_madd_epi16(diff, diff)));
        let none = _mm256_cmpeq_epi32(p, _mm256_set1_epi32(NONE_P as i32));
        _mm256_blendv_ps(e, _mm256_set1_ps(f32::INFINITY), _mm256_castsi256_ps(none))
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn where_eq(
        c: __m256i,
        c0: __m256i,
        (d, p): (__m256, __m256i),
        (od, op): (__m256, __m256i),
    ) -> (__m256, __m256i) {
        let eq = _mm256_cmpeq_epi32(c, c0);
        (_mm256_blendv_ps(d, od, _mm256_castsi256_ps(eq)), _mm256_blendv_epi8(p, op, eq))
    }
}

/// The packed points of the pixels at columns `x` with packed row part `row` (`pack`'s layout: x
/// in the low half).
#[inline]
#[target_feature(enable = "avx2")]
fn packed(x: __m256i, row: __m256i) -> __m256i {
    _mm256_or_si256(_mm256_and_si256(x, _mm256_set1_epi32(0xFFFF)), row)
}

/// The packed points of the pixels at x - 1, x and x + 1 with packed row part `row`.
#[inline]
#[target_feature(enable = "avx2")]
fn points(x: __m256i, row: __m256i) -> [__m256i; 3] {
    let at = |dx: i32| packed(_mm256_add_epi32(x, _mm256_set1_epi32(dx)), row);
    [at(-1), at(0), at(1)]
}

/// `dead_reckoning::row_taps3` over the row's whole chunks of eight pixels: each pixel (x0 + i,
/// yi) of class `c[i]` considers its three neighbours in row ny (left, straight, right, weights
/// √2, 1, √2, in that order; entry i + k of `cn`, `sd`, `sp` for the k-th, which start at the left
/// neighbour of the first pixel and hold two entries more than the row; each neighbour itself
/// when of the other class) by the wavefront's step ([`Lanes::consider`]: the same operations,
/// so the same bits), which skips the square roots of a tap where no pixel's test passes. Each
/// pixel's best so far starts at `init` (distances, points), or at "no point" without it. A
/// chunk's best stays in registers through its three taps (run a tap at a time over the row,
/// each loading and storing it, a 16-px brush's update took 28.4 µs against 23.0). Returns how
/// many pixels it did (the rest are the caller's).
#[allow(clippy::type_complexity)]
#[target_feature(enable = "avx2")]
pub(super) fn taps3_chunks(
    c: &[u8],
    (cn, sd, sp): (&[u8], &[f32], &[u32]),
    init: Option<(&[f32], &[u32])>,
    (dd, dp): (&mut [f32], &mut [u32]),
    (yi, ny, cutoff, x0): (i32, i32, f32, i32),
) -> usize {
    let n = c.len() / L * L;
    assert!(cn.len() >= n + 2 && sd.len() >= n + 2 && sp.len() >= n + 2, "the adjacent row holds the taps");
    assert!(dd.len() >= n && dp.len() >= n, "rows hold the chunks");
    if let Some((d, p)) = init {
        assert!(d.len() >= n && p.len() >= n, "rows hold the chunks");
    }
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let own = _mm256_set1_epi32(((yi as u32) << 16) as i32);
    let row = _mm256_set1_epi32(((ny as u32) << 16) as i32);
    let cutoff = _mm256_set1_ps(cutoff);
    // SAFETY: AVX2 is present (this function is compiled for it, and so called only where it is).
    let pad = unsafe { Offer::<Avx2>::padding() };
    for i0 in (0..n).step_by(L) {
        // SAFETY: i0 + 8 <= n, which every slice written holds, and i0 + 2 + 8 <= n + 2, which
        // the adjacent row's hold (asserted above).
        unsafe {
            let bytes = |v: &[u8], i: usize| _mm256_cvtepu8_epi32(_mm_loadl_epi64(v.as_ptr().add(i).cast()));
            let (mut bd, mut bp) = match init {
                None => (pad.d, pad.p),
                Some((d, p)) => (_mm256_loadu_ps(d.as_ptr().add(i0)), _mm256_loadu_si256(p.as_ptr().add(i0).cast())),
            };
            let x = _mm256_add_epi32(_mm256_set1_epi32(x0 + i0 as i32), lanes);
            let px = (packed(x, own), bytes(c, i0));
            for (k, (me, wt)) in points(x, row).into_iter().zip([S2, 1.0, S2]).enumerate() {
                let o = Offer {
                    d: _mm256_loadu_ps(sd.as_ptr().add(i0 + k)),
                    p: _mm256_loadu_si256(sp.as_ptr().add(i0 + k).cast()),
                    c: bytes(cn, i0 + k),
                };
                Avx2::consider::<true>((&mut bd, &mut bp), &o, px, (me, wt), cutoff);
            }
            _mm256_storeu_ps(dd.as_mut_ptr().add(i0), bd);
            _mm256_storeu_si256(dp.as_mut_ptr().add(i0).cast(), bp);
        }
    }
    n
}
