//! Job ②, per particle-index range: sum, for each particle, what every cell it is listed in wrote
//! for it (in the cells' row-major order, so the sum is the same whoever computes it), apply the
//! impulse to its velocity and feed the compression back into its radius bias. Writes only its
//! range of particles.

use super::{EntryFx, EntryOut};
use glam::Vec2;

use crate::field::DistanceField;
use crate::fluid::grid::{Grid, GridShape, Key};
use crate::fluid::settings::BiasSettings;
use crate::fluid::terrain_contact;

/// Per-worker cursors: where a packet's next particle sits in each cell's list. The lists are in
/// particle order, so walking particles in order walks every list in order too.
#[derive(Default)]
pub(crate) struct Cursors {
    next: Vec<u32>,
    tag: Vec<u32>,
    generation: u32,
    /// Each particle's heat sum of a packet, turned into its temperature change after the walk.
    heat: Vec<f32>,
}

impl Cursors {
    /// Sizes the cursors for a grid of `cells` ahead of the job, on the calling thread.
    pub(crate) fn size_for(&mut self, cells: usize) {
        if self.tag.len() != cells {
            self.tag.clear();
            self.tag.resize(cells, 0);
            self.next.clear();
            self.next.resize(cells, 0);
            self.generation = 0;
        }
    }

    fn begin(&mut self, cells: usize) {
        self.size_for(cells);
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.tag.fill(0);
            self.generation = 1;
        }
    }

    #[inline]
    fn entry(&mut self, grid: &Grid, c: usize, particle: u32) -> usize {
        if self.tag[c] != self.generation {
            let r = grid.cell(c);
            let list = &grid.entries[r.clone()];
            // Mostly a packet's first visit to a cell comes from the cell's first particle: then
            // there is nothing to search for.
            let pos =
                if list.first().is_some_and(|&e| e >= particle) { 0 } else { list.partition_point(|&e| e < particle) };
            self.next[c] = (r.start + pos) as u32;
            self.tag[c] = self.generation;
        }
        let e = self.next[c] as usize;
        self.next[c] += 1;
        e
    }
}

/// The fields the job writes, for particles `i0..i0 + len`.
pub(crate) struct Outputs<'a> {
    pub x: &'a mut [f32],
    pub y: &'a mut [f32],
    pub px: &'a mut [f32],
    pub py: &'a mut [f32],
    pub bias: &'a mut [f32],
    /// Effects, when the plan runs them: temperatures (heat) and touch masks (contacts).
    pub temp: Option<&'a mut [f32]>,
    pub touched: Option<&'a mut [u64]>,
}

#[allow(clippy::too_many_arguments)]
/// What the gather reads besides the grid and the collide outputs.
pub(crate) struct Context<'a> {
    pub field: &'a DistanceField,
    pub material: &'a [u8],
    pub radius: &'a [f32],
    /// The collide job's effects outputs (empty when the plan runs none) and, per material, the
    /// heat capacity of one particle.
    pub fx: &'a [EntryFx],
    pub heat_cap: &'a [f32],
}

/// Built for each instruction set; where the CPU has F16C, the entries are decoded by it (five
/// values in one instruction instead of five software conversions).
#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run(
    grid: &Grid,
    shape: &GridShape,
    out: &[EntryOut],
    keys: &[u32],
    i0: usize,
    o: Outputs,
    bias: &BiasSettings,
    cx: &Context,
    cur: &mut Cursors,
) -> u32 {
    let f16c = multiversion::target::target_cfg_f!(all(target_feature = "f16c", target_feature = "avx"));
    match (cx.fx.is_empty(), f16c) {
        (true, true) => particles::<false, true>(grid, shape, out, keys, i0, o, bias, cx, cur),
        (true, false) => particles::<false, false>(grid, shape, out, keys, i0, o, bias, cx, cur),
        (false, true) => particles::<true, true>(grid, shape, out, keys, i0, o, bias, cx, cur),
        (false, false) => particles::<true, false>(grid, shape, out, keys, i0, o, bias, cx, cur),
    }
}

/// The job's loop; with `FX`, each particle's heat and touch outputs are summed in the same walk
/// over its cells as its forces.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn particles<const FX: bool, const F16C: bool>(
    grid: &Grid,
    shape: &GridShape,
    out: &[EntryOut],
    keys: &[u32],
    i0: usize,
    mut o: Outputs,
    bias: &BiasSettings,
    cx: &Context,
    cur: &mut Cursors,
) -> u32 {
    let (field, material, radius) = (cx.field, cx.material, cx.radius);
    cur.begin(shape.cells());
    let n = o.px.len();
    let heats = FX && o.temp.is_some();
    if heats && cur.heat.len() < n {
        // Grown to the largest packet seen, then kept: no allocation once warmed up.
        cur.heat.resize(n, 0.0);
    }
    for k in 0..n {
        let i = i0 + k;
        let key = Key(keys[i]);
        // Lanes: impulse x, y, shift x, y, compression (see `EntryOut::unpack`).
        let mut sum = [0.0f32; 8];
        let (mut heat, mut touch) = (0.0f32, 0u64);
        for cy in key.cy0()..=key.cy1() {
            for gx in key.cx0()..=key.cx1() {
                let e = cur.entry(grid, cy * shape.gw + gx, i as u32);
                debug_assert_eq!(grid.entries[e] as usize, i, "gather found another particle's entry");
                out[e].add_to::<F16C>(&mut sum);
                if FX {
                    heat += cx.fx[e].heat;
                    touch |= cx.fx[e].touch();
                }
            }
        }
        if FX {
            if heats {
                cur.heat[k] = heat;
            }
            if let Some(t) = o.touched.as_deref_mut() {
                t[k] = touch;
            }
        }
        // The impulse changes the velocity, which is (pos - prev): move prev the other way. The
        // shift moves both, leaving the velocity as it is, and stops at walls like any move.
        let p0 = Vec2::new(o.x[k], o.y[k]);
        let [fx, fy, sx, sy, squeeze, ..] = sum;
        let p1 = if sx != 0.0 || sy != 0.0 {
            terrain_contact::shift(field, p0, Vec2::new(sx, sy), radius[material[i] as usize])
        } else {
            p0
        };
        o.x[k] = p1.x;
        o.y[k] = p1.y;
        o.px[k] += p1.x - p0.x - fx;
        o.py[k] += p1.y - p0.y - fy;

        // Inflate in proportion to the compression, reached with a lag: growing slowly,
        // shrinking fast.
        let b = o.bias[k];
        let target = bias.gain * squeeze;
        let nb = b + (target - b) * if target > b { bias.grow } else { bias.shrink };
        o.bias[k] = nb.clamp(0.0, bias.max);
    }
    // The temperatures after the walk, as a loop of their own: a division each, which in the
    // walk ran one at a time, waited on (9 % of the job in the mixed scene).
    if let (true, Some(t)) = (heats, o.temp.as_deref_mut()) {
        let (t, heat, mat) = (&mut t[..n], &cur.heat[..n], &material[i0..i0 + n]);
        for ((t, &h), &m) in t.iter_mut().zip(heat).zip(mat) {
            *t += h / cx.heat_cap[m as usize];
        }
    }
    n as u32
}
