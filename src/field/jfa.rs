//! Jump flooding (Rong & Tan 2006): every pixel keeps its nearest other-class pixel found so far;
//! a pass with step k lets each pixel look at the 8 pixels k away and keep the closest offer.
//! Steps N/2, N/4, …, 1 (N the map's size rounded up to a power of two); `jfa+1` adds a step-1
//! pass at the end, `1+jfa` one at the start. Every pixel of a pass is independent, so a pass is
//! spread over rayon's threads by rows; ties go to the first offer in a fixed order, so the result
//! does not depend on the thread count. [`JfaRun`] can stop between passes and go on later, as the
//! talk split 8 passes over two frames.

use rayon::prelude::*;

use super::{Algorithm, DistanceField, signed_value};
use crate::terrain::WallMap;

const NONE: u32 = u32::MAX;

/// A jump-flooding computation that can be run a few passes at a time.
pub struct JfaRun {
    w: usize,
    h: usize,
    cls: Vec<u8>,
    cur: Vec<u32>,
    next: Vec<u32>,
    steps: Vec<usize>,
    done: usize,
    saturation: f32,
}

#[inline(always)]
fn pack(x: usize, y: usize) -> u32 {
    ((y as u32) << 16) | x as u32
}

#[inline(always)]
fn d2(x: usize, y: usize, p: u32) -> u64 {
    if p == NONE {
        return u64::MAX;
    }
    let dx = x as i64 - (p & 0xFFFF) as i64;
    let dy = y as i64 - (p >> 16) as i64;
    (dx * dx + dy * dy) as u64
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
            cur: vec![NONE; w * h],
            next: vec![NONE; w * h],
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
        let (cls, cur) = (&self.cls, &self.cur);
        self.next.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            let offs = [-(k as i64), 0, k as i64];
            for (x, o) in out.iter_mut().enumerate() {
                let i = y * w + x;
                let c = cls[i];
                let mut best = cur[i];
                let mut bd = d2(x, y, best);
                for &dy in &offs {
                    let ny = y as i64 + dy;
                    if ny < 0 || ny >= h as i64 {
                        continue;
                    }
                    for &dx in &offs {
                        let nx = x as i64 + dx;
                        if nx < 0 || nx >= w as i64 || (dx == 0 && dy == 0) {
                            continue;
                        }
                        let n = ny as usize * w + nx as usize;
                        let cand = if cls[n] != c { pack(nx as usize, ny as usize) } else { cur[n] };
                        let cd = d2(x, y, cand);
                        if cd < bd {
                            bd = cd;
                            best = cand;
                        }
                    }
                }
                *o = best;
            }
        });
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
                let dd = d2(x, y, self.cur[i]);
                let d = if dd == u64::MAX { f32::INFINITY } else { (dd as f64).sqrt() as f32 };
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
