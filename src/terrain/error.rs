//! Errors of the terrain stage: every one names the file or the value at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TerrainError {
    #[error("{}: cannot read: {cause}", path.display())]
    Read { path: PathBuf, cause: std::io::Error },
    #[error("{}: cannot write: {cause}", path.display())]
    Write { path: PathBuf, cause: std::io::Error },
    #[error("{}: not a readable PNG image: {message}", path.display())]
    Decode { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    BadImage { path: PathBuf, message: String },
    #[error("wall map size {width}x{height} is not allowed: each side must be 1..={max}")]
    Size { width: usize, height: usize, max: usize },
    #[error("cells: expected {expected} bytes for the wall map, got {got}")]
    CellCount { expected: usize, got: usize },
    #[error("{what} must be a finite number, got {value}")]
    NotFinite { what: &'static str, value: f32 },
    #[error("{what} must be >= 0, got {value}")]
    Negative { what: &'static str, value: f32 },
}
