//! The pressure job (caldera's addition to the talk's chain): a coarse pressure projection on a
//! grid of its own over the stage. Particle velocities are splatted to the faces of a staggered grid, the
//! pressure that makes the grid velocity divergence-free (and pushes over-dense cells apart) is
//! solved with warm-started red-black Gauss–Seidel, and the update job adds the resulting velocity change
//! to every particle. Local pair repulsion alone cannot hold a deep pool at 60 Hz — the support
//! of a column has to cross it within a frame — and a grid pressure does, at a cost that does
//! not grow with depth. Reads particles and the field; writes only its own grids.

use std::ops::Range;

use glam::Vec2;

use crate::field::DistanceField;
use crate::fluid::split::{each_awake, join_awake};
use crate::fluid::spu_pool::SpuPool;

mod red_black;
mod splat_sse;
use red_black::{Checker, Stencil};

/// Settings of the projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PressureSettings {
    /// Off: the plain particle model of the talk.
    pub enabled: bool,
    /// Red-black Gauss–Seidel sweeps per step (warm-started from the last step).
    pub iterations: u32,
    /// Over-relaxation of the sweeps, 1..2.
    pub omega: f32,
    /// How strongly an over-dense cell is pushed apart: expansion rate per unit of excess
    /// density, per step.
    pub density_push: f32,
    /// A cell is fluid when it holds at least this fraction of the rest density.
    pub fluid_fraction: f32,
    /// Share of the grid's velocity (PIC) blended into the particle's (FLIP) each step: damps
    /// noise, at the price of some viscosity.
    pub pic: f32,
    /// The density the projection holds the fluid to, particles per px² for discs of radius 0.5
    /// (scaled by radius² for other sizes): that of a shallow pool of loosely packed discs, so that
    /// deep water is as dense as shallow water.
    pub rest_density: f32,
    /// Side of the pressure cells, px (finer than the collision grid: a pool's bottom rows need
    /// it).
    pub cell: f32,
}

impl Default for PressureSettings {
    fn default() -> Self {
        PressureSettings {
            enabled: true,
            iterations: 60,
            omega: 1.7,
            density_push: 0.2,
            fluid_fraction: 0.25,
            pic: 0.05,
            rest_density: 0.9,
            cell: 2.0,
        }
    }
}

const AIR: u8 = 0;
const FLUID: u8 = 1;
const SOLID: u8 = 2;

/// The staggered grid and its solve, kept between steps (the pressure is the warm start).
#[derive(Default)]
pub(crate) struct PressureGrid {
    gw: usize,
    gh: usize,
    h: f32,
    /// x-velocity on vertical faces ((gw + 1) × gh) and y-velocity on horizontal faces
    /// (gw × (gh + 1)).
    u: Vec<f32>,
    v: Vec<f32>,
    /// One row of a face lattice's splat sums, per block of rows (see [`PressureGrid::take_blocks`]).
    row_sums: [Vec<[f32; 2]>; 2],
    /// Per cell: particle weight, kind, divergence, pressure.
    mass: Vec<f32>,
    kind: Vec<u8>,
    div: Vec<f32>,
    pub(crate) p: Vec<f32>,
    /// Velocity change on the faces after the solve.
    du: Vec<f32>,
    dv: Vec<f32>,
    /// Pressure with a ring of zeros, and each cell's stencil.
    pad: Vec<f32>,
    /// Per padded cell: neighbour weights (left, right, up, down) and 1 / open neighbours.
    so: Vec<f32>,
    /// h · div on the padded grid.
    rhs: Vec<f32>,
    /// Each band's own splat sums (see [`BANDS`]).
    bands: [BandSums; BANDS],
    checker: Checker,
    /// Per cell: the field says wall at its centre; emptied when the field changes
    /// ([`PressureGrid::walls_changed`]) or the grid is resized, and computed again when empty.
    solid: Vec<bool>,
    /// Scratch of [`stencil_rows`], per block of rows.
    edges: [Vec<u8>; 2],
    /// The cell rows the last solve's particles reached (see [`PressureGrid::rows_to_solve`]);
    /// `None` when every row must be worked on (a new grid, new walls).
    last_rows: Option<(usize, usize)>,
    /// For tests: the blocks of rows before and after the solve meet this many rows into the
    /// rows solved (at most at their end) instead of where the third band begins.
    #[cfg(test)]
    blocks_at: Option<usize>,
}

/// Bands of particles the splat runs in parallel: fixed index ranges (a quarter of the particles
/// each), so that the sums do not depend on the worker count. Each band sums into lattices of its
/// own, in index order, and the bands' sums are added in band order; the particles are kept in
/// cell order (`Particles::sort_by_cell`), so a band's particles cover about a quarter of the rows
/// and the bands overlap on few.
const BANDS: usize = 4;

/// The four 1-D stencils of a particle at grid coordinates (gx, gy): u-faces sit at
/// (i, j + 0.5), v-faces at (i + 0.5, j), cells at (i + 0.5, j + 0.5), so (iu, fu) × (ju, gu)
/// is its u-stencil, (iv, fv) × (jv, gv) its v-stencil and (iv, fv) × (ju, gu) its cell stencil.
#[inline(always)]
fn stencils(gx: f32, gy: f32, gw: usize, gh: usize) -> [(usize, f32); 4] {
    [stencil(gx, gw + 1), stencil(gy - 0.5, gh), stencil(gx - 0.5, gw), stencil(gy, gh + 1)]
}

/// One band's own splat sums over the whole grid: (velocity × weight, weight) on the u-faces
/// ((gw + 1) × gh) and the v-faces (gw × (gh + 1)), and the cell weights (gw × gh). All zero
/// between solves: the solve zeroes what it takes from them (see [`PressureGrid::take_blocks`]).
#[derive(Default)]
struct BandSums {
    u: Vec<[f32; 2]>,
    v: Vec<[f32; 2]>,
    mass: Vec<f32>,
    /// The first and the last cell-stencil row (`ju`) of the band's particles, `None` if it
    /// has none: its u-face and cell sums lie in rows first..=last + 1, its v-face sums in
    /// first..=last + 2 (`jv` is `ju` or `ju + 1`).
    rows: Option<(usize, usize)>,
}

/// A lattice value the splat sums into: a weight, or a (value × weight, weight) pair.
trait Splat: Copy {
    fn add(&mut self, w: f32, x: f32);
}

impl Splat for f32 {
    #[inline(always)]
    fn add(&mut self, w: f32, x: f32) {
        *self += w * x;
    }
}

impl Splat for [f32; 2] {
    #[inline(always)]
    fn add(&mut self, w: f32, x: f32) {
        self[0] += w * x;
        self[1] += w;
    }
}

/// Adds `x` with bilinear weights around node (i, j) to a lattice of `(stride, rows)`.
/// `CHECKED = false` when the lattice is at least 2 × 2, so that node (i + 1, j + 1) exists
/// (the stencils keep i and j below the last node); otherwise corners beyond it are clamped
/// onto it (their weight is 0 then).
#[inline(always)]
fn add_bilinear<const CHECKED: bool, T: Splat>(
    val: &mut [T],
    (stride, rows): (usize, usize),
    (i, f): (usize, f32),
    (j, g): (usize, f32),
    x: f32,
) {
    let w = [(1.0 - f) * (1.0 - g), f * (1.0 - g), (1.0 - f) * g, f * g];
    if !CHECKED {
        let base = j * stride + i;
        let top = &mut val[base..base + 2];
        top[0].add(w[0], x);
        top[1].add(w[1], x);
        let bottom = &mut val[base + stride..base + stride + 2];
        bottom[0].add(w[2], x);
        bottom[1].add(w[3], x);
        return;
    }
    let c = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
    for k in 0..4 {
        let (a, b) = (c[k].0.min(stride - 1), c[k].1.min(rows - 1));
        val[b * stride + a].add(w[k], x);
    }
}

/// What every band's splat reads: the grid (width, height, 1 / cell), the particles' positions
/// and previous positions, and which it leaves out (see [`PressureGrid::solve`]).
#[derive(Clone, Copy)]
struct SplatInput<'a> {
    grid: (usize, usize, f32),
    x: &'a [f32],
    y: &'a [f32],
    px: &'a [f32],
    py: &'a [f32],
    only: Option<(&'a [u8], &'a [bool])>,
}

impl BandSums {
    /// Splats particles `range`, in index order: a run of particles at a time, first their
    /// stencils and velocities (a loop of independent reads and arithmetic, which vectorises),
    /// then the scattered adds.
    #[inline(always)]
    fn splat(&mut self, sp: &SplatInput, range: Range<usize>) {
        let SplatInput { grid: (gw, gh, inv), x, y, px, py, only } = *sp;
        let n = x.len().min(y.len()).min(px.len()).min(py.len());
        let (x, y, px, py) = (&x[..n], &y[..n], &px[..n], &py[..n]);
        let range = range.start.min(n)..range.end.min(n);
        // The unchecked adds need two nodes each way on every lattice.
        let small = gw < 2 || gh < 2;
        const RUN: usize = 64;
        let mut at = [[0u32; 4]; RUN];
        let mut fr = [[0.0f32; 4]; RUN];
        let mut vel = [[0.0f32; 2]; RUN];
        let (mut lo, mut hi) = (usize::MAX, 0);
        let mut k0 = range.start;
        // Plain loops, not closures: a closure is compiled on its own, outside the
        // instruction-set versions of `splat_band`.
        while k0 < range.end {
            let k1 = (k0 + RUN).min(range.end);
            let run = (&x[k0..k1], &y[k0..k1], &px[k0..k1], &py[k0..k1]);
            let parts = at.iter_mut().zip(fr.iter_mut()).zip(vel.iter_mut());
            for (((&x, &y), (&px, &py)), ((s, f), v)) in run.0.iter().zip(run.1).zip(run.2.iter().zip(run.3)).zip(parts)
            {
                let [u, ju, v_, jv] = stencils(x * inv, y * inv, gw, gh);
                *s = [u.0 as u32, ju.0 as u32, v_.0 as u32, jv.0 as u32];
                *f = [u.1, ju.1, v_.1, jv.1];
                *v = [x - px, y - py];
            }
            for (k, ((s, f), &[vx, vy])) in at.iter().zip(fr.iter()).zip(vel.iter()).take(k1 - k0).enumerate() {
                if let Some((m, l)) = only
                    && !m.get(k0 + k).is_some_and(|&m| l.get(m as usize).copied().unwrap_or(false))
                {
                    continue;
                }
                let [u, ju, v, jv] =
                    [(s[0] as usize, f[0]), (s[1] as usize, f[1]), (s[2] as usize, f[2]), (s[3] as usize, f[3])];
                lo = lo.min(ju.0);
                hi = hi.max(ju.0);
                if small {
                    self.add_particle::<true>((gw, gh), (u, ju, v, jv), (vx, vy));
                } else {
                    self.add_particle::<false>((gw, gh), (u, ju, v, jv), (vx, vy));
                }
            }
            k0 = k1;
        }
        self.rows = (lo <= hi).then_some((lo, hi));
    }

    /// One particle's shares: its velocity (vx, vy) to the u- and v-faces and its weight to the
    /// cells, with the stencils `(u, ju, v, jv)` (see [`stencils`]).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn add_particle<const CHECKED: bool>(
        &mut self,
        (gw, gh): (usize, usize),
        (u, ju, v, jv): ((usize, f32), (usize, f32), (usize, f32), (usize, f32)),
        (vx, vy): (f32, f32),
    ) {
        #[cfg(target_arch = "x86_64")]
        if !CHECKED {
            splat_sse::add_pairs(&mut self.u, gw + 1, u, ju, vx);
            splat_sse::add_pairs(&mut self.v, gw, v, jv, vy);
            splat_sse::add_weights(&mut self.mass, gw, v, ju);
            return;
        }
        add_bilinear::<CHECKED, _>(&mut self.u, (gw + 1, gh), u, ju, vx);
        add_bilinear::<CHECKED, _>(&mut self.v, (gw, gh + 1), v, jv, vy);
        add_bilinear::<CHECKED, _>(&mut self.mass, (gw, gh), v, ju, 1.0);
    }
}

/// [`BandSums::splat`] in the CPU's widest instruction set (its stencil loop vectorises).
#[multiversion::multiversion(targets = "simd")]
fn splat_band(band: &mut BandSums, sp: &SplatInput<'_>, range: Range<usize>) {
    band.splat(sp, range);
}

/// What [`stencil_rows`] reads: the cell kinds, the face velocities and the cell weights.
struct Lattices<'a> {
    kinds: &'a [u8],
    u: &'a [f32],
    v: &'a [f32],
    mass: &'a [f32],
}

/// Per cell of rows `a..` (as many as `div` holds): how many neighbours are open (fluid or air;
/// a solid drops out, and so does the outside of the grid) and the right-hand side h · div (with
/// the push out of over-dense cells, `(rest, h, push)`), for fluid cells; non-fluid cells get
/// open = 0 and pressure 0, and stay at 0, so a neighbour's pressure is simply its value. Writes
/// `div` and `p` (cell rows) and the padded rows' `so` (1 / open), `rhs` and `pad` (the pressure).
/// `edges` is scratch: a row of kinds with a solid cell at each end, and a row of solids for the
/// rows beyond the grid. Branch-free per cell, so that it vectorises.
#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::type_complexity)]
fn stencil_rows(
    (gw, gh): (usize, usize),
    a: usize,
    l: &Lattices<'_>,
    (rest, h, push): (f32, f32, f32),
    (div, p): (&mut [f32], &mut [f32]),
    (so, rhs, pad): (&mut [f32], &mut [f32], &mut [f32]),
    edges: &mut Vec<u8>,
) {
    let pw = gw + 2;
    edges.clear();
    edges.resize(pw + gw, SOLID);
    let (lr, solid) = edges.split_at_mut(pw);
    let rows =
        div.chunks_mut(gw).zip(p.chunks_mut(gw)).zip(so.chunks_mut(pw).zip(rhs.chunks_mut(pw)).zip(pad.chunks_mut(pw)));
    for (j, ((div, p), ((so, rhs), pad))) in (a..).zip(rows) {
        let row = &l.kinds[j * gw..(j + 1) * gw];
        lr[1..=gw].copy_from_slice(row);
        let (left, right) = (&lr[..gw], &lr[2..pw]);
        let above = if j > 0 { &l.kinds[(j - 1) * gw..j * gw] } else { &solid[..] };
        let below = if j + 1 < gh { &l.kinds[(j + 1) * gw..(j + 2) * gw] } else { &solid[..] };
        let urow = &l.u[j * (gw + 1)..(j + 1) * (gw + 1)];
        let (u0, u1) = (&urow[..gw], &urow[1..]);
        let (vtop, vbot) = (&l.v[j * gw..(j + 1) * gw], &l.v[(j + 1) * gw..(j + 2) * gw]);
        let mass = &l.mass[j * gw..(j + 1) * gw];
        let (div, p, so, rhs, pad) =
            (&mut div[..gw], &mut p[..gw], &mut so[1..=gw], &mut rhs[1..=gw], &mut pad[1..=gw]);
        for i in 0..gw {
            let fluid = row[i] == FLUID;
            // Left, right, up, down.
            let n = (left[i] != SOLID) as u32
                + (right[i] != SOLID) as u32
                + (above[i] != SOLID) as u32
                + (below[i] != SOLID) as u32;
            let open = if fluid { n as f32 } else { 0.0 };
            let d = u1[i] - u0[i] + vbot[i] - vtop[i];
            let excess = (mass[i] / rest - 1.0).max(0.0);
            let dv = if fluid { h * (d - push * excess * h) } else { 0.0 };
            // A fluid cell walled in on every side gets no pressure. The sweeps would give it 0
            // at once; starting there is what lets them drop their test for such cells (see
            // `red_black::checker_pass`).
            let pv = if open > 0.0 { p[i] } else { 0.0 };
            div[i] = dv;
            p[i] = pv;
            so[i] = if open > 0.0 { 1.0 / open } else { 0.0 };
            rhs[i] = dv;
            pad[i] = pv;
        }
    }
}

/// Face velocities on lattice rows `rows` (of `stride` faces; `val` and `copy` hold those rows,
/// the bands' slices rows from `first` on): per row, the bands' (velocity × weight, weight) sums
/// added in band order into `sums`, taken out of the bands whose `spans` hold the row, then
/// velocity = sum / weight (0 without weight).
fn face_velocities(
    (val, copy): (&mut [f32], &mut [f32]),
    (stride, rows): (usize, Range<usize>),
    bands: &mut [&mut [[f32; 2]]; BANDS],
    first: usize,
    spans: &[Range<usize>; BANDS],
    sums: &mut Vec<[f32; 2]>,
) {
    if sums.len() < stride {
        sums.resize(stride, [0.0; 2]);
    }
    let sums = &mut sums[..stride];
    let out = val.chunks_mut(stride).zip(copy.chunks_mut(stride));
    for (r, (val, copy)) in rows.zip(out) {
        sums.fill([0.0; 2]);
        for (band, span) in bands.iter_mut().zip(spans) {
            if span.contains(&r) {
                for (s, b) in sums.iter_mut().zip(&mut band[(r - first) * stride..(r - first + 1) * stride]) {
                    s[0] += b[0];
                    s[1] += b[1];
                    *b = [0.0; 2];
                }
            }
        }
        // A face on a wall loses its wall-ward flow later, which is what holds the fluid next
        // to it.
        for ((u, du), &[uw, w]) in val.iter_mut().zip(copy.iter_mut()).zip(sums.iter()) {
            *u = if w > 1e-6 { uw / w } else { 0.0 };
            *du = *u;
        }
    }
}

/// Bilinear stencil: the lower index and the weight of the upper one, for coordinate `t`
/// (in cells) on a lattice of `n` nodes.
#[inline(always)]
#[allow(clippy::manual_clamp)] // max/min send NaN to 0 before the unchecked conversion
fn stencil(t: f32, n: usize) -> (usize, f32) {
    // Conversions through i32 (grids are at most 2^14 wide): usize to f32 and back are not
    // single instructions on x86, and this runs several times per particle per step.
    let (n, last) = (n as i32, n.saturating_sub(2) as i32);
    let t = t.max(0.0).min((n - 1) as f32);
    // SAFETY: t is in 0..=n - 1 (NaN became 0), so it fits an i32; for t >= 0 truncation is the
    // floor.
    let i = unsafe { t.to_int_unchecked::<i32>() }.min(last);
    (i as usize, (t - i as f32).max(0.0).min(1.0))
}

/// Rows `a..r` and `r..end` of a lattice `w` wide: the two blocks of rows the passes around the
/// sweeps run side by side.
fn split_rows<T>(v: &mut [T], w: usize, (a, r, end): (usize, usize, usize)) -> (&mut [T], &mut [T]) {
    v[a * w..end * w].split_at_mut((r - a) * w)
}

/// One block of rows' share of [`PressureGrid::take_blocks`]: its cell rows of the u-face, cell
/// weight and kind lattices, its v-face rows, and the same rows of every band's sums.
struct TakeBlock<'a> {
    rows: Range<usize>,
    vrows: Range<usize>,
    u: (&'a mut [f32], &'a mut [f32]),
    v: (&'a mut [f32], &'a mut [f32]),
    mass: &'a mut [f32],
    kind: &'a mut [u8],
    bu: [&'a mut [[f32; 2]]; BANDS],
    bv: [&'a mut [[f32; 2]]; BANDS],
    bm: [&'a mut [f32]; BANDS],
    sums: &'a mut Vec<[f32; 2]>,
}

impl TakeBlock<'_> {
    /// The block's rows, reading nothing another block writes: a cell's kind is solid exactly
    /// where `solid` says so (the kinds are classified from it), so the faces take their walls
    /// from `solid`, also the v-faces on the block's first row, whose upper cells are the block
    /// above's, being classified meanwhile.
    fn run(
        self,
        (uspans, vspans): (&[Range<usize>; BANDS], &[Range<usize>; BANDS]),
        (gw, gh): (usize, usize),
        solid: &[bool],
        fluid_mass: f32,
    ) {
        let TakeBlock { rows, vrows, u: (u, du), v: (v, dv), mass, kind, mut bu, mut bv, bm, sums } = self;
        face_velocities((&mut *u, du), (gw + 1, rows.clone()), &mut bu, rows.start, uspans, sums);
        face_velocities((&mut *v, dv), (gw, vrows.clone()), &mut bv, vrows.start, vspans, sums);
        mass.fill(0.0);
        for (band, span) in bm.into_iter().zip(uspans) {
            let (lo, hi) = (span.start.max(rows.start), span.end.min(rows.end));
            if lo < hi {
                let c = (lo - rows.start) * gw..(hi - rows.start) * gw;
                for (s, b) in mass[c.clone()].iter_mut().zip(&mut band[c]) {
                    *s += *b;
                    *b = 0.0;
                }
            }
        }
        let own = &solid[rows.start * gw..rows.end * gw];
        for ((k, &solid), &m) in kind.iter_mut().zip(own).zip(mass.iter()) {
            *k = if solid {
                SOLID
            } else if m >= fluid_mass {
                FLUID
            } else {
                AIR
            };
        }
        // Faces touching a solid carry no flow; so do the faces on the grid's border (beyond it
        // counts as solid). The copies keep the splatted velocities.
        for (j, u) in rows.clone().zip(u.chunks_mut(gw + 1)) {
            let row = &solid[j * gw..(j + 1) * gw];
            u[0] = 0.0;
            u[gw] = 0.0;
            for (u, pair) in u[1..gw].iter_mut().zip(row.windows(2)) {
                if pair[0] || pair[1] {
                    *u = 0.0;
                }
            }
        }
        for (j, v) in vrows.zip(v.chunks_mut(gw)) {
            if j == 0 || j == gh {
                v.fill(0.0);
                continue;
            }
            let (above, below) = (&solid[(j - 1) * gw..j * gw], &solid[j * gw..(j + 1) * gw]);
            for ((v, &t), &b) in v.iter_mut().zip(above).zip(below) {
                if t || b {
                    *v = 0.0;
                }
            }
        }
    }
}

/// One block of rows' share of [`PressureGrid::stencil_blocks`]: its cell rows of the divergence
/// and the pressure, its padded rows (`padded`, which hold the padded cell rows
/// `cells.start + 1..cells.end + 1` that get a stencil) of the padded lattices, and the packed
/// arrays from its first packed row on.
struct StencilBlock<'a> {
    cells: Range<usize>,
    padded: Range<usize>,
    div: &'a mut [f32],
    p: &'a mut [f32],
    so: &'a mut [f32],
    rhs: &'a mut [f32],
    pad: &'a mut [f32],
    packed: red_black::PackedRows<'a>,
    edges: &'a mut Vec<u8>,
}

impl StencilBlock<'_> {
    fn run(self, (gw, gh): (usize, usize), l: &Lattices<'_>, consts: (f32, f32, f32), (w2, pw): (usize, usize)) {
        let StencilBlock { cells, padded, div, p, so, rhs, pad, packed, edges } = self;
        // The stencil's rows within the block's padded ones.
        let inner = (cells.start + 1 - padded.start) * pw..(cells.end + 1 - padded.start) * pw;
        if !cells.is_empty() {
            let (so, rhs, pad) = (&mut so[inner.clone()], &mut rhs[inner.clone()], &mut pad[inner]);
            stencil_rows((gw, gh), cells.start, l, consts, (div, p), (so, rhs, pad), edges);
        }
        packed.fill(Stencil { inv_open: so, rhs }, pad, (w2, pw), padded);
    }
}

impl PressureGrid {
    pub fn resize(&mut self, gw: usize, gh: usize, h: f32) {
        if self.gw == gw && self.gh == gh && self.h == h {
            return;
        }
        self.gw = gw;
        self.gh = gh;
        self.h = h;
        let n = gw * gh;
        for v in [&mut self.u, &mut self.du] {
            v.clear();
            v.resize((gw + 1) * gh, 0.0);
        }
        for v in [&mut self.v, &mut self.dv] {
            v.clear();
            v.resize(gw * (gh + 1), 0.0);
        }
        for sums in &mut self.row_sums {
            sums.clear();
            sums.resize(gw + 1, [0.0; 2]);
        }
        for v in [&mut self.mass, &mut self.div, &mut self.p] {
            v.clear();
            v.resize(n, 0.0);
        }
        let padded = (gw + 2) * (gh + 2);
        self.pad.clear();
        self.pad.resize(padded, 0.0);
        for v in [&mut self.so, &mut self.rhs] {
            v.clear();
            v.resize(padded, 0.0);
        }
        self.kind.clear();
        self.kind.resize(n, AIR);
        for b in &mut self.bands {
            for v in [&mut b.u, &mut b.v] {
                v.clear();
            }
            b.u.resize((gw + 1) * gh, [0.0; 2]);
            b.v.resize(gw * (gh + 1), [0.0; 2]);
            b.mass.clear();
            b.mass.resize(n, 0.0);
            b.rows = None;
        }
        self.solid.clear();
        self.last_rows = None;
    }

    /// The collision field changed: classify the cells against it again at the next solve.
    pub fn walls_changed(&mut self) {
        self.solid.clear();
        self.last_rows = None;
    }

    /// The cell rows `a..b` this solve works on (u-faces the same rows, v-faces rows `a..=b`),
    /// and the rows its particles reach, kept for the next solve. It works on the rows this
    /// step's particles reach, with a row to spare on either side, and on those the last step's
    /// reached. Everywhere else every lattice already holds what a solve of the whole grid would
    /// write there (a pool's empty upper half is most of a stage): no weight, so no velocity and
    /// no change; no pressure, no stencil; cell kinds that are air or solid as the walls say. By
    /// induction: a row the last step's particles reached and this step's do not was worked on
    /// by the last solve and is worked on by this one, which finds it empty and writes those
    /// values; and nothing else writes the lattices. A new grid or new walls (`last_rows` `None`)
    /// take every row.
    fn rows_to_solve(&self) -> ((usize, usize), (usize, usize)) {
        let gh = self.gh;
        // A particle with cell-stencil row j reaches cell and u-face rows j, j + 1 and v-face
        // rows up to j + 2 (see `BandSums::rows`): rows j - 1..j + 3, with the rows to spare.
        let spans = self.bands.iter().filter_map(|b| b.rows);
        let reached = match spans.reduce(|x, y| (x.0.min(y.0), x.1.max(y.1))) {
            Some((f, l)) => (f.saturating_sub(1), (l + 3).min(gh)),
            None => (0, 0),
        };
        let Some(before) = self.last_rows else { return ((0, gh), reached) };
        let both = [reached, before].into_iter().filter(|(a, b)| a < b);
        let rows = both.reduce(|x, y| (x.0.min(y.0), x.1.max(y.1))).unwrap_or_default();
        (rows, reached)
    }

    /// Splats, classifies, solves. Velocities are px per step; `rest` is the particle weight a
    /// cell holds at rest density. The splat runs in [`BANDS`] bands of particles on `pool`, each
    /// summing in a fixed order into lattices of its own, added in band order, so its sums do not
    /// depend on the worker count. With `only`
    /// (materials, and per material whether the pressure holds it), other particles are left out.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        x: &[f32],
        y: &[f32],
        px: &[f32],
        py: &[f32],
        field: &DistanceField,
        rest: f32,
        s: &PressureSettings,
        pool: &SpuPool,
        only: Option<(&[u8], &[bool])>,
    ) {
        let (gw, gh, h) = (self.gw, self.gh, self.h);
        let n = x.len().min(y.len()).min(px.len()).min(py.len());
        let sp = SplatInput { grid: (gw, gh, 1.0 / h), x, y, px, py, only };
        let mut parts = {
            let mut bands = self.bands.iter_mut();
            let mut k = 0;
            std::array::from_fn::<_, BANDS, _>(|_| {
                let range = k * n / BANDS..(k + 1) * n / BANDS;
                k += 1;
                (bands.next(), range)
            })
        };
        pool.install(|| {
            each_awake(&mut parts, &|(band, range)| {
                if let Some(band) = band {
                    splat_band(band, &sp, range.clone());
                }
            })
        });
        // Cell rows a..b (u-faces the same, v-faces a..=b): see `rows_to_solve`.
        let ((a, b), reached) = self.rows_to_solve();
        let full = self.last_rows.is_none();
        self.last_rows = Some(reached);
        // Cells: solid where the field says wall at the centre (kept until the field changes),
        // fluid where dense enough. The classification samples the field at every cell, rarely
        // (new walls): rows in parallel.
        use rayon::prelude::*;
        if self.solid.len() != gw * gh {
            self.solid.resize(gw * gh, false);
            let cells = &|(j, row): (usize, &mut [bool])| {
                for (i, k) in row.iter_mut().enumerate() {
                    *k = field.sample(Vec2::new((i as f32 + 0.5) * h, (j as f32 + 0.5) * h)) > 0.0;
                }
            };
            pool.rows(
                &mut self.solid[..],
                |solid| solid.par_chunks_mut(gw).enumerate().for_each(cells),
                |solid| solid.chunks_mut(gw).enumerate().for_each(cells),
            );
        }
        // The passes before the sweeps work row by row, so they run in two blocks of rows side
        // by side (on one worker, one after the other: the same bits either way). The blocks
        // meet where the third band's particles begin: the splat's upper bands and the upper
        // block then mostly share a worker, and so do their lattices' rows and the cache that
        // holds them.
        let r = self.bands[BANDS / 2].rows.map_or((a + b) / 2, |(f, _)| f).min(b).max(a);
        #[cfg(test)]
        let r = self.blocks_at.map_or(r, |k| a.saturating_add(k).min(b));
        self.take_blocks((a, r, b), s.fluid_fraction * rest, pool);
        // Each cell's stencil and right-hand side (see `stencil_rows`), and the solve's packed
        // copy of them.
        let pw = gw + 2;
        if full {
            self.pad.clear();
            self.pad.resize(pw * (gh + 2), 0.0);
        }
        self.stencil_blocks((a, r, b), (rest, h, s.density_push), full, pool);
        // Red-black Gauss–Seidel with over-relaxation: p = max(0, p + ω((Σ p_n - h·div)/open - p)),
        // first on the cells with i + j even, then odd. Within a colour no cell reads another of
        // its colour, so the result does not depend on the order inside a pass. Only the runs of
        // cells that cover the fluid ones.
        self.checker.find_runs(&self.kind, gw);
        self.checker.solve(s.iterations, s.omega, pool);
        self.new_faces((a, r, b), pool);
    }

    /// After the sweeps, on cell rows `a..b` (u-faces the same, v-faces `a..=b`): the pressure
    /// out of the solve's packed arrays, then the new face velocities: walls carry no flow, open
    /// faces get -(p_right - p_left) / h; the change is new minus splatted. Faces with air on
    /// both sides are left alone. The faces on the grid's border touch the outside, which counts
    /// as solid. Each pass in two blocks of rows, `a..r` and `r..b` (v-faces `r..=b`), side by
    /// side: a v-face reads the pressure of the rows on both sides of it.
    fn new_faces(&mut self, (a, r, b): (usize, usize, usize), pool: &SpuPool) {
        let (gw, gh, h) = (self.gw, self.gh, self.h);
        let pw = gw + 2;
        let both = |x: &mut (dyn FnMut() + Send), y: &mut (dyn FnMut() + Send)| pool.install(|| join_awake(x, y));
        {
            let checker = &self.checker;
            let (pad_top, pad_low) = split_rows(&mut self.pad, pw, (a + 1, r + 1, b + 1));
            let (p_top, p_low) = split_rows(&mut self.p, gw, (a, r, b));
            let unpack = |pad: &mut [f32], p: &mut [f32], j0: usize| {
                checker.unpack(pad, pw, j0 + 1);
                for (p, pad) in p.chunks_mut(gw).zip(pad.chunks(pw)) {
                    p.copy_from_slice(&pad[1..1 + gw]);
                }
            };
            both(&mut || unpack(&mut *pad_top, &mut *p_top, a), &mut || unpack(&mut *pad_low, &mut *p_low, r));
        }
        #[inline(always)]
        fn face(u: &mut f32, du: &mut f32, (a, b): (u8, u8), (pa, pb): (f32, f32), h: f32) {
            let new = if a == SOLID || b == SOLID {
                0.0
            } else if a == AIR && b == AIR {
                *du
            } else {
                *u - (pb - pa) / h
            };
            *du = new - *du;
            *u = new;
        }
        let (kinds, pres) = (&self.kind, &self.p);
        let u_rows = |j0: usize, u: &mut [f32], du: &mut [f32]| {
            for (j, (u, du)) in (j0..).zip(u.chunks_mut(gw + 1).zip(du.chunks_mut(gw + 1))) {
                let (row, prow) = (&kinds[j * gw..(j + 1) * gw], &pres[j * gw..(j + 1) * gw]);
                for i in [0, gw] {
                    face(&mut u[i], &mut du[i], (SOLID, SOLID), (0.0, 0.0), h);
                }
                for i in 1..gw {
                    face(&mut u[i], &mut du[i], (row[i - 1], row[i]), (prow[i - 1], prow[i]), h);
                }
            }
        };
        let v_rows = |j0: usize, v: &mut [f32], dv: &mut [f32]| {
            for (j, (v, dv)) in (j0..).zip(v.chunks_mut(gw).zip(dv.chunks_mut(gw))) {
                if j == 0 || j == gh {
                    for (v, dv) in v.iter_mut().zip(dv.iter_mut()) {
                        face(v, dv, (SOLID, SOLID), (0.0, 0.0), h);
                    }
                    continue;
                }
                let (above, below) = (&kinds[(j - 1) * gw..j * gw], &kinds[j * gw..(j + 1) * gw]);
                let (pa, pb) = (&pres[(j - 1) * gw..j * gw], &pres[j * gw..(j + 1) * gw]);
                for i in 0..gw {
                    face(&mut v[i], &mut dv[i], (above[i], below[i]), (pa[i], pb[i]), h);
                }
            }
        };
        let vb = (b + 1).min(gh + 1);
        let (cu, cv) = ((a, r, b), (a, r, vb));
        let (u_top, u_low) = split_rows(&mut self.u, gw + 1, cu);
        let (du_top, du_low) = split_rows(&mut self.du, gw + 1, cu);
        let (v_top, v_low) = split_rows(&mut self.v, gw, cv);
        let (dv_top, dv_low) = split_rows(&mut self.dv, gw, cv);
        both(
            &mut || {
                u_rows(a, &mut *u_top, &mut *du_top);
                v_rows(a, &mut *v_top, &mut *dv_top);
            },
            &mut || {
                u_rows(r, &mut *u_low, &mut *du_low);
                v_rows(r, &mut *v_low, &mut *dv_low);
            },
        );
    }

    /// The splat's results on cell rows `a..b` (u-faces the same, v-faces `a..=b`), from the
    /// bands' sums added in band order: the face velocities, with a copy of them to take the
    /// projection's change against (as FLIP does), and the cell weights; then the cells' kinds
    /// (solid, fluid from `fluid_mass` of weight on, air) and no flow through the faces that touch
    /// a solid or the grid's border (beyond it counts as solid). Takes the sums out of the bands,
    /// which are zero afterwards (every row a band's particles reached lies in those rows, see
    /// `rows_to_solve`). In two blocks of rows, `a..r` and `r..b` (v-faces `r..=b`), side by side.
    fn take_blocks(&mut self, (a, r, b): (usize, usize, usize), fluid_mass: f32, pool: &SpuPool) {
        let (gw, gh) = (self.gw, self.gh);
        // Each band's rows of the u-face and cell lattices and of the v-face one (see
        // `BandSums::rows`), empty without particles.
        let span = |extra: usize, rows: usize| {
            self.bands.each_ref().map(|band| band.rows.map_or(0..0, |(f, l)| f..(l + extra).min(rows)))
        };
        let (uspans, vspans) = (span(2, gh), span(3, gh + 1));
        // A band's row left out here would keep its sums into the next solve.
        debug_assert!(
            uspans.iter().zip(&vspans).all(|(u, v)| u.is_empty() || (u.start >= a && u.end <= b && v.end <= b + 1))
        );
        let vb = (b + 1).min(gh + 1);
        let (uw, vw) = (gw + 1, gw);
        let (cu, cv) = ((a, r, b), (a, r, vb));
        let (u, du) = (split_rows(&mut self.u, uw, cu), split_rows(&mut self.du, uw, cu));
        let (v, dv) = (split_rows(&mut self.v, vw, cv), split_rows(&mut self.dv, vw, cv));
        let (mass, kind) = (split_rows(&mut self.mass, gw, cu), split_rows(&mut self.kind, gw, cu));
        let [b0, b1, b2, b3] = self.bands.each_mut().map(|band| {
            band.rows = None;
            (split_rows(&mut band.u, uw, cu), split_rows(&mut band.v, vw, cv), split_rows(&mut band.mass, gw, cu))
        });
        let [sums_top, sums_low] = &mut self.row_sums;
        let top = TakeBlock {
            rows: a..r,
            vrows: a..r,
            u: (u.0, du.0),
            v: (v.0, dv.0),
            mass: mass.0,
            kind: kind.0,
            bu: [b0.0.0, b1.0.0, b2.0.0, b3.0.0],
            bv: [b0.1.0, b1.1.0, b2.1.0, b3.1.0],
            bm: [b0.2.0, b1.2.0, b2.2.0, b3.2.0],
            sums: sums_top,
        };
        let low = TakeBlock {
            rows: r..b,
            vrows: r..vb,
            u: (u.1, du.1),
            v: (v.1, dv.1),
            mass: mass.1,
            kind: kind.1,
            bu: [b0.0.1, b1.0.1, b2.0.1, b3.0.1],
            bv: [b0.1.1, b1.1.1, b2.1.1, b3.1.1],
            bm: [b0.2.1, b1.2.1, b2.2.1, b3.2.1],
            sums: sums_low,
        };
        let (spans, solid) = ((&uspans, &vspans), &self.solid[..]);
        pool.install(|| {
            join_awake(|| top.run(spans, (gw, gh), solid, fluid_mass), || low.run(spans, (gw, gh), solid, fluid_mass))
        });
    }

    /// Each cell's stencil and right-hand side on cell rows `a..b` (see [`stencil_rows`]) and the
    /// solve's packed copy of them (see `Checker::prepare` and `PackedRows::fill`), in two blocks
    /// of rows, `a..r` and `r..b`, side by side (the packed rows below and from padded row r + 1
    /// on).
    fn stencil_blocks(
        &mut self,
        (a, r, b): (usize, usize, usize),
        consts: (f32, f32, f32),
        full: bool,
        pool: &SpuPool,
    ) {
        let (gw, gh) = (self.gw, self.gh);
        let (pw, ph) = (gw + 2, gh + 2);
        // Padded rows j0..j1 are packed (all of them for a new grid), of which a + 1..b + 1 get
        // a new stencil; the blocks meet at padded row r + 1.
        let (j0, j1) = self.checker.prepare(pw, ph, (a + 1, b + 1), full);
        let m = (r + 1).clamp(j0, j1);
        let rows = (j0, m, j1);
        let (so, rhs, pad) = (
            split_rows(&mut self.so, pw, rows),
            split_rows(&mut self.rhs, pw, rows),
            split_rows(&mut self.pad, pw, rows),
        );
        let (div, p) = (split_rows(&mut self.div, gw, (a, r, b)), split_rows(&mut self.p, gw, (a, r, b)));
        let checker = (self.checker.w2(), pw);
        let (packed_top, packed_low) = self.checker.split_at_row(m);
        let [edges_top, edges_low] = &mut self.edges;
        let lattices = Lattices { kinds: &self.kind, u: &self.u, v: &self.v, mass: &self.mass };
        let top = StencilBlock {
            cells: a..r,
            padded: j0..m,
            div: div.0,
            p: p.0,
            so: so.0,
            rhs: rhs.0,
            pad: pad.0,
            packed: packed_top,
            edges: edges_top,
        };
        let low = StencilBlock {
            cells: r..b,
            padded: m..j1,
            div: div.1,
            p: p.1,
            so: so.1,
            rhs: rhs.1,
            pad: pad.1,
            packed: packed_low,
            edges: edges_low,
        };
        let l = &lattices;
        pool.install(|| join_awake(|| top.run((gw, gh), l, consts, checker), || low.run((gw, gh), l, consts, checker)));
    }

    /// The new velocities of a run of particles at (`x`, `y`) moving at (`vx`, `vy`) (px per
    /// step), into (`kx`, `ky`): each its own velocity plus the projection's change on the grid
    /// around it (FLIP), blended by `pic` towards the grid's new velocity there (PIC), which damps
    /// the particle noise FLIP keeps. A loop of independent lookups, which vectorises (the
    /// lookups are clamped into the lattices, see [`lerp2`]).
    #[inline(always)]
    pub fn kick_run(
        &self,
        (x, y): (&[f32], &[f32]),
        (vx, vy): (&[f32], &[f32]),
        (kx, ky): (&mut [f32], &mut [f32]),
        pic: f32,
    ) {
        let n = x.len().min(y.len()).min(vx.len()).min(vy.len()).min(kx.len()).min(ky.len());
        if self.gw == 0 || self.gh == 0 {
            kx[..n].copy_from_slice(&vx[..n]);
            ky[..n].copy_from_slice(&vy[..n]);
            return;
        }
        // The lattices have their sizes (see `resize`), which `kick_one`'s unchecked reads rely
        // on; said once here, outside the loop.
        let (gw, gh) = (self.gw, self.gh);
        assert!(self.u.len() == (gw + 1) * gh && self.du.len() == (gw + 1) * gh);
        assert!(self.v.len() == gw * (gh + 1) && self.dv.len() == gw * (gh + 1));
        for k in 0..n {
            (kx[k], ky[k]) = self.kick_one(x[k], y[k], (vx[k], vy[k]), pic);
        }
    }

    /// The kick of one particle on a grid that exists (`gw > 0`).
    #[inline(always)]
    fn kick_one(&self, x: f32, y: f32, (vx, vy): (f32, f32), pic: f32) -> (f32, f32) {
        let (gw, gh) = (self.gw, self.gh);
        let inv = 1.0 / self.h;
        let (gx, gy) = (x * inv, y * inv);
        let (iu, fu) = stencil(gx, gw + 1);
        let (ju, gu) = stencil(gy - 0.5, gh);
        let (iv, fv) = stencil(gx - 0.5, gw);
        let (jv, gv) = stencil(gy, gh + 1);
        let (ul, vl) = ((gw + 1, gh), (gw, gh + 1));
        // SAFETY: `stencil` keeps each node inside its lattice (i <= n - 2 for n nodes, so i + 1
        // too), whose sizes `kick_run` asserted.
        let (flip_x, flip_y, grid_x, grid_y) = unsafe {
            (
                vx + lerp2_unchecked(&self.du, ul, iu, ju, fu, gu),
                vy + lerp2_unchecked(&self.dv, vl, iv, jv, fv, gv),
                lerp2_unchecked(&self.u, ul, iu, ju, fu, gu),
                lerp2_unchecked(&self.v, vl, iv, jv, fv, gv),
            )
        };
        (flip_x + (grid_x - flip_x) * pic, flip_y + (grid_y - flip_y) * pic)
    }

    pub fn cells(&self) -> usize {
        self.gw * self.gh
    }

    /// Bytes held (capacities).
    pub fn bytes(&self) -> usize {
        let f = |v: &Vec<f32>| v.capacity() * 4;
        let mut b = f(&self.u) + f(&self.v) + f(&self.mass) + f(&self.div) + f(&self.p);
        b += self.row_sums.iter().map(|v| v.capacity() * 8).sum::<usize>();
        b += f(&self.du) + f(&self.dv) + f(&self.pad) + self.kind.capacity();
        b += f(&self.so) + f(&self.rhs);
        for band in &self.bands {
            b += (band.u.capacity() + band.v.capacity()) * 8 + f(&band.mass);
        }
        b
    }

    /// The pressure at (x, y) (bilinear over cell centres): the overlays show it.
    pub fn pressure(&self, x: f32, y: f32) -> f32 {
        if self.gw == 0 {
            return 0.0;
        }
        let inv = 1.0 / self.h;
        let (ic, fc) = stencil(x * inv - 0.5, self.gw);
        let (jc, gc) = stencil(y * inv - 0.5, self.gh);
        lerp2(&self.p, (self.gw, self.gh), ic, jc, fc, gc)
    }
}

/// Bilinear lookup around lattice node (i, j) of a `(stride, rows)` lattice. The reads are
/// clamped into `val`, which changes nothing for nodes of the lattice and leaves no bounds test
/// in a loop of lookups, so that it vectorises.
#[inline(always)]
fn lerp2(val: &[f32], (stride, rows): (usize, usize), i: usize, j: usize, f: f32, g: f32) -> f32 {
    let (i1, j1) = ((i + 1).min(stride - 1), (j + 1).min(rows - 1));
    let last = val.len().saturating_sub(1);
    let at = |k: usize| val[k.min(last)];
    let a = at(j * stride + i);
    let b = at(j * stride + i1);
    let c = at(j1 * stride + i);
    let d = at(j1 * stride + i1);
    let top = a + (b - a) * f;
    let bottom = c + (d - c) * f;
    top + (bottom - top) * g
}

/// [`lerp2`] without the clamps: on AVX2, which has no 64-bit min, the clamps of the kick's
/// 16 reads a particle were much of its vectorised loop. The same reads, so the same bits.
///
/// The upper node's clamp needs no min either: [`stencil`] gives i <= n - 2 on a lattice of
/// n >= 2 nodes, so i + 1 is inside it, and i = 0 on one of 1, where the upper node is i itself;
/// so the step to it is 1 or 0 for the whole lattice.
///
/// # Safety
/// `val` holds the whole `(stride, rows)` lattice, and `i`, `j` come from [`stencil`] on `stride`
/// and `rows` nodes.
#[inline(always)]
unsafe fn lerp2_unchecked(val: &[f32], (stride, rows): (usize, usize), i: usize, j: usize, f: f32, g: f32) -> f32 {
    debug_assert!(i <= stride.saturating_sub(2) && j <= rows.saturating_sub(2) && val.len() >= stride * rows);
    let (di, drow) = ((stride > 1) as usize, if rows > 1 { stride } else { 0 });
    let base = j * stride + i;
    // SAFETY: the caller's promise: every index is below stride · rows (see above).
    let at = |k: usize| unsafe { *val.get_unchecked(k) };
    let a = at(base);
    let b = at(base + di);
    let c = at(base + drow);
    let d = at(base + drow + di);
    let top = a + (b - a) * f;
    let bottom = c + (d - c) * f;
    top + (bottom - top) * g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Algorithm, FieldSettings};
    use crate::terrain::{Rect, WallMap};

    /// Working only on the rows the fluid reaches gives, lattice by lattice and bit for bit, what
    /// a solve of every row gives, step after step, while a blob of particles falls down the
    /// stage and another is taken away (rows that empty out), on one worker and on two; and the
    /// restricted solve does leave rows out (else this would compare a solve with itself).
    #[test]
    fn solving_the_reached_rows_equals_solving_every_row() {
        let mut wall = WallMap::new(96, 96).unwrap();
        wall.fill_rect(Rect { x0: 0, y0: 88, x1: 96, y1: 96 }, 1);
        wall.fill_rect(Rect { x0: 40, y0: 60, x1: 56, y1: 66 }, 1);
        let field = crate::field::compute(&wall, FieldSettings::full(Algorithm::Exact)).unwrap();
        let mut next = crate::test_rng::xorshift32(0x5eed_0001);
        let mut rnd = move || (next() % 10_000) as f32 / 10_000.0;
        // Two blobs, each a row of particles with velocities; the second leaves after 20 steps.
        let mut blob = |x0: f32, y0: f32, n: usize| -> Vec<[f32; 4]> {
            (0..n).map(|_| [x0 + rnd() * 20.0, y0 + rnd() * 12.0, (rnd() - 0.5) * 0.4, rnd() * 0.3]).collect()
        };
        let (mut falling, mut leaving) = (blob(10.0, 4.0, 500), blob(60.0, 30.0, 300));
        let s = PressureSettings::default();
        for workers in [1, 2] {
            let pool = SpuPool::new(workers).unwrap();
            let (mut part, mut every) = (PressureGrid::default(), PressureGrid::default());
            for g in [&mut part, &mut every] {
                g.resize(48, 48, 2.0);
            }
            let (mut left_out, mut before) = (0, (0, 0));
            for step in 0..60 {
                let ps: Vec<[f32; 4]> =
                    falling.iter().chain(if step < 20 { &leaving[..] } else { &[] }).copied().collect();
                let (x, y): (Vec<f32>, Vec<f32>) = ps.iter().map(|p| (p[0], p[1])).unzip();
                let (px, py): (Vec<f32>, Vec<f32>) = ps.iter().map(|p| (p[0] - p[2], p[1] - p[3])).unzip();
                every.last_rows = None;
                for g in [&mut part, &mut every] {
                    pool.run(|| g.solve(&x, &y, &px, &py, &field, 0.9 * 4.0, &s, &pool, None));
                }
                // The rows it worked on: those reached at this step and the last.
                let now = part.last_rows.unwrap_or((0, 48));
                left_out += 48 - (now.1.max(before.1) - now.0.min(before.0));
                before = now;
                let bits = |g: &PressureGrid| {
                    let f = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    (f(&g.u), f(&g.du), f(&g.v), f(&g.dv), f(&g.p), f(&g.div), g.kind.clone(), f(&g.mass))
                };
                assert!(bits(&part) == bits(&every), "{workers} workers, step {step}");
                for p in falling.iter_mut().chain(leaving.iter_mut()) {
                    p[1] = (p[1] + 1.0).min(86.0);
                    p[0] += p[2];
                }
            }
            assert!(left_out > 500, "only {left_out} row-steps left out");
        }
    }

    /// Where the two blocks of rows meet changes no bit: at their first row (one block does all),
    /// their last, a row in between or where the bands say, on one worker and on two, step after
    /// step as particles fall onto a floor and a shelf (rows that fill, rows that empty).
    #[test]
    fn the_blocks_of_rows_meet_anywhere_with_the_same_bits() {
        let mut wall = WallMap::new(80, 80).unwrap();
        wall.fill_rect(Rect { x0: 0, y0: 72, x1: 80, y1: 80 }, 1);
        wall.fill_rect(Rect { x0: 30, y0: 40, x1: 50, y1: 46 }, 1);
        let field = crate::field::compute(&wall, FieldSettings::full(Algorithm::Exact)).unwrap();
        let mut next = crate::test_rng::xorshift32(0x5eed_0007);
        let mut rnd = move || (next() % 10_000) as f32 / 10_000.0;
        let mut ps: Vec<[f32; 4]> =
            (0..900).map(|_| [4.0 + rnd() * 70.0, 2.0 + rnd() * 30.0, (rnd() - 0.5) * 0.6, rnd() * 0.4]).collect();
        let s = PressureSettings::default();
        let ats = [None, Some(0), Some(1), Some(5), Some(usize::MAX)];
        for workers in [1, 2] {
            let pool = SpuPool::new(workers).unwrap();
            let mut grids: Vec<PressureGrid> = ats
                .iter()
                .map(|&at| {
                    let mut g = PressureGrid { blocks_at: at, ..Default::default() };
                    g.resize(40, 40, 2.0);
                    g
                })
                .collect();
            for step in 0..40 {
                let (x, y): (Vec<f32>, Vec<f32>) = ps.iter().map(|p| (p[0], p[1])).unzip();
                let (px, py): (Vec<f32>, Vec<f32>) = ps.iter().map(|p| (p[0] - p[2], p[1] - p[3])).unzip();
                for g in &mut grids {
                    pool.run(|| g.solve(&x, &y, &px, &py, &field, 0.9 * 4.0, &s, &pool, None));
                }
                let bits = |g: &PressureGrid| {
                    let f = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    let lattices = [&g.u, &g.du, &g.v, &g.dv, &g.p, &g.div, &g.mass, &g.pad, &g.so, &g.rhs];
                    (lattices.map(|v| f(v)), g.kind.clone())
                };
                let want = bits(&grids[0]);
                for (g, at) in grids.iter().zip(ats).skip(1) {
                    assert!(bits(g) == want, "{workers} workers, step {step}, blocks at {at:?}");
                }
                for p in &mut ps {
                    p[1] = (p[1] + 1.0).min(70.0);
                    p[0] = (p[0] + p[2]).clamp(1.0, 78.0);
                }
            }
        }
    }

    /// The SSE adds give the portable adds' bits: on a 5 × 4 lattice, thousands of random adds
    /// (weights 0 and 1 exactly among them, negative and large values) at every node with a
    /// right and a lower neighbour, compared as bits after each add, which also shows that they
    /// touch nothing else.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse_splat_adds_equal_the_portable_ones() {
        let (stride, rows) = (5, 4);
        let mut next = crate::test_rng::xorshift32(0x5eed_0002);
        let mut rnd = move || (next() % 1_000_001) as f32 / 1_000_000.0;
        let (mut pairs, mut pairs_ref) = (vec![[0.0f32; 2]; stride * rows], vec![[0.0f32; 2]; stride * rows]);
        let (mut w, mut w_ref) = (vec![0.0f32; stride * rows], vec![0.0f32; stride * rows]);
        for k in 0..5000 {
            let (i, j) = (k % (stride - 1), (k / 7) % (rows - 1));
            let pick = |r: f32, k: usize| match k % 5 {
                0 => 0.0,
                1 => 1.0,
                _ => r,
            };
            let (f, g) = (pick(rnd(), k), pick(rnd(), k / 5));
            let x = (rnd() - 0.5) * if k % 3 == 0 { 1e4 } else { 3.0 };
            add_bilinear::<false, _>(&mut pairs_ref, (stride, rows), (i, f), (j, g), x);
            splat_sse::add_pairs(&mut pairs, stride, (i, f), (j, g), x);
            add_bilinear::<false, _>(&mut w_ref, (stride, rows), (i, f), (j, g), 1.0);
            splat_sse::add_weights(&mut w, stride, (i, f), (j, g));
            let bits = |v: &[[f32; 2]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&pairs), bits(&pairs_ref), "pairs after add {k}");
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&w), bits(&w_ref), "weights after add {k}");
        }
        assert!(pairs.iter().flatten().all(|v| *v != 0.0), "every node was added to");
    }

    /// The sweeps in two blocks, which take each other's boundary row every few sweeps, converge
    /// to the pressure that sweeps over the whole grid converge to: a pool 36 cells deep on a
    /// floor, split mid-pool where the pressure is far from 0, 3,000 sweeps each way. Tolerance
    /// 1e-3 of the largest pressure: both are converged far below it, while blocks that never
    /// took each other's rows would leave the lower half without the upper half's weight.
    #[test]
    fn the_two_block_sweeps_converge_to_the_whole_grid_sweeps() {
        let mut wall = WallMap::new(96, 96).unwrap();
        wall.fill_rect(Rect { x0: 0, y0: 88, x1: 96, y1: 96 }, 1);
        let field = crate::field::compute(&wall, FieldSettings::full(Algorithm::Exact)).unwrap();
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for j in 0..150 {
            for i in 0..80 {
                x.push(8.0 + i as f32 * 0.95);
                y.push(87.0 - j as f32 * 0.5);
            }
        }
        let (px, py): (Vec<f32>, Vec<f32>) = x.iter().zip(&y).map(|(&x, &y)| (x, y - 0.3)).unzip();
        let s = PressureSettings { iterations: 3000, ..PressureSettings::default() };
        let pool = SpuPool::new(2).unwrap();
        let solve = |whole: bool| {
            let mut g = PressureGrid::default();
            g.resize(48, 48, 2.0);
            g.checker.whole = whole;
            pool.run(|| g.solve(&x, &y, &px, &py, &field, 0.9 * 4.0, &s, &pool, None));
            (g.p.clone(), g.checker.split_row)
        };
        let ((blocks, split), (whole, none)) = (solve(false), solve(true));
        assert!(split.is_some() && none.is_none(), "split at {split:?}, whole at {none:?}");
        let top = whole.iter().copied().fold(0.0f32, f32::max);
        let worst = blocks.iter().zip(&whole).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(top > 0.1, "no pressure to compare: {top}");
        assert!(worst <= 1e-3 * top, "blocks differ by {worst} with pressures up to {top}");
    }
}
