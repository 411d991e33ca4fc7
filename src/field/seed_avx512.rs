//! The chamfer seeds with AVX-512BW: wall bytes to bits (one test per 64 bytes), and writing the
//! seeds of u16 cells: a category's 32 seed bits are the write
//! mask of one masked move, dearest category first. Gives the bits of the portable
//! `chamfer::write_seeds`. Only called after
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
    let width = round_up(ww, CHUNK);
    let fills: Vec<__m512i> = weights.iter().map(|&w| _mm512_set1_epi16(w as i16)).collect();
    let inf = _mm512_set1_epi16(-1);
    for wy in 0..wh {
        let row = &mut d[(wy + PAD) * stride + COLPAD..][..width];
        for (ci, chunk) in row.chunks_exact_mut(CHUNK).enumerate() {
            let x0 = ci * CHUNK;
            let keep = if x0 + CHUNK > ww { (1u32 << (ww - x0)) - 1 } else { !0 };
            let mut v = inf;
            // Dearest first, so the cheapest step's weight is the one left.
            for (c, &fill) in fills.iter().enumerate().rev() {
                let m = (bits.row(c, wy)[x0 / 64] >> (x0 % 64)) as u32 & keep;
                v = _mm512_mask_mov_epi16(v, m, fill);
            }
            // SAFETY: `chunk` is 32 u16, one unaligned 64-byte store.
            unsafe { _mm512_storeu_si512(chunk.as_mut_ptr().cast(), v) };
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
