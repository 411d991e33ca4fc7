//! The pressure solve's red-black Gauss–Seidel sweeps, with each colour packed into its own array
//! (see [`Checker`]). Owns the packed copies of the pressure and its stencil between pack and
//! unpack; reads the cell kinds only to find the fluid's runs; knows nothing of particles or faces.

use std::ops::Range;

use super::FLUID;
use crate::fluid::split::join_awake;
use crate::fluid::spu_pool::SpuPool;

/// The per-cell coefficients of the Jacobi sweep (padded layout).
pub(super) struct Stencil<'a> {
    pub(super) inv_open: &'a [f32],
    pub(super) rhs: &'a [f32],
}

/// The red-black solve with each colour packed into its own array, so that a colour's pass is a
/// plain loop over contiguous cells (one cell's neighbours are all of the other colour). Padded
/// cell (I, J) has colour `(I + J) & 1` and sits at `colour[J · w2 + (I + J) / 2]`: skewed by half a
/// cell per row, so that a cell's four neighbours are at the same offsets in every row (which
/// depend only on its colour) and a run of rows is one loop, not one short loop per row.
#[derive(Default)]
pub(super) struct Checker {
    w2: usize,
    rows: usize,
    p: [Vec<f32>; 2],
    inv_open: [Vec<f32>; 2],
    rhs: [Vec<f32>; 2],
    /// Runs of packed cells `lo..hi` covering every fluid cell, of either colour: a row's span
    /// from its first to its last fluid cell, joined with the next row's when little lies
    /// between. Cells in them that are not fluid (and the slots between rows) have `inv_open`
    /// 0 and come out 0, as they were.
    runs: Vec<(u32, u32)>,
    /// The two blocks' runs and the lower block's own copy of the pressure (see
    /// [`Checker::solve`]).
    block_runs: [Vec<(u32, u32)>; 2],
    lower: [Vec<f32>; 2],
    /// The packed row where the last solve split its blocks (`None`: it swept the whole grid,
    /// too few rows to split); and, for tests, a solve that never splits.
    pub(super) split_row: Option<usize>,
    #[cfg(test)]
    pub(super) whole: bool,
}

/// The packed arrays of a block of rows, from packed cell `base` on (see [`Checker::split_at_row`]).
pub(super) struct PackedRows<'a> {
    base: usize,
    p: [&'a mut [f32]; 2],
    inv_open: [&'a mut [f32]; 2],
    rhs: [&'a mut [f32]; 2],
}

impl PackedRows<'_> {
    /// Packs padded rows `rows` of the pressure and its stencil (`pad` and `st` hold those rows,
    /// `pw` wide), one colour, then the other.
    pub(super) fn fill(self, st: Stencil, pad: &[f32], (w2, pw): (usize, usize), rows: Range<usize>) {
        let PackedRows { base, p, inv_open, rhs } = self;
        for (c, ((p, so), sh)) in p.into_iter().zip(inv_open).zip(rhs).enumerate() {
            for (r, j) in rows.clone().enumerate() {
                for i in ((c ^ (j & 1))..pw).step_by(2) {
                    let (q, k) = (r * pw + i, skewed(w2, i, j) - base);
                    p[k] = pad[q];
                    so[k] = st.inv_open[q];
                    sh[k] = st.rhs[q];
                }
            }
        }
    }
}

/// Sweeps between two exchanges of the blocks' boundary rows (see [`Checker::solve`]). Each
/// exchange is a join of the two workers (some 3 µs here); 8 took 0.014-0.035 ms off the dam
/// break's pressure job on two workers, but the deep pool with two substeps then settled with
/// its bottom tenth 37-41 % denser than its top (`bench fluid`, two runs; 0.2 % at 4), so 4.
const EXCHANGE_EVERY: u32 = 4;

/// Where [`Checker`] packs padded cell (i, j), in rows of `w2`.
#[inline(always)]
fn skewed(w2: usize, i: usize, j: usize) -> usize {
    j * w2 + (i + j) / 2
}

/// Runs of the red-black sweep closer than this many packed cells are joined into one loop.
const RUN_GAP: usize = 24;

impl Checker {
    #[inline(always)]
    fn at(&self, i: usize, j: usize) -> usize {
        skewed(self.w2, i, j)
    }

    /// Readies the packed arrays for a grid of `pw × ph` padded cells whose rows `j0..j1` get a
    /// new stencil, and returns the padded rows to pack ([`PackedRows::fill`]): those, or every
    /// row for a new grid or when `full`, the arrays zeroed first. The other rows keep what they
    /// hold, which must be what packing them would give (the solve sees to it, see
    /// `PressureGrid::rows_to_solve`).
    pub(super) fn prepare(&mut self, pw: usize, ph: usize, (j0, j1): (usize, usize), full: bool) -> (usize, usize) {
        // pw / 2 + 1 keeps rows from overlapping despite the skew; more gives no gain.
        let (w2, n) = (pw / 2 + 1, ph * (pw / 2 + 1) + (pw + ph) / 2 + 2);
        let (j0, j1) =
            if full || self.w2 != w2 || self.rows != ph || self.p[0].len() != n { (0, ph) } else { (j0, j1) };
        if (j0, j1) == (0, ph) {
            for c in 0..2 {
                for v in [&mut self.p[c], &mut self.inv_open[c], &mut self.rhs[c]] {
                    v.clear();
                    v.resize(n, 0.0);
                }
            }
        }
        self.w2 = w2;
        self.rows = ph;
        (j0, j1)
    }

    /// The packed row width ([`Checker::prepare`] sets it).
    pub(super) fn w2(&self) -> usize {
        self.w2
    }

    /// The packed arrays before padded row `m` and from it on (rows do not overlap, see
    /// [`Checker::prepare`]), for two blocks of rows to pack side by side.
    pub(super) fn split_at_row(&mut self, m: usize) -> (PackedRows<'_>, PackedRows<'_>) {
        let at = skewed(self.w2, 0, m).min(self.p[0].len());
        let ([p0, p1], [o0, o1], [r0, r1]) = (&mut self.p, &mut self.inv_open, &mut self.rhs);
        let (p0, p1, o0, o1, r0, r1) = (
            p0.split_at_mut(at),
            p1.split_at_mut(at),
            o0.split_at_mut(at),
            o1.split_at_mut(at),
            r0.split_at_mut(at),
            r1.split_at_mut(at),
        );
        (
            PackedRows { base: 0, p: [p0.0, p1.0], inv_open: [o0.0, o1.0], rhs: [r0.0, r1.0] },
            PackedRows { base: at, p: [p0.1, p1.1], inv_open: [o0.1, o1.1], rhs: [r0.1, r1.1] },
        )
    }

    /// Unpacks the pressure of padded rows `j0..` into `pad`, which holds as many rows (`pw`
    /// wide) as it unpacks.
    pub(super) fn unpack(&self, pad: &mut [f32], pw: usize, j0: usize) {
        let row_of = &|(j, row): (usize, &mut [f32])| {
            let j = j0 + j;
            for (i, v) in row.iter_mut().enumerate() {
                *v = self.p[(i + j) & 1][self.at(i, j)];
            }
        };
        pad.chunks_mut(pw).enumerate().for_each(row_of);
    }

    /// `iterations` sweeps in two fixed blocks of rows, the upper and the lower half of the fluid
    /// cells, each on its own copy of the pressure, side by side on two workers: a block reads
    /// the other's boundary row as it was at the last exchange, every [`EXCHANGE_EVERY`] sweeps.
    /// The blocks and the exchanges depend only on the cells, so the result is the same on any
    /// number of workers.
    pub(super) fn solve(&mut self, iterations: u32, omega: f32, pool: &SpuPool) {
        let w2 = self.w2;
        let total: usize = self.runs.iter().map(|r| (r.1 - r.0) as usize).sum();
        // The row where half the run cells lie above; rows start at j·w2 + j/2 (the skew).
        let mut seen = 0;
        let half = self.runs.iter().find_map(|&(lo, hi)| {
            seen += (hi - lo) as usize;
            (2 * seen >= total).then(|| hi as usize - (seen - total / 2).min((hi - lo) as usize))
        });
        let start = |j: usize| j * w2 + j / 2;
        let m = half.map_or(0, |pos| pos / w2);
        #[cfg(test)]
        let m = if self.whole { 0 } else { m };
        self.split_row = (m >= 2 && m + 2 < self.rows).then_some(m);
        if self.split_row.is_none() {
            let sweeps = Sweeps { inv_open: &self.inv_open, rhs: &self.rhs, w2, omega };
            for _ in 0..iterations {
                sweeps.sweep(&mut self.p, &self.runs);
            }
            return;
        }
        let mid = start(m) as u32;
        let [upper, lower_runs] = &mut self.block_runs;
        upper.clear();
        lower_runs.clear();
        for &(lo, hi) in &self.runs {
            if lo < mid {
                upper.push((lo, hi.min(mid)));
            }
            if hi > mid {
                lower_runs.push((lo.max(mid), hi));
            }
        }
        for c in 0..2 {
            self.lower[c].clear();
            self.lower[c].extend_from_slice(&self.p[c]);
        }
        // Row m - 1 (the upper block's last) and row m (the lower block's first).
        let (last_up, first_low) = (start(m - 1)..start(m), start(m)..start(m + 1));
        let sweeps = Sweeps { inv_open: &self.inv_open, rhs: &self.rhs, w2, omega };
        let mut left = iterations;
        while left > 0 {
            let k = left.min(EXCHANGE_EVERY);
            left -= k;
            let (up, low) = (&mut self.p, &mut self.lower);
            let (ur, lr) = (&self.block_runs[0], &self.block_runs[1]);
            let block = |p: &mut [Vec<f32>; 2], runs: &[(u32, u32)]| {
                for _ in 0..k {
                    sweeps.sweep(p, runs);
                }
            };
            pool.install(|| join_awake(|| block(up, ur), || block(low, lr)));
            for c in 0..2 {
                self.p[c][first_low.clone()].copy_from_slice(&self.lower[c][first_low.clone()]);
                self.lower[c][last_up.clone()].copy_from_slice(&self.p[c][last_up.clone()]);
            }
        }
        let n = self.p[0].len();
        for c in 0..2 {
            self.p[c][start(m)..n].copy_from_slice(&self.lower[c][start(m)..n]);
        }
    }

    /// The runs over the fluid cells, from the grid's cell kinds (`gw` wide, padded by one).
    pub(super) fn find_runs(&mut self, kind: &[u8], gw: usize) {
        self.runs.clear();
        for (j, row) in kind.chunks(gw).enumerate() {
            let first = row.iter().position(|&k| k == FLUID);
            let last = row.iter().rposition(|&k| k == FLUID);
            if let (Some(a), Some(b)) = (first, last) {
                // Grid cell (i, j) is padded cell (i + 1, j + 1).
                let (lo, hi) = (self.at(a + 1, j + 1), self.at(b + 1, j + 1) + 1);
                match self.runs.last_mut() {
                    Some(run) if lo <= run.1 as usize + RUN_GAP => run.1 = hi as u32,
                    _ => self.runs.push((lo as u32, hi as u32)),
                }
            }
        }
    }
}

/// What a red-black sweep reads besides the pressure: each colour's stencil, the packed row
/// width and the over-relaxation.
struct Sweeps<'a> {
    inv_open: &'a [Vec<f32>; 2],
    rhs: &'a [Vec<f32>; 2],
    w2: usize,
    omega: f32,
}

impl Sweeps<'_> {
    /// One red-black sweep of the pressure `p` (both colours) over `runs` (cells outside them are
    /// not fluid and stay at 0 whatever a sweep does, so leaving them out changes no bit).
    fn sweep(&self, p: &mut [Vec<f32>; 2], runs: &[(u32, u32)]) {
        for c in 0..2 {
            let [a, b] = &mut *p;
            let (mine, other) = if c == 0 { (a, &*b) } else { (b, &*a) };
            checker_pass(mine, other, &self.inv_open[c], &self.rhs[c], self.w2, runs, c, self.omega);
        }
    }
}

/// One colour's pass: every cell of colour `c` in the runs from its four neighbours of the other
/// colour.
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets = "simd")]
fn checker_pass(
    p: &mut [f32],
    o: &[f32],
    inv_open: &[f32],
    rhs: &[f32],
    w2: usize,
    runs: &[(u32, u32)],
    c: usize,
    omega: f32,
) {
    for &(lo, hi) in runs {
        // Cell k of colour c has its left neighbour at k + c - 1, its right one just after,
        // the one above w2 before the left and the one below w2 after the right (the skew).
        let (k0, k1) = (lo as usize, hi as usize);
        let n = k1 - k0;
        let base = k0 + c - 1;
        let (left, right) = (&o[base..base + n], &o[base + 1..base + 1 + n]);
        let (up, down) = (&o[base - w2..base - w2 + n], &o[base + w2 + 1..base + w2 + 1 + n]);
        let (so, sh) = (&inv_open[k0..k1], &rhs[k0..k1]);
        let pc = &mut p[k0..k1];
        for k in 0..n {
            // Neighbours that are not fluid (air, solid, the padding) hold exactly 0, so the
            // plain sum is the sum over the fluid neighbours.
            let sum = left[k] + right[k] + up[k] + down[k];
            let target = (sum - sh[k]) * so[k];
            let v = pc[k] + omega * (target - pc[k]);
            // Pressure pushes, never pulls. A cell with inv_open 0 (not fluid, or walled in) holds
            // +0 (the solve packs it so), its target is ±0 (a finite sum times 0), and so it
            // comes out +0 again, as a test for inv_open 0 would make it: the same bits without
            // the test (~15 % of the pass).
            pc[k] = v.max(0.0);
        }
    }
}
