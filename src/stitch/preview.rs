//! A template's preview placement on a square stage of a given size: a gently bent stroke across
//! the lower part for strips, the lower half for fills, the centre for stamps. Used by
//! `caldera raster TEMPLATE.svg`, the editor's template browser, the reference-image tests and
//! the raster benchmark.

use glam::Vec2;

use super::{Placement, Target};
use crate::template::{Kind, Template};

pub fn preview(t: &Template, size: usize, seed: u64) -> Placement {
    let s = size as f32;
    let target = match t.kind {
        Kind::Strip => Target::Stroke(vec![
            Vec2::new(0.0, s * 0.62),
            Vec2::new(s * 0.35, s * 0.56),
            Vec2::new(s * 0.7, s * 0.64),
            Vec2::new(s, s * 0.6),
        ]),
        Kind::Fill => {
            Target::Region(vec![Vec2::new(0.0, s * 0.5), Vec2::new(s, s * 0.45), Vec2::new(s, s), Vec2::new(0.0, s)])
        }
        Kind::Stamp => Target::Point { pos: Vec2::splat(s * 0.5), rotation: 0.0 },
    };
    // One template unit per px on a 256 stage, scaled with the stage.
    Placement { scale: s / 256.0, ..Placement::new(&t.name, target, seed) }
}
