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
use crate::terrain::{Rect, material};

/// Output pixels per stage pixel of the canvas picture.
pub const CANVAS_SCALE: usize = 2;

pub struct Runtime {
    pub world: Option<World>,
    pub sim: Option<Sim>,
    renderer: Option<Renderer>,
    art: Option<Vec<u8>>,
    pub lib: TemplateLibrary,
    base: Option<PathBuf>,
    pub running: bool,
    /// Frames simulated since the last reset (0: the authored state).
    pub frames: u64,
    pub frame: Option<Frame>,
    /// Bumped when `frame` changes, for the texture upload.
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
            lib: TemplateLibrary::for_stage(stage_file),
            base: stage_file.and_then(Path::parent).map(Path::to_path_buf),
            running: false,
            frames: 0,
            frame: None,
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
        stage::art::draw(stage, world, &mut self.lib, CANVAS_SCALE as f32).ok().map(|p| p.data().to_vec())
    }

    /// Keeps the view in step with the document: before the simulation has run, any edit
    /// rebuilds the preview; after, edits are applied live by the editor and only the terrain
    /// art is redrawn here.
    pub fn sync(&mut self, stage: &Stage, revision: u64) {
        if self.built == Some(revision) {
            return;
        }
        if self.frames == 0 || self.sim.is_none() {
            self.reset(stage, revision);
        } else {
            self.built = Some(revision);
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

    /// Renders the current state into `frame`.
    pub fn render(&mut self) {
        let Some(sim) = &self.sim else { return };
        let t = Instant::now();
        let (w, h) = (sim.wall().width() * CANVAS_SCALE, sim.wall().height() * CANVAS_SCALE);
        let fits = self.renderer.as_ref().is_some_and(|r| r.frame().width == w && r.frame().height == h);
        if !fits {
            let settings = RenderSettings { workers: 2, overlays: self.overlays, ..RenderSettings::default() };
            self.renderer = Renderer::new(settings, w, h).ok();
        }
        let Some(r) = &mut self.renderer else { return };
        r.set_overlays(self.overlays);
        let art = self.art.as_deref().filter(|a| a.len() == w * h * 4);
        match r.render(&View::of(sim, art)) {
            Ok(f) => {
                self.frame = Some(f.clone());
                self.frame_serial += 1;
            }
            Err(e) => self.error = Some(format!("render: {e}")),
        }
        self.render_ms = t.elapsed().as_secs_f64() * 1e3;
    }

    /// A terrain edit into the running simulation (incremental field update).
    pub fn paint_live(&mut self, op: &TerrainOp) {
        let Some(sim) = &mut self.sim else { return };
        let value = |m: &Option<String>| m.as_deref().and_then(material::from_name).unwrap_or(material::FREE);
        let r = match op {
            TerrainOp::Brush { material: m, radius, points } => {
                let (v, radius) = (value(m), *radius);
                let Some(&first) = points.first() else { return };
                // Discs along the stroke, no further apart than a quarter of the radius.
                let mut dabs = vec![first];
                for w in points.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let n = ((b - a).length() / (radius * 0.25).max(0.25)).ceil().clamp(1.0, 1e5) as usize;
                    dabs.extend((1..=n).map(|i| a + (b - a) * (i as f32 / n as f32)));
                }
                sim.edit_terrain(move |wall| {
                    let mut dirty = Rect::EMPTY;
                    for p in &dabs {
                        dirty = dirty.union(&wall.paint_disc(p.x, p.y, radius, v)?);
                    }
                    Ok(dirty)
                })
            }
            TerrainOp::Rect { material: m, x, y, w, h } => {
                let v = value(m);
                let (x, y, w, h) = (*x, *y, *w, *h);
                sim.edit_terrain(move |wall| {
                    let px = |v: f32, max: usize| v.round().clamp(0.0, max as f32) as usize;
                    let (mw, mh) = (wall.width(), wall.height());
                    Ok(wall.fill_rect(Rect::new(px(x, mw), px(y, mh), px(x + w, mw), px(y + h, mh)), v))
                })
            }
            _ => return,
        };
        if let Err(e) = r {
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
