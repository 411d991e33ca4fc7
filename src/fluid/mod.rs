//! The particle fluid of the talk: simple sphere particles under Verlet integration, repelling in
//! proportion to their overlap, kept from compressing by a per-particle radius bias, colliding
//! with terrain through the distance field. A frame is a chain of five jobs (collide, gather,
//! update, compact, grid), each cut into packets that fit a local-store budget and run on a pool
//! of workers ("SPUs"); packets write only their own outputs, merged in a fixed order, so the
//! result is bit-identical for any number of workers. Reads the terrain and its field; knows
//! nothing of rendering, stages or the editor.

mod capacity;
mod commands;
pub mod effects;
mod emitters;
mod error;
pub mod events;
mod grid;
mod half;
mod jobs;
mod material_arrays;
pub mod materials;
mod particles;
pub mod scenes;
mod set_bits;
mod settings;
mod sim;
mod split;
mod spu_pool;
mod terrain_contact;
mod timeline;

pub use commands::{Command, CommandQueue};
pub use effects::EffectsPlan;
pub use effects::reactions::{Reactions, Rule, TerrainRule};
pub use emitters::Emitter;
pub use error::FluidError;
pub use events::{EventCounts, FluidEvent, MotionEventSettings};
pub use materials::{Category, Material, MaterialTable, Transition};
pub use particles::{NewParticle, ParticleId, Particles};
pub use settings::{BiasSettings, FRAME_DT, PressureSettings, SimSettings, WallSettings};
pub use sim::{GroupMotion, Sim, Stats, StepReport};
pub use timeline::{FrameTiming, Job, PacketRecord};
