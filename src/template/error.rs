//! Errors of template loading: every one names the template file and, where it can, the part
//! and the line:column in the file.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TemplateError {
    #[error("{file}: cannot read: {source}")]
    Io { file: PathBuf, source: std::io::Error },
    #[error("{file}: {size} bytes is more than the {max}-byte limit for a template")]
    TooLarge { file: PathBuf, size: u64, max: u64 },
    #[error("{file}:{line}:{col}: XML error: {message}")]
    Xml { file: PathBuf, line: u32, col: u32, message: String },
    #[error("{file}:{line}:{col}: {message}")]
    At { file: PathBuf, line: u32, col: u32, message: String },
    #[error("{file}: part '{part}': {message}")]
    Part { file: PathBuf, part: String, message: String },
    #[error("{file}: {message}")]
    Template { file: PathBuf, message: String },
}
