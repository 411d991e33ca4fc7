//! Euclid 3×3's two raster passes in AVX-512 as a wavefront: sixteen rows at a time, one per lane,
//! each lane three pixels behind the lane before it, so that at every step the sixteen pixels'
//! predecessors are all done: the three in the row before are the lane before's results of two
//! to four steps ago, the one beside is the lane's own last. (Two pixels would do, but then the
//! lane shift of the last step's results would wait on it as well as the sum beside.) A step
//! takes, for sixteen pixels at once, the least of the pixel's own value and its four
//! predecessors' values plus their weights: the same f32 sums, each rounded once, as the textbook
//! raster pass (`chamfer::pass_n`), whose minimum does not depend on the order it is taken in, so
//! the same bits. The textbook pass waits on each pixel's sum with the one beside it, which made
//! it slower the more of a row takes from its left, as wider caves do (per pixel, 19 % more at
//! 512² than at 256² on Zen 5). Reads and writes only the window's cells of the distance buffer;
//! its scratch is the caller's. Only called after `is_x86_feature_detected!("avx512f")`, for
//! windows at least 128 px wide (`Cell::raster_pass` for f32 says why).

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

/// Rows a band sweeps at once (a lane each), and the lag of each lane behind the one before.
const L: usize = 16;
const LAG: usize = 3;

/// Steps of a band over a window `ww` wide, rounded up to whole 16×16 blocks.
fn steps(ww: usize) -> usize {
    (ww + LAG * (L - 1)).div_ceil(L) * L
}

/// Scratch floats [`pass`] needs for a window `ww` wide: a band's skewed rows, and the row
/// before the band with a cell of padding before it and three after.
pub(super) fn scratch_len(ww: usize) -> usize {
    L * steps(ww) + steps(ww) + 4
}

/// Transposes a 16×16 block of f32 held in 16 registers (row i → register i).
#[inline]
#[target_feature(enable = "avx512f")]
pub(super) fn transpose16(r: &mut [__m512; L]) {
    // 32-bit interleaves of row pairs, 64-bit interleaves of those: 4×4 transposes inside each
    // 128-bit lane; then two rounds of 128-bit lane shuffles assemble them.
    let mut t = [_mm512_setzero_ps(); L];
    for k in 0..8 {
        t[2 * k] = _mm512_unpacklo_ps(r[2 * k], r[2 * k + 1]);
        t[2 * k + 1] = _mm512_unpackhi_ps(r[2 * k], r[2 * k + 1]);
    }
    for q in 0..4 {
        let (a, b, c, d) = (t[4 * q], t[4 * q + 1], t[4 * q + 2], t[4 * q + 3]);
        r[4 * q] = _mm512_shuffle_ps::<0x44>(a, c);
        r[4 * q + 1] = _mm512_shuffle_ps::<0xEE>(a, c);
        r[4 * q + 2] = _mm512_shuffle_ps::<0x44>(b, d);
        r[4 * q + 3] = _mm512_shuffle_ps::<0xEE>(b, d);
    }
    for h in 0..2 {
        for k in 0..4 {
            t[8 * h + k] = _mm512_shuffle_f32x4::<0x88>(r[8 * h + k], r[8 * h + k + 4]);
            t[8 * h + k + 4] = _mm512_shuffle_f32x4::<0xDD>(r[8 * h + k], r[8 * h + k + 4]);
        }
    }
    for k in 0..8 {
        r[k] = _mm512_shuffle_f32x4::<0x88>(t[k], t[k + 8]);
        r[k + 8] = _mm512_shuffle_f32x4::<0xDD>(t[k], t[k + 8]);
    }
}

/// One raster pass of Euclid 3×3 over a window's cells, as `chamfer::pass_n` runs it with the
/// mask's three taps and its row chain: window row `wy` starts at `d[first + wy * stride]`, and
/// the cells around the window are padding ("no path"), which this reads as such but never
/// writes. `down`: the forward pass (rows top-down, each left to right, predecessors above and
/// to the left); else the backward one (bottom-up, right to left, below and to the right).
/// `axial` and `diag` are the taps' weights; `tmp` is scratch of at least [`scratch_len`].
///
/// # Safety
/// The CPU must have AVX-512 F.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn pass(
    d: &mut [f32],
    first: usize,
    stride: usize,
    (ww, wh): (usize, usize),
    axial: f32,
    diag: f32,
    down: bool,
    tmp: &mut [f32],
) {
    if ww == 0 || wh == 0 {
        return;
    }
    let n = steps(ww);
    assert!(tmp.len() >= scratch_len(ww) && stride >= ww && first + (wh - 1) * stride + ww <= d.len());
    let (rows, rest) = tmp.split_at_mut(L * n);
    let carry = &mut rest[..n + 4];
    // Where the pass's row `p` (in pass order) starts in `d`.
    let row_at = |p: usize| first + (if down { p } else { wh - 1 - p }) * stride;
    let inf = _mm512_set1_ps(f32::INFINITY);
    let (wa, wd) = (_mm512_set1_ps(axial), _mm512_set1_ps(diag));
    // Lane r's pixel at step 0: -LAG · r.
    let lags: [i32; L] = std::array::from_fn(|r| -((LAG * r) as i32));
    // SAFETY: `lags` holds 16 i32, one unaligned 512-bit load.
    let lag = unsafe { _mm512_loadu_si512(lags.as_ptr().cast()) };
    let wwv = _mm512_set1_epi32(ww as i32);
    // Row r of a band sits at entries LAG · r.. of its skewed row, "no path" around it: the
    // margins keep that (see below), so they are filled once.
    rows.fill(f32::INFINITY);
    for b0 in (0..wh).step_by(L) {
        let lanes = (wh - b0).min(L);
        // The row before the band (padding for the first): carry[x + 1] is its cell x in pass
        // order, "no path" outside the window.
        carry.fill(f32::INFINITY);
        if b0 > 0 {
            pass_order(&d[row_at(b0 - 1)..][..ww], &mut carry[1..1 + ww], down);
        }
        for r in 0..L {
            let row = &mut rows[r * n + LAG * r..r * n + LAG * r + ww];
            if r < lanes {
                pass_order(&d[row_at(b0 + r)..][..ww], row, down);
            } else {
                // Rows past the window (the last band's): nothing reads their results.
                row.fill(f32::INFINITY);
            }
        }
        // SAFETY: every load and store below is inside `rows` (16 rows of n, n a multiple of 16,
        // at t0 < n) or `carry` (n + 4 long; step t < n reads index t + LAG + 1 <= n + 3).
        unsafe {
            let (rp, cp) = (rows.as_mut_ptr(), carry.as_ptr());
            // The lane-shifted results of a step, lane 0 taking the row before the band: that
            // row's cell t + LAG is its "lane -1" result at step t.
            let shifted = |v: __m512, t: isize| -> __m512 {
                let c = _mm512_set1_ps(*cp.offset(t + LAG as isize + 1));
                _mm512_castsi512_ps(_mm512_alignr_epi32::<15>(_mm512_castps_si512(v), _mm512_castps_si512(c)))
            };
            // Those of the last four steps.
            let (mut sh1, mut sh2, mut sh3, mut sh4) =
                (shifted(inf, -1), shifted(inf, -2), shifted(inf, -3), shifted(inf, -4));
            let mut left = inf;
            let mut xv = lag;
            let one = _mm512_set1_epi32(1);
            let mut step = |v: &mut __m512, t: usize| {
                // The three taps from the row before (up-left, up, up-right) do not wait on the
                // last step; only the sum beside does.
                let up = _mm512_min_ps(
                    _mm512_min_ps(*v, _mm512_add_ps(sh4, wd)),
                    _mm512_min_ps(_mm512_add_ps(sh3, wa), _mm512_add_ps(sh2, wd)),
                );
                // Pixels outside the window stay "no path".
                let inside = _mm512_cmplt_epu32_mask(xv, wwv);
                let out = _mm512_mask_min_ps(inf, inside, up, _mm512_add_ps(left, wa));
                *v = out;
                left = out;
                (sh4, sh3, sh2) = (sh3, sh2, sh1);
                sh1 = shifted(out, t as isize);
                xv = _mm512_add_epi32(xv, one);
            };
            let mut blk = [inf; L];
            for t0 in (0..n).step_by(L) {
                for (r, v) in blk.iter_mut().enumerate() {
                    *v = _mm512_loadu_ps(rp.add(r * n + t0));
                }
                transpose16(&mut blk);
                // Four steps at a time, spelled out, so that they unroll.
                for q in (0..L).step_by(4) {
                    let [a, b, c, e] = &mut blk[q..q + 4] else { unreachable!() };
                    step(a, t0 + q);
                    step(b, t0 + q + 1);
                    step(c, t0 + q + 2);
                    step(e, t0 + q + 3);
                }
                // Cells outside the window came out "no path", so the margins stay filled.
                transpose16(&mut blk);
                for (r, v) in blk.iter().enumerate() {
                    _mm512_storeu_ps(rp.add(r * n + t0), *v);
                }
            }
        }
        for r in 0..lanes {
            let at = row_at(b0 + r);
            pass_order(&rows[r * n + LAG * r..r * n + LAG * r + ww], &mut d[at..at + ww], down);
        }
    }
}

/// A window row into pass order, or back (reversed for the backward pass: its own inverse).
#[inline(always)]
fn pass_order(src: &[f32], dst: &mut [f32], down: bool) {
    if down {
        dst.copy_from_slice(src);
    } else {
        for (o, &v) in dst.iter_mut().zip(src.iter().rev()) {
            *o = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transpose_swaps_rows_and_columns() {
        if !std::arch::is_x86_feature_detected!("avx512f") {
            return;
        }
        let m: Vec<f32> = (0..L * L).map(|i| i as f32).collect();
        let mut out = vec![0.0f32; L * L];
        // SAFETY: the feature was detected above; every load and store is inside the vectors.
        unsafe {
            let mut r = [_mm512_setzero_ps(); L];
            for (i, v) in r.iter_mut().enumerate() {
                *v = _mm512_loadu_ps(m[i * L..].as_ptr());
            }
            transpose16(&mut r);
            for (i, v) in r.iter().enumerate() {
                _mm512_storeu_ps(out[i * L..].as_mut_ptr(), *v);
            }
        }
        for i in 0..L {
            for j in 0..L {
                assert_eq!(out[i * L + j], m[j * L + i], "cell ({i}, {j})");
            }
        }
    }
}
