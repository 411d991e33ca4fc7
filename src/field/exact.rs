//! Exact Euclidean distance, the reference every other algorithm is measured against.
//! Unbanded: Felzenszwalb–Huttenlocher (a column pass, then the lower envelope of parabolas along
//! each row), once per class. Inside a band of R px: a windowed exact search (vertical distance
//! per column, then the minimum of dx² + dy² over |dx| <= R + 1), which is vectorised and local, so
//! it also serves the incremental update. Both give the exact squared distance wherever it is
//! inside the band, so they agree bit for bit there.

use multiversion::multiversion;

use super::signed_value;
use crate::terrain::{Rect, WallMap};

/// Largest window half-width for the banded search; wider bands use the envelope.
pub(crate) const MAX_BANDED_REACH: usize = 48;

/// Reusable buffers.
#[derive(Default)]
pub(crate) struct ExactScratch {
    g_wall: Vec<u32>,
    g_free: Vec<u32>,
    d2: Vec<u32>,
    v: Vec<usize>,
    z: Vec<f64>,
    gw16: Vec<u16>,
    gf16: Vec<u16>,
    dw: Vec<u16>,
    df: Vec<u16>,
}

const NONE: u32 = u32::MAX;

/// The band's reach K: any pixel with sdf below R is within distance K of its nearest other pixel.
pub(crate) fn reach(band: f32) -> usize {
    (band + 0.5).ceil() as usize + 1
}

/// Full field, no band or a wide one: Felzenszwalb–Huttenlocher.
pub(crate) fn envelope(wall: &WallMap, out: &mut [f32], sat: f32, s: &mut ExactScratch) {
    let (w, h) = (wall.width(), wall.height());
    s.g_wall.clear();
    s.g_wall.resize(w * h, NONE);
    s.g_free.clear();
    s.g_free.resize(w * h, NONE);
    column_pass(wall, &mut s.g_wall, &mut s.g_free);
    s.d2.clear();
    s.d2.resize(w * h, NONE);
    s.v.resize(w, 0);
    s.z.resize(w + 1, 0.0);
    for y in 0..h {
        let row = wall.row(y);
        let d2 = &mut s.d2[y * w..(y + 1) * w];
        // Free pixels measure to walls, wall pixels to free space.
        row_envelope(&s.g_wall[y * w..(y + 1) * w], row, false, d2, &mut s.v, &mut s.z);
        row_envelope(&s.g_free[y * w..(y + 1) * w], row, true, d2, &mut s.v, &mut s.z);
    }
    for (i, o) in out.iter_mut().enumerate() {
        let d = if s.d2[i] == NONE { f32::INFINITY } else { (s.d2[i] as f64).sqrt() as f32 };
        *o = signed_value(wall.cells()[i] != 0, d, sat);
    }
}

/// Vertical distance to the nearest wall / free pixel in the same column (NONE if the column has
/// none), by a down and an up sweep vectorised across the row.
#[multiversion(targets = "simd")]
fn column_pass(wall: &WallMap, gw: &mut [u32], gf: &mut [u32]) {
    let (w, h) = (wall.width(), wall.height());
    let step = |g: u32| if g == NONE { NONE } else { g + 1 };
    for y in 0..h {
        let row = wall.row(y);
        for x in 0..w {
            let above_w = if y > 0 { step(gw[(y - 1) * w + x]) } else { NONE };
            let above_f = if y > 0 { step(gf[(y - 1) * w + x]) } else { NONE };
            let wall_here = row[x] != 0;
            gw[y * w + x] = if wall_here { 0 } else { above_w };
            gf[y * w + x] = if wall_here { above_f } else { 0 };
        }
    }
    for y in (0..h.saturating_sub(1)).rev() {
        for x in 0..w {
            let bw = step(gw[(y + 1) * w + x]);
            let bf = step(gf[(y + 1) * w + x]);
            let i = y * w + x;
            gw[i] = gw[i].min(bw);
            gf[i] = gf[i].min(bf);
        }
    }
}

/// One row of Felzenszwalb–Huttenlocher: the lower envelope of the parabolas `(x - q)² + g(q)²`
/// over the columns q where `g` is defined, evaluated at the pixels whose class is `want_wall`.
// `q` indexes g and is also the parabola's abscissa.
#[allow(clippy::needless_range_loop)]
fn row_envelope(g: &[u32], row: &[u8], want_wall: bool, d2: &mut [u32], v: &mut [usize], z: &mut [f64]) {
    let n = g.len();
    let f = |q: usize| -> f64 { (g[q] as f64) * (g[q] as f64) };
    let mut k: usize = 0;
    let mut any = false;
    for q in 0..n {
        if g[q] == NONE {
            continue;
        }
        if !any {
            v[0] = q;
            z[0] = f64::NEG_INFINITY;
            z[1] = f64::INFINITY;
            any = true;
            continue;
        }
        let fq = f(q) + (q * q) as f64;
        let intersect =
            |q: usize, fq: f64, p: usize| (fq - (f(p) + (p * p) as f64)) / (2.0 * q as f64 - 2.0 * p as f64);
        // z[0] is -inf, so the loop always stops at k = 0 at the latest.
        let mut s = intersect(q, fq, v[k]);
        while s <= z[k] {
            k -= 1;
            s = intersect(q, fq, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    if !any {
        return;
    }
    let mut k = 0;
    for x in 0..n {
        while z[k + 1] < x as f64 {
            k += 1;
        }
        if (row[x] != 0) == want_wall {
            let dx = x.abs_diff(v[k]) as u64;
            let gv = g[v[k]] as u64;
            d2[x] = (dx * dx + gv * gv).min(NONE as u64 - 1) as u32;
        }
    }
}

/// Banded exact field over `out_rect` (reach K = [`reach`] of the band); values outside the band
/// are clamped by `signed_value`. `values` is the whole field, row-major over the map.
pub(crate) fn banded(wall: &WallMap, out_rect: Rect, k: usize, values: &mut [f32], sat: f32, s: &mut ExactScratch) {
    let (w, h) = (wall.width(), wall.height());
    if out_rect.is_empty() {
        return;
    }
    let cap = (k as u16 + 1).min(255);
    // Columns the row search reads, padded by K on each side (outside the map counts as "none").
    let cx0 = out_rect.x0 as i64 - k as i64;
    let cols = out_rect.width() + 2 * k;
    // Rows the column sweep needs: the output rows and K + 1 beyond.
    let ry0 = out_rect.y0.saturating_sub(k + 1);
    let ry1 = (out_rect.y1 + k + 1).min(h);
    let rows = ry1 - ry0;
    s.gw16.clear();
    s.gw16.resize(rows * cols, cap);
    s.gf16.clear();
    s.gf16.resize(rows * cols, cap);
    let xa = cx0.max(0) as usize;
    let xb = ((cx0 + cols as i64) as usize).min(w);
    let off = (xa as i64 - cx0) as usize;
    banded_columns(wall, ry0, rows, xa, xb, off, cols, cap, &mut s.gw16, &mut s.gf16);
    // Square, capped at (K+1)², so that dx² + G fits in u16.
    let capsq = (cap as u32 * cap as u32) as u16;
    for g in s.gw16.iter_mut().chain(s.gf16.iter_mut()) {
        *g = if *g >= cap { capsq } else { *g * *g };
    }
    let ow = out_rect.width();
    s.dw.resize(ow, 0);
    s.df.resize(ow, 0);
    for y in out_rect.y0..out_rect.y1 {
        let gr = (y - ry0) * cols;
        banded_row(&s.gw16[gr..gr + cols], &s.gf16[gr..gr + cols], k, capsq, &mut s.dw, &mut s.df);
        let row = wall.row(y);
        let vrow = &mut values[y * w + out_rect.x0..y * w + out_rect.x1];
        for (i, v) in vrow.iter_mut().enumerate() {
            let is_wall = row[out_rect.x0 + i] != 0;
            let d2 = if is_wall { s.df[i] } else { s.dw[i] };
            let d = if d2 >= capsq { f32::INFINITY } else { (d2 as f32).sqrt() };
            *v = signed_value(is_wall, d, sat);
        }
    }
}

/// Vertical distances (capped at `cap`) to the nearest wall and free pixel for map columns
/// `xa..xb`, rows `ry0..ry0 + rows`, written at column offset `off` of rows `cols` wide.
#[allow(clippy::too_many_arguments)]
#[multiversion(targets = "simd")]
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
) {
    let n = xb - xa;
    for r in 0..rows {
        let src = &wall.row(ry0 + r)[xa..xb];
        let (prev_w, cur_w) = gw.split_at_mut(r * cols);
        let (prev_f, cur_f) = gf.split_at_mut(r * cols);
        let cur_w = &mut cur_w[off..off + n];
        let cur_f = &mut cur_f[off..off + n];
        if r == 0 {
            for ((a, b), &c) in cur_w.iter_mut().zip(cur_f.iter_mut()).zip(src) {
                *a = if c != 0 { 0 } else { cap };
                *b = if c != 0 { cap } else { 0 };
            }
        } else {
            let pw = &prev_w[(r - 1) * cols + off..(r - 1) * cols + off + n];
            let pf = &prev_f[(r - 1) * cols + off..(r - 1) * cols + off + n];
            for ((((a, b), &c), &u), &v) in cur_w.iter_mut().zip(cur_f.iter_mut()).zip(src).zip(pw).zip(pf) {
                *a = if c != 0 { 0 } else { (u + 1).min(cap) };
                *b = if c != 0 { (v + 1).min(cap) } else { 0 };
            }
        }
    }
    for r in (0..rows.saturating_sub(1)).rev() {
        let (head_w, below_w) = gw.split_at_mut((r + 1) * cols);
        let (head_f, below_f) = gf.split_at_mut((r + 1) * cols);
        let cw = &mut head_w[r * cols + off..r * cols + off + n];
        let cf = &mut head_f[r * cols + off..r * cols + off + n];
        for (((a, b), &u), &v) in
            cw.iter_mut().zip(cf.iter_mut()).zip(&below_w[off..off + n]).zip(&below_f[off..off + n])
        {
            *a = (*a).min((u + 1).min(cap));
            *b = (*b).min((v + 1).min(cap));
        }
    }
}

/// `dw[x] = min over |dx| <= k of dx² + gw[x + k + dx]` (and the same for `df`): the exact search
/// along the row, vectorised across x, one pass per offset.
#[multiversion(targets = "simd")]
fn banded_row(gw: &[u16], gf: &[u16], k: usize, capsq: u16, dw: &mut [u16], df: &mut [u16]) {
    let n = dw.len();
    dw.fill(capsq);
    df.fill(capsq);
    for j in 0..=2 * k {
        let dx = j as i64 - k as i64;
        let sq = (dx * dx) as u16;
        for (((a, b), &u), &v) in dw.iter_mut().zip(df.iter_mut()).zip(&gw[j..j + n]).zip(&gf[j..j + n]) {
            *a = (*a).min(u.saturating_add(sq));
            *b = (*b).min(v.saturating_add(sq));
        }
    }
}
