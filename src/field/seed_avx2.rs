//! The chamfer family's seed steps for u16 cells with AVX2: the wall map's bytes to bit words,
//! and the seed cells written from those words a vector at a time; what `seed_avx512` does with
//! mask registers, here with compares against per-lane bit constants. The portable loops in
//! `seed_bits` and `chamfer` give the same bits. Only called after
//! `is_x86_feature_detected!("avx2")`; owns nothing else.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::chamfer::{CHUNK, COLPAD, PAD, round_up};
use super::seed_bits::SeedBits;

/// Lane i of a 16-lane u16 vector: bit i.
#[inline]
#[target_feature(enable = "avx2")]
fn lane_bits() -> __m256i {
    _mm256_setr_epi16(1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, i16::MIN)
}

/// The chamfer's seed cells of a window (see `chamfer::write_seeds`): each category's weight
/// where its bit is set, dearest first, "no path" elsewhere.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn write_seeds_u16(bits: &SeedBits, weights: &[u16], ww: usize, wh: usize, d: &mut [u16], stride: usize) {
    // The shipped masks have 1 (Manhattan), 2 (3-4), 3 (5-7-11) and 5 (7×7) weights: a fixed
    // count keeps the fill vectors in registers and unrolls the loop over them.
    match weights.len() {
        1 => seeds_n::<1>(bits, weights, ww, wh, d, stride),
        2 => seeds_n::<2>(bits, weights, ww, wh, d, stride),
        3 => seeds_n::<3>(bits, weights, ww, wh, d, stride),
        5 => seeds_n::<5>(bits, weights, ww, wh, d, stride),
        _ => seeds_n::<8>(bits, weights, ww, wh, d, stride),
    }
}

/// [`write_seeds_u16`] for at most `CATS` weights (unused ones fill nothing).
#[inline]
#[target_feature(enable = "avx2")]
fn seeds_n<const CATS: usize>(bits: &SeedBits, weights: &[u16], ww: usize, wh: usize, d: &mut [u16], stride: usize) {
    const { assert!(CHUNK == 32) };
    assert!(weights.len() <= CATS, "at most {CATS} step weights");
    let width = round_up(ww, CHUNK);
    let nw = ww.div_ceil(64);
    let inf = _mm256_set1_epi16(-1);
    let mut fills = [inf; CATS];
    for (f, &w) in fills.iter_mut().zip(weights) {
        *f = _mm256_set1_epi16(w as i16);
    }
    let cats = weights.len();
    let lanes = lane_bits();
    // Byte shuffles that copy the word's 16-bit chunk j into every 16-bit lane.
    let pick: [__m256i; 4] = std::array::from_fn(|j| _mm256_set1_epi16((((2 * j + 1) << 8) | (2 * j)) as i16));
    assert!((wh + PAD) * stride <= d.len(), "rows inside the buffer");
    for wy in 0..wh {
        let row = &mut d[(wy + PAD) * stride + COLPAD..][..width];
        let p = row.as_mut_ptr();
        let mut words: [&[u64]; CATS] = [&[]; CATS];
        for (c, w) in words.iter_mut().enumerate().take(cats) {
            *w = bits.row(c, wy);
        }
        // `k` also places the word's pixels in the row.
        #[allow(clippy::needless_range_loop)]
        for k in 0..nw {
            let rest = ww - 64 * k;
            let keep = if rest >= 64 { !0u64 } else { (1u64 << rest) - 1 };
            let mut q = [inf; 4];
            // Dearest first, so the cheapest step's weight is the one left.
            for c in (0..CATS).rev().filter(|&c| c < cats) {
                let m = _mm256_set1_epi64x((words[c][k] & keep) as i64);
                for (j, v) in q.iter_mut().enumerate() {
                    // Bits 16j.. of the word in every lane: one byte shuffle of the word
                    // broadcast once (a broadcast per vector from a scalar shift cost three).
                    let b = _mm256_and_si256(_mm256_shuffle_epi8(m, pick[j]), lanes);
                    let set = _mm256_cmpeq_epi16(b, lanes);
                    *v = _mm256_blendv_epi8(*v, fills[c], set);
                }
            }
            // SAFETY: 64k + 32 <= width, the row's length; the second half only when it fits too.
            unsafe {
                _mm256_storeu_si256(p.add(64 * k).cast(), q[0]);
                _mm256_storeu_si256(p.add(64 * k + 16).cast(), q[1]);
                if 64 * k + CHUNK < width {
                    _mm256_storeu_si256(p.add(64 * k + 32).cast(), q[2]);
                    _mm256_storeu_si256(p.add(64 * k + 48).cast(), q[3]);
                }
            }
        }
    }
}

/// [`byte_bits_u64`] for consecutive rows of `64 · nw` bytes each, into rows of `rw` words
/// (`nw + 2`): row r's words at `1..=nw` of its row, and its first and last word (the 64 px
/// beside a window as wide as the map) zero.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn byte_bits_rows(bytes: &[u8], nw: usize, wall: &mut [u64], free: &mut [u64], rw: usize) {
    assert!(rw == nw + 2 && wall.len() == free.len() && bytes.len() / (64 * nw) == wall.len() / rw, "whole rows");
    for ((c, w), f) in bytes.chunks_exact(64 * nw).zip(wall.chunks_exact_mut(rw)).zip(free.chunks_exact_mut(rw)) {
        (w[0], w[nw + 1], f[0], f[nw + 1]) = (0, 0, 0, 0);
        // SAFETY: the caller's promise.
        unsafe { byte_bits_u64(c, &mut w[1..=nw], &mut f[1..=nw]) };
    }
}

/// `wall[i]` = bit j set where `bytes[64·i + j] != 0`; `free[i]` its complement.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn byte_bits_u64(bytes: &[u8], wall: &mut [u64], free: &mut [u64]) {
    let zero = _mm256_setzero_si256();
    for ((w, f), c) in wall.iter_mut().zip(free.iter_mut()).zip(bytes.chunks_exact(64)) {
        // SAFETY: `c` is 64 bytes, two unaligned 32-byte loads.
        let (a, b) = unsafe { (_mm256_loadu_si256(c.as_ptr().cast()), _mm256_loadu_si256(c.as_ptr().add(32).cast())) };
        let za = _mm256_movemask_epi8(_mm256_cmpeq_epi8(a, zero)) as u32 as u64;
        let zb = _mm256_movemask_epi8(_mm256_cmpeq_epi8(b, zero)) as u32 as u64;
        let free_bits = za | (zb << 32);
        *w = !free_bits;
        *f = free_bits;
    }
}
