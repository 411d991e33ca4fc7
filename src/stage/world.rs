//! Stage → world: the wall bitmap from the terrain recipe (in order), the material table and
//! rules, the particles of the fluid bodies and interactors, emitters and settings: a fluid
//! `Scene` ready to become a simulation. Deterministic: the same stage gives the same bits.
//! Reads templates through the library; mutates nothing but what it builds.

use std::path::Path;

use glam::Vec2;

use crate::fluid::scenes::Scene;
use crate::fluid::{Emitter, GroupMotion, MaterialTable, NewParticle, Reactions, Rule, SimSettings, TerrainRule};
use crate::raster::paint_wall;
use crate::stage::StageError;
use crate::stage::library::TemplateLibrary;
use crate::stage::model::*;
use crate::stage::script::load::apply_material;
use crate::stitch::{Layout, stitch};
use crate::terrain::{Rect, WallMap, material};

/// Everything built from a stage.
pub struct World {
    pub wall: WallMap,
    /// The stitched layout of every template operation (by index into `stage.terrain`), for the
    /// art.
    pub layouts: Vec<Option<Layout>>,
    pub scene: Scene,
}

/// Most particles the bodies of one stage may make.
pub const MAX_BODY_PARTICLES: usize = 1 << 20;

/// Builds the world of `stage`; `base` is the stage file's folder (for imported bitmaps).
pub fn build(stage: &Stage, lib: &mut TemplateLibrary, base: Option<&Path>) -> Result<World, StageError> {
    let err = |message: String| StageError::Build { stage: stage.name.clone(), message };
    let (w, h) = (stage.width as usize, stage.height as usize);
    let mut wall = WallMap::new(w, h).map_err(|e| err(e.to_string()))?;
    let mut layouts = Vec::with_capacity(stage.terrain.len());
    for (k, op) in stage.terrain.iter().enumerate() {
        let mut layout = None;
        match op {
            TerrainOp::Rect { material: m, .. } | TerrainOp::Brush { material: m, .. } => {
                let v =
                    terrain_id(m.as_deref()).ok_or_else(|| err(format!("terrain op {}: unknown material", k + 1)))?;
                paint(&mut wall, op, v).map_err(|e| err(format!("terrain op {}: {e}", k + 1)))?;
            }
            TerrainOp::Template(p) => {
                let t = lib.get(&p.template).map_err(|e| match e {
                    StageError::Build { message, .. } => err(message),
                    other => other,
                })?;
                let l = stitch(t, p).map_err(|e| err(format!("terrain op {}: {e}", k + 1)))?;
                paint_wall(t, &l, &mut wall);
                layout = Some(l);
            }
            TerrainOp::Bitmap { path, x, y } => {
                let file = base.unwrap_or(Path::new(".")).join(path);
                let img = WallMap::load_png(&file).map_err(|e| err(format!("terrain op {}: {e}", k + 1)))?;
                let (ox, oy) = (x.round() as i64, y.round() as i64);
                for by in 0..img.height() {
                    for bx in 0..img.width() {
                        let (tx, ty) = (ox + bx as i64, oy + by as i64);
                        let v = img.get(bx, by);
                        if v != material::FREE && (0..w as i64).contains(&tx) && (0..h as i64).contains(&ty) {
                            wall.set(tx as usize, ty as usize, v);
                        }
                    }
                }
            }
        }
        layouts.push(layout);
    }

    let materials = table(stage).map_err(err)?;
    let id = |name: &str| materials.by_name(name).ok_or_else(|| err(format!("unknown material '{name}'")));
    let mut reactions = if stage.standard_reactions { Reactions::standard() } else { Reactions::none() };
    for r in &stage.reactions {
        let opt = |n: &Option<String>| n.as_deref().map(id).transpose();
        reactions.rules.push(Rule {
            a: id(&r.a)?,
            touching: opt(&r.touching)?,
            above: r.above,
            below: r.below,
            a_into: opt(&r.a_into)?,
            b_into: opt(&r.b_into)?,
            spawn: opt(&r.spawn)?,
            chance: r.chance,
        });
    }
    for r in &stage.terrain_rules {
        let tid = |n: &str| material::from_name(n).ok_or_else(|| err(format!("unknown terrain material '{n}'")));
        reactions.terrain.push(match r {
            TerrainRuleDef::Melt { terrain, above, into, cost } => {
                TerrainRule::Melt { terrain: tid(terrain)?, above: *above, into: id(into)?, cost: *cost }
            }
            TerrainRuleDef::Bake { material: m, terrain, chance } => {
                TerrainRule::Bake { material: id(m)?, terrain: tid(terrain)?, chance: *chance }
            }
        });
    }
    reactions.validate(&materials).map_err(|e| err(e.to_string()))?;

    let mut particles = Vec::new();
    for (k, b) in stage.bodies.iter().enumerate() {
        let m = id(&b.material)?;
        fill(&b.shape, b.spacing, &wall, |p| {
            particles.push(NewParticle { pos: p, vel: Vec2::ZERO, material: m, temperature: b.temperature })
        });
        if particles.len() > MAX_BODY_PARTICLES {
            return Err(err(format!("fluid body {} brings the stage past {MAX_BODY_PARTICLES} particles", k + 1)));
        }
    }
    let mut emitters = Vec::new();
    for e in &stage.emitters {
        let mut em = Emitter::new(e.pos, e.velocity, e.rate, id(&e.material)?).map_err(|x| err(x.to_string()))?;
        em.spread = e.spread;
        em.frames = e.frames;
        em.temperature = e.temperature;
        emitters.push(em);
    }
    let (mut attached, mut group_motion) = (Vec::new(), Vec::new());
    for (k, t) in stage.things.iter().enumerate() {
        let Some(i) = &t.interactor else { continue };
        let owner = k as u32 + 1;
        let m = id(&i.material)?;
        let first = particles.len();
        fill(
            &Shape::Disc { x: t.pos.x, y: t.pos.y, r: i.radius },
            1.0,
            &WallMap::new(w, h).map_err(|e| err(e.to_string()))?,
            |p| particles.push(NewParticle::at(p, m)),
        );
        attached.extend((first..particles.len()).map(|p| (p, owner)));
        if i.velocity != Vec2::ZERO {
            group_motion.push(GroupMotion::new(owner, i.velocity, i.period));
        }
    }
    let s = &stage.settings;
    let settings = SimSettings {
        gravity: s.gravity,
        substeps: s.substeps,
        workers: s.workers as usize,
        cell_size: s.cell_size,
        seed: s.seed,
        ..SimSettings::default()
    };
    settings.validate().map_err(|e| err(e.to_string()))?;
    let scene = Scene {
        name: stage.name.clone(),
        wall: wall.clone(),
        materials,
        particles,
        emitters,
        settings,
        reactions,
        attached,
        group_motion,
        listen_motion: false,
    };
    Ok(World { wall, layouts, scene })
}

/// The material table of a stage: the shipped one with the stage's definitions applied in order.
pub fn table(stage: &Stage) -> Result<MaterialTable, String> {
    let mut t = MaterialTable::standard();
    for def in &stage.materials {
        let m = apply_material(&t, def).map_err(|e| format!("material '{}': {e}", def.name))?;
        match t.by_name(&def.name) {
            Some(id) => t.set(id, m),
            None => t.add(m).map(|_| ()),
        }
        .map_err(|e| format!("material '{}': {e}", def.name))?;
    }
    Ok(t)
}

/// The wall value a rectangle or brush operation paints: its terrain material, or free space for
/// an erasing one (`None`); `None` back for an unknown name.
pub fn terrain_id(name: Option<&str>) -> Option<u8> {
    match name {
        None => Some(material::FREE),
        Some(n) => material::from_name(n).filter(|&v| v != material::FREE),
    }
}

/// Paints a rectangle or brush operation into `wall` with value `v` (see [`terrain_id`]) and
/// returns the changed rectangle; other operations paint nothing here. The world builder and the
/// editor's live edits both paint through this, so a live stroke equals the rebuilt one.
pub fn paint(wall: &mut WallMap, op: &TerrainOp, v: u8) -> Result<Rect, crate::terrain::TerrainError> {
    match op {
        TerrainOp::Rect { x, y, w, h, .. } => {
            let px = |v: f32, max: usize| v.round().clamp(0.0, max as f32) as usize;
            let (mw, mh) = (wall.width(), wall.height());
            Ok(wall.fill_rect(Rect::new(px(*x, mw), px(*y, mh), px(x + w, mw), px(y + h, mh)), v))
        }
        TerrainOp::Brush { radius, points, .. } => brush(wall, points, *radius, v),
        TerrainOp::Template(_) | TerrainOp::Bitmap { .. } => Ok(Rect::EMPTY),
    }
}

/// Discs of `radius` along the polyline, no further apart than a quarter of the radius.
fn brush(wall: &mut WallMap, points: &[Vec2], radius: f32, v: u8) -> Result<Rect, crate::terrain::TerrainError> {
    let Some(&first) = points.first() else { return Ok(Rect::EMPTY) };
    let mut dirty = wall.paint_disc(first.x, first.y, radius, v)?;
    for seg in points.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let n = ((b - a).length() / (radius * 0.25).max(0.25)).ceil().min(1e5) as usize;
        for i in 1..=n {
            let p = a + (b - a) * (i as f32 / n as f32);
            dirty = dirty.union(&wall.paint_disc(p.x, p.y, radius, v)?);
        }
    }
    Ok(dirty)
}

/// The lattice points (spacing `s`, offset half a spacing from the shape's top-left) inside
/// `shape` and on free pixels of `wall`, in row-major order.
pub fn fill(shape: &Shape, s: f32, wall: &WallMap, mut out: impl FnMut(Vec2)) {
    let (lo, hi) = match shape {
        Shape::Rect { x, y, w, h } => (Vec2::new(*x, *y), Vec2::new(x + w, y + h)),
        Shape::Disc { x, y, r } => (Vec2::new(x - r, y - r), Vec2::new(x + r, y + r)),
        Shape::Polygon(v) => {
            v.iter().fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(a, b), p| (a.min(*p), b.max(*p)))
        }
    };
    let lo = lo.max(Vec2::ZERO);
    let hi = hi.min(Vec2::new(wall.width() as f32, wall.height() as f32));
    if !(hi.x > lo.x && hi.y > lo.y) {
        return;
    }
    let inside = |p: Vec2| match shape {
        Shape::Rect { .. } => true,
        Shape::Disc { x, y, r } => (p - Vec2::new(*x, *y)).length_squared() <= r * r,
        Shape::Polygon(v) => {
            let mut c = false;
            let mut j = v.len() - 1;
            for i in 0..v.len() {
                let (a, b) = (v[i], v[j]);
                if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
                    c = !c;
                }
                j = i;
            }
            c
        }
    };
    let (nx, ny) = (((hi.x - lo.x) / s).floor() as usize, ((hi.y - lo.y) / s).floor() as usize);
    for j in 0..ny {
        for i in 0..nx {
            let p = lo + Vec2::new((i as f32 + 0.5) * s, (j as f32 + 0.5) * s);
            let (px, py) = (p.x as usize, p.y as usize);
            if inside(p) && px < wall.width() && py < wall.height() && wall.get(px, py) == material::FREE {
                out(p);
            }
        }
    }
}
