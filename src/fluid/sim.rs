//! The simulation: owns the particles, the terrain and its field, and runs the job chain of a
//! frame on the SPU pool — collide, gather, update, compact, grid — each job cut into packets that
//! fit the local-store budget. The game side talks to it through direct calls between frames and
//! through the command queue. Knows nothing of rendering or the editor.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use glam::Vec2;

use super::commands::{Command, CommandQueue};
use super::emitters::Emitter;
use super::error::{FluidError, in_range};
use super::grid::{Grid, GridShape};
use super::jobs::{self, EntryOut};
use super::materials::MaterialTable;
use super::particles::{NewParticle, ParticleId, Particles};
use super::settings::{FRAME_DT, SimSettings};
use super::split::run_packets;
use super::spu_pool::SpuPool;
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

/// Scratch of one worker, reused every frame.
#[derive(Default)]
struct WorkerScratch {
    ls: jobs::collide::LocalStore,
    cursors: jobs::gather::Cursors,
    fill_starts: Vec<u32>,
    fill_cursor: Vec<u32>,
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
}

/// The particle fields the gather job writes, cut alike into packets.
type Gathered<'a> = ((&'a mut [f32], &'a mut [f32]), (&'a mut [f32], &'a mut [f32]), &'a mut [f32]);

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
    /// Particles whose centre is deeper than 0.5 px inside a wall.
    pub inside_walls: usize,
    /// px per frame.
    pub max_speed: f32,
    /// Σ ½ m v², with v in px per frame and m relative to water.
    pub kinetic_energy: f64,
}

pub struct Sim {
    settings: SimSettings,
    materials: MaterialTable,
    mat_radius: Vec<f32>,
    mat_mass: Vec<f32>,
    mat_gravity: Vec<f32>,
    mat_damping: Vec<f32>,
    repulsion: Vec<f32>,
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
}

impl Sim {
    /// A simulation of `wall` with the given materials and settings (validated).
    pub fn new(wall: WallMap, materials: MaterialTable, settings: SimSettings) -> Result<Sim, FluidError> {
        settings.validate()?;
        if materials.is_empty() {
            return Err(FluidError::BadSetting { what: "materials", why: "no materials".into() });
        }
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
        let spu = SpuPool::new(settings.workers)
            .map_err(|e| FluidError::BadSetting { what: "workers", why: e.to_string() })?;
        let mut sim = Sim {
            scratch: (0..settings.workers).map(|_| Mutex::new(WorkerScratch::default())).collect(),
            settings,
            mat_radius: Vec::new(),
            mat_mass: Vec::new(),
            mat_gravity: Vec::new(),
            mat_damping: Vec::new(),
            repulsion: Vec::new(),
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
        };
        sim.refresh_material_arrays();
        let pc = sim.settings.pressure.cell;
        let (pgw, pgh) =
            ((sim.wall.width() as f32 / pc).ceil() as usize, (sim.wall.height() as f32 / pc).ceil() as usize);
        sim.pressure.resize(pgw.max(1), pgh.max(1), pc);
        // Particles per pressure cell at rest, scaled to the first material's radius.
        let r = sim.mat_radius[0];
        sim.rest_weight = pc * pc * sim.settings.pressure.rest_density * (0.5 / r) * (0.5 / r);
        Ok(sim)
    }

    fn refresh_material_arrays(&mut self) {
        let m = &self.materials;
        self.mat_radius = m.iter().map(|(_, x)| x.radius).collect();
        self.mat_mass = m.iter().map(|(_, x)| x.mass).collect();
        self.mat_gravity = m.iter().map(|(_, x)| x.gravity_scale).collect();
        self.mat_damping = m.iter().map(|(_, x)| x.damping).collect();
        let n = m.len();
        self.repulsion = (0..n * n).map(|k| m.repulsion((k / n) as u8, (k % n) as u8)).collect();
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
        let id = self.particles.push(p, self.settings.max_particles)?;
        let i = self.particles.len() - 1;
        let r = self.mat_radius[p.material as usize] + self.settings.effective_margin();
        self.particles.key[i] = self.shape.key(p.pos.x, p.pos.y, r).0;
        self.grid_dirty = true;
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
        self.field_engine
            .update_region(&self.wall, dirty, &mut self.field)
            .map_err(|e| FluidError::Terrain(e.to_string()))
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
        self.timing.job_ms = [0.0; 6];
        let mut report = self.apply_commands();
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
                deleted += self.substep(sub);
            }
            deleted
        });
        self.frame += 1;
        self.timing.frame_ms = self.frame_start.elapsed().as_secs_f64() * 1e3;
        let mut recs = self.records.lock().unwrap_or_else(|e| e.into_inner());
        recs.sort_by_key(|r| (r.start_ns, r.worker));
        self.timing.packets.clear();
        self.timing.packets.extend_from_slice(&recs);
        report
    }

    fn apply_commands(&mut self) -> StepReport {
        let mut report = StepReport::default();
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
                self.particles.compact();
                report.deleted += 1;
                self.grid_dirty = true;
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
                self.grid_dirty = true;
            }
            Command::MoveGroup { owner, delta } => {
                super::error::finite("delta x", delta.x)?;
                super::error::finite("delta y", delta.y)?;
                for i in 0..self.particles.len() {
                    if self.particles.owner(i) == *owner && *owner != 0 {
                        let p = self.particles.pos(i) + *delta;
                        self.particles.set_pos(i, p);
                    }
                }
                self.grid_dirty = true;
            }
        }
        Ok(())
    }

    /// Runs one substep; returns how many particles were deleted.
    fn substep(&mut self, dt: f32) -> usize {
        if self.grid_dirty {
            self.all_keys();
            self.build_grid();
        }
        self.collide();
        self.gather();
        self.pressure();
        self.update(dt);
        let deleted = self.compact();
        self.build_grid();
        self.dt_prev = dt;
        deleted
    }

    fn all_keys(&mut self) {
        let p = &mut self.particles;
        for i in 0..p.len() {
            let r = self.mat_radius[p.material[i] as usize] + self.settings.effective_margin();
            p.key[i] = self.shape.key(p.x[i], p.y[i], r).0;
        }
    }

    /// Index-range packet bounds for `n` items of `bytes` each.
    fn index_bounds(out: &mut Vec<usize>, n: usize, bytes: usize, budget: usize) {
        let per = (budget / bytes).max(1);
        out.clear();
        let mut a = 0;
        out.push(0);
        while a < n {
            a = (a + per).min(n);
            out.push(a);
        }
    }

    fn collide(&mut self) {
        let t = Instant::now();
        let n_entries = self.grid.entries.len();
        self.out.resize(n_entries, EntryOut::default());
        // Packets of whole cells, cut when their entries would overflow the local store.
        let per = (self.settings.packet_budget / COLLIDE_BYTES).max(1);
        let b = &mut self.bounds;
        b.collide.clear();
        b.collide_cells.clear();
        b.collide.push(0);
        b.collide_cells.push(0);
        let mut acc = 0;
        for c in 0..self.shape.cells() {
            let n = (self.grid.start[c + 1] - self.grid.start[c]) as usize;
            if acc > 0 && acc + n > per {
                b.collide.push(self.grid.start[c] as usize);
                b.collide_cells.push(c);
                acc = 0;
            }
            acc += n;
        }
        b.collide.push(n_entries);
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
        };
        let params = jobs::collide::PairParams {
            stiffness: self.settings.stiffness,
            damping: self.settings.pair_damping,
            soft: self.settings.soft_overlap,
            hard: self.settings.hard_core,
            radius: &self.mat_radius,
            mass: &self.mat_mass,
            repulsion: &self.repulsion,
            materials: self.mat_radius.len(),
        };
        let (grid, shape, cells, bounds) = (&self.grid, &self.shape, &self.bounds.collide_cells, &self.bounds.collide);
        let (pool, scratch, records, frame_start) = (self.spu.rayon(), &self.scratch, &self.records, self.frame_start);
        let out = &mut self.out[..];
        pool.install(|| {
            run_packets(out, bounds, 0, &|k, e0, out: &mut [EntryOut]| {
                let start = Instant::now();
                let w = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                let mut s = scratch[w].lock().unwrap_or_else(|e| e.into_inner());
                let n = jobs::collide::run(grid, shape, cells[k], e0, out, &inputs, &params, &mut s.ls);
                drop(s);
                push_record(records, frame_start, Job::Collide, start, n);
            });
        });
        self.timing.job_ms[Job::Collide.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn gather(&mut self) {
        let t = Instant::now();
        let n = self.particles.len();
        Self::index_bounds(&mut self.bounds.gather, n, GATHER_BYTES, self.settings.packet_budget);
        let p = &mut self.particles;
        let data = ((&mut p.x[..], &mut p.y[..]), (&mut p.px[..], &mut p.py[..]), &mut p.bias[..]);
        let (keys, material) = (&p.key, &p.material);
        let ctx = jobs::gather::Context { field: &self.field, material, radius: &self.mat_radius };
        let (grid, shape, out, bias) = (&self.grid, &self.shape, &self.out, &self.settings.bias);
        let bounds = &self.bounds.gather;
        let (pool, scratch, records, frame_start) = (self.spu.rayon(), &self.scratch, &self.records, self.frame_start);
        pool.install(|| {
            run_packets(data, bounds, 0, &|_k, i0, ((x, y), (px, py), b): Gathered| {
                let start = Instant::now();
                let w = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                let mut s = scratch[w].lock().unwrap_or_else(|e| e.into_inner());
                let items = jobs::gather::run(
                    grid,
                    shape,
                    out,
                    keys,
                    i0,
                    jobs::gather::Outputs { x, y, px, py, bias: b },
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
            self.spu.rayon(),
        );
        push_record(&self.records, self.frame_start, Job::Pressure, t, self.pressure.cells() as u32);
        self.timing.job_ms[Job::Pressure.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn update(&mut self, dt: f32) {
        let t = Instant::now();
        let n = self.particles.len();
        Self::index_bounds(&mut self.bounds.update, n, UPDATE_BYTES, self.settings.packet_budget);
        let dt_prev = if self.dt_prev > 0.0 { self.dt_prev } else { dt };
        let g = self.settings.gravity * (dt * (dt + dt_prev) * 0.5);
        let frames_per_step = dt / FRAME_DT;
        let params = jobs::update::StepParams {
            gravity: g,
            time_ratio: dt / dt_prev,
            drag: 1.0 - (1.0 - self.settings.drag).powf(frames_per_step),
            max_speed: self.settings.max_speed * frames_per_step,
            wall: self.settings.wall,
            radius: &self.mat_radius,
            gravity_scale: &self.mat_gravity,
            damping: &self.mat_damping,
            margin: self.settings.effective_margin(),
            pic: self.settings.pressure.pic,
            width: self.wall.width() as f32,
            height: self.wall.height() as f32,
        };
        let p = &mut self.particles;
        let material = &p.material;
        let data = (&mut p.x[..], &mut p.y[..], (&mut p.px[..], &mut p.py[..]), (&mut p.key[..], &mut p.flags[..]));
        let (field, shape) = (&self.field, &self.shape);
        let pressure = self.settings.pressure.enabled.then_some(&self.pressure);
        let mass = &self.mat_mass;
        let bounds = &self.bounds.update;
        let (pool, records, frame_start) = (self.spu.rayon(), &self.records, self.frame_start);
        pool.install(|| {
            run_packets(data, bounds, 0, &|_k, i0, (x, y, (px, py), (key, flags))| {
                let start = Instant::now();
                let m = &material[i0..i0 + x.len()];
                let items = jobs::update::run(
                    field,
                    shape,
                    pressure,
                    m,
                    mass,
                    jobs::update::Outputs { x, y, px, py, key, flags },
                    &params,
                );
                push_record(records, frame_start, Job::Update, start, items);
            });
        });
        self.timing.job_ms[Job::Update.index()] += t.elapsed().as_secs_f64() * 1e3;
    }

    fn compact(&mut self) -> usize {
        let t = Instant::now();
        let removed = jobs::compact::run(&mut self.particles);
        push_record(&self.records, self.frame_start, Job::Compact, t, removed);
        self.timing.job_ms[Job::Compact.index()] += t.elapsed().as_secs_f64() * 1e3;
        removed as usize
    }

    fn build_grid(&mut self) {
        let t = Instant::now();
        let (gw, gh) = (self.shape.gw, self.shape.gh);
        // Regions of whole cell rows, sized from the last grid's rows (the bounds only change
        // timing, never the result).
        let per = (self.settings.packet_budget / GRID_BYTES).max(1);
        let b = &mut self.bounds;
        b.region_rows.clear();
        b.region_rows.push(0);
        let mut acc = 0usize;
        for gy in 0..gh {
            let n = (self.grid.start[(gy + 1) * gw] - self.grid.start[gy * gw]) as usize;
            if acc > 0 && acc + n > per {
                b.region_rows.push(gy);
                acc = 0;
            }
            acc += n.max(1);
        }
        b.region_rows.push(gh);
        b.region_cells.clear();
        b.region_cells.extend(b.region_rows.iter().map(|&r| r * gw));
        // Phase 1: counts per cell, into start[1..].
        let keys = &self.particles.key;
        let shape = &self.shape;
        let (pool, records, frame_start) = (self.spu.rayon(), &self.records, self.frame_start);
        let rows = &self.bounds.region_rows;
        let cells = &self.bounds.region_cells;
        let counts = &mut self.grid.start[1..];
        pool.install(|| {
            run_packets(counts, cells, 0, &|k, _c0, counts: &mut [u32]| {
                let start = Instant::now();
                let n = jobs::grid_build::count(keys, shape, rows[k], rows[k + 1], counts);
                push_record(records, frame_start, Job::Grid, start, n);
            });
        });
        // Serial prefix sum (one pass over the cells).
        self.grid.start[0] = 0;
        for c in 0..self.shape.cells() {
            self.grid.start[c + 1] += self.grid.start[c];
        }
        let total = self.grid.start[self.shape.cells()] as usize;
        self.grid.entries.resize(total, 0);
        let b = &mut self.bounds;
        b.region_entries.clear();
        b.region_entries.extend(b.region_cells.iter().map(|&c| self.grid.start[c] as usize));
        // Phase 2: fill.
        let starts = &self.grid.start;
        let rows = &self.bounds.region_rows;
        let bounds = &self.bounds.region_entries;
        let scratch = &self.scratch;
        let entries = &mut self.grid.entries[..];
        pool.install(|| {
            run_packets(entries, bounds, 0, &|k, e0, entries: &mut [u32]| {
                let start = Instant::now();
                let (c0, c1) = (rows[k] * gw, rows[k + 1] * gw);
                let local: &[u32] = &starts[c0..c1];
                let w = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                let mut s = scratch[w].lock().unwrap_or_else(|e| e.into_inner());
                let WorkerScratch { fill_starts, fill_cursor, .. } = &mut *s;
                // Starts relative to this region's slice.
                fill_starts.clear();
                fill_starts.extend(local.iter().map(|&v| v - e0 as u32));
                let n = jobs::grid_build::fill(keys, shape, rows[k], rows[k + 1], fill_starts, entries, fill_cursor);
                drop(s);
                push_record(records, frame_start, Job::Grid, start, n);
            });
        });
        self.grid_dirty = false;
        self.timing.job_ms[Job::Grid.index()] += t.elapsed().as_secs_f64() * 1e3;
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
            if self.field.sample(Vec2::new(p.x[i], p.y[i])) > 0.5 {
                s.inside_walls += 1;
            }
            let v = p.vel(i) * per_frame;
            s.max_speed = s.max_speed.max(v.length());
            s.kinetic_energy += 0.5 * self.mat_mass[p.material[i] as usize] as f64 * v.length_squared() as f64;
        }
        s
    }
}

fn push_record(records: &Mutex<Vec<PacketRecord>>, frame_start: Instant, job: Job, start: Instant, items: u32) {
    let rec = PacketRecord {
        job,
        worker: rayon::current_thread_index().unwrap_or(0) as u16,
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
        sim.all_keys();
        sim.build_grid();
        let before: Vec<(f32, f32)> =
            (0..sim.particles.len()).map(|i| (sim.particles.x[i], sim.particles.y[i])).collect();
        sim.collide();
        sim.gather();
        let p = &sim.particles;
        let st = &sim.settings;
        for i in 0..p.len() {
            let (mut fx, mut fy, mut vx, mut vy) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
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
            }
            let got = ((p.x[i] - before[i].0) as f64, (p.y[i] - before[i].1) as f64);
            assert!(
                (got.0 - fx).abs() < 1e-4 && (got.1 - fy).abs() < 1e-4,
                "particle {i}: grid {got:?}, brute force ({fx}, {fy})"
            );
            let v = ((p.x[i] - p.px[i]) as f64, (p.y[i] - p.py[i]) as f64);
            assert!(
                (v.0 - vx).abs() < 1e-4 && (v.1 - vy).abs() < 1e-4,
                "particle {i}: grid velocity {v:?}, brute force ({vx}, {vy})"
            );
        }
    }
}
