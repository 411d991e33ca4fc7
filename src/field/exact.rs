//! Exact Euclidean distance, the reference every other algorithm is measured against. A column
//! pass gives each pixel's vertical distance to the other class; a row search then takes the
//! minimum of dx² + dy² outwards from each column, vectorised over chunks of 32 pixels, each chunk
//! stopping once no farther column can offer less. Unbanded, rows where that would reach beyond
//! 255 px take Meijster's lower envelope of parabolas (linear, integer-exact); inside a band of R px
//! the search stops at the band, which makes it local, so it also serves the incremental update.
//! All give the exact squared distance wherever it is inside the band, so they agree bit for bit.

use multiversion::multiversion;

use super::signed_value;
use crate::terrain::{Rect, WallMap};

/// Pixels of a row the search takes at once (one 512-bit register of u16 lanes): each chunk
/// searches as far as its own farthest pixel needs.
pub const SEARCH_CHUNK_PX: usize = 32;

/// Largest window half-width for the banded search; wider bands use the envelope.
pub(crate) const MAX_BANDED_REACH: usize = 48;

/// Reusable buffers.
#[derive(Default)]
pub(crate) struct ExactScratch {
    /// Each pixel's vertical distance to the nearest pixel of the other class in its column
    /// ([`NONE16`] if none): a free pixel's to a wall, a wall pixel's to free space. One plane
    /// holds both, since a pixel's distance to its own class is 0.
    g_other: Vec<u16>,
    /// One row of the two classes' vertical distances as u32, for the envelope fallback.
    g_wall: Vec<u32>,
    g_free: Vec<u32>,
    d2: Vec<u32>,
    /// The envelope's stack: each kept parabola's column and the first pixel it owns.
    ms: Vec<u32>,
    mt: Vec<u32>,
    gw16: Vec<u16>,
    cls: Vec<u8>,
    gf16: Vec<u16>,
    /// Each pixel's best squared distance so far, to its own other class.
    best: Vec<u16>,
    /// One row's classes padded to whole chunks (banded search).
    row_cls: Vec<u8>,
}

const NONE: u32 = u32::MAX;
/// "No pixel of the other class in this column" in [`ExactScratch::g_other`] (sides are at most
/// `MAX_SIDE`, far below it).
const NONE16: u16 = u16::MAX;

/// The band's reach K: any pixel with sdf below R is within distance K of its nearest other pixel.
pub(crate) fn reach(band: f32) -> usize {
    (band + 0.5).ceil() as usize + 1
}

/// Largest half-width searched along a row before falling back to the envelope for that row.
const MAX_ROW_REACH: usize = 255;
/// "Nothing within reach" in the u16 search planes.
const FAR: u16 = u16::MAX;

/// Full field, no band or a wide one. Per row: a vectorised exact search outwards from each
/// pixel's column, each chunk of 32 pixels going only as far as its own farthest pixel needs
/// ([`search_adaptive`]). Rows with a pixel that finds nothing within [`MAX_ROW_REACH`] take
/// the envelope ([`row_meijster`]) instead. Both give the exact integer squared distance, so the
/// mix changes no bit. With `linear`, every row takes the envelope: the same bits in time
/// linear in the pixels, whatever the distances, but several times slower (see
/// [`super::FieldEngine::compute_exact_linear_into`]).
pub(crate) fn envelope(wall: &WallMap, out: &mut [f32], sat: f32, s: &mut ExactScratch, linear: bool) {
    let (w, h) = (wall.width(), wall.height());
    // The column pass writes every element: only a new size needs the buffer (re)made.
    if s.g_other.len() != w * h {
        s.g_other.clear();
        s.g_other.resize(w * h, NONE16);
    }
    column_pass(wall, &mut s.g_other);
    s.g_wall.resize(w, NONE);
    s.g_free.resize(w, NONE);
    // One row of squared distances: each row is turned into values as soon as it is done.
    s.d2.clear();
    s.d2.resize(w, NONE);
    s.ms.resize(w, 0);
    s.mt.resize(w, 0);
    let pad = MAX_ROW_REACH;
    s.gw16.clear();
    s.gw16.resize(w + 2 * pad, FAR);
    s.gf16.clear();
    s.gf16.resize(w + 2 * pad, FAR);
    s.best.resize(w, FAR);
    envelope_rows(wall, pad, s, out, sat, linear);
}

/// The per-row work of [`envelope`], in one function so that the vectorised helpers inline into
/// one instruction-set version (no dispatch per segment).
#[multiversion(targets = "simd")]
fn envelope_rows(wall: &WallMap, pad: usize, s: &mut ExactScratch, out: &mut [f32], sat: f32, linear: bool) {
    let (w, h) = (wall.width(), wall.height());
    for y in 0..h {
        let row = wall.row(y);
        let g = &s.g_other[y * w..(y + 1) * w];
        square_planes(g, row, &mut s.gw16[pad..pad + w], &mut s.gf16[pad..pad + w]);
        // Each chunk of the row searches outwards (writing every pixel's best) until no pixel of
        // it can still improve.
        let fallback =
            linear || !search_adaptive::<true>(&s.gw16, &s.gf16, row, pad, &mut s.best[..w], MAX_ROW_REACH, FAR);
        let vals = &mut out[y * w..(y + 1) * w];
        if fallback {
            let d2 = &mut s.d2[..w];
            let (gw, gf) = (&mut s.g_wall[..w], &mut s.g_free[..w]);
            for (((a, b), &d), &c) in gw.iter_mut().zip(gf.iter_mut()).zip(g).zip(row) {
                let v = if d == NONE16 { NONE } else { d as u32 };
                (*a, *b) = if c != 0 { (0, v) } else { (v, 0) };
            }
            // Free pixels measure to walls, wall pixels to free space.
            row_meijster(gw, row, false, d2, &mut s.ms, &mut s.mt);
            row_meijster(gf, row, true, d2, &mut s.ms, &mut s.mt);
            to_values(row, d2, sat, vals);
        } else {
            to_values_u16(row, &s.best[..w], sat, vals);
        }
    }
}

/// The two search planes of one row: `gw[x]` = the squared vertical distance to a wall (0 on a
/// wall pixel), `gf[x]` the same to free space, each [`FAR`] when it does not fit (or there is no
/// pixel); `g` is the row of [`ExactScratch::g_other`].
#[inline(always)]
fn square_planes(g: &[u16], cls: &[u8], gw: &mut [u16], gf: &mut [u16]) {
    for (((a, b), &d), &c) in gw.iter_mut().zip(gf.iter_mut()).zip(g).zip(cls) {
        // 255² fits below FAR; 256 and beyond (and NONE16) do not.
        let sq = if d >= 256 { FAR } else { d * d };
        (*a, *b) = if c != 0 { (0, sq) } else { (sq, 0) };
    }
}

/// [`to_values`] for a row the search settled: every square below [`FAR`], so the f32 square
/// root is exact-rounded, as [`sqrt_d2`] gives.
#[inline(always)]
fn to_values_u16(cells: &[u8], d2: &[u16], sat: f32, out: &mut [f32]) {
    for ((o, &c), &q) in out.iter_mut().zip(cells).zip(d2) {
        *o = signed_value(c != 0, (q as f32).sqrt(), sat);
    }
}

#[multiversion(targets = "simd")]
fn to_values(cells: &[u8], d2: &[u32], sat: f32, out: &mut [f32]) {
    // The vectorised f32 path is exact below 2²⁴ (see `sqrt_d2`); the rare larger values (maps
    // over 2896 px across) are redone one by one.
    let mut large = false;
    for ((o, &c), &q) in out.iter_mut().zip(cells).zip(d2) {
        let d = if q == NONE { f32::INFINITY } else { (q as f32).sqrt() };
        large |= q >= 1 << 24 && q != NONE;
        *o = signed_value(c != 0, d, sat);
    }
    if large {
        for ((o, &c), &q) in out.iter_mut().zip(cells).zip(d2) {
            *o = signed_value(c != 0, sqrt_d2(q), sat);
        }
    }
}

/// The distance for an exact squared distance: f32 arithmetic is exact below 2²⁴ and `sqrt` is
/// correctly rounded, so every path through here gives the same bits.
#[inline(always)]
pub(crate) fn sqrt_d2(q: u32) -> f32 {
    if q == NONE {
        f32::INFINITY
    } else if q < 1 << 24 {
        (q as f32).sqrt()
    } else {
        (q as f64).sqrt() as f32
    }
}

/// One offset `j` of [`search_adaptive`] for a chunk: `ww`/`wf` are the chunk's columns from
/// `max_reach` to its left to `max_reach` past its right end. The two sides share `j²`, and a
/// saturating add keeps order, so the nearer side plus `j²` is the smaller of the two sums: one
/// add, not two, for the same bits.
#[inline(always)]
fn offset(a: &mut [u16; 32], m: &[u16; 32], ww: &[u16], wf: &[u16], max_reach: usize, j: usize) {
    const C: usize = 32;
    let sq = (j * j).min(FAR as usize) as u16;
    let (l, r) = (max_reach - j, max_reach + j);
    let (lw, rw, lf, rf) = (&ww[l..l + C], &ww[r..r + C], &wf[l..l + C], &wf[r..r + C]);
    for i in 0..C {
        let lv = (lf[i] & m[i]) | (lw[i] & !m[i]);
        let rv = (rf[i] & m[i]) | (rw[i] & !m[i]);
        a[i] = a[i].min(lv.min(rv).saturating_add(sq));
    }
}

/// Offsets a chunk searches between two checks of the stopping rule ([`search_adaptive`]).
const STEP: usize = 4;
/// Columns one side of a [`STEP`] of offsets reads for a chunk of 32.
const STEP_SPAN: usize = 32 + STEP - 1;

/// Each offset's square, saturated at [`FAR`] as [`offset`] takes it: read, not multiplied, in
/// the hot steps.
const SQUARES: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut j = 0;
    while j < 256 {
        t[j] = if j * j >= FAR as usize { FAR } else { (j * j) as u16 };
        j += 1;
    }
    t
};

/// The two sides' columns for offsets `j0 .. j0 + STEP` of a chunk (see [`offset`]): left
/// `[0]` = the column of offset `j0 + STEP - 1`, right `[0]` that of `j0`. Fixed-size windows, so
/// that the unrolled offsets index them without a check each.
#[inline(always)]
fn step_windows(g: &[u16], max_reach: usize, j0: usize) -> (&[u16; STEP_SPAN], &[u16; STEP_SPAN]) {
    let l0 = max_reach + 1 - j0 - STEP;
    let lw = g[l0..l0 + STEP_SPAN].try_into().expect("a window of STEP_SPAN");
    let rw = g[max_reach + j0..max_reach + j0 + STEP_SPAN].try_into().expect("a window of STEP_SPAN");
    (lw, rw)
}

/// [`offset`] for offsets `j0 .. j0 + STEP` (all within `max_reach`) of a chunk whose pixels are
/// all of one class, so that all take plane `g`: the same values without the per-lane choice of
/// plane.
#[inline(always)]
fn step_one(a: &mut [u16; 32], g: &[u16], max_reach: usize, j0: usize) {
    let (lw, rw) = step_windows(g, max_reach, j0);
    for t in 0..STEP {
        // j0 + t <= max_reach (the windows' slicing checks it) < 256 (asserted by the search):
        // the mask drops no bit.
        let sq = SQUARES[(j0 + t) & 255];
        let (l, r) = (&lw[STEP - 1 - t..STEP - 1 - t + 32], &rw[t..t + 32]);
        for i in 0..32 {
            a[i] = a[i].min(l[i].min(r[i]).saturating_add(sq));
        }
    }
}

/// [`offset`] for offsets `j0 .. j0 + STEP` (all within `max_reach`): the same values. Its lane
/// formula is `offset`'s, spelled again: one helper for both, taking the sides as slices or as
/// arrays, measured 12–25 % slower on the banded field (alternated, Zen 5).
#[inline(always)]
fn step_two(a: &mut [u16; 32], m: &[u16; 32], ww: &[u16], wf: &[u16], max_reach: usize, j0: usize) {
    let ((lww, rww), (lwf, rwf)) = (step_windows(ww, max_reach, j0), step_windows(wf, max_reach, j0));
    for t in 0..STEP {
        let sq = SQUARES[(j0 + t) & 255];
        let o = STEP - 1 - t;
        let (lw, rw, lf, rf) = (&lww[o..o + 32], &rww[t..t + 32], &lwf[o..o + 32], &rwf[t..t + 32]);
        for i in 0..32 {
            let lv = (lf[i] & m[i]) | (lw[i] & !m[i]);
            let rv = (rf[i] & m[i]) | (rw[i] & !m[i]);
            a[i] = a[i].min(lv.min(rv).saturating_add(sq));
        }
    }
}

/// For every x: `best[x]` = min(`none`, min over |j| <= `max_reach` of j² + g[pad + x + j]), where
/// `g` is the squared vertical distance plane of x's other class (`gf` for a wall pixel, `gw` for
/// a free one; `cls` holds the classes). Each lane picks its plane once per load, so one plane's
/// work is done instead of two. Each chunk of 32 pixels stops as soon as j² for the next offset j
/// is at least its worst pixel's best (no farther column can offer less), which makes a chunk's
/// cost its own farthest pixel's distance. False when some pixel found nothing below `none`, or
/// might still find less beyond `max_reach`. With `ONE_PLANE`, a chunk of one class reads only
/// its plane (the full field's long searches gain; the band's short ones measured slower with it).
#[inline(always)]
fn search_adaptive<const ONE_PLANE: bool>(
    gw: &[u16],
    gf: &[u16],
    cls: &[u8],
    pad: usize,
    best: &mut [u16],
    max_reach: usize,
    none: u16,
) -> bool {
    const C: usize = SEARCH_CHUNK_PX;
    // The steps read offsets' squares from the table.
    assert!(max_reach < SQUARES.len(), "a search reaches at most 255 px");
    let n = best.len();
    let whole = n - n % C;
    let mut found = true;
    for x0 in (0..whole).step_by(C) {
        let mut a = [none; C];
        let mut m = [0u16; C];
        for (m, &c) in m.iter_mut().zip(&cls[x0..x0 + C]) {
            *m = 0u16.wrapping_sub((c != 0) as u16);
        }
        // The columns any offset reads: x0 - max_reach .. x0 + max_reach + C (in `pad` units).
        let span = 2 * max_reach + C;
        let base = pad + x0 - max_reach;
        let (ww, wf) = (&gw[base..base + span], &gf[base..base + span]);
        // A chunk of one class (most are) reads one plane: free pixels measure to walls, wall
        // pixels to free space.
        let one = if !ONE_PLANE {
            None
        } else if m.iter().all(|&v| v == 0) {
            Some(ww)
        } else if m.iter().all(|&v| v == u16::MAX) {
            Some(wf)
        } else {
            None
        };
        let mut j0 = 0;
        let reached = loop {
            let j1 = (j0 + STEP).min(max_reach + 1);
            if j1 - j0 == STEP {
                // A fixed count, so that the offsets unroll.
                if let Some(g) = one {
                    step_one(&mut a, g, max_reach, j0);
                } else {
                    step_two(&mut a, &m, ww, wf, max_reach, j0);
                }
            } else {
                for j in j0..j1 {
                    offset(&mut a, &m, ww, wf, max_reach, j);
                }
            }
            j0 = j1;
            // Every pixel settled: found something (below `none`) no farther offset can beat.
            // A compare per lane, not a reduction to the worst value, which costs more.
            let t = (j0 * j0).min(none as usize - 1) as u16;
            let settled = a.iter().fold(true, |ok, &v| ok & (v <= t));
            if settled || j0 > max_reach {
                break j0;
            }
        };
        let worst = a.iter().copied().fold(0, u16::max);
        // Final only when no farther column could offer less (always so at the full reach of
        // 255, since the u16 values are below 256²).
        found &= worst != none && (worst as usize) <= reached * reached;
        best[x0..x0 + C].copy_from_slice(&a);
    }
    for x in whole..n {
        let g = if cls[x] != 0 { gf } else { gw };
        let mut b = none;
        for j in 0..=max_reach {
            if b != none && b as usize <= j * j {
                break;
            }
            let sq = (j * j).min(FAR as usize) as u16;
            let (l, r) = (pad + x - j, pad + x + j);
            b = b.min(g[l].saturating_add(sq)).min(g[r].saturating_add(sq));
        }
        found &= b != none && (b as usize) <= (max_reach + 1) * (max_reach + 1);
        best[x] = b;
    }
    found
}

/// Each pixel's vertical distance to the nearest pixel of the other class in its column
/// ([`NONE16`] if the column has none), by a down and an up sweep vectorised across the row: a
/// pixel below one of its own class is one farther than it, below the other class at 1.
#[multiversion(targets = "simd")]
fn column_pass(wall: &WallMap, g: &mut [u16]) {
    let (w, h) = (wall.width(), wall.height());
    // NONE16 is u16::MAX: saturating_add keeps "no pixel in this column" absorbing.
    g[..w].fill(NONE16);
    // The distance offered by the neighbour in the row before (its `u`, its class `n`): one more
    // than its own if it is of the pixel's class, else 1. Chosen by a mask, not a branch, so that
    // the row loops vectorise: with the branch they ran a pixel at a time, 43 % of the field.
    let offer = |u: u16, n: u8, c: u8| {
        let other = 0u16.wrapping_sub(((n == 0) != (c == 0)) as u16);
        (u.saturating_add(1) & !other) | (other & 1)
    };
    for y in 1..h {
        let (prev, cur) = g.split_at_mut(y * w);
        let prev = &prev[(y - 1) * w..];
        let (above, here) = (wall.row(y - 1), wall.row(y));
        for (((o, &u), &a), &c) in cur[..w].iter_mut().zip(prev).zip(above).zip(here) {
            *o = offer(u, a, c);
        }
    }
    for y in (0..h.saturating_sub(1)).rev() {
        let (cur, next) = g.split_at_mut((y + 1) * w);
        let (below, here) = (wall.row(y + 1), wall.row(y));
        for (((o, &u), &b), &c) in cur[y * w..].iter_mut().zip(&next[..w]).zip(below).zip(here) {
            *o = (*o).min(offer(u, b, c));
        }
    }
}

/// One row of the lower envelope of the parabolas `(x - q)² + g(q)²` over the columns q where
/// `g` is defined, in Meijster, Roerdink and Hesselink's integer form (2000): a stack of parabolas
/// `s`, each with the first pixel `t` it owns. A parabola is dropped by comparing two integer
/// heights, and one integer divide places each kept one, so every step is exact; with sides at
/// most `MAX_SIDE` (8192) every value fits an i32. Written to `d2` at the pixels whose class is
/// `want_wall`; if no column has a pixel of the class, the row is left as it is (`NONE`).
#[allow(clippy::needless_range_loop)]
fn row_meijster(g: &[u32], row: &[u8], want_wall: bool, d2: &mut [u32], s: &mut [u32], t: &mut [u32]) {
    let n = g.len();
    let Some(first) = g.iter().position(|&v| v != NONE) else {
        return;
    };
    let f = |x: i32, q: i32, hq: i32| -> i32 { (x - q) * (x - q) + hq };
    // The stack's top (its parabola, the first pixel it owns, its height) stays in registers.
    let mut k: usize = 0;
    s[0] = first as u32;
    t[0] = 0;
    let (mut sq, mut tq, mut hq) = (first as i32, 0i32, (g[first] * g[first]) as i32);
    for u in first + 1..n {
        let gu = g[u];
        if gu == NONE {
            continue;
        }
        let (ui, hu) = (u as i32, (gu * gu) as i32);
        loop {
            // Does u beat the top from the top's first pixel on? Then the top owns nothing.
            if f(tq, sq, hq) <= f(tq, ui, hu) {
                // The first pixel where u is strictly below the top: one past the floor of where
                // they cross, which is at or right of tq (so the numerator is not negative).
                let w = 1 + (ui * ui - sq * sq + hu - hq) / (2 * (ui - sq));
                if w < n as i32 {
                    k += 1;
                    s[k] = u as u32;
                    t[k] = w as u32;
                    (sq, tq, hq) = (ui, w, hu);
                }
                break;
            }
            if k == 0 {
                s[0] = u as u32;
                (sq, hq) = (ui, hu);
                break;
            }
            k -= 1;
            (sq, tq) = (s[k] as i32, t[k] as i32);
            hq = (g[sq as usize] * g[sq as usize]) as i32;
        }
    }
    for x in (0..n).rev() {
        if (row[x] != 0) == want_wall {
            d2[x] = f(x as i32, sq, hq) as u32;
        }
        if x as i32 == tq && k > 0 {
            k -= 1;
            (sq, tq) = (s[k] as i32, t[k] as i32);
            hq = (g[sq as usize] * g[sq as usize]) as i32;
        }
    }
}

/// Banded exact field over `out_rect` (reach K = [`reach`] of the band); values outside the band
/// are clamped by `signed_value`. `values` is the whole field, row-major over the map.
#[multiversion(targets = "simd")]
pub(crate) fn banded(wall: &WallMap, out_rect: Rect, k: usize, values: &mut [f32], sat: f32, s: &mut ExactScratch) {
    let (w, h) = (wall.width(), wall.height());
    if out_rect.is_empty() {
        return;
    }
    let cap = (k as u16 + 1).min(255);
    // Columns the row search reads, padded by K on each side (outside the map counts as "none").
    let cx0 = out_rect.x0 as i64 - k as i64;
    // Outputs are computed in whole chunks of 32; the extra ones are ignored.
    let ow = out_rect.width();
    let ow32 = ow.div_ceil(32) * 32;
    let cols = (ow32 + 2 * k).div_ceil(32) * 32;
    // Rows the column sweep needs: the output rows and K + 1 beyond.
    let ry0 = out_rect.y0.saturating_sub(k + 1);
    let ry1 = (out_rect.y1 + k + 1).min(h);
    let rows = ry1 - ry0;
    // Every cell is written by the column sweep before it is read: sized, not filled.
    s.gw16.resize(rows * cols, cap);
    s.gf16.resize(rows * cols, cap);
    let xa = cx0.max(0) as usize;
    let xb = ((cx0 + (ow + 2 * k) as i64) as usize).min(w);
    let off = (xa as i64 - cx0) as usize;
    banded_columns(wall, ry0, rows, xa, xb, off, cols, cap, &mut s.gw16, &mut s.gf16, &mut s.cls);
    // Square, capped at (K+1)², so that dx² + G fits in u16.
    let capsq = (cap as u32 * cap as u32) as u16;
    for plane in [&mut s.gw16, &mut s.gf16] {
        for g in plane.iter_mut() {
            *g = if *g >= cap { capsq } else { *g * *g };
        }
    }
    s.best.resize(ow32, 0);
    s.row_cls.resize(ow32, 0);
    for y in out_rect.y0..out_rect.y1 {
        let gr = (y - ry0) * cols;
        let (gw, gf) = (&s.gw16[gr..gr + cols], &s.gf16[gr..gr + cols]);
        let row = &wall.row(y)[out_rect.x0..out_rect.x1];
        // The classes padded to whole chunks (the padding's results are ignored).
        s.row_cls[..ow].copy_from_slice(row);
        // As in `envelope`, up to the band's reach (beyond it every value clamps anyway).
        search_adaptive::<false>(gw, gf, &s.row_cls, k, &mut s.best[..ow32], k, capsq);
        let vrow = &mut values[y * w + out_rect.x0..y * w + out_rect.x1];
        for ((v, &c), &d2) in vrow.iter_mut().zip(row).zip(&s.best[..ow]) {
            // d2 < 2¹⁶: the f32 square root is exact-rounded, as `sqrt_d2` does.
            let d = if d2 >= capsq { f32::INFINITY } else { (d2 as f32).sqrt() };
            *v = signed_value(c != 0, d, sat);
        }
    }
}

/// Vertical distances (capped at `cap`) to the nearest wall and free pixel for map columns
/// `xa..xb`, rows `ry0..ry0 + rows`, written at column offset `off` of rows `cols` wide (a
/// multiple of 32; columns outside the map stay at `cap`, "no pixel"). Whole chunks of 32 columns
/// at a time, so that even a narrow window is vectorised.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn banded_columns(
    wall: &WallMap,
    ry0: usize,
    rows: usize,
    xa: usize,
    xb: usize,
    off: usize,
    cols: usize,
    cap: u16,
    gw: &mut [u16],
    gf: &mut [u16],
    cls: &mut Vec<u8>,
) {
    const C: usize = 32;
    // Class plane: 0 free, 1 wall, 2 outside the map (a pixel of neither class).
    cls.clear();
    cls.resize(rows * cols, 2);
    for r in 0..rows {
        let src = &wall.row(ry0 + r)[xa..xb];
        for (o, &c) in cls[r * cols + off..r * cols + off + src.len()].iter_mut().zip(src) {
            *o = (c != 0) as u8;
        }
    }
    let step = |c: u8, up_w: u16, up_f: u16| -> (u16, u16) {
        let a = if c == 1 { 0 } else { (up_w + 1).min(cap) };
        let b = if c == 0 { 0 } else { (up_f + 1).min(cap) };
        (a, b)
    };
    for r in 0..rows {
        for x0 in (0..cols).step_by(C) {
            let i = r * cols + x0;
            let c: [u8; C] = cls[i..i + C].try_into().unwrap_or([2; C]);
            let (uw, uf): ([u16; C], [u16; C]) = if r == 0 {
                ([cap; C], [cap; C])
            } else {
                (
                    gw[i - cols..i - cols + C].try_into().unwrap_or([cap; C]),
                    gf[i - cols..i - cols + C].try_into().unwrap_or([cap; C]),
                )
            };
            let (mut a, mut b) = ([cap; C], [cap; C]);
            for k in 0..C {
                (a[k], b[k]) = step(c[k], uw[k], uf[k]);
            }
            gw[i..i + C].copy_from_slice(&a);
            gf[i..i + C].copy_from_slice(&b);
        }
    }
    for r in (0..rows.saturating_sub(1)).rev() {
        for x0 in (0..cols).step_by(C) {
            let i = r * cols + x0;
            let (bw, bf): ([u16; C], [u16; C]) = (
                gw[i + cols..i + cols + C].try_into().unwrap_or([cap; C]),
                gf[i + cols..i + cols + C].try_into().unwrap_or([cap; C]),
            );
            let (mut a, mut b): ([u16; C], [u16; C]) =
                (gw[i..i + C].try_into().unwrap_or([cap; C]), gf[i..i + C].try_into().unwrap_or([cap; C]));
            for k in 0..C {
                a[k] = a[k].min((bw[k] + 1).min(cap));
                b[k] = b[k].min((bf[k] + 1).min(cap));
            }
            gw[i..i + C].copy_from_slice(&a);
            gf[i..i + C].copy_from_slice(&b);
        }
    }
}
