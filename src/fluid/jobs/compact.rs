//! Job ④, one worker: remove the particles the update flagged, close the gaps, keep ids valid.

use crate::fluid::particles::{FLAG_DELETE, Particles};

/// Removes flagged particles, taking them off the per-material `counts`; returns how many.
pub(crate) fn run(p: &mut Particles, counts: &mut [u32]) -> u32 {
    // An OR over all the flags rather than `any`: without the early exit the loop vectorises
    // (a frame with nothing to delete, the common case, reads every flag either way).
    if p.flags.iter().fold(0, |acc, &f| acc | f) & FLAG_DELETE == 0 {
        return 0;
    }
    p.compact(counts) as u32
}
