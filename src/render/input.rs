//! What the renderer reads: particle arrays as plain slices, the material table, the wall
//! bitmap and an optional terrain art frame. Borrowed, never changed.

use crate::field::DistanceField;
use crate::fluid::{MaterialTable, Sim};
use crate::terrain::WallMap;

/// One frame's worth of input.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub x: &'a [f32],
    pub y: &'a [f32],
    pub material: &'a [u8],
    /// Per particle, or empty (every particle at its material's temperature).
    pub temperature: &'a [f32],
    /// Stable ids (the flow UV is a hash of the id, so it sticks to the particle).
    pub id: &'a [u32],
    pub materials: &'a MaterialTable,
    pub wall: &'a WallMap,
    /// For the field overlay.
    pub field: Option<&'a DistanceField>,
    /// Terrain art at the output size, premultiplied RGBA (tiny-skia's), or none for flat walls.
    pub art: Option<&'a [u8]>,
}

impl<'a> View<'a> {
    /// The view of a running simulation.
    pub fn of(sim: &'a Sim, art: Option<&'a [u8]>) -> View<'a> {
        let p = sim.particles();
        View {
            x: p.x(),
            y: p.y(),
            material: p.material(),
            temperature: p.temperatures(),
            id: p.ids(),
            materials: sim.materials(),
            wall: sim.wall(),
            field: Some(sim.field()),
            art,
        }
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}
