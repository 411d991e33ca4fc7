//! Jump flooding (Rong & Tan 2006): every pixel keeps its nearest other-class pixel found so far;
//! a pass with step k lets each pixel look at the 8 pixels k away and keep the closest offer.
//! Steps N/2, N/4, …, 1 (N the map's size rounded up to a power of two); `jfa+1` adds a step-1
//! pass at the end, `1+jfa` one at the start. Every pixel of a pass is independent, so a pass is
//! spread over rayon's threads by rows; ties go to the first offer in a fixed order, so the result
//! does not depend on the thread count. [`JfaRun`] can stop between passes and go on later, as the
//! talk split 8 passes over two frames.

use multiversion::multiversion;
use rayon::prelude::*;

use super::{Algorithm, DistanceField, signed_value};
use crate::terrain::WallMap;

/// "No point yet": far enough that any real point is closer, near enough that squared distances
/// stay inside i32 for maps up to `MAX_SIDE` (8192): (8191 + 16384)² · 2 < 2³¹.
const NONE: i32 = -16384;

/// A jump-flooding computation that can be run a few passes at a time. Points are kept as two
/// i32 planes (x and y), so that a pass is vectorised across each row.
pub struct JfaRun {
    w: usize,
    h: usize,
    cls: Vec<u8>,
    cur: (Vec<i32>, Vec<i32>),
    next: (Vec<i32>, Vec<i32>),
    steps: Vec<usize>,
    done: usize,
    saturation: f32,
}

impl JfaRun {
    /// Prepares a run of `variant` (one of the three JFA algorithms) on `wall`.
    pub fn new(wall: &WallMap, variant: Algorithm, band: Option<f32>) -> JfaRun {
        let (w, h) = (wall.width(), wall.height());
        let n = w.max(h).next_power_of_two();
        let mut steps = Vec::new();
        if variant == Algorithm::OnePlusJfa {
            steps.push(1);
        }
        let mut k = n / 2;
        while k >= 1 {
            steps.push(k);
            k /= 2;
        }
        if steps.is_empty() {
            steps.push(1);
        }
        if variant == Algorithm::JfaPlus1 {
            steps.push(1);
        }
        JfaRun {
            w,
            h,
            cls: wall.cells().iter().map(|&c| (c != 0) as u8).collect(),
            cur: (vec![NONE; w * h], vec![NONE; w * h]),
            next: (vec![NONE; w * h], vec![NONE; w * h]),
            steps,
            done: 0,
            saturation: band.unwrap_or((w + h) as f32),
        }
    }

    /// Total number of passes of this run.
    pub fn passes(&self) -> usize {
        self.steps.len()
    }

    /// Passes already run.
    pub fn passes_done(&self) -> usize {
        self.done
    }

    pub fn is_done(&self) -> bool {
        self.done == self.steps.len()
    }

    /// Runs up to `max` more passes; returns whether the run is complete.
    pub fn run(&mut self, max: usize) -> bool {
        let end = self.done.saturating_add(max).min(self.steps.len());
        while self.done < end {
            let k = self.steps[self.done];
            self.pass(k);
            self.done += 1;
        }
        self.is_done()
    }

    fn pass(&mut self, k: usize) {
        let (w, h) = (self.w, self.h);
        let (cls, cx, cy) = (&self.cls, &self.cur.0, &self.cur.1);
        let (nx, ny) = (&mut self.next.0, &mut self.next.1);
        nx.par_chunks_mut(w)
            .zip(ny.par_chunks_mut(w))
            .enumerate()
            .for_each_init(|| vec![0i32; w], |best, (y, (ox, oy))| pass_row(cls, cx, cy, w, h, y, k, ox, oy, best));
        std::mem::swap(&mut self.cur, &mut self.next);
    }

    /// Writes the field from the current state (complete or not) into `field`.
    pub fn finish_into(&self, field: &mut DistanceField) {
        field.reset(self.w, self.h, self.saturation);
        let sat = self.saturation;
        let w = self.w;
        field.values_mut().par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                let i = y * w + x;
                let (px, py) = (self.cur.0[i], self.cur.1[i]);
                let d = if px == NONE {
                    f32::INFINITY
                } else {
                    let (dx, dy) = ((px - x as i32) as i64, (py - y as i32) as i64);
                    ((dx * dx + dy * dy) as f64).sqrt() as f32
                };
                *v = signed_value(self.cls[i] != 0, d, sat);
            }
        });
    }

    pub fn finish(&self) -> DistanceField {
        let mut f = DistanceField::filled(self.w, self.h, self.saturation, 0.0);
        self.finish_into(&mut f);
        f
    }
}

/// One row of a pass with step `k`: start from the pixel's own point, then take each of the 8
/// offers in a fixed order, keeping the first strictly closest. The offer of a neighbour of the
/// other class is the neighbour itself; of one of the same class, its point.
#[allow(clippy::too_many_arguments)]
#[multiversion(targets = "simd")]
fn pass_row(
    cls: &[u8],
    cx: &[i32],
    cy: &[i32],
    w: usize,
    h: usize,
    y: usize,
    k: usize,
    ox: &mut [i32],
    oy: &mut [i32],
    best: &mut [i32],
) {
    let row = y * w;
    let yi = y as i32;
    ox.copy_from_slice(&cx[row..row + w]);
    oy.copy_from_slice(&cy[row..row + w]);
    for ((b, &px), (x, &py)) in best.iter_mut().zip(ox.iter()).zip(oy.iter().enumerate()) {
        let (dx, dy) = (px - x as i32, py - yi);
        *b = dx * dx + dy * dy;
    }
    let own = &cls[row..row + w];
    let k = k as i64;
    for dyo in [-k, 0, k] {
        let ny = y as i64 + dyo;
        if ny < 0 || ny >= h as i64 {
            continue;
        }
        let nrow = ny as usize * w;
        for dxo in [-k, 0, k] {
            if dxo == 0 && dyo == 0 {
                continue;
            }
            // Pixels x whose neighbour x + dxo is inside the row.
            let lo = (-dxo).clamp(0, w as i64) as usize;
            let hi = (w as i64 - dxo).clamp(0, w as i64) as usize;
            if lo >= hi {
                continue;
            }
            let n0 = (lo as i64 + dxo) as usize + nrow;
            let len = hi - lo;
            let (ncls, nx, nyv) = (&cls[n0..n0 + len], &cx[n0..n0 + len], &cy[n0..n0 + len]);
            let nyi = ny as i32;
            let dxi = dxo as i32;
            let (b, o_x, o_y, me) = (&mut best[lo..hi], &mut ox[lo..hi], &mut oy[lo..hi], &own[lo..hi]);
            for i in 0..len {
                let x = (lo + i) as i32;
                let other = ncls[i] != me[i];
                let qx = if other { x + dxi } else { nx[i] };
                let qy = if other { nyi } else { nyv[i] };
                let (ddx, ddy) = (qx - x, qy - yi);
                let d2 = ddx * ddx + ddy * ddy;
                let better = d2 < b[i];
                b[i] = if better { d2 } else { b[i] };
                o_x[i] = if better { qx } else { o_x[i] };
                o_y[i] = if better { qy } else { o_y[i] };
            }
        }
    }
}
