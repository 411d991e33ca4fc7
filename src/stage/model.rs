//! The stage model: plain data a script builds and a script is generated from. Everything that
//! can be recomputed (the wall bitmap, the field, the particles) is stored as the recipe that
//! makes it: ordered terrain operations, fluid bodies, emitters, items and characters, materials,
//! rules and settings. Names (materials, templates) stay names here; the world builder resolves
//! them. Knows nothing of scripts or of the simulation.

use glam::Vec2;

use crate::stitch::Placement;

/// A level.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    pub name: String,
    /// What the stage is for, in the designer's words (kept through save and load, unlike
    /// comments, which a generated script cannot keep).
    pub description: String,
    /// Size in px (= wall-bitmap pixels).
    pub width: u32,
    pub height: u32,
    pub settings: StageSettings,
    /// New materials and overrides of shipped ones, in order (a later one may build on an
    /// earlier one).
    pub materials: Vec<MaterialDef>,
    /// Whether the shipped reaction rules apply (on top of `reactions`).
    pub standard_reactions: bool,
    pub reactions: Vec<ReactionDef>,
    pub terrain_rules: Vec<TerrainRuleDef>,
    /// Applied in order onto an empty (all free) bitmap.
    pub terrain: Vec<TerrainOp>,
    pub bodies: Vec<FluidBody>,
    pub emitters: Vec<EmitterDef>,
    pub things: Vec<Thing>,
}

impl Stage {
    /// An empty stage of the default size.
    pub fn new(name: &str) -> Stage {
        Stage {
            name: name.to_string(),
            description: String::new(),
            width: 256,
            height: 256,
            settings: StageSettings::default(),
            materials: vec![],
            standard_reactions: true,
            reactions: vec![],
            terrain_rules: vec![],
            terrain: vec![],
            bodies: vec![],
            emitters: vec![],
            things: vec![],
        }
    }
}

/// The simulation settings a stage carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageSettings {
    /// px / s² (y down).
    pub gravity: Vec2,
    pub substeps: u32,
    /// Worker threads ("SPUs"); results do not depend on it.
    pub workers: u32,
    /// Collision cell size, px.
    pub cell_size: f32,
    pub seed: u64,
}

impl Default for StageSettings {
    fn default() -> Self {
        let s = crate::fluid::SimSettings::default();
        StageSettings {
            gravity: s.gravity,
            substeps: s.substeps,
            workers: s.workers as u32,
            cell_size: s.cell_size,
            seed: s.seed,
        }
    }
}

/// A material: a copy of `base` (a shipped material or one defined before) with some fields
/// changed. `name == base` overrides the shipped one.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MaterialDef {
    pub name: String,
    pub base: String,
    pub radius: Option<f32>,
    pub mass: Option<f32>,
    pub gravity_scale: Option<f32>,
    pub damping: Option<f32>,
    pub color: Option<[u8; 3]>,
    pub heat_capacity: Option<f32>,
    pub conductivity: Option<f32>,
    pub temperature: Option<f32>,
    pub lifetime: Option<f32>,
}

/// "a (touching b) (above/below T) → a becomes a_into, b becomes b_into, spawn", by name.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ReactionDef {
    pub a: String,
    pub touching: Option<String>,
    pub above: Option<f32>,
    pub below: Option<f32>,
    pub a_into: Option<String>,
    pub b_into: Option<String>,
    pub spawn: Option<String>,
    pub chance: f32,
}

/// Reactions with the terrain.
#[derive(Clone, Debug, PartialEq)]
pub enum TerrainRuleDef {
    /// Terrain of `terrain` near a particle hotter than `above` melts into particles of `into`.
    Melt { terrain: String, above: f32, into: String, cost: f32 },
    /// Particles of `material` resting on the terrain become terrain of `terrain`.
    Bake { material: String, terrain: String, chance: f32 },
}

/// One step of the terrain recipe. Terrain materials by name: rock, ice, soft, metal.
#[derive(Clone, Debug, PartialEq)]
pub enum TerrainOp {
    /// Fills a rectangle with a terrain material, or frees it (`material: None`).
    Rect { material: Option<String>, x: f32, y: f32, w: f32, h: f32 },
    /// A brush stroke: discs of `radius` along the polyline.
    Brush { material: Option<String>, radius: f32, points: Vec<Vec2> },
    /// A template placement, stitched with its seed.
    Template(Placement),
    /// An imported bitmap (PNG, relative to the stage file), pasted with its top-left at (x, y).
    Bitmap { path: String, x: f32, y: f32 },
}

/// A region filled with fluid particles on a square lattice.
#[derive(Clone, Debug, PartialEq)]
pub struct FluidBody {
    pub material: String,
    pub shape: Shape,
    /// Lattice spacing, px.
    pub spacing: f32,
    /// Degrees; `None`: the material's own.
    pub temperature: Option<f32>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Rect { x: f32, y: f32, w: f32, h: f32 },
    Disc { x: f32, y: f32, r: f32 },
    Polygon(Vec<Vec2>),
}

/// A source of particles.
#[derive(Clone, Debug, PartialEq)]
pub struct EmitterDef {
    pub material: String,
    pub pos: Vec2,
    /// px per frame.
    pub velocity: Vec2,
    /// Particles per frame.
    pub rate: f32,
    /// Half-width of the nozzle, px.
    pub spread: f32,
    /// Frames to run (`None`: for ever).
    pub frames: Option<u32>,
    pub temperature: Option<f32>,
}

/// What a placed thing is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ThingKind {
    PlayerStart,
    Enemy,
    Pickup,
    Object,
}

impl ThingKind {
    pub const ALL: [ThingKind; 4] = [ThingKind::PlayerStart, ThingKind::Enemy, ThingKind::Pickup, ThingKind::Object];

    /// The script function that places it.
    pub fn function(self) -> &'static str {
        match self {
            ThingKind::PlayerStart => "player_start",
            ThingKind::Enemy => "enemy",
            ThingKind::Pickup => "pickup",
            ThingKind::Object => "object",
        }
    }
}

/// A typed property of a thing.
#[derive(Clone, Debug, PartialEq)]
pub enum Prop {
    Bool(bool),
    Int(i64),
    Float(f32),
    Text(String),
}

/// Particles attached to a thing: a disc of `material` around it, moved with it and reporting
/// their contacts to the game.
#[derive(Clone, Debug, PartialEq)]
pub struct InteractorDef {
    pub radius: f32,
    pub material: String,
    /// px per frame (the thing walks; zero: it stands).
    pub velocity: Vec2,
    /// Frames before it turns back (`None`: never).
    pub period: Option<u32>,
}

/// A player start, enemy, pickup or object.
#[derive(Clone, Debug, PartialEq)]
pub struct Thing {
    pub kind: ThingKind,
    pub name: String,
    pub pos: Vec2,
    /// Sorted by key, keys unique.
    pub props: Vec<(String, Prop)>,
    pub interactor: Option<InteractorDef>,
}
