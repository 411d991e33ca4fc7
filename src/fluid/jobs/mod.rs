//! The jobs of a frame, one file each, run in this order: collide (per cell), gather (per
//! particle), pressure (one worker, on the cells), update (per particle), compact (one worker),
//! grid (per region). Each job function handles one packet and writes only that packet's outputs.

pub(crate) mod collide;
pub(crate) mod compact;
pub(crate) mod gather;
pub(crate) mod grid_build;
pub(crate) mod pressure;
pub(crate) mod update;

/// One entry's output of the collide job: what its cell's pairs gave the particle — a velocity
/// impulse (px per step), a position shift that moves it without changing its velocity (px), and
/// its compression: how deeply it sinks into those neighbours (px, natural radii).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub(crate) struct EntryOut {
    pub fx: f32,
    pub fy: f32,
    pub sx: f32,
    pub sy: f32,
    pub squeeze: f32,
}

/// One entry's effects output of the collide job, when the frame plan asks for them: the heat the
/// cell's contacts brought the particle (in heat units; negative when it lost heat) and the
/// materials it touched there, as bits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct EntryFx {
    pub heat: f32,
    pub touch: u64,
}
