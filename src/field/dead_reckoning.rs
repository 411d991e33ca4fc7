//! Dead reckoning (Grevera 2004): a 3×3 chamfer-style sweep in which every pixel also carries its
//! nearest other-class pixel, and its distance is recomputed from that point (Euclidean), so errors
//! do not accumulate along paths. Inside a band, candidates farther than the band are refused,
//! which keeps changes local.
//!
//! Each pixel's step looks at its neighbours in a fixed order: the three in the row above (below,
//! going back), then the one beside it. The row's three taps are vectorised across the row; the
//! one beside it is a chain and runs in sequence, visiting only the pixels that can take from it
//! (flagged for the whole row at once). The incremental update re-runs exactly the steps
//! whose inputs changed (it keeps the state after the forward sweep, re-sweeps forward from the
//! edit while anything changes, then backward), so its result is the full sweep's, bit for bit,
//! without assuming anything about the metric. Each row's range is re-swept with the full sweep's
//! own vectorised taps and chain; only a change that runs past the range's end continues pixel
//! by pixel.

use multiversion::multiversion;

use super::signed_value;
use crate::terrain::{Rect, WallMap};

/// "No point": far away, and small enough that squared distances stay inside i32.
const NONE: i32 = -16384;
/// [`NONE`] for both coordinates, packed.
pub(super) const NONE_P: u32 = pack(NONE, NONE);
pub(super) const S2: f32 = std::f32::consts::SQRT_2;
/// Class of the padding ring: a pixel of neither class.
pub(super) const OUTSIDE: u8 = 2;

/// A point as one word: x in the low half, y in the high half, each as i16 (maps are at most
/// 8192 px across and [`NONE`] is -16384), so that a step moves one word instead of two.
#[inline(always)]
pub(super) const fn pack(x: i32, y: i32) -> u32 {
    (x as u32 & 0xFFFF) | ((y as u32) << 16)
}

#[inline(always)]
const fn unpack(p: u32) -> (i32, i32) {
    (((p << 16) as i32) >> 16, (p as i32) >> 16)
}

/// One plane of points and distances, padded by one pixel on every side.
#[derive(Default)]
struct Plane {
    p: Vec<u32>,
    d: Vec<f32>,
}

impl Plane {
    /// Sizes the plane for `n` cells. Only a new size resets it: the sweeps write every real
    /// cell (starting each row afresh), never the padding, which keeps "no point".
    fn fit(&mut self, n: usize) {
        if self.d.len() != n {
            self.reset(n);
        }
    }

    fn reset(&mut self, n: usize) {
        self.p.clear();
        self.p.resize(n, NONE_P);
        self.d.clear();
        self.d.resize(n, f32::INFINITY);
    }
}

/// The sweep state, kept between updates.
#[derive(Default)]
pub(crate) struct DrState {
    w: usize,
    h: usize,
    cutoff: f32,
    cls: Vec<u8>,
    fwd: Plane,
    fin: Plane,
    fwd_changed: Vec<(usize, usize)>,
    /// One row's state before an update re-sweeps it, to find what changed.
    old_d: Vec<f32>,
    old_p: Vec<u32>,
    /// One row's chain candidates (see [`row_chain`]).
    flags: Vec<u8>,
    /// The full sweeps' band buffers, with AVX2 and with AVX-512.
    #[cfg(target_arch = "x86_64")]
    wave: super::dr_wave_avx2::Wave,
    #[cfg(target_arch = "x86_64")]
    wave16: super::dr_wave_avx512::Wave,
    /// The sweeps to run instead of [`Sweeps::best`] (for tests and `bench field`; a wavefront
    /// only where its CPU features are present, else the row sweeps).
    pub(crate) force_sweeps: Option<Sweeps>,
}

/// How dead reckoning's full sweeps run: row by row, or as a wavefront of eight rows (AVX2) or
/// sixteen (AVX-512). The same steps, so the same bits; for `bench field`'s line that times
/// them against each other ([`super::FieldEngine::set_dr_sweeps`]).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Sweeps {
    Rows,
    Wave8,
    Wave16,
}

impl Sweeps {
    /// What the bench calls it.
    pub fn name(self) -> &'static str {
        match self {
            Sweeps::Rows => "row by row",
            Sweeps::Wave8 => "eight rows",
            Sweeps::Wave16 => "sixteen rows",
        }
    }

    /// Every form this CPU can run, the row sweeps first.
    pub fn available() -> Vec<Sweeps> {
        let mut v = vec![Sweeps::Rows];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                v.push(Sweeps::Wave8);
            }
            if avx512_present() {
                v.push(Sweeps::Wave16);
            }
        }
        v
    }

    /// The fastest this CPU runs. On a Zen 5 host (AVX-512), the three alternated in one
    /// process (three runs, the unbanded cave, fastest calls): 256² 159-161 µs as sixteen rows,
    /// 232-235 as eight, 193-197 row by row; 512² 571-578, 928-936 and 698-730. On an AVX2 host
    /// (Zen 2) the eight rows took 535 µs at 256² against 783-880 row by row.
    pub fn best() -> Sweeps {
        #[cfg(target_arch = "x86_64")]
        {
            if avx512_present() {
                return Sweeps::Wave16;
            }
            if avx2_kernels() {
                return Sweeps::Wave8;
            }
        }
        Sweeps::Rows
    }
}

/// The distance from pixel (x, y) to point (px, py), the same f32 operations everywhere (scalar
/// and vector), so that every path through the code gives the same bits.
#[inline(always)]
fn dist(x: i32, y: i32, p: u32) -> f32 {
    let (px, py) = unpack(p);
    let (dx, dy) = (x - px, y - py);
    ((dx * dx + dy * dy) as f32).sqrt()
}

/// The offer of neighbour `n` to a pixel of class `c`, in plane `p`: itself when it is of the
/// other class, else what it carries.
#[inline(always)]
fn offer(cls: &[u8], p: &Plane, c: u8, n: usize, nx: i32, ny: i32) -> (f32, u32) {
    if cls[n] ^ c == 1 { (0.0, pack(nx, ny)) } else { (p.d[n], p.p[n]) }
}

impl DrState {
    pub fn is_for(&self, w: usize, h: usize) -> bool {
        self.w == w && self.h == h && self.cls.len() == (w + 2) * (h + 2)
    }

    #[inline(always)]
    fn idx(&self, x: usize, y: usize) -> usize {
        (y + 1) * (self.w + 2) + x + 1
    }

    /// One forward step at (x, y), as the row sweep does it: the three taps above, then the left.
    fn forward_at(&self, x: usize, y: usize) -> (f32, u32) {
        let pw = (self.w + 2) as isize;
        let i = self.idx(x, y);
        let c = self.cls[i];
        let (xi, yi) = (x as i32, y as i32);
        let mut best = (f32::INFINITY, NONE_P);
        for (dx, dy, wt) in [(-1isize, -1isize, S2), (0, -1, 1.0), (1, -1, S2), (-1, 0, 1.0)] {
            let n = (i as isize + dy * pw + dx) as usize;
            let (nd, q) = offer(&self.cls, &self.fwd, c, n, xi + dx as i32, yi + dy as i32);
            if nd + wt < best.0 {
                let e = dist(xi, yi, q);
                if e <= self.cutoff {
                    best = (e, q);
                }
            }
        }
        best
    }

    /// One backward step at (x, y), from its forward state: the three taps below, then the right.
    fn backward_at(&self, x: usize, y: usize) -> (f32, u32) {
        let pw = (self.w + 2) as isize;
        let i = self.idx(x, y);
        let c = self.cls[i];
        let (xi, yi) = (x as i32, y as i32);
        let mut best = (self.fwd.d[i], self.fwd.p[i]);
        for (dx, dy, wt) in [(-1isize, 1isize, S2), (0, 1, 1.0), (1, 1, S2), (1, 0, 1.0)] {
            let n = (i as isize + dy * pw + dx) as usize;
            let (nd, q) = offer(&self.cls, &self.fin, c, n, xi + dx as i32, yi + dy as i32);
            if nd + wt < best.0 {
                let e = dist(xi, yi, q);
                if e <= self.cutoff {
                    best = (e, q);
                }
            }
        }
        best
    }

    fn store(plane: &mut Plane, i: usize, v: (f32, u32)) -> bool {
        let changed = plane.d[i].to_bits() != v.0.to_bits() || plane.p[i] != v.1;
        plane.d[i] = v.0;
        plane.p[i] = v.1;
        changed
    }

    /// Re-runs row `y`'s steps for pixels `lo..hi` of the forward (or backward) plane, as the full
    /// sweep does (the row's taps vectorised, then its chain), and returns the range of pixels
    /// whose state changed (first, last + 1).
    fn resweep(&mut self, y: usize, lo: usize, hi: usize, forward: bool) -> Option<(usize, usize)> {
        let (w, r) = (self.w, self.idx(0, y));
        let plane = if forward { &self.fwd } else { &self.fin };
        self.old_d.clear();
        self.old_d.extend_from_slice(&plane.d[r + lo..r + hi]);
        self.old_p.clear();
        self.old_p.extend_from_slice(&plane.p[r + lo..r + hi]);
        let planes = (&mut self.fwd, &mut self.fin);
        resweep_row(&self.cls, planes, w, y, (lo, hi), forward, self.cutoff);
        let plane = if forward { &self.fwd } else { &self.fin };
        let (d, p) = (&plane.d[r + lo..r + hi], &plane.p[r + lo..r + hi]);
        let same = |k: usize| d[k].to_bits() == self.old_d[k].to_bits() && p[k] == self.old_p[k];
        let first = (0..hi - lo).find(|&k| !same(k))?;
        let last = (0..hi - lo).rev().find(|&k| !same(k)).unwrap_or(first);
        Some((lo + first, lo + last + 1))
    }

    /// Full compute; leaves the state ready for [`DrState::update`].
    pub fn compute(&mut self, wall: &WallMap, band: Option<f32>, values: &mut [f32], sat: f32) {
        let (w, h) = (wall.width(), wall.height());
        self.w = w;
        self.h = h;
        // A candidate beyond the band (plus a pixel of slack for the sweep's detours) is refused.
        self.cutoff = band.map_or(f32::INFINITY, |r| r + 1.5);
        let pw = w + 2;
        let n = pw * (h + 2);
        if self.cls.len() != n {
            self.cls.clear();
            self.cls.resize(n, OUTSIDE);
        }
        for y in 0..h {
            for (o, &c) in self.cls[(y + 1) * pw + 1..(y + 1) * pw + 1 + w].iter_mut().zip(wall.row(y)) {
                *o = (c != 0) as u8;
            }
        }
        self.fwd.fit(n);
        self.fin.fit(n);
        self.fwd_changed.clear();
        self.fwd_changed.resize(h, (0, 0));
        if self.sweeps(values, sat) {
            return;
        }
        for y in 0..h {
            let r = (y + 1) * pw + 1;
            write_values(&self.cls[r..r + w], &self.fin.d[r..r + w], &mut values[y * w..(y + 1) * w], sat);
        }
    }

    /// The full forward and backward sweeps: as a wavefront of sixteen rows with AVX-512, of
    /// eight with AVX2, else row by row (the same steps, so the same bits; see [`Sweeps::best`]).
    /// True when the sweeps wrote `values` themselves (else they are the final plane's).
    fn sweeps(&mut self, values: &mut [f32], sat: f32) -> bool {
        let (w, h) = (self.w, self.h);
        let how = self.force_sweeps.unwrap_or_else(Sweeps::best);
        #[cfg(target_arch = "x86_64")]
        if how != Sweeps::Rows {
            let mut planes = super::dr_wave::Planes {
                cls: &self.cls,
                fwd: (&mut self.fwd.d, &mut self.fwd.p),
                fin: (&mut self.fin.d, &mut self.fin.p),
                w,
                h,
                cutoff: self.cutoff,
                // Only an update reads the forward plane, and only a banded field is updated.
                keep_forward: self.cutoff.is_finite(),
                values,
                sat,
            };
            if how == Sweeps::Wave16 && avx512_present() {
                // SAFETY: AVX-512 F and BW are present (tested just above).
                unsafe { super::dr_wave_avx512::sweeps(&mut self.wave16, &mut planes) };
                return !planes.keep_forward;
            }
            if how == Sweeps::Wave8 && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 is present (tested just above).
                unsafe { super::dr_wave_avx2::sweeps(&mut self.wave, &mut planes) };
                return !planes.keep_forward;
            }
        }
        sweep_forward(&self.cls, &mut self.fwd, w, h, self.cutoff, &mut self.flags);
        sweep_backward(&self.cls, &self.fwd, &mut self.fin, w, h, self.cutoff, &mut self.flags);
        false
    }

    /// Re-sweeps after the cells in `dirty` changed; returns the rectangle of rewritten values.
    pub fn update(&mut self, wall: &WallMap, dirty: Rect, values: &mut [f32], sat: f32) -> Rect {
        assert!(self.cutoff.is_finite(), "only a banded field keeps the forward plane an update reads");
        let (w, h) = (self.w, self.h);
        for y in dirty.y0..dirty.y1 {
            let i = self.idx(dirty.x0, y);
            for (o, &c) in self.cls[i..i + dirty.width()].iter_mut().zip(&wall.row(y)[dirty.x0..dirty.x1]) {
                *o = (c != 0) as u8;
            }
        }
        // A pixel's step reads its own class and its neighbours': one pixel around the edit.
        let seeds = dirty.expand(1, w, h);
        if seeds.is_empty() {
            return Rect::EMPTY;
        }
        let mut out = dirty;
        // Forward: rows from the edit down, while anything changes.
        let mut prev: Option<(usize, usize)> = None;
        let mut y = seeds.y0;
        while y < h {
            let (mut lo, mut hi) = (usize::MAX, 0);
            if y < seeds.y1 {
                lo = seeds.x0;
                hi = seeds.x1;
            }
            if let Some((a, b)) = prev {
                lo = lo.min(a.saturating_sub(1));
                hi = hi.max((b + 1).min(w));
            }
            // Whole chunks keep every pixel in the row taps' vector kernel; re-sweeping a pixel
            // whose inputs did not change gives back its own state (a step is a function of its
            // inputs), so a wider range changes nothing else.
            let (lo, hi) = if lo < hi { whole_chunks(lo, hi, w) } else { (lo, hi) };
            let mut changed = if lo < hi { self.resweep(y, lo, hi, true) } else { None };
            // A change at the range's end reaches the next pixel through the row's chain.
            let mut x = hi;
            while x < w && changed.is_some_and(|(_, b)| b == x) {
                let v = self.forward_at(x, y);
                let i = self.idx(x, y);
                if Self::store(&mut self.fwd, i, v) {
                    changed = changed.map(|(a, _)| (a, x + 1));
                }
                x += 1;
            }
            self.fwd_changed[y] = changed.unwrap_or((0, 0));
            prev = changed;
            y += 1;
            if y >= seeds.y1 && prev.is_none() {
                break;
            }
        }
        let fwd_end = y;
        // Backward: from the lowest row touched, up, while anything changes.
        let mut below: Option<(usize, usize)> = None;
        for y in (0..fwd_end.max(seeds.y1)).rev() {
            let (mut lo, mut hi) = (usize::MAX, 0);
            if y >= seeds.y0 && y < fwd_end {
                let (a, b) = self.fwd_changed[y];
                if a < b {
                    lo = a;
                    hi = b;
                }
            }
            if y >= seeds.y0 && y < seeds.y1 {
                lo = lo.min(seeds.x0);
                hi = hi.max(seeds.x1);
            }
            if let Some((a, b)) = below {
                lo = lo.min(a.saturating_sub(1));
                hi = hi.max((b + 1).min(w));
            }
            if lo >= hi {
                below = None;
                if y < seeds.y0 {
                    break;
                }
                continue;
            }
            // As forward: whole chunks for the row taps.
            let (lo, hi) = whole_chunks(lo, hi, w);
            let mut changed = self.resweep(y, lo, hi, false);
            let mut x = lo;
            while x > 0 && changed.is_some_and(|(a, _)| a == x) {
                x -= 1;
                let v = self.backward_at(x, y);
                let i = self.idx(x, y);
                if Self::store(&mut self.fin, i, v) {
                    changed = changed.map(|(_, b)| (x, b));
                }
            }
            if let Some((a, b)) = changed {
                out.include(a, y);
                out.include(b - 1, y);
            }
            below = changed;
            if y < seeds.y0 && below.is_none() {
                break;
            }
        }
        for y in out.y0..out.y1 {
            let r = self.idx(0, y);
            let (a, b) = (r + out.x0, r + out.x1);
            write_values(&self.cls[a..b], &self.fin.d[a..b], &mut values[y * w + out.x0..y * w + out.x1], sat);
        }
        out
    }
}

/// `lo..hi` widened to a whole number of the row taps' chunks of eight, inside `0..w`.
fn whole_chunks(lo: usize, hi: usize, w: usize) -> (usize, usize) {
    let n = (hi - lo).div_ceil(8) * 8;
    if lo + n <= w { (lo, lo + n) } else { (w.saturating_sub(n), w) }
}

/// One padded row (w + 2 entries) of a plane, borrowed.
struct Row<'a> {
    d: &'a [f32],
    p: &'a [u32],
}

struct RowMut<'a> {
    d: &'a mut [f32],
    p: &'a mut [u32],
}

/// Splits padded rows `cur` (mutable) and `adj` (shared) out of a plane.
#[inline(always)]
fn split_rows(p: &mut Plane, pw: usize, cur: usize, adj: usize) -> (RowMut<'_>, Row<'_>) {
    fn two<T>(v: &mut [T], pw: usize, cur: usize, adj: usize) -> (&mut [T], &[T]) {
        if adj < cur {
            let (head, tail) = v.split_at_mut(cur * pw);
            (&mut tail[..pw], &head[adj * pw..(adj + 1) * pw])
        } else {
            let (head, tail) = v.split_at_mut(adj * pw);
            (&mut head[cur * pw..(cur + 1) * pw], &tail[..pw])
        }
    }
    let (dm, ds) = two(&mut p.d, pw, cur, adj);
    let (pm, ps) = two(&mut p.p, pw, cur, adj);
    (RowMut { d: dm, p: pm }, Row { d: ds, p: ps })
}

/// Where a row's first tap finds the pixels' best so far.
#[derive(Clone, Copy)]
enum Start<'a> {
    /// "No point" (the forward sweep).
    Fresh,
    /// The same row of another plane (the backward sweep starts from the forward state).
    From(&'a Plane),
}

/// The three taps of map row `y` from the adjacent row (`dy` = -1 above, +1 below), vectorised
/// across the row: for each tap in order, a pixel takes the offer if it passes Grevera's test and
/// lies within the cutoff. The first tap reads the pixels' best from `start` instead of a filled
/// or copied row.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn row_taps(cls: &[u8], p: &mut Plane, w: usize, y: usize, dy: isize, cutoff: f32, start: Start<'_>) {
    row_taps_range(cls, p, w, y, dy, cutoff, start, (0, w), simd_taps(true));
}

/// [`row_taps`] for pixels `x0..x1` of the row only, through the vector chunks if `simd` (see
/// [`simd_taps`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn row_taps_range(
    cls: &[u8],
    p: &mut Plane,
    w: usize,
    y: usize,
    dy: isize,
    cutoff: f32,
    start: Start<'_>,
    (x0, x1): (usize, usize),
    simd: bool,
) {
    let pw = w + 2;
    let (cur, adj) = (y + 1, (y as isize + 1 + dy) as usize);
    let n = x1 - x0;
    let c = &cls[cur * pw + 1 + x0..cur * pw + 1 + x1];
    let cadj = &cls[adj * pw..(adj + 1) * pw];
    let (dst, src) = split_rows(p, pw, cur, adj);
    let (yi, ny) = (y as i32, y as i32 + dy as i32);
    let r = cur * pw + 1 + x0;
    let adj = (&cadj[x0..x0 + n + 2], &src.d[x0..x0 + n + 2], &src.p[x0..x0 + n + 2]);
    let init = match start {
        Start::Fresh => None,
        Start::From(q) => Some((&q.d[r..r + n], &q.p[r..r + n])),
    };
    let out = (&mut dst.d[1 + x0..1 + x1], &mut dst.p[1 + x0..1 + x1]);
    row_taps3(c, adj, init, out, (yi, ny, cutoff, x0 as i32), simd);
}

/// The three taps of a row's pixels `c` (x0.., row yi), each pixel's left, straight and right
/// neighbour in the adjacent row ny in that order, from `adj` (classes, distances, points of that
/// row from the left neighbour of the first pixel on: two more than the pixels); each pixel's
/// best so far starts at `init`, or at "no point". With `simd` (see [`simd_taps`]) the whole
/// chunks of eight go through [`super::dr_wave_avx2::taps3_chunks`], all three taps of a chunk in
/// registers, which skips the square roots of a tap that takes nothing; the rest (and every pixel
/// without `simd`), one lane each, a tap at a time. The same steps either way, so the same bits.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn row_taps3(
    c: &[u8],
    (cn, sd, sp): (&[u8], &[f32], &[u32]),
    init: Option<(&[f32], &[u32])>,
    (dd, dp): (&mut [f32], &mut [u32]),
    (yi, ny, cutoff, x0): (i32, i32, f32, i32),
    simd: bool,
) {
    let n = c.len();
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` only where AVX2 is present (`simd_taps`).
        done = unsafe {
            super::dr_wave_avx2::taps3_chunks(c, (cn, sd, sp), init, (&mut *dd, &mut *dp), (yi, ny, cutoff, x0))
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = simd;
    for (k, (dx, wt)) in [(-1i32, S2), (0, 1.0), (1, S2)].into_iter().enumerate() {
        let offer = (&cn[k..k + n], &sd[k..k + n], &sp[k..k + n]);
        let out = (&mut dd[..n], &mut dp[..n]);
        let tap = (dx, wt, yi, ny, cutoff, x0);
        match (k, init) {
            (0, None) => tap_lanes::<FRESH>(c, offer, (&[], &[]), out, tap, done),
            (0, Some(i)) => tap_lanes::<FROM>(c, offer, i, out, tap, done),
            _ => tap_lanes::<IN_PLACE>(c, offer, (&[], &[]), out, tap, done),
        }
    }
}

/// Whether the row taps take [`super::dr_wave_avx2::taps3_chunks`] (a chunk's best in
/// registers through its three taps, square roots skipped where no lane takes) rather than a tap
/// at a time over the row: wherever AVX2 is present for an update's short ranges, and for whole
/// rows (the row-by-row sweeps) only where AVX-512 is not. Alternated in one process on Zen 5
/// (AVX-512), the chunks against a tap at a time: a 16-px brush's update (band 16) 13.0 against
/// 16.9 µs; the row-by-row sweeps (on a busy host) of the 256² cave 328-329 against 327-329 µs
/// unbanded and 296-298 against 309-312 with band 16, but of the 512² cave 1720-1745 against
/// 1273-1350 unbanded and 1110-1306 against 927-1064 with band 16.
#[inline(always)]
fn simd_taps(whole_rows: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    return if whole_rows { avx2_kernels() } else { std::arch::is_x86_feature_detected!("avx2") };
    #[cfg(not(target_arch = "x86_64"))]
    return {
        let _ = whole_rows;
        false
    };
}

/// Whether the eight-row wavefront is the sweeps' form (`dr_wave_avx2`): where AVX2 is present
/// and AVX-512 is not (there the sixteen rows of `dr_wave_avx512` are faster, see
/// [`Sweeps::best`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn avx2_kernels() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && !std::arch::is_x86_feature_detected!("avx512f")
}

/// Whether the AVX-512 wavefront can run (`dr_wave_avx512`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn avx512_present() -> bool {
    std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw")
}

const IN_PLACE: u8 = 0;
const FRESH: u8 = 1;
const FROM: u8 = 2;

/// One tap over a row's pixels from `from` on, one lane each (the compiler vectorises the loop).
/// `MODE` says where each pixel's best so far is: in `out` itself, "no point", or `init`.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn tap_lanes<const MODE: u8>(
    c: &[u8],
    (cn, sd, sp): (&[u8], &[f32], &[u32]),
    (id, ip): (&[f32], &[u32]),
    (dd, dp): (&mut [f32], &mut [u32]),
    (dx, wt, yi, ny, cutoff, x0): (i32, f32, i32, i32, f32, i32),
    from: usize,
) {
    let w = c.len();
    let (cn, sd, sp) = (&cn[..w], &sd[..w], &sp[..w]);
    let (dd, dp) = (&mut dd[..w], &mut dp[..w]);
    let (id, ip) = if MODE == FROM { (&id[..w], &ip[..w]) } else { (id, ip) };
    for i in from..w {
        let (bd, bp) = match MODE {
            FRESH => (f32::INFINITY, NONE_P),
            FROM => (id[i], ip[i]),
            _ => (dd[i], dp[i]),
        };
        let xi = x0 + i as i32;
        let opp = (cn[i] ^ c[i]) == 1;
        let (nd, q) = if opp { (0.0, pack(xi + dx, ny)) } else { (sd[i], sp[i]) };
        let e = dist(xi, yi, q);
        let take = nd + wt < bd && e <= cutoff;
        dd[i] = if take { e } else { bd };
        dp[i] = if take { q } else { bp };
    }
}

/// One chain step: pixel `i` of row `yi` takes from its predecessor `j` (which offers distance
/// `nd`: 0 when it is of the other class, `opp`, and offers itself) when Grevera's test passes and
/// the point lies within the cutoff. The new distance when it took.
#[inline(always)]
fn take(
    d: &mut [f32],
    pp: &mut [u32],
    (i, j, yi): (usize, usize, i32),
    opp: bool,
    nd: f32,
    cutoff: f32,
) -> Option<f32> {
    if nd + 1.0 < d[i] {
        let q = if opp { pack(j as i32, yi) } else { pp[j] };
        let e = dist(i as i32, yi, q);
        if e <= cutoff {
            d[i] = e;
            pp[i] = q;
            return Some(e);
        }
    }
    None
}

/// Where a chain over pixels `x0..x1` of a row starts, in sweep order: the pixel before the
/// range (whose state is read, not changed; the sweep's first pixel has no neighbour before it,
/// padding offers nothing), and how many pixels follow it.
#[inline(always)]
fn chain_span(w: usize, forward: bool, (x0, x1): (usize, usize)) -> (usize, usize) {
    if forward {
        let first = x0.saturating_sub(1);
        (first, x1.saturating_sub(first + 1))
    } else {
        let first = x1.min(w - 1);
        (first, first.saturating_sub(x0))
    }
}

/// The tap beside each pixel (the previous pixel in sweep order), along a whole row. A pixel can
/// take only if its predecessor offers less than its own distance minus one; while the
/// predecessor has not taken anything itself, that is decided by the taps' results alone, so it is
/// flagged for the whole row at once (vectorised) and the chain visits only flagged pixels and the
/// ones right after a take (about a sixth of a cave's pixels take).
#[inline(always)]
fn row_chain(cls: &[u8], p: &mut Plane, w: usize, y: usize, forward: bool, cutoff: f32, flags: &mut Vec<u8>) {
    let (first, steps) = chain_span(w, forward, (0, w));
    if steps == 0 {
        return;
    }
    let r = (y + 1) * (w + 2) + 1;
    let yi = y as i32;
    let c = &cls[r..r + w];
    let (d, pp) = (&mut p.d[r..r + w], &mut p.p[r..r + w]);
    // Pixels a..b take part; flag k is pixel a + k's.
    let (a, b) = if forward { (first + 1, first + steps + 1) } else { (first - steps, first) };
    let n = b - a;
    flags.clear();
    flags.resize(n, 0);
    {
        let pj = if forward { a - 1 } else { a + 1 };
        let (cj, dj, ci, di) = (&c[pj..pj + n], &d[pj..pj + n], &c[a..b], &d[a..b]);
        for k in 0..n {
            let nd = if cj[k] ^ ci[k] == 1 { 0.0 } else { dj[k] };
            flags[k] = (nd + 1.0 < di[k]) as u8;
        }
    }
    // k counts pixels in sweep order.
    let mut k = 0;
    let mut took = false;
    while k < n {
        if !took {
            let next = if forward { next_flag(flags, k) } else { prev_flag(flags, n - 1 - k).map(|t| n - 1 - t) };
            let Some(next) = next else {
                break;
            };
            k = next;
        }
        let i = if forward { a + k } else { b - 1 - k };
        let j = if forward { i - 1 } else { i + 1 };
        let opp = c[j] ^ c[i] == 1;
        let nd = if opp { 0.0 } else { d[j] };
        took = take(d, pp, (i, j, yi), opp, nd, cutoff).is_some();
        k += 1;
    }
}

/// [`row_chain`] for pixels `x0..x1` of the row (an update's short ranges, where visiting every
/// pixel costs less than flagging them first): each takes from the pixel before it in sweep order
/// (before the range: as stored). The previous pixel's class and final distance stay in
/// registers; its point is read only when it is taken, so a step that takes nothing depends on
/// nothing stored by the step before. The same steps as [`row_chain`], so the same bits.
#[inline(always)]
fn row_chain_range(
    cls: &[u8],
    p: &mut Plane,
    w: usize,
    y: usize,
    (forward, cutoff): (bool, f32),
    range: (usize, usize),
) {
    let (first, steps) = chain_span(w, forward, range);
    let r = (y + 1) * (w + 2) + 1;
    let yi = y as i32;
    let c = &cls[r..r + w];
    let (d, pp) = (&mut p.d[r..r + w], &mut p.p[r..r + w]);
    let step: isize = if forward { 1 } else { -1 };
    let (mut prev_c, mut prev_d) = (c[first], d[first]);
    let mut j = first;
    for _ in 0..steps {
        let i = (j as isize + step) as usize;
        let ci = c[i];
        let opp = prev_c ^ ci == 1;
        let nd = if opp { 0.0 } else { prev_d };
        prev_d = take(d, pp, (i, j, yi), opp, nd, cutoff).unwrap_or(d[i]);
        prev_c = ci;
        j = i;
    }
}

/// The forward sweep over every row, each row started from "no point".
#[multiversion(targets = "simd")]
fn sweep_forward(cls: &[u8], fwd: &mut Plane, w: usize, h: usize, cutoff: f32, flags: &mut Vec<u8>) {
    for y in 0..h {
        row_taps(cls, fwd, w, y, -1, cutoff, Start::Fresh);
        row_chain(cls, fwd, w, y, true, cutoff, flags);
    }
}

/// The backward sweep, each row started from its forward state.
#[multiversion(targets = "simd")]
fn sweep_backward(cls: &[u8], fwd: &Plane, fin: &mut Plane, w: usize, h: usize, cutoff: f32, flags: &mut Vec<u8>) {
    for y in (0..h).rev() {
        row_taps(cls, fin, w, y, 1, cutoff, Start::From(fwd));
        row_chain(cls, fin, w, y, false, cutoff, flags);
    }
}

/// One row's re-sweep for an update: pixels `lo..hi` of row `y`, forward (taps above, chain to
/// the right, in `fwd`) or backward (from the forward state, taps below, chain to the left, in
/// `fin`): the same steps as the full sweeps, so the same bits.
#[multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments)]
fn resweep_row(
    cls: &[u8],
    (fwd, fin): (&mut Plane, &mut Plane),
    w: usize,
    y: usize,
    range: (usize, usize),
    forward: bool,
    cutoff: f32,
) {
    if forward {
        row_taps_range(cls, fwd, w, y, -1, cutoff, Start::Fresh, range, simd_taps(false));
        row_chain_range(cls, fwd, w, y, (true, cutoff), range);
    } else {
        row_taps_range(cls, fin, w, y, 1, cutoff, Start::From(&*fwd), range, simd_taps(false));
        row_chain_range(cls, fin, w, y, (false, cutoff), range);
    }
}

/// The first nonzero flag at or after `t`.
#[inline(always)]
fn next_flag(f: &[u8], mut t: usize) -> Option<usize> {
    while t + 8 <= f.len() {
        let mut w = [0u8; 8];
        w.copy_from_slice(&f[t..t + 8]);
        let w = u64::from_le_bytes(w);
        if w != 0 {
            return Some(t + w.trailing_zeros() as usize / 8);
        }
        t += 8;
    }
    (t..f.len()).find(|&k| f[k] != 0)
}

/// The last nonzero flag at or before `t`.
#[inline(always)]
fn prev_flag(f: &[u8], t: usize) -> Option<usize> {
    let mut end = t + 1;
    while end >= 8 {
        let mut w = [0u8; 8];
        w.copy_from_slice(&f[end - 8..end]);
        let w = u64::from_le_bytes(w);
        if w != 0 {
            return Some(end - 8 + (63 - w.leading_zeros() as usize) / 8);
        }
        end -= 8;
    }
    (0..end).rev().find(|&k| f[k] != 0)
}

/// Signed field values from one row's classes and final distances.
#[multiversion(targets = "simd")]
fn write_values(cls: &[u8], d: &[f32], values: &mut [f32], sat: f32) {
    for ((v, &c), &d) in values.iter_mut().zip(cls).zip(d) {
        *v = signed_value(c == 1, d, sat);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The word-at-a-time flag scans against a plain search, for every start on every length up
    /// to 40 and flag patterns from a fixed generator (sparse, dense, none, words of zeros).
    #[test]
    fn flag_scans_find_what_a_plain_search_finds() {
        let mut rnd = crate::test_rng::xorshift32(0x1234_5678);
        for len in 0..40 {
            for pattern in 0..12 {
                let f: Vec<u8> = (0..len).map(|_| (rnd() % 12 < pattern) as u8).collect();
                for t in 0..len {
                    assert_eq!(next_flag(&f, t), (t..len).find(|&k| f[k] != 0), "next {f:?} from {t}");
                    assert_eq!(prev_flag(&f, t), (0..=t).rev().find(|&k| f[k] != 0), "prev {f:?} from {t}");
                }
            }
        }
    }

    /// The AVX2 row taps against the portable lanes, bit for bit, from "no point" and from a
    /// given state: random rows of classes (padding included), points and their distances (some
    /// "no point"), lengths 0 to 40 (tails included), with and without a cut-off. Skipped where
    /// the AVX2 taps would not run. (The near-ties of real maps: an update takes these taps
    /// wherever AVX2 is present, and the incremental tests hold it to a full compute; without
    /// AVX-512 the wavefront test's row sweeps take them too.)
    #[test]
    fn the_avx2_row_taps_give_the_portable_ones() {
        if !simd_taps(false) {
            eprintln!("the AVX2 row taps do not run here");
            return;
        }
        let mut rnd = crate::test_rng::xorshift32(0x2468_ace1);
        for case in 0..400 {
            let n = case % 41;
            let mut row = |m: u32, n: usize| (0..n).map(|_| rnd() % m).collect::<Vec<u32>>();
            let c: Vec<u8> = row(2, n).iter().map(|&v| v as u8).collect();
            let cn: Vec<u8> = row(7, n + 2).iter().map(|&v| (v % 3) as u8).collect();
            let mut pts = |n: usize| -> Vec<u32> {
                row(1 << 12, n).iter().map(|&v| pack(v as i32 % 60 - 10, (v >> 6) as i32 % 60 - 10)).collect()
            };
            let (sp, ip, p0) = (pts(n + 2), pts(n), pts(n));
            let cutoff = if case % 2 == 0 { f32::INFINITY } else { 6.5 };
            let (x0, yi, ny) = (5, 17, 16 + 2 * (case as i32 % 2));
            // States as the sweeps leave them: each distance is its point's from its pixel, now
            // and then "no point".
            let state = |p: &[u32], at: (i32, i32), k: usize| -> Vec<f32> {
                p.iter()
                    .enumerate()
                    .map(
                        |(i, &q)| {
                            if (i + k).is_multiple_of(9) { f32::INFINITY } else { dist(at.0 + i as i32, at.1, q) }
                        },
                    )
                    .collect()
            };
            let (sd, id, d0) = (state(&sp, (x0 - 1, ny), 0), state(&ip, (x0, yi), 4), state(&p0, (x0, yi), 7));
            for init in [None, Some((&id[..], &ip[..]))] {
                let run = |simd: bool| {
                    let (mut d, mut p) = (d0.clone(), p0.clone());
                    row_taps3(&c, (&cn, &sd, &sp), init, (&mut d, &mut p), (yi, ny, cutoff, x0), simd);
                    (d.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), p)
                };
                assert_eq!(run(true), run(false), "case {case} n {n} from {}", init.is_some());
            }
        }
    }

    /// The full sweeps as each wavefront the CPU can run (eight rows with AVX2, sixteen with
    /// AVX-512) against the row sweeps, plane by plane and bit for bit: random maps of every
    /// density, sizes around the band heights and the lag of two pixels a row (1×1 up), a cave,
    /// with and without a band.
    #[test]
    fn the_wavefront_sweeps_give_the_row_sweeps_bits() {
        let mut rnd = crate::test_rng::xorshift32(0x0bad_cafe);
        let mut maps = vec![crate::terrain::cave::cave(256, 3).expect("cave")];
        for (w, h) in [(1, 1), (1, 9), (9, 1), (2, 2), (3, 17), (16, 8), (17, 15), (31, 24), (40, 33), (64, 7)] {
            for density in [0, 1, 5, 11, 12] {
                let cells = (0..w * h).map(|_| (rnd() % 12 < density) as u8).collect();
                maps.push(WallMap::from_cells(w, h, cells).expect("map"));
            }
        }
        let kinds: Vec<Sweeps> = Sweeps::available().into_iter().filter(|&k| k != Sweeps::Rows).collect();
        if kinds.is_empty() {
            eprintln!("no AVX2 here: only the row sweeps run");
        }
        for &kind in &kinds {
            let rows_a_band = if kind == Sweeps::Wave16 { 16 } else { 8 };
            for wall in &maps {
                for band in [None, Some(3.0), Some(16.0)] {
                    let n = wall.width() * wall.height();
                    let (mut va, mut vb) = (vec![0.0; n], vec![0.0; n]);
                    let mut wave = DrState { force_sweeps: Some(kind), ..Default::default() };
                    wave.compute(wall, band, &mut va, 99.0);
                    let mut rows = DrState { force_sweeps: Some(Sweeps::Rows), ..Default::default() };
                    rows.compute(wall, band, &mut vb, 99.0);
                    let what = format!("{kind:?}, {}×{} band {band:?}", wall.width(), wall.height());
                    // Without a band the wavefront keeps only each band's last forward row and
                    // first row of final points (all an unbanded field's sweeps read); an update,
                    // which needs a band, reads the rest.
                    let (w, h) = (wall.width(), wall.height());
                    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    // A plane's rows `kept`, points and distances, bit for bit.
                    let same_rows = |plane: &str, a: &Plane, b: &Plane, kept: &dyn Fn(usize) -> bool| {
                        for y in (0..h).filter(|&y| kept(y)) {
                            let r = (y + 1) * (w + 2) + 1..(y + 1) * (w + 2) + 1 + w;
                            assert_eq!(a.p[r.clone()], b.p[r.clone()], "{plane} points, row {y}, {what}");
                            assert_eq!(bits(&a.d[r.clone()]), bits(&b.d[r]), "{plane} distances, row {y}, {what}");
                        }
                    };
                    same_rows("forward", &wave.fwd, &rows.fwd, &|y| {
                        band.is_some() || (y + 1).is_multiple_of(rows_a_band) || y + 1 == h
                    });
                    // The final plane likewise: unbanded, the final distances go straight into
                    // the values, and the plane keeps each band's first row (what the band above
                    // reads).
                    same_rows("final", &wave.fin, &rows.fin, &|y| band.is_some() || y.is_multiple_of(rows_a_band));
                    assert_eq!(bits(&va), bits(&vb), "values, {what}");
                }
            }
        }
    }

    #[test]
    fn a_packed_point_unpacks_to_itself() {
        for (x, y) in [(0, 0), (-1, -1), (8191, 8191), (NONE, NONE), (8192, -1), (-16384, 8193)] {
            assert_eq!(unpack(pack(x, y)), (x, y));
        }
    }
}
