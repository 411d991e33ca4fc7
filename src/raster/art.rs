//! Layout → art: the template's own colours, at any resolution, onto an RGBA pixmap (transparent
//! where there is nothing), for the editor's canvas and `run --png`. Fills are clipped to their
//! region with an anti-aliased mask.

use glam::{Affine2, Vec2};
use resvg::tiny_skia;

use super::{polygon, skia};
use crate::stitch::Layout;
use crate::template::Template;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ArtError {
    #[error("an art frame of {0} × {1} px is refused (1..=8192 per side)")]
    BadSize(u32, u32),
}

/// A transparent frame of `w × h` pixels.
pub fn art_frame(w: u32, h: u32) -> Result<tiny_skia::Pixmap, ArtError> {
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        return Err(ArtError::BadSize(w, h));
    }
    tiny_skia::Pixmap::new(w, h).ok_or(ArtError::BadSize(w, h))
}

/// Draws `layout` onto `frame`, world px scaled by `scale` output pixels per px. Carving
/// placements clear what they cover.
pub fn draw_art(t: &Template, layout: &Layout, scale: f32, frame: &mut tiny_skia::Pixmap) {
    let view = Affine2::from_scale(Vec2::splat(scale));
    // Clipping and carving act on the layout as a whole, so those draw into a layer first; a
    // plain strip or stamp draws straight onto the frame (a full-frame layer per layout was most
    // of the art's time at 1024²).
    let direct = layout.clip.is_none() && !layout.erase;
    let mut layer = if direct { None } else { tiny_skia::Pixmap::new(frame.width(), frame.height()) };
    if !direct && layer.is_none() {
        return;
    }
    // Neighbouring parts share an edge; anti-aliased on both sides, the edge would show as a hair
    // line of background. Each part is drawn a quarter of a template unit wider on its joining
    // sides (along strips; every way in fills), which closes that line without moving surfaces.
    const OVERLAP: f32 = 0.25;
    let fill = t.kind == crate::template::Kind::Fill;
    for it in &layout.items {
        let Some(part) = t.parts.get(it.part) else { continue };
        let b = part.bbox;
        let c = Vec2::new(b.x + b.w * 0.5, b.y + b.h * 0.5);
        let grow = Vec2::new((b.w + 2.0 * OVERLAP) / b.w, if fill { (b.h + 2.0 * OVERLAP) / b.h } else { 1.0 });
        let widen = if t.kind == crate::template::Kind::Stamp {
            Affine2::IDENTITY
        } else {
            Affine2::from_translation(c) * Affine2::from_scale(grow) * Affine2::from_translation(-c)
        };
        let target = match layer.as_mut() {
            Some(l) => l,
            None => &mut *frame,
        };
        resvg::render(&part.tree, skia(view, it.transform * widen), &mut target.as_mut());
    }
    let Some(mut layer) = layer else { return };
    if let Some(clip) = &layout.clip
        && let Some(path) = polygon(clip, view)
        && let Some(mut mask) = tiny_skia::Mask::new(frame.width(), frame.height())
    {
        mask.fill_path(&path, tiny_skia::FillRule::Winding, true, tiny_skia::Transform::identity());
        layer.apply_mask(&mask);
    }
    let paint = tiny_skia::PixmapPaint {
        blend_mode: if layout.erase { tiny_skia::BlendMode::DestinationOut } else { tiny_skia::BlendMode::SourceOver },
        ..Default::default()
    };
    frame.draw_pixmap(0, 0, layer.as_ref(), &paint, tiny_skia::Transform::identity(), None);
}
