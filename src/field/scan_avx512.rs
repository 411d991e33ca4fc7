//! The row chain of the chamfer sweeps for u16 cells with AVX-512BW: a log-step scan inside each
//! 32-lane register (lane permutes that shift in "no path"), then the carry from the block before.
//! The portable scan in `cell.rs` gives the same bits; this one is what makes the chain as cheap as
//! the vertical taps. Only called after `is_x86_feature_detected!("avx512bw")`.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

const L: usize = 32;

/// Shift-by-2^k permutation indices, towards higher lanes (forward) and lower lanes (backward).
const fn shift_tables(forward: bool) -> [[i16; L]; 5] {
    let mut t = [[0i16; L]; 5];
    let mut k = 0;
    while k < 5 {
        let s = 1usize << k;
        let mut i = 0;
        while i < L {
            t[k][i] = if forward {
                if i >= s { (i - s) as i16 } else { 0 }
            } else if i + s < L {
                (i + s) as i16
            } else {
                (L - 1) as i16
            };
            i += 1;
        }
        k += 1;
    }
    t
}

static FORWARD: [[i16; L]; 5] = shift_tables(true);
static BACKWARD: [[i16; L]; 5] = shift_tables(false);
static LANE_PLUS_1: [i16; L] = {
    let mut t = [0i16; L];
    let mut i = 0;
    while i < L {
        t[i] = i as i16 + 1;
        i += 1;
    }
    t
};

static REVERSE: [i16; L] = {
    let mut t = [0i16; L];
    let mut i = 0;
    while i < L {
        t[i] = (L - 1 - i) as i16;
        i += 1;
    }
    t
};

/// Largest horizontal weight for which `32·h` fits a u16 lane (the ramp is a plain multiply).
pub const MAX_H: u16 = 2047;

/// The prepared constants of one direction.
struct Dir {
    idx: [__m512i; 5],
    keep: [u32; 5],
    steps: [__m512i; 5],
    ramp: __m512i,
    last: __m512i,
    full: __m512i,
}

#[target_feature(enable = "avx512f,avx512bw")]
fn prepare(h: u16, forward: bool) -> Dir {
    let tables = if forward { &FORWARD } else { &BACKWARD };
    let mut idx = [_mm512_setzero_si512(); 5];
    let mut keep = [0u32; 5];
    let mut steps = [_mm512_setzero_si512(); 5];
    let mut step = h;
    for k in 0..5 {
        // SAFETY: each table row is 64 bytes, a full 512-bit load.
        idx[k] = unsafe { _mm512_loadu_si512(tables[k].as_ptr().cast()) };
        // Lanes that receive a real neighbour; the others get "no path".
        keep[k] = if forward { !0u32 << (1 << k) } else { !0u32 >> (1 << k) };
        steps[k] = _mm512_set1_epi16(step as i16);
        step = step.saturating_add(step);
    }
    // (i + 1)·h forward; mirrored backward (lane L-1-i gets (i + 1)·h).
    // SAFETY: 64-byte tables.
    let lanes = unsafe { _mm512_loadu_si512(LANE_PLUS_1.as_ptr().cast()) };
    let mut ramp = _mm512_mullo_epi16(lanes, _mm512_set1_epi16(h as i16));
    if !forward {
        let r = unsafe { _mm512_loadu_si512(REVERSE.as_ptr().cast()) };
        ramp = _mm512_permutexvar_epi16(r, ramp);
    }
    Dir {
        idx,
        keep,
        steps,
        ramp,
        last: _mm512_set1_epi16(if forward { (L - 1) as i16 } else { 0 }),
        full: _mm512_set1_epi16((h as u32 * L as u32).min(u16::MAX as u32) as i16),
    }
}

/// One row's chain in one direction.
#[target_feature(enable = "avx512f,avx512bw")]
fn chain_row(row: &mut [u16], h: u16, forward: bool, dir: &Dir) {
    let n = row.len();
    let blocks = n / L;
    let inf = _mm512_set1_epi16(-1);
    let mut carry = inf;
    let head = if forward { 0 } else { n % L };
    for b in 0..blocks {
        let bi = if forward { b } else { blocks - 1 - b };
        let x0 = head + bi * L;
        // SAFETY: x0 + L <= n, so the 64-byte access is inside `row`.
        let p = unsafe { row.as_mut_ptr().add(x0) };
        let mut v = unsafe { _mm512_loadu_si512(p.cast()) };
        for k in 0..5 {
            let sh = _mm512_mask_permutexvar_epi16(inf, dir.keep[k], dir.idx[k], v);
            v = _mm512_min_epu16(v, _mm512_adds_epu16(sh, dir.steps[k]));
        }
        // The block's own end, broadcast, is off the critical path; the carry into the next block
        // is min(end, carry + L·h), two cheap operations per block.
        let end = _mm512_permutexvar_epi16(dir.last, v);
        v = _mm512_min_epu16(v, _mm512_adds_epu16(carry, dir.ramp));
        unsafe { _mm512_storeu_si512(p.cast(), v) };
        carry = _mm512_min_epu16(end, _mm512_adds_epu16(carry, dir.full));
    }
    // The cells outside whole blocks, sequentially, continuing from the carry.
    let mut c = _mm_extract_epi16::<0>(_mm512_castsi512_si128(carry)) as u16;
    if forward {
        for v in &mut row[blocks * L..n] {
            *v = (*v).min(c.saturating_add(h));
            c = *v;
        }
    } else {
        for v in row[..head].iter_mut().rev() {
            *v = (*v).min(c.saturating_add(h));
            c = *v;
        }
    }
}

/// How many rows [`chain_rows_u16`] runs side by side: the scan of a block is a chain of dependent
/// permutes, so interleaving independent rows keeps the shuffle unit busy.
const LANES_OF_ROWS: usize = 4;

/// One block step of one row's chain: the in-register scan plus the carry.
#[inline]
#[target_feature(enable = "avx512f,avx512bw")]
fn block(p: *mut u16, carry: &mut __m512i, dir: &Dir) {
    let inf = _mm512_set1_epi16(-1);
    // SAFETY (caller): `p` points at L cells inside a row.
    let mut v = unsafe { _mm512_loadu_si512(p.cast()) };
    for k in 0..5 {
        let sh = _mm512_mask_permutexvar_epi16(inf, dir.keep[k], dir.idx[k], v);
        v = _mm512_min_epu16(v, _mm512_adds_epu16(sh, dir.steps[k]));
    }
    let end = _mm512_permutexvar_epi16(dir.last, v);
    v = _mm512_min_epu16(v, _mm512_adds_epu16(*carry, dir.ramp));
    unsafe { _mm512_storeu_si512(p.cast(), v) };
    *carry = _mm512_min_epu16(end, _mm512_adds_epu16(*carry, dir.full));
}

/// Transposes a 32×32 block of u16 held in 32 registers (row i → register i): 16-, 32- and
/// 64-bit interleaves give 8×8 transposes inside each 128-bit lane, then two rounds of 128-bit
/// lane shuffles assemble the 4×4 grid of them.
#[inline]
#[target_feature(enable = "avx512f,avx512bw")]
fn transpose_32x32(r: &mut [__m512i; L]) {
    let mut c = [_mm512_setzero_si512(); L];
    for g in 0..4 {
        let q = &r[8 * g..8 * g + 8];
        // a[2m], a[2m + 1]: rows 2m and 2m + 1 interleaved by 16 bits (low and high halves).
        let mut a = [_mm512_setzero_si512(); 8];
        for m in 0..4 {
            a[2 * m] = _mm512_unpacklo_epi16(q[2 * m], q[2 * m + 1]);
            a[2 * m + 1] = _mm512_unpackhi_epi16(q[2 * m], q[2 * m + 1]);
        }
        // Then pairs of those by 32 bits: (a0, a2), (a1, a3), (a4, a6), (a5, a7).
        let mut b = [_mm512_setzero_si512(); 8];
        for (m, (x, y)) in [(0, 2), (1, 3), (4, 6), (5, 7)].into_iter().enumerate() {
            b[2 * m] = _mm512_unpacklo_epi32(a[x], a[y]);
            b[2 * m + 1] = _mm512_unpackhi_epi32(a[x], a[y]);
        }
        // c[8g + j], lane L: rows 8g..8g+8 of column 8L + j.
        for k in 0..4 {
            c[8 * g + 2 * k] = _mm512_unpacklo_epi64(b[k], b[k + 4]);
            c[8 * g + 2 * k + 1] = _mm512_unpackhi_epi64(b[k], b[k + 4]);
        }
    }
    for j in 0..8 {
        let (g0, g1, g2, g3) = (c[j], c[8 + j], c[16 + j], c[24 + j]);
        let u0 = _mm512_shuffle_i64x2::<0b01_00_01_00>(g0, g1);
        let u1 = _mm512_shuffle_i64x2::<0b11_10_11_10>(g0, g1);
        let u2 = _mm512_shuffle_i64x2::<0b01_00_01_00>(g2, g3);
        let u3 = _mm512_shuffle_i64x2::<0b11_10_11_10>(g2, g3);
        r[j] = _mm512_shuffle_i64x2::<0b10_00_10_00>(u0, u2);
        r[8 + j] = _mm512_shuffle_i64x2::<0b11_01_11_01>(u0, u2);
        r[16 + j] = _mm512_shuffle_i64x2::<0b10_00_10_00>(u1, u3);
        r[24 + j] = _mm512_shuffle_i64x2::<0b11_01_11_01>(u1, u3);
    }
}

/// Both chains of 32 rows at once, transposed: each 32×32 block becomes 32 column registers (a
/// lane per row), so a chain step is one add and one min for 32 rows, with no lane shuffles. The
/// forward chain runs as the blocks are transposed in (left to right) and the backward one as
/// they are transposed back (right to left); `t` holds the columns in between (`n`·32 cells).
#[target_feature(enable = "avx512f,avx512bw")]
fn chain_strip(base: *mut u16, stride: usize, n: usize, h: u16, t: &mut [u16]) {
    let hv = _mm512_set1_epi16(h as i16);
    let mut c = _mm512_set1_epi16(-1);
    let mut blk = [_mm512_setzero_si512(); L];
    assert!(t.len() >= n * L, "column scratch");
    let tp = t.as_mut_ptr();
    for b in 0..n / L {
        for (i, v) in blk.iter_mut().enumerate() {
            // SAFETY (caller): rows 0..32 of the strip hold n cells each.
            *v = unsafe { _mm512_loadu_si512(base.add(i * stride + b * L).cast()) };
        }
        transpose_32x32(&mut blk);
        for (j, v) in blk.iter().enumerate() {
            c = _mm512_min_epu16(*v, _mm512_adds_epu16(c, hv));
            // SAFETY: column b·32 + j < n, inside `t` (asserted).
            unsafe { _mm512_storeu_si512(tp.add((b * L + j) * L).cast(), c) };
        }
    }
    let mut c = _mm512_set1_epi16(-1);
    for b in (0..n / L).rev() {
        for j in (0..L).rev() {
            // SAFETY: as above.
            let v = unsafe { _mm512_loadu_si512(tp.add((b * L + j) * L).cast()) };
            c = _mm512_min_epu16(v, _mm512_adds_epu16(c, hv));
            blk[j] = c;
        }
        transpose_32x32(&mut blk);
        for (i, v) in blk.iter().enumerate() {
            // SAFETY: as for the loads.
            unsafe { _mm512_storeu_si512(base.add(i * stride + b * L).cast(), *v) };
        }
    }
}

/// Both chains (forward, then backward) of `rows` rows of `n` cells, the first at `first`, each
/// `stride` after the last. Strips of 32 rows go through [`chain_strip`] when `t` can hold their
/// columns; the other rows are scanned in place, [`LANES_OF_ROWS`] of them side by side.
///
/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn chain_rows_u16(d: &mut [u16], first: usize, stride: usize, rows: usize, n: usize, h: u16, t: &mut [u16]) {
    let f = prepare(h, true);
    let b = prepare(h, false);
    let blocks = n / L;
    let mut r = 0;
    if n.is_multiple_of(L) && blocks > 0 && t.len() >= n * L && rows >= L {
        assert!(first + (rows - 1) * stride + n <= d.len(), "rows inside the buffer");
        let base = d.as_mut_ptr();
        while r + L <= rows {
            // SAFETY: rows r..r+32 are inside `d` (asserted above).
            chain_strip(unsafe { base.add(first + r * stride) }, stride, n, h, t);
            r += L;
        }
    }
    if n.is_multiple_of(L) && blocks > 0 && r < rows {
        assert!(first + (rows - 1) * stride + n <= d.len(), "rows inside the buffer");
        let base = d.as_mut_ptr();
        while r + LANES_OF_ROWS <= rows {
            let inf = _mm512_set1_epi16(-1);
            let mut carry = [inf; LANES_OF_ROWS];
            for k in 0..blocks {
                for (j, c) in carry.iter_mut().enumerate() {
                    // SAFETY: row r + j is inside `d` (asserted above) and block k inside the row.
                    unsafe { block(base.add(first + (r + j) * stride + k * L), c, &f) };
                }
            }
            let mut carry = [inf; LANES_OF_ROWS];
            for k in (0..blocks).rev() {
                for (j, c) in carry.iter_mut().enumerate() {
                    // SAFETY: as above.
                    unsafe { block(base.add(first + (r + j) * stride + k * L), c, &b) };
                }
            }
            r += LANES_OF_ROWS;
        }
    }
    for r in r..rows {
        let o = first + r * stride;
        let row = &mut d[o..o + n];
        chain_row(row, h, true, &f);
        chain_row(row, h, false, &b);
    }
}

/// One chain of one row.
///
/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn chain_u16(row: &mut [u16], h: u16, forward: bool) {
    let dir = prepare(h, forward);
    chain_row(row, h, forward, &dir);
}

#[cfg(test)]
mod tests {
    /// The sequential chains, the definition both paths must reproduce.
    fn reference(row: &mut [u16], h: u16) {
        for x in 1..row.len() {
            row[x] = row[x].min(row[x - 1].saturating_add(h));
        }
        for x in (0..row.len() - 1).rev() {
            row[x] = row[x].min(row[x + 1].saturating_add(h));
        }
    }

    #[test]
    fn the_transposed_and_the_in_place_chains_give_the_sequential_bits() {
        if !std::arch::is_x86_feature_detected!("avx512bw") {
            eprintln!("no AVX-512BW here: the portable chains are tested through the field tests");
            return;
        }
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            state >> 8
        };
        // 70 rows: two transposed strips of 32 and six rows scanned in place; 4 offsets of padding.
        for (n, h) in [(64usize, 1u16), (96, 5), (32, 12), (64, 2047), (40, 3)] {
            let (rows, stride, first) = (70usize, n + 8, 4usize);
            let mut d: Vec<u16> = (0..rows * stride + 8)
                .map(|_| match next() % 4 {
                    0 => u16::MAX,
                    1 => (next() % 60_000) as u16,
                    _ => (next() % 200) as u16,
                })
                .collect();
            let mut want = d.clone();
            for r in 0..rows {
                reference(&mut want[first + r * stride..first + r * stride + n], h);
            }
            let mut t = vec![0u16; stride * 32];
            // SAFETY: the feature was detected above.
            unsafe { super::chain_rows_u16(&mut d, first, stride, rows, n, h, &mut t) };
            assert!(d == want, "n {n}, h {h}: chains differ from the sequential definition");
        }
    }
}
