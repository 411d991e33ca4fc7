//! Materials, heat, reactions and interactors (the effects issue): each effect does what the
//! talk's game design needs, the frame plan runs only what a stage uses, and the hard cases stay
//! finite and deterministic.

use caldera::field::FieldEngine;
use caldera::fluid::materials::{self, INTERACTOR, MAGMA, METAL, OIL, ROCK, STEAM, TOXIC_GAS, WATER};
use caldera::fluid::scenes::{self, Scene};
use caldera::fluid::{
    FluidEvent, GroupMotion, Material, MaterialTable, MotionEventSettings, NewParticle, Reactions, Rule, Sim,
    SimSettings,
};
use caldera::terrain::material as terrain_material;
use glam::Vec2;

fn scene(name: &str) -> Scene {
    scenes::by_name(name, 1).unwrap()
}

fn run(s: Scene, frames: u64) -> Sim {
    let mut sim = s.into_sim().unwrap();
    for _ in 0..frames {
        sim.step();
    }
    sim
}

/// Mean y of the particles of `material` (y grows downwards: smaller is higher).
fn mean_y(sim: &Sim, material: u8) -> f32 {
    let p = sim.particles();
    let ys: Vec<f32> = (0..p.len()).filter(|&i| p.material()[i] == material).map(|i| p.y()[i]).collect();
    assert!(!ys.is_empty(), "no particle of material {material}");
    ys.iter().sum::<f32>() / ys.len() as f32
}

#[test]
fn oil_ends_above_water_and_metal_below() {
    // Oil starts at the bottom, metal on top; specific gravity must swap them. The pool is 45 rows
    // deep, so a 5 px margin between the layers' mean heights is far from a tie.
    let sim = run(scene("oil-water"), 1500);
    let (oil, water, metal) = (mean_y(&sim, OIL), mean_y(&sim, WATER), mean_y(&sim, METAL));
    assert!(oil + 5.0 < water, "oil at {oil}, water at {water}");
    assert!(metal > water + 5.0, "metal at {metal}, water at {water}");
    assert_eq!(sim.stats().nan_particles, 0);
}

#[test]
fn heat_flows_from_hot_to_cold_and_the_total_is_conserved() {
    let mut sim = scene("heat").into_sim().unwrap();
    sim.step();
    let total0 = sim.total_heat();
    // Particles are told apart by where they started: the hot block is on the left.
    let hot: Vec<_> =
        (0..sim.particles().len()).filter(|&i| sim.particles().x()[i] < 128.0).map(|i| sim.particles().id(i)).collect();
    let mean_of = |sim: &Sim, ids: &[caldera::fluid::ParticleId], hot_side: bool| {
        let p = sim.particles();
        let t: Vec<f32> = (0..p.len())
            .filter(|&i| ids.binary_search(&p.id(i)).is_ok() == hot_side)
            .map(|i| p.temperatures()[i])
            .collect();
        t.iter().sum::<f32>() / t.len() as f32
    };
    let mut hot_ids = hot.clone();
    hot_ids.sort();
    let (h0, c0) = (mean_of(&sim, &hot_ids, true), mean_of(&sim, &hot_ids, false));
    assert!(sim.plan().heat, "two temperatures: heat runs");
    for _ in 0..1200 {
        sim.step();
    }
    let (h1, c1) = (mean_of(&sim, &hot_ids, true), mean_of(&sim, &hot_ids, false));
    // Heat crosses only where the two blocks meet and diffuses a few px into each in 1,200 frames
    // (water conducts slowly), so each block's mean moves by about 3 degrees; 1.5 is well clear of
    // zero and of round-off.
    assert!(h1 < h0 - 1.5 && c1 > c0 + 1.5, "hot {h0} -> {h1}, cold {c0} -> {c1}");
    // Symmetric blocks: what one lost the other gained.
    assert!(((h0 - h1) - (c1 - c0)).abs() < 0.05, "hot lost {}, cold gained {}", h0 - h1, c1 - c0);
    assert!(h1 >= c1, "heat never flows uphill on average");
    let total1 = sim.total_heat();
    // f32 temperatures near 50 degrees carry ~3e-6 relative round-off per operation; over 1200
    // frames of 8,000 particles the sum drifts like a random walk, far below 1e-4.
    let drift = ((total1 - total0) / total0).abs();
    assert!(drift < 1e-4, "total heat {total0} -> {total1} (relative {drift})");
    let p = sim.particles();
    assert!(p.temperatures().iter().all(|t| (10.0..=80.0).contains(t)), "no temperature leaves the initial range");
}

#[test]
fn water_alone_runs_the_bare_core_even_with_every_material_and_rule_loaded() {
    // The same dam break with the water-only table and with the shipped table and reactions: the
    // plan is empty and the state is bit-identical, so nothing extra ran.
    let bare = run(scene("dam-break"), 60);
    let mut s = scene("dam-break");
    s.materials = MaterialTable::standard();
    s.reactions = Reactions::standard();
    let full = run(s, 60);
    assert!(full.plan().is_bare(), "plan {:?}", full.plan());
    assert!(!full.particles().has_temperatures(), "no temperatures kept for an even 20 degrees");
    assert_eq!(full.particles().state_hash(), bare.particles().state_hash());
    assert_eq!(full.timing().job_ms[caldera::fluid::Job::Effects.index()], 0.0);
}

#[test]
fn magma_and_water_make_rock_and_steam() {
    let sim = run(scene("magma-water"), 600);
    let c = sim.material_counts();
    assert!(c[ROCK as usize] > 50, "rock: {}", c[ROCK as usize]);
    assert!(sim.event_counts() == Default::default(), "no listener, no events");
    // Steam is produced and fades; some must be around or have been: water was lost.
    assert!(c[WATER as usize] < 8000, "water boiled off: {}", c[WATER as usize]);
    assert!(c[STEAM as usize] > 0 || c[WATER as usize] < 7900);
    assert_eq!(sim.stats().nan_particles, 0);
}

#[test]
fn magma_melts_an_ice_wall_and_the_field_changes_there() {
    let s = scene("magma-ice");
    let ice0 = s.wall.cells().iter().filter(|&&c| c == terrain_material::ICE).count();
    let mut sim = s.into_sim().unwrap();
    let top = Vec2::new(128.0, 160.5); // the ice block's top edge, under the pour
    let before = sim.field().sample(top + Vec2::new(0.0, 2.0));
    assert!(before > 1.0, "inside the ice at first: {before}");
    for _ in 0..900 {
        sim.step();
    }
    let ice1 = sim.wall().cells().iter().filter(|&&c| c == terrain_material::ICE).count();
    assert!(ice1 + 50 < ice0, "ice pixels {ice0} -> {ice1}");
    assert!(sim.terrain_edits() > 0);
    let after = sim.field().sample(top + Vec2::new(0.0, 2.0));
    assert!(after < before - 1.0, "the field moved: {before} -> {after}");
    // The incrementally updated field is the field of the melted terrain, to the bit.
    let full = FieldEngine::new(sim.settings().field).unwrap().compute(sim.wall());
    assert_eq!(full.values(), sim.field().values());
    assert_eq!(sim.stats().inside_walls, 0);
}

#[test]
fn no_frame_ends_with_a_centre_inside_the_changing_terrain() {
    // The scenes whose terrain changes (rock baked where particles crowd, ice melted, gas born
    // beside a parent on the floor), every frame: no free particle's centre inside the walls.
    // 0.05 px: moves and step-outs end outside (sample <= 0); a free move's one-sample promise
    // can be a few hundredths off near corners. Before the step-out and the placed spawns,
    // centres ended 0.5-0.85 px inside, some for thousands of frames in a crack.
    for name in ["magma-water", "magma-ice", "metal-water", "mixed"] {
        let mut s = scene(name);
        s.settings.workers = 2;
        let mut sim = s.into_sim().unwrap();
        for f in 1..=2000u32 {
            sim.step();
            let p = sim.particles();
            for i in (0..p.len()).filter(|&i| p.owner(i) == 0) {
                let c = Vec2::new(p.x()[i], p.y()[i]);
                let d = sim.field().sample(c);
                assert!(d <= 0.05, "{name} frame {f}: material {} at {c} is {d} px inside", p.material()[i]);
            }
        }
    }
}

#[test]
fn metal_and_water_make_gas_that_rises_and_fades() {
    let mut sim = scene("metal-water").into_sim().unwrap();
    for _ in 0..300 {
        sim.step();
    }
    let c = sim.material_counts();
    assert!(c[TOXIC_GAS as usize] > 20, "gas: {}", c[TOXIC_GAS as usize]);
    let (gas_y, metal_y) = (mean_y(&sim, TOXIC_GAS), mean_y(&sim, METAL));
    assert!(gas_y < metal_y - 20.0, "gas rises above the metal: gas {gas_y}, metal {metal_y}");
    // Fading: of the gas alive now, after 800 frames (two mean lifetimes of 400) about e^-2 =
    // 13.5 % lives; 30 % leaves room for the sampling noise of a few hundred particles.
    let p = sim.particles();
    let gas: Vec<_> = (0..p.len()).filter(|&i| p.material()[i] == TOXIC_GAS).map(|i| p.id(i)).collect();
    for _ in 0..800 {
        sim.step();
    }
    let alive = gas.iter().filter(|id| sim.particles().index_of(**id).is_some()).count();
    assert!((alive as f32) < 0.3 * gas.len() as f32, "{alive} of {} still alive", gas.len());
    assert!(alive > 0, "fading is gradual, not all at once");
}

#[test]
fn an_interactor_walking_through_a_pool_reports_one_begin_and_one_end() {
    let mut sim = scene("interactor-pool").into_sim().unwrap();
    let mut events = Vec::new();
    for f in 0..490 {
        sim.step();
        events.extend(sim.events().iter().map(|e| (f, *e)));
    }
    let begins: Vec<_> = events.iter().filter(|(_, e)| matches!(e, FluidEvent::ContactBegin { .. })).collect();
    let ends: Vec<_> = events.iter().filter(|(_, e)| matches!(e, FluidEvent::ContactEnd { .. })).collect();
    assert_eq!(begins.len(), 1, "{events:?}");
    assert_eq!(ends.len(), 1, "{events:?}");
    assert!(matches!(begins[0].1, FluidEvent::ContactBegin { owner: 1, material: WATER, .. }));
    assert!(begins[0].0 < ends[0].0);
}

#[test]
fn motion_events_fire_for_a_splash_and_not_for_a_pool_at_rest() {
    let mut sim = scene("dam-break").into_sim().unwrap();
    sim.listen_motion_events(true, MotionEventSettings::default()).unwrap();
    let mut n = 0;
    for _ in 0..150 {
        sim.step();
        n += sim.events().iter().filter(|e| matches!(e, FluidEvent::Motion { .. })).count();
        assert!(sim.events().len() <= MotionEventSettings::default().max_per_frame, "rate-limited");
    }
    assert!(n > 10, "a dam break splashes: {n} events");

    let mut pool = run(scene("deep-pool"), 800);
    pool.listen_motion_events(true, MotionEventSettings::default()).unwrap();
    for _ in 0..200 {
        pool.step();
        assert!(pool.events().is_empty(), "a pool at rest: {:?}", pool.events());
    }
}

#[test]
fn bit_identical_for_any_worker_count_with_every_effect_on() {
    let hash = |workers: usize| {
        let mut s = scene("mixed");
        s.settings.workers = workers;
        let sim = run(s, 120);
        assert!(sim.plan().heat && sim.plan().rules != 0 && sim.plan().interactors && sim.plan().motion_events);
        (sim.particles().state_hash(), sim.event_counts(), sim.wall().cells().to_vec())
    };
    let reference = hash(1);
    for w in [2, 5, 8] {
        assert!(hash(w) == reference, "{w} workers");
    }
}

#[test]
fn rock_buried_by_an_edit_joins_the_terrain_and_buried_water_comes_out() {
    // A wall painted over a rock particle (whose material bakes into the terrain) and over a
    // water particle near the paint's edge: the rock is absorbed at once (as the bake rule would
    // absorb it), the water is pushed out by the next frame and nothing else is lost.
    let ps = [
        NewParticle::at(Vec2::new(20.0, 20.0), ROCK),
        NewParticle::at(Vec2::new(40.5, 30.5), WATER),
        NewParticle::at(Vec2::new(50.0, 50.0), WATER),
    ];
    let mut sim = box_sim(MaterialTable::standard(), Reactions::standard(), &ps, 100);
    sim.edit_terrain(|w| Ok(w.fill_rect(caldera::terrain::Rect::new(16, 16, 42, 32), terrain_material::ROCK))).unwrap();
    let p = sim.particles();
    assert_eq!(p.len(), 2, "the buried rock is absorbed");
    assert!(p.material().iter().all(|&m| m == WATER));
    sim.step();
    let p = sim.particles();
    assert_eq!(p.len(), 2);
    for i in 0..p.len() {
        let c = Vec2::new(p.x()[i], p.y()[i]);
        // Outside the new wall: the centre's field value at most 0 (the push-out's aim is -r).
        assert!(sim.field().sample(c) <= 0.0, "{c} is {} inside", sim.field().sample(c));
    }
}

/// A small closed box with the given particles, materials and reactions.
fn box_sim(materials: MaterialTable, reactions: Reactions, ps: &[NewParticle], cap: usize) -> Sim {
    let wall = scenes::closed_box(64, 64);
    let settings = SimSettings { max_particles: cap, workers: 2, ..SimSettings::default() };
    let mut sim = Sim::new(wall, materials, settings).unwrap();
    sim.set_reactions(reactions).unwrap();
    sim.spawn_many(ps).unwrap();
    sim
}

#[test]
fn extreme_temperatures_stay_finite() {
    let mut ps = Vec::new();
    for k in 0..200 {
        let (x, y) = (10.5 + (k % 20) as f32, 58.5 - (k / 20) as f32);
        ps.push(NewParticle::at(Vec2::new(x, y), WATER).hot(1e6));
        ps.push(NewParticle::at(Vec2::new(x + 22.0, y), MAGMA).hot(0.0));
        ps.push(NewParticle::at(Vec2::new(x + 11.0, y - 12.0), OIL).hot(-1e6));
    }
    let mut sim = box_sim(MaterialTable::standard(), Reactions::standard(), &ps, 10_000);
    for _ in 0..400 {
        sim.step();
        let p = sim.particles();
        assert!(p.temperatures().iter().all(|t| t.is_finite() && t.abs() <= 1e6 * 1.0001));
    }
    assert_eq!(sim.stats().nan_particles, 0);
}

#[test]
fn a_reaction_cascade_stops_at_the_particle_cap() {
    let mut reactions = Reactions::standard();
    reactions.rules[2].chance = 1.0; // metal + water spawns gas every frame
    let mut ps: Vec<NewParticle> =
        (0..400).map(|k| NewParticle::at(Vec2::new(8.5 + (k % 40) as f32, 58.5 - (k / 40) as f32), WATER)).collect();
    ps.extend((0..200).map(|k| NewParticle::at(Vec2::new(8.5 + (k % 40) as f32, 48.5 - (k / 40) as f32), METAL)));
    let cap = 900;
    let mut sim = box_sim(MaterialTable::standard(), reactions, &ps, cap);
    let mut expected = sim.particles().len() as i64;
    let mut hit_cap = false;
    for _ in 0..300 {
        let r = sim.step();
        expected += r.spawned as i64 - r.deleted as i64;
        let n = sim.particles().len();
        assert!(n <= cap);
        hit_cap |= n + 5 >= cap;
    }
    // Every particle is accounted for: what the rules spawned, less what faded.
    let p = sim.particles();
    let mut ids: Vec<u32> = (0..p.len()).map(|i| p.id(i).0).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), p.len(), "no duplicated particle");
    assert!(hit_cap, "the cascade reached the cap");
    assert_eq!(p.len() as i64, expected, "spawned and deleted as reported, nothing else");
    assert_eq!(sim.stats().nan_particles, 0);
}

#[test]
fn a_thousand_interactors_report_one_begin_each() {
    let mut ps: Vec<NewParticle> =
        (0..2400).map(|k| NewParticle::at(Vec2::new(4.5 + (k % 55) as f32, 59.5 - (k / 55) as f32), WATER)).collect();
    let first = ps.len();
    // A thousand single-particle objects spread through the pool.
    for k in 0..1000 {
        ps.push(NewParticle::at(Vec2::new(5.0 + (k % 50) as f32 * 1.1, 58.0 - (k / 50) as f32 * 1.7), INTERACTOR));
    }
    let mut sim = box_sim(MaterialTable::standard(), Reactions::none(), &ps[..first], 10_000);
    for (k, p) in ps[first..].iter().enumerate() {
        let id = sim.spawn(*p).unwrap();
        sim.attach(id, k as u32 + 1).unwrap();
    }
    let mut begins = std::collections::BTreeMap::new();
    for _ in 0..60 {
        sim.step();
        for e in sim.events() {
            if let FluidEvent::ContactBegin { owner, material, .. } = e {
                *begins.entry((*owner, *material)).or_insert(0) += 1;
            }
        }
    }
    assert!(begins.values().all(|&n| n == 1), "one begin per contact");
    let owners: std::collections::BTreeSet<u32> = begins.keys().map(|(o, _)| *o).collect();
    assert!(owners.len() > 900, "{} of 1000 objects touch water", owners.len());
}

#[test]
fn two_neighbours_reacting_with_one_particle_convert_it_once() {
    // Ice between two magma particles, with one rule (ice touching magma becomes water) and no
    // thresholds: the ice turns into one water particle; nothing is created or lost.
    let mut table = MaterialTable::water_only();
    let ice = table.add(Material::solid("ice", 0.5, [200, 220, 255])).unwrap();
    let magma = table.add(Material::liquid("magma", 0.5, 2.0, [255, 80, 0])).unwrap();
    let rules = Reactions {
        rules: vec![Rule { a_into: Some(materials::WATER), ..Rule::contact(ice, magma, 1.0) }],
        terrain: vec![],
    };
    let ps = [
        NewParticle::at(Vec2::new(31.6, 59.5), magma),
        NewParticle::at(Vec2::new(32.5, 59.5), ice),
        NewParticle::at(Vec2::new(33.4, 59.5), magma),
    ];
    let mut sim = box_sim(table, rules, &ps, 100);
    sim.step();
    sim.step();
    let c = sim.material_counts();
    assert_eq!((c[0], c[ice as usize], c[magma as usize]), (1, 0, 2));
    assert_eq!(sim.particles().len(), 3);
}

#[test]
fn bad_effect_input_is_refused() {
    let mut sim = box_sim(MaterialTable::standard(), Reactions::none(), &[], 100);
    let bad_rule = Reactions { rules: vec![Rule::contact(99, WATER, 0.5)], terrain: vec![] };
    assert!(sim.set_reactions(bad_rule).is_err(), "unknown material");
    let nan = Reactions {
        rules: vec![Rule { a_into: Some(ROCK), ..Rule::contact(MAGMA, WATER, f32::NAN) }],
        terrain: vec![],
    };
    assert!(sim.set_reactions(nan).is_err(), "NaN chance");
    let nothing = Reactions { rules: vec![Rule::contact(MAGMA, WATER, 0.5)], terrain: vec![] };
    assert!(sim.set_reactions(nothing).is_err(), "a rule that changes nothing");
    assert!(sim.spawn(NewParticle::at(Vec2::new(10.0, 10.0), WATER).hot(f32::INFINITY)).is_err());
    assert!(sim.spawn(NewParticle::at(Vec2::new(10.0, 10.0), WATER).hot(1e7)).is_err());
    assert!(sim.set_group_motion(GroupMotion::new(0, Vec2::X, None)).is_err(), "owner 0");
    assert!(sim.set_group_motion(GroupMotion::new(1, Vec2::new(f32::NAN, 0.0), None)).is_err());
    let mut m = MaterialTable::water_only();
    let mut steam = Material::gas("steam", 0.5, [255, 255, 255]);
    steam.below = Some(caldera::fluid::Transition { temperature: 50.0, into: 7 });
    m.add(steam).unwrap();
    assert!(Sim::new(scenes::closed_box(32, 32), m, SimSettings::default()).is_err(), "a transition into nothing");
}
