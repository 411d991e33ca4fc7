//! The stitcher: a template, a target (a stroke, a region or a point) and a seed in, a layout out
//! — which parts go where, with which flip — deterministic per seed, seamless at every join the
//! template allows, weighted and without immediate repeats where the template asks. Plain data
//! out; knows nothing of pixels (the rasteriser draws layouts).

mod fill;
mod preview;
pub mod rng;
mod stamp;
mod strip;

pub use preview::preview;

use glam::{Affine2, Vec2};

use crate::template::{Flip, Kind, PartBox, Template};

/// Where a template goes, in world px (y down).
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// A polyline: strips run along it with the template's band on its right-hand side (below
    /// a stroke drawn left to right, above one drawn right to left).
    Stroke(Vec<Vec2>),
    /// A polygon: fills tile it, clipped to it.
    Region(Vec<Vec2>),
    /// A point, with a rotation in degrees: stamps sit there.
    Point { pos: Vec2, rotation: f32 },
}

/// A template placement: the stage's terrain recipe is a list of these.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    pub template: String,
    pub target: Target,
    pub seed: u64,
    /// World px per template unit.
    pub scale: f32,
    /// Mirrors the whole result (a flip on top of the parts' own).
    pub flip: Flip,
    /// Carve free space instead of adding terrain.
    pub erase: bool,
}

impl Placement {
    pub fn new(template: &str, target: Target, seed: u64) -> Self {
        Placement { template: template.to_string(), target, seed, scale: 1.0, flip: Flip::NONE, erase: false }
    }
}

/// One placed part: `transform` maps template coordinates to world px.
#[derive(Clone, Debug, PartialEq)]
pub struct Placed {
    pub part: usize,
    pub flip: Flip,
    pub transform: Affine2,
}

/// A stitched template: what the rasteriser draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub template: String,
    pub material: u8,
    pub erase: bool,
    pub items: Vec<Placed>,
    /// Fills are clipped to their region.
    pub clip: Option<Vec<Vec2>>,
    /// Joins where no part fitted (0 for a valid template; counted, never hidden).
    pub seams: usize,
}

#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum StitchError {
    #[error("template '{template}': {why}")]
    BadTarget { template: String, why: String },
}

/// Most parts one placement may produce.
pub const MAX_ITEMS: usize = 100_000;

/// Stitches one placement of `t`.
pub fn stitch(t: &Template, p: &Placement) -> Result<Layout, StitchError> {
    let bad = |why: String| StitchError::BadTarget { template: t.name.clone(), why };
    if !(p.scale.is_finite() && (0.01..=256.0).contains(&p.scale)) {
        return Err(bad(format!("scale {} is outside 0.01..=256", p.scale)));
    }
    let points: &[Vec2] = match &p.target {
        Target::Stroke(v) | Target::Region(v) => v,
        Target::Point { pos, .. } => std::slice::from_ref(pos),
    };
    if points.iter().any(|q| !q.is_finite() || q.abs().max_element() > 1e6) {
        return Err(bad("a target coordinate is not finite or beyond ±1e6 px".into()));
    }
    let mut rng = rng::Rng::new(p.seed);
    let mut layout = Layout {
        template: t.name.clone(),
        material: t.material,
        erase: p.erase,
        items: Vec::new(),
        clip: None,
        seams: 0,
    };
    match (&p.target, t.kind) {
        (Target::Stroke(pts), Kind::Strip) => {
            if pts.len() < 2 {
                return Err(bad("a stroke needs at least two points".into()));
            }
            strip::lay(t, pts, p.scale, &mut rng, &mut layout).map_err(bad)?;
        }
        (Target::Region(pts), Kind::Fill) => {
            if pts.len() < 3 {
                return Err(bad("a region needs at least three points".into()));
            }
            fill::lay(t, pts, p.scale, &mut rng, &mut layout).map_err(bad)?;
            layout.clip = Some(pts.clone());
        }
        (Target::Point { pos, rotation }, Kind::Stamp) => {
            if !rotation.is_finite() {
                return Err(bad("the rotation is not finite".into()));
            }
            stamp::lay(t, *pos, *rotation, p.scale, &mut rng, &mut layout);
        }
        (target, kind) => {
            let what = match target {
                Target::Stroke(_) => "a stroke",
                Target::Region(_) => "a region",
                Target::Point { .. } => "a point",
            };
            return Err(bad(format!("a {kind:?} template cannot be placed on {what}")));
        }
    }
    if p.flip != Flip::NONE {
        // Mirror the whole layout about its target's centre.
        let c = points.iter().copied().sum::<Vec2>() / points.len() as f32;
        let m = Affine2::from_translation(c)
            * Affine2::from_scale(Vec2::new(if p.flip.x { -1.0 } else { 1.0 }, if p.flip.y { -1.0 } else { 1.0 }))
            * Affine2::from_translation(-c);
        for it in &mut layout.items {
            it.transform = m * it.transform;
        }
        if let Some(clip) = &mut layout.clip {
            for q in clip.iter_mut() {
                *q = m.transform_point2(*q);
            }
        }
    }
    Ok(layout)
}

/// The map from template coordinates to part-local ones (origin at the box's top-left, the flip
/// applied inside the box).
pub fn local(b: &PartBox, f: Flip) -> Affine2 {
    let sx = if f.x { -1.0 } else { 1.0 };
    let sy = if f.y { -1.0 } else { 1.0 };
    let ox = if f.x { b.w } else { 0.0 };
    let oy = if f.y { b.h } else { 0.0 };
    Affine2::from_translation(Vec2::new(ox, oy))
        * Affine2::from_scale(Vec2::new(sx, sy))
        * Affine2::from_translation(Vec2::new(-b.x, -b.y))
}
