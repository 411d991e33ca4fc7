//! Errors of rendering: impossible sizes and settings.

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    #[error("a frame of {0} × {1} px is refused (1..=4096 per side)")]
    FrameSize(usize, usize),
    #[error("render setting {what}: {why}")]
    Setting { what: &'static str, why: String },
    #[error("the background is {got} bytes; a {w} × {h} RGBA frame needs {want}")]
    Background { got: usize, want: usize, w: usize, h: usize },
    #[error("cannot start the render workers: {0}")]
    Pool(String),
}
