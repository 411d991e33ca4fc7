//! Job ④, one worker: remove the particles the update flagged, close the gaps, keep ids valid.

use crate::fluid::particles::{FLAG_DELETE, Particles};

/// Removes flagged particles; returns how many.
pub(crate) fn run(p: &mut Particles) -> u32 {
    if !p.flags.iter().any(|f| f & FLAG_DELETE != 0) {
        return 0;
    }
    p.compact() as u32
}
