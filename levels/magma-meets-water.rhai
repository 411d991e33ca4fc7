// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Magma meets water", 256, 256);
describe("A pool below, magma flowing off the ledge into it: the magma sets into rock where it meets water, and the water boils off as steam.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 4 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
template("stalactites", stroke([[0.0, 6.0], [256.0, 10.0]]), #{ seed: 41 });
template("rock-surface", stroke([[0.0, 140.0], [80.0, 150.0], [120.0, 130.0]]), #{ seed: 42 });
template("rock-surface", stroke([[0.0, 224.0], [128.0, 232.0], [256.0, 220.0]]), #{ seed: 43 });
template("boulders", point(40.0, 128.0, -10.0), #{ seed: 44 });

// fluids
fluid_rect("water", 100.0, 180.0, 140.0, 40.0, #{ spacing: 1.0 });
fluid_rect("magma", 10.0, 100.0, 70.0, 30.0, #{ spacing: 1.0, temperature: 1200.0 });
emitter("magma", 30.0, 40.0, #{ velocity: [1.0, 0.5], rate: 0.5, spread: 1.0, frames: 900 });

// items and characters
player_start("player", 230.0, 160.0);
