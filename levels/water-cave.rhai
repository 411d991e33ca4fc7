// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Water cave", 256, 256);
describe("Water in a cave: two ledges, a pool and a spring.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 2 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
template("stalactites", stroke([[0.0, 6.0], [128.0, 14.0], [256.0, 6.0]]), #{ seed: 21 });
template("rock-surface", stroke([[0.0, 120.0], [60.0, 124.0], [100.0, 140.0]]), #{ seed: 22 });
template("rock-surface", stroke([[150.0, 150.0], [200.0, 132.0], [256.0, 128.0]]), #{ seed: 23 });
template("rock-surface", stroke([[0.0, 226.0], [90.0, 212.0], [170.0, 230.0], [256.0, 214.0]]), #{ seed: 24 });
template("pebbles", region([[0.0, 238.0], [256.0, 232.0], [256.0, 256.0], [0.0, 256.0]]), #{ seed: 25 });

// fluids
fluid_rect("water", 8.0, 60.0, 80.0, 58.0, #{ spacing: 1.0 });
fluid_rect("water", 120.0, 170.0, 100.0, 40.0, #{ spacing: 1.0 });
emitter("water", 230.0, 40.0, #{ velocity: [-0.6, 0.6], rate: 1.0, spread: 1.5 });

// items and characters
player_start("player", 20.0, 100.0);
