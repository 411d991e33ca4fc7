// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Oil on water", 256, 256);
describe("Oil poured under the water: lighter, it rises through and spreads on top.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 3 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
template("rock-surface", stroke([[0.0, 40.0], [80.0, 52.0], [176.0, 46.0], [256.0, 56.0]]), #{ seed: 31, flip: "y" });
template("rock-surface", stroke([[0.0, 210.0], [64.0, 226.0], [192.0, 226.0], [256.0, 210.0]]), #{ seed: 32 });
template("soft-ground", region([[0.0, 238.0], [256.0, 238.0], [256.0, 256.0], [0.0, 256.0]]), #{ seed: 33 });

// fluids
fluid_rect("oil", 60.0, 190.0, 136.0, 24.0, #{ spacing: 1.0 });
fluid_rect("water", 30.0, 120.0, 196.0, 60.0, #{ spacing: 1.0 });
emitter("oil", 200.0, 70.0, #{ velocity: [0.0, 1.0], rate: 0.5, spread: 1.0, frames: 600 });

// items and characters
player_start("player", 20.0, 180.0);
pickup("oil can", 128.0, 80.0);
