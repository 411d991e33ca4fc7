//! Stages: the level model (`model`), saved as and loaded from generated Rhai scripts
//! (`script`), and turned into a world (`world`: wall bitmap, particles, settings) with the
//! templates of a `library`. Plain data in and out; the editor and the CLI orchestrate.

pub mod art;
mod error;
pub mod library;
pub mod model;
pub mod script;
pub mod world;

pub use error::StageError;
pub use library::TemplateLibrary;
pub use model::*;
pub use script::{from_str, load, save, to_script};
pub use world::{World, build};
