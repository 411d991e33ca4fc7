//! Composition at the output size: the terrain background (the template art, checked against
//! the live wall bitmap so melted and baked terrain show), refracted by the haze map; then each
//! category's buffer upscaled bilinearly and coloured where its density passes the threshold,
//! with a smoothstep edge, a lighter surface band, the flow pattern on liquids, translucent gas.
//! Every pixel is computed on its own, so any row split gives the same bits.

use rayon::prelude::*;

use crate::render::RenderSettings;
use crate::render::splat::{Accum, ONE, Pixel};
use crate::terrain::{WallMap, material};

/// Free space behind everything: a dark cave blue, a little lighter towards the bottom.
fn cave(oy: usize, h: usize) -> [u8; 3] {
    let t = oy as f32 / h.max(1) as f32;
    [(14.0 + 8.0 * t) as u8, (15.0 + 8.0 * t) as u8, (24.0 + 10.0 * t) as u8]
}

/// The background picture, rebuilt only when the wall bitmap or the art changes.
#[derive(Default)]
pub struct Background {
    /// Packed RGBA, little-endian (r in the low byte), opaque.
    pub rgb: Vec<u32>,
    wall: Vec<u8>,
    art_key: (usize, usize),
    size: (usize, usize),
}

impl Background {
    pub fn update(&mut self, wall: &WallMap, art: Option<&[u8]>, w: usize, h: usize, pool: &rayon::ThreadPool) {
        let key = art.map_or((0, 0), |a| (a.as_ptr() as usize, a.len()));
        if self.size == (w, h) && self.art_key == key && self.wall == wall.cells() {
            return;
        }
        self.size = (w, h);
        self.art_key = key;
        self.wall.clear();
        self.wall.extend_from_slice(wall.cells());
        self.rgb.resize(w * h, 0);
        let (ww, wh) = (wall.width(), wall.height());
        pool.install(|| {
            self.rgb.par_chunks_mut(w).enumerate().for_each(|(oy, row)| {
                let wy = (oy * wh / h).min(wh - 1);
                let base = cave(oy, h);
                for (ox, px) in row.iter_mut().enumerate() {
                    let wx = (ox * ww / w).min(ww - 1);
                    let m = wall.get(wx, wy);
                    let c: [u8; 3] = match art {
                        Some(a) => {
                            let i = (oy * w + ox) * 4;
                            let (r, g, b, al) = (a[i] as u32, a[i + 1] as u32, a[i + 2] as u32, a[i + 3] as u32);
                            if m == material::FREE {
                                // Melted terrain: its art no longer stands.
                                base
                            } else if al < 128 {
                                // Baked terrain: no art drawn there yet.
                                material::color(m)
                            } else {
                                // Premultiplied art over the cave colour.
                                let inv = 255 - al;
                                [
                                    (r + (base[0] as u32 * inv + 127) / 255).min(255) as u8,
                                    (g + (base[1] as u32 * inv + 127) / 255).min(255) as u8,
                                    (b + (base[2] as u32 * inv + 127) / 255).min(255) as u8,
                                ]
                            }
                        }
                        None if m != material::FREE => material::color(m),
                        None => base,
                    };
                    *px = pack(c[0] as f32, c[1] as f32, c[2] as f32);
                }
            });
        });
    }
}

#[inline(always)]
#[allow(clippy::manual_clamp)] // max/min map NaN to the bound; clamp would keep it
fn pack(r: f32, g: f32, b: f32) -> u32 {
    // `as` saturates and checks for NaN in scalar code; `max`/`min` already map NaN to 0 and
    // clamp, so the plain (vectorisable) conversion is exact here.
    // SAFETY: the value is finite and within 0.5..=255.5, so it fits an i32.
    let q = |v: f32| unsafe { (v.max(0.0).min(255.0) + 0.5).to_int_unchecked::<i32>() } as u32;
    q(r) | (q(g) << 8) | (q(b) << 16) | 0xff00_0000
}

#[inline(always)]
fn unpack(p: u32) -> (f32, f32, f32) {
    ((p & 0xff) as f32, ((p >> 8) & 0xff) as f32, ((p >> 16) & 0xff) as f32)
}

#[multiversion::multiversion(targets = "simd")]
fn unpack_row(src: &[u32], cr: &mut [f32], cg: &mut [f32], cb: &mut [f32]) {
    for (i, &p) in src.iter().enumerate() {
        (cr[i], cg[i], cb[i]) = unpack(p);
    }
}

#[multiversion::multiversion(targets = "simd")]
fn pack_row(cr: &[f32], cg: &[f32], cb: &[f32], out: &mut [u32]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = pack(cr[i], cg[i], cb[i]);
    }
}

/// Writes packed pixels as bytes.
fn store(row: &mut [u8], px: &[u32]) {
    for (o, p) in row.chunks_exact_mut(4).zip(px) {
        o.copy_from_slice(&p.to_le_bytes());
    }
}

/// Bilinear sample positions: for output index `o`, buffer indices `(i0, i1)` and weight of `i1`.
pub type Taps = Vec<(u32, u32, f32)>;

pub fn taps(out: usize, buf: usize, scale: f32) -> Taps {
    (0..out)
        .map(|o| {
            let b = (o as f32 + 0.5) * scale - 0.5;
            let f = b.floor();
            let i0 = (f.max(0.0) as usize).min(buf - 1);
            let i1 = ((f + 1.0).max(0.0) as usize).min(buf - 1);
            (i0 as u32, i1 as u32, (b - f).clamp(0.0, 1.0))
        })
        .collect()
}

/// A category's layer as the compose step reads it: its buffer as f32 planes.
pub struct Layer<'a> {
    pub planes: &'a Planes,
    /// 0 liquid, 1 solid, 2 gas.
    pub cat: usize,
    pub flow: bool,
}

/// A buffer's channels as f32 planes (density in units of one particle's centre), and which
/// buffer rows hold anything (whole output rows are skipped where neither tap row does).
#[derive(Default)]
pub struct Planes {
    pub w: usize,
    pub h: usize,
    pub channels: usize,
    pub c: Vec<Vec<f32>>,
    pub row_any: Vec<bool>,
}

impl Planes {
    /// Unpacks the buffer's first `channels` (4 or 6) lanes into planes, in bands of rows run on
    /// `pool`, each band reading its pixels once.
    pub fn load(&mut self, acc: &Accum, channels: usize, pool: &rayon::ThreadPool) {
        use rayon::prelude::*;
        const BANDS: usize = 8;
        self.w = acc.w;
        self.h = acc.h;
        self.channels = channels.min(6);
        self.c.resize_with(self.channels, Vec::new);
        let px = acc.px();
        let rows = acc.h.div_ceil(BANDS).max(1);
        let mut split: [[&mut [f32]; 6]; BANDS] = Default::default();
        for (k, plane) in self.c.iter_mut().enumerate() {
            plane.resize(px.len(), 0.0);
            for (b, chunk) in plane.chunks_mut(rows * acc.w.max(1)).enumerate().take(BANDS) {
                split[b][k] = chunk;
            }
        }
        let six = self.channels == 6;
        pool.install(|| {
            split.par_iter_mut().enumerate().for_each(|(b, outs)| {
                let p0 = (b * rows * acc.w).min(px.len());
                let src = &px[p0..(p0 + outs[0].len()).min(px.len())];
                if six {
                    unpack_band::<6>(src, outs);
                } else {
                    unpack_band::<4>(src, outs);
                }
            })
        });
        self.row_any.clear();
        self.row_any.extend(px.chunks(acc.w.max(1)).map(|r| r.iter().any(|p| p[0] != 0)));
    }
}

/// The first `CH` lanes of every pixel in particle units (density; colour and UV sums scaled
/// alike, so colour = sum / density × 256), one output slice per lane.
#[multiversion::multiversion(targets = "simd")]
fn unpack_band<const CH: usize>(px: &[Pixel], outs: &mut [&mut [f32]; 6]) {
    let one = 1.0 / ONE as f32;
    for (k, out) in outs.iter_mut().enumerate().take(CH) {
        for (o, p) in out.iter_mut().zip(px) {
            *o = p[k] as f32 * one;
        }
    }
}

/// Where the haze pushes the background, output px, at buffer resolution.
#[derive(Default)]
pub struct HazeMap {
    pub dx: Vec<f32>,
    pub dy: Vec<f32>,
}

/// One buffer row upsampled to the output width, per channel.
#[multiversion::multiversion(targets = "simd")]
fn upsample_row(src: &[f32], taps: &[(u32, u32, f32)], out: &mut [f32]) {
    for (o, &(i0, i1, f)) in out.iter_mut().zip(taps) {
        let (a, b) = (src[i0 as usize], src[i1 as usize]);
        *o = a + (b - a) * f;
    }
}

/// The same upsampling for an exact power-of-two factor `K` (the canvas's 2×, `run`'s 4×): the
/// taps repeat every `K` outputs, so no gather is needed. The weights and operands are those
/// `taps` gives (exact in binary for these factors), so the bits are the same.
#[multiversion::multiversion(targets = "simd")]
fn upsample_pow2<const K: usize>(src: &[f32], out: &mut [f32]) {
    let n = src.len();
    if n == 0 || out.len() != K * n {
        return;
    }
    // Phase p samples at i + (p + ½)/K − ½: below i for the first half, above for the second.
    let mut f = [0.0f32; K];
    let mut below = [false; K];
    for p in 0..K {
        let off = (p as f32 + 0.5) / K as f32 - 0.5;
        below[p] = off < 0.0;
        f[p] = if below[p] { off + 1.0 } else { off };
    }
    for (i, o) in out.chunks_exact_mut(K).enumerate() {
        let l = src[i.saturating_sub(1)];
        let c = src[i];
        let r = src[(i + 1).min(n - 1)];
        for p in 0..K {
            let (a, b) = if below[p] { (l, c) } else { (c, r) };
            o[p] = a + (b - a) * f[p];
        }
    }
}

/// One buffer row upsampled, through the fast path when the factor allows.
fn upsample(src: &[f32], taps: &[(u32, u32, f32)], out: &mut [f32]) {
    match out.len() / src.len().max(1) {
        2 if out.len() == 2 * src.len() => upsample_pow2::<2>(src, out),
        4 if out.len() == 4 * src.len() => upsample_pow2::<4>(src, out),
        _ => upsample_row(src, taps, out),
    }
}

#[multiversion::multiversion(targets = "simd")]
fn lerp_rows(a: &[f32], b: &[f32], f: f32, out: &mut [f32]) {
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        *o = x + (y - x) * f;
    }
}

/// Shading constants of one layer.
#[derive(Clone, Copy)]
struct Shade {
    t0: f32,
    inv_span: f32,
    surface: f32,
    flow_width: f32,
    opacity: f32,
}

/// Blends one layer's row over the three colour planes.
fn shade_row(ch: &[Vec<f32>], flow: bool, k: Shade, cr: &mut [f32], cg: &mut [f32], cb: &mut [f32]) {
    let n = cr.len();
    let (cg, cb) = (&mut cg[..n], &mut cb[..n]);
    let (d, r, g, b) = (&ch[0][..n], &ch[1][..n], &ch[2][..n], &ch[3][..n]);
    if flow {
        shade_flow(d, r, g, b, &ch[4][..n], &ch[5][..n], k, cr, cg, cb);
    } else {
        shade_plain(d, r, g, b, k, cr, cg, cb);
    }
}

/// One pixel's blend: the smoothstep alpha, the colour from the sums, the surface band and the
/// flow pattern as a lightening, over `c`.
#[inline(always)]
#[allow(clippy::manual_clamp)] // max/min map NaN to the bound; clamp would keep it
fn blend_px(dens: f32, sr: f32, sg: f32, sb: f32, flow_on: bool, k: &Shade, c: [f32; 3]) -> [f32; 3] {
    let t = ((dens - k.t0) * k.inv_span).max(0.0).min(1.0);
    let a = t * t * (3.0 - 2.0 * t) * k.opacity;
    let inv = 256.0 / dens.max(1e-6);
    let mut light = if dens < k.surface { 0.3 } else { 0.0 };
    light = if flow_on { light + (1.0 - light) * 0.25 } else { light };
    let col = |s: f32| {
        let c = (s * inv).min(255.0);
        c + (255.0 - c) * light
    };
    [c[0] + (col(sr) - c[0]) * a, c[1] + (col(sg) - c[1]) * a, c[2] + (col(sb) - c[2]) * a]
}

#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments)]
fn shade_plain(d: &[f32], r: &[f32], g: &[f32], b: &[f32], k: Shade, cr: &mut [f32], cg: &mut [f32], cb: &mut [f32]) {
    let n = cr.len().min(cg.len()).min(cb.len()).min(d.len()).min(r.len()).min(g.len()).min(b.len());
    for i in 0..n {
        let o = blend_px(d[i], r[i], g[i], b[i], false, &k, [cr[i], cg[i], cb[i]]);
        (cr[i], cg[i], cb[i]) = (o[0], o[1], o[2]);
    }
}

#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments)]
fn shade_flow(
    d: &[f32],
    r: &[f32],
    g: &[f32],
    b: &[f32],
    u: &[f32],
    v: &[f32],
    k: Shade,
    cr: &mut [f32],
    cg: &mut [f32],
    cb: &mut [f32],
) {
    let n = cr.len().min(cg.len()).min(cb.len()).min(d.len()).min(r.len()).min(g.len()).min(b.len());
    let n = n.min(u.len()).min(v.len());
    for i in 0..n {
        let inv = 256.0 / 255.0 / d[i].max(1e-6);
        let (uu, vv) = (u[i] * inv - 0.5, v[i] * inv - 0.5);
        let on = uu.abs() < k.flow_width && vv.abs() < k.flow_width;
        let o = blend_px(d[i], r[i], g[i], b[i], on, &k, [cr[i], cg[i], cb[i]]);
        (cr[i], cg[i], cb[i]) = (o[0], o[1], o[2]);
    }
}

/// The background seen through the haze: each pixel fetched from where the map pushes it.
#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::manual_clamp)] // max/min map NaN to the bound; clamp would keep it
fn haze_gather(dx: &[f32], dy: &[f32], oy: usize, w: usize, h: usize, bg: &[u32], out: &mut [u32]) {
    let (mx, my) = ((w - 1) as f32, (h - 1) as f32);
    let oyf = oy as f32;
    assert!(bg.len() >= w * h && w * h <= u32::MAX as usize, "background of the frame's size");
    for ox in 0..w.min(dx.len()).min(dy.len()).min(out.len()) {
        // SAFETY: clamped to 0..=w-1 and 0..=h-1 (NaN becomes 0), so both fit an i32.
        let sx = unsafe { (ox as f32 + dx[ox] + 0.5).max(0.0).min(mx).to_int_unchecked::<i32>() } as u32;
        let sy = unsafe { (oyf + dy[ox] + 0.5).max(0.0).min(my).to_int_unchecked::<i32>() } as u32;
        // u32 index arithmetic (asserted to fit) lets the loop become vector gathers.
        let i = (sy * w as u32 + sx) as usize;
        // SAFETY: sx < w and sy < h, so i < w * h <= bg.len() (asserted above).
        out[ox] = unsafe { *bg.get_unchecked(i) };
    }
}

/// Per-row-chunk scratch: two upsampled buffer rows and their lerp, per channel of every layer,
/// and the colour rows. Kept by the renderer, so a frame allocates nothing once warm.
#[derive(Default)]
pub struct RowCache {
    rows: [usize; 2],
    up: [Vec<Vec<f32>>; 2],
    mix: Vec<Vec<f32>>,
    rgb: [Vec<f32>; 3],
    packed: Vec<u32>,
}

impl RowCache {
    /// Ready for rows `w` wide with `channels` channels; no buffered row.
    fn prepare(&mut self, w: usize, channels: usize) {
        self.rows = [usize::MAX; 2];
        for set in self.up.iter_mut().chain(std::iter::once(&mut self.mix)) {
            set.resize_with(channels, Vec::new);
            for v in set.iter_mut() {
                v.resize(w, 0.0);
            }
        }
        for v in &mut self.rgb {
            v.resize(w, 0.0);
        }
        self.packed.resize(w, 0);
    }
}

#[allow(clippy::too_many_arguments)]
pub fn compose(
    out: &mut [u8],
    w: usize,
    bg: &Background,
    layers: &[Layer],
    haze: Option<&HazeMap>,
    xs: &[(u32, u32, f32)],
    ys: &[(u32, u32, f32)],
    s: &RenderSettings,
    pool: &rayon::ThreadPool,
    caches: &mut Vec<RowCache>,
) {
    let h = out.len() / (w * 4);
    let Some(first) = layers.first().map(|l| l.planes) else {
        pool.install(|| {
            out.par_chunks_mut(w * 4).enumerate().for_each(|(oy, row)| store(row, &bg.rgb[oy * w..(oy + 1) * w]))
        });
        return;
    };
    let bw = first.w;
    // Channel layout of the row cache: every layer's channels, then the haze map's two.
    let mut offs = Vec::with_capacity(layers.len());
    let mut total = 0;
    for l in layers {
        offs.push(total);
        total += l.planes.channels;
    }
    let haze_off = total;
    if haze.is_some() {
        total += 2;
    }
    let shades: Vec<Shade> = layers
        .iter()
        .map(|l| Shade {
            t0: s.threshold - s.edge,
            inv_span: 1.0 / (2.0 * s.edge).max(1e-6),
            surface: s.surface,
            flow_width: s.flow_width,
            opacity: match l.cat {
                0 => 0.88,
                1 => 1.0,
                _ => 0.55,
            },
        })
        .collect();
    let chunk_rows = h.div_ceil(pool.current_num_threads() * 8).max(1);
    caches.resize_with(h.div_ceil(chunk_rows), RowCache::default);
    pool.install(|| {
        out.par_chunks_mut(w * 4 * chunk_rows).zip(caches.par_iter_mut()).enumerate().for_each(
            |(ci, (block, cache))| {
                cache.prepare(w, total);
                let RowCache { rgb: [cr, cg, cb], packed, .. } = cache;
                for (ri, row) in block.chunks_mut(w * 4).enumerate() {
                    let oy = ci * chunk_rows + ri;
                    let (y0, y1, fy) = ys[oy];
                    let (y0, y1) = (y0 as usize, y1 as usize);
                    let busy = layers.iter().any(|l| l.planes.row_any[y0] || l.planes.row_any[y1]);
                    let bgrow = &bg.rgb[oy * w..(oy + 1) * w];
                    if !busy {
                        store(row, bgrow);
                        continue;
                    }
                    for (slot, by) in [(0usize, y0), (1, y1)] {
                        if cache.rows[slot] == by {
                            continue;
                        }
                        // Reuse the other slot's row when the pair moved by one.
                        if cache.rows[1 - slot] == by {
                            let (a, b) = cache.up.split_at_mut(1);
                            if slot == 0 {
                                for (d, s) in a[0].iter_mut().zip(b[0].iter()) {
                                    d.copy_from_slice(s);
                                }
                            } else {
                                for (d, s) in b[0].iter_mut().zip(a[0].iter()) {
                                    d.copy_from_slice(s);
                                }
                            }
                        } else {
                            for (l, &off) in layers.iter().zip(&offs) {
                                for k in 0..l.planes.channels {
                                    upsample(&l.planes.c[k][by * bw..(by + 1) * bw], xs, &mut cache.up[slot][off + k]);
                                }
                            }
                            if let Some(hm) = haze {
                                upsample(&hm.dx[by * bw..(by + 1) * bw], xs, &mut cache.up[slot][haze_off]);
                                upsample(&hm.dy[by * bw..(by + 1) * bw], xs, &mut cache.up[slot][haze_off + 1]);
                            }
                        }
                        cache.rows[slot] = by;
                    }
                    for k in 0..total {
                        lerp_rows(&cache.up[0][k], &cache.up[1][k], fy, &mut cache.mix[k]);
                    }
                    match haze {
                        Some(_) => {
                            let (dx, dy) = (&cache.mix[haze_off], &cache.mix[haze_off + 1]);
                            haze_gather(dx, dy, oy, w, h, &bg.rgb, packed);
                            unpack_row(packed, cr, cg, cb);
                        }
                        None => unpack_row(bgrow, cr, cg, cb),
                    }
                    for ((l, &off), k) in layers.iter().zip(&offs).zip(&shades) {
                        if !(l.planes.row_any[y0] || l.planes.row_any[y1]) {
                            continue;
                        }
                        shade_row(&cache.mix[off..off + l.planes.channels], l.flow, *k, cr, cg, cb);
                    }
                    pack_row(cr, cg, cb, packed);
                    store(row, packed);
                }
            },
        )
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_power_of_two_upsampling_gives_the_gathers_bits() {
        let src: Vec<f32> = (0..37).map(|i| ((i * 7919) % 101) as f32 * 0.37 - 3.0).collect();
        for k in [2usize, 4] {
            let w = src.len() * k;
            let t = taps(w, src.len(), src.len() as f32 / w as f32);
            let (mut a, mut b) = (vec![0.0; w], vec![0.0; w]);
            upsample_row(&src, &t, &mut a);
            upsample(&src, &t, &mut b);
            assert_eq!(
                a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "{k}×"
            );
        }
    }
}
