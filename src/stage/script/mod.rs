//! Stages as Rhai scripts: the sandboxed engine, loading (compile and run, the script builds the
//! stage through a small API) and saving (a canonical generated script). Knows the stage model
//! and nothing of the simulation.

pub mod engine;
pub mod load;
pub mod save;
pub mod text;

pub use load::{from_str, load};
pub use save::{save, to_script};
