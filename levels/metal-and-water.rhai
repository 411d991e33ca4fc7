// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Liquid metal and water", 256, 256);
describe("Liquid metal falls into water: it sinks, and where it touches the water toxic gas rises.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 6 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
template("metal-pipes", stroke([[6.0, 60.0], [120.0, 60.0]]), #{ seed: 61 });
template("rock-surface", stroke([[0.0, 226.0], [256.0, 226.0]]), #{ seed: 62 });

// fluids
fluid_rect("water", 6.0, 150.0, 244.0, 70.0, #{ spacing: 1.0 });
fluid_rect("metal", 90.0, 80.0, 40.0, 20.0, #{ spacing: 1.0 });
emitter("metal", 110.0, 70.0, #{ velocity: [0.0, 1.0], rate: 0.3, spread: 1.0, frames: 600 });

// items and characters
enemy("gas cloud", 200.0, 40.0, #{ harmful: true });
player_start("player", 230.0, 130.0);
