//! Dead reckoning's two full sweeps as a wavefront: `L` rows at a time (eight with AVX2, sixteen
//! with AVX-512), one per lane, each lane two pixels behind the lane above it (ahead of it, going
//! back), so that at every step the band's pixels' neighbours are all done: the three in the row
//! before are the lane before's last three results, the one beside is the lane's own last. A step
//! is then the pixel's whole dead-reckoning step (the three taps and the one beside, in the row
//! sweeps' order and with their operations), for `L` pixels in registers, with no serial chain
//! through memory. The same steps on the same inputs as `dead_reckoning`'s row sweeps, so the
//! same bits (a unit test there holds each instruction set's wavefront to them).
//!
//! This file owns the bands, the skewed buffers and the order of a step's operations; the
//! vectors and the operations themselves are each instruction set's (`dr_wave_avx2`,
//! `dr_wave_avx512`, through [`Lanes`]), whose entry points compile all of this for their
//! features. Reads the classes, writes the forward and the final planes (or the values); the
//! band buffers are its own.

#![cfg(target_arch = "x86_64")]

use std::marker::PhantomData;

use super::dead_reckoning::{NONE_P, OUTSIDE, S2, pack};
use super::signed_value;

/// The lag of each lane behind the one before.
pub(super) const LAG: usize = 2;

/// The most lanes an instruction set's vector has (AVX-512's sixteen).
pub(super) const MAX_L: usize = 16;

/// Entries before a band row's first pixel in [`Wave::rows`] (at least the lag of the last lane).
const MARGIN: usize = 32;
const _: () = assert!(MARGIN >= LAG * (MAX_L - 1));

/// One instruction set's vectors of [`Lanes::L`] lanes and what a step does with them. Each
/// method may only be called where the set's CPU features are present; each is inlined into
/// the set's entry points, which are compiled for them.
pub(super) trait Lanes: Sized {
    /// Lanes of a vector: rows a band sweeps at once.
    const L: usize;
    /// `L` lanes of 32-bit integers (classes, packed points, the distances' bits).
    type I: Copy;
    /// `L` lanes of f32.
    type F: Copy;
    unsafe fn splat(x: i32) -> Self::I;
    unsafe fn splat_f(x: f32) -> Self::F;
    /// Lane r holds `v[r]`.
    unsafe fn from_array(v: &[i32; MAX_L]) -> Self::I;
    /// `L` entries from `p` on.
    unsafe fn load(p: *const u32) -> Self::I;
    unsafe fn store(p: *mut u32, v: Self::I);
    /// Lane-wise sums as 16-bit halves (a packed point's x and y each step on their own).
    unsafe fn add16(a: Self::I, b: Self::I) -> Self::I;
    unsafe fn add32(a: Self::I, b: Self::I) -> Self::I;
    unsafe fn f_bits(v: Self::F) -> Self::I;
    unsafe fn bits_f(v: Self::I) -> Self::F;
    /// Lane r takes lane r - 1's value, lane 0 takes `first`.
    unsafe fn shift_up(v: Self::I, first: i32) -> Self::I;
    /// Lane r takes lane r + 1's value, lane `L - 1` takes `last`.
    unsafe fn shift_down(v: Self::I, last: i32) -> Self::I;
    /// Transposes the first `L` vectors as an `L`×`L` block of u32 (row i → vector i).
    unsafe fn transpose(v: &mut [Self::I; MAX_L]);
    /// The dead-reckoning test and take of one candidate for the pixels `xy` (packed as points
    /// are) of classes `c`, best so far (bd, bp): `dist` and the test as
    /// `dead_reckoning::offer`, `row_taps3` and `take` do them. `me` is the neighbour's own point
    /// (what it offers when it is of the other class), `wt` its weight. `CUT`: test the
    /// cut-off (a full field's is infinite, which every distance passes).
    unsafe fn consider<const CUT: bool>(
        best: (&mut Self::F, &mut Self::I),
        o: &Offer<Self>,
        px: (Self::I, Self::I),
        tap: (Self::I, f32),
        cutoff: Self::F,
    );
    /// The distance a step keeps for pixels `xy` with points `p`: "no point" is infinitely far,
    /// any other point at the distance [`Lanes::consider`] gives it when it takes it (the same
    /// operations, so the same bits). A step changes its distance only with its point, and only
    /// as `consider` takes one, so this is every step's distance.
    unsafe fn distance_of(xy: Self::I, p: Self::I) -> Self::F;
    /// `best`, but `other`'s in the lanes where `c` equals `c0`.
    unsafe fn where_eq(
        c: Self::I,
        c0: Self::I,
        best: (Self::F, Self::I),
        other: (Self::F, Self::I),
    ) -> (Self::F, Self::I);
}

/// What a neighbour offers a step: its (distance, point, class), a lane each.
pub(super) struct Offer<K: Lanes> {
    pub d: K::F,
    pub p: K::I,
    pub c: K::I,
}

impl<K: Lanes> Clone for Offer<K> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<K: Lanes> Copy for Offer<K> {}

impl<K: Lanes> Offer<K> {
    /// The padding's (distance, point, class), as a neighbour outside the map offers it.
    ///
    /// # Safety
    /// `K`'s CPU features must be present.
    #[inline(always)]
    pub(super) unsafe fn padding() -> Self {
        // SAFETY: the caller's.
        unsafe { Offer { d: K::splat_f(f32::INFINITY), p: K::splat(NONE_P as i32), c: K::splat(OUTSIDE as i32) } }
    }

    /// This offer moved one lane along the band (lane r takes lane r - 1's when `up`, lane
    /// r + 1's otherwise), the freed end lane taking (d, p, c).
    #[inline(always)]
    unsafe fn shifted(&self, (d, p, c): (f32, u32, i32), up: bool) -> Self {
        // SAFETY: the caller's.
        unsafe {
            if up {
                Offer {
                    d: K::bits_f(K::shift_up(K::f_bits(self.d), d.to_bits() as i32)),
                    p: K::shift_up(self.p, p as i32),
                    c: K::shift_up(self.c, c),
                }
            } else {
                Offer {
                    d: K::bits_f(K::shift_down(K::f_bits(self.d), d.to_bits() as i32)),
                    p: K::shift_down(self.p, p as i32),
                    c: K::shift_down(self.c, c),
                }
            }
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

/// What the adjacent row feeds a band's end lane, step by step (entry t + 2 for step t, see
/// [`Wave::sweep`]): the (distance, point, class) of one pixel each, in three flat buffers.
#[derive(Default)]
struct Feed {
    d: Vec<f32>,
    p: Vec<u32>,
    c: Vec<i32>,
}

impl Feed {
    /// `n` entries: a padded plane row (`(distance, point, class)` slices) from entry `e0` on,
    /// as far as it goes, and the padding's offer everywhere else (everywhere without a row).
    fn fill(&mut self, n: usize, row: Option<(&[f32], &[u32], &[u8])>, e0: usize) {
        self.d.clear();
        self.d.resize(n, f32::INFINITY);
        self.p.clear();
        self.p.resize(n, NONE_P);
        self.c.clear();
        self.c.resize(n, OUTSIDE as i32);
        if let Some((d, p, c)) = row.filter(|_| e0 < n) {
            let m = d.len().min(n - e0);
            self.d[e0..e0 + m].copy_from_slice(&d[..m]);
            self.p[e0..e0 + m].copy_from_slice(&p[..m]);
            for (o, &c) in self.c[e0..e0 + m].iter_mut().zip(&c[..m]) {
                *o = c as i32;
            }
        }
    }

    /// Entry `e`.
    #[inline(always)]
    fn at(&self, e: usize) -> (f32, u32, i32) {
        (self.d[e], self.p[e], self.c[e])
    }
}

/// The sweeps' buffers, in skewed order: entry `t · L + r` of a band holds pixel (t - LAG · r) of
/// the band's row r, so that step t's `L` pixels are one vector. The classes and the forward
/// points are kept for the whole map (the backward sweep starts from them, bottom band first);
/// the distances and the backward sweep's points for one band only, since what reads them (the
/// planes' rows) runs right after the band's sweep. A step's distance is a function of its pixel
/// and its point (see [`Lanes::distance_of`]), so the backward sweep recomputes the forward
/// distances instead of reading them: at 512² the whole-map buffers then hold 8 bytes a pixel,
/// not 16. The distances are kept as their bits, so that one transpose serves them and the
/// points.
pub(super) struct Wave<K: Lanes> {
    cls: Vec<u32>,
    p: Vec<u32>,
    /// One band's distances (the forward sweep's, then the backward's).
    d: Vec<u32>,
    /// One band's final points (the backward sweep's).
    bp: Vec<u32>,
    /// What the adjacent row feeds the end lane at each step (see [`Wave::sweep`]).
    feed: Feed,
    /// A band's rows, row-major, each [`MARGIN`] entries of padding before its pixels and more
    /// after: what the skewed buffers are made from and unmade into.
    rows: Vec<u32>,
    lanes: PhantomData<K>,
}

impl<K: Lanes> Default for Wave<K> {
    fn default() -> Self {
        Wave {
            cls: Vec::new(),
            p: Vec::new(),
            d: Vec::new(),
            bp: Vec::new(),
            feed: Feed::default(),
            rows: Vec::new(),
            lanes: PhantomData,
        }
    }
}

/// Skewed entries from a band's rows (`rw` apart): `L` steps at a time, the `L` rows' runs of `L`
/// pixels (row r's from pixel t0 - LAG · r) transposed into the `L` steps' vectors.
#[inline(always)]
unsafe fn skew<K: Lanes>(rows: &[u32], rw: usize, out: &mut [u32]) {
    let l = K::L;
    for t0 in (0..out.len() / l).step_by(l) {
        // SAFETY: the caller's (the features); each slice holds the `L` entries read or written.
        unsafe {
            let mut v = [K::splat(0); MAX_L];
            for (r, v) in v.iter_mut().take(l).enumerate() {
                let i = r * rw + MARGIN + t0 - LAG * r;
                *v = K::load(rows[i..i + l].as_ptr());
            }
            K::transpose(&mut v);
            for (k, v) in v.iter().take(l).enumerate() {
                K::store(out[(t0 + k) * l..(t0 + k + 1) * l].as_mut_ptr(), *v);
            }
        }
    }
}

/// [`skew`] undone: the skewed entries back into a band's rows.
#[inline(always)]
unsafe fn unskew<K: Lanes>(src: &[u32], rows: &mut [u32], rw: usize) {
    let l = K::L;
    for t0 in (0..src.len() / l).step_by(l) {
        // SAFETY: as in `skew`.
        unsafe {
            let mut v = [K::splat(0); MAX_L];
            for (k, v) in v.iter_mut().take(l).enumerate() {
                *v = K::load(src[(t0 + k) * l..(t0 + k + 1) * l].as_ptr());
            }
            K::transpose(&mut v);
            for (r, v) in v.iter().take(l).enumerate() {
                let i = r * rw + MARGIN + t0 - LAG * r;
                K::store(rows[i..i + l].as_mut_ptr(), *v);
            }
        }
    }
}

impl<K: Lanes> Wave<K> {
    /// Both sweeps over the whole map: forward band by band from the top, then backward from
    /// the bottom.
    ///
    /// # Safety
    /// `K`'s CPU features must be present; call it from a function compiled for them (`K`'s
    /// entry point), where all of it is inlined.
    #[inline(always)]
    pub(super) unsafe fn sweeps(&mut self, pl: &mut Planes<'_>) {
        let l = K::L;
        // Whole blocks of `L` steps; the steps past the last are never read. Every band's
        // classes and forward state stay for its backward sweep, which works on them in place.
        let steps = (pl.w + LAG * (l - 1)).div_ceil(l) * l;
        let band = steps * l;
        let n = pl.h.div_ceil(l) * band;
        for v in [&mut self.cls, &mut self.p] {
            v.resize(n, 0);
        }
        for v in [&mut self.d, &mut self.bp] {
            v.resize(band, 0);
        }
        // SAFETY: the caller's.
        unsafe {
            for (b, y0) in (0..pl.h).step_by(l).enumerate() {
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
            for (b, y0) in (0..pl.h).step_by(l).enumerate().rev() {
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
    }

    /// A band's distances (its own buffer, one band long) and points, forward (the whole map's
    /// buffer, from entry `o`) or backward (the band's own).
    fn results(&self, o: usize, forward: bool) -> (&[u32], &[u32]) {
        (&self.d, if forward { &self.p[o..] } else { &self.bp })
    }

    /// The width of a band's row in [`Wave::rows`] (pixel 0 at [`MARGIN`]).
    fn row_width(w: usize) -> usize {
        // The last block of steps reads up to pixel w + LAG · (L - 1) + L - 1 of lane 0.
        MARGIN + w + LAG * (K::L - 1) + 2 * K::L
    }

    /// The band's classes (the padding's class where a lane has no pixel: before or after its
    /// row, or below the map) in skewed order, into entries `at`.
    #[inline(always)]
    unsafe fn skew_classes(&mut self, pl: &Planes<'_>, y0: usize, at: std::ops::Range<usize>) {
        let (w, pw, rw) = (pl.w, pl.w + 2, Self::row_width(pl.w));
        self.rows.clear();
        self.rows.resize(K::L * rw, OUTSIDE as u32);
        for r in 0..K::L.min(pl.h - y0) {
            let j = y0 + r + 1;
            let o = &mut self.rows[r * rw + MARGIN..r * rw + MARGIN + w];
            for (o, &c) in o.iter_mut().zip(&pl.cls[j * pw + 1..j * pw + 1 + w]) {
                *o = c as u32;
            }
        }
        // SAFETY: the caller's.
        unsafe { skew::<K>(&self.rows, rw, &mut self.cls[at]) };
    }

    /// The band's results (skewed, from entry `o` on) for the row the next band's sweep reads:
    /// forward its last row, into the forward plane, backward its first, into the final plane.
    fn edge_row(&self, pl: &mut Planes<'_>, y0: usize, o: usize, forward: bool) {
        let (w, pw, l) = (pl.w, pl.w + 2, K::L);
        let r = if forward { l.min(pl.h - y0) - 1 } else { 0 };
        let j = (y0 + r + 1) * pw + 1;
        let plane = if forward { &mut pl.fwd } else { &mut pl.fin };
        let (d, p) = (&mut plane.0[j..j + w], &mut plane.1[j..j + w]);
        // Pixel x of lane r is step x + LAG · r's entry r.
        let (sd, sp) = self.results(o, forward);
        let (sd, sp) = (&sd[LAG * r * l + r..], &sp[LAG * r * l + r..]);
        for (x, (d, p)) in d.iter_mut().zip(p.iter_mut()).enumerate() {
            *d = f32::from_bits(sd[x * l]);
            *p = sp[x * l];
        }
    }

    /// The band's results (skewed) into its rows of the forward (or the final) plane: the
    /// distances, and the points with `points`.
    #[inline(always)]
    unsafe fn unskew_rows(
        &mut self,
        pl: &mut Planes<'_>,
        y0: usize,
        at: std::ops::Range<usize>,
        forward: bool,
        points: bool,
    ) {
        let (w, pw, rw, l) = (pl.w, pl.w + 2, Self::row_width(pl.w), K::L);
        let (d, p) = if forward { (&mut *pl.fwd.0, &mut *pl.fwd.1) } else { (&mut *pl.fin.0, &mut *pl.fin.1) };
        self.rows.resize(l * rw, 0);
        // SAFETY: the caller's.
        unsafe { unskew::<K>(&self.d, &mut self.rows, rw) };
        // Unbanded, nothing reads the final plane's distances but the values (and the next
        // band up its first row, which `edge_row` writes): they go straight into the values.
        let fused = !forward && !pl.keep_forward;
        for r in 0..l.min(pl.h - y0) {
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
        // SAFETY: the caller's.
        unsafe { unskew::<K>(src, &mut self.rows, rw) };
        for r in 0..l.min(pl.h - y0) {
            let j = y0 + r + 1;
            p[j * pw + 1..j * pw + 1 + w].copy_from_slice(&self.rows[r * rw + MARGIN..r * rw + MARGIN + w]);
        }
    }

    /// One band's sweep, rows `y0..y0 + L` (entries from `o` on). Forward: each pixel from the
    /// three above (left to right), then the one to its left; lane 0's row above is the forward
    /// plane's row `y0 - 1` (the padding for the first band). Backward, steps from the right and
    /// from the forward state (the entries hold it, and get the final one): each pixel from the
    /// three below (left to right), then the one to its right; the last lane's row below is the
    /// final plane's row `y0 + L` (the padding below the map). `CUT`: the band's cut-off is
    /// finite.
    #[inline(always)]
    unsafe fn sweep<const FORWARD: bool, const CUT: bool>(&mut self, pl: &Planes<'_>, y0: usize, o: usize) {
        let (w, h, pw, l) = (pl.w, pl.h, pl.w + 2, K::L);
        let steps = w + LAG * (l - 1);
        assert!(self.cls.len() >= o + steps * l && self.p.len() >= o + steps * l);
        assert!(self.d.len() >= steps * l && self.bp.len() >= steps * l);
        let (ad, ap) = if FORWARD { (&*pl.fwd.0, &*pl.fwd.1) } else { (&*pl.fin.0, &*pl.fin.1) };
        // Entry t + 2 of the feed is step t's, for t from -2 to steps + 1 (both directions' two
        // steps before the first included): lane 0's up-right neighbour (pixel t + 1) forward,
        // the last lane's down-left (pixel t - LAG · (L - 1) - 1) backward, the padding off the
        // row or the map. Made before the loop, so that a step reads it without tests (measured
        // 3-5 % faster on AVX2, alternated in one process), from the padded row as it is.
        let row = |j: usize| (&ad[j * pw..(j + 1) * pw], &ap[j * pw..(j + 1) * pw], &pl.cls[j * pw..(j + 1) * pw]);
        let adjacent = if FORWARD { Some(y0) } else { (y0 + l < h).then_some(y0 + l + 1) };
        self.feed.fill(steps + 4, adjacent.map(row), if FORWARD { 0 } else { LAG * (l - 1) + 2 });
        // The step k steps before step t, in sweep order.
        let before = |t: isize, k: isize| if FORWARD { t - k } else { t + k };
        let first = if FORWARD { 0 } else { steps as isize - 1 };
        let dy = if FORWARD { -1 } else { 1 };
        // Lane r's pixel at the first step, packed as points are (x in the low half).
        let start = std::array::from_fn(|r| pack(first as i32 - (LAG * r) as i32, (y0 + r) as i32) as i32);
        // SAFETY: the caller's (the features); the loads and stores stay in the buffers, whose
        // lengths are asserted above.
        unsafe {
            let pad = Offer::<K>::padding();
            let cutoff = K::splat_f(pl.cutoff);
            // The step before's results (the pixels beside), and the adjacent row's offers the
            // two steps before shifted in (this step's, in sweep order, one and two pixels back).
            let mut last = pad;
            let mut back2 = pad.shifted(self.feed.at((before(first, 2) + 2) as usize), FORWARD);
            let mut back1 = pad.shifted(self.feed.at((before(first, 1) + 2) as usize), FORWARD);
            // The packed points move one pixel a step: their x halves step by one (as i16, which
            // is how points are packed), and the adjacent row's differ from the own row's in y
            // alone.
            let (plus1, minus1) = (K::splat(1), K::splat(0xFFFF));
            let to_adjacent = K::splat(dy << 16);
            let mut xy = K::from_array(&start);
            for i in 0..steps {
                let t = if FORWARD { i } else { steps - 1 - i };
                let k = o + t * l;
                let c = K::load(self.cls.as_ptr().add(k));
                // Forward starts from "no point", backward from the forward state: its points,
                // and the distances they give.
                let (mut bd, mut bp) = if FORWARD {
                    (pad.d, pad.p)
                } else {
                    let p = K::load(self.p.as_ptr().add(k));
                    (K::distance_of(xy, p), p)
                };
                let cur = last.shifted(self.feed.at(t + 2), FORWARD);
                let px = (xy, c);
                // The adjacent row's three, left to right, then the one beside.
                let straight = K::add32(xy, to_adjacent);
                let at = [K::add16(straight, minus1), straight, K::add16(straight, plus1)];
                let taps = if FORWARD { [&back2, &back1, &cur] } else { [&cur, &back1, &back2] };
                for ((tap, at), wt) in taps.into_iter().zip(at).zip([S2, 1.0, S2]) {
                    K::consider::<CUT>((&mut bd, &mut bp), tap, px, (at, wt), cutoff);
                }
                let beside = K::add16(xy, if FORWARD { minus1 } else { plus1 });
                K::consider::<CUT>((&mut bd, &mut bp), &last, px, (beside, 1.0), cutoff);
                // A lane without a pixel offers what the padding offers.
                (bd, bp) = K::where_eq(c, pad.c, (bd, bp), (pad.d, pad.p));
                K::store(self.d.as_mut_ptr().add(t * l), K::f_bits(bd));
                let dp = if FORWARD { self.p.as_mut_ptr().add(k) } else { self.bp.as_mut_ptr().add(t * l) };
                K::store(dp, bp);
                last = Offer { d: bd, p: bp, c };
                back2 = back1;
                back1 = cur;
                xy = K::add16(xy, if FORWARD { plus1 } else { minus1 });
            }
        }
    }
}
