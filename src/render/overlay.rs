//! Debug overlays over the composed frame: the wall bitmap tinted, the distance field's
//! isolines, the collision grid, particles as dots (material colour or temperature).

use glam::Vec2;

use crate::render::{Overlays, View};
use crate::terrain::material;

/// Blue (cold, ≤ 0) through white (100) to red (≥ 1200).
pub fn temperature_rgb(t: f32) -> [u8; 3] {
    if t <= 100.0 {
        let k = ((t + 50.0) / 150.0).clamp(0.0, 1.0);
        [(60.0 + 195.0 * k) as u8, (110.0 + 145.0 * k) as u8, 255]
    } else {
        let k = ((t - 100.0) / 1100.0).clamp(0.0, 1.0);
        [255, (255.0 - 200.0 * k) as u8, (255.0 - 230.0 * k) as u8]
    }
}

fn blend(px: &mut [u8], c: [u8; 3], a: f32) {
    for k in 0..3 {
        px[k] = (px[k] as f32 + (c[k] as f32 - px[k] as f32) * a).round() as u8;
    }
}

pub fn draw(rgba: &mut [u8], w: usize, h: usize, view: &View, o: &Overlays) {
    let (ww, wh) = (view.wall.width(), view.wall.height());
    let (sx, sy) = (w as f32 / ww as f32, h as f32 / wh as f32);
    if o.wall || o.field || o.grid_cell > 0.0 {
        for oy in 0..h {
            for ox in 0..w {
                let (wx, wy) = ((ox as f32 + 0.5) / sx, (oy as f32 + 0.5) / sy);
                let px = &mut rgba[(oy * w + ox) * 4..(oy * w + ox) * 4 + 4];
                if o.wall && view.wall.get((wx as usize).min(ww - 1), (wy as usize).min(wh - 1)) != material::FREE {
                    blend(px, [255, 60, 60], 0.35);
                }
                if o.field
                    && let Some(f) = view.field
                {
                    let d = f.sample(Vec2::new(wx, wy));
                    let step = 4.0;
                    let m = (d / step).rem_euclid(1.0);
                    if m < 0.12 / sx.min(1.0) * 0.5 || d.abs() < 0.3 {
                        blend(
                            px,
                            if d > 0.0 { [255, 200, 60] } else { [80, 220, 255] },
                            if d.abs() < 0.3 { 0.9 } else { 0.5 },
                        );
                    }
                }
                if o.grid_cell > 0.0 {
                    let c = o.grid_cell;
                    let on = |p: f32, s: f32| ((p * s).floor() / s / c).fract() < (1.0 / s) / c;
                    if on(wx, sx) || on(wy, sy) {
                        blend(px, [255, 255, 255], 0.18);
                    }
                }
            }
        }
    }
    if o.particles || o.temperature {
        let r = (sx * 0.5).max(1.0);
        for i in 0..view.len() {
            let (cx, cy) = (view.x[i] * sx, view.y[i] * sy);
            if !cx.is_finite() || !cy.is_finite() {
                continue;
            }
            let mat = view.materials.get(view.material[i]);
            let c = if o.temperature {
                temperature_rgb(view.temperature.get(i).copied().unwrap_or(mat.map_or(20.0, |m| m.temperature)))
            } else {
                mat.map_or([255, 0, 255], |m| m.color)
            };
            crate::render::dots::fill_disc(rgba, w, h, cx, cy, r, c);
        }
    }
}
