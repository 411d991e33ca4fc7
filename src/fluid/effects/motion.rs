//! Motion events: the update job flags liquid particles whose velocity changed suddenly; this
//! pass turns the flags into events in particle order, at most one per region of the stage per
//! cooldown and a fixed number per frame, so a splash gives a handful of events, not thousands.
//! Owns the regions' cooldown clocks.

use glam::Vec2;

use crate::fluid::events::{FluidEvent, MotionEventSettings};
use crate::fluid::particles::FLAG_EVENT;
use crate::fluid::set_bits::{flag_masks, set_indices};

#[derive(Default)]
pub(crate) struct MotionLimiter {
    /// Per region: the frame after which it may report again.
    ready_at: Vec<u64>,
    rw: usize,
    rh: usize,
    /// The flagged particles, a word per block of 64 (see `flag_masks`); kept for its capacity.
    blocks: Vec<u64>,
}

impl MotionLimiter {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn collect(
        &mut self,
        (width, height): (usize, usize),
        s: &MotionEventSettings,
        frame: u64,
        (x, y, material): (&[f32], &[f32], &[u8]),
        flags: &mut [u8],
        strength: &[f32],
        out: &mut Vec<FluidEvent>,
    ) {
        let rw = (width as f32 / s.region).ceil().max(1.0) as usize;
        let rh = (height as f32 / s.region).ceil().max(1.0) as usize;
        if rw != self.rw || rh != self.rh {
            self.rw = rw;
            self.rh = rh;
            self.ready_at.clear();
            self.ready_at.resize(rw * rh, 0);
        }
        let mut emitted = 0;
        // The flagged few found 64 at a time (a test per particle was most of the pass).
        flag_masks(flags, FLAG_EVENT, &mut self.blocks);
        for i in set_indices(self.blocks.iter().copied()) {
            flags[i] &= !FLAG_EVENT;
            if emitted >= s.max_per_frame {
                continue;
            }
            let rx = ((x[i] / s.region).max(0.0) as usize).min(rw - 1);
            let ry = ((y[i] / s.region).max(0.0) as usize).min(rh - 1);
            let r = ry * rw + rx;
            if self.ready_at[r] > frame {
                continue;
            }
            self.ready_at[r] = frame + s.cooldown as u64;
            out.push(FluidEvent::Motion { pos: Vec2::new(x[i], y[i]), strength: strength[i], material: material[i] });
            emitted += 1;
        }
    }
}
