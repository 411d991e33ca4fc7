//! Rendering: particles and terrain → frames (RGBA8). For now the debug view (particles as dots
//! over the wall bitmap); the metaball pipeline of the talk lives here too once built. Reads the
//! simulation's arrays; never changes them.

pub mod dots;
