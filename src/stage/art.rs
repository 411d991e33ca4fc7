//! The art of a stage's terrain: every terrain operation drawn in order at any scale — templates
//! in their own colours (through the rasteriser), rectangles, brush strokes and imported bitmaps
//! in their terrain material's colour, erasing operations cutting what is below. For the editor's
//! canvas, `caldera raster` and `run --png`.

use resvg::tiny_skia;

use crate::raster::{ArtError, art_frame, draw_art};
use crate::stage::World;
use crate::stage::library::TemplateLibrary;
use crate::stage::model::{Stage, TerrainOp};
use crate::terrain::material;

/// Draws the terrain of `stage` (whose world is `world`) at `scale` output px per stage px.
pub fn draw(
    stage: &Stage,
    world: &World,
    lib: &mut TemplateLibrary,
    scale: f32,
) -> Result<tiny_skia::Pixmap, ArtError> {
    let (w, h) = ((stage.width as f32 * scale).round() as u32, (stage.height as f32 * scale).round() as u32);
    let mut frame = art_frame(w, h)?;
    let t = tiny_skia::Transform::from_scale(scale, scale);
    for (k, op) in stage.terrain.iter().enumerate() {
        let mut paint = tiny_skia::Paint { anti_alias: true, ..Default::default() };
        let colour = |paint: &mut tiny_skia::Paint, m: &Option<String>| match m {
            Some(name) => {
                let c = material::color(material::from_name(name).unwrap_or(material::ROCK));
                paint.set_color_rgba8(c[0], c[1], c[2], 255);
            }
            None => {
                paint.set_color_rgba8(0, 0, 0, 255);
                paint.blend_mode = tiny_skia::BlendMode::Clear;
            }
        };
        match op {
            TerrainOp::Rect { material: m, x, y, w: rw, h: rh } => {
                colour(&mut paint, m);
                if let Some(r) = tiny_skia::Rect::from_xywh(*x, *y, *rw, *rh) {
                    frame.fill_rect(r, &paint, t, None);
                }
            }
            TerrainOp::Brush { material: m, radius, points } => {
                colour(&mut paint, m);
                let mut pb = tiny_skia::PathBuilder::new();
                for (i, p) in points.iter().enumerate() {
                    if i == 0 { pb.move_to(p.x, p.y) } else { pb.line_to(p.x, p.y) }
                }
                if points.len() == 1 {
                    pb.line_to(points[0].x + 0.01, points[0].y);
                }
                if let Some(path) = pb.finish() {
                    let stroke = tiny_skia::Stroke {
                        width: radius * 2.0,
                        line_cap: tiny_skia::LineCap::Round,
                        line_join: tiny_skia::LineJoin::Round,
                        ..Default::default()
                    };
                    frame.stroke_path(&path, &paint, &stroke, t, None);
                }
            }
            TerrainOp::Template(p) => {
                if let (Ok(tpl), Some(Some(layout))) = (lib.get(&p.template), world.layouts.get(k)) {
                    draw_art(tpl, layout, scale, &mut frame);
                }
            }
            TerrainOp::Bitmap { .. } => {
                // Imported pixels have no vector art: draw the wall bitmap's cells of this op's
                // materials as squares (the bitmap is already in `world.wall`).
                let wall = &world.wall;
                for y in 0..wall.height() {
                    for x in 0..wall.width() {
                        let m = wall.get(x, y);
                        if m != material::FREE {
                            let c = material::color(m);
                            paint.set_color_rgba8(c[0], c[1], c[2], 255);
                            if let Some(r) = tiny_skia::Rect::from_xywh(x as f32, y as f32, 1.0, 1.0) {
                                frame.fill_rect(r, &paint, t, None);
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(frame)
}
