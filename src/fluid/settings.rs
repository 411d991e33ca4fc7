//! The simulation settings, with their units and the ranges they are validated against. Times are
//! per frame of 1/60 s unless a name says otherwise; lengths are pixels (world units).

use glam::Vec2;

use super::error::{FluidError, in_range};
pub use super::jobs::pressure::PressureSettings;
use crate::field::FieldSettings;

/// The fixed frame step, in seconds.
pub const FRAME_DT: f32 = 1.0 / 60.0;

/// How the radius bias (the talk's answer to compression at depth) is fed back every step.
///
/// A particle's *compression* is how deeply it sinks into its touching neighbours, measured with
/// the natural radii: the sum over contacts of `max(0, r_i + r_j - d)`, px. The bias `b` (px)
/// virtually inflates the particle: pairs push where their biased discs overlap. Each step the
/// bias moves towards `gain × compression` (clamped to `0..=max`), by the fraction `grow` of the
/// gap when growing and `shrink` when shrinking. A squeezed particle thus takes more room, which
/// keeps the bottom of a pool from packing as tightly as the plain model would. Shrinking is set
/// faster than growing: a particle that is no longer squeezed stops pushing at once (a splash
/// does not keep the pressure it had at the bottom of a pool), and the slow growth keeps the
/// feedback from ringing (inflating does work on the neighbours). `caldera bench fluid` measures
/// what these settings do to a deep pool.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiasSettings {
    /// Bias per px of compression (0 turns the bias off).
    pub gain: f32,
    /// Fraction of the gap closed per step when the bias grows.
    pub grow: f32,
    /// Fraction of the gap closed per step when the bias shrinks.
    pub shrink: f32,
    /// Largest bias, px. It also widens the grid's contact reach.
    pub max: f32,
}

impl Default for BiasSettings {
    fn default() -> Self {
        Self::default_on()
    }
}

impl BiasSettings {
    /// The talk's radius bias, switched on (the defaults are off: the pressure projection holds
    /// pools by itself).
    pub fn default_on() -> Self {
        BiasSettings { gain: 0.05, grow: 0.003, shrink: 0.2, max: 0.3 }
    }

    /// No bias at all: the naive model the talk started from.
    pub fn off() -> Self {
        BiasSettings { gain: 0.0, ..Self::default() }
    }
}

/// Contact with the terrain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSettings {
    /// Fraction of the tangential velocity removed on contact (0 = ice, 1 = glue).
    pub friction: f32,
    /// Fraction of the normal velocity kept, reversed, on contact (0 = no bounce).
    pub restitution: f32,
}

impl Default for WallSettings {
    fn default() -> Self {
        WallSettings { friction: 0.2, restitution: 0.0 }
    }
}

/// Everything the solver reads.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSettings {
    /// Gravity, px/s² (y grows downwards, so +y is down).
    pub gravity: Vec2,
    /// Substeps per frame: each runs the whole job chain with the frame step divided.
    pub substeps: u32,
    /// Worker threads ("SPUs").
    pub workers: usize,
    /// Grid cell side, px. Must hold a particle's whole contact disc across two cells.
    pub cell_size: f32,
    /// The local-store budget each packet's working set must fit, bytes.
    pub packet_budget: usize,
    /// Seed for anything random (spawn jitter of scenes and stages).
    pub seed: u64,
    /// Most particles alive at once.
    pub max_particles: usize,
    /// Velocity impulse per px of (biased) overlap, per step, 0..=1.
    pub stiffness: f32,
    /// Fraction of a touching pair's normal relative velocity removed per step (a dashpot).
    pub pair_damping: f32,
    /// Natural overlap (px) beyond which a pair is also shifted apart by position.
    pub soft_overlap: f32,
    /// Fraction of the overlap beyond `soft_overlap` shifted away per step (the hard core).
    pub hard_core: f32,
    /// Fraction of every particle's velocity lost per frame (air drag), 0..1.
    pub drag: f32,
    /// Speed limit, px per frame.
    pub max_speed: f32,
    pub bias: BiasSettings,
    pub pressure: PressureSettings,
    pub wall: WallSettings,
    /// The collision field (algorithm and band); must support incremental updates.
    pub field: FieldSettings,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            gravity: Vec2::new(0.0, 400.0),
            substeps: 1,
            workers: 5,
            cell_size: 4.0,
            packet_budget: 256 << 10,
            seed: 1,
            max_particles: 1 << 20,
            stiffness: 0.3,
            pair_damping: 0.1,
            soft_overlap: 0.3,
            hard_core: 0.5,
            drag: 0.0005,
            max_speed: 12.0,
            bias: BiasSettings::off(),
            pressure: PressureSettings::default(),
            wall: WallSettings::default(),
            field: FieldSettings::collision(),
        }
    }
}

impl SimSettings {
    /// Validates every setting; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), FluidError> {
        in_range("gravity.x", self.gravity.x, -1e5, 1e5)?;
        in_range("gravity.y", self.gravity.y, -1e5, 1e5)?;
        if self.substeps == 0 || self.substeps > 64 {
            return Err(FluidError::OutOfRange { what: "substeps", value: self.substeps as f64, min: 1.0, max: 64.0 });
        }
        if self.workers == 0 || self.workers > 256 {
            return Err(FluidError::OutOfRange { what: "workers", value: self.workers as f64, min: 1.0, max: 256.0 });
        }
        in_range("cell_size", self.cell_size, 1.0, 256.0)?;
        if self.packet_budget < 4096 || self.packet_budget > 1 << 30 {
            return Err(FluidError::OutOfRange {
                what: "packet_budget",
                value: self.packet_budget as f64,
                min: 4096.0,
                max: (1u64 << 30) as f64,
            });
        }
        if self.max_particles == 0 || self.max_particles > 1 << 24 {
            return Err(FluidError::OutOfRange {
                what: "max_particles",
                value: self.max_particles as f64,
                min: 1.0,
                max: (1u64 << 24) as f64,
            });
        }
        in_range("stiffness", self.stiffness, 0.0, 1.0)?;
        in_range("pair_damping", self.pair_damping, 0.0, 1.0)?;
        in_range("drag", self.drag, 0.0, 1.0)?;
        in_range("max_speed", self.max_speed, 0.1, 64.0)?;
        in_range("bias.gain", self.bias.gain, 0.0, 10.0)?;
        in_range("bias.grow", self.bias.grow, 0.0, 1.0)?;
        in_range("bias.shrink", self.bias.shrink, 0.0, 1.0)?;
        in_range("bias.max", self.bias.max, 0.0, 2.0)?;
        in_range("hard_core", self.hard_core, 0.0, 1.0)?;
        in_range("soft_overlap", self.soft_overlap, 0.0, 1.0)?;
        if self.pressure.iterations > 1000 {
            return Err(FluidError::OutOfRange {
                what: "pressure.iterations",
                value: self.pressure.iterations as f64,
                min: 0.0,
                max: 1000.0,
            });
        }
        in_range("pressure.omega", self.pressure.omega, 0.5, 1.95)?;
        in_range("pressure.density_push", self.pressure.density_push, 0.0, 1.0)?;
        in_range("pressure.fluid_fraction", self.pressure.fluid_fraction, 0.0, 1.0)?;
        in_range("pressure.pic", self.pressure.pic, 0.0, 1.0)?;
        in_range("pressure.cell", self.pressure.cell, 1.0, 64.0)?;
        in_range("pressure.rest_density", self.pressure.rest_density, 0.1, 2.0)?;
        in_range("wall.friction", self.wall.friction, 0.0, 1.0)?;
        in_range("wall.restitution", self.wall.restitution, 0.0, 1.0)?;
        if !self.field.algorithm.supports_incremental() || self.field.band.is_none() {
            return Err(FluidError::BadSetting {
                what: "field",
                why: format!(
                    "the collision field must be banded and incrementally updatable ({} with band {:?} is not)",
                    self.field.algorithm, self.field.band
                ),
            });
        }
        Ok(())
    }

    /// The reach beyond the natural radius that the grid must cover: the bias can inflate a
    /// particle that far (nothing when the bias is off, which keeps straddling entries few).
    pub fn effective_margin(&self) -> f32 {
        if self.bias.gain > 0.0 { self.bias.max } else { 0.0 }
    }

    /// The step of one substep, s.
    pub fn substep_dt(&self) -> f32 {
        FRAME_DT / self.substeps as f32
    }
}
