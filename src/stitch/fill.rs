//! Fills over a region: a grid of tiles over the region's bounding box, each chosen (weighted,
//! flipped as allowed, not the same as its left neighbour when the template says so) among the
//! tiles whose left and top edges join the neighbours already laid; the rasteriser clips the
//! result to the region.

use glam::{Affine2, Vec2};

use super::rng::Rng;
use super::{Layout, MAX_ITEMS, Placed, local};
use crate::template::{Flip, Template, joins_below, joins_right};

pub(super) fn lay(t: &Template, pts: &[Vec2], scale: f32, rng: &mut Rng, out: &mut Layout) -> Result<(), String> {
    let (lo, hi) = pts
        .iter()
        .fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (tw, th) = (t.parts[0].bbox.w * scale, t.parts[0].bbox.h * scale);
    let cols = ((hi.x - lo.x) / tw).ceil().max(1.0) as usize;
    let rows = ((hi.y - lo.y) / th).ceil().max(1.0) as usize;
    if cols.saturating_mul(rows) > MAX_ITEMS {
        return Err(format!("the region needs {cols} × {rows} tiles, more than {MAX_ITEMS}"));
    }
    let mut grid: Vec<(usize, Flip)> = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        for c in 0..cols {
            let left = (c > 0).then(|| grid[r * cols + c - 1]);
            let up = (r > 0).then(|| grid[(r - 1) * cols + c]);
            let mut cands: Vec<(usize, Flip, f32)> = Vec::new();
            for (pi, p) in t.parts.iter().enumerate() {
                for &f in &p.flips {
                    let ok_left = left.is_none_or(|(q, g)| joins_right(&t.parts[q], g, p, f));
                    let ok_up = up.is_none_or(|(q, g)| joins_below(&t.parts[q], g, p, f));
                    if ok_left && ok_up {
                        cands.push((pi, f, p.weight / p.flips.len() as f32));
                    }
                }
            }
            if t.no_repeat
                && let Some((q, _)) = left
            {
                let fresh: Vec<_> = cands.iter().copied().filter(|c| c.0 != q).collect();
                if !fresh.is_empty() {
                    cands = fresh;
                }
            }
            let pick = if cands.is_empty() {
                out.seams += 1;
                (0, Flip::NONE)
            } else {
                let w: Vec<f32> = cands.iter().map(|c| c.2).collect();
                let k = rng.weighted(&w).unwrap_or(0);
                (cands[k].0, cands[k].1)
            };
            grid.push(pick);
            let p = &t.parts[pick.0];
            let origin = lo + Vec2::new(c as f32 * tw, r as f32 * th);
            let place = Affine2::from_cols(Vec2::new(scale, 0.0), Vec2::new(0.0, scale), origin);
            out.items.push(Placed { part: pick.0, flip: pick.1, transform: place * local(&p.bbox, pick.1) });
        }
    }
    Ok(())
}
