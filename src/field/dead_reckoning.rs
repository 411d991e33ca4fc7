//! Dead reckoning (Grevera 2004): a 3×3 chamfer-style sweep in which every pixel also carries its
//! nearest other-class pixel, and its distance is recomputed from that point (Euclidean), so errors
//! do not accumulate along paths. Inside a band, candidates farther than the band are refused,
//! which keeps changes local.
//!
//! The incremental update re-runs exactly the sweep steps whose inputs changed: it keeps the state
//! after the forward sweep, re-sweeps forward from the edit while anything changes, then backward,
//! so the result is the full sweep's, bit for bit, without assuming anything about the metric.

use super::signed_value;
use crate::terrain::{Rect, WallMap};

const NONE: u32 = u32::MAX;
const S2: f32 = std::f32::consts::SQRT_2;
const FORWARD: [(i32, i32, f32); 4] = [(-1, -1, S2), (0, -1, 1.0), (1, -1, S2), (-1, 0, 1.0)];
const BACKWARD: [(i32, i32, f32); 4] = [(1, 0, 1.0), (-1, 1, S2), (0, 1, 1.0), (1, 1, S2)];

/// The sweep state, kept between updates.
#[derive(Default)]
pub(crate) struct DrState {
    w: usize,
    h: usize,
    cutoff: f32,
    fpt: Vec<u32>,
    fd: Vec<f32>,
    pt: Vec<u32>,
    d: Vec<f32>,
    fwd_changed: Vec<(usize, usize)>,
}

#[inline(always)]
fn pack(x: usize, y: usize) -> u32 {
    ((y as u32) << 16) | x as u32
}

#[inline(always)]
fn dist(x: usize, y: usize, p: u32) -> f32 {
    let dx = x as i64 - (p & 0xFFFF) as i64;
    let dy = y as i64 - (p >> 16) as i64;
    ((dx * dx + dy * dy) as f64).sqrt() as f32
}

impl DrState {
    pub fn is_for(&self, w: usize, h: usize) -> bool {
        self.w == w && self.h == h && self.fpt.len() == w * h
    }

    /// One forward step at (x, y): the best of the four forward neighbours' offers.
    #[inline(always)]
    fn forward_at(&self, cls: &[u8], x: usize, y: usize) -> (u32, f32) {
        let w = self.w;
        let c = cls[y * w + x] != 0;
        let (mut bp, mut bd) = (NONE, f32::INFINITY);
        for &(dx, dy, wt) in &FORWARD {
            let (nx, ny) = (x as i64 + dx as i64, y as i64 + dy as i64);
            if nx < 0 || ny < 0 || nx >= w as i64 {
                continue;
            }
            let (nx, ny) = (nx as usize, ny as usize);
            let n = ny * w + nx;
            let (nd, np) = if (cls[n] != 0) != c { (0.0, pack(nx, ny)) } else { (self.fd[n], self.fpt[n]) };
            if nd + wt < bd {
                let e = dist(x, y, np);
                if e <= self.cutoff {
                    bp = np;
                    bd = e;
                }
            }
        }
        (bp, bd)
    }

    /// One backward step at (x, y), starting from its forward state.
    #[inline(always)]
    fn backward_at(&self, cls: &[u8], x: usize, y: usize) -> (u32, f32) {
        let (w, h) = (self.w, self.h);
        let i = y * w + x;
        let c = cls[i] != 0;
        let (mut bp, mut bd) = (self.fpt[i], self.fd[i]);
        for &(dx, dy, wt) in &BACKWARD {
            let (nx, ny) = (x as i64 + dx as i64, y as i64 + dy as i64);
            if nx < 0 || nx >= w as i64 || ny >= h as i64 {
                continue;
            }
            let (nx, ny) = (nx as usize, ny as usize);
            let n = ny * w + nx;
            let (nd, np) = if (cls[n] != 0) != c { (0.0, pack(nx, ny)) } else { (self.d[n], self.pt[n]) };
            if nd + wt < bd {
                let e = dist(x, y, np);
                if e <= self.cutoff {
                    bp = np;
                    bd = e;
                }
            }
        }
        (bp, bd)
    }

    /// Full compute; leaves the state ready for [`DrState::update`].
    pub fn compute(&mut self, wall: &WallMap, band: Option<f32>, values: &mut [f32], sat: f32) {
        let (w, h) = (wall.width(), wall.height());
        self.w = w;
        self.h = h;
        // A candidate beyond the band (plus a pixel of slack for the sweep's detours) is refused.
        self.cutoff = band.map_or(f32::INFINITY, |r| r + 1.5);
        for v in [&mut self.fpt, &mut self.pt] {
            v.clear();
            v.resize(w * h, NONE);
        }
        for v in [&mut self.fd, &mut self.d] {
            v.clear();
            v.resize(w * h, f32::INFINITY);
        }
        self.fwd_changed.clear();
        self.fwd_changed.resize(h, (0, 0));
        let cls = wall.cells();
        for y in 0..h {
            for x in 0..w {
                let (p, d) = self.forward_at(cls, x, y);
                self.fpt[y * w + x] = p;
                self.fd[y * w + x] = d;
            }
        }
        for y in (0..h).rev() {
            for x in (0..w).rev() {
                let (p, d) = self.backward_at(cls, x, y);
                self.pt[y * w + x] = p;
                self.d[y * w + x] = d;
            }
        }
        for (i, v) in values.iter_mut().enumerate() {
            *v = signed_value(cls[i] != 0, self.d[i], sat);
        }
    }

    /// Re-sweeps after the cells in `dirty` changed; returns the rectangle of rewritten values.
    pub fn update(&mut self, wall: &WallMap, dirty: Rect, values: &mut [f32], sat: f32) -> Rect {
        let (w, h) = (self.w, self.h);
        let cls = wall.cells();
        // A pixel's step reads its own class and its neighbours': one pixel around the edit.
        let seeds = dirty.expand(1, w, h);
        if seeds.is_empty() {
            return Rect::EMPTY;
        }
        let mut out = dirty;
        // Forward: rows from the edit down, while anything changes.
        let mut prev: Option<(usize, usize)> = None;
        let mut y = seeds.y0;
        while y < h {
            let (mut lo, mut hi) = (usize::MAX, 0);
            if y < seeds.y1 {
                lo = seeds.x0;
                hi = seeds.x1;
            }
            if let Some((a, b)) = prev {
                lo = lo.min(a.saturating_sub(1));
                hi = hi.max((b + 1).min(w));
            }
            let mut changed: Option<(usize, usize)> = None;
            let mut x = lo;
            let mut end = hi;
            while x < end {
                let i = y * w + x;
                let (p, d) = self.forward_at(cls, x, y);
                if p != self.fpt[i] || d.to_bits() != self.fd[i].to_bits() {
                    self.fpt[i] = p;
                    self.fd[i] = d;
                    changed = Some(changed.map_or((x, x + 1), |(a, _)| (a, x + 1)));
                    end = end.max((x + 2).min(w));
                }
                x += 1;
            }
            self.fwd_changed[y] = changed.unwrap_or((0, 0));
            prev = changed;
            y += 1;
            if y >= seeds.y1 && prev.is_none() {
                break;
            }
        }
        let fwd_end = y;
        // Backward: from the lowest row touched, up, while anything changes.
        let mut below: Option<(usize, usize)> = None;
        for y in (0..fwd_end.max(seeds.y1)).rev() {
            let (mut lo, mut hi) = (usize::MAX, 0);
            if y >= seeds.y0 && y < fwd_end {
                let (a, b) = self.fwd_changed[y];
                if a < b {
                    lo = a;
                    hi = b;
                }
            }
            if y >= seeds.y0 && y < seeds.y1 {
                lo = lo.min(seeds.x0);
                hi = hi.max(seeds.x1);
            }
            if let Some((a, b)) = below {
                lo = lo.min(a.saturating_sub(1));
                hi = hi.max((b + 1).min(w));
            }
            if lo >= hi {
                below = None;
                if y < seeds.y0 {
                    break;
                }
                continue;
            }
            let mut changed: Option<(usize, usize)> = None;
            let mut x = hi;
            let mut start = lo;
            while x > start {
                x -= 1;
                let i = y * w + x;
                let (p, d) = self.backward_at(cls, x, y);
                if p != self.pt[i] || d.to_bits() != self.d[i].to_bits() {
                    self.pt[i] = p;
                    self.d[i] = d;
                    changed = Some(changed.map_or((x, x + 1), |(_, b)| (x, b)));
                    out.include(x, y);
                    start = start.min(x.saturating_sub(1));
                }
            }
            below = changed;
            if y < seeds.y0 && below.is_none() {
                break;
            }
        }
        for y in out.y0..out.y1 {
            for x in out.x0..out.x1 {
                let i = y * w + x;
                values[i] = signed_value(cls[i] != 0, self.d[i], sat);
            }
        }
        out
    }
}
