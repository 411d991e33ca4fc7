//! caldera: a stage editor with an embedded SPU-style particle-fluid simulator.
//!
//! The data flows one way, one module per stage:
//! `template` (SVG parts) → `stitch` (layouts) → `raster` (into the `terrain` wall bitmap, and
//! art) → `field` (signed distance field) → `fluid` → `render` → editor, with stages saved and
//! loaded as Rhai scripts. Each stage takes plain data and returns plain
//! data; the CLI and the editor orchestrate.

pub mod atomic_file;
pub mod capped_read;
pub mod editor;
pub mod field;
pub mod fluid;
pub mod raster;
pub mod render;
pub mod stage;
pub mod stitch;
pub mod template;
pub mod terrain;
#[cfg(test)]
mod test_rng;
