//! Job ③, per particle-index range: the Verlet step (with gravity, drag and the speed limit,
//! time-corrected when the step length changes), terrain contact through the distance field, the
//! particle's new grid key, and the delete flag for particles that left the stage or went bad.
//! Writes only its range of particles.

use glam::Vec2;

use crate::field::DistanceField;
use crate::fluid::grid::GridShape;
use crate::fluid::jobs::pressure::PressureGrid;
use crate::fluid::particles::FLAG_DELETE;
use crate::fluid::settings::WallSettings;
use crate::fluid::terrain_contact;

/// Per-frame constants of the update.
pub(crate) struct StepParams<'a> {
    /// Gravity for this step (px per step per step), already time-corrected.
    pub gravity: Vec2,
    /// `dt / dt_prev`: scales the carried velocity when the step length changes.
    pub time_ratio: f32,
    pub drag: f32,
    pub max_speed: f32,
    pub wall: WallSettings,
    /// Per material: natural radius, gravity scale, damping.
    pub radius: &'a [f32],
    pub gravity_scale: &'a [f32],
    pub damping: &'a [f32],
    /// Contact reach beyond the natural radius (grid coverage).
    pub margin: f32,
    /// PIC share of the pressure kick.
    pub pic: f32,
    /// The stage, px (particles beyond it by more than a pixel are deleted).
    pub width: f32,
    pub height: f32,
}

pub(crate) struct Outputs<'a> {
    pub x: &'a mut [f32],
    pub y: &'a mut [f32],
    pub px: &'a mut [f32],
    pub py: &'a mut [f32],
    pub key: &'a mut [u32],
    pub flags: &'a mut [u8],
}

#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub(crate) fn run(
    field: &DistanceField,
    shape: &GridShape,
    pressure: Option<&PressureGrid>,
    material: &[u8],
    mass: &[f32],
    o: Outputs,
    p: &StepParams,
) -> u32 {
    let n = o.x.len();
    for k in 0..n {
        let mat = material[k] as usize;
        let pos = Vec2::new(o.x[k], o.y[k]);
        let mut v = pos - Vec2::new(o.px[k], o.py[k]);
        if let Some(g) = pressure {
            // The projection's velocity change; lighter materials are moved more (buoyancy).
            let kicked = g.kick(pos.x, pos.y, v, p.pic);
            v += (kicked - v) / mass[mat];
        }
        v *= p.time_ratio;
        v *= 1.0 - p.drag - p.damping[mat];
        v += p.gravity * p.gravity_scale[mat];
        let speed = v.length();
        if speed > p.max_speed {
            v *= p.max_speed / speed;
        }
        let r = p.radius[mat];
        let (np, nv) = terrain_contact::resolve(field, pos, v, r, &p.wall);
        let ok = np.is_finite() && nv.is_finite();
        let outside = np.x < -1.0 || np.y < -1.0 || np.x > p.width + 1.0 || np.y > p.height + 1.0;
        if !ok || outside {
            o.flags[k] |= FLAG_DELETE;
            // Keep the stored state finite even for a particle about to go.
            o.px[k] = o.x[k];
            o.py[k] = o.y[k];
            continue;
        }
        o.x[k] = np.x;
        o.y[k] = np.y;
        o.px[k] = np.x - nv.x;
        o.py[k] = np.y - nv.y;
        o.key[k] = shape.key(np.x, np.y, r + p.margin).0;
    }
    n as u32
}
