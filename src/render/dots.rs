//! The debug view: the wall bitmap in grey and every particle as a dot in its material's colour,
//! at an integer scale. Deterministic and cheap; the reference for `run --png` until the metaball
//! renderer lands.

use crate::fluid::Sim;

/// An RGBA8 frame, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgba: Vec<u8>,
}

/// Draws the simulation at `scale` output pixels per world pixel.
pub fn draw(sim: &Sim, scale: usize) -> Frame {
    let wall = sim.wall();
    let scale = scale.clamp(1, 16);
    let (w, h) = (wall.width() * scale, wall.height() * scale);
    let mut rgba = vec![0u8; w * h * 4];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) * 4;
            let c = if wall.get(x / scale, y / scale) != 0 { 96 } else { 16 };
            rgba[i..i + 4].copy_from_slice(&[c, c, c + 4, 255]);
        }
    }
    let p = sim.particles();
    let mats = sim.materials();
    let r = (scale as f32 * 0.5).max(0.5);
    for k in 0..p.len() {
        let color = mats.get(p.material()[k]).map_or([255, 0, 255], |m| m.color);
        let (cx, cy) = (p.x()[k] * scale as f32, p.y()[k] * scale as f32);
        if !cx.is_finite() || !cy.is_finite() {
            continue;
        }
        fill_disc(&mut rgba, w, h, cx, cy, r, color);
    }
    Frame { width: w, height: h, rgba }
}

/// Paints the pixels of an RGBA8 frame whose centres lie within `r` of (`cx`, `cy`), opaque.
pub(crate) fn fill_disc(rgba: &mut [u8], w: usize, h: usize, cx: f32, cy: f32, r: f32, rgb: [u8; 3]) {
    let (x0, x1) = ((cx - r).floor().max(0.0) as usize, ((cx + r).ceil().max(0.0) as usize).min(w));
    let (y0, y1) = ((cy - r).floor().max(0.0) as usize, ((cy + r).ceil().max(0.0) as usize).min(h));
    for y in y0..y1 {
        for x in x0..x1 {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r {
                let i = (y * w + x) * 4;
                rgba[i..i + 4].copy_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
            }
        }
    }
}

impl Frame {
    pub fn encode_png(&self) -> Vec<u8> {
        crate::terrain::encode_rgba_png(self.width, self.height, &self.rgba)
    }
}
