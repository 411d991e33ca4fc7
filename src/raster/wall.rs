//! Layout → wall bitmap: every placed part rendered at the bitmap's resolution into a scratch
//! pixmap, and each pixel whose coverage is at least one half (and whose centre lies in the clip
//! region, for fills) set to the template's material, or freed for a carving placement.

use glam::Affine2;
use resvg::tiny_skia;

use super::{polygon, skia};
use crate::stitch::Layout;
use crate::template::Template;
use crate::terrain::{Rect, WallMap, material};

/// Paints `layout` (of template `t`) into `wall`; returns the rectangle of changed pixels.
pub fn paint_wall(t: &Template, layout: &Layout, wall: &mut WallMap) -> Rect {
    let (w, h) = (wall.width(), wall.height());
    let Some(mut pix) = tiny_skia::Pixmap::new(w as u32, h as u32) else { return Rect::EMPTY };
    for it in &layout.items {
        let Some(part) = t.parts.get(it.part) else { continue };
        resvg::render(&part.tree, skia(Affine2::IDENTITY, it.transform), &mut pix.as_mut());
    }
    if let Some(clip) = &layout.clip
        && let Some(path) = polygon(clip, Affine2::IDENTITY)
        && let Some(mut mask) = tiny_skia::Mask::new(w as u32, h as u32)
    {
        mask.fill_path(&path, tiny_skia::FillRule::Winding, false, tiny_skia::Transform::identity());
        pix.apply_mask(&mask);
    }
    let value = if layout.erase { material::FREE } else { layout.material };
    let mut dirty = Rect::EMPTY;
    let data = pix.data();
    for y in 0..h {
        for x in 0..w {
            if data[(y * w + x) * 4 + 3] >= 128 {
                dirty = dirty.union(&wall.set(x, y, value));
            }
        }
    }
    dirty
}
