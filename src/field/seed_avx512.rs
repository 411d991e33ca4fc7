//! The chamfer seeds with AVX-512BW: wall bytes to bits (one test per 64 bytes), and writing the
//! seeds of u16 cells (a category's 32 seed bits are the write mask of one masked move, dearest
//! category first). Gives the bits of the portable `chamfer::write_seeds`. Only called after
//! `is_x86_feature_detected!("avx512bw")`.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::chamfer::{CHUNK, COLPAD, PAD, round_up};
use super::seed_bits::SeedBits;

/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn write_seeds_u16(bits: &SeedBits, weights: &[u16], ww: usize, wh: usize, d: &mut [u16], stride: usize) {
    const { assert!(CHUNK == 32) };
    const MAX_CATS: usize = 8;
    assert!(weights.len() <= MAX_CATS, "at most {MAX_CATS} step weights");
    let width = round_up(ww, CHUNK);
    let nw = ww.div_ceil(64);
    let inf = _mm512_set1_epi16(-1);
    let mut fills = [inf; MAX_CATS];
    for (f, &w) in fills.iter_mut().zip(weights) {
        *f = _mm512_set1_epi16(w as i16);
    }
    let cats = weights.len();
    assert!((wh + PAD) * stride <= d.len(), "rows inside the buffer");
    for wy in 0..wh {
        let row = &mut d[(wy + PAD) * stride + COLPAD..][..width];
        let p = row.as_mut_ptr();
        for k in 0..nw {
            let rest = ww - 64 * k;
            let keep = if rest >= 64 { !0u64 } else { (1u64 << rest) - 1 };
            let (mut lo, mut hi) = (inf, inf);
            // Dearest first, so the cheapest step's weight is the one left.
            for c in (0..cats).rev() {
                let m = bits.word(c, wy, k) & keep;
                lo = _mm512_mask_mov_epi16(lo, m as u32, fills[c]);
                hi = _mm512_mask_mov_epi16(hi, (m >> 32) as u32, fills[c]);
            }
            // SAFETY: 64k + 32 <= width, the row's length; the second half only when it fits too.
            unsafe {
                _mm512_storeu_si512(p.add(64 * k).cast(), lo);
                if 64 * k + CHUNK < width {
                    _mm512_storeu_si512(p.add(64 * k + CHUNK).cast(), hi);
                }
            }
        }
    }
}

/// `wall[i]` = bit j set where `bytes[64·i + j] != 0`; `free[i]` its complement (written here too:
/// reading `wall` back in wider loads would stall on store forwarding).
///
/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
pub unsafe fn byte_bits_u64(bytes: &[u8], wall: &mut [u64], free: &mut [u64]) {
    for ((w, f), c) in wall.iter_mut().zip(free.iter_mut()).zip(bytes.chunks_exact(64)) {
        // SAFETY: `c` is 64 bytes, one unaligned 64-byte load.
        let v = unsafe { _mm512_loadu_si512(c.as_ptr().cast()) };
        let m = _mm512_test_epi8_mask(v, v);
        *w = m;
        *f = !m;
    }
}
