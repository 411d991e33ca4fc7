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
use super::seed_bits::SeedBits;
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

/// A mask's taps in cell units: the forward taps, every step grouped by weight (cheapest first,
/// for seeding), and the horizontal weight.
pub(crate) struct Taps<C> {
    pub forward: Vec<(i32, i32, C)>,
    pub weights: Vec<C>,
    pub steps: Vec<Vec<(i32, i32)>>,
    pub horizontal: C,
}

impl<C: Cell> Taps<C> {
    pub fn new(forward: &[(i32, i32, C)], horizontal: C) -> Self {
        let mut all: Vec<(i32, i32, C)> = vec![(-1, 0, horizontal), (1, 0, horizontal)];
        for &(dx, dy, w) in forward {
            all.push((dx, dy, w));
            all.push((-dx, -dy, w));
        }
        all.sort_by(|a, b| a.2.partial_cmp(&b.2).unwrap_or(std::cmp::Ordering::Equal));
        let mut weights: Vec<C> = Vec::new();
        let mut steps: Vec<Vec<(i32, i32)>> = Vec::new();
        for (dx, dy, w) in all {
            if weights.last() != Some(&w) {
                weights.push(w);
                steps.push(Vec::new());
            }
            if let Some(s) = steps.last_mut() {
                s.push((dx, dy));
            }
        }
        Taps { forward: forward.to_vec(), weights, steps, horizontal }
    }

    pub fn from_mask(mask: &Mask) -> Self {
        let fwd: Vec<(i32, i32, C)> = mask.taps.iter().map(|&(dx, dy, w)| (dx, dy, C::from_weight(w))).collect();
        Self::new(&fwd, C::from_weight(mask.horizontal))
    }
}

/// Padding around the window, in cells: the largest mask radius (7×7 reaches 3).
pub(crate) const PAD: usize = 3;
/// Cells of "no path" left and right of a row of cells: a whole chunk, so that with an aligned
/// buffer start every row's chunks are 64-byte aligned and the straight-down taps never split a
/// cache line.
pub(crate) const COLPAD: usize = CHUNK;
/// Cells per chunk of the distance passes (one AVX-512 register of u16).
pub(crate) const CHUNK: usize = 32;

/// Scratch of [`transform`]. The distance cells are padded by [`PAD`] rows and [`COLPAD`] columns
/// of "no path" (and the rows rounded up to whole chunks), so that every tap reads inside the buffer and
/// the inner loops need no bounds logic. A path through padding is never shorter than the
/// straight one between its ends, so padding cannot change a minimum. Nothing writes the padding,
/// so it is filled only when the buffer's shape changes.
pub(crate) struct Buffers<C> {
    d: Vec<C>,
    stride: usize,
    /// Where the cells start in `d` (the first 64-byte boundary).
    off: usize,
    /// (stride, padded rows) of the last fill of `d`.
    shape: (usize, usize),
    tmp: Vec<C>,
    bits: SeedBits,
    /// Run the textbook passes ([`pass_n`]) even where a faster kernel fits (`Cell::raster_pass`):
    /// what the tests hold those kernels to.
    textbook: bool,
}

impl<C> Default for Buffers<C> {
    fn default() -> Self {
        Buffers {
            d: Vec::new(),
            stride: 0,
            off: 0,
            shape: (0, 0),
            tmp: Vec::new(),
            bits: SeedBits::default(),
            textbook: false,
        }
    }
}

impl<C: Cell> Buffers<C> {
    /// The real cells of window row `wy` after [`transform`].
    pub fn row(&self, wy: usize, ww: usize) -> &[C] {
        let o = self.off + (wy + PAD) * self.stride + COLPAD;
        &self.d[o..o + ww]
    }
}

pub(crate) fn round_up(n: usize, m: usize) -> usize {
    n.div_ceil(m) * m
}

/// Known distances for the cells of a window outside `inner`: the field before an edit, whose
/// values there the edit cannot change.
pub(crate) struct Ring<'a> {
    /// The rectangle the transform must compute; the window's cells around it are pinned.
    pub inner: Rect,
    /// The field's values (row-major, `width` per row).
    pub values: &'a [f32],
    pub width: usize,
    /// Cell units per pixel.
    pub scale: f32,
    /// The field's saturation: a value this large pins "no path".
    pub sat: f32,
}

/// The largest step of a mask (L∞, px): how far a window must reach beyond a pinned ring's
/// inside for every tap of the inside to read the window.
pub(crate) fn radius<C>(taps: &Taps<C>) -> usize {
    taps.forward.iter().map(|&(dx, dy, _)| dx.unsigned_abs().max(dy.unsigned_abs()) as usize).fold(1, usize::max)
}

/// Runs seed + sweeps over `win` (a rectangle of `wall`), leaving in the buffers (see
/// [`Buffers::row`]) each pixel's chamfer distance to the nearest other-class pixel, in cell
/// units. Seeds look at the whole map, so a window sees exactly the seeds a full compute sees.
///
/// With a `ring`, the cells of `win` outside `ring.inner` start from known distances instead of
/// the seeds. Then `win` need only reach the mask's [`radius`] beyond `inner` for `inner` to
/// come out exactly as in a full compute, instead of the band's reach. Integer cells: a shortest
/// path from a seed outside `win` into `inner` crosses the ring in steps no longer than the
/// radius, so it passes a ring cell, whose pinned distance is the length of the path's part up
/// to it (sub-paths of shortest paths are shortest), and every pinned value is a real distance,
/// so none undercuts one. f32 cells keep the textbook raster sweep's rounding, which is not a
/// shortest path: each pass's value at a pixel is the same minimum of the same f32 sums as in a
/// full compute, as long as every neighbour it reads holds its full compute's value for that
/// pass. So the ring holds the forward pass's values (kept in `fwd`, the map's plane of them)
/// for the forward pass and the field's for the backward one. Saturated values pin "no path":
/// whatever they reach saturates anyway (sums only grow).
///
/// With `fwd` (f32 cells), the forward pass's values of `ring.inner` (or of `win`, with no ring)
/// are saved into it, for the next update.
pub(crate) fn transform<C: Cell>(
    wall: &WallMap,
    win: Rect,
    taps: &Taps<C>,
    b: &mut Buffers<C>,
    ring: Option<&Ring>,
    fwd: Option<&mut [f32]>,
) {
    let (ww, wh) = (win.width(), win.height());
    b.stride = COLPAD + round_up(ww, CHUNK) + COLPAD;
    let shape = (b.stride, wh + 2 * PAD);
    if b.shape != shape {
        b.d.clear();
        b.d.resize(shape.0 * shape.1 + CHUNK, C::INF);
        b.shape = shape;
        // The first cell at a 64-byte boundary (a cell's size divides 64).
        let misalign = b.d.as_ptr() as usize % 64;
        b.off = if misalign == 0 { 0 } else { (64 - misalign) / std::mem::size_of::<C>() };
    }
    let d = &mut b.d[b.off..b.off + shape.0 * shape.1];
    // A row for the portable chains; 32 rows' columns for the transposed one.
    let t = b.stride * CHUNK;
    if b.tmp.len() != t {
        b.tmp.clear();
        b.tmp.resize(t, C::INF);
    }
    b.bits.compute(wall, win, &taps.steps);
    C::write_seeds(&b.bits, &taps.weights, ww, wh, d, b.stride);
    let (st, t, textbook) = (b.stride, &mut b.tmp[..], b.textbook);
    assert!(C::EXACT_SUMS || ring.is_none() || fwd.is_some(), "an f32 ring needs the forward plane");
    assert!(fwd.as_ref().is_none_or(|f| f.len() == wall.width() * wall.height()), "the forward plane is the map's");
    if let Some(r) = ring {
        match fwd.as_deref() {
            Some(plane) if !C::EXACT_SUMS => {
                // A stored forward value x is a distance as the field would store it, x - 0.5
                // (exact in f32 for x >= 0.5, which every distance is).
                pin_ring(r, win, plane, d, st, |x| ring_cell::<C>(x - 0.5, 1.0, r.sat));
            }
            _ => pin_ring(r, win, r.values, d, st, |v| ring_cell::<C>(v, r.scale, r.sat)),
        }
    }
    pass::<C>(d, st, ww, wh, taps, t, true, textbook);
    if !C::EXACT_SUMS {
        if let Some(plane) = fwd {
            let save = ring.map_or(win, |r| r.inner);
            let width = wall.width();
            for y in save.y0..save.y1 {
                let o = (y - win.y0 + PAD) * st + COLPAD + save.x0 - win.x0;
                for (p, c) in plane[y * width + save.x0..y * width + save.x1].iter_mut().zip(&d[o..o + save.width()]) {
                    *p = c.as_f32();
                }
            }
        }
        if let Some(r) = ring {
            pin_ring(r, win, r.values, d, st, |v| ring_cell::<C>(v, r.scale, r.sat));
        }
    }
    pass::<C>(d, st, ww, wh, taps, t, false, textbook);
    if C::EXACT_SUMS {
        // The chains run over whole chunks: the cells past the window's width (seeded "no path")
        // only offer paths through pixels beside the window, never shorter than one inside it,
        // and whole chunks let every window take the transposed chains.
        C::chain_rows(d, PAD * st + COLPAD, st, wh, round_up(ww, CHUNK), taps.horizontal, t);
    }
}

/// One vertical pass ([`pass_n`]) with the mask's own tap count, or f32 cells' faster raster
/// kernel where one fits (unless `textbook`).
#[allow(clippy::too_many_arguments)]
fn pass<C: Cell>(
    d: &mut [C],
    st: usize,
    ww: usize,
    wh: usize,
    taps: &Taps<C>,
    t: &mut [C],
    down: bool,
    textbook: bool,
) {
    let (f, h) = (&taps.forward[..], taps.horizontal);
    if C::EXACT_SUMS {
        // Integer cells run each shipped mask with its own tap count (a padding tap costs a
        // load, an add and a min per chunk like a real one).
        match f.len() {
            0 | 1 => pass_n::<C, 1>(d, st, ww, wh, f, h, t, down),
            2 | 3 => pass_n::<C, 3>(d, st, ww, wh, f, h, t, down),
            4..=7 => pass_n::<C, 7>(d, st, ww, wh, f, h, t, down),
            8..=15 => pass_n::<C, 15>(d, st, ww, wh, f, h, t, down),
            _ => pass_n::<C, 16>(d, st, ww, wh, f, h, t, down),
        }
    } else if textbook || !C::raster_pass(d, PAD * st + COLPAD, st, (ww, wh), f, h, down, t) {
        // f32 cells (Euclid 3×3, three taps) keep the padded counts: with exactly three, its
        // incremental update measured slower (r16 24.7 -> 26.9 us, Zen 2).
        match f.len() {
            0 | 1 => pass_n::<C, 1>(d, st, ww, wh, f, h, t, down),
            2..=4 => pass_n::<C, 4>(d, st, ww, wh, f, h, t, down),
            5..=8 => pass_n::<C, 8>(d, st, ww, wh, f, h, t, down),
            _ => pass_n::<C, 16>(d, st, ww, wh, f, h, t, down),
        }
    }
}

/// Writes distances from `src` (row-major, `ring.width` per row), mapped to cells by `cell`,
/// into the window's cells outside `ring.inner`.
fn pin_ring<C: Cell>(ring: &Ring, win: Rect, src: &[f32], d: &mut [C], stride: usize, cell: impl Fn(f32) -> C) {
    let inner = ring.inner;
    for y in win.y0..win.y1 {
        let row = &mut d[(y - win.y0 + PAD) * stride + COLPAD..][..win.width()];
        let values = &src[y * ring.width + win.x0..y * ring.width + win.x1];
        let inside = (inner.y0..inner.y1).contains(&y);
        let (a, b) = if inside { (inner.x0 - win.x0, inner.x1 - win.x0) } else { (0, 0) };
        for (c, &v) in row[..a].iter_mut().zip(&values[..a]) {
            *c = cell(v);
        }
        let (row, values) = if inside { (&mut row[b..], &values[b..]) } else { (row, values) };
        for (c, &v) in row.iter_mut().zip(values) {
            *c = cell(v);
        }
    }
}

/// A stored field value back in cell units. The value is `units / scale - 0.5` (sign aside),
/// rounded twice in f32: far closer than half a unit to the true sum for any distance a band
/// allows, so rounding recovers an integer sum exactly (f32 cells: scale 1, and `d - 0.5` is
/// exact for every distance `d >= 0.5`, so adding the half back gives `d`). A saturated value
/// gives "no path": every path through it is at least as long, so whatever it would reach
/// saturates anyway.
#[inline(always)]
pub(crate) fn ring_cell<C: Cell>(value: f32, scale: f32, sat: f32) -> C {
    let v = value.abs();
    if v < sat { C::from_units((v + 0.5) * scale) } else { C::INF }
}

/// Seeds every window pixel (and the cells up to the next whole chunk) from the seed bits: the
/// weight of its cheapest step to the other class, or "no path".
#[multiversion(targets = "simd")]
pub(crate) fn write_seeds<C: Cell>(bits: &SeedBits, weights: &[C], ww: usize, wh: usize, d: &mut [C], stride: usize) {
    let width = round_up(ww, CHUNK);
    for wy in 0..wh {
        let row = &mut d[(wy + PAD) * stride + COLPAD..][..width];
        for (ci, chunk) in row.chunks_exact_mut(CHUNK).enumerate() {
            let x0 = ci * CHUNK;
            let keep = if x0 + CHUNK > ww { (1u32 << (ww - x0)) - 1 } else { !0 };
            let mut v = [C::INF; CHUNK];
            // Dearest first, so the cheapest step's weight is the one left.
            for (c, &w) in weights.iter().enumerate().rev() {
                let m = (bits.word(c, wy, x0 / 64) >> (x0 % 64)) as u32 & keep;
                for (i, v) in v.iter_mut().enumerate() {
                    if (m >> i) & 1 != 0 {
                        *v = w;
                    }
                }
            }
            chunk.copy_from_slice(&v);
        }
    }
}

/// One vertical pass of the sweeps (`down`: from the top, with the taps from rows above; else
/// from the bottom, with the mirrored taps). Integer cells: the downward pass, the upward pass,
/// then the row chains ([`transform`] runs those) — every row's chain independent of the
/// others, so they overlap instead of waiting on each other. This order reaches every chamfer
/// optimum: an optimal path uses the two mask steps that bracket its direction, and two such
/// steps are never one downward and one upward (horizontal steps lie between), so the path can
/// be taken as its downward moves, then its upward moves, then its horizontal ones, without
/// leaving the rectangle spanned by its ends. Integer sums do not depend on the order, so this
/// is exactly the textbook two-pass result. f32 cells keep the textbook raster order (each
/// row's chain right after its taps, in the pass), so that their rounding is the textbook's too.
///
/// The taps are padded to `N` by taps of weight "no path", which change no minimum: a fixed tap
/// count unrolls the tap loop (the shipped masks have 1, 3, 7 and 15 taps, each run with its own
/// count, as a padding tap costs a load, an add and a min per chunk like a real one).
#[allow(clippy::too_many_arguments)]
#[multiversion(targets = "simd")]
fn pass_n<C: Cell, const N: usize>(
    d: &mut [C],
    stride: usize,
    ww: usize,
    wh: usize,
    forward: &[(i32, i32, C)],
    horizontal: C,
    tmp: &mut [C],
    down: bool,
) {
    let raster = !C::EXACT_SUMS;
    let width = round_up(ww, CHUNK);
    assert!(forward.len() <= N, "at most N taps");
    let mut offs = [0isize; N];
    let mut ws = [C::INF; N];
    for (k, &(dx, dy, w)) in forward.iter().enumerate() {
        // Taps reach at most PAD rows up and COLPAD columns aside, inside the padding.
        assert!((-(PAD as i32)..0).contains(&dy) && dx.unsigned_abs() as usize <= COLPAD, "tap inside the padding");
        offs[k] = dy as isize * stride as isize + dx as isize;
        ws[k] = w;
    }
    assert!(d.len() >= (wh + 2 * PAD) * stride, "cells inside the buffer");
    if down {
        for wy in 0..wh {
            let r = (wy + PAD) * stride + COLPAD;
            taps_row(d, r, width, &offs, &ws, 1);
            if raster {
                C::chain_forward(&mut d[r..r + ww], horizontal, tmp);
            }
        }
    } else {
        for wy in (0..wh).rev() {
            let r = (wy + PAD) * stride + COLPAD;
            taps_row(d, r, width, &offs, &ws, -1);
            if raster {
                C::chain_backward(&mut d[r..r + ww], horizontal, tmp);
            }
        }
    }
}

/// One row of a vertical pass: `d[r + x] = min(d[r + x], d[r + x + sign·off] + w)` over all taps,
/// a chunk at a time so the row stays in registers while the taps stream past.
#[inline(always)]
fn taps_row<C: Cell, const N: usize>(d: &mut [C], r: usize, width: usize, offs: &[isize; N], ws: &[C; N], sign: isize) {
    let base = d.as_mut_ptr();
    let mut src = [base.cast_const(); N];
    for (s, &o) in src.iter_mut().zip(offs) {
        // SAFETY: row r is a real row of the buffer (asserted by the caller) and |o| reaches at
        // most PAD rows and COLPAD columns, which the buffer holds on every side of it.
        *s = unsafe { base.offset(r as isize + sign * o).cast_const() };
    }
    for x0 in (0..width).step_by(CHUNK) {
        // SAFETY: x0 + CHUNK <= width, the padded row length; the taps' rows as above.
        unsafe {
            let at = base.add(r + x0);
            let mut v: [C; CHUNK] = std::ptr::read_unaligned(at.cast());
            for t in 0..N {
                let s: [C; CHUNK] = std::ptr::read_unaligned(src[t].add(x0).cast());
                for i in 0..CHUNK {
                    v[i] = v[i].min_of(s[i].plus(ws[t]));
                }
            }
            std::ptr::write_unaligned(at.cast(), v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::signed_value;

    /// The wavefront kernel for Euclid 3×3 against the textbook raster passes, bit for bit: full
    /// maps, windows of many shapes (the seeds from the whole map), and windows with a ring pinned
    /// from the real banded field and forward plane, as an update runs them. Every window is at
    /// least 128 px wide, as the kernel's are (narrower ones take the textbook pass); heights of
    /// 1 to 256 rows give whole and partial bands.
    #[test]
    fn the_euclid_wavefront_gives_the_textbook_passes() {
        use crate::terrain::cave::cave;
        let taps = crate::field::euclid_3x3::taps();
        let mut maps = vec![cave(256, 1).expect("cave"), cave(160, 7).expect("cave")];
        let mut rnd = crate::test_rng::xorshift32(0x9e37_79b9);
        let mut below = |n: usize| rnd() as usize % n;
        for &(w, h) in &[(128, 1), (129, 2), (130, 17), (200, 33), (300, 37), (133, 129)] {
            let cells = (0..w * h).map(|_| (below(100) < 35) as u8).collect();
            maps.push(WallMap::from_cells(w, h, cells).expect("map"));
        }
        let run = |wall: &WallMap, win: Rect, ring: Option<&Ring>, fwd: Option<&[f32]>, textbook: bool| {
            let mut b = Buffers::<f32> { textbook, ..Default::default() };
            let mut plane = fwd.map(|f| f.to_vec());
            transform(wall, win, &taps, &mut b, ring, plane.as_deref_mut());
            let cells: Vec<u32> =
                (0..win.height()).flat_map(|y| b.row(y, win.width()).to_vec()).map(f32::to_bits).collect();
            (cells, plane.map(|p| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>()))
        };
        for wall in &maps {
            let (w, h) = (wall.width(), wall.height());
            let full = wall.bounds();
            assert_eq!(run(wall, full, None, None, false), run(wall, full, None, None, true), "{w}x{h} full");
            // The banded field and its forward plane, as an update finds them.
            let sat = 16.0f32;
            let mut fwd = vec![f32::INFINITY; w * h];
            let mut b = Buffers::<f32> { textbook: true, ..Default::default() };
            transform(wall, full, &taps, &mut b, None, Some(&mut fwd));
            let mut values = vec![0.0f32; w * h];
            for y in 0..h {
                for (v, &c) in values[y * w..(y + 1) * w].iter_mut().zip(b.row(y, w)) {
                    *v = if c - 0.5 < sat { c - 0.5 } else { sat };
                }
            }
            for _ in 0..12 {
                let (x0, y0) = (below(w - 127), below(h));
                let (x1, y1) = (x0 + 128 + below(w - x0 - 127), y0 + 1 + below(h - y0));
                let win = Rect::new(x0, y0, x1, y1);
                assert_eq!(run(wall, win, None, None, false), run(wall, win, None, None, true), "{w}x{h} {win:?}");
                // The window less a ring of one pixel (none left inside a window one row high).
                let inner = Rect::new(x0 + 1, y0 + 1, x1 - 1, (y1 - 1).max(y0 + 1));
                let ring = Ring { inner, values: &values, width: w, scale: 1.0, sat };
                // With a ring, what an update keeps: the inner cells as the field stores them,
                // clamped at the band (the ring's own cells differ where the textbook pass lets
                // forward sums beside the window reach them after they are pinned for the
                // backward pass: only cells at or past the band), and the forward plane.
                let kept = |(cells, plane): (Vec<u32>, Option<Vec<u32>>)| {
                    let mut v = Vec::new();
                    for y in inner.y0..inner.y1 {
                        for x in inner.x0..inner.x1 {
                            let c = f32::from_bits(cells[(y - win.y0) * win.width() + x - win.x0]);
                            v.push(if c - 0.5 < sat { c - 0.5 } else { sat }.to_bits());
                        }
                    }
                    (v, plane)
                };
                assert_eq!(
                    kept(run(wall, win, Some(&ring), Some(&fwd), false)),
                    kept(run(wall, win, Some(&ring), Some(&fwd), true)),
                    "{w}x{h} {win:?} ring {inner:?}"
                );
            }
        }
    }

    #[test]
    fn a_stored_value_gives_back_its_exact_cell_units() {
        // Every shipped scale (Manhattan 1, 3-4 3, 5-7-11 5, 7x7 12), every sum from one pixel
        // (no distance is shorter) to past the band, both signs: exact, no tolerance (the units
        // are integers).
        for scale in [1u32, 3, 5, 12] {
            let inv = 1.0 / scale as f32;
            for band in [1.5f32, 16.0, 2000.0] {
                for units in scale..((band + 1.0) * scale as f32) as u32 {
                    for wall in [false, true] {
                        let v = signed_value(wall, units as f32 * inv, band);
                        let back: u32 = ring_cell(v, scale as f32, band);
                        if v.abs() < band {
                            assert_eq!(back, units, "scale {scale} band {band} value {v}");
                        } else {
                            assert_eq!(back, u32::INF, "scale {scale} band {band}: {units} saturates");
                        }
                    }
                }
            }
        }
    }
}
