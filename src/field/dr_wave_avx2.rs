//! Dead reckoning's two full sweeps with AVX2 as a wavefront: eight rows at a time, one per lane,
//! each lane two pixels behind the lane above it (ahead of it, going back), so that at every step
//! the eight pixels' neighbours are all done: the three in the row before are the lane before's
//! last three results, the one beside is the lane's own last. A step is then the pixel's whole
//! dead-reckoning step (the three taps and the one beside, in the row sweeps' order and with their
//! operations), for eight pixels in registers, with no serial chain through memory. The same steps
//! on the same inputs as `dead_reckoning`'s row sweeps, so the same bits (a unit test there holds
//! them to it). Reads the classes, writes the forward and the final planes; the band buffers are
//! its own. Also the row sweeps' three taps ([`taps3_chunks`]), eight pixels of a row at a time,
//! with the same step. Only called after `is_x86_feature_detected!("avx2")`.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::dead_reckoning::{NONE_P, OUTSIDE, S2};
use super::signed_value;

/// Rows a band sweeps at once (a lane each), and the lag of each lane behind the one before.
const L: usize = 8;
const LAG: usize = 2;

/// The sweeps' buffers, in skewed order: entry `t · L + r` of a band holds pixel (t - LAG · r) of
/// the band's row r, so that step t's eight pixels are one vector. The classes and the forward
/// points are kept for the whole map (the backward sweep starts from them, bottom band first);
/// the distances and the backward sweep's points for one band only, since what reads them (the
/// planes' rows) runs right after the band's sweep. A step's distance is a function of its pixel
/// and its point (see [`distance_of`]), so the backward sweep recomputes the forward distances
/// instead of reading them: at 512² the whole-map buffers then hold 8 bytes a pixel, not 16.
/// The distances are kept as their bits, so that one transpose serves them and the points.
#[derive(Default)]
pub(super) struct Wave {
    cls: Vec<u32>,
    p: Vec<u32>,
    /// One band's distances (the forward sweep's, then the backward's).
    d: Vec<u32>,
    /// One band's final points (the backward sweep's).
    bp: Vec<u32>,
    /// What the adjacent row feeds the end lane at each step (see [`Wave::sweep`]), from two
    /// steps before the first on: (distance, point, class).
    feed: Vec<(f32, u32, i32)>,
    /// A band's rows, row-major, each [`MARGIN`] entries of padding before its pixels and more
    /// after: what the skewed buffers are made from and unmade into.
    rows: Vec<u32>,
}

/// Entries before a band row's first pixel in [`Wave::rows`] (at least the lag of the last lane).
const MARGIN: usize = 16;

/// Transposes an 8×8 block of u32 held in 8 registers (row i → register i).
#[inline]
#[target_feature(enable = "avx2")]
fn transpose8(r: &mut [__m256i; L]) {
    // 32-bit interleaves of row pairs, then 64-bit interleaves of those pairs' results: 4×4
    // transposes inside each 128-bit lane; one round of 128-bit lane swaps assembles them.
    let mut t = [_mm256_setzero_si256(); L];
    for m in 0..4 {
        t[2 * m] = _mm256_unpacklo_epi32(r[2 * m], r[2 * m + 1]);
        t[2 * m + 1] = _mm256_unpackhi_epi32(r[2 * m], r[2 * m + 1]);
    }
    let mut u = [_mm256_setzero_si256(); L];
    for (m, (x, y)) in [(0, 2), (1, 3), (4, 6), (5, 7)].into_iter().enumerate() {
        u[2 * m] = _mm256_unpacklo_epi64(t[x], t[y]);
        u[2 * m + 1] = _mm256_unpackhi_epi64(t[x], t[y]);
    }
    for k in 0..4 {
        r[k] = _mm256_permute2x128_si256::<0x20>(u[k], u[k + 4]);
        r[k + 4] = _mm256_permute2x128_si256::<0x31>(u[k], u[k + 4]);
    }
}

/// Skewed entries from a band's rows (`rw` apart): eight steps at a time, the eight rows' runs of
/// eight pixels (row r's from pixel t0 - LAG · r) transposed into the eight steps' vectors.
#[target_feature(enable = "avx2")]
fn skew(rows: &[u32], rw: usize, out: &mut [u32]) {
    for t0 in (0..out.len() / L).step_by(L) {
        let mut v = [_mm256_setzero_si256(); L];
        for (r, v) in v.iter_mut().enumerate() {
            let i = r * rw + MARGIN + t0 - LAG * r;
            let s = &rows[i..i + L];
            // SAFETY: `s` holds the eight entries read.
            *v = unsafe { _mm256_loadu_si256(s.as_ptr().cast()) };
        }
        transpose8(&mut v);
        for (k, v) in v.iter().enumerate() {
            let o = &mut out[(t0 + k) * L..(t0 + k + 1) * L];
            // SAFETY: `o` holds the eight entries written.
            unsafe { _mm256_storeu_si256(o.as_mut_ptr().cast(), *v) };
        }
    }
}

/// [`skew`] undone: the skewed entries back into a band's rows.
#[target_feature(enable = "avx2")]
fn unskew(src: &[u32], rows: &mut [u32], rw: usize) {
    for t0 in (0..src.len() / L).step_by(L) {
        let mut v = [_mm256_setzero_si256(); L];
        for (k, v) in v.iter_mut().enumerate() {
            let s = &src[(t0 + k) * L..(t0 + k + 1) * L];
            // SAFETY: `s` holds the eight entries read.
            *v = unsafe { _mm256_loadu_si256(s.as_ptr().cast()) };
        }
        transpose8(&mut v);
        for (r, v) in v.iter().enumerate() {
            let i = r * rw + MARGIN + t0 - LAG * r;
            let o = &mut rows[i..i + L];
            // SAFETY: `o` holds the eight entries written.
            unsafe { _mm256_storeu_si256(o.as_mut_ptr().cast(), *v) };
        }
    }
}

/// What the sweeps read and write: the padded class plane and the forward and final planes (each
/// `(w + 2) × (h + 2)`, the padding holding "no point" and never written), the map's size and the
/// band's cut-off. Without `keep_forward` only each band's last row of the forward plane and
/// first row of the final plane are written (what the next band reads), and the final distances
/// go straight into the values: that spares three transposes in four, and the final plane's
/// round trip, where nothing reads the planes after the sweeps (only an update does, and only a
/// banded field is updated).
pub(super) struct Planes<'a> {
    pub cls: &'a [u8],
    pub fwd: (&'a mut [f32], &'a mut [u32]),
    pub fin: (&'a mut [f32], &'a mut [u32]),
    pub w: usize,
    pub h: usize,
    pub cutoff: f32,
    pub keep_forward: bool,
    /// The field's values (row-major, the map's size) and saturation: without `keep_forward`
    /// the final distances go straight into them, with it into the final plane.
    pub values: &'a mut [f32],
    pub sat: f32,
}

/// What a neighbour offers a step: its (distance, point, class), eight lanes.
#[derive(Clone, Copy)]
struct Offer {
    d: __m256,
    p: __m256i,
    c: __m256i,
}

/// Lane r takes lane r - 1's value, lane 0 takes `first`.
#[inline]
#[target_feature(enable = "avx2")]
fn shift_up(v: __m256i, first: i32) -> __m256i {
    let rot = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(7, 0, 1, 2, 3, 4, 5, 6));
    _mm256_blend_epi32::<1>(rot, _mm256_set1_epi32(first))
}

/// Lane r takes lane r + 1's value, lane 7 takes `last`.
#[inline]
#[target_feature(enable = "avx2")]
fn shift_down(v: __m256i, last: i32) -> __m256i {
    let rot = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(1, 2, 3, 4, 5, 6, 7, 0));
    _mm256_blend_epi32::<0x80>(rot, _mm256_set1_epi32(last))
}

impl Offer {
    /// This offer moved one lane along the band (lane r takes lane r - 1's when `up`, lane
    /// r + 1's otherwise), the freed end lane taking (d, p, c).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn shifted(&self, (d, p, c): (f32, u32, i32), up: bool) -> Offer {
        let sh = |v: __m256i, x: i32| if up { shift_up(v, x) } else { shift_down(v, x) };
        Offer {
            d: _mm256_castsi256_ps(sh(_mm256_castps_si256(self.d), d.to_bits() as i32)),
            p: sh(self.p, p as i32),
            c: sh(self.c, c),
        }
    }
}

/// The padding's (distance, point, class), as a neighbour outside the map offers it.
#[inline]
#[target_feature(enable = "avx2")]
fn padding() -> Offer {
    Offer {
        d: _mm256_set1_ps(f32::INFINITY),
        p: _mm256_set1_epi32(NONE_P as i32),
        c: _mm256_set1_epi32(OUTSIDE as i32),
    }
}

/// The dead-reckoning test and take of one candidate for eight pixels `xy` (packed as points are)
/// of classes `c`, best so far (bd, bp): `dist` and the test as `dead_reckoning::offer`,
/// `row_taps3` and `take` do them. `me` is the neighbour's own point (what it offers when it is
/// of the other class), `wt` its weight. `CUT`: test the cut-off (a full field's is infinite,
/// which every distance passes).
#[inline]
#[target_feature(enable = "avx2")]
fn consider<const CUT: bool>(
    (bd, bp): (&mut __m256, &mut __m256i),
    o: &Offer,
    (xy, c): (__m256i, __m256i),
    (me, wt): (__m256i, f32),
    cutoff: __m256,
) {
    let opp = _mm256_cmpeq_epi32(_mm256_xor_si256(o.c, c), _mm256_set1_epi32(1));
    // The neighbour itself, when it is of the other class, at distance 0.
    let nd = _mm256_andnot_ps(_mm256_castsi256_ps(opp), o.d);
    let q = _mm256_blendv_epi8(o.p, me, opp);
    let test = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_add_ps(nd, _mm256_set1_ps(wt)), *bd);
    // No lane passes: nothing can change, and the square root (the step's costliest part, four
    // a step) is skipped. Which taps pass repeats from step to step (the same tap's outcome
    // matched the step before's nine times in ten, on the cave), so the branch predicts well.
    if _mm256_movemask_ps(test) == 0 {
        return;
    }
    // dx² + dy² on the packed points, as two 16-bit differences and one multiply-add: the
    // square root's input sooner than by unpacking (a chain through it bounds the wavefront's
    // step). The same integer as `dist`'s wherever a take can use it: a taken point lies in the
    // map (at most `MAX_SIDE` across), so each difference fits an i16, and the sum is below 2³¹.
    let diff = _mm256_sub_epi16(xy, q);
    let sq = _mm256_madd_epi16(diff, diff);
    let e = _mm256_sqrt_ps(_mm256_cvtepi32_ps(sq));
    let take = if CUT { _mm256_and_ps(test, _mm256_cmp_ps::<_CMP_LE_OQ>(e, cutoff)) } else { test };
    *bd = _mm256_blendv_ps(*bd, e, take);
    *bp = _mm256_blendv_epi8(*bp, q, _mm256_castps_si256(take));
}

/// The distance a step keeps for pixels `xy` with points `p`: "no point" is infinitely far, any
/// other point at the distance [`consider`] gives it when it takes it (the same operations, so the
/// same bits). A step changes its distance only with its point, and only as `consider` takes one,
/// so this is every step's distance.
#[inline]
#[target_feature(enable = "avx2")]
fn distance_of(xy: __m256i, p: __m256i) -> __m256 {
    let diff = _mm256_sub_epi16(xy, p);
    let e = _mm256_sqrt_ps(_mm256_cvtepi32_ps(_mm256_madd_epi16(diff, diff)));
    let none = _mm256_cmpeq_epi32(p, _mm256_set1_epi32(NONE_P as i32));
    _mm256_blendv_ps(e, _mm256_set1_ps(f32::INFINITY), _mm256_castsi256_ps(none))
}

/// The packed points of the pixels at columns `x` with packed row part `row` (`pack`'s layout: x
/// in the low half).
#[inline]
#[target_feature(enable = "avx2")]
fn packed(x: __m256i, row: __m256i) -> __m256i {
    _mm256_or_si256(_mm256_and_si256(x, _mm256_set1_epi32(0xFFFF)), row)
}

/// The packed points of the pixels at x - 1, x and x + 1 with packed row part `row`.
#[inline]
#[target_feature(enable = "avx2")]
fn points(x: __m256i, row: __m256i) -> [__m256i; 3] {
    let at = |dx: i32| packed(_mm256_add_epi32(x, _mm256_set1_epi32(dx)), row);
    [at(-1), at(0), at(1)]
}

impl Wave {
    /// Both sweeps over the whole map: forward band by band from the top, then backward from
    /// the bottom.
    #[target_feature(enable = "avx2")]
    pub(super) fn sweeps(&mut self, pl: &mut Planes<'_>) {
        // Whole blocks of eight steps; the steps past the last are never read. Every band's
        // classes and forward state stay for its backward sweep, which works on them in place.
        let steps = (pl.w + LAG * (L - 1)).div_ceil(L) * L;
        let band = steps * L;
        let n = pl.h.div_ceil(L) * band;
        for v in [&mut self.cls, &mut self.p] {
            v.resize(n, 0);
        }
        for v in [&mut self.d, &mut self.bp] {
            v.resize(band, 0);
        }
        for (b, y0) in (0..pl.h).step_by(L).enumerate() {
            let at = b * band..(b + 1) * band;
            self.skew_classes(pl, y0, at.clone());
            if pl.cutoff.is_finite() {
                self.sweep::<true, true>(pl, y0, at.start);
            } else {
                self.sweep::<true, false>(pl, y0, at.start);
            }
            if pl.keep_forward {
                self.unskew_rows(pl, y0, at, true, true);
            } else {
                self.edge_row(pl, y0, at.start, true);
            }
        }
        for (b, y0) in (0..pl.h).step_by(L).enumerate().rev() {
            let at = b * band..(b + 1) * band;
            if pl.cutoff.is_finite() {
                self.sweep::<false, true>(pl, y0, at.start);
            } else {
                self.sweep::<false, false>(pl, y0, at.start);
            }
            // The final distances make the field; its points only the band above reads (its
            // first row), and an update.
            self.unskew_rows(pl, y0, at.clone(), false, pl.keep_forward);
            if !pl.keep_forward {
                self.edge_row(pl, y0, at.start, false);
            }
        }
    }

    /// A band's distances (its own buffer, one band long) and points, forward (the whole map's
    /// buffer, from entry `o`) or backward (the band's own).
    fn results(&self, o: usize, forward: bool) -> (&[u32], &[u32]) {
        (&self.d, if forward { &self.p[o..] } else { &self.bp })
    }

    /// The width of a band's row in [`Wave::rows`] (pixel 0 at [`MARGIN`]).
    fn row_width(w: usize) -> usize {
        // The last block of steps reads up to pixel w + LAG · (L - 1) + L - 1 of lane 0.
        MARGIN + w + LAG * (L - 1) + 2 * L
    }

    /// The band's classes (the padding's class where a lane has no pixel: before or after its
    /// row, or below the map) in skewed order, into entries `at`.
    #[target_feature(enable = "avx2")]
    fn skew_classes(&mut self, pl: &Planes<'_>, y0: usize, at: std::ops::Range<usize>) {
        let (w, pw, rw) = (pl.w, pl.w + 2, Self::row_width(pl.w));
        self.rows.clear();
        self.rows.resize(L * rw, OUTSIDE as u32);
        for r in 0..L.min(pl.h - y0) {
            let j = y0 + r + 1;
            let o = &mut self.rows[r * rw + MARGIN..r * rw + MARGIN + w];
            for (o, &c) in o.iter_mut().zip(&pl.cls[j * pw + 1..j * pw + 1 + w]) {
                *o = c as u32;
            }
        }
        skew(&self.rows, rw, &mut self.cls[at]);
    }

    /// The band's results (skewed, from entry `o` on) for the row the next band's sweep reads:
    /// forward its last row, into the forward plane, backward its first, into the final plane.
    fn edge_row(&self, pl: &mut Planes<'_>, y0: usize, o: usize, forward: bool) {
        let (w, pw) = (pl.w, pl.w + 2);
        let r = if forward { L.min(pl.h - y0) - 1 } else { 0 };
        let j = (y0 + r + 1) * pw + 1;
        let plane = if forward { &mut pl.fwd } else { &mut pl.fin };
        let (d, p) = (&mut plane.0[j..j + w], &mut plane.1[j..j + w]);
        // Pixel x of lane r is step x + LAG · r's entry r.
        let (sd, sp) = self.results(o, forward);
        let (sd, sp) = (&sd[LAG * r * L + r..], &sp[LAG * r * L + r..]);
        for (x, (d, p)) in d.iter_mut().zip(p.iter_mut()).enumerate() {
            *d = f32::from_bits(sd[x * L]);
            *p = sp[x * L];
        }
    }

    /// The band's results (skewed) into its rows of the forward (or the final) plane: the
    /// distances, and the points with `points`.
    #[target_feature(enable = "avx2")]
    fn unskew_rows(&mut self, pl: &mut Planes<'_>, y0: usize, at: std::ops::Range<usize>, forward: bool, points: bool) {
        let (w, pw, rw) = (pl.w, pl.w + 2, Self::row_width(pl.w));
        let (d, p) = if forward { (&mut *pl.fwd.0, &mut *pl.fwd.1) } else { (&mut *pl.fin.0, &mut *pl.fin.1) };
        self.rows.resize(L * rw, 0);
        unskew(&self.d, &mut self.rows, rw);
        // Unbanded, nothing reads the final plane's distances but the values (and the next
        // band up its first row, which `edge_row` writes): they go straight into the values.
        let fused = !forward && !pl.keep_forward;
        for r in 0..L.min(pl.h - y0) {
            let j = y0 + r + 1;
            let src = &self.rows[r * rw + MARGIN..r * rw + MARGIN + w];
            if fused {
                let y = y0 + r;
                let cls = &pl.cls[j * pw + 1..j * pw + 1 + w];
                for ((v, &b), &c) in pl.values[y * w..(y + 1) * w].iter_mut().zip(src).zip(cls) {
                    *v = signed_value(c == 1, f32::from_bits(b), pl.sat);
                }
                continue;
            }
            for (o, &b) in d[j * pw + 1..j * pw + 1 + w].iter_mut().zip(src) {
                *o = f32::from_bits(b);
            }
        }
        if !points {
            return;
        }
        let src = if forward { &self.p[at] } else { &self.bp[..] };
        unskew(src, &mut self.rows, rw);
        for r in 0..L.min(pl.h - y0) {
            let j = y0 + r + 1;
            p[j * pw + 1..j * pw + 1 + w].copy_from_slice(&self.rows[r * rw + MARGIN..r * rw + MARGIN + w]);
        }
    }

    /// One band's sweep, rows `y0..y0 + L` (entries from `o` on). Forward: each pixel from the
    /// three above (left to right), then the one to its left; lane 0's row above is the forward
    /// plane's row `y0 - 1` (the padding for the first band). Backward, steps from the right and
    /// from the forward state (the entries hold it, and get the final one): each pixel from the
    /// three below (left to right), then the one to its right; lane 7's row below is the final
    /// plane's row `y0 + L` (the padding below the map). `CUT`: the band's cut-off is finite.
    #[target_feature(enable = "avx2")]
    fn sweep<const FORWARD: bool, const CUT: bool>(&mut self, pl: &Planes<'_>, y0: usize, o: usize) {
        let (w, h, pw) = (pl.w, pl.h, pl.w + 2);
        let steps = w + LAG * (L - 1);
        assert!(self.cls.len() >= o + steps * L && self.p.len() >= o + steps * L);
        assert!(self.d.len() >= steps * L && self.bp.len() >= steps * L);
        let (ad, ap) = if FORWARD { (&*pl.fwd.0, &*pl.fwd.1) } else { (&*pl.fin.0, &*pl.fin.1) };
        // The end lane's neighbour in the adjacent row at step t: lane 0's up-right (pixel
        // t + 1), lane 7's down-left (pixel t - LAG · 7 - 1); the padding off the row or the map.
        let adjacent = if FORWARD { Some(y0) } else { (y0 + L < h).then_some(y0 + L + 1) };
        let feed = |t: isize| -> (f32, u32, i32) {
            let x = if FORWARD { t + 1 } else { t - (LAG * (L - 1)) as isize - 1 };
            match adjacent {
                Some(j) if x >= -1 && x <= w as isize => {
                    let i = ((j * pw) as isize + 1 + x) as usize;
                    (ad[i], ap[i], pl.cls[i] as i32)
                }
                _ => (f32::INFINITY, NONE_P, OUTSIDE as i32),
            }
        };
        // The step k steps before step t, in sweep order.
        let before = |t: isize, k: isize| if FORWARD { t - k } else { t + k };
        let pad = padding();
        let lanes = _mm256_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14);
        let y = _mm256_add_epi32(_mm256_set1_epi32(y0 as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
        let dy = if FORWARD { -1 } else { 1 };
        let row = _mm256_slli_epi32::<16>(y);
        let cutoff = _mm256_set1_ps(pl.cutoff);
        // The step before's results (the pixels beside), and the adjacent row's offers the two
        // steps before shifted in (this step's, in sweep order, one and two pixels back).
        let first = if FORWARD { 0 } else { steps as isize - 1 };
        let mut last = pad;
        let mut back2 = pad.shifted(feed(before(first, 2)), FORWARD);
        let mut back1 = pad.shifted(feed(before(first, 1)), FORWARD);
        // The feed for every step, made before the loop so that a step reads it without the
        // feed's tests (measured 3-5 % faster, alternated in one process): entry t + 2 is step
        // t's (t from -2 to steps + 1, both directions' two steps before the first included).
        self.feed.clear();
        self.feed.extend((-2..steps as isize + 2).map(feed));
        // The packed points move one pixel a step: their x halves step by one (as i16, which is
        // how `packed` keeps them), and the adjacent row's differ from the own row's in y alone.
        let (plus1, minus1) = (_mm256_set1_epi32(1), _mm256_set1_epi32(0xFFFF));
        let to_adjacent = _mm256_set1_epi32(dy << 16);
        let mut xy = packed(_mm256_sub_epi32(_mm256_set1_epi32(first as i32), lanes), row);
        for i in 0..steps {
            let t = if FORWARD { i } else { steps - 1 - i };
            let k = o + t * L;
            // SAFETY: t < steps, and the buffers hold o + steps · L entries (asserted above).
            let c = unsafe { _mm256_loadu_si256(self.cls.as_ptr().add(k).cast()) };
            // Forward starts from "no point", backward from the forward state: its points, and
            // the distances they give.
            let (mut bd, mut bp) = if FORWARD {
                (pad.d, pad.p)
            } else {
                // SAFETY: as above.
                let p = unsafe { _mm256_loadu_si256(self.p.as_ptr().add(k).cast()) };
                (distance_of(xy, p), p)
            };
            // SAFETY: t + 2 < steps + 4, the feed's length.
            let cur = last.shifted(unsafe { *self.feed.as_ptr().add(t + 2) }, FORWARD);
            let px = (xy, c);
            // The adjacent row's three, left to right, then the one beside.
            let straight = _mm256_add_epi32(xy, to_adjacent);
            let at = [_mm256_add_epi16(straight, minus1), straight, _mm256_add_epi16(straight, plus1)];
            let taps = if FORWARD { [&back2, &back1, &cur] } else { [&cur, &back1, &back2] };
            for ((tap, at), wt) in taps.into_iter().zip(at).zip([S2, 1.0, S2]) {
                consider::<CUT>((&mut bd, &mut bp), tap, px, (at, wt), cutoff);
            }
            let beside = _mm256_add_epi16(xy, if FORWARD { minus1 } else { plus1 });
            consider::<CUT>((&mut bd, &mut bp), &last, px, (beside, 1.0), cutoff);
            // A lane without a pixel offers what the padding offers.
            let none = _mm256_cmpeq_epi32(c, pad.c);
            bd = _mm256_blendv_ps(bd, pad.d, _mm256_castsi256_ps(none));
            bp = _mm256_blendv_epi8(bp, pad.p, none);
            // SAFETY: as the loads above (the band's own buffers hold steps · L entries).
            unsafe {
                _mm256_storeu_si256(self.d.as_mut_ptr().add(t * L).cast(), _mm256_castps_si256(bd));
                let dp = if FORWARD { self.p.as_mut_ptr().add(k) } else { self.bp.as_mut_ptr().add(t * L) };
                _mm256_storeu_si256(dp.cast(), bp);
            }
            last = Offer { d: bd, p: bp, c };
            back2 = back1;
            back1 = cur;
            xy = _mm256_add_epi16(xy, if FORWARD { plus1 } else { minus1 });
        }
    }
}

/// `dead_reckoning::row_taps3` over the row's whole chunks of eight pixels: each pixel (x0 + i,
/// yi) of class `c[i]` considers its three neighbours in row ny (left, straight, right, weights
/// √2, 1, √2, in that order; entry i + k of `cn`, `sd`, `sp` for the k-th, which start at the left
/// neighbour of the first pixel and hold two entries more than the row; each neighbour itself
/// when of the other class) by the wavefront's step ([`consider`]: the same operations, so the same
/// bits), which skips the square roots of a tap where no pixel's test passes. Each pixel's best
/// so far starts at `init` (distances, points), or at "no point" without it. A chunk's best stays
/// in registers through its three taps (run a tap at a time over the row, each loading and
/// storing it, a 16-px brush's update took 28.4 µs against 23.0). Returns how many pixels it did
/// (the rest are the caller's).
#[allow(clippy::type_complexity)]
#[target_feature(enable = "avx2")]
pub(super) fn taps3_chunks(
    c: &[u8],
    (cn, sd, sp): (&[u8], &[f32], &[u32]),
    init: Option<(&[f32], &[u32])>,
    (dd, dp): (&mut [f32], &mut [u32]),
    (yi, ny, cutoff, x0): (i32, i32, f32, i32),
) -> usize {
    let n = c.len() / L * L;
    assert!(cn.len() >= n + 2 && sd.len() >= n + 2 && sp.len() >= n + 2, "the adjacent row holds the taps");
    assert!(dd.len() >= n && dp.len() >= n, "rows hold the chunks");
    if let Some((d, p)) = init {
        assert!(d.len() >= n && p.len() >= n, "rows hold the chunks");
    }
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let own = _mm256_set1_epi32(((yi as u32) << 16) as i32);
    let row = _mm256_set1_epi32(((ny as u32) << 16) as i32);
    let cutoff = _mm256_set1_ps(cutoff);
    let pad = padding();
    for i0 in (0..n).step_by(L) {
        // SAFETY: i0 + 8 <= n, which every slice written holds, and i0 + 2 + 8 <= n + 2, which
        // the adjacent row's hold (asserted above).
        unsafe {
            let bytes = |v: &[u8], i: usize| _mm256_cvtepu8_epi32(_mm_loadl_epi64(v.as_ptr().add(i).cast()));
            let (mut bd, mut bp) = match init {
                None => (pad.d, pad.p),
                Some((d, p)) => (_mm256_loadu_ps(d.as_ptr().add(i0)), _mm256_loadu_si256(p.as_ptr().add(i0).cast())),
            };
            let x = _mm256_add_epi32(_mm256_set1_epi32(x0 + i0 as i32), lanes);
            let px = (packed(x, own), bytes(c, i0));
            for (k, (me, wt)) in points(x, row).into_iter().zip([S2, 1.0, S2]).enumerate() {
                let o = Offer {
                    d: _mm256_loadu_ps(sd.as_ptr().add(i0 + k)),
                    p: _mm256_loadu_si256(sp.as_ptr().add(i0 + k).cast()),
                    c: bytes(cn, i0 + k),
                };
                consider::<true>((&mut bd, &mut bp), &o, px, (me, wt), cutoff);
            }
            _mm256_storeu_ps(dd.as_mut_ptr().add(i0), bd);
            _mm256_storeu_si256(dp.as_mut_ptr().add(i0).cast(), bp);
        }
    }
    n
}
