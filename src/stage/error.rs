//! Errors of stages: loading a script (always at `file:line:col`), saving one, and building a
//! world from a stage.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("{file}: cannot read: {source}")]
    Read { file: PathBuf, source: std::io::Error },
    #[error("{file}: cannot write: {source} (the previous file is unchanged)")]
    Write { file: PathBuf, source: std::io::Error },
    #[error("{file}: {size} bytes is more than the {max}-byte limit for a stage script")]
    TooLarge { file: PathBuf, size: u64, max: u64 },
    /// A syntax error, a runtime error, an invalid value or a limit hit, at its place.
    #[error("{file}:{line}:{col}: {message}")]
    Script { file: PathBuf, line: usize, col: usize, message: String },
    /// A script that ran but does not describe a stage.
    #[error("{file}: {message}")]
    Incomplete { file: PathBuf, message: String },
    /// A value that cannot be written (NaN, infinity, out of range): nothing was written.
    #[error("cannot save stage '{stage}': {what}")]
    Unsaveable { stage: String, what: String },
    /// Building the world: a template, material or value the world cannot use.
    #[error("stage '{stage}': {message}")]
    Build { stage: String, message: String },
    #[error(transparent)]
    Template(#[from] crate::template::TemplateError),
}
