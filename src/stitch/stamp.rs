//! Stamps: one part, chosen by weight and flipped as it allows, centred on a point, rotated and
//! scaled.

use glam::{Affine2, Vec2};

use super::rng::Rng;
use super::{Layout, Placed, local};
use crate::template::Template;

pub(super) fn lay(t: &Template, pos: Vec2, rotation_deg: f32, scale: f32, rng: &mut Rng, out: &mut Layout) {
    let w: Vec<f32> = t.parts.iter().map(|p| p.weight).collect();
    let pi = rng.weighted(&w).unwrap_or(0);
    let p = &t.parts[pi];
    let f = p.flips[(rng.next_u64() % p.flips.len() as u64) as usize];
    let centre = Vec2::new(p.bbox.w, p.bbox.h) * 0.5;
    let place = Affine2::from_translation(pos)
        * Affine2::from_angle(rotation_deg.to_radians())
        * Affine2::from_scale(Vec2::splat(scale))
        * Affine2::from_translation(-centre);
    out.items.push(Placed { part: pi, flip: f, transform: place * local(&p.bbox, f) });
}
