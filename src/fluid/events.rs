//! What the fluid tells the game about a frame: motion events (splashes, for bubbles and spray)
//! and interactor contacts (one begin and one end per owner and material, never one per particle
//! per frame). Plain data; the simulation fills it, the game reads it between frames.

use glam::Vec2;

/// One event of a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FluidEvent {
    /// A liquid particle's velocity changed suddenly: `strength` is the change, px per frame.
    Motion { pos: Vec2, strength: f32, material: u8 },
    /// Particles of game object `owner` started touching `material`; `count` of them touch it.
    ContactBegin { owner: u32, material: u8, count: u32 },
    /// They stopped touching it.
    ContactEnd { owner: u32, material: u8 },
}

impl FluidEvent {
    /// The kind's name (the keys of `run --json`'s `events`).
    pub fn kind(&self) -> &'static str {
        match self {
            FluidEvent::Motion { .. } => "motion",
            FluidEvent::ContactBegin { .. } => "contact_begin",
            FluidEvent::ContactEnd { .. } => "contact_end",
        }
    }
}

/// Event counts since the simulation started, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventCounts {
    pub motion: u64,
    pub contact_begin: u64,
    pub contact_end: u64,
}

impl EventCounts {
    pub(crate) fn add(&mut self, e: &FluidEvent) {
        match e {
            FluidEvent::Motion { .. } => self.motion += 1,
            FluidEvent::ContactBegin { .. } => self.contact_begin += 1,
            FluidEvent::ContactEnd { .. } => self.contact_end += 1,
        }
    }
}

/// How motion events are detected and rate-limited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionEventSettings {
    /// Smallest velocity change that counts, px per frame (gravity's steady pull excluded).
    pub threshold: f32,
    /// The stage is cut into square regions of this side (px); a region reports at most one event
    /// per `cooldown` frames.
    pub region: f32,
    pub cooldown: u32,
    /// Most motion events per frame.
    pub max_per_frame: usize,
}

impl Default for MotionEventSettings {
    fn default() -> Self {
        MotionEventSettings { threshold: 2.0, region: 16.0, cooldown: 8, max_per_frame: 64 }
    }
}
