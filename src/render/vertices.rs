//! The shared vertex array of the talk: one array of capacity ≈ the particle count, cut into 64
//! sectors. Every build job takes the next free sector with an atomic counter and writes the
//! vertices of its slice of particles there, grouped by category (liquid, solid, gas). Which
//! worker fills which sector varies from run to run; the splat adds integers, so the picture
//! does not.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::fluid::{Category, MaterialTable};
use crate::render::View;

pub const SECTORS: usize = 64;

/// Category slots in a sector.
pub const LIQUID: usize = 0;
pub const SOLID: usize = 1;
pub const GAS: usize = 2;

/// One vertex per particle, in buffer coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vertex {
    pub x: f32,
    pub y: f32,
    /// Colour, temperature tint applied.
    pub rgb: [u8; 3],
    /// The particle's fixed random UV (flow), 0..=255 each.
    pub uv: [u8; 2],
    /// Whether it heats the air (haze).
    pub hot: bool,
}

#[derive(Default)]
pub struct Vertices {
    data: Vec<Vertex>,
    /// Per sector: where it starts and how many vertices of each category it holds (liquids
    /// first, then solids, then gases).
    counts: Vec<[usize; 3]>,
    start: Vec<usize>,
    pub sector_len: usize,
}

/// Per-material facts the build needs, computed once per frame.
#[derive(Clone, Copy, Default)]
pub struct MaterialLook {
    pub category: usize,
    pub rgb: [u8; 3],
    pub temperature: f32,
}

pub fn looks(m: &MaterialTable) -> Vec<MaterialLook> {
    m.iter()
        .map(|(_, m)| MaterialLook {
            category: match m.category {
                Category::Liquid => LIQUID,
                Category::Solid => SOLID,
                Category::Gas => GAS,
            },
            rgb: m.color,
            temperature: m.temperature,
        })
        .collect()
}

/// Hot things glow: towards yellow-white from 500 to 1500 degrees.
pub fn tint(rgb: [u8; 3], t: f32) -> [u8; 3] {
    let k = ((t - 500.0) / 1000.0).clamp(0.0, 1.0) * 0.7;
    let glow = [255.0, 226.0, 140.0];
    let mix = |c: u8, g: f32| (c as f32 + (g - c as f32) * k).round().clamp(0.0, 255.0) as u8;
    [mix(rgb[0], glow[0]), mix(rgb[1], glow[1]), mix(rgb[2], glow[2])]
}

/// The flow UV of a particle: a hash of its id, fixed for its life.
pub fn uv_of(id: u32) -> [u8; 2] {
    let h = crate::terrain::cave::hash32(id ^ 0x5bd1_e995);
    [(h & 0xff) as u8, ((h >> 8) & 0xff) as u8]
}

impl Vertices {
    /// Builds the vertices of `view` with world → buffer scale `s`, on `pool`.
    pub fn build(&mut self, view: &View, looks: &[MaterialLook], s: f32, haze_t: f32, pool: &rayon::ThreadPool) {
        let n = view.len();
        self.sector_len = n.div_ceil(SECTORS).max(1);
        self.data.clear();
        self.data.resize(self.sector_len * SECTORS, Vertex::default());
        self.counts.clear();
        self.counts.resize(SECTORS, [0; 3]);
        self.start.clear();
        self.start.extend((0..SECTORS).map(|k| k * self.sector_len));
        let next = AtomicUsize::new(0);
        let sectors: Vec<Mutex<(&mut [Vertex], &mut [usize; 3])>> =
            self.data.chunks_mut(self.sector_len).zip(self.counts.iter_mut()).map(Mutex::new).collect();
        let chunk = self.sector_len;
        pool.install(|| {
            rayon::scope(|sc| {
                for _ in 0..pool.current_num_threads() {
                    sc.spawn(|_| {
                        loop {
                            // The next particle slice goes to the next free sector.
                            let k = next.fetch_add(1, Ordering::Relaxed);
                            if k >= SECTORS {
                                break;
                            }
                            let sector = SECTORS - 1 - k;
                            let mut guard = sectors[sector].lock().unwrap_or_else(|e| e.into_inner());
                            let (out, counts) = &mut *guard;
                            let (i0, i1) = ((k * chunk).min(n), ((k + 1) * chunk).min(n));
                            let mut w = 0;
                            for cat in [LIQUID, SOLID, GAS] {
                                let before = w;
                                for i in i0..i1 {
                                    let Some(l) = looks.get(view.material[i] as usize) else { continue };
                                    if l.category != cat || !view.x[i].is_finite() || !view.y[i].is_finite() {
                                        continue;
                                    }
                                    let t = view.temperature.get(i).copied().unwrap_or(l.temperature);
                                    out[w] = Vertex {
                                        x: view.x[i] * s,
                                        y: view.y[i] * s,
                                        rgb: if t > 500.0 { tint(l.rgb, t) } else { l.rgb },
                                        uv: uv_of(view.id.get(i).copied().unwrap_or(i as u32)),
                                        hot: t > haze_t,
                                    };
                                    w += 1;
                                }
                                counts[cat] = w - before;
                            }
                        }
                    });
                }
            })
        });
    }

    /// Every vertex of category `cat`, sector by sector.
    pub fn of(&self, cat: usize) -> impl Iterator<Item = &[Vertex]> {
        (0..self.counts.len()).map(move |k| {
            let c = self.counts[k];
            let off: usize = c[..cat].iter().sum();
            let s = self.start[k] + off;
            &self.data[s..s + c[cat]]
        })
    }

    pub fn count(&self, cat: usize) -> usize {
        self.counts.iter().map(|c| c[cat]).sum()
    }
}
