//! Particle against terrain, through the distance field: sphere-trace the step so that no
//! particle jumps through a thin wall, then push a touching particle out along the field's normal
//! by its penetration, with friction and restitution. Reads the field; knows nothing of jobs.

use glam::Vec2;

use super::settings::WallSettings;
use crate::field::DistanceField;

/// The longest sub-step taken without the field's promise: a particle starting at contact and
/// moving this far cannot get its centre past the middle of a one-pixel wall, so the push-out
/// below always sends it back the way it came.
const SAFE_STEP: f32 = 0.5;
/// Most sub-steps per move (a move that needs more stops where it is, which is safe).
const MAX_STEPS: usize = 32;

/// Where a particle of radius `r` at `p0` moving by `v` ends up, and with what velocity. The move
/// is cut into sub-steps no longer than the free distance the field promises (scaled down:
/// bilinear interpolation and the half-pixel convention can promise a little more than there is),
/// or [`SAFE_STEP`] near walls; after each, a touching particle is pushed out along the normal and
/// the wall-ward part of its velocity and of the rest of the move is taken away, so it slides.
#[inline(always)]
pub(crate) fn resolve(field: &DistanceField, p0: Vec2, v: Vec2, r: f32, wall: &WallSettings) -> (Vec2, Vec2) {
    let free0 = free_space(field, p0, r);
    if moves_freely(v, free0) {
        return (p0 + v, v);
    }
    traced(field, p0, v, r, wall, free0)
}

/// The free distance the field promises a particle of radius `r` at `p`.
#[inline(always)]
pub(crate) fn free_space(field: &DistanceField, p: Vec2, r: f32) -> f32 {
    -field.sample(p) - r
}

/// [`free_space`] by [`DistanceField::sample_unchecked`], for the update's lane loops.
///
/// # Safety
/// The field is not empty.
#[inline(always)]
pub(crate) unsafe fn free_space_unchecked(field: &DistanceField, p: Vec2, r: f32) -> f32 {
    // SAFETY: the caller's promise.
    -unsafe { field.sample_unchecked(p) } - r
}

/// Whether a move by `v` with `free` px of free space needs no tracing: far enough from every
/// wall, it is just `p0 + v` (the common case, one sample, which the update job takes for a
/// whole run of particles at once).
#[inline(always)]
pub(crate) fn moves_freely(v: Vec2, free: f32) -> bool {
    v.length_squared() < free * free * 0.49 && free > 0.0
}

/// The traced move of [`resolve`], for particles near a wall (`free0` from [`free_space`]).
#[inline(never)]
pub(crate) fn traced(
    field: &DistanceField,
    p0: Vec2,
    v: Vec2,
    r: f32,
    wall: &WallSettings,
    free0: f32,
) -> (Vec2, Vec2) {
    let mut pos = p0;
    let mut vel = v;
    let mut rest = v;
    let mut free = free0;
    for _ in 0..MAX_STEPS {
        let l = rest.length();
        if l <= 1e-6 {
            break;
        }
        let step = l.min((free * 0.7).max(0.0) + SAFE_STEP);
        let dir = rest / l;
        pos += dir * step;
        rest -= dir * step;
        let depth = field.sample(pos) + r;
        if depth > 0.0 {
            let Some(n) = field.normal(pos) else {
                return (rescue(field, pos, r), Vec2::ZERO);
            };
            pos -= n * depth;
            let vn = vel.dot(n);
            if vn > 0.0 {
                vel -= n * (vn * (1.0 + wall.restitution));
            }
            let vt = vel - n * vel.dot(n);
            vel -= vt * wall.friction;
            let rn = rest.dot(n);
            if rn > 0.0 {
                rest -= n * rn;
            }
        }
        free = -field.sample(pos) - r;
    }
    if free < -r {
        // The centre ended inside a wall: the normal's one push misled it, as in a pocket or a
        // crack narrower than a pixel, where the four taps a pixel apart straddle the feature.
        return (step_out(field, pos, r), Vec2::ZERO);
    }
    (pos, vel)
}

/// Where a particle whose centre is inside a wall should go (the nearest place outside), or
/// `None` when its centre is outside: for particles the terrain changed under (a baked pixel).
#[inline]
pub(crate) fn out_of_walls(field: &DistanceField, p: Vec2, r: f32) -> Option<Vec2> {
    (field.sample(p) > 0.0).then(|| step_out(field, p, r))
}

/// Rings searched by [`step_out`], in px: as far as a centre can get inside a wall through one
/// misled push-out of a traced move, which moves it at most a pixel or so.
const OUT_RINGS: [f32; 4] = [0.5, 1.0, 1.5, 2.0];

/// The nearest place outside the walls for a centre left inside one: on the smallest ring
/// around `p` that reaches free space, the point deepest in it. The field's normal cannot be
/// trusted there (that is why the centre is inside), so this looks instead of following it.
#[cold]
fn step_out(field: &DistanceField, p: Vec2, r: f32) -> Vec2 {
    for dist in OUT_RINGS {
        let mut best: Option<(f32, Vec2)> = None;
        for k in 0..16 {
            let a = k as f32 * (std::f32::consts::TAU / 16.0);
            let q = p + Vec2::new(a.cos(), a.sin()) * dist;
            let s = field.sample(q);
            if s <= 0.0 && best.is_none_or(|(b, _)| s < b) {
                best = Some((s, q));
            }
        }
        if let Some((_, q)) = best {
            return q;
        }
    }
    rescue(field, p, r)
}

/// Moves a particle by `shift` without giving it velocity (a position correction), stopping at
/// the walls the same way a move does: a shift never carries a particle through a wall.
#[inline]
pub(crate) fn shift(field: &DistanceField, p0: Vec2, shift: Vec2, r: f32) -> Vec2 {
    let still = WallSettings { friction: 0.0, restitution: 0.0 };
    resolve(field, p0, shift, r, &still).0
}

/// A particle inside a region where the field is flat (deeper in rock than the field's band, or
/// a ridge): look around for the lowest value and move that way by as much as it promises.
fn rescue(field: &DistanceField, p: Vec2, r: f32) -> Vec2 {
    let here = field.sample(p);
    let mut best = (here, p);
    for k in 0..16 {
        let a = k as f32 * (std::f32::consts::TAU / 16.0);
        let dir = Vec2::new(a.cos(), a.sin());
        for dist in [2.0f32, 8.0, field.saturation().max(1.0) * 2.0] {
            let q = p + dir * dist;
            let s = field.sample(q);
            if s < best.0 {
                best = (s, q);
            }
        }
    }
    if best.0 < here { best.1 } else { p + Vec2::new(0.0, -r) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{FieldEngine, FieldSettings};
    use crate::terrain::{WallMap, material};

    /// Pixels 114..130 x 238..252 of a magma-water run's wall at frame 4,000 (baked rock): a
    /// one-pixel hole at (122, 244) beside a one-pixel rock tooth at (121, 244), narrower than
    /// the four taps of the normal, where a water particle jumped into the rock and back.
    const POCKET: [&str; 14] = [
        "0000001101000000",
        "0000000011110000",
        "0000000001000000",
        "0000000011110000",
        "0000000111111000",
        "0000001111111000",
        "0000000101111101",
        "0000011111111110",
        "0001011111111111",
        "0000111111111111",
        "0000001111111110",
        "0000000011111100",
        "0000000000100010",
        "1110100111001101",
    ];

    fn pocket_field() -> DistanceField {
        let mut wall = WallMap::new(256, 256).unwrap();
        for (k, row) in POCKET.iter().enumerate() {
            for (c, ch) in row.chars().enumerate() {
                if ch == '1' {
                    wall.set(114 + c, 238 + k, material::ROCK);
                }
            }
        }
        FieldEngine::new(FieldSettings::collision()).unwrap().compute(&wall)
    }

    #[test]
    fn a_move_in_a_crack_never_ends_with_the_centre_inside_the_rock() {
        // Every start a twentieth of a pixel apart around the pocket whose centre is outside,
        // every move of up to 1.5 px in 16 directions, a water particle's radius: the end's
        // centre is outside (sample <= 0, no tolerance: the step-out only accepts such points).
        let field = pocket_field();
        let (r, wall) = (0.5, WallSettings::default());
        let mut moves = 0;
        for j in 0..100 {
            for i in 0..140 {
                let p0 = Vec2::new(117.0 + i as f32 * 0.05, 241.0 + j as f32 * 0.05);
                if field.sample(p0) > 0.0 {
                    continue;
                }
                for k in 0..16 {
                    let a = k as f32 * (std::f32::consts::TAU / 16.0);
                    for len in [0.3f32, 0.7, 1.0, 1.5] {
                        let v = Vec2::new(a.cos(), a.sin()) * len;
                        let (p, nv) = resolve(&field, p0, v, r, &wall);
                        assert!(field.sample(p) <= 0.0, "{p0} by {v} ends at {p}, {} inside", field.sample(p));
                        assert!(p.is_finite() && nv.is_finite());
                        moves += 1;
                    }
                }
            }
        }
        assert!(moves > 10_000, "the sweep covers the pocket ({moves} moves)");
    }

    #[test]
    fn a_centre_outside_stays_and_one_inside_goes_to_the_nearest_free_place() {
        let field = pocket_field();
        assert_eq!(out_of_walls(&field, Vec2::new(118.0, 242.0), 0.5), None);
        // In the tooth at (121, 244): out to the hole or the free pixel beside it, not further.
        let p = Vec2::new(121.5, 244.3);
        assert!(field.sample(p) > 0.0);
        let q = out_of_walls(&field, p, 0.5).unwrap();
        assert!(field.sample(q) <= 0.0 && q.distance(p) <= 1.0, "{q}");
    }
}
