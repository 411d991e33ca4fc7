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
/// (`pack`), one plane, so that a pass is vectorised across each row.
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
        let mut run = JfaRun::empty();
        run.restart(wall, variant, band);
        run
    }

    /// A run of a 0 × 0 map, its buffers unallocated: what a field engine keeps before its first
    /// compute [`JfaRun::restart`]s it.
    pub(crate) fn empty() -> JfaRun {
        JfaRun {
            w: 0,
            h: 0,
            cls: Vec::new(),
            cur: Vec::new(),
            next: Vec::new(),
            steps: Vec::new(),
            done: 0,
            saturation: 0.0,
        }
    }

    /// Prepares a new run, as [`JfaRun::new`] does, in this run's buffers (a field engine keeps
    /// one, so that a compute does not allocate and zero its planes again; the portable pass
    /// still makes its rows' scratch each pass, the AVX-512 one needs none).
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
            .with_min_len(16)
            .for_each_init(Vec::new, |best, (y, out)| pass_row(cls, cur, w, h, y, k, out, best));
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
fn pass_row(cls: &[u8], cur: &[u32], w: usize, h: usize, y: usize, k: usize, out: &mut [u32], best: &mut Vec<i32>) {
    let avx512 = multiversion::target::target_cfg_f!(all(
        target_arch = "x86_64",
        target_feature = "avx512f",
        target_feature = "avx512bw",
        target_feature = "avx512vl"
    ));
    let avx2 = multiversion::target::target_cfg_f!(all(target_arch = "x86_64", target_feature = "avx2"));
    if avx512 {
        // SAFETY: `avx512` is set only where the CPU has AVX-512 F, BW and VL.
        unsafe { row_avx512(cls, cur, (w, h), y, k, out) };
    } else if avx2 {
        // SAFETY: `avx2` is set only where the CPU has AVX2.
        unsafe { row_avx2(cls, cur, (w, h), y, k, out) };
    } else {
        // Only this path needs the row's best distances in memory (made once per rayon task).
        best.resize(w, 0);
        pass_row_portable(cls, cur, (w, h), y, k, out, &mut best[..w]);
    }
}

/// [`pass_row`] offer direction by offer direction (`best` is scratch, `w` long).
#[inline(always)]
fn pass_row_portable(
    cls: &[u8],
    cur: &[u32],
    (w, h): (usize, usize),
    y: usize,
    k: usize,
    out: &mut [u32],
    best: &mut [i32],
) {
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
            offers(ncls, near, me, b, o, lo as i32, (dxi, nyi, yi));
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

/// [`pass_row`] in AVX-512, 16 pixels at a time through all their offers, in the same order, the
/// best so far kept in registers: the same comparisons on the same integers as [`offers`], so the
/// same points. Lanes whose neighbour lies outside the map are masked off, as the portable
/// loops leave them out.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn row_avx512(cls: &[u8], cur: &[u32], (w, h): (usize, usize), y: usize, k: usize, out: &mut [u32]) {
    use std::arch::x86_64::*;
    assert!(cls.len() >= w * h && cur.len() >= w * h && out.len() >= w && y < h && w < 1 << 15);
    let (yi, ki, wi) = (y as i32, k as i32, w as i32);
    let rows: [Option<usize>; 3] = [y.checked_sub(k), Some(y), Some(y + k).filter(|&r| r < h)];
    // (neighbour row if inside the map, column offset -k / 0 / +k as 0 / 1 / 2).
    let mut dirs = [(None, 1u8); 8];
    let mut t = 0;
    for (dy, &ny) in rows.iter().enumerate() {
        for dx in 0..3u8 {
            if !(dx == 1 && dy == 1) {
                dirs[t] = (ny, dx);
                t += 1;
            }
        }
    }
    // SAFETY: the caller checked the CPU; every load and store is masked to lanes whose pixel,
    // and whose neighbour, lies inside the map (asserted above to be inside the slices).
    unsafe {
        let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let own_row = _mm512_set1_epi32(yi << 16);
        let mut x0 = 0;
        while x0 < w {
            let m: __mmask16 = if w - x0 >= 16 { 0xFFFF } else { (1u16 << (w - x0)) - 1 };
            let xs = _mm512_add_epi32(_mm512_set1_epi32(x0 as i32), iota);
            let me_pos = _mm512_add_epi32(xs, own_row);
            let at = y * w + x0;
            let mut o = _mm512_maskz_loadu_epi32(m, cur.as_ptr().add(at).cast());
            let diff = _mm512_sub_epi16(o, me_pos);
            let mut b = _mm512_madd_epi16(diff, diff);
            let me = _mm_maskz_loadu_epi8(m, cls.as_ptr().add(at).cast());
            // Lanes with a neighbour k to the left / right inside the row.
            let left = _mm512_mask_cmpge_epi32_mask(m, xs, _mm512_set1_epi32(ki));
            let right =
                _mm512_mask_cmplt_epi32_mask(m, _mm512_add_epi32(xs, _mm512_set1_epi32(ki)), _mm512_set1_epi32(wi));
            // The 8 offers in their fixed order, unrolled, so that the chunks' chains overlap.
            for &(ny, dx) in &dirs {
                let (valid, dxi) = match (ny, dx) {
                    (None, _) => (0, 0),
                    (_, 0) => (left, -ki),
                    (_, 1) => (m, 0),
                    _ => (right, ki),
                };
                let ny = ny.unwrap_or(y);
                // The neighbour's index; masked-off lanes are never read, so the pointer may
                // point before the row.
                let n = (ny * w + x0) as isize + dxi as isize;
                let nc = _mm_maskz_loadu_epi8(valid, cls.as_ptr().wrapping_offset(n).cast());
                let nr = _mm512_maskz_loadu_epi32(valid, cur.as_ptr().wrapping_offset(n).cast());
                let other = _mm_mask_cmpneq_epi8_mask(valid, nc, me);
                let offer = _mm512_add_epi32(xs, _mm512_set1_epi32(((ny as i32) << 16) + dxi));
                let q = _mm512_mask_blend_epi32(other, nr, offer);
                let diff = _mm512_sub_epi16(q, me_pos);
                let d2 = _mm512_madd_epi16(diff, diff);
                let better = _mm512_mask_cmplt_epi32_mask(valid, d2, b);
                b = _mm512_mask_mov_epi32(b, better, d2);
                o = _mm512_mask_mov_epi32(o, better, q);
            }
            _mm512_mask_storeu_epi32(out.as_mut_ptr().add(x0).cast(), m, o);
            x0 += 16;
        }
    }
}

/// [`pass_row`] in AVX2, 8 pixels at a time through all their offers, as [`row_avx512`] does
/// (the portable loops, direction by direction through memory, took 7.4 ns a pixel and pass on
/// a Zen 2 host). AVX2 has no byte-masked loads: a chunk whose neighbours in one direction are
/// all inside the map loads them directly; the few chunks at a row's ends, partly outside,
/// copy their inside lanes through the stack. The same integers and comparisons, so the same
/// points.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn row_avx2(cls: &[u8], cur: &[u32], (w, h): (usize, usize), y: usize, k: usize, out: &mut [u32]) {
    use std::arch::x86_64::*;
    assert!(cls.len() >= w * h && cur.len() >= w * h && out.len() >= w && y < h && w < 1 << 15);
    let (yi, ki) = (y as i32, k as i32);
    let rows: [Option<usize>; 3] = [y.checked_sub(k), Some(y), Some(y + k).filter(|&r| r < h)];
    // (neighbour row, column offset -k / 0 / +k as 0 / 1 / 2), rows outside the map left out.
    let mut dirs = [(0usize, 1u8); 8];
    let mut t = 0;
    for (dy, &ny) in rows.iter().enumerate() {
        for dx in 0..3u8 {
            if let Some(ny) = ny.filter(|_| !(dx == 1 && dy == 1)) {
                dirs[t] = (ny, dx);
                t += 1;
            }
        }
    }
    let dirs = &dirs[..t];
    // Lanes `a..b` of one chunk whose lane 0 is at index `n` (which may lie before the map when
    // a > 0; lane a's may not): the classes (as u32) and points, the other lanes 0, through the
    // stack.
    let partial = |n: isize, a: usize, b: usize| -> ([u32; 8], [u32; 8]) {
        let (mut c, mut p) = ([0u32; 8], [0u32; 8]);
        for i in a..b {
            let k = (n + i as isize) as usize;
            (c[i], p[i]) = (cls[k] as u32, cur[k]);
        }
        (c, p)
    };
    // SAFETY: the caller checked the CPU; the direct loads read lanes whose pixel and neighbour
    // lie inside the map (asserted above to be inside the slices); the others go through
    // `partial`, which indexes the slices.
    unsafe {
        let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let own_row = _mm256_set1_epi32(yi << 16);
        // For chunks whose neighbours in each column direction are all inside the row or all
        // outside (all but a few at the row's ends), the directions that are inside, in their
        // order, with each one's index offset and offer constant made once per row: indexed by
        // (left inside) | (right inside) << 1.
        let mut whole = [[(0isize, _mm256_setzero_si256()); 8]; 4];
        let mut counts = [0usize; 4];
        for (sides, (list, count)) in whole.iter_mut().zip(&mut counts).enumerate() {
            for &(ny, dx) in dirs {
                let dxi = match dx {
                    0 if sides & 1 == 0 => continue,
                    2 if sides & 2 == 0 => continue,
                    0 => -ki,
                    1 => 0,
                    _ => ki,
                };
                let rel = (ny as isize - y as isize) * w as isize + dxi as isize;
                list[*count] = (rel, _mm256_set1_epi32(((ny as i32) << 16) + dxi));
                *count += 1;
            }
        }
        let mut x0 = 0;
        while x0 < w {
            let live = (w - x0).min(8);
            let xs = _mm256_add_epi32(_mm256_set1_epi32(x0 as i32), iota);
            let me_pos = _mm256_add_epi32(xs, own_row);
            let at = y * w + x0;
            let left = (x0 >= k, x0 + 8 <= k);
            let right = (x0 + 8 + k <= w, x0 + k >= w);
            if live == 8 && (left.0 || left.1) && (right.0 || right.1) {
                let sides = left.0 as usize | (right.0 as usize) << 1;
                let list = &whole[sides][..counts[sides]];
                let o = match list.len() {
                    8 => whole_chunk::<8>(cls, cur, at, xs, me_pos, list),
                    5 => whole_chunk::<5>(cls, cur, at, xs, me_pos, list),
                    3 => whole_chunk::<3>(cls, cur, at, xs, me_pos, list),
                    2 => whole_chunk::<2>(cls, cur, at, xs, me_pos, list),
                    1 => whole_chunk::<1>(cls, cur, at, xs, me_pos, list),
                    _ => whole_chunk::<0>(cls, cur, at, xs, me_pos, list),
                };
                _mm256_storeu_si256(out.as_mut_ptr().add(x0).cast(), o);
                x0 += 8;
                continue;
            }
            let (me, mut o) = if live == 8 {
                (
                    _mm256_cvtepu8_epi32(_mm_loadl_epi64(cls.as_ptr().add(at).cast())),
                    _mm256_loadu_si256(cur.as_ptr().add(at).cast()),
                )
            } else {
                let (c, p) = partial(at as isize, 0, live);
                (_mm256_loadu_si256(c.as_ptr().cast()), _mm256_loadu_si256(p.as_ptr().cast()))
            };
            let diff = _mm256_sub_epi16(o, me_pos);
            let mut b = _mm256_madd_epi16(diff, diff);
            for &(ny, dx) in dirs {
                // The lanes whose neighbour is inside the row: a..b.
                let (a, bnd, dxi) = match dx {
                    0 => (k.saturating_sub(x0).min(live), live, -ki),
                    1 => (0, live, 0),
                    _ => (0, (w.saturating_sub(x0 + k)).min(live), ki),
                };
                if a >= bnd {
                    continue;
                }
                // The neighbour of lane 0; lanes below `a` are never read.
                let n = (ny * w + x0) as isize + dxi as isize;
                let (nc, nr) = if a == 0 && bnd == 8 {
                    let n = n as usize;
                    (
                        _mm256_cvtepu8_epi32(_mm_loadl_epi64(cls.as_ptr().add(n).cast())),
                        _mm256_loadu_si256(cur.as_ptr().add(n).cast()),
                    )
                } else {
                    let (c, p) = partial(n, a, bnd);
                    (_mm256_loadu_si256(c.as_ptr().cast()), _mm256_loadu_si256(p.as_ptr().cast()))
                };
                let valid = _mm256_and_si256(
                    _mm256_cmpgt_epi32(_mm256_set1_epi32(bnd as i32), iota),
                    _mm256_cmpgt_epi32(iota, _mm256_set1_epi32(a as i32 - 1)),
                );
                let same = _mm256_cmpeq_epi32(nc, me);
                let offer = _mm256_add_epi32(xs, _mm256_set1_epi32(((ny as i32) << 16) + dxi));
                // The neighbour itself where its class differs, else its point.
                let q = _mm256_blendv_epi8(offer, nr, same);
                let diff = _mm256_sub_epi16(q, me_pos);
                let d2 = _mm256_madd_epi16(diff, diff);
                let better = _mm256_and_si256(valid, _mm256_cmpgt_epi32(b, d2));
                b = _mm256_blendv_epi8(b, d2, better);
                o = _mm256_blendv_epi8(o, q, better);
            }
            if live == 8 {
                _mm256_storeu_si256(out.as_mut_ptr().add(x0).cast(), o);
            } else {
                let mut p = [0u32; 8];
                _mm256_storeu_si256(p.as_mut_ptr().cast(), o);
                out[x0..x0 + live].copy_from_slice(&p[..live]);
            }
            x0 += 8;
        }
    }
}

/// One chunk of [`row_avx2`] (8 pixels from index `at`) whose `N` directions' neighbours
/// (index offsets and offer constants in `dirs`, in the fixed order) all lie inside the map: no
/// lane masks, and the best distance kept by a min (a strict improvement is the smaller value, a
/// tie leaves it unchanged), the point by the strict compare, as in [`offers`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn whole_chunk<const N: usize>(
    cls: &[u8],
    cur: &[u32],
    at: usize,
    xs: std::arch::x86_64::__m256i,
    me_pos: std::arch::x86_64::__m256i,
    dirs: &[(isize, std::arch::x86_64::__m256i)],
) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let dirs: &[(isize, __m256i); N] = dirs.try_into().expect("the chunk's direction count");
    // SAFETY: AVX2 is checked by the caller, which also checked that the 8 pixels from `at` and
    // each direction's 8 neighbours lie inside the map (the slices hold the whole map).
    unsafe {
        let me = _mm256_cvtepu8_epi32(_mm_loadl_epi64(cls.as_ptr().add(at).cast()));
        let mut o = _mm256_loadu_si256(cur.as_ptr().add(at).cast());
        let diff = _mm256_sub_epi16(o, me_pos);
        let mut b = _mm256_madd_epi16(diff, diff);
        for &(rel, offer) in dirs {
            let n = (at as isize + rel) as usize;
            let nc = _mm256_cvtepu8_epi32(_mm_loadl_epi64(cls.as_ptr().add(n).cast()));
            let nr = _mm256_loadu_si256(cur.as_ptr().add(n).cast());
            let same = _mm256_cmpeq_epi32(nc, me);
            let q = _mm256_blendv_epi8(_mm256_add_epi32(xs, offer), nr, same);
            let diff = _mm256_sub_epi16(q, me_pos);
            let d2 = _mm256_madd_epi16(diff, diff);
            let better = _mm256_cmpgt_epi32(b, d2);
            b = _mm256_min_epi32(b, d2);
            o = _mm256_blendv_epi8(o, q, better);
        }
        o
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn row_avx2(_: &[u8], _: &[u32], _: (usize, usize), _: usize, _: usize, _: &mut [u32]) {
    unreachable!("AVX2 is only selected on x86_64")
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn row_avx512(_: &[u8], _: &[u32], _: (usize, usize), _: usize, _: usize, _: &mut [u32]) {
    unreachable!("AVX-512 is only selected on x86_64")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn avx2_rows_equal_the_portable_ones() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 here: only the portable path runs");
            return;
        }
        // SAFETY: the CPU was checked above.
        rows_equal_the_portable_ones(|cls, cur, wh, y, k, out| unsafe { row_avx2(cls, cur, wh, y, k, out) });
    }

    #[test]
    fn avx512_rows_equal_the_portable_ones() {
        let cpu = std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vl");
        if !cpu {
            eprintln!("no AVX-512 BW/VL here: only the portable path runs");
            return;
        }
        // SAFETY: the CPU was checked above.
        rows_equal_the_portable_ones(|cls, cur, wh, y, k, out| unsafe { row_avx512(cls, cur, wh, y, k, out) });
    }

    /// A vector row (`row`) equals the portable one on random maps and states: classes, points
    /// (NONE among them, and many near the pixels, so that ties, which keep the earlier offer,
    /// are common), every step from 1 to past the map's size, rows at the top, middle and bottom,
    /// widths of every length mod 16. Integers throughout, so equal means bit for bit.
    fn rows_equal_the_portable_ones(row: impl Fn(&[u8], &[u32], (usize, usize), usize, usize, &mut [u32])) {
        let mut rnd = crate::test_rng::xorshift32(0x2545_f491);
        for round in 0..400 {
            let (w, h) = (1 + (rnd() % 70) as usize, 1 + (rnd() % 40) as usize);
            let cls: Vec<u8> = (0..w * h).map(|_| (rnd() % 2) as u8).collect();
            let cur: Vec<u32> = (0..w * h)
                .map(|i| {
                    let r = rnd();
                    let (x, y) = ((i % w) as i32, (i / w) as i32);
                    match r % 4 {
                        0 => pack(NONE, NONE),
                        1 | 2 => pack(x + (r >> 3 & 7) as i32 - 3, y + (r >> 6 & 7) as i32 - 3),
                        _ => pack((r >> 2) as i32 % w as i32, (r >> 16) as i32 % h as i32),
                    }
                })
                .collect();
            let k = 1 + (rnd() as usize % (2 * w.max(h)));
            for y in [0, h / 2, h - 1, (rnd() as usize) % h] {
                let (mut a, mut b) = (vec![0u32; w], vec![0u32; w]);
                pass_row_portable(&cls, &cur, (w, h), y, k, &mut a, &mut vec![0i32; w]);
                row(&cls, &cur, (w, h), y, k, &mut b);
                assert_eq!(a, b, "round {round}: {w}×{h}, row {y}, step {k}");
            }
        }
    }
}
