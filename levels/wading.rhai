// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("Wading", 256, 256);
describe("The diver's interactors (a disc of particles around it) walk through the pool and back every 490 frames: the game gets one contact begin and one end per crossing.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 7 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
rect("rock", 6.0, 200.0, 58.0, 44.0);
rect("rock", 192.0, 200.0, 58.0, 44.0);
template("rock-surface", stroke([[0.0, 200.0], [64.0, 200.0]]), #{ seed: 71 });
template("rock-surface", stroke([[192.0, 200.0], [256.0, 200.0]]), #{ seed: 72 });

// fluids
fluid_rect("water", 64.0, 190.0, 128.0, 54.0, #{ spacing: 1.0 });

// items and characters
player_start("diver", 30.0, 192.0, #{ interactor: #{ radius: 4.0, material: "interactor", velocity: [0.4, 0.0], period: 490 } });
