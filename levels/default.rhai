// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites
// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.
stage("First cave", 256, 256);
describe("The default stage: a cave made with every shipped template, a pool of water under a film of oil, a water emitter, the player, an enemy and a pickup.");
settings(#{ gravity: [0.0, 400.0], substeps: 1, workers: 5, cell_size: 4.0, seed: 1 });

// terrain, in order
rect("rock", 0.0, 0.0, 256.0, 256.0);
erase_rect(6.0, 6.0, 244.0, 244.0);
template("stalactites", stroke([[0.0, 6.0], [90.0, 12.0], [170.0, 8.0], [256.0, 12.0]]), #{ seed: 11 });
template("rock-surface", stroke([[0.0, 196.0], [70.0, 184.0], [128.0, 208.0], [190.0, 194.0], [256.0, 182.0]]), #{ seed: 13 });
template("soft-ground", region([[0.0, 224.0], [256.0, 218.0], [256.0, 256.0], [0.0, 256.0]]), #{ seed: 12 });
template("pebbles", region([[12.0, 230.0], [118.0, 232.0], [118.0, 250.0], [12.0, 250.0]]), #{ seed: 14 });
template("boulders", point(206.0, 180.0, 12.0), #{ seed: 15 });
template("metal-pipes", stroke([[14.0, 96.0], [84.0, 96.0]]), #{ seed: 16 });
template("ice-crystals", stroke([[160.0, 104.0], [236.0, 98.0]]), #{ seed: 17 });

// fluids
fluid_rect("water", 92.0, 150.0, 60.0, 52.0, #{ spacing: 1.0 });
fluid_rect("oil", 104.0, 138.0, 34.0, 8.0, #{ spacing: 1.0 });
emitter("water", 40.0, 60.0, #{ velocity: [0.5, 1.0], rate: 0.5, spread: 1.0, frames: 900 });

// items and characters
player_start("player", 30.0, 168.0);
pickup("diamond", 212.0, 84.0, #{ value: 100 });
enemy("cave bat", 128.0, 64.0, #{ hp: 2 });
