//! Emitters: sources that spawn particles at a rate, deterministically (positions jittered by a
//! hash of the seed, the frame and the particle's number, not by a shared random state).

use glam::Vec2;

use super::error::{FluidError, finite, in_range};
use super::particles::NewParticle;
use crate::terrain::cave::hash32;

#[derive(Clone, Debug, PartialEq)]
pub struct Emitter {
    pub pos: Vec2,
    /// Initial velocity of what it emits, px per frame.
    pub vel: Vec2,
    /// Particles per frame (fractions accumulate).
    pub rate: f32,
    pub material: u8,
    /// Half-width of the nozzle across the direction of `vel`, px.
    pub spread: f32,
    /// Frames left to run; `None` runs for ever.
    pub frames: Option<u32>,
    /// Temperature of what it emits (`None`: the material's own).
    pub temperature: Option<f32>,
    pub(crate) acc: f32,
    pub(crate) emitted: u32,
}

impl Emitter {
    pub fn new(pos: Vec2, vel: Vec2, rate: f32, material: u8) -> Result<Self, FluidError> {
        finite("emitter x", pos.x)?;
        finite("emitter y", pos.y)?;
        in_range("emitter speed", vel.length(), 0.0, 64.0)?;
        in_range("emitter rate", rate, 0.0, 4096.0)?;
        Ok(Emitter { pos, vel, rate, material, spread: 1.0, frames: None, temperature: None, acc: 0.0, emitted: 0 })
    }

    /// The particles to spawn this frame.
    pub(crate) fn emit(&mut self, seed: u64, frame: u64, out: &mut Vec<NewParticle>) {
        if self.frames == Some(0) {
            return;
        }
        if let Some(f) = &mut self.frames {
            *f -= 1;
        }
        self.acc += self.rate;
        let across = if self.vel.length_squared() > 0.0 { self.vel.normalize().perp() } else { Vec2::X };
        while self.acc >= 1.0 {
            self.acc -= 1.0;
            let h = hash32(seed as u32 ^ hash32(frame as u32 ^ hash32(self.emitted)));
            let u = (h >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0;
            out.push(NewParticle {
                pos: self.pos + across * (u * self.spread),
                vel: self.vel,
                material: self.material,
                temperature: self.temperature,
            });
            self.emitted = self.emitted.wrapping_add(1);
        }
    }
}
