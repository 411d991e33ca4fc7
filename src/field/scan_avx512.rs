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

/// Both chains (forward, then backward) of `rows` rows of `n` cells, the first at `first`, each
/// `stride` after the last. The rows are independent, so [`LANES_OF_ROWS`] of them are scanned
/// side by side.
///
/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn chain_rows_u16(d: &mut [u16], first: usize, stride: usize, rows: usize, n: usize, h: u16) {
    let f = prepare(h, true);
    let b = prepare(h, false);
    let blocks = n / L;
    let mut r = 0;
    if n.is_multiple_of(L) && blocks > 0 {
        assert!(first + (rows.max(1) - 1) * stride + n <= d.len(), "rows inside the buffer");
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
