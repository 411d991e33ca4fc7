//! Game commands: queued from any thread at any time, applied between frames while no job runs
//! (the talk's PPU-to-SPU command queue). A command that fails (a dead id, a NaN position) is
//! reported, not applied, and never leaves the simulation half-changed.

use std::sync::{Arc, Mutex};

use glam::Vec2;

use super::particles::{NewParticle, ParticleId};

/// One request from the game.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Spawn(NewParticle),
    SpawnMany(Vec<NewParticle>),
    Delete(ParticleId),
    /// Velocity in px per frame.
    SetVelocity(ParticleId, Vec2),
    SetPosition(ParticleId, Vec2),
    /// Moves every particle attached to `owner` by `delta` px (an interactor group following its
    /// character), keeping their velocities.
    MoveGroup {
        owner: u32,
        delta: Vec2,
    },
}

/// A cloneable handle to the queue of a simulation.
#[derive(Clone, Debug, Default)]
pub struct CommandQueue(Arc<Mutex<Vec<Command>>>);

impl CommandQueue {
    pub fn push(&self, c: Command) {
        // A poisoned lock only means another thread panicked while pushing: the queue is a plain
        // Vec and stays usable.
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(c);
    }

    /// Takes every queued command, oldest first, into `out` (reusing its storage).
    pub(crate) fn drain_into(&self, out: &mut Vec<Command>) {
        let mut q = self.0.lock().unwrap_or_else(|e| e.into_inner());
        out.append(&mut q);
    }
}
