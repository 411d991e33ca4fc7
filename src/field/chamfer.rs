//! The chamfer kernel shared by the chamfer family (Manhattan, 3-4, 5-7-11, 7×7, Euclidean 3×3):
//! seed, forward sweep, backward sweep over a window of the wall map. Each algorithm's file only
//! supplies its mask. The same kernel serves full computes (window = whole map) and incremental
//! updates (a window around the edit), which is what makes the two bit-identical.
//!
//! One transform gives the signed field: a pixel next to a pixel of the other class (within the
//! mask) is seeded with that step's weight, and the sweeps take the minimum over paths from the
//! seeds. The nearest other-class pixel of a pixel is always reached by a path whose inner pixels
//! are of its own class, so this equals the chamfer distance to the nearest other-class pixel.

use multiversion::multiversion;

use super::cell::Cell;
use crate::terrain::{Rect, WallMap};

/// A chamfer mask: integer weights and the scale that turns them into pixels.
#[derive(Debug)]
pub(crate) struct Mask {
    /// Distance units per pixel (the axial weight divides by it).
    pub scale: u32,
    /// The weight of the horizontal neighbour (-1, 0).
    pub horizontal: u32,
    /// The forward half of the mask without (-1, 0): every offset has `dy < 0`.
    pub taps: &'static [(i32, i32, u32)],
}

/// Converts a mask's taps to cell units: (forward taps, all offsets for seeding, horizontal).
pub(crate) struct Taps<C> {
    pub forward: Vec<(i32, i32, C)>,
    pub all: Vec<(i32, i32, C)>,
    pub horizontal: C,
}

impl<C: Cell> Taps<C> {
    pub fn new(forward: &[(i32, i32, C)], horizontal: C) -> Self {
        let mut all: Vec<(i32, i32, C)> = vec![(-1, 0, horizontal), (1, 0, horizontal)];
        for &(dx, dy, w) in forward {
            all.push((dx, dy, w));
            all.push((-dx, -dy, w));
        }
        // Cheapest first, so the seeding min is mostly settled early (order does not change it).
        all.sort_by(|a, b| a.2.partial_cmp(&b.2).unwrap_or(std::cmp::Ordering::Equal));
        Taps {
            forward: forward.to_vec(),
            all,
            horizontal,
        }
    }

    pub fn from_mask(mask: &Mask) -> Self {
        let fwd: Vec<(i32, i32, C)> = mask
            .taps
            .iter()
            .map(|&(dx, dy, w)| (dx, dy, C::from_weight(w)))
            .collect();
        Self::new(&fwd, C::from_weight(mask.horizontal))
    }
}

/// Runs seed + both sweeps over `win` (a rectangle of `wall`), leaving in `d` (row-major over the
/// window) each pixel's chamfer distance to the nearest other-class pixel, in cell units.
/// Seeds look at the whole map, so a window sees exactly the seeds a full compute sees.
pub(crate) fn transform<C: Cell>(
    wall: &WallMap,
    win: Rect,
    taps: &Taps<C>,
    d: &mut Vec<C>,
    tmp: &mut Vec<C>,
) {
    let (ww, wh) = (win.width(), win.height());
    d.clear();
    d.resize(ww * wh, C::INF);
    tmp.clear();
    tmp.resize(ww, C::INF);
    seed(wall, win, &taps.all, d);
    sweep(d, ww, wh, &taps.forward, taps.horizontal, tmp);
}

#[multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512vl+avx2+avx+sse4.1",
    "x86_64+avx2+avx+sse4.1"
))]
fn seed<C: Cell>(wall: &WallMap, win: Rect, all: &[(i32, i32, C)], d: &mut [C]) {
    let (w, h) = (wall.width() as i64, wall.height() as i64);
    let ww = win.width();
    for (wy, drow) in d.chunks_exact_mut(ww).enumerate() {
        let y = (win.y0 + wy) as i64;
        let row = &wall.row(y as usize)[win.x0..win.x1];
        for &(dx, dy, wt) in all {
            let ny = y + dy as i64;
            if ny < 0 || ny >= h {
                continue;
            }
            let nrow = wall.row(ny as usize);
            // Window columns whose neighbour x + dx lies inside the map.
            let lo = (-(dx as i64) - win.x0 as i64).clamp(0, ww as i64) as usize;
            let hi = (w - dx as i64 - win.x0 as i64).clamp(0, ww as i64) as usize;
            if lo >= hi {
                continue;
            }
            let nx0 = (win.x0 as i64 + lo as i64 + dx as i64) as usize;
            let nseg = &nrow[nx0..nx0 + (hi - lo)];
            for ((dv, &c), &n) in drow[lo..hi].iter_mut().zip(&row[lo..hi]).zip(nseg) {
                let other = (c == 0) != (n == 0);
                let cand = if other { wt } else { C::INF };
                *dv = dv.min_of(cand);
            }
        }
    }
}

#[multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512vl+avx2+avx+sse4.1",
    "x86_64+avx2+avx+sse4.1"
))]
fn sweep<C: Cell>(
    d: &mut [C],
    ww: usize,
    wh: usize,
    forward: &[(i32, i32, C)],
    horizontal: C,
    tmp: &mut [C],
) {
    // Forward: rows top to bottom; taps from rows above, then the left-to-right chain.
    for wy in 0..wh {
        let (above, rest) = d.split_at_mut(wy * ww);
        let row = &mut rest[..ww];
        for &(dx, dy, wt) in forward {
            let sy = wy as i64 + dy as i64;
            if sy < 0 {
                continue;
            }
            let src = &above[sy as usize * ww..(sy as usize + 1) * ww];
            apply_tap(row, src, dx as i64, wt);
        }
        C::chain_forward(row, horizontal, tmp);
    }
    // Backward: rows bottom to top; mirrored taps from rows below, then the right-to-left chain.
    for wy in (0..wh).rev() {
        let (head, below) = d.split_at_mut((wy + 1) * ww);
        let row = &mut head[wy * ww..];
        for &(dx, dy, wt) in forward {
            let sy = wy as i64 - dy as i64;
            if sy >= wh as i64 {
                continue;
            }
            let off = (sy as usize - wy - 1) * ww;
            let src = &below[off..off + ww];
            apply_tap(row, src, -(dx as i64), wt);
        }
        C::chain_backward(row, horizontal, tmp);
    }
}

/// `row[x] = min(row[x], src[x + dx] + wt)` wherever `x + dx` is inside the row.
#[inline(always)]
fn apply_tap<C: Cell>(row: &mut [C], src: &[C], dx: i64, wt: C) {
    let n = row.len() as i64;
    let lo = (-dx).clamp(0, n) as usize;
    let hi = (n - dx).clamp(0, n) as usize;
    if lo >= hi {
        return;
    }
    let s0 = (lo as i64 + dx) as usize;
    for (r, &s) in row[lo..hi].iter_mut().zip(&src[s0..s0 + (hi - lo)]) {
        *r = r.min_of(s.plus(wt));
    }
}
