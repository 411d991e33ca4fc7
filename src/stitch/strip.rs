//! Strips along a stroke: a begin part at the start, weighted middles (looping, flipped, never
//! the same twice in a row when the template says so) and an end part at the finish, each
//! joining the one before; every straight segment of the stroke gets a whole number of parts,
//! stretched a little along it to fit its length exactly.

use glam::{Affine2, Vec2};

use super::rng::Rng;
use super::{Layout, MAX_ITEMS, Placed, local};
use crate::template::{Flip, Part, Role, Template, joins_right};

pub(super) fn lay(t: &Template, pts: &[Vec2], scale: f32, rng: &mut Rng, out: &mut Layout) -> Result<(), String> {
    let begins: Vec<usize> = idx(t, Role::Begin);
    let middles: Vec<usize> = idx(t, Role::Middle);
    let ends: Vec<usize> = idx(t, Role::End);
    let segs: Vec<(Vec2, Vec2)> =
        pts.windows(2).map(|w| (w[0], w[1])).filter(|(a, b)| (*b - *a).length() > 1e-3).collect();
    if segs.is_empty() {
        return Err("the stroke has no length".into());
    }
    let total: f32 = segs.iter().map(|(a, b)| (*b - *a).length()).sum();
    let mean_w = t.parts.iter().map(|p| p.bbox.w).sum::<f32>() / t.parts.len() as f32;
    if total / (mean_w * scale) > MAX_ITEMS as f32 {
        return Err(format!("the stroke would need more than {MAX_ITEMS} parts"));
    }
    let mut prev: Option<(usize, Flip)> = None;
    for (k, &(a, b)) in segs.iter().enumerate() {
        let (first, last) = (k == 0, k + 1 == segs.len());
        let len = (b - a).length();
        // Choose the segment's parts, widths in px at the nominal scale.
        let mut seq: Vec<(usize, Flip)> = Vec::new();
        let mut width = 0.0;
        if first && !begins.is_empty() {
            let c = choose(t, &begins, prev, rng, &mut out.seams);
            width += t.parts[c.0].bbox.w * scale;
            seq.push(c);
            prev = Some(c);
        }
        let end_w = if last && !ends.is_empty() {
            ends.iter().map(|&e| t.parts[e].bbox.w).sum::<f32>() / ends.len() as f32 * scale
        } else {
            0.0
        };
        let mid_w = middles.iter().map(|&m| t.parts[m].bbox.w).sum::<f32>() / middles.len() as f32 * scale;
        // Middles until one more would overshoot by more than stopping undershoots; a segment
        // always gets at least one part.
        while seq.len() < MAX_ITEMS {
            let remaining = len - width - end_w;
            if (!seq.is_empty() || end_w > 0.0) && remaining < mid_w * 0.5 {
                break;
            }
            let c = choose(t, &middles, prev, rng, &mut out.seams);
            width += t.parts[c.0].bbox.w * scale;
            seq.push(c);
            prev = Some(c);
        }
        if last && !ends.is_empty() {
            let c = choose(t, &ends, prev, rng, &mut out.seams);
            width += t.parts[c.0].bbox.w * scale;
            seq.push(c);
            prev = Some(c);
        }
        // Stretch along the segment so the parts cover it exactly; across, keep the scale. At an
        // inner corner of the stroke both segments reach past the corner just far enough that
        // the outside of the bend has no wedge-shaped gap: depth × tan(turn / 2).
        let band = &t.parts[0].bbox;
        let depth = (t.baseline - band.y).max(band.y + band.h - t.baseline) * scale;
        let reach = |turn: f32| (depth * (turn * 0.5).tan() + 0.5).min(len * 0.25);
        let ext_a = if first { 0.0 } else { reach(turn_at(&segs, k)) };
        let ext_b = if last { 0.0 } else { reach(turn_at(&segs, k + 1)) };
        let d = (b - a) / len;
        let a = a - d * ext_a;
        let len = len + ext_a + ext_b;
        let along = len / (width / scale);
        let n = d.perp();
        let mut u = 0.0;
        for (pi, f) in seq {
            let p = &t.parts[pi];
            let origin = a + d * (u * along) + n * (-(t.baseline - p.bbox.y) * scale);
            let place = Affine2::from_cols(d * along, n * scale, origin);
            out.items.push(Placed { part: pi, flip: f, transform: place * local(&p.bbox, f) });
            u += p.bbox.w;
        }
    }
    Ok(())
}

/// The turn (radians, 0..π) between segment `k - 1` and segment `k`.
fn turn_at(segs: &[(Vec2, Vec2)], k: usize) -> f32 {
    let d0 = (segs[k - 1].1 - segs[k - 1].0).normalize_or_zero();
    let d1 = (segs[k].1 - segs[k].0).normalize_or_zero();
    d0.dot(d1).clamp(-1.0, 1.0).acos().min(2.6)
}

fn idx(t: &Template, role: Role) -> Vec<usize> {
    t.parts.iter().enumerate().filter(|(_, p)| p.role == role).map(|(i, _)| i).collect()
}

/// A weighted choice among `set` × allowed flips of those that join `prev` (and are not `prev`
/// again where the template or the part forbids it); a seam is counted when nothing joins.
fn choose(t: &Template, set: &[usize], prev: Option<(usize, Flip)>, rng: &mut Rng, seams: &mut usize) -> (usize, Flip) {
    let mut cands: Vec<(usize, Flip, f32)> = Vec::new();
    let fits = |pi: usize, f: Flip| prev.is_none_or(|(q, g)| joins_right(&t.parts[q], g, &t.parts[pi], f));
    for &pi in set {
        let p: &Part = &t.parts[pi];
        for &f in &p.flips {
            if fits(pi, f) {
                cands.push((pi, f, p.weight / p.flips.len() as f32));
            }
        }
    }
    let repeat_ok = |pi: usize| match prev {
        Some((q, _)) if q == pi => t.parts[pi].loops && !t.no_repeat,
        _ => true,
    };
    let fresh: Vec<(usize, Flip, f32)> = cands.iter().copied().filter(|c| repeat_ok(c.0)).collect();
    let pool = if fresh.is_empty() { cands } else { fresh };
    if pool.is_empty() {
        *seams += 1;
        let pi = set[rng.weighted(&set.iter().map(|&i| t.parts[i].weight).collect::<Vec<_>>()).unwrap_or(0)];
        return (pi, Flip::NONE);
    }
    let w: Vec<f32> = pool.iter().map(|c| c.2).collect();
    let k = rng.weighted(&w).unwrap_or(0);
    (pool[k].0, pool[k].1)
}
