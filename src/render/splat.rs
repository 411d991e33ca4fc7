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

/// Two pixels, 64-byte aligned: the buffer's unit of storage, so that a vector access to a pixel
/// pair that starts at an even pixel index never splits a cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Pair([Pixel; 2]);

/// The first `n` pixels of `pairs`.
fn pixels_mut(pairs: &mut [Pair], n: usize) -> &mut [Pixel] {
    assert!(n <= 2 * pairs.len(), "{n} pixels in {} pairs", pairs.len());
    // SAFETY: `Pair` is `repr(C)` over `[Pixel; 2]` with no padding (64 bytes, align 64), so
    // `pairs` is `2 · pairs.len() >= n` contiguous, initialised pixels, borrowed exclusively.
    unsafe { std::slice::from_raw_parts_mut(pairs.as_mut_ptr().cast::<Pixel>(), n) }
}

#[derive(Clone, Debug, Default)]
pub struct Accum {
    pub w: usize,
    pub h: usize,
    /// Row-major pixels, the channels of one pixel side by side (see [`Accum::px`]).
    pairs: Vec<Pair>,
    scratch: Vec<Pixel>,
}

impl Accum {
    pub fn resize(&mut self, w: usize, h: usize) {
        if (self.w, self.h) != (w, h) {
            self.w = w;
            self.h = h;
            self.pairs.clear();
            self.pairs.resize((w * h).div_ceil(2), Pair::default());
        }
    }

    /// The pixels, row-major.
    pub fn px(&self) -> &[Pixel] {
        // SAFETY: `Pair` is `repr(C)` over `[Pixel; 2]` with no padding (64 bytes, align 64), so
        // `pairs` is `2 · pairs.len() >= w · h` contiguous, initialised pixels.
        unsafe { std::slice::from_raw_parts(self.pairs.as_ptr().cast::<Pixel>(), self.w * self.h) }
    }

    pub fn px_mut(&mut self) -> &mut [Pixel] {
        pixels_mut(&mut self.pairs, self.w * self.h)
    }

    pub fn clear(&mut self) {
        self.px_mut().fill([0; 8]);
    }

    /// Whether any density is left.
    pub fn any(&self) -> bool {
        self.px().iter().any(|p| p[0] != 0)
    }

    /// Keeps `keep` (0..1) of what the buffer holds (the afterimage; 0 clears it), then splats
    /// every vertex of category `cat` with a kernel of radius `r` buffer px. Rows are split into
    /// bands run in parallel, each decaying its rows and turning away the vertices of the others.
    pub fn splat(&mut self, verts: &Vertices, cat: usize, r: f32, keep: f32, pool: &rayon::ThreadPool) {
        let k = decay_factor(keep);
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
                for (band, out) in pixels_mut(&mut self.pairs, w * h).chunks_mut(rows * w).enumerate() {
                    sc.spawn(move |_| {
                        let y0 = band * rows;
                        let y1 = (y0 + rows).min(h);
                        if k == 0 {
                            out.fill([0; 8]);
                        } else {
                            decay_all(out, k);
                        }
                        for sector in sectors {
                            splat_band(out, w, h, y0, y1, sector, r);
                        }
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
            let (px, scratch) = (pixels_mut(&mut self.pairs, w * h), &mut self.scratch);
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

/// The afterimage's share kept, in 256ths.
fn decay_factor(keep: f32) -> u64 {
    (keep.clamp(0.0, 1.0) * 256.0) as u64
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

fn splat_band(out: &mut [Pixel], w: usize, h: usize, y0: usize, y1: usize, verts: &[Vertex], r: f32) {
    #[cfg(target_arch = "x86_64")]
    if r < super::splat_avx512::MAX_RADIUS
        && std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
    {
        // SAFETY: the CPU has AVX-512F and BW (checked just above).
        unsafe { super::splat_avx512::band(out, w, h, y0, y1, verts, r) };
        return;
    }
    splat_band_portable(out, w, h, y0, y1, verts, r);
}

#[multiversion::multiversion(targets = "simd")]
fn splat_band_portable(out: &mut [Pixel], w: usize, h: usize, y0: usize, y1: usize, verts: &[Vertex], r: f32) {
    for v in verts {
        splat_one(out, w, h, y0, y1, v, r);
    }
}

/// The pixel window `(ya, yb, xa, xb)` (inclusive) a vertex's kernel of radius `r` covers in
/// rows `y0..y1` of a `w` × `h` buffer, or `None` when it covers none there.
#[inline(always)]
#[allow(clippy::manual_clamp)] // max/min map NaN to the bound before the unchecked conversion
pub(super) fn window(v: &Vertex, r: f32, (w, h): (usize, usize), (y0, y1): (usize, usize)) -> Option<[usize; 4]> {
    let (cx, cy) = (v.x - 0.5, v.y - 0.5);
    let ya = (cy - r).ceil().max(y0 as f32);
    let yb = (cy + r).floor().min(y1 as f32 - 1.0).min(h as f32 - 1.0);
    // Vertex positions are finite (the build drops the others), so no NaN reaches here.
    if ya > yb {
        return None;
    }
    let xa = (cx - r).ceil().max(0.0);
    let xb = (cx + r).floor().min(w as f32 - 1.0);
    if xa > xb {
        return None;
    }
    // SAFETY: the bounds were clamped into the buffer above and are finite (vertex positions
    // are finite), so they fit an i32.
    Some(unsafe {
        [
            ya.to_int_unchecked::<i32>() as usize,
            yb.to_int_unchecked::<i32>() as usize,
            xa.to_int_unchecked::<i32>() as usize,
            xb.to_int_unchecked::<i32>() as usize,
        ]
    })
}

#[inline(always)]
#[allow(clippy::manual_clamp)] // max/min map NaN to the bound before the unchecked conversion
pub(super) fn splat_one(out: &mut [Pixel], w: usize, h: usize, y0: usize, y1: usize, v: &Vertex, r: f32) {
    let Some([ya, yb, xa, xb]) = window(v, r, (w, h), (y0, y1)) else {
        return;
    };
    let (cx, cy) = (v.x - 0.5, v.y - 0.5);
    let inv = 1.0 / (r * r);
    let m: Pixel = [256, v.rgb[0] as u32, v.rgb[1] as u32, v.rgb[2] as u32, v.uv[0] as u32, v.uv[1] as u32, 0, 0];
    for y in ya..=yb {
        let dy = y as f32 - cy;
        let row = (y - y0) * w;
        for x in xa..=xb {
            let dx = x as f32 - cx;
            let q = (1.0 - (dx * dx + dy * dy) * inv).max(0.0).min(1.0);
            // SAFETY: q is in 0..=1, so q² · ONE fits an i32.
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX-512 path must give the portable path's bits (frames are compared bit for bit
    /// across machines): random vertices, some on the buffer's edges and beyond, many on one
    /// pixel, several kernel radii, a band in the middle of the buffer.
    #[test]
    fn the_vector_splat_gives_the_portable_bits() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw") {
            let mut next = crate::test_rng::xorshift32(0x9e37_79b9);
            let verts: Vec<Vertex> = (0..3000)
                .map(|i| {
                    let (a, b) = (next(), next());
                    let (x, y) = if i % 10 == 0 {
                        (12.25, 7.75)
                    } else {
                        ((a % 4200) as f32 / 100.0 - 2.0, (b % 3400) as f32 / 100.0 - 2.0)
                    };
                    Vertex {
                        x,
                        y,
                        rgb: [a as u8, b as u8, (a >> 8) as u8],
                        uv: [(b >> 8) as u8, (a >> 16) as u8],
                        hot: false,
                    }
                })
                .collect();
            // An even width takes the vector path (aligned pairs); an odd one its fallback.
            for w in [38usize, 37] {
                let h = 29;
                for r in [0.6f32, 1.0, 1.3, 1.5, 1.99] {
                    for (y0, y1) in [(0usize, h), (6, 17)] {
                        let mut a = vec![[0u32; 8]; (y1 - y0) * w];
                        splat_band_portable(&mut a, w, h, y0, y1, &verts, r);
                        // The renderer's aligned storage, as the band sees it.
                        let mut acc = Accum::default();
                        acc.resize(w, h);
                        let b = &mut acc.px_mut()[y0 * w..y1 * w];
                        // SAFETY: AVX-512F and BW detected above.
                        unsafe { crate::render::splat_avx512::band(b, w, h, y0, y1, &verts, r) };
                        assert!(a.iter().any(|p| p[0] > 0), "something was splatted");
                        assert!(a == b, "width {w}, radius {r}, rows {y0}..{y1}");
                    }
                }
            }
        }
    }
}
