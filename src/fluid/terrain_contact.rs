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
    (pos, vel)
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
