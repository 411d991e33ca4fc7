//! The built-in scenes of the contract (`caldera run --scene NAME`, tests and benchmarks): each a
//! function returning terrain, particles and settings. They are fixed recipes: the same name and
//! seed give the same scene.

use glam::Vec2;

use super::effects::reactions::Reactions;
use super::emitters::Emitter;
use super::error::FluidError;
use super::materials::{MaterialTable, WATER};
use super::particles::NewParticle;
use super::settings::SimSettings;
use super::sim::{GroupMotion, Sim};
use crate::terrain::cave::hash32;
use crate::terrain::{Rect, WallMap, material};

/// The names `--scene` accepts: the contract's, then one per effect.
pub const NAMES: [&str; 13] = [
    "dam-break",
    "deep-pool",
    "jet-thin-wall",
    "pile-up",
    "inside-walls",
    "vessels",
    "mixed",
    "oil-water",
    "heat",
    "magma-water",
    "magma-ice",
    "metal-water",
    "interactor-pool",
];

/// A scene: everything a simulation starts from.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub wall: WallMap,
    pub materials: MaterialTable,
    pub particles: Vec<NewParticle>,
    pub emitters: Vec<Emitter>,
    pub settings: SimSettings,
    pub reactions: Reactions,
    /// Particles attached to game objects: (index into `particles`, owner).
    pub attached: Vec<(usize, u32)>,
    /// Game objects on the move.
    pub group_motion: Vec<GroupMotion>,
    /// Whether motion events are listened for.
    pub listen_motion: bool,
}

impl Scene {
    /// A running simulation of this scene.
    pub fn into_sim(self) -> Result<Sim, FluidError> {
        let mut sim = Sim::new(self.wall, self.materials, self.settings)?;
        sim.set_reactions(self.reactions)?;
        let mut owner_of = vec![0u32; self.particles.len()];
        for &(i, owner) in &self.attached {
            if let Some(o) = owner_of.get_mut(i) {
                *o = owner;
            }
        }
        if self.attached.is_empty() {
            sim.spawn_many(&self.particles)?;
        } else {
            for (p, &owner) in self.particles.iter().zip(&owner_of) {
                let id = sim.spawn(*p)?;
                if owner != 0 {
                    sim.attach(id, owner)?;
                }
            }
        }
        for e in self.emitters {
            sim.add_emitter(e)?;
        }
        for g in self.group_motion {
            sim.set_group_motion(g)?;
        }
        if self.listen_motion {
            sim.listen_motion_events(true, Default::default())?;
        }
        Ok(sim)
    }

    /// A scene of plain water with nothing attached.
    fn plain(name: &str, wall: WallMap, particles: Vec<NewParticle>, emitters: Vec<Emitter>, seed: u64) -> Scene {
        Scene {
            name: name.to_string(),
            wall,
            materials: MaterialTable::water_only(),
            particles,
            emitters,
            settings: SimSettings { seed, ..SimSettings::default() },
            reactions: Reactions::none(),
            attached: vec![],
            group_motion: vec![],
            listen_motion: false,
        }
    }

    /// The same scene with the shipped materials and reactions.
    fn standard(mut self) -> Scene {
        self.materials = MaterialTable::standard();
        self.reactions = Reactions::standard();
        self
    }
}

/// The border thickness of the scenes' closed boxes, px.
pub const BORDER: usize = 4;

/// A closed `w × h` box of rock, `BORDER` px thick.
pub fn closed_box(w: usize, h: usize) -> WallMap {
    let mut m = WallMap::new(w, h).expect("scene sizes are valid");
    m.fill_rect(Rect::new(0, 0, w, h), material::ROCK);
    m.fill_rect(Rect::new(BORDER, BORDER, w - BORDER, h - BORDER), material::FREE);
    m
}

/// `n` water particles on a square lattice of `spacing`, rows of `per_row` filled from the bottom
/// (`bottom` is the y of the lowest row's centres), starting at `left`.
pub fn block_from_bottom(
    n: usize,
    per_row: usize,
    left: f32,
    bottom: f32,
    spacing: f32,
    material: u8,
) -> Vec<NewParticle> {
    (0..n)
        .map(|k| {
            let (col, row) = (k % per_row, k / per_row);
            NewParticle::at(Vec2::new(left + col as f32 * spacing, bottom - row as f32 * spacing), material)
        })
        .collect()
}

/// A dam break of `n` particles at the standard scene's density: a closed square box whose side
/// grows with √n (256 px for 32,768), the block on its left. For the scaling benchmark.
pub fn dam_break(n: usize, seed: u64) -> Scene {
    let side = ((256.0 * (n as f64 / 32_768.0).sqrt()).ceil() as usize).clamp(32, 8192);
    let per_row = (134.0 * side as f64 / 256.0).round().max(1.0) as usize;
    let lo = BORDER as f32 + 0.5;
    let floor = side as f32 - BORDER as f32 - 0.5;
    Scene::plain(
        &format!("dam-break-{n}"),
        closed_box(side, side),
        block_from_bottom(n, per_row, lo, floor, 1.0, WATER),
        vec![],
        seed,
    )
}

/// A block of `material` `w` particles wide and `n / w` high, its bottom row's centres at
/// `bottom`, its left column at `left`, spacing 1.
fn block(n: usize, w: usize, left: f32, bottom: f32, material: u8) -> Vec<NewParticle> {
    block_from_bottom(n, w, left, bottom, 1.0, material)
}

/// The effect scenes, on the shipped materials.
fn effect_scene(name: &str, seed: u64) -> Option<Scene> {
    use crate::fluid::materials::{ICE, INTERACTOR, MAGMA, METAL, OIL};
    let floor = 256.0 - BORDER as f32 - 0.5;
    let s = |particles, wall| Scene::plain(name, wall, particles, vec![], seed).standard();
    Some(match name {
        // Oil below water below metal: specific gravity sorts them (no reactions, so that the
        // metal makes no gas).
        "oil-water" => {
            let mut ps = block(3000, 200, 28.5, floor, OIL);
            ps.extend(block(6000, 200, 28.5, floor - 15.0, WATER));
            ps.extend(block(1000, 200, 28.5, floor - 45.0, METAL));
            Scene { reactions: Reactions::none(), ..s(ps, closed_box(256, 256)) }
        }
        // Hot water beside cold water in one tank: they flow together and even out.
        "heat" => {
            let mut ps: Vec<NewParticle> =
                block(4000, 100, 20.5, floor, WATER).into_iter().map(|p| p.hot(80.0)).collect();
            ps.extend(block(4000, 100, 135.5, floor, WATER).into_iter().map(|p| p.hot(10.0)));
            Scene { reactions: Reactions::none(), ..s(ps, closed_box(256, 256)) }
        }
        // Magma poured into a pool of water.
        "magma-water" => {
            let mut sc = s(block(8000, 200, 28.5, floor, WATER), closed_box(256, 256));
            let mut e = Emitter::new(Vec2::new(128.0, 60.0), Vec2::new(0.0, 2.0), 2.0, MAGMA).expect("valid");
            e.frames = Some(600);
            e.spread = 3.0;
            sc.emitters.push(e);
            sc
        }
        // Magma poured onto a block of ice terrain.
        "magma-ice" => {
            let mut wall = closed_box(256, 256);
            wall.fill_rect(Rect::new(96, 160, 160, 256 - BORDER), material::ICE);
            let mut sc = s(vec![], wall);
            let mut e = Emitter::new(Vec2::new(128.0, 60.0), Vec2::new(0.0, 2.0), 2.0, MAGMA).expect("valid");
            e.frames = Some(900);
            e.spread = 4.0;
            sc.emitters.push(e);
            sc
        }
        // Liquid metal dropped into water: it sinks, and where it touches water toxic gas rises.
        "metal-water" => {
            let mut ps = block(8000, 200, 28.5, floor, WATER);
            ps.extend(block(1000, 40, 108.5, 150.0, METAL));
            s(ps, closed_box(256, 256))
        }
        // A character's interactors (a disc of 37 particles, owner 1) walking through a pool in a
        // basin, from inside the rock on one side to inside the rock on the other and back, every
        // 490 frames: one contact begin and one end per crossing.
        "interactor-pool" => {
            let mut wall = closed_box(256, 256);
            wall.fill_rect(Rect::new(BORDER, 200, 64, 256 - BORDER), material::ROCK);
            wall.fill_rect(Rect::new(192, 200, 256 - BORDER, 256 - BORDER), material::ROCK);
            let mut ps = block(6000, 128, 64.5, floor, WATER);
            let first = ps.len();
            for dy in -3i32..=3 {
                for dx in -3i32..=3 {
                    if dx * dx + dy * dy <= 10 {
                        ps.push(NewParticle::at(Vec2::new(30.0 + dx as f32, 232.0 + dy as f32), INTERACTOR));
                    }
                }
            }
            let attached = (first..ps.len()).map(|i| (i, 1)).collect();
            let walk = GroupMotion::new(1, Vec2::new(0.4, 0.0), Some(490));
            Scene { attached, group_motion: vec![walk], ..s(ps, wall) }
        }
        // Everything at once, 32,768 particles: a pool of water under oil, an ice wall, falling
        // metal and magma, a floating ice platform, a sinking character; motion events on.
        "mixed" => {
            let mut wall = closed_box(256, 256);
            wall.fill_rect(Rect::new(220, 120, 256 - BORDER, 256 - BORDER), material::ICE);
            let mut ps = block(20_000, 200, 8.5, floor, WATER);
            ps.extend(block(4000, 200, 8.5, floor - 100.0, OIL));
            ps.extend(block(2000, 40, 20.5, 90.0, METAL));
            ps.extend(block(3000, 60, 140.5, 90.0, MAGMA));
            ps.extend(block(3668, 60, 70.5, 121.0, ICE));
            let first = ps.len();
            ps.extend(block(100, 10, 100.5, 20.0, INTERACTOR));
            let attached = (first..ps.len()).map(|i| (i, 1)).collect();
            Scene {
                attached,
                group_motion: vec![GroupMotion::new(1, Vec2::new(0.0, 0.5), Some(300))],
                listen_motion: true,
                ..s(ps, wall)
            }
        }
        _ => return None,
    })
}

/// A scene by name.
pub fn by_name(name: &str, seed: u64) -> Result<Scene, FluidError> {
    if let Some(s) = effect_scene(name, seed) {
        return Ok(s);
    }
    let s = |name: &str, wall, particles, emitters| Scene::plain(name, wall, particles, emitters, seed);
    let lo = BORDER as f32 + 0.5;
    let floor = 256.0 - BORDER as f32 - 0.5;
    Ok(match name {
        // 32,768 particles of radius 0.5, one pixel apart, a block on the left of the box.
        "dam-break" => s(name, closed_box(256, 256), block_from_bottom(32_768, 134, lo, floor, 1.0, WATER), vec![]),
        // A column 128 particles deep in a tank 32 px wide.
        "deep-pool" => {
            let mut wall = closed_box(256, 256);
            wall.fill_rect(Rect::new(BORDER, 64, 112, 256 - BORDER), material::ROCK);
            wall.fill_rect(Rect::new(144, 64, 256 - BORDER, 256 - BORDER), material::ROCK);
            s(name, wall, block_from_bottom(32 * 128, 32, 112.5, floor, 1.0, WATER), vec![])
        }
        // A jet at 8 px per frame against a wall one pixel thick.
        "jet-thin-wall" => {
            let mut wall = closed_box(256, 256);
            wall.fill_rect(Rect::new(160, 48, 161, 256 - BORDER), material::ROCK);
            let mut jet = Emitter::new(Vec2::new(24.0, 140.0), Vec2::new(8.0, 0.0), 4.0, WATER)?;
            jet.spread = 3.0;
            jet.frames = Some(600);
            s(name, wall, vec![], vec![jet])
        }
        // 1,000 particles at one identical point.
        "pile-up" => s(name, closed_box(256, 256), vec![NewParticle::at(Vec2::new(128.0, 128.0), WATER); 1000], vec![]),
        // 1,000 particles born at seeded random points inside a block of rock 30 px across.
        "inside-walls" => {
            let mut wall = closed_box(256, 256);
            wall.fill_rect(Rect::new(113, 113, 143, 143), material::ROCK);
            let ps = (0..1000u32)
                .map(|k| {
                    let h1 = hash32(seed as u32 ^ hash32(2 * k));
                    let h2 = hash32(seed as u32 ^ hash32(2 * k + 1));
                    let u = (h1 >> 8) as f32 / (1u32 << 24) as f32;
                    let v = (h2 >> 8) as f32 / (1u32 << 24) as f32;
                    NewParticle::at(Vec2::new(113.0 + 30.0 * u, 113.0 + 30.0 * v), WATER)
                })
                .collect();
            s(name, wall, ps, vec![])
        }
        // A U-tube: two shafts joined at the bottom, water poured in the left one only.
        "vessels" => {
            let mut wall = WallMap::new(256, 256).expect("valid size");
            wall.fill_rect(Rect::new(0, 0, 256, 256), material::ROCK);
            wall.fill_rect(Rect::new(56, 24, 88, 232), material::FREE);
            wall.fill_rect(Rect::new(168, 24, 200, 232), material::FREE);
            wall.fill_rect(Rect::new(56, 216, 200, 232), material::FREE);
            s(name, wall, block_from_bottom(32 * 150, 32, 56.5, 231.5, 1.0, WATER), vec![])
        }
        other => return Err(FluidError::UnknownScene(other.to_string())),
    })
}
