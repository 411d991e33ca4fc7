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
        Taps { forward: forward.to_vec(), all, horizontal }
    }

    pub fn from_mask(mask: &Mask) -> Self {
        let fwd: Vec<(i32, i32, C)> = mask.taps.iter().map(|&(dx, dy, w)| (dx, dy, C::from_weight(w))).collect();
        Self::new(&fwd, C::from_weight(mask.horizontal))
    }
}

/// Padding around the window, in cells: the largest mask radius (7×7 reaches 3).
const PAD: usize = 3;
/// Cells per chunk of the distance passes (one AVX-512 register of u16).
const CHUNK: usize = 32;
/// Bytes per chunk of the seeding pass.
const SEED_CHUNK: usize = 64;

/// Scratch of [`transform`]. The distance cells are padded by [`PAD`] cells of "no path" on every
/// side (and the rows rounded up to whole chunks), so that every tap reads inside the buffer and
/// the inner loops need no bounds logic. A path through padding is never shorter than the
/// straight one between its ends, so padding cannot change a minimum.
pub(crate) struct Buffers<C> {
    d: Vec<C>,
    stride: usize,
    tmp: Vec<C>,
    cls: Vec<u8>,
}

impl<C> Default for Buffers<C> {
    fn default() -> Self {
        Buffers { d: Vec::new(), stride: 0, tmp: Vec::new(), cls: Vec::new() }
    }
}

impl<C: Cell> Buffers<C> {
    /// The real cells of window row `wy` after [`transform`].
    pub fn row(&self, wy: usize, ww: usize) -> &[C] {
        let o = (wy + PAD) * self.stride + PAD;
        &self.d[o..o + ww]
    }
}

fn round_up(n: usize, m: usize) -> usize {
    n.div_ceil(m) * m
}

/// Runs seed + sweeps over `win` (a rectangle of `wall`), leaving in the buffers (see
/// [`Buffers::row`]) each pixel's chamfer distance to the nearest other-class pixel, in cell
/// units. Seeds look at the whole map, so a window sees exactly the seeds a full compute sees.
pub(crate) fn transform<C: Cell>(wall: &WallMap, win: Rect, taps: &Taps<C>, b: &mut Buffers<C>) {
    let (ww, wh) = (win.width(), win.height());
    b.stride = PAD + round_up(ww, CHUNK) + PAD;
    b.d.clear();
    b.d.resize(b.stride * (wh + 2 * PAD), C::INF);
    b.tmp.clear();
    b.tmp.resize(b.stride, C::INF);
    seed(wall, win, taps, b);
    sweep(&mut b.d, b.stride, ww, wh, &taps.forward, taps.horizontal, &mut b.tmp);
}

/// Seeds every window pixel with the cheapest mask step that reaches a pixel of the other class.
/// Works on bytes (64 lanes) over a class map of the window plus [`PAD`] (0 free, 1 wall, 2 outside
/// the map, which differs from neither): each pixel keeps the cheapest such step's weight (integer
/// cells) or its index in `taps.all`, which is sorted by weight (f32 cells).
fn seed<C: Cell>(wall: &WallMap, win: Rect, taps: &Taps<C>, b: &mut Buffers<C>) {
    let (w, h) = (wall.width() as i64, wall.height() as i64);
    let (ww, wh) = (win.width(), win.height());
    let cs = PAD + round_up(ww, SEED_CHUNK) + PAD;
    b.cls.clear();
    b.cls.resize(cs * (wh + 2 * PAD), 2);
    let x_lo = (win.x0 as i64 - PAD as i64).max(0);
    let x_hi = (win.x1 as i64 + PAD as i64).min(w);
    for cy in 0..wh + 2 * PAD {
        let y = win.y0 as i64 + cy as i64 - PAD as i64;
        if y < 0 || y >= h || x_lo >= x_hi {
            continue;
        }
        let src = &wall.row(y as usize)[x_lo as usize..x_hi as usize];
        let o = cy * cs + (x_lo - (win.x0 as i64 - PAD as i64)) as usize;
        classify(src, &mut b.cls[o..o + src.len()]);
    }
    let mut codes = [(0isize, 0u8); 64];
    for (c, &(dx, dy, wt)) in codes.iter_mut().zip(&taps.all) {
        let k = taps.all.iter().position(|t| t.0 == dx && t.1 == dy).unwrap_or(0);
        *c = (dy as isize * cs as isize + dx as isize, if C::SEED_BY_WEIGHT { wt_byte(wt) } else { k as u8 });
    }
    let codes = &codes[..taps.all.len().min(64)];
    let mut lut = [C::INF; 64];
    for (l, t) in lut.iter_mut().zip(&taps.all) {
        *l = t.2;
    }
    seed_rows(&b.cls, cs, ww, wh, codes, &lut, &mut b.d, b.stride);
}

#[multiversion(targets = "simd")]
fn classify(cells: &[u8], out: &mut [u8]) {
    for (o, &c) in out.iter_mut().zip(cells) {
        *o = (c != 0) as u8;
    }
}

#[allow(clippy::too_many_arguments)]
#[multiversion(targets = "simd")]
fn seed_rows<C: Cell>(
    cls: &[u8],
    cs: usize,
    ww: usize,
    wh: usize,
    codes: &[(isize, u8)],
    lut: &[C; 64],
    d: &mut [C],
    stride: usize,
) {
    for wy in 0..wh {
        let base = (wy + PAD) * cs + PAD;
        for x0 in (0..ww).step_by(SEED_CHUNK) {
            let p: &[u8; SEED_CHUNK] = cls[base + x0..base + x0 + SEED_CHUNK].try_into().unwrap_or(&[2; SEED_CHUNK]);
            let mut s = [u8::MAX; SEED_CHUNK];
            for &(off, code) in codes {
                let o = (base + x0) as isize + off;
                let n: &[u8; SEED_CHUNK] =
                    cls[o as usize..o as usize + SEED_CHUNK].try_into().unwrap_or(&[2; SEED_CHUNK]);
                for i in 0..SEED_CHUNK {
                    let cand = if (p[i] ^ n[i]) == 1 { code } else { u8::MAX };
                    s[i] = s[i].min(cand);
                }
            }
            let n = SEED_CHUNK.min(ww - x0);
            let drow = &mut d[(wy + PAD) * stride + PAD + x0..][..n];
            for (o, &c) in drow.iter_mut().zip(&s[..n]) {
                *o = if c == u8::MAX {
                    C::INF
                } else if C::SEED_BY_WEIGHT {
                    C::from_byte(c)
                } else {
                    lut[(c & 63) as usize]
                };
            }
        }
    }
}

/// An integer mask weight as a seed byte (all masks here weigh below 255).
fn wt_byte<C: Cell>(w: C) -> u8 {
    let f = w.as_f32();
    if (0.0..255.0).contains(&f) { f as u8 } else { u8::MAX - 1 }
}

/// The sweeps. Integer cells: a downward pass with the taps from rows above, an upward pass with
/// the mirrored taps, then the row chains — every row's chain independent of the others, so they
/// overlap instead of waiting on each other. This order reaches every chamfer optimum: an optimal
/// path uses the two mask steps that bracket its direction, and two such steps are never one
/// downward and one upward (horizontal steps lie between), so the path can be taken as its
/// downward moves, then its upward moves, then its horizontal ones, without leaving the
/// rectangle spanned by its ends. Integer sums do not depend on the order, so this is exactly the
/// textbook two-pass result. f32 cells keep the textbook raster order (chain inside each row), so
/// that their rounding is the textbook's too.
#[allow(clippy::too_many_arguments)]
#[multiversion(targets = "simd")]
fn sweep<C: Cell>(
    d: &mut [C],
    stride: usize,
    ww: usize,
    wh: usize,
    forward: &[(i32, i32, C)],
    horizontal: C,
    tmp: &mut [C],
) {
    let raster = !C::SEED_BY_WEIGHT;
    let width = round_up(ww, CHUNK);
    let down: Vec<(isize, C)> =
        forward.iter().map(|&(dx, dy, w)| (dy as isize * stride as isize + dx as isize, w)).collect();
    for wy in 0..wh {
        let r = (wy + PAD) * stride + PAD;
        taps_row(d, r, width, &down, 1);
        if raster {
            C::chain_forward(&mut d[r..r + ww], horizontal, tmp);
        }
    }
    for wy in (0..wh).rev() {
        let r = (wy + PAD) * stride + PAD;
        taps_row(d, r, width, &down, -1);
        if raster {
            C::chain_backward(&mut d[r..r + ww], horizontal, tmp);
        }
    }
    if !raster {
        C::chain_rows(d, PAD * stride + PAD, stride, wh, ww, horizontal, tmp);
    }
}

/// One row of a vertical pass: `d[r + x] = min(d[r + x], d[r + x + sign·off] + w)` over all taps,
/// a chunk at a time so the row stays in registers while the taps stream past.
#[inline(always)]
fn taps_row<C: Cell>(d: &mut [C], r: usize, width: usize, taps: &[(isize, C)], sign: isize) {
    for x0 in (0..width).step_by(CHUNK) {
        let at = r + x0;
        let mut v: [C; CHUNK] = [C::INF; CHUNK];
        v.copy_from_slice(&d[at..at + CHUNK]);
        for &(off, w) in taps {
            let s = (at as isize + sign * off) as usize;
            let src = &d[s..s + CHUNK];
            for i in 0..CHUNK {
                v[i] = v[i].min_of(src[i].plus(w));
            }
        }
        d[at..at + CHUNK].copy_from_slice(&v);
    }
}
