//! caldera's integration tests: one binary, one module per stage of the data flow.

mod cli;
mod common;
mod editor;
mod effects;
mod field;
mod field_incremental;
mod fluid;
mod render;
mod stage;
mod template;
mod terrain;
