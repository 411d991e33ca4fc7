// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Ice cave", 256, 256);
describe("Magma poured onto the ice: it melts the ice terrain into water, the water cools the magma.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 5 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
template("ice-crystals", stroke([[0.0, 6.0], [128.0, 16.0], [256.0, 6.0]]), #{ seed: 51, flip: "y" });
rect("ice", 80.0, 150.0, 100.0, 94.0);
template("ice-crystals", stroke([[80.0, 150.0], [180.0, 150.0]]), #{ seed: 52 });
template("rock-surface", stroke([[0.0, 236.0], [80.0, 236.0]]), #{ seed: 53 });
template("rock-surface", stroke([[180.0, 236.0], [256.0, 236.0]]), #{ seed: 54 });

// fluids
emitter("magma", 130.0, 40.0, #{ velocity: [0.0, 2.0], rate: 1.5, spread: 3.0, frames: 900 });

// items and characters
player_start("player", 20.0, 220.0);
pickup("frozen gem", 130.0, 200.0, #{ value: 500 });
