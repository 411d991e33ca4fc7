//! Job ③, per particle-index range: the Verlet step (with gravity, drag and the speed limit,
//! time-corrected when the step length changes), terrain contact through the distance field, the
//! particle's new grid key, and the delete flag for particles that left the stage or went bad.
//! Writes only its range of particles.

use glam::Vec2;

use crate::field::DistanceField;
use crate::fluid::effects::reactions::{self, Rule, chance_draw};
use crate::fluid::grid::GridShape;
use crate::fluid::jobs::pressure::PressureGrid;
use crate::fluid::materials::Transition;
use crate::fluid::particles::{FLAG_DELETE, FLAG_EVENT, FLAG_SPAWN};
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
    pub material: &'a mut [u8],
}

/// The effects side of the update, when the frame plan runs particle effects.
pub(crate) struct Effects<'a> {
    /// Temperatures, when kept (phase changes and temperature rules read them).
    pub temp: Option<&'a mut [f32]>,
    /// What each particle touched this frame (contact rules read it).
    pub touched: Option<&'a [u64]>,
    /// Motion-event strength, written for flagged particles.
    pub strength: Option<&'a mut [f32]>,
    /// The rule whose spawn a flagged particle makes.
    pub spawn_rule: &'a mut [u8],
    pub id: &'a [u32],
}

/// Per-frame constants of the effects path.
pub(crate) struct EffectParams<'a> {
    pub rules: &'a [Rule],
    /// Per material, the active rules it can take part in (see `reactions::rules_by_material`).
    pub rules_of: [u64; 64],
    pub transitions: &'a [(Option<Transition>, Option<Transition>)],
    /// Per material: whether it moves by itself, whether the pressure holds it (liquids), the
    /// chance per step that it fades, whether it gives motion events (liquids).
    pub mobile: &'a [bool],
    pub liquid: &'a [bool],
    pub fade: &'a [f32],
    pub frame: u64,
    /// Motion events: threshold in px per step, or `None` when nobody listens.
    pub motion_threshold: Option<f32>,
    pub reactions: bool,
    /// Which particles no rule or transition can act on (see `reactions::Calm`).
    pub calm: &'a reactions::Calm,
}

/// The projection's velocity change, one component: `v` kicked to `kicked` by the grid, lighter
/// materials moved more (buoyancy).
#[inline(always)]
fn buoyant(v: f32, kicked: f32, mass: f32) -> f32 {
    v + (kicked - v) / mass
}

/// Particles per run of [`Run::take`].
const RUN: usize = 64;

/// A run of particles' velocities and, with a pressure grid, the velocities its kick gives them
/// (before buoyancy): taken first for the whole run, as a short loop of independent grid lookups
/// that vectorises, then used particle by particle.
struct Run {
    vx: [f32; RUN],
    vy: [f32; RUN],
    kx: [f32; RUN],
    ky: [f32; RUN],
}

impl Default for Run {
    fn default() -> Self {
        Run { vx: [0.0; RUN], vy: [0.0; RUN], kx: [0.0; RUN], ky: [0.0; RUN] }
    }
}

/// A run's moves: each particle's new position and free space, whether it moved freely, and
/// what is stored: the previous position and the key (in [`run`], `clear` then says whether the
/// result was usable; in [`run_effects`], `qx`, `qy` first hold the new velocity, and a fate
/// array of its own says what is stored). Local arrays, so that the compiler sees that the lane
/// loops writing them cannot alias the particle arrays they read.
#[derive(Clone)]
struct Moves {
    nx: [f32; RUN],
    ny: [f32; RUN],
    qx: [f32; RUN],
    qy: [f32; RUN],
    free: [f32; RUN],
    key: [u32; RUN],
    clear: [bool; RUN],
    /// Each free move's motion-event strength (see [`effects_one`]).
    change: [f32; RUN],
}

/// A particle's fate in [`run_effects`]: stored (its new position and velocity in [`Moves`]),
/// faded (deleted, state kept as it is) or lost (deleted, its previous position set to its
/// position, so that its state stays finite until it goes).
const STORE: u8 = 0;
const FADED: u8 = 1;
const LOST: u8 = 2;
/// Not yet known: [`effects_one`] decides.
const UNDECIDED: u8 = 3;

/// The salt of a fading particle's draw (see `reactions::chance_draw`).
const FADE_SALT: u32 = 0xFADE;

/// A run's temperatures and touch masks where the stage keeps none.
static NO_TEMPERATURES: [f32; RUN] = [0.0; RUN];
static NO_TOUCHES: [u64; RUN] = [0; RUN];

impl Moves {
    /// Copies what the lanes worked out as stored — position, previous position, key — into the
    /// particles of range `r` (the lanes' first `r.len()`).
    #[inline(always)]
    fn write_back(&self, o: &mut Outputs, r: std::ops::Range<usize>) {
        let m = r.len();
        o.x[r.clone()].copy_from_slice(&self.nx[..m]);
        o.y[r.clone()].copy_from_slice(&self.ny[..m]);
        o.px[r.clone()].copy_from_slice(&self.qx[..m]);
        o.py[r.clone()].copy_from_slice(&self.qy[..m]);
        o.key[r].copy_from_slice(&self.key[..m]);
    }
}

impl Default for Moves {
    fn default() -> Self {
        let f = [0.0; RUN];
        Moves { nx: f, ny: f, qx: f, qy: f, free: f, key: [0; RUN], clear: [false; RUN], change: f }
    }
}

impl Run {
    /// Takes particles `k0..` (at most [`RUN`]); returns how many.
    #[inline(always)]
    fn take(&mut self, o: &Outputs, k0: usize, pressure: Option<&PressureGrid>, pic: f32) -> usize {
        let m = RUN.min(o.x.len() - k0);
        let r = k0..k0 + m;
        let (x, y, px, py) = (&o.x[r.clone()], &o.y[r.clone()], &o.px[r.clone()], &o.py[r]);
        for j in 0..m {
            self.vx[j] = x[j] - px[j];
            self.vy[j] = y[j] - py[j];
        }
        if let Some(g) = pressure {
            g.kick_run((x, y), (&self.vx[..m], &self.vy[..m]), (&mut self.kx[..m], &mut self.ky[..m]), pic);
        }
        m
    }
}

/// The velocity of one mobile particle after its pressure kick: drag, gravity, speed limit.
#[inline(always)]
fn motion(v: Vec2, mat: usize, p: &StepParams) -> Vec2 {
    motion_of(v, p.damping[mat], p.gravity_scale[mat], p)
}

/// [`motion`] with the material's damping and gravity scale given.
#[inline(always)]
fn motion_of(mut v: Vec2, damping: f32, gravity_scale: f32, p: &StepParams) -> Vec2 {
    v *= p.time_ratio;
    v *= 1.0 - p.drag - damping;
    v += p.gravity * gravity_scale;
    // A scale of exactly 1 where the limit does not apply changes no bit, and keeps a loop of
    // these free of branches.
    let l2 = v.length_squared();
    let speed = l2.sqrt();
    let limit = l2 > p.max_speed * p.max_speed && speed > p.max_speed;
    v * if limit { p.max_speed / speed } else { 1.0 }
}

/// A motion event's strength: the change of a particle's velocity from `v` to `nv` beyond
/// gravity's steady pull (impacts, pressure shocks, splashes).
#[inline(always)]
fn motion_change(nv: Vec2, v: Vec2, mat: usize, p: &StepParams) -> f32 {
    motion_change_of(nv, v, p.gravity_scale[mat], p)
}

/// [`motion_change`] with the material's gravity scale given.
#[inline(always)]
fn motion_change_of(nv: Vec2, v: Vec2, gravity_scale: f32, p: &StepParams) -> f32 {
    (nv - v - p.gravity * gravity_scale).length()
}

/// The per-material values the lane loops of [`run_effects`] read, in arrays of one fixed
/// length indexed by a material id masked to it (ids are below 64, so the mask changes nothing):
/// reads with no bounds test from arrays of the function's own, whose extent the compiler
/// knows, so that the lane loops reading them vectorise (with the tables read through the
/// parameters, they ran scalar: the compiler "cannot identify array bounds").
struct LaneTables {
    mass: [f32; 64],
    radius: [f32; 64],
    damping: [f32; 64],
    gravity_scale: [f32; 64],
    /// 1 where the material is a liquid (the pressure holds it), else 0; the same for a
    /// material that moves by itself.
    liquid: [u32; 64],
    mobile: [u32; 64],
    fade: [f32; 64],
    calm: reactions::Calm,
}

impl LaneTables {
    fn new(p: &StepParams, mass: &[f32], e: &EffectParams) -> LaneTables {
        let mut l = LaneTables {
            mass: [1.0; 64],
            radius: [0.0; 64],
            damping: [0.0; 64],
            gravity_scale: [0.0; 64],
            liquid: [0; 64],
            mobile: [0; 64],
            fade: [0.0; 64],
            calm: *e.calm,
        };
        let words = |to: &mut [u32; 64], from: &[bool]| to.iter_mut().zip(from).for_each(|(t, &f)| *t = f.into());
        let floats = |to: &mut [f32; 64], from: &[f32]| to.iter_mut().zip(from).for_each(|(t, &f)| *t = f);
        floats(&mut l.mass, mass);
        floats(&mut l.radius, p.radius);
        floats(&mut l.damping, p.damping);
        floats(&mut l.gravity_scale, p.gravity_scale);
        floats(&mut l.fade, e.fade);
        words(&mut l.liquid, e.liquid);
        words(&mut l.mobile, e.mobile);
        l
    }
}

/// Every particle of a run as if mobile and far from walls, lane by lane (see [`run`]): the
/// kicked velocity after [`motion`] (kept in `qx`, `qy`), the free space, the free move, whether
/// it is free, and its motion-event strength. A function of its own, its output a separate
/// reference argument, so that the compiler knows that what it writes aliases nothing it reads.
#[inline(always)]
fn free_moves(
    mv: &mut Moves,
    run: &Run,
    (mat, x, y): (&[u8], &[f32], &[f32]),
    tables: &LaneTables,
    kicks: bool,
    field: &DistanceField,
    p: &StepParams,
) {
    let m = mat.len();
    let (x, y) = (&x[..m], &y[..m]);
    let (vx, vy, kx, ky) = (&run.vx[..m], &run.vy[..m], &run.kx[..m], &run.ky[..m]);
    // What the unchecked samples below rely on (`cut_tables` asserted it already; this is free).
    assert!(!field.values().is_empty());
    // Three lane loops: the kicked velocities, their motion, then the free space and the moves
    // (as one loop, the compiler ran it one particle at a time).
    for j in 0..m {
        let mt = mat[j] as usize & 63;
        let mass = tables.mass[mt];
        let kick = kicks & (tables.liquid[mt] != 0);
        mv.qx[j] = if kick { buoyant(vx[j], kx[j], mass) } else { vx[j] };
        mv.qy[j] = if kick { buoyant(vy[j], ky[j], mass) } else { vy[j] };
    }
    for j in 0..m {
        let mt = mat[j] as usize & 63;
        let v = Vec2::new(vx[j], vy[j]);
        let gs = tables.gravity_scale[mt];
        let w = motion_of(Vec2::new(mv.qx[j], mv.qy[j]), tables.damping[mt], gs, p);
        (mv.qx[j], mv.qy[j]) = (w.x, w.y);
        mv.change[j] = motion_change_of(w, v, gs, p);
    }
    for j in 0..m {
        let mt = mat[j] as usize & 63;
        let w = Vec2::new(mv.qx[j], mv.qy[j]);
        // SAFETY: the field is not empty (asserted above).
        let free = unsafe { terrain_contact::free_space_unchecked(field, Vec2::new(x[j], y[j]), tables.radius[mt]) };
        (mv.nx[j], mv.ny[j]) = (x[j] + w.x, y[j] + w.y);
        mv.free[j] = free;
        mv.clear[j] = terrain_contact::moves_freely(w, free);
    }
}

/// Whether a move's result can be kept: finite, and not beyond the stage by more than a pixel.
#[inline(always)]
fn usable(np: Vec2, nv: Vec2, p: &StepParams) -> bool {
    let outside = np.x < -1.0 || np.y < -1.0 || np.x > p.width + 1.0 || np.y > p.height + 1.0;
    np.is_finite() && nv.is_finite() && !outside
}

/// The per-material tables cut to one length, asserted not zero, as is the field (`Sim::new`
/// refuses an empty table; fields come from validated maps of at least one pixel): material
/// reads clamped into them (ids are validated, so this changes nothing) then carry no bounds
/// test, which lets the lane loops vectorise.
fn cut_tables<'a>(p: &StepParams<'a>, mass: &'a [f32], field: &DistanceField) -> (StepParams<'a>, &'a [f32]) {
    let tables = p.radius.len().min(p.damping.len()).min(p.gravity_scale.len()).min(mass.len());
    assert!(tables > 0 && !field.values().is_empty());
    let cut = StepParams {
        radius: &p.radius[..tables],
        damping: &p.damping[..tables],
        gravity_scale: &p.gravity_scale[..tables],
        ..*p
    };
    (cut, &mass[..tables])
}

#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub(crate) fn run(
    field: &DistanceField,
    shape: &GridShape,
    pressure: Option<&PressureGrid>,
    mass: &[f32],
    mut o: Outputs,
    p: &StepParams,
) -> u32 {
    let n = o.x.len();
    let mut run = Run::default();
    let mut mv = Moves::default();
    let (p, mass) = &cut_tables(p, mass, field);
    // The tables are cut to one length: one last index for all of them.
    let last = mass.len() - 1;
    for k0 in (0..n).step_by(RUN) {
        let m = run.take(&o, k0, pressure, p.pic);
        let Run { vx, vy, kx, ky } = &mut run;
        let r = k0..k0 + m;
        let mat = &o.material[r.clone()];
        if pressure.is_some() {
            for j in 0..m {
                let w = mass[(mat[j] as usize).min(last)];
                vx[j] = buoyant(vx[j], kx[j], w);
                vy[j] = buoyant(vy[j], ky[j], w);
            }
        }
        // Every particle of the run as if far from walls, lane by lane: the velocity, the free
        // space, the free move.
        let (x, y) = (&o.x[r.clone()], &o.y[r.clone()]);
        for j in 0..m {
            let mt = (mat[j] as usize).min(last);
            let v = motion(Vec2::new(vx[j], vy[j]), mt, p);
            // SAFETY: the field is not empty (asserted by `cut_tables` above).
            let free = unsafe { terrain_contact::free_space_unchecked(field, Vec2::new(x[j], y[j]), p.radius[mt]) };
            (vx[j], vy[j]) = (v.x, v.y);
            (mv.nx[j], mv.ny[j]) = (x[j] + v.x, y[j] + v.y);
            mv.free[j] = free;
            mv.clear[j] = terrain_contact::moves_freely(v, free);
        }
        // The few near a wall: the traced move instead.
        for j in 0..m {
            if !mv.clear[j] {
                let (mt, pos, v) = (mat[j] as usize, Vec2::new(x[j], y[j]), Vec2::new(vx[j], vy[j]));
                let (np, nv) = terrain_contact::traced(field, pos, v, p.radius[mt], &p.wall, mv.free[j]);
                (mv.nx[j], mv.ny[j], vx[j], vy[j]) = (np.x, np.y, nv.x, nv.y);
            }
        }
        // What is stored, lane by lane; an unusable result deletes the particle (its previous
        // position set to its position, so that its state stays finite until it goes).
        let key = &o.key[r.clone()];
        // Eight lanes at a time in AVX2 (the compiler ran this loop one particle at a time),
        // the rest below.
        let from = if multiversion::target::target_cfg_f!(all(target_arch = "x86_64", target_feature = "avx2")) {
            // SAFETY: this version of `run` is compiled for, and so runs only on, CPUs with AVX2.
            unsafe { store_lanes_avx2(&mut mv, (vx, vy), (x, y, key, mat), shape, p) }
        } else {
            0
        };
        for j in from..m {
            let mt = (mat[j] as usize).min(last);
            store_lane(&mut mv, j, (vx[j], vy[j]), (x[j], y[j], key[j], mt), shape, p);
        }
        mv.write_back(&mut o, r.clone());
        for (f, &ok) in o.flags[r].iter_mut().zip(&mv.clear[..m]) {
            *f |= if ok { 0 } else { FLAG_DELETE };
        }
    }
    n as u32
}

/// Lane `j` of [`run`]'s store loop: the new position `mv.nx`, `mv.ny` with velocity (vx, vy)
/// kept if usable, with its previous position and key (`mv.clear` says whether it was), else
/// the old position (x, y) and key (of material `mt`).
#[inline(always)]
fn store_lane(
    mv: &mut Moves,
    j: usize,
    (vx, vy): (f32, f32),
    (x, y, key, mt): (f32, f32, u32, usize),
    shape: &GridShape,
    p: &StepParams,
) {
    let (np, nv) = (Vec2::new(mv.nx[j], mv.ny[j]), Vec2::new(vx, vy));
    let ok = usable(np, nv, p);
    let new_key = shape.key(np.x, np.y, p.radius[mt] + p.margin).0;
    mv.qx[j] = if ok { np.x - nv.x } else { x };
    mv.qy[j] = if ok { np.y - nv.y } else { y };
    mv.nx[j] = if ok { np.x } else { x };
    mv.ny[j] = if ok { np.y } else { y };
    mv.key[j] = if ok { new_key } else { key };
    mv.clear[j] = ok;
}

/// [`run`]'s store loop for the lanes `0..` a multiple of eight below the run's length, in
/// AVX2, with the same operations (so the same bits): [`usable`], [`GridShape::key`] (its max
/// with 0 sends NaN to 0, as `f32::max` does; a cell index only ever sees the floor, so the
/// sign of a zero does not matter) and the selects. Returns where the scalar loop takes over.
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::type_complexity)]
unsafe fn store_lanes_avx2(
    mv: &mut Moves,
    (vx, vy): (&[f32; RUN], &[f32; RUN]),
    (x, y, key, mat): (&[f32], &[f32], &[u32], &[u8]),
    shape: &GridShape,
    p: &StepParams,
) -> usize {
    use std::arch::x86_64::*;
    let m = x.len().min(y.len()).min(key.len()).min(mat.len()).min(RUN);
    let whole = m / 8 * 8;
    let last = p.radius.len() as i32 - 1;
    let s = _mm256_set1_ps;
    let cells = |v: __m256, n: usize| {
        let c =
            _mm256_min_ps(_mm256_max_ps(_mm256_mul_ps(v, s(shape.inv_cell)), _mm256_setzero_ps()), s((n - 1) as f32));
        _mm256_cvttps_epi32(c)
    };
    for j in (0..whole).step_by(8) {
        // SAFETY: j + 8 <= m, within every slice and array read or written.
        unsafe {
            let ld = |a: *const f32| _mm256_loadu_ps(a.add(j));
            let (nx, ny) = (ld(mv.nx.as_ptr()), ld(mv.ny.as_ptr()));
            let (vxj, vyj) = (ld(vx.as_ptr()), ld(vy.as_ptr()));
            let (xj, yj) = (ld(x.as_ptr()), ld(y.as_ptr()));
            let ok = usable_avx2((nx, ny), (vxj, vyj), p);
            let mt = _mm256_min_epi32(
                _mm256_cvtepu8_epi32(_mm_loadl_epi64(mat.as_ptr().add(j).cast())),
                _mm256_set1_epi32(last),
            );
            let reach = _mm256_add_ps(_mm256_i32gather_ps::<4>(p.radius.as_ptr(), mt), s(p.margin));
            let (cx0, cx1) = (cells(_mm256_sub_ps(nx, reach), shape.gw), cells(_mm256_add_ps(nx, reach), shape.gw));
            let (cy0, cy1) = (cells(_mm256_sub_ps(ny, reach), shape.gh), cells(_mm256_add_ps(ny, reach), shape.gh));
            let wide = _mm256_and_si256(_mm256_cmpgt_epi32(cx1, cx0), _mm256_set1_epi32(1 << 28));
            let tall = _mm256_and_si256(_mm256_cmpgt_epi32(cy1, cy0), _mm256_set1_epi32(1 << 29));
            let new_key =
                _mm256_or_si256(_mm256_or_si256(cx0, _mm256_slli_epi32::<14>(cy0)), _mm256_or_si256(wide, tall));
            let st = |a: *mut f32, v: __m256| _mm256_storeu_ps(a.add(j), v);
            st(mv.qx.as_mut_ptr(), _mm256_blendv_ps(xj, _mm256_sub_ps(nx, vxj), ok));
            st(mv.qy.as_mut_ptr(), _mm256_blendv_ps(yj, _mm256_sub_ps(ny, vyj), ok));
            st(mv.nx.as_mut_ptr(), _mm256_blendv_ps(xj, nx, ok));
            st(mv.ny.as_mut_ptr(), _mm256_blendv_ps(yj, ny, ok));
            let old = _mm256_loadu_si256(key.as_ptr().add(j).cast());
            let k = _mm256_blendv_epi8(old, new_key, _mm256_castps_si256(ok));
            _mm256_storeu_si256(mv.key.as_mut_ptr().add(j).cast(), k);
            let bits = _mm256_movemask_ps(ok);
            for (l, c) in mv.clear[j..j + 8].iter_mut().enumerate() {
                *c = (bits >> l) & 1 != 0;
            }
        }
    }
    whole
}

/// [`usable`] for eight lanes: positions `n`, velocities `v`; all ones where usable.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn usable_avx2(
    (nx, ny): (std::arch::x86_64::__m256, std::arch::x86_64::__m256),
    (vx, vy): (std::arch::x86_64::__m256, std::arch::x86_64::__m256),
    p: &StepParams,
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let s = _mm256_set1_ps;
    let abs = _mm256_castsi256_ps(_mm256_set1_epi32(i32::MAX));
    let finite = |v: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(v, abs), s(f32::INFINITY));
    let outside = _mm256_or_ps(
        _mm256_or_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(nx, s(-1.0)), _mm256_cmp_ps::<_CMP_LT_OQ>(ny, s(-1.0))),
        _mm256_or_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(nx, s(p.width + 1.0)),
            _mm256_cmp_ps::<_CMP_GT_OQ>(ny, s(p.height + 1.0)),
        ),
    );
    _mm256_andnot_ps(
        outside,
        _mm256_and_ps(_mm256_and_ps(finite(nx), finite(ny)), _mm256_and_ps(finite(vx), finite(vy))),
    )
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn store_lanes_avx2(
    _: &mut Moves,
    _: (&[f32; RUN], &[f32; RUN]),
    _: (&[f32], &[f32], &[u32], &[u8]),
    _: &GridShape,
    _: &StepParams,
) -> usize {
    unreachable!("AVX2 is only selected on x86_64")
}

/// The update with the plan's particle effects: solids stay put, only liquids take the pressure
/// kick, gases fade, reactions and phase changes convert particles (and flag spawns), and sudden
/// changes of a liquid's motion are flagged as events. Like [`run`], in runs of particles whose
/// kicks are taken first (for every particle of the run; only the mobile liquids' are used).
#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub(crate) fn run_effects(
    field: &DistanceField,
    shape: &GridShape,
    pressure: Option<&PressureGrid>,
    mass: &[f32],
    mut o: Outputs,
    mut fx: Effects,
    p: &StepParams,
    e: &EffectParams,
) -> u32 {
    let n = o.x.len();
    let mut run = Run::default();
    let mut mv = Moves::default();
    // What is stored, apart from `mv`: written in place, its selects became masked stores.
    let mut st = Moves::default();
    let mut fate = [STORE; RUN];
    let (p, mass) = &cut_tables(p, mass, field);
    let tables = LaneTables::new(p, mass, e);
    let avx2 = multiversion::target::target_cfg_f!(all(target_arch = "x86_64", target_feature = "avx2"));
    // No threshold (or nobody to take the strength): no change is above infinity.
    let th = if fx.strength.is_some() { e.motion_threshold.unwrap_or(f32::INFINITY) } else { f32::INFINITY };
    for k0 in (0..n).step_by(RUN) {
        let m = run.take(&o, k0, pressure, p.pic);
        let r = k0..k0 + m;
        let (mat, x, y) = (&o.material[r.clone()], &o.x[r.clone()], &o.y[r.clone()]);
        free_moves(&mut mv, &run, (mat, x, y), &tables, pressure.is_some(), field, p);
        // Zeros where they are not kept (as `effects_one` reads them), so that the lane loop
        // has no branch.
        let temps = fx.temp.as_deref().map_or(&NO_TEMPERATURES[..m], |t| &t[r.clone()]);
        let touches = fx.touched.map_or(&NO_TOUCHES[..m], |t| &t[r.clone()]);
        let lanes = Lanes { mat, temps, touches, ids: &fx.id[r.clone()], x, y };
        first_fates(&mut fate[..m], &mut mv, lanes, &tables, th, p, (e.reactions, e.frame), avx2);
        // Only the lanes left undecided (near a wall, reacting, giving an event) go one by one.
        for j in 0..m {
            if fate[j] == UNDECIDED {
                fate[j] = effects_one(field, &mut o, &mut fx, (p, e), (&run, &mut mv), k0 + j, j);
            }
        }
        // What is stored, from each particle's fate and its material after the reactions.
        // Written out apart from `run`'s store loop, with `run` keeping its result as a bool in
        // `clear`: recording it as a fate there, which one write-back for the two needs, stops
        // the compiler vectorising `run`'s lane loops (0.39 -> 0.65 ms on the dam break).
        let before = Before {
            mat: &o.material[r.clone()],
            x: &o.x[r.clone()],
            y: &o.y[r.clone()],
            px: &o.px[r.clone()],
            py: &o.py[r.clone()],
            key: &o.key[r.clone()],
        };
        stored(&mut st, &mv, &fate[..m], before, &tables, p.margin, shape);
        st.write_back(&mut o, r.clone());
        for (f, &fate) in o.flags[r].iter_mut().zip(&fate[..m]) {
            *f |= if fate == STORE { 0 } else { FLAG_DELETE };
        }
    }
    n as u32
}

/// Particle `k` (lane `j` of its run) of [`run_effects`], from its run's lanes: its fate
/// (returned), and what it stores, into `mv`; reactions, spawns and events straight into the
/// outputs.
#[inline(always)]
fn effects_one(
    field: &DistanceField,
    o: &mut Outputs,
    fx: &mut Effects,
    (p, e): (&StepParams, &EffectParams),
    (run, mv): (&Run, &mut Moves),
    k: usize,
    j: usize,
) -> u8 {
    let mat = o.material[k] as usize;
    let pos = Vec2::new(o.x[k], o.y[k]);
    let id = fx.id[k];
    if e.fade[mat] > 0.0 && chance_draw(id, e.frame, FADE_SALT) < e.fade[mat] {
        return FADED;
    }
    let (np, nv) = if e.mobile[mat] {
        let v = Vec2::new(run.vx[j], run.vy[j]);
        let w = Vec2::new(mv.qx[j], mv.qy[j]);
        let (np, nv) = if mv.clear[j] {
            (Vec2::new(mv.nx[j], mv.ny[j]), w)
        } else {
            terrain_contact::traced(field, pos, w, p.radius[mat], &p.wall, mv.free[j])
        };
        if !usable(np, nv, p) {
            return LOST;
        }
        if let (Some(th), Some(strength)) = (e.motion_threshold, fx.strength.as_deref_mut())
            && e.liquid[mat]
        {
            // A free move's velocity is its motion's, whose change the run's lanes took.
            let change = if mv.clear[j] { mv.change[j] } else { motion_change(nv, v, mat, p) };
            if change > th {
                o.flags[k] |= FLAG_EVENT;
                strength[k] = change;
            }
        }
        (np, nv)
    } else {
        (pos, Vec2::ZERO)
    };
    if e.reactions {
        let temp = fx.temp.as_deref().map_or(0.0, |t| t[k]);
        let touched = fx.touched.map_or(0, |t| t[k]);
        let d = reactions::decide(e.rules, e.rules_of[mat % 64], e.transitions, mat as u8, temp, touched, id, e.frame);
        if let Some(into) = d.into {
            o.material[k] = into;
        }
        if let Some(r) = d.spawn_rule {
            o.flags[k] |= FLAG_SPAWN;
            fx.spawn_rule[k] = r;
        }
    }
    (mv.nx[j], mv.ny[j], mv.qx[j], mv.qy[j]) = (np.x, np.y, nv.x, nv.y);
    STORE
}

/// A run's particle lanes that [`first_fates`] reads.
#[derive(Clone, Copy)]
struct Lanes<'a> {
    mat: &'a [u8],
    temps: &'a [f32],
    touches: &'a [u64],
    ids: &'a [u32],
    x: &'a [f32],
    y: &'a [f32],
}

/// The lanes whose fate needs no rule (most), decided lane by lane, branch-free, as
/// [`effects_one`] would: a fading particle's draw; a mobile particle that moved freely to a
/// usable place with no motion event and nothing to react to (its free move as it stands). The
/// others are left [`UNDECIDED`]; a solid with nothing to react to is settled (its place kept,
/// its velocity zero), as [`effects_one`] would settle it. A function of its own for the
/// reason [`free_moves`] is. Eight lanes at a time in AVX2 where `avx2` says the CPU has it
/// (this loop also ran one particle at a time), the rest here.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn first_fates(
    fate: &mut [u8],
    mv: &mut Moves,
    l: Lanes,
    tables: &LaneTables,
    th: f32,
    p: &StepParams,
    (reactions, frame): (bool, u64),
    avx2: bool,
) {
    let m = fate.len();
    let (mat, temps, touches, ids) = (&l.mat[..m], &l.temps[..m], &l.touches[..m], &l.ids[..m]);
    let (x, y) = (&l.x[..m], &l.y[..m]);
    // SAFETY: `avx2` is set only where the CPU has AVX2 (see `run_effects`).
    let from = if avx2 { unsafe { first_fates_avx2(fate, mv, l, tables, th, p, (reactions, frame)) } } else { 0 };
    for j in from..m {
        let mt = mat[j] as usize & 63;
        let (np, nv) = (Vec2::new(mv.nx[j], mv.ny[j]), Vec2::new(mv.qx[j], mv.qy[j]));
        let (mobile, fade) = (tables.mobile[mt] != 0, tables.fade[mt]);
        let event = (tables.liquid[mt] != 0) & (mv.change[j] > th);
        let calm = !reactions | tables.calm.is_calm(mat[j] as usize, temps[j], touches[j]);
        let faded = (fade > 0.0) & (chance_draw(ids[j], frame, FADE_SALT) < fade);
        let moved = mobile & mv.clear[j] & !event & calm & usable(np, nv, p);
        // A solid with nothing to react to stays where it is, at rest.
        let settled = !mobile & calm;
        fate[j] = if faded {
            FADED
        } else if moved | settled {
            STORE
        } else {
            UNDECIDED
        };
        mv.nx[j] = if settled { x[j] } else { mv.nx[j] };
        mv.ny[j] = if settled { y[j] } else { mv.ny[j] };
        mv.qx[j] = if settled { 0.0 } else { mv.qx[j] };
        mv.qy[j] = if settled { 0.0 } else { mv.qy[j] };
    }
}

/// [`first_fates`] for the lanes `0..` a multiple of eight below the run's length, in AVX2,
/// with the same operations (so the same bits): the table reads as gathers,
/// [`reactions::Calm::is_calm`] with the touch masks in 64-bit lanes, [`chance_draw`]'s hash in
/// 64-bit lanes (its product built from 32-bit ones: AVX2 has no 64-bit multiply) and
/// [`usable`] as [`store_lanes_avx2`] has it; `mv`'s settled lanes written with blends.
/// Returns where the scalar loop takes over. (The compiler ran the loop one particle at a
/// time, with branches, as it did the store loop.)
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn first_fates_avx2(
    fate: &mut [u8],
    mv: &mut Moves,
    l: Lanes,
    tables: &LaneTables,
    th: f32,
    p: &StepParams,
    (reactions, frame): (bool, u64),
) -> usize {
    use std::arch::x86_64::*;
    let m = fate.len().min(l.mat.len()).min(l.temps.len()).min(l.touches.len()).min(l.ids.len());
    let m = m.min(l.x.len()).min(l.y.len()).min(RUN);
    let whole = m / 8 * 8;
    let (touch, open, below, above) = tables.calm.tables();
    let s = _mm256_set1_ps;
    let i = _mm256_set1_epi32;
    let key = reactions::draw_key(frame, FADE_SALT);
    // The low 64 bits of a · b, lane by lane, from 32-bit products.
    let mul64 = |a: __m256i, b: __m256i| {
        let lo = _mm256_mul_epu32(a, b);
        let cross = _mm256_add_epi64(
            _mm256_mul_epu32(_mm256_srli_epi64::<32>(a), b),
            _mm256_mul_epu32(a, _mm256_srli_epi64::<32>(b)),
        );
        _mm256_add_epi64(lo, _mm256_slli_epi64::<32>(cross))
    };
    let [c1, c2] = reactions::DRAW_MULTIPLIERS.map(|c| _mm256_set1_epi64x(c as i64));
    // The low 32 bits of four 64-bit lanes, in the low half.
    let low_words = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    let halves = |lo: __m256i, hi: __m256i| {
        _mm256_permute2x128_si256::<0x20>(
            _mm256_permutevar8x32_epi32(lo, low_words),
            _mm256_permutevar8x32_epi32(hi, low_words),
        )
    };
    for j in (0..whole).step_by(8) {
        // SAFETY: j + 8 <= m, within every slice and array read or written; the gathers'
        // indices are below 64, the tables' length.
        unsafe {
            let ld = |a: *const f32| _mm256_loadu_ps(a.add(j));
            let mat = _mm256_cvtepu8_epi32(_mm_loadl_epi64(l.mat.as_ptr().add(j).cast()));
            let mt = _mm256_and_si256(mat, i(63));
            let gather_u32 = |t: &[u32; 64], ix: __m256i| _mm256_i32gather_epi32::<4>(t.as_ptr().cast(), ix);
            let nonzero = |v: __m256i| _mm256_xor_si256(_mm256_cmpeq_epi32(v, _mm256_setzero_si256()), i(-1));
            let mobile = nonzero(gather_u32(&tables.mobile, mt));
            let liquid = nonzero(gather_u32(&tables.liquid, mt));
            let fade = _mm256_i32gather_ps::<4>(tables.fade.as_ptr(), mt);
            let event = _mm256_and_si256(
                liquid,
                _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(ld(mv.change.as_ptr()), s(th))),
            );
            let calm = if reactions {
                let cm = _mm256_min_epi32(mat, i(63));
                let temp = ld(l.temps.as_ptr());
                let crossed = _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_GT_OQ>(temp, _mm256_i32gather_ps::<4>(above.as_ptr(), cm)),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(temp, _mm256_i32gather_ps::<4>(below.as_ptr(), cm)),
                );
                let untouched = |k: usize, ix: __m128i| {
                    let mask = _mm256_i32gather_epi64::<8>(touch.as_ptr().cast(), ix);
                    let t = _mm256_loadu_si256(l.touches.as_ptr().add(j + 4 * k).cast());
                    _mm256_cmpeq_epi64(_mm256_and_si256(t, mask), _mm256_setzero_si256())
                };
                let quiet =
                    halves(untouched(0, _mm256_castsi256_si128(cm)), untouched(1, _mm256_extracti128_si256::<1>(cm)));
                let below64 = _mm256_cmpgt_epi32(i(64), mat);
                let closed = _mm256_cmpeq_epi32(gather_u32(open, cm), _mm256_setzero_si256());
                _mm256_andnot_si256(
                    _mm256_castps_si256(crossed),
                    _mm256_and_si256(_mm256_and_si256(below64, quiet), closed),
                )
            } else {
                i(-1)
            };
            // `chance_draw(id, frame, FADE_SALT)` in two halves of four 64-bit lanes.
            let draw = |k: usize| {
                let id = _mm256_cvtepu32_epi64(_mm_loadu_si128(l.ids.as_ptr().add(j + 4 * k).cast()));
                let mut h = _mm256_xor_si256(id, _mm256_set1_epi64x(key as i64));
                h = _mm256_xor_si256(h, _mm256_srli_epi64::<33>(h));
                h = mul64(h, c1);
                h = _mm256_xor_si256(h, _mm256_srli_epi64::<33>(h));
                h = mul64(h, c2);
                h = _mm256_xor_si256(h, _mm256_srli_epi64::<33>(h));
                _mm256_srli_epi64::<40>(h)
            };
            // Below 2²⁴: exact as i32 and as f32, as `chance_draw`'s conversion is.
            let r = _mm256_mul_ps(_mm256_cvtepi32_ps(halves(draw(0), draw(1))), s(1.0 / (1u64 << 24) as f32));
            let faded = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GT_OQ>(fade, _mm256_setzero_ps()),
                _mm256_cmp_ps::<_CMP_LT_OQ>(r, fade),
            );
            let (nx, ny, qx, qy) = (ld(mv.nx.as_ptr()), ld(mv.ny.as_ptr()), ld(mv.qx.as_ptr()), ld(mv.qy.as_ptr()));
            let ok = usable_avx2((nx, ny), (qx, qy), p);
            let clear = nonzero(_mm256_cvtepu8_epi32(_mm_loadl_epi64(mv.clear.as_ptr().add(j).cast())));
            let moved = _mm256_and_si256(
                _mm256_and_si256(_mm256_andnot_si256(event, _mm256_and_si256(mobile, clear)), calm),
                _mm256_castps_si256(ok),
            );
            let settled = _mm256_andnot_si256(mobile, calm);
            let kept = _mm256_blendv_epi8(i(UNDECIDED as i32), i(STORE as i32), _mm256_or_si256(moved, settled));
            let f = _mm256_blendv_epi8(kept, i(FADED as i32), _mm256_castps_si256(faded));
            let mut words = [0i32; 8];
            _mm256_storeu_si256(words.as_mut_ptr().cast(), f);
            for (o, &w) in fate[j..j + 8].iter_mut().zip(&words) {
                *o = w as u8;
            }
            let st = _mm256_castsi256_ps(settled);
            let put = |a: *mut f32, v: __m256| _mm256_storeu_ps(a.add(j), v);
            put(mv.nx.as_mut_ptr(), _mm256_blendv_ps(nx, ld(l.x.as_ptr()), st));
            put(mv.ny.as_mut_ptr(), _mm256_blendv_ps(ny, ld(l.y.as_ptr()), st));
            put(mv.qx.as_mut_ptr(), _mm256_andnot_ps(st, qx));
            put(mv.qy.as_mut_ptr(), _mm256_andnot_ps(st, qy));
        }
    }
    whole
}

#[cfg(not(target_arch = "x86_64"))]
#[allow(clippy::too_many_arguments)]
unsafe fn first_fates_avx2(
    _: &mut [u8],
    _: &mut Moves,
    _: Lanes,
    _: &LaneTables,
    _: f32,
    _: &StepParams,
    _: (bool, u64),
) -> usize {
    unreachable!("AVX2 is only selected on x86_64")
}

/// A run's particles before their moves are stored (their material after the reactions).
#[derive(Clone, Copy)]
struct Before<'a> {
    mat: &'a [u8],
    x: &'a [f32],
    y: &'a [f32],
    px: &'a [f32],
    py: &'a [f32],
    key: &'a [u32],
}

/// What [`run_effects`] stores for a run, lane by lane, from each lane's fate and its moves in
/// `mv`, into `st` (new position, previous position, key). A function of its own for the
/// reason [`free_moves`] is.
#[inline(always)]
fn stored(st: &mut Moves, mv: &Moves, fate: &[u8], b: Before, tables: &LaneTables, margin: f32, shape: &GridShape) {
    let m = fate.len();
    let (mat, x, y) = (&b.mat[..m], &b.x[..m], &b.y[..m]);
    let (px, py, key) = (&b.px[..m], &b.py[..m], &b.key[..m]);
    // The keys first, as a loop of their own (in one with the selects, it ran scalar).
    let mut keys = [0u32; RUN];
    for j in 0..m {
        let mt = mat[j] as usize & 63;
        keys[j] = shape.key(mv.nx[j], mv.ny[j], tables.radius[mt] + margin).0;
    }
    for j in 0..m {
        let (store, lost) = (fate[j] == STORE, fate[j] == LOST);
        let (np, nv) = (Vec2::new(mv.nx[j], mv.ny[j]), Vec2::new(mv.qx[j], mv.qy[j]));
        let new_key = keys[j];
        // The previous position: the Verlet pair's when stored, the position when lost (its
        // state kept finite until it goes), as it was when faded.
        let prev = |new: f32, v: f32, pos: f32, old: f32| {
            if store {
                new - v
            } else if lost {
                pos
            } else {
                old
            }
        };
        st.qx[j] = prev(np.x, nv.x, x[j], px[j]);
        st.qy[j] = prev(np.y, nv.y, y[j], py[j]);
        st.nx[j] = if store { np.x } else { x[j] };
        st.ny[j] = if store { np.y } else { y[j] };
        st.key[j] = if store { new_key } else { key[j] };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::settings::WallSettings;

    /// A lane test's value from the random word `r`: one of `specials` one time in `every`,
    /// else uniform in -5..span - 5.
    fn lane_value(r: u32, every: u32, specials: &[f32], span: f32) -> f32 {
        if r.is_multiple_of(every) {
            specials[(r / every) as usize % specials.len()]
        } else {
            (r % 100_000) as f32 / 100_000.0 * span - 5.0
        }
    }

    /// The step constants of the lane tests: a 200 × 120 stage, three materials of `radius`.
    fn lane_params(radius: &[f32; 3]) -> StepParams<'_> {
        StepParams {
            gravity: Vec2::ZERO,
            time_ratio: 1.0,
            drag: 0.0,
            max_speed: 8.0,
            wall: WallSettings::default(),
            radius,
            gravity_scale: &[1.0; 3],
            damping: &[0.0; 3],
            margin: 0.25,
            pic: 0.05,
            width: 200.0,
            height: 120.0,
        }
    }

    /// The AVX2 store lanes give [`store_lane`]'s bits on every lane: random positions inside,
    /// at and beyond the stage and the grid, NaN and infinite positions and velocities, every
    /// material (and ids past the table, which are clamped), so that both outcomes of the
    /// usability test and of the range's width and height occur.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_store_lanes_give_the_scalar_ones() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut next = crate::test_rng::xorshift32(0x51de_0c4a);
        let mut other = crate::test_rng::xorshift32(0x0c4a_51de);
        let radius = [0.5f32, 0.75, 0.3];
        let p = lane_params(&radius);
        let shape = GridShape::new(200, 120, 4.0);
        let specials = [f32::NAN, f32::INFINITY, -f32::INFINITY, -1.0, 201.0, -0.0, 1e30, 3.999_999_8];
        let mut value = |span: f32| lane_value(next(), 11, &specials, span);
        let (mut kept, mut lost) = (0, 0);
        for _ in 0..200 {
            let mut lanes = Moves::default();
            for j in 0..RUN {
                (lanes.nx[j], lanes.ny[j]) = (value(215.0), value(135.0));
            }
            let (mut vx, mut vy) = ([0.0f32; RUN], [0.0f32; RUN]);
            for j in 0..RUN {
                (vx[j], vy[j]) = (value(12.0), value(12.0));
            }
            let x: Vec<f32> = (0..RUN).map(|_| value(200.0)).collect();
            let y: Vec<f32> = (0..RUN).map(|_| value(120.0)).collect();
            let key: Vec<u32> = (0..RUN).map(|_| other()).collect();
            let mat: Vec<u8> = (0..RUN).map(|_| (other() % 4) as u8).collect();
            let mut scalar = Moves::default();
            (scalar.nx, scalar.ny) = (lanes.nx, lanes.ny);
            for j in 0..RUN {
                let mt = (mat[j] as usize).min(radius.len() - 1);
                store_lane(&mut scalar, j, (vx[j], vy[j]), (x[j], y[j], key[j], mt), &shape, &p);
            }
            // SAFETY: checked above that the CPU has AVX2.
            let done = unsafe { store_lanes_avx2(&mut lanes, (&vx, &vy), (&x, &y, &key, &mat), &shape, &p) };
            assert_eq!(done, RUN);
            let bits = |v: &[f32; RUN]| v.map(f32::to_bits);
            assert_eq!(bits(&lanes.qx), bits(&scalar.qx));
            assert_eq!(bits(&lanes.qy), bits(&scalar.qy));
            assert_eq!(bits(&lanes.nx), bits(&scalar.nx));
            assert_eq!(bits(&lanes.ny), bits(&scalar.ny));
            assert_eq!(lanes.key, scalar.key);
            assert_eq!(lanes.clear, scalar.clear);
            kept += scalar.clear.iter().filter(|&&c| c).count();
            lost += scalar.clear.iter().filter(|&&c| !c).count();
        }
        // Both outcomes occur, often.
        assert!(kept > 2000 && lost > 2000, "{kept} kept, {lost} lost");
    }

    /// The AVX2 first fates give [`first_fates`]'s scalar lanes' fates and moves, bit for bit, on
    /// random runs: random tables (mobile, liquid, fading materials; rules' touches, open rules
    /// and transition temperatures), material ids past the tables, NaN and infinite
    /// temperatures, positions and velocities, and runs whose length is not a multiple of eight
    /// (the scalar loop takes the rest). Every fate and settled solids occur, often.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_first_fates_give_the_scalar_ones() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut next = crate::test_rng::xorshift32(0x7a7e_f00d);
        let mut other = crate::test_rng::xorshift32(0xf00d_7a7e);
        let radius = [0.5f32; 3];
        let p = lane_params(&radius);
        let specials = [f32::NAN, f32::INFINITY, -f32::INFINITY, -1.0, 201.0, 121.0, -0.0, 1e30];
        let mut counts = [0usize; 4];
        let mut settled = 0;
        for round in 0..400 {
            let mut value = |span: f32| lane_value(next(), 9, &specials, span);
            let mut t = LaneTables {
                mass: [1.0; 64],
                radius: [0.5; 64],
                damping: [0.0; 64],
                gravity_scale: [1.0; 64],
                liquid: [0; 64],
                mobile: [0; 64],
                fade: [0.0; 64],
                calm: reactions::Calm::from_tables([0; 64], [0; 64], [f32::NEG_INFINITY; 64], [f32::INFINITY; 64]),
            };
            let (mut touch, mut open, mut below, mut above) = ([0u64; 64], [0u32; 64], [0f32; 64], [0f32; 64]);
            for k in 0..64 {
                t.mobile[k] = u32::from(!other().is_multiple_of(3));
                t.liquid[k] = other() % 2;
                t.fade[k] = if other().is_multiple_of(3) { (other() % 1000) as f32 / 1000.0 } else { 0.0 };
                touch[k] = if other().is_multiple_of(2) { 1u64 << (other() % 64) | 1u64 << (other() % 64) } else { 0 };
                open[k] = u32::from(other().is_multiple_of(6));
                below[k] = if other().is_multiple_of(2) { f32::NEG_INFINITY } else { value(40.0) };
                above[k] = if other().is_multiple_of(2) { f32::INFINITY } else { value(200.0) };
            }
            t.calm = reactions::Calm::from_tables(touch, open, below, above);
            let m = RUN - (other() % 12) as usize;
            let mat: Vec<u8> = (0..RUN).map(|_| (other() % 70) as u8).collect();
            let temps: Vec<f32> = (0..RUN).map(|_| value(250.0)).collect();
            let touches: Vec<u64> =
                (0..RUN).map(|_| if other().is_multiple_of(2) { 1u64 << (other() % 64) } else { 0 }).collect();
            let ids: Vec<u32> = (0..RUN).map(|_| other()).collect();
            let x: Vec<f32> = (0..RUN).map(|_| value(200.0)).collect();
            let y: Vec<f32> = (0..RUN).map(|_| value(120.0)).collect();
            let mut mv = Moves::default();
            for j in 0..RUN {
                (mv.nx[j], mv.ny[j], mv.qx[j], mv.qy[j]) = (value(210.0), value(130.0), value(12.0), value(12.0));
                mv.change[j] = value(3.0);
                mv.clear[j] = !other().is_multiple_of(4);
            }
            let th = if round % 5 == 0 { f32::INFINITY } else { 0.5 };
            let (reacts, frame) = (round % 4 != 0, u64::from(other()) * 977);
            let lanes = Lanes {
                mat: &mat[..m],
                temps: &temps[..m],
                touches: &touches[..m],
                ids: &ids[..m],
                x: &x[..m],
                y: &y[..m],
            };
            let (mut scalar, mut vector) = (mv.clone(), mv.clone());
            let (mut f_scalar, mut f_vector) = ([9u8; RUN], [9u8; RUN]);
            first_fates(&mut f_scalar[..m], &mut scalar, lanes, &t, th, &p, (reacts, frame), false);
            first_fates(&mut f_vector[..m], &mut vector, lanes, &t, th, &p, (reacts, frame), true);
            assert_eq!(f_vector, f_scalar, "round {round}");
            let bits = |v: &[f32; RUN]| v.map(f32::to_bits);
            for (a, b) in
                [(&vector.nx, &scalar.nx), (&vector.ny, &scalar.ny), (&vector.qx, &scalar.qx), (&vector.qy, &scalar.qy)]
            {
                assert_eq!(bits(a), bits(b), "round {round}");
            }
            for j in 0..m {
                counts[f_scalar[j] as usize] += 1;
                settled += usize::from(scalar.qx[j].to_bits() == 0 && mv.qx[j].to_bits() != 0);
            }
        }
        let [store, faded, _, undecided] = counts;
        assert!(store > 2000 && faded > 2000 && undecided > 2000 && settled > 500, "{counts:?}, {settled} settled");
    }
}
