//! Particle storage, structure of arrays: one array per field, so that every job streams exactly
//! the fields it needs and its inner loops vectorise. Owns the stable ids the game holds (a slot
//! table with generations, so a freed id never aliases a new particle). Knows nothing of jobs.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::Vec2;

use super::capacity::{grow_to, reserve_with_headroom};
use super::error::{FluidError, finite, in_range};
use super::grid::Key;

/// Flag: the particle leaves at the next compact.
pub const FLAG_DELETE: u8 = 1;
/// Flag: a reaction of this particle spawns a new particle (see `Sim::spawn_rule`).
pub const FLAG_SPAWN: u8 = 2;
/// Flag: the particle's motion changed suddenly this frame (a motion event candidate).
pub const FLAG_EVENT: u8 = 4;

/// A particle handle the game keeps: stays valid while the particle lives, whatever compaction
/// does to indices. Low 24 bits: slot; high 8 bits: generation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParticleId(pub u32);

impl ParticleId {
    fn slot(self) -> usize {
        (self.0 & 0x00FF_FFFF) as usize
    }
    fn generation(self) -> u8 {
        (self.0 >> 24) as u8
    }
}

/// A particle to create.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewParticle {
    /// Position, px.
    pub pos: Vec2,
    /// Velocity, px per frame.
    pub vel: Vec2,
    pub material: u8,
    /// Degrees; `None`: the material's own temperature.
    pub temperature: Option<f32>,
}

impl NewParticle {
    pub fn at(pos: Vec2, material: u8) -> Self {
        NewParticle { pos, vel: Vec2::ZERO, material, temperature: None }
    }

    /// The same particle at another temperature.
    pub fn hot(self, temperature: f32) -> Self {
        NewParticle { temperature: Some(temperature), ..self }
    }
}

const NO_INDEX: u32 = u32::MAX;

/// The particles, one array per field.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub(crate) x: Vec<f32>,
    pub(crate) y: Vec<f32>,
    /// Previous position (Verlet): velocity is `pos - prev`, px per step.
    pub(crate) px: Vec<f32>,
    pub(crate) py: Vec<f32>,
    /// Radius bias, px (see `BiasSettings`).
    pub(crate) bias: Vec<f32>,
    pub(crate) material: Vec<u8>,
    pub(crate) flags: Vec<u8>,
    pub(crate) id: Vec<u32>,
    /// The grid cells the particle's contact disc covers (see `grid::Key`).
    pub(crate) key: Vec<u32>,
    /// Owner of attached particles (interactor groups); empty until the first is attached, so a
    /// stage without interactors pays nothing for it.
    pub(crate) owner: Vec<u32>,
    /// Temperature, degrees; empty until the stage's effects first need temperatures (a
    /// water-only stage never does), then kept for good.
    pub(crate) temp: Vec<f32>,
    temp_on: bool,
    slot_index: Vec<u32>,
    slot_gen: Vec<u8>,
    /// Free id slots, lowest first out (so ids do not depend on the order of deletions).
    free_slots: BinaryHeap<Reverse<u32>>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub fn x(&self) -> &[f32] {
        &self.x
    }
    pub fn y(&self) -> &[f32] {
        &self.y
    }
    pub fn prev_x(&self) -> &[f32] {
        &self.px
    }
    pub fn prev_y(&self) -> &[f32] {
        &self.py
    }
    pub fn bias(&self) -> &[f32] {
        &self.bias
    }
    pub fn material(&self) -> &[u8] {
        &self.material
    }
    /// Temperatures, or an empty slice while the stage needs none (every particle is then at its
    /// material's temperature).
    pub fn temperatures(&self) -> &[f32] {
        &self.temp
    }

    /// Starts keeping temperatures, each particle at its material's (`defaults[material]`).
    pub(crate) fn keep_temperatures(&mut self, defaults: &[f32]) {
        if !self.temp_on {
            self.temp_on = true;
            self.temp.clear();
            self.temp.extend(self.material.iter().map(|&m| defaults[m as usize]));
        }
    }

    /// Whether temperatures are kept.
    pub fn has_temperatures(&self) -> bool {
        self.temp_on
    }

    /// Position of particle `i`.
    pub fn pos(&self, i: usize) -> Vec2 {
        Vec2::new(self.x[i], self.y[i])
    }

    /// Velocity of particle `i`, px per step.
    pub fn vel(&self, i: usize) -> Vec2 {
        Vec2::new(self.x[i] - self.px[i], self.y[i] - self.py[i])
    }

    /// Every particle's stable id, in index order.
    pub fn ids(&self) -> &[u32] {
        &self.id
    }

    pub fn id(&self, i: usize) -> ParticleId {
        ParticleId(self.id[i])
    }

    /// The current index of a live particle.
    pub fn index_of(&self, id: ParticleId) -> Option<usize> {
        let s = id.slot();
        if s >= self.slot_index.len() || self.slot_gen[s] != id.generation() {
            return None;
        }
        let i = self.slot_index[s];
        (i != NO_INDEX).then_some(i as usize)
    }

    /// Bytes held by the id table.
    pub(crate) fn slot_bytes(&self) -> usize {
        self.slot_index.capacity() * 4 + self.slot_gen.capacity() + self.free_slots.capacity() * 4
    }

    /// `op` on every per-particle array the particles keep: owners once one is attached,
    /// temperatures once kept. The one list of them for every operation that must reach all.
    fn each_array(&mut self, op: &mut impl ArrayOp) {
        op.on(&mut self.x);
        op.on(&mut self.y);
        op.on(&mut self.px);
        op.on(&mut self.py);
        op.on(&mut self.bias);
        op.on(&mut self.material);
        op.on(&mut self.flags);
        op.on(&mut self.id);
        op.on(&mut self.key);
        if !self.owner.is_empty() {
            op.on(&mut self.owner);
        }
        if self.temp_on {
            op.on(&mut self.temp);
        }
    }

    /// Room for `n` more particles in every per-particle array (and the id table): exactly that
    /// many with `exact` (a stage's particles), else an eighth more than needed when they have to
    /// grow (later batches, and particles added one at a time, as emitters do). A `Vec` left to
    /// grow itself doubles, which holds up to twice the memory for good: 150,000 particles took
    /// 87 B each instead of 61.
    pub(crate) fn reserve(&mut self, n: usize, exact: bool) {
        self.each_array(&mut Room { n, exact });
        let mut slots = Room { n: n.saturating_sub(self.free_slots.len()), exact };
        slots.on(&mut self.slot_index);
        slots.on(&mut self.slot_gen);
    }

    /// Appends a particle (validated: finite position and velocity). `cap` is the particle limit.
    pub(crate) fn push(&mut self, p: NewParticle, cap: usize, default_temp: f32) -> Result<ParticleId, FluidError> {
        finite("particle x", p.pos.x)?;
        finite("particle y", p.pos.y)?;
        finite("particle velocity x", p.vel.x)?;
        finite("particle velocity y", p.vel.y)?;
        if let Some(t) = p.temperature {
            in_range("particle temperature", t, -1e6, 1e6)?;
        }
        if self.len() >= cap {
            return Err(FluidError::Full { cap });
        }
        // Every array checks its own room: those made later (owners, temperatures) start at the
        // exact length and would otherwise double on their first push.
        self.reserve(1, false);
        let slot = match self.free_slots.pop() {
            Some(Reverse(s)) => s,
            None => {
                if self.slot_index.len() >= 0x00FF_FFFF {
                    return Err(FluidError::Full { cap: 0x00FF_FFFF });
                }
                self.slot_index.push(NO_INDEX);
                self.slot_gen.push(0);
                (self.slot_index.len() - 1) as u32
            }
        };
        let index = self.len();
        self.slot_index[slot as usize] = index as u32;
        let id = ((self.slot_gen[slot as usize] as u32) << 24) | slot;
        self.x.push(p.pos.x);
        self.y.push(p.pos.y);
        self.px.push(p.pos.x - p.vel.x);
        self.py.push(p.pos.y - p.vel.y);
        self.bias.push(0.0);
        self.material.push(p.material);
        self.flags.push(0);
        self.id.push(id);
        self.key.push(0);
        if !self.owner.is_empty() {
            self.owner.push(0);
        }
        if self.temp_on {
            self.temp.push(p.temperature.unwrap_or(default_temp));
        }
        Ok(ParticleId(id))
    }

    /// Marks a particle for deletion at the next compact.
    pub(crate) fn mark_delete(&mut self, i: usize) {
        self.flags[i] |= FLAG_DELETE;
    }

    /// Removes the flagged particles and keeps every surviving id valid; returns the number
    /// removed. Each hole is filled with the last survivor, so only as many particles move as
    /// were removed (keeping the order would move every particle after the first hole: with a
    /// few gas particles fading each frame, all of them, ~1 MB at 26,000 particles). The result
    /// depends on nothing but the flags; the order the others lose is the cell order, which the
    /// periodic sort restores.
    pub(crate) fn compact(&mut self, counts: &mut [u32]) -> usize {
        let n = self.len();
        let gone = |f: u8| f & FLAG_DELETE != 0;
        let mut removed = 0;
        for r in 0..n {
            if !gone(self.flags[r]) {
                continue;
            }
            if let Some(c) = counts.get_mut(self.material[r] as usize) {
                *c = c.saturating_sub(1);
            }
            let slot = ParticleId(self.id[r]).slot();
            self.slot_index[slot] = NO_INDEX;
            self.slot_gen[slot] = self.slot_gen[slot].wrapping_add(1);
            self.free_slots.push(Reverse(slot as u32));
            removed += 1;
        }
        if removed == 0 {
            return 0;
        }
        // Survivors are 0..lo; hi.. are done with (moved or removed).
        let (mut lo, mut hi) = (0, n);
        loop {
            while lo < hi && !gone(self.flags[lo]) {
                lo += 1;
            }
            while hi > lo && gone(self.flags[hi - 1]) {
                hi -= 1;
            }
            if lo == hi {
                break;
            }
            // A hole at lo, a survivor at hi - 1 > lo.
            let (to, from) = (lo, hi - 1);
            self.each_array(&mut Move { to, from });
            self.slot_index[ParticleId(self.id[to]).slot()] = to as u32;
            lo += 1;
            hi -= 1;
        }
        self.each_array(&mut Truncate(lo));
        debug_assert_eq!(n - lo, removed);
        removed
    }

    /// Reorders the particles by the grid cell of their key's top-left corner (row-major cells
    /// of a grid `gw` wide, `cells` in all) and within a cell by the key's shape (one cell, two
    /// wide, two tall, four), keeping their order within a cell and shape. Neighbours in space
    /// become neighbours in memory, which is what the jobs' reads of particle arrays through the
    /// grid favour; and the walks over a particle's cells (gather, grid fill) meet their shapes
    /// in runs, not at random, so that their branches predict (measured on the dam break, one
    /// worker, in-process alternation: gather job -0.013 to -0.017 ms, grid job -0.010 to -0.015
    /// ms). Every id stays valid. Returns whether anything moved. `buf` is
    /// any free buffer (the sim lends the grid's entries, rebuilt right after): it holds the new
    /// order and one word per particle that every field passes through.
    pub(crate) fn sort_by_cell(&mut self, gw: usize, cells: usize, s: &mut SortScratch, buf: &mut Vec<u32>) -> bool {
        let n = self.len();
        if n < 2 || cells == 0 {
            return false;
        }
        // Bucket 4 · cell + shape.
        let cell = |k: u32| {
            let key = Key(k);
            let shape = (key.cx1() - key.cx0()) | (key.cy1() - key.cy0()) << 1;
            (key.cy0() * gw + key.cx0()).min(cells - 1) * 4 + shape
        };
        let buckets = cells * 4;
        s.counts.clear();
        s.counts.resize(buckets + 1, 0);
        for &k in &self.key {
            s.counts[cell(k) + 1] += 1;
        }
        for c in 0..buckets {
            s.counts[c + 1] += s.counts[c];
        }
        // Exactly: the lent buffer's own growth has its headroom already.
        grow_to(buf, 2 * n);
        buf.clear();
        buf.resize(2 * n, 0);
        let (order, t) = buf.split_at_mut(n);
        for (i, &k) in self.key.iter().enumerate() {
            let c = cell(k);
            order[s.counts[c] as usize] = i as u32;
            s.counts[c] += 1;
        }
        if order.iter().enumerate().all(|(k, &i)| k as u32 == i) {
            return false;
        }
        let o = &*order;
        for v in [&mut self.x, &mut self.y, &mut self.px, &mut self.py, &mut self.bias] {
            permute(v, o, t, f32::to_bits, f32::from_bits);
        }
        if self.temp_on {
            permute(&mut self.temp, o, t, f32::to_bits, f32::from_bits);
        }
        permute(&mut self.material, o, t, u32::from, |w| w as u8);
        permute(&mut self.flags, o, t, u32::from, |w| w as u8);
        permute(&mut self.id, o, t, |w| w, |w| w);
        permute(&mut self.key, o, t, |w| w, |w| w);
        if !self.owner.is_empty() {
            permute(&mut self.owner, o, t, |w| w, |w| w);
        }
        for (k, &id) in self.id.iter().enumerate() {
            self.slot_index[ParticleId(id).slot()] = k as u32;
        }
        true
    }

    /// FNV-1a over every field's exact bits, in index order: the contract's `state-hash`.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(&(self.len() as u64).to_le_bytes());
        for i in 0..self.len() {
            for v in [self.x[i], self.y[i], self.px[i], self.py[i], self.bias[i]] {
                eat(&v.to_bits().to_le_bytes());
            }
            eat(&[self.material[i], self.flags[i]]);
            eat(&self.id[i].to_le_bytes());
            if !self.owner.is_empty() {
                eat(&self.owner[i].to_le_bytes());
            }
            if self.temp_on {
                eat(&self.temp[i].to_bits().to_le_bytes());
            }
        }
        h
    }

    /// Attaches particle `i` to `owner` (0 detaches).
    pub(crate) fn set_owner(&mut self, i: usize, owner: u32) {
        if self.owner.is_empty() {
            if owner == 0 {
                return;
            }
            self.owner.resize(self.len(), 0);
        }
        self.owner[i] = owner;
    }

    /// The owner of particle `i` (0: none).
    pub fn owner(&self, i: usize) -> u32 {
        self.owner.get(i).copied().unwrap_or(0)
    }

    /// Sets the velocity (px per step) of particle `i`.
    pub(crate) fn set_vel(&mut self, i: usize, v: Vec2) {
        self.px[i] = self.x[i] - v.x;
        self.py[i] = self.y[i] - v.y;
    }

    /// Moves particle `i`, keeping its velocity.
    pub(crate) fn set_pos(&mut self, i: usize, p: Vec2) {
        let v = self.vel(i);
        self.x[i] = p.x;
        self.y[i] = p.y;
        self.set_vel(i, v);
    }
}

/// Scratch of [`Particles::sort_by_cell`], kept between sorts (no allocation once warm): the
/// per-cell counts.
#[derive(Clone, Debug, Default)]
pub(crate) struct SortScratch {
    counts: Vec<u32>,
}

impl SortScratch {
    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.counts.capacity() * 4
    }
}

/// An operation on one per-particle array, of any element type (see `Particles::each_array`).
trait ArrayOp {
    fn on<T: Copy>(&mut self, v: &mut Vec<T>);
}

/// Room for `n` more elements: exactly, or an eighth more than needed when it must grow.
struct Room {
    n: usize,
    exact: bool,
}

impl ArrayOp for Room {
    fn on<T: Copy>(&mut self, v: &mut Vec<T>) {
        if self.exact {
            grow_to(v, v.len() + self.n);
        } else {
            reserve_with_headroom(v, v.len() + self.n);
        }
    }
}

/// Element `from` copied over element `to`.
struct Move {
    to: usize,
    from: usize,
}

impl ArrayOp for Move {
    #[inline(always)]
    fn on<T: Copy>(&mut self, v: &mut Vec<T>) {
        v[self.to] = v[self.from];
    }
}

/// Cut to the first `.0` elements.
struct Truncate(usize);

impl ArrayOp for Truncate {
    fn on<T: Copy>(&mut self, v: &mut Vec<T>) {
        v.truncate(self.0);
    }
}

/// `v = [v[order[0]], v[order[1]], ...]`, through the words of `tmp` (`to` and `from` convert a
/// value to a word and back without loss).
fn permute<T: Copy>(v: &mut [T], order: &[u32], tmp: &mut [u32], to: fn(T) -> u32, from: fn(u32) -> T) {
    for (t, &i) in tmp.iter_mut().zip(order) {
        *t = to(v[i as usize]);
    }
    for (d, &w) in v.iter_mut().zip(tmp.iter()) {
        *d = from(w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sort puts the particles in order of (top-left cell, shape), stably, and moves every
    /// field with its particle: random keys on a small grid (runs of one cell among them), each
    /// particle's position telling its original index, every id found at its own data after.
    #[test]
    fn sorting_orders_by_cell_then_shape_and_moves_every_field() {
        use crate::fluid::grid::Key;
        let mut rnd = crate::test_rng::xorshift32(0x5011_7ed0);
        let (gw, gh) = (7, 5);
        for _ in 0..100 {
            let mut p = Particles::default();
            let n = 2 + (rnd() % 400) as usize;
            let mut ids = Vec::new();
            for k in 0..n {
                let np = NewParticle::at(Vec2::new(k as f32, -(k as f32)), (k % 3) as u8);
                ids.push(p.push(np, usize::MAX, 20.0).unwrap());
            }
            let bucket = |k: u32| {
                let k = Key(k);
                (k.cy0() * gw + k.cx0()) * 4 + (k.cx1() - k.cx0()) + 2 * (k.cy1() - k.cy0())
            };
            for key in &mut p.key {
                let (cx, cy) = ((rnd() % gw as u32) as usize, (rnd() % gh as u32) as usize);
                *key = Key::new(
                    cx as u32,
                    cy as u32,
                    cx + 1 < gw && rnd().is_multiple_of(3),
                    cy + 1 < gh && rnd().is_multiple_of(3),
                )
                .0;
            }
            let before = p.key.clone();
            let (mut scratch, mut buf) = (SortScratch::default(), Vec::new());
            p.sort_by_cell(gw, gw * gh, &mut scratch, &mut buf);
            // Original index k is the particle at x = k.
            let origin: Vec<usize> = p.x.iter().map(|&x| x as usize).collect();
            for w in origin.windows(2) {
                let (a, b) = (bucket(before[w[0]]), bucket(before[w[1]]));
                assert!(a < b || (a == b && w[0] < w[1]), "bucket {a} before {b} ({} then {})", w[0], w[1]);
            }
            for (i, &k) in origin.iter().enumerate() {
                assert_eq!((p.key[i], p.y[i], p.material[i]), (before[k], -(k as f32), (k % 3) as u8));
                assert_eq!(p.index_of(ids[k]), Some(i));
            }
        }
    }

    /// Compaction removes exactly the flagged particles, takes them off the counts, and leaves
    /// every surviving id at a particle holding that id's own data (position, owner,
    /// temperature); a removed id resolves to nothing. Random flags over many rounds, holes at
    /// the ends and runs of them included.
    #[test]
    fn compaction_keeps_every_survivor_and_its_data_under_its_id() {
        let mut rnd = crate::test_rng::xorshift32(0x00c0_ffee);
        for round in 0..200 {
            let mut p = Particles::default();
            let n = 1 + (rnd() % 300) as usize;
            let mut ids = Vec::new();
            for k in 0..n {
                let np = NewParticle::at(Vec2::new(k as f32, 2.0 * k as f32), (k % 3) as u8);
                ids.push(p.push(np, usize::MAX, 20.0).unwrap());
            }
            p.set_owner(0, 9);
            p.keep_temperatures(&[1.0, 2.0, 3.0]);
            for k in 0..n {
                p.temp[k] = k as f32;
            }
            let mut counts = [0u32; 3];
            for k in 0..n {
                counts[k % 3] += 1;
            }
            // Mostly sparse deletions, sometimes dense, sometimes all or none.
            let density = [0, 3, 50, 100][(rnd() % 4) as usize];
            let gone: Vec<bool> = (0..n).map(|_| rnd() % 100 < density).collect();
            for k in (0..n).filter(|&k| gone[k]) {
                p.mark_delete(k);
            }
            let removed = p.compact(&mut counts);
            let kept = gone.iter().filter(|&&g| !g).count();
            assert_eq!((removed, p.len()), (n - kept, kept), "round {round}");
            let mut want = [0u32; 3];
            for k in (0..n).filter(|&k| !gone[k]) {
                want[k % 3] += 1;
                let i = p.index_of(ids[k]).expect("a survivor's id resolves");
                assert_eq!((p.x[i], p.y[i], p.temp[i]), (k as f32, 2.0 * k as f32, k as f32), "round {round}, {k}");
                assert_eq!((p.material[i], p.owner[i]), ((k % 3) as u8, if k == 0 { 9 } else { 0 }));
                assert_eq!(p.flags[i] & FLAG_DELETE, 0);
            }
            assert_eq!(counts, want, "round {round}");
            for k in (0..n).filter(|&k| gone[k]) {
                assert_eq!(p.index_of(ids[k]), None, "round {round}: removed {k} still resolves");
            }
        }
    }

    /// Particles added one at a time keep every array within an eighth of their count, the ones
    /// made later (owners, temperatures, at the exact length then) as much as the others: none
    /// doubles.
    #[test]
    fn one_at_a_time_growth_stays_within_an_eighth() {
        let mut p = Particles::default();
        let n = 20_000;
        for k in 0..n {
            p.push(NewParticle::at(Vec2::new((k % 100) as f32, 1.0), 0), usize::MAX, 20.0).unwrap();
            if k == 12_000 {
                p.set_owner(k, 7);
                p.keep_temperatures(&[20.0]);
            }
        }
        let caps = [
            ("x", p.x.capacity()),
            ("y", p.y.capacity()),
            ("px", p.px.capacity()),
            ("py", p.py.capacity()),
            ("bias", p.bias.capacity()),
            ("material", p.material.capacity()),
            ("flags", p.flags.capacity()),
            ("id", p.id.capacity()),
            ("key", p.key.capacity()),
            ("owner", p.owner.capacity()),
            ("temp", p.temp.capacity()),
            ("slot_index", p.slot_index.capacity()),
            ("slot_gen", p.slot_gen.capacity()),
        ];
        for (name, cap) in caps {
            assert!((n..=n + n / 8 + 1).contains(&cap), "{name}: capacity {cap} for {n}");
        }
    }
}
