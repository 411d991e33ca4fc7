//! Distance fields: `WallMap` → `DistanceField`, signed, positive inside walls, in the contract's
//! convention (`±(d - 0.5)`, d the centre-to-centre distance to the nearest pixel of the other
//! class). One file per algorithm; the chamfer family shares one kernel. A `FieldEngine` keeps the
//! scratch buffers (no allocation once warm) and the state for incremental updates, which are
//! bit-identical to a full recompute. This stage reads wall maps only; it never edits them.

mod algorithm;
mod cell;
mod chamfer;
mod chamfer_3_4;
mod chamfer_5_7_11;
mod chamfer_7x7;
mod dead_reckoning;
mod distance_field;
mod dr_wave;
mod dr_wave_avx2;
mod dr_wave_avx512;
mod error;
mod euclid_3x3;
mod euclid_wave_avx512;
mod exact;
mod jfa;
mod manhattan;
mod pfm;
mod scan_avx2;
mod scan_avx512;
mod seed_avx2;
mod seed_avx512;
mod seed_bits;

pub use algorithm::Algorithm;
#[doc(hidden)]
pub use dead_reckoning::Sweeps as DrSweeps;
pub use distance_field::{DistanceField, PICTURE_LEVELS_PER_PX};
pub use error::FieldError;
#[doc(hidden)]
pub use exact::SEARCH_CHUNK_PX as EXACT_SEARCH_CHUNK_PX;
pub use jfa::JfaRun;

use crate::terrain::{Rect, WallMap};
use chamfer::{Mask, Taps};

/// The band the fluid's collision field uses by default, in px.
pub const DEFAULT_BAND: f32 = 16.0;

/// What to compute: an algorithm and an optional band (values clamped to ±band px).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldSettings {
    pub algorithm: Algorithm,
    /// Clamp magnitude in px. `None`: the full field, saturating only where no pixel of the other
    /// class exists. Incremental updates need a band: it is what makes an edit's reach local.
    pub band: Option<f32>,
}

impl FieldSettings {
    pub fn new(algorithm: Algorithm, band: Option<f32>) -> Result<Self, FieldError> {
        if let Some(b) = band
            && (!b.is_finite() || b <= 0.0)
        {
            return Err(FieldError::BadBand(b));
        }
        Ok(FieldSettings { algorithm, band })
    }

    /// The fluid's collision field: exact, banded at [`DEFAULT_BAND`], incrementally updatable.
    pub fn collision() -> Self {
        FieldSettings { algorithm: Algorithm::Exact, band: Some(DEFAULT_BAND) }
    }

    /// The full, unbanded field of `algorithm`.
    pub fn full(algorithm: Algorithm) -> Self {
        FieldSettings { algorithm, band: None }
    }

    fn saturation(&self, w: usize, h: usize) -> f32 {
        self.band.unwrap_or((w + h) as f32)
    }
}

/// `d` (distance to the nearest other-class pixel, px, may be infinite) → the stored value.
#[inline(always)]
pub(crate) fn signed_value(is_wall: bool, d: f32, sat: f32) -> f32 {
    // `(d - 0.5).min(sat)`, NaN included (NaN < sat is false, so NaN gives `sat` as `min` does),
    // written as a compare so that it is one vector min instead of a min and a NaN fix-up.
    let v = d - 0.5;
    let v = if v < sat { v } else { sat };
    if is_wall { v } else { -v }
}

#[derive(Default)]
struct Scratch {
    c16: chamfer::Buffers<u16>,
    c32: chamfer::Buffers<u32>,
    cf: chamfer::Buffers<f32>,
    // The taps of the engine's algorithm (fixed for its lifetime), built on first use.
    t16: Option<Taps<u16>>,
    t32: Option<Taps<u32>>,
    tf: Option<Taps<f32>>,
    /// Euclid 3×3 with a band: the forward pass's values of the last result, for the ring of its
    /// next update (see `chamfer::transform`).
    fwd: Vec<f32>,
    exact: exact::ExactScratch,
    jfa: Option<JfaRun>,
}

/// Computes fields with reused buffers and keeps what an incremental update needs.
pub struct FieldEngine {
    settings: FieldSettings,
    scratch: Scratch,
    dr: dead_reckoning::DrState,
    base: Option<(usize, usize)>,
}

impl FieldEngine {
    pub fn new(settings: FieldSettings) -> Result<Self, FieldError> {
        let settings = FieldSettings::new(settings.algorithm, settings.band)?;
        Ok(FieldEngine { settings, scratch: Scratch::default(), dr: Default::default(), base: None })
    }

    pub fn settings(&self) -> FieldSettings {
        self.settings
    }

    /// A full compute.
    pub fn compute(&mut self, wall: &WallMap) -> DistanceField {
        let mut f = DistanceField::filled(0, 0, 0.0, 0.0);
        self.compute_into(wall, &mut f);
        f
    }

    /// A full compute into an existing field (its buffer is reused).
    pub fn compute_into(&mut self, wall: &WallMap, field: &mut DistanceField) {
        let (w, h) = (wall.width(), wall.height());
        let sat = self.settings.saturation(w, h);
        let band = self.settings.band;
        field.reset(w, h, sat);
        let full = wall.bounds();
        match self.settings.algorithm {
            Algorithm::Jfa | Algorithm::JfaPlus1 | Algorithm::OnePlusJfa => {
                let run = self.scratch.jfa.get_or_insert_with(JfaRun::empty);
                run.restart(wall, self.settings.algorithm, band);
                run.run(usize::MAX);
                run.finish_into(field);
            }
            Algorithm::DeadReckoning => self.dr.compute(wall, band, field.values_mut(), sat),
            Algorithm::Exact => match band {
                Some(b) if exact::reach(b) <= exact::MAX_BANDED_REACH => {
                    exact::banded(wall, full, exact::reach(b), field.values_mut(), sat, &mut self.scratch.exact)
                }
                _ => exact::envelope(wall, field.values_mut(), sat, &mut self.scratch.exact, false),
            },
            _ => self.chamfer_region(wall, full, false, field),
        }
        self.base = Some((w, h));
    }

    /// The full, unbanded [`Algorithm::Exact`] field with Meijster's lower envelope on every row
    /// instead of the row search, whatever this engine's settings: the same bits, in time linear
    /// in the pixels however far apart the walls are, but several times slower on caldera's maps.
    /// For `bench field`'s line on how exact scales; [`FieldEngine::compute_into`] is the one to
    /// use.
    #[doc(hidden)]
    pub fn compute_exact_linear_into(&mut self, wall: &WallMap, field: &mut DistanceField) {
        let (w, h) = (wall.width(), wall.height());
        let sat = FieldSettings::full(Algorithm::Exact).saturation(w, h);
        field.reset(w, h, sat);
        exact::envelope(wall, field.values_mut(), sat, &mut self.scratch.exact, true);
        // Not this engine's own result: an update must not start from it.
        self.base = None;
    }

    /// Runs [`Algorithm::DeadReckoning`]'s full sweeps in the form `how` (where this CPU can;
    /// else row by row), or in the fastest form again with `None`: the same bits either way.
    /// For `bench field`'s line that times the forms against each other.
    #[doc(hidden)]
    pub fn set_dr_sweeps(&mut self, how: Option<DrSweeps>) {
        self.dr.force_sweeps = how;
    }

    /// Refreshes `field` after the cells inside `dirty` changed in `wall`. `field` must be this
    /// engine's last result for the map before the edit. The result is bit-identical to a full
    /// [`FieldEngine::compute`] of the edited map; only pixels the edit can reach are touched.
    /// Returns the rectangle of rewritten values.
    pub fn update_region(
        &mut self,
        wall: &WallMap,
        dirty: Rect,
        field: &mut DistanceField,
    ) -> Result<Rect, FieldError> {
        let (w, h) = (wall.width(), wall.height());
        let algo = self.settings.algorithm;
        if !algo.supports_incremental() {
            return Err(FieldError::NoIncremental(algo));
        }
        let Some(band) = self.settings.band else {
            return Err(FieldError::IncrementalNeedsBand);
        };
        let (bw, bh) = self.base.unwrap_or((0, 0));
        if (bw, bh) != (w, h) || field.width() != w || field.height() != h {
            return Err(FieldError::NoBase { w: bw, h: bh, got_w: w, got_h: h });
        }
        let dirty = dirty.intersect(&wall.bounds());
        if dirty.is_empty() {
            return Ok(Rect::EMPTY);
        }
        let sat = self.settings.saturation(w, h);
        // Every algorithm here reaches at most `reach` px (L∞): a chamfer length is never shorter
        // than the L∞ distance, and the Euclidean one neither.
        let reach = exact::reach(band);
        let touched = dirty.expand(reach, w, h);
        match algo {
            Algorithm::DeadReckoning => {
                if !self.dr.is_for(w, h) {
                    return Err(FieldError::NoBase { w: bw, h: bh, got_w: w, got_h: h });
                }
                Ok(self.dr.update(wall, dirty, field.values_mut(), sat))
            }
            Algorithm::Exact => {
                if reach <= exact::MAX_BANDED_REACH {
                    exact::banded(wall, touched, reach, field.values_mut(), sat, &mut self.scratch.exact);
                } else {
                    // A band this wide reaches most of a stage anyway; recompute in full.
                    exact::envelope(wall, field.values_mut(), sat, &mut self.scratch.exact, false);
                    return Ok(wall.bounds());
                }
                Ok(touched)
            }
            _ => {
                self.chamfer_region(wall, touched, true, field);
                Ok(touched)
            }
        }
    }

    /// Runs the chamfer kernel and writes the values of `out`. A full compute runs it over `out`.
    /// An `update` (`out`: the edit grown by the band's reach) keeps the field outside `out`,
    /// which the edit did not change, and pins a ring of it around `out` (see
    /// [`chamfer::Ring`]), so the kernel's window is `out` and the mask's radius, not the reach
    /// once more.
    fn chamfer_region(&mut self, wall: &WallMap, out: Rect, update: bool, field: &mut DistanceField) {
        let (w, h) = (wall.width(), wall.height());
        let sat = self.settings.saturation(w, h);
        let algo = self.settings.algorithm;
        let mask: &Mask = match algo {
            Algorithm::Manhattan => &manhattan::MASK,
            Algorithm::Chamfer34 => &chamfer_3_4::MASK,
            Algorithm::Chamfer5711 => &chamfer_5_7_11::MASK,
            Algorithm::Chamfer7x7 => &chamfer_7x7::MASK,
            _ => {
                let taps = self.scratch.tf.get_or_insert_with(euclid_3x3::taps);
                // Only a banded field can be updated, so only it keeps the forward plane.
                let fwd = &mut self.scratch.fwd;
                if self.settings.band.is_some() && fwd.len() != w * h {
                    fwd.clear();
                    fwd.resize(w * h, f32::INFINITY);
                }
                let fwd = self.settings.band.map(|_| &mut fwd[..]);
                let window = if update { out.expand(chamfer::radius(taps), w, h) } else { out };
                let ring = chamfer::Ring { inner: out, values: field.values(), width: w, scale: 1.0, sat };
                chamfer::transform(wall, window, taps, &mut self.scratch.cf, update.then_some(&ring), fwd);
                write_region(wall, window, out, &self.scratch.cf, 1.0, sat, field);
                return;
            }
        };
        // u16 cells (saturating) are exact up to 65534 units: enough for any distance inside the
        // map when the map is small, or for any distance inside the band.
        let longest_units = match self.settings.band {
            Some(b) => (b as f64 + 4.0) * mask.horizontal as f64,
            None => (w + h + 4) as f64 * mask.horizontal as f64,
        };
        let scale = mask.scale as f32;
        // The ring's values are read before any of `out` is written (the ring lies outside it).
        let ring = chamfer::Ring { inner: out, values: field.values(), width: w, scale, sat };
        let ring = update.then_some(&ring);
        if longest_units < 65_000.0 {
            let taps = self.scratch.t16.get_or_insert_with(|| Taps::from_mask(mask));
            let window = if update { out.expand(chamfer::radius(taps), w, h) } else { out };
            chamfer::transform(wall, window, taps, &mut self.scratch.c16, ring, None);
            write_region(wall, window, out, &self.scratch.c16, scale, sat, field);
        } else {
            let taps = self.scratch.t32.get_or_insert_with(|| Taps::from_mask(mask));
            let window = if update { out.expand(chamfer::radius(taps), w, h) } else { out };
            chamfer::transform(wall, window, taps, &mut self.scratch.c32, ring, None);
            write_region(wall, window, out, &self.scratch.c32, scale, sat, field);
        }
    }
}

/// Converts kernel cells of `window` to field values for the pixels of `out`.
fn write_region<C: cell::Cell>(
    wall: &WallMap,
    window: Rect,
    out: Rect,
    b: &chamfer::Buffers<C>,
    scale: f32,
    sat: f32,
    field: &mut DistanceField,
) {
    let w = wall.width();
    let inv = 1.0 / scale;
    // "No path" needs no test of its own when it converts to at least the saturation, which the
    // choice of cell type guarantees (u16 only when every distance in reach fits far below it).
    assert!(C::INF.as_f32() * inv - 0.5 >= sat, "no path saturates");
    let values = field.values_mut();
    for y in out.y0..out.y1 {
        let class = &wall.row(y)[out.x0..out.x1];
        let cells = &b.row(y - window.y0, window.width())[out.x0 - window.x0..out.x1 - window.x0];
        let out = &mut values[y * w + out.x0..y * w + out.x1];
        // A unit scale (Manhattan, Euclid 3×3) multiplies by one, which gives back the same
        // bits: the loop without the multiply.
        if inv == 1.0 {
            convert_row::<C, true>(cells, class, out, inv, sat)
        } else {
            convert_row::<C, false>(cells, class, out, inv, sat)
        }
    }
}

#[multiversion::multiversion(targets = "simd")]
fn convert_row<C: cell::Cell, const UNIT: bool>(cells: &[C], class: &[u8], out: &mut [f32], inv_scale: f32, sat: f32) {
    for ((o, &c), &k) in out.iter_mut().zip(cells).zip(class) {
        let d = if UNIT { c.as_f32() } else { c.as_f32() * inv_scale };
        *o = signed_value(k != 0, d, sat);
    }
}

/// A full compute with fresh buffers (convenience for one-off use).
pub fn compute(wall: &WallMap, settings: FieldSettings) -> Result<DistanceField, FieldError> {
    Ok(FieldEngine::new(settings)?.compute(wall))
}
