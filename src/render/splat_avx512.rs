//! The splat of small kernels with AVX-512F: a kernel of radius below [`MAX_RADIUS`] buffer px
//! covers at most 4 columns, so one row of its window is at most three 64-byte vectors (pairs of
//! pixels of eight u32 lanes each, from an even column) and its weights one 8-lane float
//! computation; the weight × colour products go through the 16-bit multiply-add (every factor
//! fits 16 bits: weights <= 1024, colours <= 256), half the cost of a 32-bit multiply. The arithmetic is the
//! portable `splat_one`'s, operation for operation, so the bits are the same; columns of the four
//! beyond the window get a weight of 0, which adds nothing. Only called after
//! `is_x86_feature_detected!` for AVX-512F and BW; a window at the buffer's right edge goes the portable way.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::splat::{ONE, Pixel, splat_one, window};
use super::vertices::Vertex;

/// Largest kernel radius (buffer px) of this path: `floor(2r) + 1 <= 4` columns, in at most 3
/// even-aligned pairs.
pub const MAX_RADIUS: f32 = 2.0;

/// Splats every vertex of `verts` into the rows `y0..y1` of the buffer (`out` holds those rows).
///
/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn band(out: &mut [Pixel], w: usize, h: usize, y0: usize, y1: usize, verts: &[Vertex], r: f32) {
    debug_assert!(r < MAX_RADIUS);
    let inv = 1.0 / (r * r);
    let ramp = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    // Which of the eight weights each lane of pixel pair j takes: columns 2j and 2j + 1.
    let pair_idx = [0, 2, 4]
        .map(|c| _mm512_setr_epi32(c, c, c, c, c, c, c, c, c + 1, c + 1, c + 1, c + 1, c + 1, c + 1, c + 1, c + 1));
    let ones = _mm512_set1_epi32(-1);
    let (zero, one, unit) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0), _mm256_set1_ps(ONE as f32));
    let rows = out.len() / w.max(1);
    // Pairs from even columns are 64-byte aligned only in an aligned band of even width.
    if !w.is_multiple_of(2) || !(out.as_ptr() as usize).is_multiple_of(64) {
        for v in verts {
            splat_one(out, w, h, y0, y1, v, r);
        }
        return;
    }
    let base = out.as_mut_ptr();
    // Most vertices belong to other bands: two compares turn them away (with a pixel to spare
    // for rounding; the exact test follows).
    let (top, bottom) = (y0 as f32 - 0.5 - r, y1 as f32 + 0.5 + r);
    for v in verts {
        if !(v.y >= top && v.y <= bottom) {
            continue;
        }
        let Some([ya, yb, xa, xb]) = window(v, r, (w, h), (y0, y1)) else {
            continue;
        };
        let (cx, cy) = (v.x - 0.5, v.y - 0.5);
        // Pixel pairs start at even columns: in the 64-byte aligned buffer a pair's access
        // never splits a cache line.
        let xs = xa & !1;
        let pairs = (xb - xs) / 2 + 1;
        if xs + 2 * pairs > w {
            splat_one(out, w, h, y0, y1, v, r);
            continue;
        }
        let (cr, cg, cb) = (v.rgb[0] as i32, v.rgb[1] as i32, v.rgb[2] as i32);
        let (cu, cv) = (v.uv[0] as i32, v.uv[1] as i32);
        let m = _mm512_setr_epi32(256, cr, cg, cb, cu, cv, 0, 0, 256, cr, cg, cb, cu, cv, 0, 0);
        let dx = _mm256_sub_ps(_mm256_add_ps(_mm256_set1_ps(xs as f32), ramp), _mm256_set1_ps(cx));
        let dx2 = _mm256_mul_ps(dx, dx);
        for y in ya..=yb {
            let dy = y as f32 - cy;
            let d2 = _mm256_add_ps(dx2, _mm256_set1_ps(dy * dy));
            let q = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(one, _mm256_mul_ps(d2, _mm256_set1_ps(inv))), zero), one);
            let k = _mm512_castsi256_si512(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_mul_ps(q, q), unit)));
            debug_assert!(y - y0 < rows);
            // SAFETY: row y - y0 is inside `out` (ya..=yb lies in y0..y1), and columns
            // xs..xs + 2·pairs inside the row (checked above): `pairs` 64-byte accesses.
            unsafe {
                let p = base.add((y - y0) * w + xs).cast::<__m512i>();
                for (j, &idx) in pair_idx.iter().enumerate().take(pairs) {
                    let add = _mm512_srli_epi32::<8>(_mm512_madd_epi16(_mm512_permutexvar_epi32(idx, k), m));
                    let at = p.add(j);
                    let old = _mm512_loadu_si512(at.cast());
                    // Saturating, as the portable path: min(p, MAX - add) + add.
                    let new = _mm512_add_epi32(_mm512_min_epu32(old, _mm512_xor_si512(add, ones)), add);
                    _mm512_storeu_si512(at.cast(), new);
                }
            }
        }
    }
}
