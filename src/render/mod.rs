//! Rendering: particles and terrain → frames (RGBA8). The talk's metaball pipeline
//! (`renderer`: a shared vertex array in sectors, per-category buffers splatted in integers,
//! afterimage, blur, bilinear upscale, threshold with a smoothstep edge and a surface band, flow
//! and heat haze, composed over the terrain art), and the debug view (`dots`). Reads the
//! simulation's arrays through a `View`; never changes them.

mod compose;
pub mod dots;
mod error;
mod input;
pub mod overlay;
mod renderer;
mod settings;
mod splat;
mod splat_avx512;
mod vertices;

pub use dots::Frame;
pub use error::RenderError;
pub use input::View;
pub use renderer::{MAX_SIDE, Pass, RenderPlan, Renderer};
pub use settings::{Overlays, RenderSettings};
