//! The off-screen buffers of one category: density and colour sums (and the flow UV sums of
//! liquids), accumulated in saturating integers so that any order of vertices — any worker
//! count — gives the same bits. A centre-bright kernel per vertex, the afterimage decay, and
//! the separable [1 2 1] blur.

use crate::render::vertices::{Vertex, Vertices};

/// A vertex's centre pixel receives this much density (fixed point: 1.0).
pub const ONE: u32 = 1024;

/// A pixel's channels: density, r, g, b (colour × density / 256), u, v (UV × density / 256),
/// and two lanes of padding so that a pixel is one 32-byte vector.
pub type Pixel = [u32; 8];

#[derive(Clone, Debug, Default)]
pub struct Accum {
    pub w: usize,
    pub h: usize,
    /// Row-major pixels, the channels of one pixel side by side.
    pub px: Vec<Pixel>,
    scratch: Vec<Pixel>,
}

impl Accum {
    pub fn resize(&mut self, w: usize, h: usize) {
        if (self.w, self.h) != (w, h) {
            self.w = w;
            self.h = h;
            self.px.clear();
            self.px.resize(w * h, [0; 8]);
        }
    }

    pub fn clear(&mut self) {
        self.px.fill([0; 8]);
    }

    /// Keeps `keep` (0..1) of what the buffer holds: the afterimage.
    pub fn decay(&mut self, keep: f32) {
        let k = (keep.clamp(0.0, 1.0) * 256.0) as u64;
        decay_all(&mut self.px, k);
    }

    /// Whether any density is left.
    pub fn any(&self) -> bool {
        self.px.iter().any(|p| p[0] != 0)
    }

    /// Splats every vertex of category `cat` with a kernel of radius `r` buffer px, rows split
    /// into bands run in parallel.
    pub fn splat(&mut self, verts: &Vertices, cat: usize, r: f32, pool: &rayon::ThreadPool) {
        let (w, h) = (self.w, self.h);
        if w == 0 || h == 0 {
            return;
        }
        let bands = (pool.current_num_threads() * 2).clamp(1, h);
        let rows = h.div_ceil(bands);
        let sectors: Vec<&[Vertex]> = verts.of(cat).filter(|s| !s.is_empty()).collect();
        let sectors = &sectors;
        pool.install(|| {
            rayon::scope(|sc| {
                for (band, out) in self.px.chunks_mut(rows * w).enumerate() {
                    sc.spawn(move |_| {
                        let y0 = band * rows;
                        let y1 = (y0 + rows).min(h);
                        splat_band(out, w, h, y0, y1, sectors, r);
                    });
                }
            })
        });
    }

    /// `passes` rounds of the separable [1 2 1] / 4 blur.
    pub fn blur(&mut self, passes: u32, pool: &rayon::ThreadPool) {
        use rayon::prelude::*;
        let (w, h) = (self.w, self.h);
        if w < 2 || h < 2 {
            return;
        }
        self.scratch.resize(w * h, [0; 8]);
        for _ in 0..passes {
            let (px, scratch) = (&mut self.px, &mut self.scratch);
            pool.install(|| {
                scratch.par_chunks_mut(w).zip(px.par_chunks(w)).for_each(|(o, row)| blur_row(row, o));
                let scratch = &*scratch;
                px.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
                    let (u, d) = (y.saturating_sub(1), (y + 1).min(h - 1));
                    blur_cols(
                        &scratch[u * w..(u + 1) * w],
                        &scratch[y * w..(y + 1) * w],
                        &scratch[d * w..(d + 1) * w],
                        o,
                    );
                });
            });
        }
    }
}

#[inline(always)]
fn mix3(a: &Pixel, b: &Pixel, c: &Pixel) -> Pixel {
    let mut o = [0u32; 8];
    for k in 0..8 {
        o[k] = ((a[k] as u64 + 2 * b[k] as u64 + c[k] as u64 + 2) >> 2) as u32;
    }
    o
}

#[multiversion::multiversion(targets = "simd")]
fn blur_row(row: &[Pixel], out: &mut [Pixel]) {
    let w = row.len();
    out[0] = mix3(&row[0], &row[0], &row[1]);
    for x in 1..w - 1 {
        out[x] = mix3(&row[x - 1], &row[x], &row[x + 1]);
    }
    out[w - 1] = mix3(&row[w - 2], &row[w - 1], &row[w - 1]);
}

#[multiversion::multiversion(targets = "simd")]
fn blur_cols(a: &[Pixel], b: &[Pixel], c: &[Pixel], out: &mut [Pixel]) {
    for x in 0..out.len() {
        out[x] = mix3(&a[x], &b[x], &c[x]);
    }
}

#[multiversion::multiversion(targets = "simd")]
fn decay_all(px: &mut [Pixel], k: u64) {
    for p in px.iter_mut() {
        for v in p.iter_mut() {
            *v = ((*v as u64 * k) >> 8) as u32;
        }
    }
}

#[multiversion::multiversion(targets = "simd")]
fn splat_band(out: &mut [Pixel], w: usize, h: usize, y0: usize, y1: usize, sectors: &[&[Vertex]], r: f32) {
    for sector in sectors {
        for v in sector.iter() {
            splat_one(out, w, h, y0, y1, v, r);
        }
    }
}

#[inline(always)]
#[allow(clippy::manual_clamp)] // max/min map NaN to the bound before the unchecked conversion
fn splat_one(out: &mut [Pixel], w: usize, h: usize, y0: usize, y1: usize, v: &Vertex, r: f32) {
    let (cx, cy) = (v.x - 0.5, v.y - 0.5);
    let ya = (cy - r).ceil().max(y0 as f32);
    let yb = (cy + r).floor().min(y1 as f32 - 1.0).min(h as f32 - 1.0);
    // Vertex positions are finite (the build drops the others), so no NaN reaches here.
    if ya > yb {
        return;
    }
    let xa = (cx - r).ceil().max(0.0);
    let xb = (cx + r).floor().min(w as f32 - 1.0);
    if xa > xb {
        return;
    }
    let inv = 1.0 / (r * r);
    let m: Pixel = [256, v.rgb[0] as u32, v.rgb[1] as u32, v.rgb[2] as u32, v.uv[0] as u32, v.uv[1] as u32, 0, 0];
    // SAFETY (the conversions): the bounds were clamped into the buffer above and are finite
    // (vertex positions are finite), q is in 0..=1.
    let (ya, yb, xa, xb) = unsafe {
        (
            ya.to_int_unchecked::<i32>() as usize,
            yb.to_int_unchecked::<i32>() as usize,
            xa.to_int_unchecked::<i32>() as usize,
            xb.to_int_unchecked::<i32>() as usize,
        )
    };
    for y in ya..=yb {
        let dy = y as f32 - cy;
        let row = (y - y0) * w;
        for x in xa..=xb {
            let dx = x as f32 - cx;
            let q = (1.0 - (dx * dx + dy * dy) * inv).max(0.0).min(1.0);
            let k = unsafe { (q * q * ONE as f32).to_int_unchecked::<i32>() } as u32;
            let p = &mut out[row + x];
            let mut add = [0u32; 8];
            for c in 0..8 {
                add[c] = (k * m[c]) >> 8;
            }
            for c in 0..8 {
                // Saturating (a million particles on one pixel must not wrap), written as a
                // min so that the eight lanes go as one vector.
                p[c] = p[c].min(u32::MAX - add[c]) + add[c];
            }
        }
    }
}
