//! Errors of the field stage.

use std::path::PathBuf;

use super::Algorithm;

#[derive(Debug, thiserror::Error)]
pub enum FieldError {
    #[error("unknown distance-field algorithm '{0}'; known: {list}", list = Algorithm::names().join(", "))]
    UnknownAlgorithm(String),
    #[error("band must be a finite number > 0 px, got {0}")]
    BadBand(f32),
    #[error("{0} cannot update a region incrementally: {why}", why = .0.why_no_incremental())]
    NoIncremental(Algorithm),
    #[error("incremental update needs a band (a field clamped to ±R px); this engine has none")]
    IncrementalNeedsBand,
    #[error("incremental update before any full compute, or on a {got_w}x{got_h} map after a {w}x{h} one")]
    NoBase { w: usize, h: usize, got_w: usize, got_h: usize },
    #[error("{}: cannot read: {cause}", path.display())]
    Read { path: PathBuf, cause: std::io::Error },
    #[error("{}: cannot write: {cause}", path.display())]
    Write { path: PathBuf, cause: std::io::Error },
    #[error("{}: not a PFM distance field: {message}", path.display())]
    BadPfm { path: PathBuf, message: String },
}
