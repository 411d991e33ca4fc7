// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Benchmark: 32,768 particles", 256, 256);
describe("134 × 244 + 72 = 32,768 water particles, one pixel apart: the dam break as a stage.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 1 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(4.0, 4.0, 248.0, 248.0);

// fluids
fluid_rect("water", 4.0, 8.0, 134.0, 244.0, #{ spacing: 1.0 });
fluid_rect("water", 4.0, 7.0, 72.0, 1.0, #{ spacing: 1.0 });
