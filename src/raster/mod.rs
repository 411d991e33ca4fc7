//! The rasteriser: stitched layouts drawn with resvg — into the wall bitmap (coverage
//! thresholded at one half, in the template's terrain material, or carved free) and as art at any
//! resolution (the vector scales cleanly). Every part is a tree of its own in template
//! coordinates, so a placed part's whole transform is the layout's; nothing depends on a parent
//! transform inside resvg. Reads templates and layouts; writes only the bitmap or pixmap given.

mod art;
mod wall;

pub use art::{ArtError, art_frame, draw_art};
pub use wall::paint_wall;

use glam::Affine2;
use resvg::tiny_skia;

/// A layout transform as tiny-skia's, after `view` (world px to output pixels).
pub(crate) fn skia(view: Affine2, t: Affine2) -> tiny_skia::Transform {
    let m = view * t;
    let (a, b) = (m.matrix2.x_axis, m.matrix2.y_axis);
    tiny_skia::Transform::from_row(a.x, a.y, b.x, b.y, m.translation.x, m.translation.y)
}

/// A polygon as a tiny-skia path (None for fewer than three points).
pub(crate) fn polygon(points: &[glam::Vec2], view: Affine2) -> Option<tiny_skia::Path> {
    let mut pb = tiny_skia::PathBuilder::new();
    for (i, p) in points.iter().enumerate() {
        let q = view.transform_point2(*p);
        if i == 0 { pb.move_to(q.x, q.y) } else { pb.line_to(q.x, q.y) }
    }
    pb.close();
    pb.finish()
}
