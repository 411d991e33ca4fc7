//! Interactor contacts: from the touch masks of the particles attached to game objects, the set of
//! (owner, material) pairs in contact this frame, compared with the last frame's to report one
//! begin and one end per contact. A short grace period keeps a contact that flickers for a frame
//! (a splash at a pool's surface) from ending and beginning again. Owns only its two lists.

use crate::fluid::events::FluidEvent;
use crate::fluid::set_bits::{nonzero_masks, set_bits, set_indices};

/// Frames a contact may go unseen before it ends.
pub(crate) const GRACE_FRAMES: u64 = 4;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Contact {
    owner: u32,
    material: u8,
    last_seen: u64,
}

#[derive(Default)]
pub(crate) struct ContactTracker {
    /// Open contacts, sorted by (owner, material).
    open: Vec<Contact>,
    merged: Vec<Contact>,
    /// This frame's (owner << 8 | material) per touching particle and material, sorted.
    keys: Vec<u64>,
    /// The attached particles, a word per block of 64 (see `nonzero_masks`).
    masks: Vec<u64>,
}

impl ContactTracker {
    /// Updates the contacts from this frame's touch masks and appends the begin/end events.
    /// `reports[m]` says whether material m reports contacts (those are the interactors; contacts
    /// among them are not reported).
    pub(crate) fn update(
        &mut self,
        owner: &[u32],
        material: &[u8],
        touched: &[u64],
        reports: &[bool],
        frame: u64,
        events: &mut Vec<FluidEvent>,
    ) {
        let interactor_bits =
            reports.iter().enumerate().filter(|(_, r)| **r).fold(0u64, |acc, (m, _)| acc | (1u64 << m));
        self.keys.clear();
        // The attached few found 64 at a time (a test per particle was most of the pass).
        nonzero_masks(owner, &mut self.masks);
        for i in set_indices(self.masks.iter().copied()) {
            if !reports[material[i] as usize] {
                continue;
            }
            for m in set_bits(touched[i] & !interactor_bits) {
                self.keys.push(((owner[i] as u64) << 8) | m as u64);
            }
        }
        self.keys.sort_unstable();
        // Merge the open contacts with this frame's, both sorted.
        self.merged.clear();
        let (mut a, mut k) = (0, 0);
        while a < self.open.len() || k < self.keys.len() {
            let open_key = self.open.get(a).map(|c| ((c.owner as u64) << 8) | c.material as u64);
            let new_key = self.keys.get(k).copied();
            match (open_key, new_key) {
                (Some(o), Some(n)) if o == n => {
                    let mut c = self.open[a];
                    c.last_seen = frame;
                    self.merged.push(c);
                    a += 1;
                    while k < self.keys.len() && self.keys[k] == n {
                        k += 1;
                    }
                }
                (Some(o), n) if n.is_none_or(|n| o < n) => {
                    let c = self.open[a];
                    if frame - c.last_seen > GRACE_FRAMES {
                        events.push(FluidEvent::ContactEnd { owner: c.owner, material: c.material });
                    } else {
                        self.merged.push(c);
                    }
                    a += 1;
                }
                (_, Some(n)) => {
                    let mut count = 0;
                    while k < self.keys.len() && self.keys[k] == n {
                        k += 1;
                        count += 1;
                    }
                    let c = Contact { owner: (n >> 8) as u32, material: (n & 0xFF) as u8, last_seen: frame };
                    events.push(FluidEvent::ContactBegin { owner: c.owner, material: c.material, count });
                    self.merged.push(c);
                }
                // Both lists are exhausted (the loop condition rules this out).
                _ => break,
            }
        }
        std::mem::swap(&mut self.open, &mut self.merged);
    }

    /// Contacts open now (seen within the grace period).
    #[cfg(test)]
    pub(crate) fn open_contacts(&self) -> usize {
        self.open.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_begin_and_one_end_through_flicker() {
        let mut t = ContactTracker::default();
        let reports = [false, true];
        let mut ev = Vec::new();
        let owner = [0, 7, 7];
        let material = [0, 1, 1];
        // Frames 0..10 touching water (bit 0) with flicker at 5; 10.. not touching.
        for f in 0..30u64 {
            let touching = f < 10 && f != 5;
            let m = if touching { 1u64 } else { 0 };
            t.update(&owner, &material, &[0, m, m | 2], &reports, f, &mut ev);
        }
        assert_eq!(
            ev,
            vec![
                FluidEvent::ContactBegin { owner: 7, material: 0, count: 2 },
                FluidEvent::ContactEnd { owner: 7, material: 0 }
            ]
        );
        assert_eq!(t.open_contacts(), 0);
    }
}
