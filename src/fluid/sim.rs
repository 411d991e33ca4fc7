//! The simulation: owns the particles, the terrain and its field, and runs the job chain of a
//! frame on the SPU pool — collide, gather, update, compact, grid — each job cut into packets that
//! fit the local-store budget. The game side talks to it through direct calls between frames and
//! through the command queue. Knows nothing of rendering or the editor.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use glam::Vec2;

use super::capacity::{grow_to, reserve_with_headroom};
use super::commands::{Command, CommandQueue};
use super::effects::contacts::ContactTracker;
use super::effects::motion::MotionLimiter;
use super::effects::reactions::{Reactions, TerrainRule};
use super::effects::{self, EffectsPlan};
use super::emitters::Emitter;
use super::error::{FluidError, in_range};
use super::events::{EventCounts, FluidEvent, MotionEventSettings};
use super::grid::{Grid, GridShape};
use super::jobs::{self, EntryFx, EntryOut};
use super::material_arrays::MaterialArrays;
use super::materials::MaterialTable;
use super::particles::{FLAG_DELETE, FLAG_SPAWN, NewParticle, ParticleId, Particles, SortScratch};
use super::set_bits::{block, flag_masks, set_bits, set_indices};
use super::settings::{FRAME_DT, SimSettings};
use super::split::run_packets;
use super::spu_pool::{self, SpuPool};
use super::terrain_contact;
use super::timeline::{FrameTiming, Job, PacketRecord};
use crate::field::{DistanceField, FieldEngine};
use crate::terrain::{Rect, TerrainError, WallMap};

/// Local-store bytes per item, used to cut packets: a collide entry (its particle's copy, its
/// output and its index), a gathered particle (with the outputs of its ~2 entries), an updated
/// particle, a grid entry.
const COLLIDE_BYTES: usize = 56;
const GATHER_BYTES: usize = 40;
const UPDATE_BYTES: usize = 24;
const GRID_BYTES: usize = 8;
/// The least number of packets per worker for the jobs cut by index range (see `index_bounds`).
const INDEX_PACKETS_PER_WORKER: usize = 4;

/// The size of a job's packets: at most `most` (what fits the local store), and as even as can
/// be over a number of packets that is a multiple of the worker count. A job has few packets (3
/// to 13 at 32,768 particles), and cutting each at the budget left one worker a whole packet
/// more than the other (two of three, three of five); the packets only change timing.
fn packet_target(total: usize, most: usize, workers: usize) -> usize {
    let most = most.max(1);
    let count = total.div_ceil(most).max(1).next_multiple_of(workers.max(1));
    total.div_ceil(count).clamp(1, most)
}

/// Cuts items `0..count` (weighing `weight(i)`, `total` in all) into packets of whole items, each
/// cut when the next item would overflow `most` or the packet has reached its even share
/// ([`packet_target`]); `starts` gets every packet's first item, then `count`.
fn cut_packets(
    count: usize,
    total: usize,
    weight: impl Fn(usize) -> usize,
    most: usize,
    workers: usize,
    starts: &mut Vec<usize>,
) {
    let target = packet_target(total, most, workers);
    starts.clear();
    starts.push(0);
    let mut acc = 0;
    for i in 0..count {
        let n = weight(i);
        if acc > 0 && (acc + n > most || acc >= target) {
            starts.push(i);
            acc = 0;
        }
        acc += n;
    }
    starts.push(count);
}

/// Frames between two sorts of the particles into cell order: particles move less than a cell
/// in a few frames, so the order decays slowly, and a sort costs about a grid build.
const SORT_EVERY: u64 = 8;

/// Scratch of one worker, reused every frame.
#[derive(Default)]
struct WorkerScratch {
    ls: jobs::collide::LocalStore,
    cursors: jobs::gather::Cursors,
    fill_starts: Vec<u32>,
    fill_cursor: Vec<u32>,
    count_hist: Vec<u32>,
}

/// The scratch of the worker running this packet (every packet of a job takes its worker's).
fn worker_scratch(scratch: &[Mutex<WorkerScratch>]) -> MutexGuard<'_, WorkerScratch> {
    let w = spu_pool::worker_index() % scratch.len();
    scratch[w].lock().unwrap_or_else(|e| e.into_inner())
}

/// Packet bounds, reused every frame.
#[derive(Default)]
struct Bounds {
    collide_cells: Vec<usize>,
    collide: Vec<usize>,
    gather: Vec<usize>,
    update: Vec<usize>,
    region_rows: Vec<usize>,
    region_cells: Vec<usize>,
    region_entries: Vec<usize>,
    /// Per chunk of keys, the cell rows they cover (see `grid_build::chunk_rows`).
    key_rows: Vec<(u32, u32)>,
}

/// The particle fields the gather job writes, cut alike into packets.
type Gathered<'a> = (
    (&'a mut [f32], &'a mut [f32]),
    (&'a mut [f32], &'a mut [f32]),
    (&'a mut [f32], (Option<&'a mut [f32]>, Option<&'a mut [u64]>)),
);

/// Particles per material id into `counts` (sized to the table). Four tables of counts, one per
/// particle index mod 4, summed at the end: in a stage where neighbours share a material, one
/// table's every increment would wait for the one before it.
fn count_materials(material: &[u8], counts: &mut [u32]) {
    let mut part = [[0u32; 64]; 4];
    let mut chunks = material.chunks_exact(4);
    for c in &mut chunks {
        for (t, &m) in part.iter_mut().zip(c) {
            t[m as usize % 64] += 1;
        }
    }
    for &m in chunks.remainder() {
        part[0][m as usize % 64] += 1;
    }
    for (m, c) in counts.iter_mut().enumerate() {
        *c = part.iter().map(|t| t.get(m).copied().unwrap_or(0)).sum();
    }
}

/// The range of the temperatures, and that of the conducting particles' (empty ranges are
/// (+inf, -inf)). Branch-free and without bounds tests (the conductivity read is clamped into
/// the table, which ids are validated against), so that it vectorises: the plan is rebuilt every
/// frame while effects change the content. Only comparisons read the ranges, so which zero a
/// minimum of 0 and -0 returns is of no matter.
#[multiversion::multiversion(targets = "simd")]
fn temperature_ranges(temp: &[f32], material: &[u8], conductivity: &[f32]) -> ((f32, f32), (f32, f32)) {
    let (mut lo, mut hi, mut clo, mut chi) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
    let Some(last) = conductivity.len().checked_sub(1) else { return ((lo, hi), (clo, chi)) };
    for (&t, &m) in temp.iter().zip(material) {
        let conducts = conductivity[(m as usize).min(last)] > 0.0;
        lo = lo.min(t);
        hi = hi.max(t);
        clo = clo.min(if conducts { t } else { f32::INFINITY });
        chi = chi.max(if conducts { t } else { f32::NEG_INFINITY });
    }
    ((lo, hi), (clo, chi))
}

/// A game object moving at a constant velocity, or patrolling: with a period, the velocity
/// reverses every `period` frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupMotion {
    pub owner: u32,
    /// px per frame.
    pub velocity: Vec2,
    pub period: Option<u32>,
    /// The frame the motion started (set by the simulation).
    pub start: u64,
}

impl GroupMotion {
    pub fn new(owner: u32, velocity: Vec2, period: Option<u32>) -> Self {
        GroupMotion { owner, velocity, period, start: 0 }
    }

    fn velocity_at(&self, frame: u64) -> Vec2 {
        match self.period {
            Some(p) if ((frame - self.start) / p as u64) % 2 == 1 => -self.velocity,
            _ => self.velocity,
        }
    }
}

/// What a frame did, for the game.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepReport {
    pub spawned: usize,
    pub deleted: usize,
    /// Commands that could not be applied, with why.
    pub rejected: Vec<(Command, FluidError)>,
}

/// Summary numbers of the current state (the fields of `run --json`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub particles: usize,
    /// Particles with any non-finite field.
    pub nan_particles: usize,
    /// Particles whose centre is deeper than 0.5 px inside a wall (not counting particles attached
    /// to game objects).
    pub inside_walls: usize,
    /// px per frame.
    pub max_speed: f32,
    /// Σ ½ m v², with v in px per frame and m relative to water.
    pub kinetic_energy: f64,
}

pub struct Sim {
    settings: SimSettings,
    materials: MaterialTable,
    mat: MaterialArrays,
    reactions: Reactions,
    plan: EffectsPlan,
    /// The content changed since the plan was built.
    plan_dirty: bool,
    /// Particles per material.
    counts: Vec<u32>,
    /// Terrain materials present in the wall bitmap, as bits.
    terrain_bits: u64,
    listen_motion: bool,
    motion_settings: MotionEventSettings,
    out_fx: Vec<EntryFx>,
    touched: Vec<u64>,
    strength: Vec<f32>,
    spawn_rule: Vec<u8>,
    fx_spawns: Vec<NewParticle>,
    /// The spawn scan's and the terrain pass's candidates, a word per block of 64 (kept for its
    /// capacity).
    fx_masks: Vec<u64>,
    /// The terrain pass's deleted particles, the same way.
    fx_deleted: Vec<u64>,
    events: Vec<FluidEvent>,
    event_counts: EventCounts,
    contacts: ContactTracker,
    motion: MotionLimiter,
    wall: WallMap,
    field: DistanceField,
    field_engine: FieldEngine,
    particles: Particles,
    shape: GridShape,
    grid: Grid,
    out: Vec<EntryOut>,
    pressure: jobs::pressure::PressureGrid,
    rest_weight: f32,
    grid_dirty: bool,
    spu: Arc<SpuPool>,
    scratch: Vec<Mutex<WorkerScratch>>,
    bounds: Bounds,
    commands: CommandQueue,
    pending: Vec<Command>,
    spawn_buf: Vec<NewParticle>,
    emitters: Vec<Emitter>,
    frame: u64,
    dt_prev: f32,
    timing: FrameTiming,
    records: Mutex<Vec<PacketRecord>>,
    frame_start: Instant,
    /// Terrain changes made by the effects (melting, baking) so far.
    terrain_edits: u64,
    /// Game objects on the move.
    group_motion: Vec<GroupMotion>,
    /// Particles the effects created this frame.
    effect_spawned: usize,
    sort: SortScratch,
}

impl Sim {
    /// A simulation of `wall` with the given materials and settings (validated).
    pub fn new(wall: WallMap, materials: MaterialTable, settings: SimSettings) -> Result<Sim, FluidError> {
        settings.validate()?;
        if materials.is_empty() {
            return Err(FluidError::BadSetting { what: "materials", why: "no materials".into() });
        }
        materials.validate_links()?;
        let reach = materials.max_radius() + settings.effective_margin();
        if settings.cell_size < 2.0 * reach {
            return Err(FluidError::BadSetting {
                what: "cell_size",
                why: format!(
                    "{} px is smaller than the largest contact diameter ({} px); a particle must fit two cells across",
                    settings.cell_size,
                    2.0 * reach
                ),
            });
        }
        let mut field_engine = FieldEngine::new(settings.field)
            .map_err(|e| FluidError::BadSetting { what: "field", why: e.to_string() })?;
        let field = field_engine.compute(&wall);
        let shape = GridShape::new(wall.width(), wall.height(), settings.cell_size);
        let substeps = settings.substeps;
        let spu = SpuPool::new(settings.workers)
            .map_err(|e| FluidError::BadSetting { what: "workers", why: e.to_string() })?;
        let mut sim = Sim {
            scratch: (0..settings.workers).map(|_| Mutex::new(WorkerScratch::default())).collect(),
            settings,
            mat: MaterialArrays::new(&materials, substeps),
            counts: vec![0; materials.len()],
            reactions: Reactions::none(),
            plan: EffectsPlan::default(),
            plan_dirty: true,
            terrain_bits: terrain_bits(&wall),
            listen_motion: false,
            motion_settings: MotionEventSettings::default(),
            out_fx: Vec::new(),
            touched: Vec::new(),
            strength: Vec::new(),
            spawn_rule: Vec::new(),
            fx_spawns: Vec::new(),
            fx_masks: Vec::new(),
            fx_deleted: Vec::new(),
            events: Vec::new(),
            event_counts: EventCounts::default(),
            contacts: ContactTracker::default(),
            motion: MotionLimiter::default(),
            materials,
            wall,
            field,
            field_engine,
            particles: Particles::default(),
            shape,
            grid: Grid { start: vec![0; shape.cells() + 1], entries: Vec::new() },
            out: Vec::new(),
            pressure: Default::default(),
            rest_weight: 0.0,
            grid_dirty: true,
            spu: Arc::new(spu),
            bounds: Bounds::default(),
            commands: CommandQueue::default(),
            pending: Vec::new(),
            spawn_buf: Vec::new(),
            emitters: Vec::new(),
            frame: 0,
            dt_prev: 0.0,
            timing: FrameTiming::default(),
            records: Mutex::new(Vec::with_capacity(256)),
            frame_start: Instant::now(),
            terrain_edits: 0,
            group_motion: Vec::new(),
            effect_spawned: 0,
            sort: SortScratch::default(),
        };
        let pc = sim.settings.pressure.cell;
        let (pgw, pgh) =
            ((sim.wall.width() as f32 / pc).ceil() as usize, (sim.wall.height() as f32 / pc).ceil() as usize);
        sim.pressure.resize(pgw.max(1), pgh.max(1), pc);
        // Particles per pressure cell at rest, scaled to the first material's radius.
        let r = sim.mat.radius[0];
        sim.rest_weight = pc * pc * sim.settings.pressure.rest_density * (0.5 / r) * (0.5 / r);
        Ok(sim)
    }

    /// Sets the stage's reaction rules (validated against the materials).
    pub fn set_reactions(&mut self, r: Reactions) -> Result<(), FluidError> {
        r.validate(&self.materials)?;
        self.reactions = r;
        self.plan_dirty = true;
        Ok(())
    }

    pub fn reactions(&self) -> &Reactions {
        &self.reactions
    }

    /// The effects the last frame ran.
    pub fn plan(&self) -> &EffectsPlan {
        &self.plan
    }

    /// Turns motion events on or off (they cost a little per liquid particle, so they run only
    /// while someone listens).
    pub fn listen_motion_events(&mut self, on: bool, settings: MotionEventSettings) -> Result<(), FluidError> {
        in_range("motion event threshold", settings.threshold, 0.0, 1e3)?;
        in_range("motion event region", settings.region, 1.0, 4096.0)?;
        self.listen_motion = on;
        self.motion_settings = settings;
        self.plan_dirty = true;
        Ok(())
    }

    /// The events of the last frame.
    pub fn events(&self) -> &[FluidEvent] {
        &self.events
    }

    /// Events since the start, by kind.
    pub fn event_counts(&self) -> EventCounts {
        self.event_counts
    }

    /// How many times the effects changed the terrain (melting, baking) so far.
    pub fn terrain_edits(&self) -> u64 {
        self.terrain_edits
    }

    /// Particles per material id.
    pub fn material_counts(&self) -> &[u32] {
        &self.counts
    }

    /// Total heat, Σ mass × heat capacity × temperature (0 while no temperatures are kept).
    pub fn total_heat(&self) -> f64 {
        let p = &self.particles;
        p.temp.iter().zip(&p.material).map(|(&t, &m)| self.mat.heat_cap[m as usize] as f64 * t as f64).sum()
    }

    /// Rebuilds the frame plan from the content (every frame while effects change it).
    fn rebuild_plan(&mut self) {
        let p = &self.particles;
        let (mut lo, mut hi, mut clo, mut chi) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
        if p.has_temperatures() {
            ((lo, hi), (clo, chi)) = temperature_ranges(&p.temp, &p.material, &self.mat.conductivity);
        } else {
            for (m, &n) in self.counts.iter().enumerate() {
                if n > 0 {
                    let t = self.mat.temperature[m];
                    lo = lo.min(t);
                    hi = hi.max(t);
                    if self.mat.conductivity[m] > 0.0 {
                        clo = clo.min(t);
                        chi = chi.max(t);
                    }
                }
            }
        }
        let c = effects::Content {
            materials: &self.materials,
            reactions: &self.reactions,
            counts: &self.counts,
            temp_range: (lo, hi),
            conducting_range: if clo <= chi { (clo, chi) } else { (0.0, 0.0) },
            terrain_bits: self.terrain_bits,
            owners: !self.particles.owner.is_empty(),
            listen_motion: self.listen_motion,
        };
        self.plan = effects::build(&c);
        if self.plan.temperatures {
            self.particles.keep_temperatures(&self.mat.temperature);
        }
        // Content that the effects change every frame keeps the plan under review.
        self.plan_dirty = self.plan.particle_effects() || self.plan.heat || self.plan.melt || self.plan.bake;
    }

    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }
    pub fn particles(&self) -> &Particles {
        &self.particles
    }
    pub fn field(&self) -> &DistanceField {
        &self.field
    }
    pub fn wall(&self) -> &WallMap {
        &self.wall
    }
    /// Frames run so far.
    pub fn frame(&self) -> u64 {
        self.frame
    }
    /// Timings and packets of the last frame.
    pub fn timing(&self) -> &FrameTiming {
        &self.timing
    }
    /// A handle to queue commands from any thread; they apply at the start of the next frame.
    pub fn commands(&self) -> CommandQueue {
        self.commands.clone()
    }

    /// Creates a particle now (between frames).
    pub fn spawn(&mut self, p: NewParticle) -> Result<ParticleId, FluidError> {
        if self.materials.get(p.material).is_none() {
            return Err(FluidError::UnknownMaterial(p.material));
        }
        if p.temperature.is_some_and(|t| t != self.mat.temperature[p.material as usize]) {
            self.particles.keep_temperatures(&self.mat.temperature);
        }
        let id = self.particles.push(p, self.settings.max_particles, self.mat.temperature[p.material as usize])?;
        self.rekey(self.particles.len() - 1);
        self.counts[p.material as usize] += 1;
        self.grid_dirty = true;
        self.plan_dirty = true;
        Ok(id)
    }

    /// Creates many particles, all or none: every one is validated before any is added.
    pub fn spawn_many(&mut self, ps: &[NewParticle]) -> Result<usize, FluidError> {
        for p in ps {
            super::error::finite("particle x", p.pos.x)?;
            super::error::finite("particle y", p.pos.y)?;
            super::error::finite("particle velocity x", p.vel.x)?;
            super::error::finite("particle velocity y", p.vel.y)?;
            if self.materials.get(p.material).is_none() {
                return Err(FluidError::UnknownMaterial(p.material));
            }
        }
        if self.particles.len() + ps.len() > self.settings.max_particles {
            return Err(FluidError::Full { cap: self.settings.max_particles });
        }
        // A stage's particles into an empty simulation get exactly their room; later batches (a
        // game's, every few frames) an eighth more, so that repeated small ones do not each
        // copy every array to a new one.
        self.particles.reserve(ps.len(), self.particles.is_empty());
        for p in ps {
            self.spawn(*p)?;
        }
        Ok(ps.len())
    }

    /// Attaches a particle to a game object `owner` (non-zero), so that
    /// [`Command::MoveGroup`] moves it with the object; 0 detaches it.
    pub fn attach(&mut self, id: ParticleId, owner: u32) -> Result<(), FluidError> {
        let i = self.particles.index_of(id).ok_or(FluidError::NoSuchParticle(id.0))?;
        self.particles.set_owner(i, owner);
        self.plan_dirty = true;
        Ok(())
    }

    /// Adds an emitter (its material must exist).
    pub fn add_emitter(&mut self, e: Emitter) -> Result<(), FluidError> {
        if self.materials.get(e.material).is_none() {
            return Err(FluidError::UnknownMaterial(e.material));
        }
        self.emitters.push(e);
        Ok(())
    }

    /// Edits the terrain between frames; the collision field is updated incrementally and the
    /// fluid reacts from the next frame. `edit` returns the dirty rectangle of its change.
    pub fn edit_terrain(
        &mut self,
        edit: impl FnOnce(&mut WallMap) -> Result<Rect, TerrainError>,
    ) -> Result<Rect, FluidError> {
        let dirty = edit(&mut self.wall).map_err(|e| FluidError::Terrain(e.to_string()))?;
        self.terrain_bits = terrain_bits(&self.wall);
        self.plan_dirty = true;
        self.pressure.walls_changed();
        self.field_engine
            .update_region(&self.wall, dirty, &mut self.field)
            .map_err(|e| FluidError::Terrain(e.to_string()))?;
        // Moving particles the edit buried are pushed out by the next frame's update (along the
        // field's normal, which a brush's depth needs); solids that bake join the terrain now.
        if self.settle_under_new_terrain(dirty, false) > 0 {
            self.particles.compact(&mut self.counts);
            self.grid_dirty = true;
        }
        Ok(dirty)
    }

    /// One frame of 1/60 s.
    pub fn step(&mut self) -> StepReport {
        self.advance(FRAME_DT)
    }

    /// One frame of `dt` seconds (0 < dt <= 0.1): the Verlet step is time-corrected, so a varying
    /// frame time adds no energy.
    pub fn step_dt(&mut self, dt: f32) -> Result<StepReport, FluidError> {
        in_range("dt", dt, 1e-5, 0.1)?;
        Ok(self.advance(dt))
    }

    fn advance(&mut self, dt: f32) -> StepReport {
        self.frame_start = Instant::now();
        self.timing.job_ms = [0.0; 7];
        self.events.clear();
        self.effect_spawned = 0;
        let mut report = self.apply_commands();
        if self.plan_dirty {
            self.rebuild_plan();
        }
        self.share_scratch();
        let sub = dt / self.settings.substeps as f32;
        // The whole chain runs inside the pool (see `spu_pool`).
        let spu = self.spu.clone();
        report.deleted += spu.run(|| {
            let mut deleted = 0;
            for s in 0..self.settings.substeps {
                let last = s + 1 == self.settings.substeps;
                if last {
                    self.records.lock().unwrap_or_else(|e| e.into_inner()).clear();
                }
                deleted += self.substep(sub, last);
            }
            deleted
        });
        report.spawned += self.effect_spawned;
        self.frame += 1;
        self.timing.frame_ms = self.frame_start.elapsed().as_secs_f64() * 1e3;
        let mut recs = self.records.lock().unwrap_or_else(|e| e.into_inner());
        recs.sort_by_key(|r| (r.start_ns, r.worker));
        self.timing.packets.clear();
        self.timing.packets.extend_from_slice(&recs);
        report
    }

    /// Moves every particle of `owner` by `delta`. For solid particles (interactors) the move is
    /// also their velocity, so the fluid they push gets the object's momentum; others keep theirs.
    fn move_group(&mut self, owner: u32, delta: Vec2) {
        if owner == 0 || self.particles.owner.is_empty() {
            return;
        }
        // The group's few found 64 at a time (a test per particle was most of the move).
        let n = self.particles.len();
        for k0 in (0..n).step_by(64) {
            let owners = &self.particles.owner;
            for i in set_bits(block(k0, n, |i| owners[i] == owner)).map(|j| k0 + j) {
                let p = &mut self.particles;
                if self.mat.mobile[p.material[i] as usize] {
                    p.px[i] += delta.x;
                    p.py[i] += delta.y;
                } else {
                    p.px[i] = p.x[i];
                    p.py[i] = p.y[i];
                }
                p.x[i] += delta.x;
                p.y[i] += delta.y;
                self.rekey(i);
            }
        }
        self.grid_dirty = true;
    }

    /// Sets particle `i`'s grid key from where it is now (the cells its contact disc touches).
    fn rekey(&mut self, i: usize) {
        let p = &mut self.particles;
        let r = self.mat.radius[p.material[i] as usize] + self.settings.effective_margin();
        p.key[i] = self.shape.key(p.x[i], p.y[i], r).0;
    }

    /// Moves the particles of a game object every frame from now on (a zero velocity stops
    /// them): characters and moving objects that carry interactors.
    pub fn set_group_motion(&mut self, m: GroupMotion) -> Result<(), FluidError> {
        super::error::finite("group velocity x", m.velocity.x)?;
        super::error::finite("group velocity y", m.velocity.y)?;
        if m.owner == 0 {
            return Err(FluidError::BadSetting { what: "owner", why: "0 means no owner".into() });
        }
        if m.period == Some(0) {
            return Err(FluidError::BadSetting { what: "group motion period", why: "must be at least 1 frame".into() });
        }
        self.group_motion.retain(|g| g.owner != m.owner);
        if m.velocity != Vec2::ZERO {
            self.group_motion.push(GroupMotion { start: self.frame, ..m });
            self.group_motion.sort_by_key(|g| g.owner);
        }
        Ok(())
    }

    fn apply_commands(&mut self) -> StepReport {
        let mut report = StepReport::default();
        for k in 0..self.group_motion.len() {
            let g = self.group_motion[k];
            self.move_group(g.owner, g.velocity_at(self.frame));
        }
        let mut pending = std::mem::take(&mut self.pending);
        self.commands.drain_into(&mut pending);
        for c in pending.drain(..) {
            if let Err(e) = self.apply(&c, &mut report) {
                report.rejected.push((c, e));
            }
        }
        self.pending = pending;
        let mut buf = std::mem::take(&mut self.spawn_buf);
        for e in &mut self.emitters {
            e.emit(self.settings.seed, self.frame, &mut buf);
        }
        for p in buf.drain(..) {
            match self.spawn(p) {
                Ok(_) => report.spawned += 1,
                Err(FluidError::Full { .. }) => break,
                Err(_) => {}
            }
        }
        self.spawn_buf = buf;
        report
    }

    fn apply(&mut self, c: &Command, report: &mut StepReport) -> Result<(), FluidError> {
        let per_step = self.dt_prev.max(1e-6) / FRAME_DT;
        match c {
            Command::Spawn(p) => {
                self.spawn(*p)?;
                report.spawned += 1;
            }
            Command::SpawnMany(ps) => report.spawned += self.spawn_many(ps)?,
            Command::Delete(id) => {
                let i = self.particles.index_of(*id).ok_or(FluidError::NoSuchParticle(id.0))?;
                self.particles.mark_delete(i);
                self.particles.compact(&mut self.counts);
                report.deleted += 1;
                self.grid_dirty = true;
                self.plan_dirty = true;
            }
            Command::SetVelocity(id, v) => {
                let i = self.particles.index_of(*id).ok_or(FluidError::NoSuchParticle(id.0))?;
                super::error::finite("velocity x", v.x)?;
                super::error::finite("velocity y", v.y)?;
                let v = if self.dt_prev > 0.0 { *v * per_step } else { *v };
                self.particles.set_vel(i, v);
            }
            Command::SetPosition(id, p) => {
                let i = self.particles.index_of(*id).ok_or(FluidError::NoSuchParticle(id.0))?;
                super::error::finite("position x", p.x)?;
                super::error::finite("position y", p.y)?;
                self.particles.set_pos(i, *p);
                self.rekey(i);
                self.grid_dirty = true;
            }
            Command::MoveGroup { owner, delta } => {
                super::error::finite("delta x", delta.x)?;
                super::error::finite("delta y", delta.y)?;
                self.move_group(*owner, *delta);
            }
        }
        Ok(())
    }

    /// Runs one substep; returns how many particles were deleted.
    fn substep(&mut self, dt: f32, last: bool) -> usize {
        // Every change between frames keeps the keys current (spawns, moves and deletions set or
        // carry them), so only the grid is (re)built: the grid job of the chain, for this step.
        if self.grid_dirty {
            self.build_grid();
        }
        self.size_effect_buffers();
        self.collide(dt);
        self.gather();
        self.pressure();
        self.update(dt);
        self.effects(last);
        let deleted = self.compact();
        self.push_effect_spawns();
        if last && self.frame.is_multiple_of(SORT_EVERY) {
            self.sort_particles();
        }
        // The grid job for the next step runs at its start, once the game's commands between
        // frames are in: commands that move particles (a character's interactors every frame)
        // would otherwise have it built twice. Nothing reads the grid in between, so this changes
        // no result.
        self.grid_dirty = true;
        self.dt_prev = dt;
        deleted
    }

    /// Index-range packet bounds for `n` items of `bytes` each, on `workers`.
    fn index_bounds(out: &mut Vec<usize>, n: usize, bytes: usize, budget: usize, workers: usize) {
        // With more than one worker, at least four packets each: a particle's cost varies over
        // the stage (walls, solids, reactions), and a worker done early then takes a share of
        // the costly region's packets (mixed, 2 workers, in-process alternation against one
        // packet a worker at the budget: update -0.002/-0.016/-0.056 ms, gather
        // -0.015/-0.022/0.000 ms; on the dam break, -0.01 to -0.03 ms on gather).
        let share = if workers > 1 { workers * INDEX_PACKETS_PER_WORKER } else { 1 };
        let per = packet_target(n, (budget / bytes).max(1), share);
        out.clear();
        let mut a = 0;
        out.push(0);
        while a < n {
            a = (a + per).min(n);
            out.push(a);
        }
    }

    /// Sizes the per-frame effect outputs the plan needs (they keep their capacity).
    fn size_effect_buffers(&mut self) {
        let n = self.particles.len();
        let plan = self.plan;
        // Collide writes every grid entry's record and gather every particle's touch mask before
        // anything reads them, so these keep last step's values and only a longer buffer has its
        // new tail filled (filling all of them was ~1 MB of serial stores a step).
        if plan.pair_effects() {
            self.out_fx.resize(self.grid.entries.len(), EntryFx::default());
        } else {
            self.out_fx.clear();
        }
        if plan.contacts {
            self.touched.resize(n, 0);
        } else {
            self.touched.clear();
        }
        let on = plan.motion_events;
        self.strength.clear();
        if on {
            self.strength.resize(n, 0.0);
        }
        self.spawn_rule.clear();
        if plan.spawns {
            self.spawn_rule.resize(n, 0);
        }
    }

    fn collide(&mut self, dt: f32) {
        let t = Instant::now();
        let n_entries = self.grid.entries.len();
        reserve_with_headroom(&mut self.out, n_entries);
        self.out.resize(n_entries, EntryOut::default());
        // Packets of whole cells, cut when their entries would overflow the local store or
        // reach the even share.
        let per = (self.settings.packet_budget / COLLIDE_BYTES).max(1);
        let start = &self.grid.start;
        let b = &mut self.bounds;
        let cell_entries = |c: usize| (start[c + 1] - start[c]) as usize;
        cut_packets(self.shape.cells(), n_entries, cell_entries, per, self.settings.workers, &mut b.collide_cells);
        b.collide.clear();
        b.collide.extend(b.collide_cells.iter().map(|&c| start[c] as usize));
        let p = &self.particles;
        let inputs = jobs::collide::Inputs {
            x: &p.x,
            y: &p.y,
            px: &p.px,
            py: &p.py,
            bias: &p.bias,
            material: &p.material,
            key: &p.key,
            id: &p.id,
            temp: if self.plan.heat { &p.temp } else { &[] },
        };
        let params = jobs::collide::PairParams {
            stiffness: self.settings.stiffness,
            damping: self.settings.pair_damping,
            soft: self.settings.soft_overlap,
            hard: self.settings.hard_core,
            radius: &self.mat.radius,
            heat_pair: &self.mat.heat_pair,
            heat_scale: dt / FRAME_DT,
            pair: &self.mat.pair,
            pair_rows: &self.mat.pair_rows,
            materials: self.mat.len(),
        };
        let (grid, shape, cells, bounds) = (&self.grid, &self.shape, &self.bounds.collide_cells, &self.bounds.collide);
        let (pool, scratch, records, frame_start) = (&*self.spu, &self.scratch, &self.records, self.frame_start);
        let fx = (!self.out_fx.is_empty()).then_some(&mut self.out_fx[..]);
        let out = (&mut self.out[..], fx);
        pool.install(|| {
            run_packets(out, bounds, 0, &|k, e0, (out, fx): (&mut [EntryOut], Option<&mut [EntryFx]>)| {
                let start = Instant::now();
                let mut s = worker_scratch(scratch);
                let n = jobs::collide::run(grid, shape, cells[k], e0, out, fx, &inputs, &params, &mut s.ls);
                drop(s);
                push_record(records, frame_start, Job::Collide, start, n);
            });
        });
        self.timing.job_ms[Job::Collide.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn gather(&mut self) {
        let t = Instant::now();
        let n = self.particles.len();
        Self::index_bounds(
            &mut self.bounds.gather,
            n,
            GATHER_BYTES,
            self.settings.packet_budget,
            self.settings.workers,
        );
        let p = &mut self.particles;
        let temp = (self.plan.heat && !p.temp.is_empty()).then_some(&mut p.temp[..]);
        let touched = (!self.touched.is_empty()).then_some(&mut self.touched[..]);
        let data = ((&mut p.x[..], &mut p.y[..]), (&mut p.px[..], &mut p.py[..]), (&mut p.bias[..], (temp, touched)));
        let (keys, material) = (&p.key, &p.material);
        let ctx = jobs::gather::Context {
            field: &self.field,
            material,
            radius: &self.mat.radius,
            fx: &self.out_fx,
            heat_cap: &self.mat.heat_cap,
        };
        let (grid, shape, out, bias) = (&self.grid, &self.shape, &self.out, &self.settings.bias);
        let bounds = &self.bounds.gather;
        let (pool, scratch, records, frame_start) = (&*self.spu, &self.scratch, &self.records, self.frame_start);
        pool.install(|| {
            run_packets(data, bounds, 0, &|_k, i0, ((x, y), (px, py), (b, (temp, touched))): Gathered| {
                let start = Instant::now();
                let mut s = worker_scratch(scratch);
                let items = jobs::gather::run(
                    grid,
                    shape,
                    out,
                    keys,
                    i0,
                    jobs::gather::Outputs { x, y, px, py, bias: b, temp, touched },
                    bias,
                    &ctx,
                    &mut s.cursors,
                );
                drop(s);
                push_record(records, frame_start, Job::Gather, start, items);
            });
        });
        self.timing.job_ms[Job::Gather.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn pressure(&mut self) {
        if !self.settings.pressure.enabled {
            return;
        }
        let t = Instant::now();
        let p = &self.particles;
        self.pressure.solve(
            &p.x,
            &p.y,
            &p.px,
            &p.py,
            &self.field,
            self.rest_weight,
            &self.settings.pressure,
            &self.spu,
            self.plan.non_liquids.then_some((&p.material[..], &self.mat.liquid[..])),
        );
        push_record(&self.records, self.frame_start, Job::Pressure, t, self.pressure.cells() as u32);
        self.timing.job_ms[Job::Pressure.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn update(&mut self, dt: f32) {
        let t = Instant::now();
        let n = self.particles.len();
        Self::index_bounds(
            &mut self.bounds.update,
            n,
            UPDATE_BYTES,
            self.settings.packet_budget,
            self.settings.workers,
        );
        let dt_prev = if self.dt_prev > 0.0 { self.dt_prev } else { dt };
        let g = self.settings.gravity * (dt * (dt + dt_prev) * 0.5);
        let frames_per_step = dt / FRAME_DT;
        let params = jobs::update::StepParams {
            gravity: g,
            time_ratio: dt / dt_prev,
            drag: 1.0 - (1.0 - self.settings.drag).powf(frames_per_step),
            max_speed: self.settings.max_speed * frames_per_step,
            wall: self.settings.wall,
            radius: &self.mat.radius,
            gravity_scale: &self.mat.gravity,
            damping: &self.mat.damping,
            margin: self.settings.effective_margin(),
            pic: self.settings.pressure.pic,
            width: self.wall.width() as f32,
            height: self.wall.height() as f32,
        };
        let plan = self.plan;
        let rules_of = effects::reactions::rules_by_material(&self.reactions.rules, plan.rules);
        let calm = effects::reactions::Calm::new(&self.reactions.rules, &rules_of, &self.mat.transitions);
        let effect_params = jobs::update::EffectParams {
            rules: &self.reactions.rules,
            rules_of,
            calm: &calm,
            transitions: &self.mat.transitions,
            mobile: &self.mat.mobile,
            liquid: &self.mat.liquid,
            fade: &self.mat.fade,
            frame: self.frame,
            motion_threshold: plan.motion_events.then_some(self.motion_settings.threshold * frames_per_step),
            reactions: plan.rules != 0 || plan.transitions,
        };
        let p = &mut self.particles;
        let has_temp = p.has_temperatures();
        let data = (
            (&mut p.x[..], &mut p.y[..]),
            (&mut p.px[..], &mut p.py[..]),
            (&mut p.key[..], &mut p.flags[..]),
            &mut p.material[..],
        );
        let temp = has_temp.then_some(&mut p.temp[..]);
        let strength = (!self.strength.is_empty()).then_some(&mut self.strength[..]);
        let spawn_rule = (!self.spawn_rule.is_empty()).then_some(&mut self.spawn_rule[..]);
        let fx_data = (temp, (strength, spawn_rule));
        let (ids, touched) = (&p.id, &self.touched);
        let (field, shape) = (&self.field, &self.shape);
        let pressure = self.settings.pressure.enabled.then_some(&self.pressure);
        let mass = &self.mat.mass;
        let bounds = &self.bounds.update;
        let (pool, records, frame_start) = (&*self.spu, &self.records, self.frame_start);
        let effects = plan.particle_effects();
        pool.install(|| {
            run_packets((data, fx_data), bounds, 0, &|_k,
                                                      i0,
                                                      (
                ((x, y), (px, py), (key, flags), material),
                (temp, (strength, spawn_rule)),
            )| {
                let start = Instant::now();
                let o = jobs::update::Outputs { x, y, px, py, key, flags, material };
                let items = if effects {
                    let len = o.x.len();
                    let fx = jobs::update::Effects {
                        temp,
                        touched: (!touched.is_empty()).then(|| &touched[i0..i0 + len]),
                        strength,
                        spawn_rule: spawn_rule.unwrap_or(&mut []),
                        id: &ids[i0..i0 + len],
                    };
                    jobs::update::run_effects(field, shape, pressure, mass, o, fx, &params, &effect_params)
                } else {
                    jobs::update::run(field, shape, pressure, mass, o, &params)
                };
                push_record(records, frame_start, Job::Update, start, items);
            });
        });
        self.timing.job_ms[Job::Update.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    /// The serial effects pass between update and compact: interactor contacts, motion events,
    /// the spawns reactions asked for, terrain reactions (with the field updated where the
    /// terrain changed). Runs only when the plan has one of them.
    fn effects(&mut self, last_substep: bool) {
        let plan = self.plan;
        if !(plan.interactors || plan.motion_events || plan.spawns || plan.melt || plan.bake) {
            return;
        }
        let t = Instant::now();
        let p = &mut self.particles;
        if plan.interactors && last_substep {
            let (owner, material, touched, reports) = (&p.owner, &p.material, &self.touched, &self.mat.reports);
            self.contacts.update(owner, material, touched, reports, self.frame, &mut self.events);
        }
        if plan.motion_events {
            self.motion.collect(
                (self.wall.width(), self.wall.height()),
                &self.motion_settings,
                self.frame,
                (&p.x, &p.y, &p.material),
                &mut p.flags,
                &self.strength,
                &mut self.events,
            );
        }
        self.fx_spawns.clear();
        let room = self.settings.max_particles.saturating_sub(p.len());
        if plan.spawns && !self.spawn_rule.is_empty() {
            // The flagged few found 64 at a time (a test per particle was most of the scan).
            flag_masks(&p.flags, FLAG_SPAWN, &mut self.fx_masks);
            for i in set_indices(self.fx_masks.iter().copied()) {
                p.flags[i] &= !FLAG_SPAWN;
                let Some(m) = self.reactions.rules.get(self.spawn_rule[i] as usize).and_then(|r| r.spawn) else {
                    continue;
                };
                if self.fx_spawns.len() >= room {
                    continue;
                }
                // Beside the parent, touching it, in a direction fixed by its id and the frame.
                let a = effects::reactions::chance_draw(p.id[i], self.frame, 0x5BA7) * std::f32::consts::TAU;
                let d = self.mat.radius[p.material[i] as usize] + self.mat.radius[m as usize];
                // Shifted there from the parent, which stops at walls: a parent lying on the
                // floor must not give birth inside it.
                let (parent, offset) = (Vec2::new(p.x[i], p.y[i]), Vec2::new(a.cos(), a.sin()) * d);
                let pos = terrain_contact::shift(&self.field, parent, offset, self.mat.radius[m as usize]);
                self.fx_spawns.push(NewParticle { pos, vel: p.vel(i), material: m, temperature: None });
            }
        }
        if plan.melt || plan.bake {
            let temp_empty: &mut [f32] = &mut [];
            let temp = if p.has_temperatures() { &mut p.temp[..] } else { temp_empty };
            let fields = effects::terrain::Fields {
                x: &p.x,
                y: &p.y,
                material: &p.material,
                id: &p.id,
                temp,
                flags: &mut p.flags,
            };
            let dirty = effects::terrain::run(
                &self.reactions.terrain,
                &self.mat.radius,
                self.frame,
                &mut self.wall,
                &self.field,
                fields,
                &mut self.fx_spawns,
                room,
                (&mut self.fx_masks, &mut self.fx_deleted),
            );
            if !dirty.is_empty() {
                self.terrain_bits = terrain_bits(&self.wall);
                // The collision field is banded and incremental by validation; a failure here
                // would be a bug in the field, and the old field stays usable.
                let _ = self.field_engine.update_region(&self.wall, dirty, &mut self.field);
                self.pressure.walls_changed();
                self.terrain_edits += 1;
                self.settle_under_new_terrain(dirty, true);
            }
        }
        for e in &self.events {
            self.event_counts.add(e);
        }
        push_record(&self.records, self.frame_start, Job::Effects, t, self.particles.len() as u32);
        self.timing.job_ms[Job::Effects.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    /// After the terrain changed in `dirty`, the free particles whose centres the new field puts
    /// inside: those of a material that bakes into terrain join it (flagged for deletion, as the
    /// bake rule absorbed them); with `step_out`, the others go to the nearest free place,
    /// velocity kept, so that no frame ends with a centre in the terrain. The field's free
    /// pixels near a new wall pixel rise too, so a centre up to about two pixels from it,
    /// against older rock, can find itself inside: the rectangle grows by 3 px. Returns how many
    /// were absorbed.
    fn settle_under_new_terrain(&mut self, dirty: Rect, step_out: bool) -> usize {
        let p = &mut self.particles;
        let (x0, x1) = (dirty.x0 as f32 - 3.0, dirty.x1 as f32 + 3.0);
        let (y0, y1) = (dirty.y0 as f32 - 3.0, dirty.y1 as f32 + 3.0);
        let bakes = |m: u8| {
            self.reactions.terrain.iter().any(|t| matches!(*t, TerrainRule::Bake { material, .. } if material == m))
        };
        let mut absorbed = 0;
        for i in 0..p.len() {
            let (x, y) = (p.x[i], p.y[i]);
            if x < x0 || x > x1 || y < y0 || y > y1 || p.owner(i) != 0 || p.flags[i] & FLAG_DELETE != 0 {
                continue;
            }
            let c = Vec2::new(x, y);
            if bakes(p.material[i]) {
                if self.field.sample(c) > 0.0 {
                    p.flags[i] |= FLAG_DELETE;
                    absorbed += 1;
                }
            } else if step_out {
                let r = self.mat.radius[p.material[i] as usize];
                if let Some(q) = terrain_contact::out_of_walls(&self.field, c, r) {
                    let d = q - c;
                    (p.x[i], p.y[i], p.px[i], p.py[i]) = (q.x, q.y, p.px[i] + d.x, p.py[i] + d.y);
                }
            }
        }
        absorbed
    }

    /// Adds the particles the effects pass created (after compaction, before the grid).
    fn push_effect_spawns(&mut self) {
        if self.fx_spawns.is_empty() {
            return;
        }
        let spawns = std::mem::take(&mut self.fx_spawns);
        for q in &spawns {
            if self.spawn(*q).is_err() {
                break;
            }
            self.effect_spawned += 1;
        }
        self.fx_spawns = spawns;
        self.fx_spawns.clear();
    }

    fn compact(&mut self) -> usize {
        let t = Instant::now();
        let removed = jobs::compact::run(&mut self.particles, &mut self.counts);
        if removed > 0 {
            self.plan_dirty = true;
        }
        if self.plan.rules != 0 || self.plan.transitions {
            // Reactions changed materials: count again.
            count_materials(&self.particles.material, &mut self.counts);
        }
        push_record(&self.records, self.frame_start, Job::Compact, t, removed);
        self.timing.job_ms[Job::Compact.index()] += t.elapsed().as_secs_f64() * 1e3;
        removed as usize
    }

    /// Puts the particles back in cell order (see `Particles::sort_by_cell`), serially, as part
    /// of the compact job: the keys are the next grid's, so its entries come out in index order.
    fn sort_particles(&mut self) {
        let t = Instant::now();
        let (gw, cells) = (self.shape.gw, self.shape.cells());
        // The grid's entries are rebuilt right after: their buffer is free until then.
        let moved = self.particles.sort_by_cell(gw, cells, &mut self.sort, &mut self.grid.entries);
        push_record(&self.records, self.frame_start, Job::Compact, t, moved as u32);
        self.timing.job_ms[Job::Compact.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn build_grid(&mut self) {
        let t = Instant::now();
        let (gw, gh) = (self.shape.gw, self.shape.gh);
        // Regions of whole cell rows, sized from the last grid's rows (the bounds only change
        // timing, never the result).
        // An empty row still weighs one, so that regions of empty rows stay bounded too.
        let per = (self.settings.packet_budget / GRID_BYTES).max(1);
        let row_entries = |gy: usize| ((self.grid.start[(gy + 1) * gw] - self.grid.start[gy * gw]) as usize).max(1);
        let total: usize = (0..gh).map(row_entries).sum();
        let b = &mut self.bounds;
        cut_packets(gh, total, row_entries, per, self.settings.workers, &mut b.region_rows);
        b.region_cells.clear();
        b.region_cells.extend(b.region_rows.iter().map(|&r| r * gw));
        jobs::grid_build::chunk_rows(&self.particles.key, &mut self.bounds.key_rows);
        // Phase 1: counts per cell, into start[1..].
        let keys = &self.particles.key;
        let key_rows = &self.bounds.key_rows;
        let shape = &self.shape;
        let (pool, records, frame_start) = (&*self.spu, &self.records, self.frame_start);
        let rows = &self.bounds.region_rows;
        let cells = &self.bounds.region_cells;
        let counts = &mut self.grid.start[1..];
        let scratch = &self.scratch;
        pool.install(|| {
            run_packets(counts, cells, 0, &|k, _c0, counts: &mut [u32]| {
                let start = Instant::now();
                let mut s = worker_scratch(scratch);
                let hist = &mut s.count_hist;
                let n = jobs::grid_build::count(keys, key_rows, shape, rows[k], rows[k + 1], counts, hist);
                drop(s);
                push_record(records, frame_start, Job::Grid, start, n);
            });
        });
        // Serial prefix sum (one pass over the cells).
        self.grid.start[0] = 0;
        for c in 0..self.shape.cells() {
            self.grid.start[c + 1] += self.grid.start[c];
        }
        let total = self.grid.start[self.shape.cells()] as usize;
        reserve_with_headroom(&mut self.grid.entries, total);
        self.grid.entries.resize(total, 0);
        let b = &mut self.bounds;
        b.region_entries.clear();
        b.region_entries.extend(b.region_cells.iter().map(|&c| self.grid.start[c] as usize));
        // Phase 2: fill.
        let starts = &self.grid.start;
        let rows = &self.bounds.region_rows;
        let bounds = &self.bounds.region_entries;
        let key_rows = &self.bounds.key_rows;
        let scratch = &self.scratch;
        let entries = &mut self.grid.entries[..];
        pool.install(|| {
            run_packets(entries, bounds, 0, &|k, e0, entries: &mut [u32]| {
                let start = Instant::now();
                let (c0, c1) = (rows[k] * gw, rows[k + 1] * gw);
                let local: &[u32] = &starts[c0..c1];
                let mut s = worker_scratch(scratch);
                let WorkerScratch { fill_starts, fill_cursor, .. } = &mut *s;
                // Starts relative to this region's slice.
                fill_starts.clear();
                fill_starts.extend(local.iter().map(|&v| v - e0 as u32));
                let n = jobs::grid_build::fill(
                    keys,
                    key_rows,
                    shape,
                    rows[k],
                    rows[k + 1],
                    fill_starts,
                    entries,
                    fill_cursor,
                );
                drop(s);
                push_record(records, frame_start, Job::Grid, start, n);
            });
        });
        self.grid_dirty = false;
        self.timing.job_ms[Job::Grid.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    /// Gives every worker's scratch the largest capacity any of them has grown to. Packets go to
    /// whichever worker is free, so without this a worker that first meets a long cell list
    /// after warm-up would allocate, and whether a frame allocates would depend on scheduling.
    fn share_scratch(&mut self) {
        let cells = self.shape.cells();
        let (mut ls, mut fill) = (0, 0);
        for s in &mut self.scratch {
            let s = s.get_mut().unwrap_or_else(|e| e.into_inner());
            ls = ls.max(s.ls.capacity());
            fill = fill.max(s.fill_starts.capacity()).max(s.fill_cursor.capacity());
        }
        for s in &mut self.scratch {
            let s = s.get_mut().unwrap_or_else(|e| e.into_inner());
            s.ls.reserve(ls);
            s.cursors.size_for(cells);
            grow_to(&mut s.fill_starts, fill);
            grow_to(&mut s.fill_cursor, fill);
            grow_to(&mut s.count_hist, jobs::grid_build::hist_len(self.shape.gw, self.shape.gh));
        }
    }

    /// Bytes held by the simulation's per-particle and per-entry storage (capacities), without the
    /// terrain, its field and the fixed-size pressure grid.
    pub fn particle_bytes(&self) -> usize {
        let p = &self.particles;
        let f = |v: &Vec<f32>| v.capacity() * 4;
        f(&p.x)
            + f(&p.y)
            + f(&p.px)
            + f(&p.py)
            + f(&p.bias)
            + p.material.capacity()
            + p.flags.capacity()
            + p.id.capacity() * 4
            + p.key.capacity() * 4
            + p.owner.capacity() * 4
            + p.slot_bytes()
            + self.sort.bytes()
            + self.grid.entries.capacity() * 4
            + self.out.capacity() * std::mem::size_of::<EntryOut>()
    }

    /// Bytes of the fixed-size grids (cell starts and the pressure grid).
    pub fn grid_bytes(&self) -> usize {
        self.grid.start.capacity() * 4 + self.pressure.bytes()
    }

    /// The pressure of the projection at a point (0 where there is no fluid), for overlays.
    pub fn pressure_at(&self, p: Vec2) -> f32 {
        self.pressure.pressure(p.x, p.y)
    }

    /// Summary numbers of the current state.
    pub fn stats(&self) -> Stats {
        let p = &self.particles;
        let per_frame = if self.dt_prev > 0.0 { FRAME_DT / self.dt_prev } else { 1.0 };
        let mut s = Stats { particles: p.len(), ..Stats::default() };
        for i in 0..p.len() {
            let fields = [p.x[i], p.y[i], p.px[i], p.py[i], p.bias[i]];
            if fields.iter().any(|v| !v.is_finite()) {
                s.nan_particles += 1;
                continue;
            }
            // Particles attached to game objects go where the game moves them, walls or not.
            if p.owner(i) == 0 && self.field.sample(Vec2::new(p.x[i], p.y[i])) > 0.5 {
                s.inside_walls += 1;
            }
            let v = p.vel(i) * per_frame;
            s.max_speed = s.max_speed.max(v.length());
            s.kinetic_energy += 0.5 * self.mat.mass[p.material[i] as usize] as f64 * v.length_squared() as f64;
        }
        s
    }
}

/// The terrain materials present in a wall bitmap, as bits.
fn terrain_bits(wall: &WallMap) -> u64 {
    let mut seen = [false; 256];
    for &c in wall.cells() {
        seen[c as usize] = true;
    }
    seen.iter().enumerate().filter(|(i, s)| **s && *i < 64).fold(0, |acc, (i, _)| acc | (1u64 << i))
}

fn push_record(records: &Mutex<Vec<PacketRecord>>, frame_start: Instant, job: Job, start: Instant, items: u32) {
    let rec = PacketRecord {
        job,
        worker: spu_pool::worker_index() as u16,
        start_ns: start.duration_since(frame_start).as_nanos() as u64,
        end_ns: frame_start.elapsed().as_nanos() as u64,
        items,
    };
    records.lock().unwrap_or_else(|e| e.into_inner()).push(rec);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::materials::WATER;

    #[test]
    fn material_counts_match_a_plain_count() {
        // Runs of one material and mixed stretches, lengths not a multiple of four.
        let mut s = 11u32;
        for n in [0usize, 1, 3, 4, 7, 1001] {
            let material: Vec<u8> = (0..n)
                .map(|i| {
                    s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    if i % 50 < 30 { 2 } else { (s >> 24) as u8 % 9 }
                })
                .collect();
            let mut counts = vec![7u32; 9];
            count_materials(&material, &mut counts);
            let plain: Vec<u32> = (0..9).map(|m| material.iter().filter(|&&x| x == m).count() as u32).collect();
            assert_eq!(counts, plain, "{n} particles");
        }
    }

    /// The impulse every particle gets from the grid's pairs (collide + gather) equals a brute
    /// force over all pairs: no pair missed, none counted twice.
    #[test]
    fn grid_pairs_equal_brute_force() {
        let wall = crate::fluid::scenes::closed_box(64, 64);
        // No velocities and no bias: every overlapping pair gives an impulse and a shift.
        let settings = SimSettings {
            workers: 2,
            gravity: Vec2::ZERO,
            cell_size: 3.0,
            soft_overlap: 0.0,
            bias: crate::fluid::settings::BiasSettings::off(),
            ..SimSettings::default()
        };
        let mut sim = Sim::new(wall, MaterialTable::water_only(), settings).unwrap();
        let mut s = 7u32;
        for _ in 0..600 {
            s = crate::terrain::cave::hash32(s);
            let x = 8.0 + (s % 4800) as f32 / 100.0;
            s = crate::terrain::cave::hash32(s);
            let y = 8.0 + (s % 4800) as f32 / 100.0;
            sim.spawn(NewParticle::at(Vec2::new(x, y), WATER)).unwrap();
        }
        // Spawning sets each particle's key. The jobs run inside the pool, as in a frame.
        let before: Vec<(f32, f32)> =
            (0..sim.particles.len()).map(|i| (sim.particles.x[i], sim.particles.y[i])).collect();
        let spu = sim.spu.clone();
        spu.run(|| {
            sim.build_grid();
            sim.collide(FRAME_DT);
            sim.gather();
        });
        let p = &sim.particles;
        let st = &sim.settings;
        for i in 0..p.len() {
            let (mut fx, mut fy, mut vx, mut vy) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            // Sums of magnitudes, which bound each cell's record of the particle.
            let (mut afx, mut afy, mut avx, mut avy) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for j in 0..p.len() {
                if i == j {
                    continue;
                }
                let (dx, dy) = ((before[j].0 - before[i].0) as f64, (before[j].1 - before[i].1) as f64);
                let d = (dx * dx + dy * dy).sqrt();
                if d >= 1.0 {
                    continue;
                }
                let shift = st.hard_core as f64 * (1.0 - d - st.soft_overlap as f64).max(0.0);
                fx -= dx / d * shift * 0.5;
                fy -= dy / d * shift * 0.5;
                let imp = st.stiffness as f64 * (1.0 - d);
                vx -= dx / d * imp * 0.5;
                vy -= dy / d * imp * 0.5;
                afx += (dx / d * shift * 0.5).abs();
                afy += (dy / d * shift * 0.5).abs();
                avx += (dx / d * imp * 0.5).abs();
                avy += (dy / d * imp * 0.5).abs();
            }
            // Tolerance: each cell's record is rounded to half precision (a relative error of at
            // most 2^-11 of a record, whose magnitude is at most the sum of its pairs'), plus
            // 1e-5 for the f32 sums and position round-off (positions < 64 px, ulp 4e-6).
            let tol = |a: f64| a * 2f64.powi(-11) + 1e-5;
            let got = ((p.x[i] - before[i].0) as f64, (p.y[i] - before[i].1) as f64);
            assert!(
                (got.0 - fx).abs() < tol(afx) && (got.1 - fy).abs() < tol(afy),
                "particle {i}: grid {got:?}, brute force ({fx}, {fy})"
            );
            let v = ((p.x[i] - p.px[i]) as f64, (p.y[i] - p.py[i]) as f64);
            assert!(
                (v.0 - vx).abs() < tol(avx) && (v.1 - vy).abs() < tol(avy),
                "particle {i}: grid velocity {v:?}, brute force ({vx}, {vy})"
            );
        }
    }
}
