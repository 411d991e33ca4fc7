//! The stage running inside the editor: the world built from the authored stage, the
//! simulation, the renderer and its last frame. Reset rebuilds from the document; terrain and
//! fluid edits made while the simulation has run go into it live (the field updates
//! incrementally, the fluid reacts at once). The document is only ever read here.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec2;

use crate::fluid::{NewParticle, Sim};
use crate::render::{Frame, Overlays, RenderSettings, Renderer, View};
use crate::stage::{self, FluidBody, Stage, TemplateLibrary, TerrainOp, World};

/// Output pixels per stage pixel of the canvas picture.
pub const CANVAS_SCALE: usize = 2;

pub struct Runtime {
    pub world: Option<World>,
    pub sim: Option<Sim>,
    renderer: Option<Renderer>,
    art: Option<Vec<u8>>,
    /// The size and terrain recipe `art` was drawn from.
    art_of: Option<(u32, u32, Vec<TerrainOp>)>,
    pub lib: TemplateLibrary,
    base: Option<PathBuf>,
    pub running: bool,
    /// Frames simulated since the last reset (0: the authored state).
    pub frames: u64,
    /// Whether the renderer holds a finished picture.
    rendered: bool,
    /// Bumped when the picture changes, for the texture upload.
    pub frame_serial: u64,
    pub error: Option<String>,
    pub overlays: Overlays,
    pub step_ms: f64,
    pub render_ms: f64,
    built: Option<u64>,
}

impl Runtime {
    pub fn new(stage_file: Option<&Path>) -> Self {
        Runtime {
            world: None,
            sim: None,
            renderer: None,
            art: None,
            art_of: None,
            lib: TemplateLibrary::for_stage(stage_file),
            base: stage_file.and_then(Path::parent).map(Path::to_path_buf),
            running: false,
            frames: 0,
            rendered: false,
            frame_serial: 0,
            error: None,
            overlays: Overlays::default(),
            step_ms: 0.0,
            render_ms: 0.0,
            built: None,
        }
    }

    /// Points template and bitmap lookups at a (new) stage file.
    pub fn set_file(&mut self, stage_file: Option<&Path>) {
        self.lib = TemplateLibrary::for_stage(stage_file);
        self.base = stage_file.and_then(Path::parent).map(Path::to_path_buf);
        self.built = None;
    }

    /// Forgets the loaded templates and rebuilds from `stage` on the next sync (a template file
    /// changed on disk).
    pub fn reload_templates(&mut self) {
        self.lib.reload();
        self.built = None;
        self.art_of = None;
    }

    /// Rebuilds everything from `stage` (a reset): the simulation starts over, paused.
    pub fn reset(&mut self, stage: &Stage, revision: u64) {
        self.running = false;
        self.frames = 0;
        self.built = Some(revision);
        match stage::build(stage, &mut self.lib, self.base.as_deref()) {
            Ok(world) => {
                self.error = None;
                self.art = self.draw_art(stage, &world);
                match world.scene.clone().into_sim() {
                    Ok(sim) => self.sim = Some(sim),
                    Err(e) => {
                        self.error = Some(format!("simulation: {e}"));
                        self.sim = None;
                    }
                }
                self.world = Some(world);
            }
            Err(e) => {
                self.error = Some(e.to_string());
                self.sim = None;
            }
        }
        if let Some(r) = &mut self.renderer {
            r.reset();
        }
        self.render();
    }

    fn draw_art(&mut self, stage: &Stage, world: &World) -> Option<Vec<u8>> {
        self.art_of = Some((stage.width, stage.height, stage.terrain.clone()));
        stage::art::draw(stage, world, &mut self.lib, CANVAS_SCALE as f32).ok().map(|p| p.data().to_vec())
    }

    /// Keeps the view in step with the document: before the simulation has run, any edit
    /// rebuilds the preview; after, edits are applied live by the editor and only the terrain
    /// art is redrawn here, when the terrain recipe changed (renaming a thing redraws nothing).
    pub fn sync(&mut self, stage: &Stage, revision: u64) {
        if self.built == Some(revision) {
            return;
        }
        if self.frames == 0 || self.sim.is_none() {
            self.reset(stage, revision);
        } else {
            self.built = Some(revision);
            let drawn = self
                .art_of
                .as_ref()
                .is_some_and(|(w, h, t)| (*w, *h) == (stage.width, stage.height) && *t == stage.terrain);
            if drawn {
                return;
            }
            if let Ok(world) = stage::build(stage, &mut self.lib, self.base.as_deref()) {
                self.art = self.draw_art(stage, &world);
            }
            self.render();
        }
    }

    /// One frame of simulation (and a new picture).
    pub fn step(&mut self) {
        let Some(sim) = &mut self.sim else { return };
        let t = Instant::now();
        sim.step();
        self.step_ms = t.elapsed().as_secs_f64() * 1e3;
        self.frames += 1;
        self.render();
    }

    /// The last picture (read in place: the renderer keeps it, nothing is copied per frame).
    pub fn frame(&self) -> Option<&Frame> {
        self.renderer.as_ref().filter(|_| self.rendered).map(|r| r.frame())
    }

    /// Renders the current state (see [`Runtime::frame`]).
    pub fn render(&mut self) {
        let Some(sim) = &self.sim else { return };
        let t = Instant::now();
        let (w, h) = (sim.wall().width() * CANVAS_SCALE, sim.wall().height() * CANVAS_SCALE);
        let fits = self.renderer.as_ref().is_some_and(|r| r.frame().width == w && r.frame().height == h);
        if !fits {
            let settings = RenderSettings { workers: 2, overlays: self.overlays, ..RenderSettings::default() };
            self.renderer = Renderer::new(settings, w, h).ok();
            self.rendered = false;
        }
        let Some(r) = &mut self.renderer else { return };
        r.set_overlays(self.overlays);
        let art = self.art.as_deref().filter(|a| a.len() == w * h * 4);
        match r.render(&View::of(sim, art)) {
            Ok(_) => {
                self.rendered = true;
                self.frame_serial += 1;
            }
            Err(e) => self.error = Some(format!("render: {e}")),
        }
        self.render_ms = t.elapsed().as_secs_f64() * 1e3;
    }

    /// A terrain edit into the running simulation (incremental field update).
    pub fn paint_live(&mut self, op: &TerrainOp) {
        let Some(sim) = &mut self.sim else { return };
        let (TerrainOp::Rect { material: m, .. } | TerrainOp::Brush { material: m, .. }) = op else { return };
        let Some(v) = stage::world::terrain_id(m.as_deref()) else {
            self.error = Some(format!("unknown terrain material {m:?}"));
            return;
        };
        if let Err(e) = sim.edit_terrain(|wall| stage::world::paint(wall, op, v)) {
            self.error = Some(e.to_string());
        }
        self.render();
    }

    /// New fluid poured into the running simulation.
    pub fn pour_live(&mut self, bodies: &[FluidBody]) {
        let Some(sim) = &mut self.sim else { return };
        let mut ps = Vec::new();
        for body in bodies {
            let Some(m) = sim.materials().by_name(&body.material) else { continue };
            stage::world::fill(&body.shape, body.spacing.max(0.25), sim.wall(), |p| {
                ps.push(NewParticle { pos: p, vel: Vec2::ZERO, material: m, temperature: body.temperature })
            });
        }
        if let Err(e) = sim.spawn_many(&ps) {
            self.error = Some(e.to_string());
        }
        self.render();
    }
}
