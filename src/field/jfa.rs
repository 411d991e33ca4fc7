//! Jump flooding (Rong & Tan 2006): every pixel keeps its nearest other-class pixel found so far;
//! a pass with step k lets each pixel look at the 8 pixels k away and keep the closest offer.
//! Steps N/2, N/4, …, 1 (N the map's size rounded up to a power of two); `jfa+1` adds a step-1
//! pass at the end, `1+jfa` one at the start. Every pixel of a pass is independent, so a pass is
//! spread over rayon's threads by rows; ties go to the first offer in a fixed order, so the result
//! does not depend on the thread count. [`JfaRun`] can stop between passes and go on later, as the
//! talk split 8 passes over two frames.

use multiversion::multiversion;
use rayon::prelude::*;

use super::{Algorithm, DistanceField, signed_value};
use crate::terrain::WallMap;

/// "No point yet": far enough that any real point is closer, near enough that squared distances
/// stay inside i32 for maps up to `MAX_SIDE` (8192): (8191 + 16384)² · 2 < 2³¹; and every
/// coordinate, and its difference from a pixel's, fits an i16.
const NONE: i32 = -16384;

/// A point packed as two i16 (x low, y high): one 32-bit word per pixel, so that a pass reads
/// half the memory of two i32 planes, and a difference of two points is one 16-bit subtraction
/// whose squared length is one multiply-add.
#[inline(always)]
fn pack(x: i32, y: i32) -> u32 {
    (x as u16 as u32) | ((y as u16 as u32) << 16)
}

#[inline(always)]
fn unpack(p: u32) -> (i32, i32) {
    (p as u16 as i16 as i32, (p >> 16) as u16 as i16 as i32)
}

/// Squared length of `q - p`, both packed: exact in i32 (see [`NONE`]).
#[inline(always)]
fn dist2(q: u32, p: u32) -> i32 {
    let ((qx, qy), (px, py)) = (unpack(q), unpack(p));
    let (dx, dy) = (qx - px, qy - py);
    dx * dx + dy * dy
}

/// A jump-flooding computation that can be run a few passes at a time. Points are packed
/// ([`pack`]), one plane, so that a pass is vectorised across each row.
pub struct JfaRun {
    w: usize,
    h: usize,
    cls: Vec<u8>,
    cur: Vec<u32>,
    next: Vec<u32>,
    steps: Vec<usize>,
    done: usize,
    saturation: f32,
}

impl JfaRun {
    /// Prepares a run of `variant` (one of the three JFA algorithms) on `wall`.
    pub fn new(wall: &WallMap, variant: Algorithm, band: Option<f32>) -> JfaRun {
        let mut run = JfaRun {
            w: 0,
            h: 0,
            cls: Vec::new(),
            cur: Vec::new(),
            next: Vec::new(),
            steps: Vec::new(),
            done: 0,
            saturation: 0.0,
        };
        run.restart(wall, variant, band);
        run
    }

    /// Prepares a new run, as [`JfaRun::new`] does, in this run's buffers (a field engine keeps
    /// one, so that a compute allocates nothing once warmed up).
    pub fn restart(&mut self, wall: &WallMap, variant: Algorithm, band: Option<f32>) {
        let (w, h) = (wall.width(), wall.height());
        let n = w.max(h).next_power_of_two();
        let mut steps = std::mem::take(&mut self.steps);
        steps.clear();
        if variant == Algorithm::OnePlusJfa {
            steps.push(1);
        }
        let mut k = n / 2;
        while k >= 1 {
            steps.push(k);
            k /= 2;
        }
        if steps.is_empty() {
            steps.push(1);
        }
        if variant == Algorithm::JfaPlus1 {
            steps.push(1);
        }
        (self.w, self.h, self.steps, self.done) = (w, h, steps, 0);
        self.saturation = band.unwrap_or((w + h) as f32);
        self.cls.clear();
        self.cls.extend(wall.cells().iter().map(|&c| (c != 0) as u8));
        // Every pass writes all of `next`: only `cur` needs its start.
        self.cur.clear();
        self.cur.resize(w * h, pack(NONE, NONE));
        self.next.resize(w * h, pack(NONE, NONE));
    }

    /// Total number of passes of this run.
    pub fn passes(&self) -> usize {
        self.steps.len()
    }

    /// Passes already run.
    pub fn passes_done(&self) -> usize {
        self.done
    }

    pub fn is_done(&self) -> bool {
        self.done == self.steps.len()
    }

    /// Runs up to `max` more passes; returns whether the run is complete.
    pub fn run(&mut self, max: usize) -> bool {
        let end = self.done.saturating_add(max).min(self.steps.len());
        while self.done < end {
            let k = self.steps[self.done];
            self.pass(k);
            self.done += 1;
        }
        self.is_done()
    }

    fn pass(&mut self, k: usize) {
        let (w, h) = (self.w, self.h);
        let (cls, cur) = (&self.cls, &self.cur);
        self.next
            .par_chunks_mut(w)
            .enumerate()
            .for_each_init(|| vec![0i32; w], |best, (y, out)| pass_row(cls, cur, w, h, y, k, out, best));
        std::mem::swap(&mut self.cur, &mut self.next);
    }

    /// Writes the field from the current state (complete or not) into `field`.
    pub fn finish_into(&self, field: &mut DistanceField) {
        field.reset(self.w, self.h, self.saturation);
        let sat = self.saturation;
        let w = self.w;
        let (cur, cls) = (&self.cur, &self.cls);
        field
            .values_mut()
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(y, row)| finish_row(&cur[y * w..(y + 1) * w], &cls[y * w..(y + 1) * w], y, sat, row));
    }

    pub fn finish(&self) -> DistanceField {
        let mut f = DistanceField::filled(self.w, self.h, self.saturation, 0.0);
        self.finish_into(&mut f);
        f
    }
}

/// One row of the field from the points: the distance to each pixel's point, signed. Vectorised
/// in f32, whose square root is exact-rounded and whose conversion is exact below 2²⁴ (see
/// `exact::sqrt_d2`, which also takes the rare larger squares, in maps over 2896 px across).
#[multiversion(targets = "simd")]
fn finish_row(points: &[u32], cls: &[u8], y: usize, sat: f32, out: &mut [f32]) {
    let yi = y as i32;
    let mut large = false;
    for (x, ((v, &p), &c)) in out.iter_mut().zip(points).zip(cls).enumerate() {
        let d2 = dist2(p, pack(x as i32, yi));
        let none = unpack(p).0 == NONE;
        large |= d2 >= 1 << 24 && !none;
        let d = if none { f32::INFINITY } else { (d2 as f32).sqrt() };
        *v = signed_value(c != 0, d, sat);
    }
    if large {
        for (x, ((v, &p), &c)) in out.iter_mut().zip(points).zip(cls).enumerate() {
            let none = unpack(p).0 == NONE;
            let d2 = if none { u32::MAX } else { dist2(p, pack(x as i32, yi)) as u32 };
            *v = signed_value(c != 0, super::exact::sqrt_d2(d2), sat);
        }
    }
}

/// One row of a pass with step `k`: start from the pixel's own point, then take each of the 8
/// offers in a fixed order, keeping the first strictly closest. The offer of a neighbour of the
/// other class is the neighbour itself; of one of the same class, its point.
#[allow(clippy::too_many_arguments)]
#[multiversion(targets = "simd")]
fn pass_row(cls: &[u8], cur: &[u32], w: usize, h: usize, y: usize, k: usize, out: &mut [u32], best: &mut [i32]) {
    let avx512 = multiversion::target::target_cfg_f!(all(
        target_arch = "x86_64",
        target_feature = "avx512f",
        target_feature = "avx512bw",
        target_feature = "avx512vl"
    ));
    let row = y * w;
    let yi = y as i32;
    out.copy_from_slice(&cur[row..row + w]);
    for (x, (b, &p)) in best.iter_mut().zip(out.iter()).enumerate() {
        *b = dist2(p, pack(x as i32, yi));
    }
    let own = &cls[row..row + w];
    let k = k as i64;
    for dyo in [-k, 0, k] {
        let ny = y as i64 + dyo;
        if ny < 0 || ny >= h as i64 {
            continue;
        }
        let nrow = ny as usize * w;
        for dxo in [-k, 0, k] {
            if dxo == 0 && dyo == 0 {
                continue;
            }
            // Pixels x whose neighbour x + dxo is inside the row.
            let lo = (-dxo).clamp(0, w as i64) as usize;
            let hi = (w as i64 - dxo).clamp(0, w as i64) as usize;
            if lo >= hi {
                continue;
            }
            let n0 = (lo as i64 + dxo) as usize + nrow;
            let len = hi - lo;
            let (ncls, near) = (&cls[n0..n0 + len], &cur[n0..n0 + len]);
            let (nyi, dxi) = (ny as i32, dxo as i32);
            let (b, o, me) = (&mut best[lo..hi], &mut out[lo..hi], &own[lo..hi]);
            if avx512 {
                // SAFETY: `avx512` is set only where the CPU has AVX-512 F, BW and VL; the
                // slices all hold `len` elements.
                unsafe { offers_avx512(ncls, near, me, b, o, lo as i32, (dxi, nyi, yi)) };
            } else {
                offers(ncls, near, me, b, o, lo as i32, (dxi, nyi, yi));
            }
        }
    }
}

/// The offers of one neighbour direction to a run of pixels: pixels `x0..` of row `yi`, whose
/// neighbours (offset `dxi`, in row `nyi`) have classes `ncls` and points `near`; `me` are the
/// pixels' classes, `b` / `o` their best squared distances and points so far.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn offers(
    ncls: &[u8],
    near: &[u32],
    me: &[u8],
    b: &mut [i32],
    o: &mut [u32],
    x0: i32,
    (dxi, nyi, yi): (i32, i32, i32),
) {
    let len = ncls.len().min(near.len()).min(me.len()).min(b.len()).min(o.len());
    for i in 0..len {
        let x = x0 + i as i32;
        let q = if ncls[i] != me[i] { pack(x + dxi, nyi) } else { near[i] };
        let d2 = dist2(q, pack(x, yi));
        let better = d2 < b[i];
        b[i] = if better { d2 } else { b[i] };
        o[i] = if better { q } else { o[i] };
    }
}

/// [`offers`] 16 pixels at a time in AVX-512. A difference of two packed points is
/// one 16-bit subtraction (exact: see [`NONE`]) and its squared length one multiply-add, the
/// same integers as [`dist2`], so the same result.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn offers_avx512(
    ncls: &[u8],
    near: &[u32],
    me: &[u8],
    b: &mut [i32],
    o: &mut [u32],
    x0: i32,
    (dxi, nyi, yi): (i32, i32, i32),
) {
    use std::arch::x86_64::*;
    let len = ncls.len().min(near.len()).min(me.len()).min(b.len()).min(o.len());
    // SAFETY: the caller checked the CPU; every access is masked to the first `len` elements.
    unsafe {
        let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        // Pixel x and its neighbour's own position, packed: x and x + dxi are in 0..w, so the
        // packing is an addition.
        let (own_row, offer_row) = (_mm512_set1_epi32(yi << 16), _mm512_set1_epi32((nyi << 16) + dxi));
        let mut i = 0;
        while i < len {
            let m: __mmask16 = if len - i >= 16 { 0xFFFF } else { (1u16 << (len - i)) - 1 };
            let nc = _mm_maskz_loadu_epi8(m, ncls.as_ptr().add(i).cast());
            let mc = _mm_maskz_loadu_epi8(m, me.as_ptr().add(i).cast());
            let other = _mm_mask_cmpneq_epi8_mask(m, nc, mc);
            let xs = _mm512_add_epi32(_mm512_set1_epi32(x0 + i as i32), iota);
            let nr = _mm512_maskz_loadu_epi32(m, near.as_ptr().add(i).cast());
            let q = _mm512_mask_blend_epi32(other, nr, _mm512_add_epi32(xs, offer_row));
            let diff = _mm512_sub_epi16(q, _mm512_add_epi32(xs, own_row));
            let d2 = _mm512_madd_epi16(diff, diff);
            let bp = b.as_mut_ptr().add(i);
            let better = _mm512_mask_cmplt_epi32_mask(m, d2, _mm512_maskz_loadu_epi32(m, bp.cast()));
            _mm512_mask_storeu_epi32(bp.cast(), better, d2);
            _mm512_mask_storeu_epi32(o.as_mut_ptr().add(i).cast(), better, q);
            i += 16;
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
#[allow(clippy::too_many_arguments)]
unsafe fn offers_avx512(_: &[u8], _: &[u32], _: &[u8], _: &mut [i32], _: &mut [u32], _: i32, _: (i32, i32, i32)) {
    unreachable!("AVX-512 is only selected on x86_64")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX-512 offers equal the portable ones on random runs: classes, points (NONE among
    /// them), offsets up to ±4096 and runs of every length mod 16. Integers throughout, so equal
    /// means bit for bit.
    #[test]
    fn avx512_offers_equal_the_portable_ones() {
        let cpu = std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vl");
        if !cpu {
            eprintln!("no AVX-512 BW/VL here: only the portable path runs");
            return;
        }
        let mut seed = 0x2545_f491_u32;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        for len in 0..70usize {
            for _ in 0..20 {
                let w = 8192;
                // Every other round nearby: small offsets and points close to the pixels, so
                // that ties (which keep the earlier offer) are common.
                let near_by = rnd() % 2 == 0;
                let reach = if near_by { 9 } else { 8193 };
                let dxi = (rnd() % reach) as i32 - (reach / 2) as i32;
                let x0 = (rnd() % (w as u32 - len as u32)) as i32;
                // Keep every pixel's neighbour x + dxi inside the row, as a pass does.
                let dxi = dxi.clamp(-x0, w - 1 - x0 - len as i32);
                let yi = (rnd() % 8192) as i32;
                let nyi = if near_by { (yi + (rnd() % 9) as i32 - 4).clamp(0, 8191) } else { (rnd() % 8192) as i32 };
                let point = |r: u32| match r % 5 {
                    0 => pack(NONE, NONE),
                    1 | 2 if near_by => pack(x0 + (r >> 3 & 63) as i32, yi + (r >> 9 & 7) as i32 - 4),
                    _ => pack((r % 8192) as i32, (r >> 13 & 8191) as i32),
                };
                let ncls: Vec<u8> = (0..len).map(|_| (rnd() % 2) as u8).collect();
                let me: Vec<u8> = (0..len).map(|_| (rnd() % 2) as u8).collect();
                let near: Vec<u32> = (0..len).map(|_| point(rnd())).collect();
                let o0: Vec<u32> = (0..len).map(|_| point(rnd())).collect();
                let b0: Vec<i32> = (0..len).enumerate().map(|(i, _)| dist2(o0[i], pack(x0 + i as i32, yi))).collect();
                let (mut b1, mut o1, mut b2, mut o2) = (b0.clone(), o0.clone(), b0.clone(), o0.clone());
                offers(&ncls, &near, &me, &mut b1, &mut o1, x0, (dxi, nyi, yi));
                // SAFETY: the CPU was checked above.
                unsafe { offers_avx512(&ncls, &near, &me, &mut b2, &mut o2, x0, (dxi, nyi, yi)) };
                assert_eq!((&b1, &o1), (&b2, &o2), "len {len}, x0 {x0}, dxi {dxi}");
                assert!(b1.iter().zip(&b0).all(|(a, b)| a <= b));
            }
        }
    }
}
