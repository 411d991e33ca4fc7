//! The row chains of the chamfer sweeps for u16 cells with AVX2, 16 rows at a time: each 16×16
//! block is transposed into 16 column registers (a lane per row), so that a chain step is one
//! saturating add and one min for 16 rows, then transposed back; what `scan_avx512` does with
//! 32 rows. The portable scan in `cell.rs` (which takes the rows a strip leaves over) gives the
//! same bits. Only called after `is_x86_feature_detected!("avx2")`; owns nothing else.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

/// Rows of a strip, and columns of a block.
pub(crate) const L: usize = 16;

/// Transposes a 16×16 block of u16 held in 16 registers (row i → register i): 16-, 32- and
/// 64-bit interleaves give 8×8 transposes inside each 128-bit lane, then one round of 128-bit
/// lane swaps assembles the 2×2 grid of them.
#[inline]
#[target_feature(enable = "avx2")]
fn transpose_16x16(r: &mut [__m256i; L]) {
    let mut c = [_mm256_setzero_si256(); L];
    for g in 0..2 {
        let q = &r[8 * g..8 * g + 8];
        let mut a = [_mm256_setzero_si256(); 8];
        for m in 0..4 {
            a[2 * m] = _mm256_unpacklo_epi16(q[2 * m], q[2 * m + 1]);
            a[2 * m + 1] = _mm256_unpackhi_epi16(q[2 * m], q[2 * m + 1]);
        }
        let mut b = [_mm256_setzero_si256(); 8];
        for (m, (x, y)) in [(0, 2), (1, 3), (4, 6), (5, 7)].into_iter().enumerate() {
            b[2 * m] = _mm256_unpacklo_epi32(a[x], a[y]);
            b[2 * m + 1] = _mm256_unpackhi_epi32(a[x], a[y]);
        }
        // c[8g + j], 128-bit lane L: rows 8g..8g+8 of column 8L + j.
        for k in 0..4 {
            c[8 * g + 2 * k] = _mm256_unpacklo_epi64(b[k], b[k + 4]);
            c[8 * g + 2 * k + 1] = _mm256_unpackhi_epi64(b[k], b[k + 4]);
        }
    }
    for j in 0..8 {
        let (g0, g1) = (c[j], c[8 + j]);
        r[j] = _mm256_permute2x128_si256::<0x20>(g0, g1);
        r[8 + j] = _mm256_permute2x128_si256::<0x31>(g0, g1);
    }
}

/// Both chains of 16 rows at once, transposed: the forward chain runs as the blocks are
/// transposed in (left to right) and the backward one as they are transposed back (right to
/// left); `t` holds the columns in between (`n`·16 cells).
///
/// # Safety
/// The CPU has AVX2; rows `0..16` at `base`, `stride` apart, hold `n` cells each, `n` a
/// multiple of 16.
#[target_feature(enable = "avx2")]
unsafe fn chain_strip(base: *mut u16, stride: usize, n: usize, h: u16, t: &mut [u16]) {
    let hv = _mm256_set1_epi16(h as i16);
    let mut c = _mm256_set1_epi16(-1);
    let mut blk = [_mm256_setzero_si256(); L];
    assert!(t.len() >= n * L, "column scratch");
    let tp = t.as_mut_ptr();
    for b in 0..n / L {
        for (i, v) in blk.iter_mut().enumerate() {
            // SAFETY (caller): rows 0..16 of the strip hold n cells each.
            *v = unsafe { _mm256_loadu_si256(base.add(i * stride + b * L).cast()) };
        }
        transpose_16x16(&mut blk);
        for (j, v) in blk.iter().enumerate() {
            c = _mm256_min_epu16(*v, _mm256_adds_epu16(c, hv));
            // SAFETY: column b·16 + j < n, inside `t` (asserted).
            unsafe { _mm256_storeu_si256(tp.add((b * L + j) * L).cast(), c) };
        }
    }
    let mut c = _mm256_set1_epi16(-1);
    for b in (0..n / L).rev() {
        for j in (0..L).rev() {
            // SAFETY: as above.
            let v = unsafe { _mm256_loadu_si256(tp.add((b * L + j) * L).cast()) };
            c = _mm256_min_epu16(v, _mm256_adds_epu16(c, hv));
            blk[j] = c;
        }
        transpose_16x16(&mut blk);
        for (i, v) in blk.iter().enumerate() {
            // SAFETY: as for the loads.
            unsafe { _mm256_storeu_si256(base.add(i * stride + b * L).cast(), *v) };
        }
    }
}

/// Both chains (forward, then backward) of the first rows of `rows` rows of `n` cells, the first
/// at `first`, each `stride` after the last, in strips of 16; returns how many rows it did (a
/// multiple of 16; none when `n` is not a multiple of 16 or `t` cannot hold a strip's columns).
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn chain_strips_u16(
    d: &mut [u16],
    first: usize,
    stride: usize,
    rows: usize,
    n: usize,
    h: u16,
    t: &mut [u16],
) -> usize {
    if !n.is_multiple_of(L) || n == 0 || t.len() < n * L || rows < L {
        return 0;
    }
    assert!(first + (rows - 1) * stride + n <= d.len(), "rows inside the buffer");
    let base = d.as_mut_ptr();
    let mut r = 0;
    while r + L <= rows {
        // SAFETY: the CPU has AVX2 (the caller's promise); rows r..r+16 are inside `d`
        // (asserted above) and n is a multiple of 16.
        unsafe { chain_strip(base.add(first + r * stride), stride, n, h, t) };
        r += L;
    }
    r
}

#[cfg(test)]
mod tests {
    /// The sequential chains, the definition the strips must reproduce.
    fn reference(row: &mut [u16], h: u16) {
        for x in 1..row.len() {
            row[x] = row[x].min(row[x - 1].saturating_add(h));
        }
        for x in (0..row.len() - 1).rev() {
            row[x] = row[x].min(row[x + 1].saturating_add(h));
        }
    }

    #[test]
    fn the_transposed_chains_give_the_sequential_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 here: the portable chains are tested through the field tests");
            return;
        }
        let mut state = 54321u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            state >> 8
        };
        // 70 rows: four strips of 16, six rows left over (untouched here); padding around.
        for (n, h) in [(64usize, 1u16), (96, 5), (16, 12), (64, 65_000), (48, 3)] {
            let (rows, stride, first) = (70usize, n + 8, 4usize);
            let mut d: Vec<u16> = (0..rows * stride + 8)
                .map(|_| match next() % 4 {
                    0 => u16::MAX,
                    1 => (next() % 60_000) as u16,
                    _ => (next() % 200) as u16,
                })
                .collect();
            let mut want = d.clone();
            for r in 0..64 {
                reference(&mut want[first + r * stride..first + r * stride + n], h);
            }
            let mut t = vec![0u16; stride * 16];
            // SAFETY: the feature was detected above.
            let done = unsafe { super::chain_strips_u16(&mut d, first, stride, rows, n, h, &mut t) };
            assert_eq!(done, 64);
            assert!(d == want, "n {n}, h {h}: chains differ from the sequential definition");
        }
    }
}
