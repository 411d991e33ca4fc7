//! Terrain: the wall bitmap (`WallMap`), its PNG form, its terrain materials and the edits that
//! change it (each reporting a dirty rectangle for the field's incremental update). Knows nothing of
//! distance fields, templates or the fluid.

pub mod cave;
mod error;
pub mod material;
mod png_io;
mod rect;
mod wall_map;

pub use error::TerrainError;
pub use png_io::{encode_grey_png, encode_rgba_png};
pub use rect::Rect;
pub use wall_map::{MAX_SIDE, WallMap};
