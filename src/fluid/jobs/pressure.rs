//! The pressure job (caldera's addition to the talk's chain): a coarse pressure projection on a
//! grid of its own over the stage. Particle velocities are splatted to the faces of a staggered grid, the
//! pressure that makes the grid velocity divergence-free (and pushes over-dense cells apart) is
//! solved with warm-started red-black Gauss–Seidel, and the update job adds the resulting velocity change
//! to every particle. Local pair repulsion alone cannot hold a deep pool at 60 Hz — the support
//! of a column has to cross it within a frame — and a grid pressure does, at a cost that does
//! not grow with depth. Reads particles and the field; writes only its own grids.

use glam::Vec2;

use crate::field::DistanceField;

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
    /// (gw × (gh + 1)), with their splat weights.
    u: Vec<f32>,
    uw: Vec<f32>,
    v: Vec<f32>,
    vw: Vec<f32>,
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
    sl: Vec<f32>,
    sr: Vec<f32>,
    su: Vec<f32>,
    sd: Vec<f32>,
    so: Vec<f32>,
    /// h · div on the padded grid.
    rhs: Vec<f32>,
    partial: Vec<Splat>,
    checker: Checker,
}

/// Slices of the splat, fixed in number so that the merged sums never depend on the pool.
const CHUNKS: usize = 8;

/// One slice's splat.
#[derive(Default)]
struct Splat {
    u: Vec<f32>,
    uw: Vec<f32>,
    v: Vec<f32>,
    vw: Vec<f32>,
    mass: Vec<f32>,
}

impl Splat {
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        (gw, gh, h): (usize, usize, f32),
        x: &[f32],
        y: &[f32],
        px: &[f32],
        py: &[f32],
        only: Option<(&[u8], &[bool])>,
    ) {
        for (v, n) in [
            (&mut self.u, (gw + 1) * gh),
            (&mut self.uw, (gw + 1) * gh),
            (&mut self.v, gw * (gh + 1)),
            (&mut self.vw, gw * (gh + 1)),
            (&mut self.mass, gw * gh),
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        let inv = 1.0 / h;
        for i in 0..x.len() {
            if let Some((material, liquid)) = only
                && !liquid[material[i] as usize]
            {
                continue;
            }
            let (gx, gy) = (x[i] * inv, y[i] * inv);
            let (vx, vy) = (x[i] - px[i], y[i] - py[i]);
            // u-faces sit at (i, j + 0.5), v-faces at (i + 0.5, j), cells at (i + 0.5, j + 0.5).
            let (iu, fu) = stencil(gx, gw + 1);
            let (ju, gu) = stencil(gy - 0.5, gh);
            splat(&mut self.u, &mut self.uw, gw + 1, iu, ju, fu, gu, vx);
            let (iv, fv) = stencil(gx - 0.5, gw);
            let (jv, gv) = stencil(gy, gh + 1);
            splat(&mut self.v, &mut self.vw, gw, iv, jv, fv, gv, vy);
            let (ic, fc) = stencil(gx - 0.5, gw);
            let (jc, gc) = stencil(gy - 0.5, gh);
            let w = [(1.0 - fc) * (1.0 - gc), fc * (1.0 - gc), (1.0 - fc) * gc, fc * gc];
            let c = [(ic, jc), (ic + 1, jc), (ic, jc + 1), (ic + 1, jc + 1)];
            for k in 0..4 {
                let (a, b) = (c[k].0.min(gw - 1), c[k].1.min(gh - 1));
                self.mass[b * gw + a] += w[k];
            }
        }
    }
}

fn add(acc: &mut [f32], part: &[f32]) {
    for (a, b) in acc.iter_mut().zip(part) {
        *a += b;
    }
}

/// The per-cell coefficients of the Jacobi sweep (padded layout).
struct Stencil<'a> {
    l: &'a [f32],
    r: &'a [f32],
    u: &'a [f32],
    d: &'a [f32],
    inv_open: &'a [f32],
    rhs: &'a [f32],
}

/// The red-black solve with each colour packed into its own array, so that a colour's pass is a
/// plain loop over contiguous cells (one cell's neighbours are all of the other colour). Padded
/// cell (I, J) has colour `(I + J) & 1` and sits at `colour[J][I / 2 + 1]`.
#[derive(Default)]
struct Checker {
    w2: usize,
    rows: usize,
    p: [Vec<f32>; 2],
    l: [Vec<f32>; 2],
    r: [Vec<f32>; 2],
    u: [Vec<f32>; 2],
    d: [Vec<f32>; 2],
    inv_open: [Vec<f32>; 2],
    rhs: [Vec<f32>; 2],
}

impl Checker {
    fn pack(&mut self, pad: &[f32], st: &Stencil, pw: usize, ph: usize) {
        self.w2 = pw / 2 + 3;
        self.rows = ph;
        let n = self.w2 * ph;
        for c in 0..2 {
            for v in [
                &mut self.p[c],
                &mut self.l[c],
                &mut self.r[c],
                &mut self.u[c],
                &mut self.d[c],
                &mut self.inv_open[c],
                &mut self.rhs[c],
            ] {
                v.clear();
                v.resize(n, 0.0);
            }
        }
        for j in 0..ph {
            for i in 0..pw {
                let (c, q, k) = ((i + j) & 1, j * pw + i, j * self.w2 + i / 2 + 1);
                self.p[c][k] = pad[q];
                self.l[c][k] = st.l[q];
                self.r[c][k] = st.r[q];
                self.u[c][k] = st.u[q];
                self.d[c][k] = st.d[q];
                self.inv_open[c][k] = st.inv_open[q];
                self.rhs[c][k] = st.rhs[q];
            }
        }
    }

    fn unpack(&self, pad: &mut [f32], pw: usize) {
        for j in 0..self.rows {
            for i in 0..pw {
                pad[j * pw + i] = self.p[(i + j) & 1][j * self.w2 + i / 2 + 1];
            }
        }
    }

    fn sweep(&mut self, omega: f32) {
        for c in 0..2 {
            let [a, b] = &mut self.p;
            let (mine, other) = if c == 0 { (a, &*b) } else { (b, &*a) };
            checker_pass(
                mine,
                other,
                &self.l[c],
                &self.r[c],
                &self.u[c],
                &self.d[c],
                &self.inv_open[c],
                &self.rhs[c],
                self.w2,
                self.rows,
                c,
                omega,
            );
        }
    }
}

/// One colour's pass: every cell of colour `c` from its four neighbours of the other colour.
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets = "simd")]
fn checker_pass(
    p: &mut [f32],
    o: &[f32],
    l: &[f32],
    r: &[f32],
    u: &[f32],
    d: &[f32],
    inv_open: &[f32],
    rhs: &[f32],
    w2: usize,
    rows: usize,
    c: usize,
    omega: f32,
) {
    for j in 1..rows - 1 {
        // In row j every cell of colour c has the same column parity b; its left and right
        // neighbours are then at packed k - 1 + b and k + b.
        let b = c ^ (j & 1);
        let row = j * w2;
        let n = w2 - 2;
        let (k0, k1) = (row + 1, row + 1 + n);
        let (up, down) = (&o[k0 - w2..k1 - w2], &o[k0 + w2..k1 + w2]);
        let (left, right) = (&o[k0 - 1 + b..k1 - 1 + b], &o[k0 + b..k1 + b]);
        let (sl, sr, su, sd, so, sh) =
            (&l[k0..k1], &r[k0..k1], &u[k0..k1], &d[k0..k1], &inv_open[k0..k1], &rhs[k0..k1]);
        let pc = &mut p[k0..k1];
        for k in 0..n {
            let sum = sl[k] * left[k] + sr[k] * right[k] + su[k] * up[k] + sd[k] * down[k];
            let target = (sum - sh[k]) * so[k];
            let v = pc[k] + omega * (target - pc[k]);
            // Pressure pushes, never pulls; cells that are not fluid (inv_open 0) stay at 0.
            pc[k] = if so[k] > 0.0 { v.max(0.0) } else { 0.0 };
        }
    }
}

/// Bilinear stencil: the lower index and the weight of the upper one, for coordinate `t`
/// (in cells) on a lattice of `n` nodes.
#[inline(always)]
fn stencil(t: f32, n: usize) -> (usize, f32) {
    let t = t.clamp(0.0, (n - 1) as f32);
    let i = (t.floor() as usize).min(n.saturating_sub(2));
    (i, (t - i as f32).clamp(0.0, 1.0))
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
        for v in [&mut self.u, &mut self.uw, &mut self.du] {
            v.clear();
            v.resize((gw + 1) * gh, 0.0);
        }
        for v in [&mut self.v, &mut self.vw, &mut self.dv] {
            v.clear();
            v.resize(gw * (gh + 1), 0.0);
        }
        for v in [&mut self.mass, &mut self.div, &mut self.p] {
            v.clear();
            v.resize(n, 0.0);
        }
        let padded = (gw + 2) * (gh + 2);
        self.pad.clear();
        self.pad.resize(padded, 0.0);
        for v in [&mut self.sl, &mut self.sr, &mut self.su, &mut self.sd, &mut self.so, &mut self.rhs] {
            v.clear();
            v.resize(padded, 0.0);
        }
        self.kind.clear();
        self.kind.resize(n, AIR);
    }

    /// Splats, classifies, solves. Velocities are px per step; `rest` is the particle weight a
    /// cell holds at rest density. The splat runs in [`CHUNKS`] fixed slices of the particles on
    /// `pool`, merged in slice order, so its sums do not depend on the worker count. With `only`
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
        pool: &rayon::ThreadPool,
        only: Option<(&[u8], &[bool])>,
    ) {
        let (gw, gh, h) = (self.gw, self.gh, self.h);
        let n = x.len();
        let per = n.div_ceil(CHUNKS).max(1);
        self.partial.resize_with(CHUNKS, Splat::default);
        let shape = (gw, gh, h);
        pool.install(|| {
            use rayon::prelude::*;
            self.partial.par_iter_mut().enumerate().for_each(|(k, part)| {
                let (a, b) = ((k * per).min(n), ((k + 1) * per).min(n));
                let only = only.map(|(m, l)| (&m[a..b], l));
                part.run(shape, &x[a..b], &y[a..b], &px[a..b], &py[a..b], only);
            });
        });
        for v in [&mut self.u, &mut self.uw, &mut self.v, &mut self.vw, &mut self.mass] {
            v.fill(0.0);
        }
        for part in &self.partial {
            add(&mut self.u, &part.u);
            add(&mut self.uw, &part.uw);
            add(&mut self.v, &part.v);
            add(&mut self.vw, &part.vw);
            add(&mut self.mass, &part.mass);
        }
        for (u, w) in self.u.iter_mut().zip(&self.uw) {
            *u = if *w > 1e-6 { *u / *w } else { 0.0 };
        }
        for (v, w) in self.v.iter_mut().zip(&self.vw) {
            *v = if *w > 1e-6 { *v / *w } else { 0.0 };
        }
        // The splatted velocities, to take the projection's change against (as FLIP does): a face
        // on a wall loses its wall-ward flow, which is what holds the fluid next to it.
        self.du.copy_from_slice(&self.u);
        self.dv.copy_from_slice(&self.v);
        // Cells: solid where the field says wall at the centre, fluid where dense enough.
        for j in 0..gh {
            for i in 0..gw {
                let c = j * gw + i;
                let centre = Vec2::new((i as f32 + 0.5) * h, (j as f32 + 0.5) * h);
                self.kind[c] = if field.sample(centre) > 0.0 {
                    SOLID
                } else if self.mass[c] >= s.fluid_fraction * rest {
                    FLUID
                } else {
                    AIR
                };
            }
        }
        let kind = |i: isize, j: isize, k: &[u8]| -> u8 {
            if i < 0 || j < 0 || i >= gw as isize || j >= gh as isize { SOLID } else { k[j as usize * gw + i as usize] }
        };
        // Faces touching a solid carry no flow.
        for j in 0..gh {
            for i in 0..=gw {
                if kind(i as isize - 1, j as isize, &self.kind) == SOLID
                    || kind(i as isize, j as isize, &self.kind) == SOLID
                {
                    self.u[j * (gw + 1) + i] = 0.0;
                }
            }
        }
        for j in 0..=gh {
            for i in 0..gw {
                if kind(i as isize, j as isize - 1, &self.kind) == SOLID
                    || kind(i as isize, j as isize, &self.kind) == SOLID
                {
                    self.v[j * gw + i] = 0.0;
                }
            }
        }
        // Per fluid cell: which neighbours hold a pressure (fluid: 1, air/solid: 0), how many are
        // open (fluid or air; a solid drops out), and the right-hand side h · div (with the push
        // out of over-dense cells). Non-fluid cells get open = 0 and stay at 0.
        let pw = gw + 2;
        self.pad.clear();
        self.pad.resize(pw * (gh + 2), 0.0);
        for j in 0..gh {
            for i in 0..gw {
                let c = j * gw + i;
                let q = (j + 1) * pw + i + 1;
                let (mut open, mut nb) = (0.0, [0.0f32; 4]);
                if self.kind[c] == FLUID {
                    for (k, (di, dj)) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)].into_iter().enumerate() {
                        match kind(i as isize + di, j as isize + dj, &self.kind) {
                            SOLID => {}
                            AIR => open += 1.0,
                            _ => {
                                open += 1.0;
                                nb[k] = 1.0;
                            }
                        }
                    }
                    let d = self.u[j * (gw + 1) + i + 1] - self.u[j * (gw + 1) + i] + self.v[(j + 1) * gw + i]
                        - self.v[j * gw + i];
                    let excess = (self.mass[c] / rest - 1.0).max(0.0);
                    self.div[c] = h * (d - s.density_push * excess * h);
                } else {
                    self.div[c] = 0.0;
                    self.p[c] = 0.0;
                }
                (self.sl[q], self.sr[q], self.su[q], self.sd[q]) = (nb[0], nb[1], nb[2], nb[3]);
                self.so[q] = if open > 0.0 { 1.0 / open } else { 0.0 };
                self.rhs[q] = self.div[c];
                self.pad[q] = self.p[c];
            }
        }
        // Red-black Gauss–Seidel with over-relaxation: p = max(0, p + ω((Σ p_n - h·div)/open - p)),
        // first on the cells with i + j even, then odd. Within a colour no cell reads another of
        // its colour, so the result does not depend on the order inside a pass.
        let st = Stencil { l: &self.sl, r: &self.sr, u: &self.su, d: &self.sd, inv_open: &self.so, rhs: &self.rhs };
        self.checker.pack(&self.pad, &st, gw + 2, gh + 2);
        for _ in 0..s.iterations {
            self.checker.sweep(s.omega);
        }
        self.checker.unpack(&mut self.pad, gw + 2);
        for j in 0..gh {
            self.p[j * gw..(j + 1) * gw].copy_from_slice(&self.pad[(j + 1) * pw + 1..(j + 1) * pw + 1 + gw]);
        }
        // New face velocities: walls carry no flow, open faces get -(p_right - p_left) / h; the
        // change is new minus splatted. Faces with air on both sides are left alone.
        let pv = |i: isize, j: isize, g: &Self| -> f32 {
            if i < 0 || j < 0 || i >= gw as isize || j >= gh as isize { 0.0 } else { g.p[j as usize * gw + i as usize] }
        };
        for j in 0..gh {
            for i in 0..=gw {
                let f = j * (gw + 1) + i;
                let (l, r) = (kind(i as isize - 1, j as isize, &self.kind), kind(i as isize, j as isize, &self.kind));
                let new = if l == SOLID || r == SOLID {
                    0.0
                } else if l == AIR && r == AIR {
                    self.du[f]
                } else {
                    self.u[f] - (pv(i as isize, j as isize, self) - pv(i as isize - 1, j as isize, self)) / h
                };
                self.du[f] = new - self.du[f];
                self.u[f] = new;
            }
        }
        for j in 0..=gh {
            for i in 0..gw {
                let f = j * gw + i;
                let (t, b) = (kind(i as isize, j as isize - 1, &self.kind), kind(i as isize, j as isize, &self.kind));
                let new = if t == SOLID || b == SOLID {
                    0.0
                } else if t == AIR && b == AIR {
                    self.dv[f]
                } else {
                    self.v[f] - (pv(i as isize, j as isize, self) - pv(i as isize, j as isize - 1, self)) / h
                };
                self.dv[f] = new - self.dv[f];
                self.v[f] = new;
            }
        }
    }

    /// The new velocity of a particle at (x, y) moving at `v` (px per step): its own velocity
    /// plus the projection's change on the grid around it (FLIP), blended by `pic` towards the
    /// grid's new velocity there (PIC), which damps the particle noise FLIP keeps.
    #[inline(always)]
    pub fn kick(&self, x: f32, y: f32, v: Vec2, pic: f32) -> Vec2 {
        let (gw, gh) = (self.gw, self.gh);
        if gw == 0 {
            return v;
        }
        let inv = 1.0 / self.h;
        let (gx, gy) = (x * inv, y * inv);
        let (iu, fu) = stencil(gx, gw + 1);
        let (ju, gu) = stencil(gy - 0.5, gh);
        let (iv, fv) = stencil(gx - 0.5, gw);
        let (jv, gv) = stencil(gy, gh + 1);
        let flip = v + Vec2::new(lerp2(&self.du, gw + 1, iu, ju, fu, gu), lerp2(&self.dv, gw, iv, jv, fv, gv));
        let grid = Vec2::new(lerp2(&self.u, gw + 1, iu, ju, fu, gu), lerp2(&self.v, gw, iv, jv, fv, gv));
        flip + (grid - flip) * pic
    }

    pub fn cells(&self) -> usize {
        self.gw * self.gh
    }

    /// Bytes held (capacities).
    pub fn bytes(&self) -> usize {
        let f = |v: &Vec<f32>| v.capacity() * 4;
        let mut b = f(&self.u) + f(&self.uw) + f(&self.v) + f(&self.vw) + f(&self.mass) + f(&self.div) + f(&self.p);
        b += f(&self.du) + f(&self.dv) + f(&self.pad) + self.kind.capacity();
        b += [&self.sl, &self.sr, &self.su, &self.sd, &self.so, &self.rhs].iter().map(|v| f(v)).sum::<usize>();
        b += self.partial.iter().map(|s| f(&s.u) + f(&s.uw) + f(&s.v) + f(&s.vw) + f(&s.mass)).sum::<usize>();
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
        lerp2(&self.p, self.gw, ic, jc, fc, gc)
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn splat(val: &mut [f32], wt: &mut [f32], stride: usize, i: usize, j: usize, f: f32, g: f32, x: f32) {
    let rows = val.len() / stride;
    let w = [(1.0 - f) * (1.0 - g), f * (1.0 - g), (1.0 - f) * g, f * g];
    let c = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
    for k in 0..4 {
        let (a, b) = (c[k].0.min(stride - 1), c[k].1.min(rows - 1));
        val[b * stride + a] += w[k] * x;
        wt[b * stride + a] += w[k];
    }
}

#[inline(always)]
fn lerp2(val: &[f32], stride: usize, i: usize, j: usize, f: f32, g: f32) -> f32 {
    let rows = val.len() / stride;
    let (i1, j1) = ((i + 1).min(stride - 1), (j + 1).min(rows - 1));
    let a = val[j * stride + i];
    let b = val[j * stride + i1];
    let c = val[j1 * stride + i];
    let d = val[j1 * stride + i1];
    let top = a + (b - a) * f;
    let bottom = c + (d - c) * f;
    top + (bottom - top) * g
}
