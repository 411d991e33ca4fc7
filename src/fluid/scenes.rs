//! The built-in scenes of the contract (`caldera run --scene NAME`, tests and benchmarks): each a
//! function returning terrain, particles and settings. They are fixed recipes: the same name and
//! seed give the same scene.

use glam::Vec2;

use super::emitters::Emitter;
use super::error::FluidError;
use super::materials::{MaterialTable, WATER};
use super::particles::NewParticle;
use super::settings::SimSettings;
use super::sim::Sim;
use crate::terrain::cave::hash32;
use crate::terrain::{Rect, WallMap, material};

/// The names `--scene` accepts.
pub const NAMES: [&str; 6] = ["dam-break", "deep-pool", "jet-thin-wall", "pile-up", "inside-walls", "vessels"];

/// A scene: everything a simulation starts from.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub wall: WallMap,
    pub materials: MaterialTable,
    pub particles: Vec<NewParticle>,
    pub emitters: Vec<Emitter>,
    pub settings: SimSettings,
}

impl Scene {
    /// A running simulation of this scene.
    pub fn into_sim(self) -> Result<Sim, FluidError> {
        let mut sim = Sim::new(self.wall, self.materials, self.settings)?;
        sim.spawn_many(&self.particles)?;
        for e in self.emitters {
            sim.add_emitter(e)?;
        }
        Ok(sim)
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
    Scene {
        name: format!("dam-break-{n}"),
        wall: closed_box(side, side),
        materials: MaterialTable::water_only(),
        particles: block_from_bottom(n, per_row, lo, floor, 1.0, WATER),
        emitters: vec![],
        settings: SimSettings { seed, ..SimSettings::default() },
    }
}

/// A scene by name.
pub fn by_name(name: &str, seed: u64) -> Result<Scene, FluidError> {
    let settings = SimSettings { seed, ..SimSettings::default() };
    let water = MaterialTable::water_only();
    let s = |name: &str, wall, particles, emitters| Scene {
        name: name.to_string(),
        wall,
        materials: water.clone(),
        particles,
        emitters,
        settings: settings.clone(),
    };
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
