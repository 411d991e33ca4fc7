//! The fluid core: determinism across workers and packet budgets, the hard cases of the issue,
//! long runs of every scene, game commands, and bad input to the API.

use caldera::fluid::scenes::{self, Scene};
use caldera::fluid::{Command, FluidError, MaterialTable, NewParticle, Sim, SimSettings, materials::WATER};
use caldera::terrain::{Rect, WallMap, material};
use glam::Vec2;

fn scene(name: &str) -> Scene {
    scenes::by_name(name, 1).unwrap()
}

fn run(mut s: Scene, frames: u64, workers: usize, budget: usize) -> Sim {
    s.settings.workers = workers;
    s.settings.packet_budget = budget;
    let mut sim = s.into_sim().unwrap();
    for _ in 0..frames {
        sim.step();
    }
    sim
}

#[test]
fn bit_identical_for_any_worker_count_and_packet_budget() {
    // The dam break: 32,768 particles, every job in several packets.
    let reference = run(scene("dam-break"), 40, 1, 256 << 10).particles().state_hash();
    for (workers, budget) in [(2, 256 << 10), (5, 256 << 10), (8, 256 << 10), (2, 16 << 10), (5, 4 << 20)] {
        let h = run(scene("dam-break"), 40, workers, budget).particles().state_hash();
        assert_eq!(h, reference, "{workers} workers, {budget} B packets");
    }
    // And a scene that spawns and deletes as it goes.
    let reference = run(scene("jet-thin-wall"), 120, 1, 256 << 10).particles().state_hash();
    for workers in [2, 5, 8] {
        assert_eq!(run(scene("jet-thin-wall"), 120, workers, 32 << 10).particles().state_hash(), reference);
    }
}

#[test]
fn timeline_records_every_job_and_worker() {
    let sim = run(scene("dam-break"), 3, 2, 64 << 10);
    let t = sim.timing();
    for job in caldera::fluid::Job::ALL {
        // A water-only stage has no effects pass (see the materials tests for one that does).
        let expected = job != caldera::fluid::Job::Effects;
        assert_eq!(t.packets.iter().any(|p| p.job == job), expected, "{job:?}");
    }
    assert!(
        t.packets.iter().filter(|p| p.job == caldera::fluid::Job::Collide).count() > 1,
        "collide is cut into packets"
    );
    assert!(t.packets.iter().all(|p| p.end_ns >= p.start_ns && (p.worker as usize) < 2));
    assert!(t.frame_ms > 0.0);
}

/// Surface (1st percentile of y) and floor (largest y) of the particles in `x0..x1`.
fn surface_and_floor(sim: &Sim, x0: f32, x1: f32, y_max: f32) -> (f32, f32, usize) {
    let p = sim.particles();
    let mut ys: Vec<f32> =
        (0..p.len()).filter(|&i| p.x()[i] >= x0 && p.x()[i] < x1 && p.y()[i] < y_max).map(|i| p.y()[i]).collect();
    ys.sort_by(|a, b| a.total_cmp(b));
    let n = ys.len();
    (ys[n / 100], ys[n - 1], n)
}

/// Particles per px² between heights `y0..y1` of a tank spanning `x0..x1`.
fn band_density(sim: &Sim, x0: f32, x1: f32, y0: f32, y1: f32) -> f32 {
    let p = sim.particles();
    let n = (0..p.len()).filter(|&i| p.x()[i] >= x0 && p.x()[i] < x1 && p.y()[i] >= y0 && p.y()[i] < y1).count();
    n as f32 / ((x1 - x0) * (y1 - y0))
}

#[test]
fn deep_pool_keeps_its_density_and_height() {
    // Tolerances are the issue's: bottom tenth within 10 % of the top tenth, height within 5 % of
    // the height the same particles take at a shallow pool's density.
    let shallow = {
        let mut s = scene("deep-pool");
        // The same tank, a fifth as deep: 26 rows of 32. Its density is taken in the interior
        // band (away from the surface and the floor rows), where a pool is what it is.
        s.particles.truncate(32 * 26);
        run(s, 600, 2, 256 << 10)
    };
    let (surface, floor, _) = surface_and_floor(&shallow, 112.0, 144.0, f32::MAX);
    let shallow_density = band_density(&shallow, 112.0, 144.0, surface + 3.0, floor - 2.0);
    let deep = run(scene("deep-pool"), 1500, 2, 256 << 10);
    let (surface, floor, n) = surface_and_floor(&deep, 112.0, 144.0, f32::MAX);
    let height = floor - surface + 1.0;
    let expected = n as f32 / (32.0 * shallow_density);
    assert!(
        (height / expected - 1.0).abs() <= 0.05,
        "deep pool {height:.1} px tall, {expected:.1} px at shallow density"
    );
    let tenth = (floor - surface) / 10.0;
    let top = band_density(&deep, 112.0, 144.0, surface, surface + tenth);
    let bottom = band_density(&deep, 112.0, 144.0, floor - tenth, floor + 1.0);
    assert!((bottom / top - 1.0).abs() <= 0.10, "bottom tenth {bottom} /px², top tenth {top} /px²");
}

#[test]
fn deep_pool_comes_to_rest_without_vibrating_at_the_bottom() {
    let mut s = scene("deep-pool");
    s.settings.workers = 2;
    let mut sim = s.into_sim().unwrap();
    for _ in 0..1200 {
        sim.step();
    }
    // Two windows of 800 frames after settling. Bounded: the later window's kinetic energy, mean
    // and peak, does not grow over the earlier one's. The free surface keeps sloshing, so the
    // energy of a 200-frame window wanders between about 9 and 17 units (mean) and 56 and 110
    // (peak) on a pool at rest; over 800 frames the means stay within about 20 % of each other
    // and the peaks within 30 %, so the slack is 1.5x on the mean and 2x on the peak, several
    // times that spread and far below what a growing instability gives. Small: the mean speed,
    // averaged over the window, stays under 0.1 px/frame. No vibration at the bottom (LiquidFun's
    // deep-pool failure, where the lowest particles jump by a radius every frame): the bottom
    // rows' speeds stay under 0.15 px/frame RMS, and 99 % of those samples under 0.5 px/frame (a
    // rare particle popping loose is not a vibrating floor). Measured: about 0.05 mean and 0.10
    // RMS, the residual jitter of particles packed against a flat floor.
    const WINDOW: usize = 800;
    let (mut early, mut late) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    let (mut mean_sum, mut rms, mut n) = (0.0f32, 0.0f64, 0usize);
    let mut speeds = Vec::new();
    for f in 0..2 * WINDOW {
        sim.step();
        let ke = sim.stats().kinetic_energy;
        let w = if f < WINDOW { &mut early } else { &mut late };
        w.0 += ke / WINDOW as f64;
        w.1 = w.1.max(ke);
        if f < WINDOW {
            continue;
        }
        let p = sim.particles();
        let np = p.len();
        mean_sum += (0..np).map(|i| p.vel(i).length()).sum::<f32>() / np as f32;
        for i in (0..np).filter(|&i| p.y()[i] > 240.0) {
            let v = p.vel(i).length();
            rms += (v * v) as f64;
            n += 1;
            speeds.push(v);
        }
    }
    let (mean, rms) = (mean_sum / WINDOW as f32, (rms / n as f64).sqrt());
    speeds.sort_by(|a, b| a.total_cmp(b));
    let p99 = speeds[speeds.len() * 99 / 100];
    assert!(late.0 <= early.0 * 1.5, "mean kinetic energy grew: {} then {}", early.0, late.0);
    assert!(late.1 <= early.1 * 2.0, "peak kinetic energy grew: {} then {}", early.1, late.1);
    assert!(mean < 0.1, "mean speed {mean} px/frame");
    assert!(rms < 0.15 && p99 < 0.5, "bottom rows: {rms} px/frame RMS, 99th percentile {p99}");
}

#[test]
fn a_fast_jet_does_not_tunnel_through_a_one_pixel_wall() {
    let mut s = scene("jet-thin-wall");
    s.settings.workers = 2;
    let mut sim = s.into_sim().unwrap();
    let mut fastest = 0.0f32;
    for _ in 0..900 {
        sim.step();
        let p = sim.particles();
        fastest = fastest.max(sim.stats().max_speed);
        let beyond = p.x().iter().filter(|&&x| x > 161.0).count();
        assert_eq!(beyond, 0, "particles beyond the wall at frame {}", sim.frame());
    }
    assert!(fastest >= 7.9, "the jet reached only {fastest} px/frame");
    assert!(sim.particles().len() > 2000);
}

#[test]
fn a_thousand_particles_at_one_point_separate() {
    let sim = run(scene("pile-up"), 300, 2, 256 << 10);
    let s = sim.stats();
    assert_eq!(s.nan_particles, 0);
    assert_eq!(s.particles, 1000);
    let p = sim.particles();
    let (xs, ys) = (p.x(), p.y());
    let spread = xs.iter().cloned().fold(f32::MIN, f32::max) - xs.iter().cloned().fold(f32::MAX, f32::min);
    assert!(spread > 20.0, "spread only {spread} px");
    // The trap is the pile itself: 499,500 pairs at distance zero. Afterwards particles may still
    // cross each other now and then as they slide about, but no pile remains: fewer than 1 % of
    // them have a neighbour within a tenth of a pixel.
    let crowded = (0..p.len())
        .filter(|&i| (0..p.len()).any(|j| j != i && ((xs[i] - xs[j]).powi(2) + (ys[i] - ys[j]).powi(2)) < 0.01))
        .count();
    assert!(crowded < 10, "{crowded} particles still sit on another");
}

#[test]
fn particles_born_inside_rock_are_pushed_out() {
    let mut s = scene("inside-walls");
    s.settings.workers = 2;
    let mut sim = s.into_sim().unwrap();
    assert!(sim.stats().inside_walls > 900, "the scene starts inside rock");
    for _ in 0..120 {
        sim.step();
    }
    let st = sim.stats();
    assert_eq!(st.inside_walls, 0, "deeper than 0.5 px inside a wall");
    assert_eq!(st.particles, 1000);
}

#[test]
fn a_u_tube_levels_out() {
    let sim = run(scene("vessels"), 3000, 2, 256 << 10);
    // The shafts: x 56..88 and 168..200, above the joining channel (y < 216). Tolerance 2 px,
    // the issue's.
    let (left, _, nl) = surface_and_floor(&sim, 56.0, 88.0, 216.0);
    let (right, _, nr) = surface_and_floor(&sim, 168.0, 200.0, 216.0);
    assert!(nl > 100 && nr > 100, "both shafts hold water ({nl}, {nr})");
    assert!((left - right).abs() <= 2.0, "levels {left:.2} and {right:.2}");
}

#[test]
fn a_dense_cell_with_jittered_steps_does_not_gain_energy() {
    // 100,000 particles forced into a 120 px box at ~7 per px², frame times jittered ±50 %.
    let mut wall = WallMap::new(256, 256).unwrap();
    wall.fill_rect(Rect::new(0, 0, 256, 256), material::ROCK);
    wall.fill_rect(Rect::new(68, 68, 188, 188), material::FREE);
    let mut sim =
        Sim::new(wall, MaterialTable::water_only(), SimSettings { workers: 2, ..SimSettings::default() }).unwrap();
    let mut s = 1u32;
    let ps: Vec<NewParticle> = (0..100_000)
        .map(|_| {
            s = caldera::terrain::cave::hash32(s);
            let x = 69.0 + (s % 11_800) as f32 / 100.0;
            s = caldera::terrain::cave::hash32(s);
            let y = 69.0 + (s % 11_800) as f32 / 100.0;
            NewParticle::at(Vec2::new(x, y), WATER)
        })
        .collect();
    sim.spawn_many(&ps).unwrap();
    let mut energy = Vec::new();
    for f in 0..240u32 {
        let jitter = (caldera::terrain::cave::hash32(f) % 1001) as f32 / 1000.0 - 0.5;
        sim.step_dt(caldera::fluid::FRAME_DT * (1.0 + jitter)).unwrap();
        energy.push(sim.stats().kinetic_energy);
    }
    let st = sim.stats();
    assert_eq!(st.nan_particles, 0);
    assert_eq!(st.particles, 100_000);
    // After the first push apart, the energy only decays: the last 60 frames hold less than the
    // peak and do not climb (a growing trend would show as the last value far above the rest).
    let peak = energy.iter().cloned().fold(0.0, f64::max);
    let tail = &energy[180..];
    let tail_max = tail.iter().cloned().fold(0.0, f64::max);
    assert!(tail_max < peak, "energy {tail_max} late vs peak {peak}");
    assert!(tail[tail.len() - 1] <= tail[0] * 1.5 + 1.0, "energy grew from {} to {}", tail[0], tail[tail.len() - 1]);
}

#[test]
fn every_scene_runs_ten_thousand_frames_cleanly() {
    // 10,000 frames (almost three minutes of game time) of each scene of the core: no non-finite
    // value, no particle inside a wall, at every 500th frame.
    ten_thousand_frames(&scenes::NAMES[..6]);
}

#[test]
fn every_effect_scene_runs_ten_thousand_frames_cleanly() {
    // The same for the scenes of the materials issue (a separate test, so the two run in parallel).
    ten_thousand_frames(&scenes::NAMES[6..]);
}

fn ten_thousand_frames(names: &[&str]) {
    for &name in names {
        let mut s = scene(name);
        s.settings.workers = 2;
        let mut sim = s.into_sim().unwrap();
        for f in 1..=10_000u32 {
            sim.step();
            if f % 500 == 0 {
                let st = sim.stats();
                assert_eq!(st.nan_particles, 0, "{name} frame {f}");
                assert_eq!(st.inside_walls, 0, "{name} frame {f}");
            }
        }
    }
}

#[test]
fn commands_apply_between_frames_and_ids_survive_compaction() {
    let wall = scenes::closed_box(64, 64);
    let mut sim = Sim::new(
        wall,
        MaterialTable::water_only(),
        SimSettings { workers: 2, gravity: Vec2::ZERO, ..SimSettings::default() },
    )
    .unwrap();
    let ids: Vec<_> =
        (0..10).map(|k| sim.spawn(NewParticle::at(Vec2::new(10.0 + 3.0 * k as f32, 30.0), WATER)).unwrap()).collect();
    let q = sim.commands();
    q.push(Command::Delete(ids[2]));
    q.push(Command::SetVelocity(ids[5], Vec2::new(0.0, 1.0)));
    q.push(Command::SetPosition(ids[7], Vec2::new(40.0, 50.0)));
    q.push(Command::Delete(ids[2])); // already gone when applied: rejected, not a panic
    q.push(Command::Spawn(NewParticle::at(Vec2::new(f32::NAN, 1.0), WATER)));
    sim.attach(ids[8], 42).unwrap();
    sim.attach(ids[9], 42).unwrap();
    q.push(Command::MoveGroup { owner: 42, delta: Vec2::new(0.0, 10.0) });
    let r = sim.step();
    assert_eq!(r.rejected.len(), 2, "{:?}", r.rejected);
    assert_eq!(sim.particles().len(), 9);
    assert!(sim.particles().index_of(ids[2]).is_none());
    for (k, id) in ids.iter().enumerate().filter(|(k, _)| *k != 2) {
        let i = sim.particles().index_of(*id).unwrap_or_else(|| panic!("id {k} lost"));
        if k == 7 {
            assert!((sim.particles().pos(i) - Vec2::new(40.0, 50.0)).length() < 0.5);
        }
        if k == 5 {
            assert!(sim.particles().pos(i).y > 30.5, "the velocity command moved it");
        }
        if k >= 8 {
            assert!((sim.particles().pos(i).y - 40.0).abs() < 0.5, "the group moved with its owner");
        }
    }
}

#[test]
fn bad_input_is_refused_and_changes_nothing() {
    let wall = scenes::closed_box(64, 64);
    let settings = SimSettings { workers: 1, max_particles: 5, ..SimSettings::default() };
    let mut sim = Sim::new(wall.clone(), MaterialTable::water_only(), settings.clone()).unwrap();
    for bad in [Vec2::new(f32::NAN, 1.0), Vec2::new(1.0, f32::INFINITY)] {
        assert!(matches!(sim.spawn(NewParticle::at(bad, WATER)), Err(FluidError::NotFinite { .. })));
    }
    assert!(matches!(sim.spawn(NewParticle::at(Vec2::new(5.0, 5.0), 7)), Err(FluidError::UnknownMaterial(7))));
    let ok: Vec<_> = (0..6).map(|k| NewParticle::at(Vec2::new(10.0 + k as f32, 10.0), WATER)).collect();
    assert!(matches!(sim.spawn_many(&ok), Err(FluidError::Full { cap: 5 })), "six do not fit a cap of five");
    assert_eq!(sim.particles().len(), 0, "a refused batch adds none");
    let mut mixed = ok[..3].to_vec();
    mixed.push(NewParticle::at(Vec2::new(f32::NAN, 0.0), WATER));
    assert!(sim.spawn_many(&mixed).is_err());
    assert_eq!(sim.particles().len(), 0);
    assert!(sim.step_dt(f32::NAN).is_err() && sim.step_dt(-1.0).is_err() && sim.step_dt(5.0).is_err());
    // Settings.
    for bad in [
        SimSettings { cell_size: 0.0, ..settings.clone() },
        SimSettings { cell_size: f32::NAN, ..settings.clone() },
        SimSettings { workers: 0, ..settings.clone() },
        SimSettings { gravity: Vec2::new(0.0, f32::INFINITY), ..settings.clone() },
        SimSettings { stiffness: 2.0, ..settings.clone() },
        SimSettings { cell_size: 0.9, ..settings.clone() }, // below the 1-px contact diameter
    ] {
        assert!(Sim::new(wall.clone(), MaterialTable::water_only(), bad).is_err());
    }
    // Materials.
    let mut t = MaterialTable::water_only();
    assert!(t.add(caldera::fluid::Material::liquid("giant", 100.0, 1.0, [0, 0, 0])).is_err());
    assert!(t.add(caldera::fluid::Material::liquid("nan", f32::NAN, 1.0, [0, 0, 0])).is_err());
    assert!(t.add(caldera::fluid::Material::liquid("water", 0.5, 1.0, [0, 0, 0])).is_err(), "duplicate name");
    assert!(caldera::fluid::Emitter::new(Vec2::new(f32::NAN, 0.0), Vec2::ZERO, 1.0, WATER).is_err());
    assert!(matches!(scenes::by_name("no-such-scene", 1), Err(FluidError::UnknownScene(_))));
}

/// Memory per particle holds at any count, not only at powers of two (where a doubling `Vec`
/// happens to fit exactly): a stage's particles get exactly their room, and particles added one
/// at a time (emitters) grow the arrays by an eighth, never by doubling.
#[test]
fn memory_per_particle_holds_at_any_count() {
    let per_particle = |sim: &Sim| sim.particle_bytes() as f64 / sim.particles().len() as f64;
    // 150,000 (the scaling target's count): at 131,072 the bench measures 61.1 B, and doubled
    // arrays gave 87 B here. The 64 B bound is the target.
    let sim = run(scenes::dam_break(150_000, 1), 2, 2, 256 << 10);
    assert!(per_particle(&sim) <= 64.0, "{:.1} B per particle", per_particle(&sim));
    // One at a time: every buffer holds at most an eighth more than its peak, so at most
    // 9/8 of the batch figure (and a doubled array would have been up to twice it).
    let batch = per_particle(&run(scenes::dam_break(20_000, 1), 2, 2, 256 << 10));
    let s = scenes::dam_break(20_000, 1);
    let mut sim = Sim::new(s.wall, s.materials, s.settings).unwrap();
    for p in &s.particles {
        sim.spawn(*p).unwrap();
    }
    for _ in 0..2 {
        sim.step();
    }
    assert_eq!(sim.particles().len(), 20_000);
    assert!(per_particle(&sim) <= batch * 9.0 / 8.0 + 0.5, "{:.1} B against {batch:.1}", per_particle(&sim));
}
