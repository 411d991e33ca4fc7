//! The metaball renderer: vertices → per-category buffers (splat, afterimage, blur) → haze map →
//! background → composition → overlays, on its own worker pool. Keeps the buffers between
//! frames (the afterimage and the heat feedback live there) and the time of every pass. Builds a
//! plan each frame so that only what the scene needs runs: no gas buffer without gas, no flow
//! channels when flow is off, no haze without liquid or hot material.

use std::time::Instant;

use crate::render::compose::{Background, HazeMap, Layer, Planes, RowCache, Taps, compose, taps};
use crate::render::splat::{Accum, ONE};
use crate::render::vertices::{self, GAS, LIQUID, SOLID, Vertices};
use crate::render::{Frame, RenderError, RenderSettings, View, overlay};

/// The passes, for timings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    Vertices,
    Splat,
    Blur,
    Haze,
    Background,
    Compose,
    Overlay,
}

impl Pass {
    pub const ALL: [Pass; 7] =
        [Pass::Vertices, Pass::Splat, Pass::Blur, Pass::Haze, Pass::Background, Pass::Compose, Pass::Overlay];

    pub fn name(self) -> &'static str {
        match self {
            Pass::Vertices => "vertices",
            Pass::Splat => "splat",
            Pass::Blur => "blur",
            Pass::Haze => "haze",
            Pass::Background => "background",
            Pass::Compose => "compose",
            Pass::Overlay => "overlay",
        }
    }
}

/// What the last frame ran.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderPlan {
    /// Liquid, solid, gas buffers drawn.
    pub layers: [bool; 3],
    pub flow: bool,
    pub haze: bool,
}

impl RenderPlan {
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        for (on, n) in self.layers.iter().zip(["liquid", "solid", "gas"]) {
            if *on {
                v.push(n);
            }
        }
        if self.flow {
            v.push("flow");
        }
        if self.haze {
            v.push("haze");
        }
        v
    }
}

pub struct Renderer {
    settings: RenderSettings,
    pool: rayon::ThreadPool,
    width: usize,
    height: usize,
    verts: Vertices,
    acc: [Accum; 3],
    planes: [Planes; 3],
    heat: Vec<f32>,
    heat_tmp: Vec<f32>,
    heat_alive: bool,
    haze: HazeMap,
    row_caches: Vec<RowCache>,
    bg: Background,
    taps: (Taps, Taps, usize, usize),
    frame: Frame,
    pass_ms: [f64; 7],
    plan: RenderPlan,
}

/// Largest output side.
pub const MAX_SIDE: usize = 4096;

impl Renderer {
    pub fn new(settings: RenderSettings, width: usize, height: usize) -> Result<Renderer, RenderError> {
        settings.validate()?;
        if !(1..=MAX_SIDE).contains(&width) || !(1..=MAX_SIDE).contains(&height) {
            return Err(RenderError::FrameSize(width, height));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(settings.workers)
            .thread_name(|i| format!("caldera-render-{i}"))
            .build()
            .map_err(|e| RenderError::Pool(e.to_string()))?;
        Ok(Renderer {
            settings,
            pool,
            width,
            height,
            verts: Vertices::default(),
            acc: Default::default(),
            planes: Default::default(),
            heat: Vec::new(),
            heat_tmp: Vec::new(),
            heat_alive: false,
            haze: HazeMap::default(),
            row_caches: Vec::new(),
            bg: Background::default(),
            taps: (Vec::new(), Vec::new(), 0, 0),
            frame: Frame { width, height, rgba: vec![0; width * height * 4] },
            pass_ms: [0.0; 7],
            plan: RenderPlan::default(),
        })
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Changes the overlays (the only settings that may change between frames).
    pub fn set_overlays(&mut self, o: crate::render::Overlays) {
        self.settings.overlays = o;
    }

    /// Forgets the afterimage and the heat (after a reset of the simulation).
    pub fn reset(&mut self) {
        for a in &mut self.acc {
            a.clear();
        }
        self.heat.fill(0.0);
        self.heat_alive = false;
    }

    pub fn pass_ms(&self) -> [(Pass, f64); 7] {
        let mut out = [(Pass::Vertices, 0.0); 7];
        for (k, p) in Pass::ALL.iter().enumerate() {
            out[k] = (*p, self.pass_ms[k]);
        }
        out
    }

    pub fn plan(&self) -> RenderPlan {
        self.plan
    }

    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// Renders one frame of `view`.
    pub fn render(&mut self, view: &View) -> Result<&Frame, RenderError> {
        let (w, h) = (self.width, self.height);
        if let Some(a) = view.art
            && a.len() != w * h * 4
        {
            return Err(RenderError::Background { got: a.len(), want: w * h * 4, w, h });
        }
        let s = self.settings;
        let (ww, wh) = (view.wall.width(), view.wall.height());
        let (bw, bh) = (
            ((ww as f32 * s.buffer_scale).ceil() as usize).max(1),
            ((wh as f32 * s.buffer_scale).ceil() as usize).max(1),
        );
        self.pass_ms = [0.0; 7];
        let mut t = Instant::now();
        let lap = |k: Pass, t: &mut Instant, ms: &mut [f64; 7]| {
            ms[Pass::ALL.iter().position(|p| *p == k).unwrap_or(0)] += t.elapsed().as_secs_f64() * 1e3;
            *t = Instant::now();
        };

        let looks = vertices::looks(view.materials);
        self.verts.build(view, &looks, s.buffer_scale, s.haze_temperature, &self.pool);
        let hot = s.haze
            && self
                .verts
                .of(LIQUID)
                .chain(self.verts.of(SOLID))
                .chain(self.verts.of(GAS))
                .any(|sec| sec.iter().any(|v| v.hot));
        lap(Pass::Vertices, &mut t, &mut self.pass_ms);

        let r = s.kernel_radius * s.buffer_scale;
        let mut plan = RenderPlan::default();
        for cat in [LIQUID, SOLID, GAS] {
            let acc = &mut self.acc[cat];
            let present = self.verts.count(cat) > 0;
            // A category that has gone still shows while its afterimage fades.
            let fading = (acc.w, acc.h) == (bw, bh) && s.afterimage > 0.0 && acc.any();
            if !present && !fading {
                continue;
            }
            plan.layers[cat] = true;
            acc.resize(bw, bh);
            acc.splat(&self.verts, cat, r, s.afterimage, &self.pool);
        }
        lap(Pass::Splat, &mut t, &mut self.pass_ms);
        for cat in [LIQUID, SOLID, GAS] {
            if plan.layers[cat] {
                self.acc[cat].blur(s.blur_passes, &self.pool);
            }
        }
        lap(Pass::Blur, &mut t, &mut self.pass_ms);

        plan.flow = s.flow && plan.layers[LIQUID];
        plan.haze = s.haze && (plan.layers[LIQUID] || hot);
        if plan.haze {
            self.haze_map(bw, bh, (w as f32 / bw as f32).max(1.0), hot);
        }
        lap(Pass::Haze, &mut t, &mut self.pass_ms);

        self.bg.update(view.wall, view.art, w, h, &self.pool);
        lap(Pass::Background, &mut t, &mut self.pass_ms);

        if (self.taps.2, self.taps.3) != (bw, bh) || self.taps.0.len() != w || self.taps.1.len() != h {
            self.taps = (taps(w, bw, bw as f32 / w as f32), taps(h, bh, bh as f32 / h as f32), bw, bh);
        }
        for c in [LIQUID, SOLID, GAS] {
            if plan.layers[c] {
                self.planes[c].load(&self.acc[c], if c == LIQUID && plan.flow { 6 } else { 4 }, &self.pool);
            }
        }
        let layers: Vec<Layer> = [LIQUID, SOLID, GAS]
            .into_iter()
            .filter(|&c| plan.layers[c])
            .map(|c| Layer { planes: &self.planes[c], cat: c, flow: c == LIQUID && plan.flow })
            .collect();
        let haze = plan.haze.then_some(&self.haze);
        compose(
            &mut self.frame.rgba,
            w,
            &self.bg,
            &layers,
            haze,
            &self.taps.0,
            &self.taps.1,
            &s,
            &self.pool,
            &mut self.row_caches,
        );
        lap(Pass::Compose, &mut t, &mut self.pass_ms);

        let o = s.overlays;
        if o.wall || o.field || o.grid_cell > 0.0 || o.particles || o.temperature {
            overlay::draw(&mut self.frame.rgba, w, h, view, &o);
        }
        lap(Pass::Overlay, &mut t, &mut self.pass_ms);
        self.plan = plan;
        Ok(&self.frame)
    }

    /// The refraction map: behind liquid, the mean flow UV's deviation pushes the background;
    /// near hot particles the heat buffer (blurred and decayed from the last frame, so the
    /// shimmer spreads) adds its gradient.
    fn haze_map(&mut self, bw: usize, bh: usize, out_per_buf: f32, hot: bool) {
        use rayon::prelude::*;
        let n = bw * bh;
        if self.heat.len() != n {
            self.heat.clear();
            self.heat.resize(n, 0.0);
            self.heat_alive = false;
        }
        self.heat_tmp.resize(n, 0.0);
        self.haze.dx.resize(n, 0.0);
        self.haze.dy.resize(n, 0.0);
        let pool = &self.pool;
        // Feedback: blur the last heat, decay it, add this frame's hot particles. Skipped once
        // no heat is left and nothing is hot.
        let heat_on = hot || self.heat_alive;
        if heat_on {
            let heat = &self.heat;
            let alive = pool.install(|| {
                self.heat_tmp
                    .par_chunks_mut(bw)
                    .enumerate()
                    .map(|(y, row)| {
                        let (yu, yd) = (y.saturating_sub(1), (y + 1).min(bh - 1));
                        let mut any = false;
                        for (x, o) in row.iter_mut().enumerate() {
                            let at = |xx: usize, yy: usize| heat[yy * bw + xx];
                            let (xl, xr) = (x.saturating_sub(1), (x + 1).min(bw - 1));
                            *o = (at(xl, y) + at(xr, y) + at(x, yu) + at(x, yd) + 4.0 * at(x, y)) / 8.0 * 0.92;
                            any |= *o > 1e-3;
                        }
                        any
                    })
                    .reduce(|| false, |a, b| a || b)
            });
            std::mem::swap(&mut self.heat, &mut self.heat_tmp);
            self.heat_alive = alive || hot;
            if hot {
                for sec in self.verts.of(LIQUID).chain(self.verts.of(SOLID)).chain(self.verts.of(GAS)) {
                    for v in sec.iter().filter(|v| v.hot) {
                        let (x, y) = (v.x as usize, v.y.max(0.0) as usize);
                        if x < bw && y < bh {
                            // Hot air rises: the heat is put a little above the particle.
                            let y = y.saturating_sub(2);
                            self.heat[y * bw + x] = (self.heat[y * bw + x] + 0.25).min(4.0);
                        }
                    }
                }
            }
        }
        let s = self.settings.haze_strength * out_per_buf.min(4.0) / 4.0;
        let liquid = &self.acc[LIQUID];
        let has_liquid = liquid.w == bw && liquid.h == bh;
        let heat = &self.heat;
        pool.install(|| {
            self.haze.dx.par_chunks_mut(bw).zip(self.haze.dy.par_chunks_mut(bw)).enumerate().for_each(
                |(y, (rx, ry))| {
                    for x in 0..bw {
                        let i = y * bw + x;
                        let (mut dx, mut dy) = (0.0, 0.0);
                        if has_liquid {
                            let p = &liquid.px()[i];
                            let d = p[0];
                            if d > ONE / 2 {
                                let k = 256.0 / 255.0 / d as f32;
                                dx += (p[4] as f32 * k - 0.5) * s;
                                dy += (p[5] as f32 * k - 0.5) * s;
                            }
                        }
                        if heat_on {
                            dx += (heat[y * bw + (x + 1).min(bw - 1)] - heat[y * bw + x.saturating_sub(1)]) * s;
                            dy += (heat[(y + 1).min(bh - 1) * bw + x] - heat[y.saturating_sub(1) * bw + x]) * s;
                        }
                        rx[x] = dx;
                        ry[x] = dy;
                    }
                },
            )
        });
    }
}
