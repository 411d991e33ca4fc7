//! `caldera bench fluid`: frame and job times of the dam break with 1 and 2 workers, the scaling
//! with the particle count, the cell-size choice, what accuracy costs (substeps, bias, pressure
//! iterations against the deep pool's compression and the frame time), and memory per particle.

use std::process::ExitCode;

use caldera::fluid::scenes::{self, Scene};
use caldera::fluid::{BiasSettings, Job, Sim};
use serde_json::{Value, json};

use super::BenchArgs;
use super::timing::{machine, median, percentile};

/// A change applied to a scene before one benchmark variant runs.
type SceneTweak = Box<dyn Fn(&mut Scene)>;

/// Runs `warm` frames, then times `frames` more; returns (frame ms sorted, per-job median ms).
fn time(sim: &mut Sim, warm: u64, frames: u64) -> (Vec<f64>, Vec<f64>) {
    for _ in 0..warm {
        sim.step();
    }
    let mut ms = Vec::new();
    let mut jobs: Vec<Vec<f64>> = vec![Vec::new(); Job::ALL.len()];
    for _ in 0..frames {
        sim.step();
        ms.push(sim.timing().frame_ms);
        for (k, j) in jobs.iter_mut().enumerate() {
            j.push(sim.timing().job_ms[k]);
        }
    }
    ms.sort_by(|a, b| a.total_cmp(b));
    let medians = jobs.into_iter().map(|mut v| median(&mut v)).collect();
    (ms, medians)
}

fn sim_of(mut s: Scene, workers: usize) -> anyhow::Result<Sim> {
    s.settings.workers = workers;
    Ok(s.into_sim()?)
}

/// Deep-pool compression: the bottom tenth's density over the top tenth's, and the pool height.
fn compression(sim: &Sim) -> (f64, f64) {
    let p = sim.particles();
    let mut ys: Vec<f32> = p.y().to_vec();
    ys.sort_by(|a, b| a.total_cmp(b));
    let (surface, floor) = (ys[ys.len() / 100], ys[ys.len() - 1]);
    let tenth = (floor - surface) / 10.0;
    let top = ys.iter().filter(|&&y| y <= surface + tenth).count() as f64;
    let bottom = ys.iter().filter(|&&y| y >= floor - tenth).count() as f64;
    (bottom / top.max(1.0), (floor - surface + 1.0) as f64)
}

pub fn run(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let (warm, frames) = if a.quick { (10, 10) } else { (60, 120) };
    let mut rows: Vec<Value> = Vec::new();
    // The dam break, 1 and 2 workers.
    for workers in [1usize, 2] {
        let mut sim = sim_of(scenes::by_name("dam-break", 1)?, workers)?;
        let (ms, jobs) = time(&mut sim, warm, frames);
        let mut row = json!({
            "what": "dam-break",
            "particles": sim.particles().len(),
            "workers": workers,
            "frame_median_ms": percentile(&ms, 0.5),
            "frame_p95_ms": percentile(&ms, 0.95),
        });
        for (j, m) in Job::ALL.iter().zip(&jobs) {
            row[format!("{}_ms", j.name())] = json!(m);
        }
        rows.push(row);
    }
    // Scaling with the particle count (2 workers); 150,000 is the target's count (within 8 ms).
    let counts: &[usize] = if a.quick { &[8_192, 32_768] } else { &[8_192, 32_768, 131_072, 150_000, 262_144] };
    for &n in counts {
        let mut sim = sim_of(scenes::dam_break(n, 1), 2)?;
        let (ms, _) = time(&mut sim, warm.min(30), frames.min(40));
        let med = percentile(&ms, 0.5);
        rows.push(json!({
            "what": "scaling",
            "particles": n,
            "workers": 2,
            "frame_median_ms": med,
            "ns_per_particle": med * 1e6 / n as f64,
            "bytes_per_particle": sim.particle_bytes() as f64 / sim.particles().len().max(1) as f64,
            "grid_bytes": sim.grid_bytes(),
        }));
    }
    // Cell size of the collision grid.
    for cell in [2.0f32, 3.0, 4.0, 6.0, 8.0] {
        let mut s = scenes::by_name("dam-break", 1)?;
        s.settings.cell_size = cell;
        let mut sim = sim_of(s, 2)?;
        let (ms, jobs) = time(&mut sim, warm.min(30), frames.min(40));
        rows.push(json!({
            "what": "cell-size",
            "cell_px": cell,
            "frame_median_ms": percentile(&ms, 0.5),
            "collide_ms": jobs[Job::Collide.index()],
            "bytes_per_particle": sim.particle_bytes() as f64 / sim.particles().len().max(1) as f64,
        }));
    }
    // What accuracy costs: the deep pool under different solvers.
    let settle = if a.quick { 200 } else { 1500 };
    let variants: Vec<(&str, SceneTweak)> = vec![
        ("pressure, 60 sweeps (default)", Box::new(|_: &mut Scene| {})),
        ("pressure, 20 sweeps", Box::new(|s: &mut Scene| s.settings.pressure.iterations = 20)),
        ("pressure, 120 sweeps", Box::new(|s: &mut Scene| s.settings.pressure.iterations = 120)),
        ("no pressure, substeps 1", Box::new(|s: &mut Scene| s.settings.pressure.enabled = false)),
        (
            "no pressure, substeps 4",
            Box::new(|s: &mut Scene| {
                s.settings.pressure.enabled = false;
                s.settings.substeps = 4;
            }),
        ),
        (
            "no pressure, substeps 4, radius bias",
            Box::new(|s: &mut Scene| {
                s.settings.pressure.enabled = false;
                s.settings.substeps = 4;
                s.settings.bias = BiasSettings::default_on();
            }),
        ),
        ("pressure, substeps 2", Box::new(|s: &mut Scene| s.settings.substeps = 2)),
    ];
    for (label, f) in variants {
        let mut s = scenes::by_name("deep-pool", 1)?;
        f(&mut s);
        let mut sim = sim_of(s, 2)?;
        let (ms, _) = time(&mut sim, settle, frames.min(60));
        let (ratio, height) = compression(&sim);
        rows.push(json!({
            "what": "deep-pool",
            "variant": label,
            "frame_median_ms": percentile(&ms, 0.5),
            "bottom_over_top_density": ratio,
            "height_px": height,
            "nan_particles": sim.stats().nan_particles,
        }));
    }
    effect_rows(a, &mut rows)?;
    let report = json!({ "bench": "fluid", "machine": machine(), "rows": rows });
    if a.json {
        println!("{report}");
    } else {
        print_tables(&report);
    }
    Ok(ExitCode::SUCCESS)
}

/// The cost of each effect on its own over the bare core, and of the mixed scene: every variant
/// is a 32,768-particle stage on 2 workers, stepped in turn (one frame each, round after round)
/// so that the machine's drift hits all alike, and compared by median frame time.
fn effect_rows(a: &BenchArgs, rows: &mut Vec<Value>) -> anyhow::Result<()> {
    use caldera::fluid::materials::{Material, MaterialTable, WATER};
    use caldera::fluid::{GroupMotion, MotionEventSettings, Reactions, Rule};
    let base = || scenes::by_name("dam-break", 1);
    let mut variants: Vec<(&str, Sim)> = Vec::new();
    variants.push(("bare core (water-only table)", sim_of(base()?, 2)?));
    let mut s = base()?;
    s.materials = MaterialTable::standard();
    s.reactions = Reactions::standard();
    variants.push(("water, shipped materials and rules", sim_of(s, 2)?));
    // Heat alone: water that conducts, half of it hot.
    let mut s = base()?;
    let mut water = s.materials.get(WATER).cloned().expect("water");
    water.conductivity = 0.3;
    s.materials.set(WATER, water)?;
    for p in s.particles.iter_mut().filter(|p| p.pos.x < 70.0) {
        p.temperature = Some(80.0);
    }
    variants.push(("heat", sim_of(s, 2)?));
    // Touch masks and a rule that is checked everywhere and never fires.
    let mut s = base()?;
    let tint = s.materials.add(Material::liquid("tinted water", 0.5, 1.0, [60, 130, 240]))?;
    for p in s.particles.iter_mut().step_by(4) {
        p.material = tint;
    }
    s.reactions =
        Reactions { rules: vec![Rule { a_into: Some(WATER), ..Rule::contact(tint, WATER, 0.0) }], terrain: vec![] };
    variants.push(("touch masks + reactions", sim_of(s, 2)?));
    // Motion events.
    let mut sim = sim_of(base()?, 2)?;
    sim.listen_motion_events(true, MotionEventSettings::default())?;
    variants.push(("motion events", sim));
    // Interactors: 100 of the particles are a character walking through the water.
    let mut s = base()?;
    let inter =
        s.materials.add(Material { reports_contacts: true, ..Material::solid("interactor", 0.5, [255, 0, 200]) })?;
    let n = s.particles.len();
    for p in &mut s.particles[n - 100..] {
        p.material = inter;
    }
    s.attached = (n - 100..n).map(|i| (i, 1)).collect();
    s.group_motion = vec![GroupMotion::new(1, glam::Vec2::new(0.3, 0.0), Some(400))];
    variants.push(("interactors", sim_of(s, 2)?));
    // Solids and a fading gas.
    let mut s = base()?;
    let stone = s.materials.add(Material::solid("stone", 0.5, [120, 120, 120]))?;
    let smoke = s.materials.add(Material::gas("smoke", 0.5, [200, 200, 200]))?;
    for (k, p) in s.particles.iter_mut().enumerate() {
        if k % 16 == 0 {
            p.material = stone;
        } else if k % 16 == 1 {
            p.material = smoke;
        }
    }
    variants.push(("solids + fading gas", sim_of(s, 2)?));
    variants.push(("mixed scene (every effect)", sim_of(scenes::by_name("mixed", 1)?, 2)?));
    let (warm, rounds) = if a.quick { (10, 15) } else { (60, 150) };
    for _ in 0..warm {
        for (_, sim) in variants.iter_mut() {
            sim.step();
        }
    }
    let mut times: Vec<Vec<f64>> = vec![Vec::with_capacity(rounds); variants.len()];
    for _ in 0..rounds {
        for (k, (_, sim)) in variants.iter_mut().enumerate() {
            sim.step();
            times[k].push(sim.timing().frame_ms);
        }
    }
    let medians: Vec<f64> = times.iter_mut().map(|v| median(v)).collect();
    for (k, (label, sim)) in variants.iter().enumerate() {
        rows.push(json!({
            "what": "effects",
            "variant": label,
            "particles": sim.particles().len(),
            "frame_median_ms": medians[k],
            "over_bare_pct": (medians[k] / medians[0] - 1.0) * 100.0,
            "effects": sim.plan().names().join(" "),
        }));
    }
    Ok(())
}

fn f(v: &Value, k: &str) -> String {
    match v.get(k).and_then(|x| x.as_f64()) {
        Some(x) if x.abs() >= 100.0 => format!("{x:.0}"),
        Some(x) => format!("{x:.3}"),
        None => "-".into(),
    }
}

fn print_tables(r: &Value) {
    let rows = r["rows"].as_array().cloned().unwrap_or_default();
    println!("caldera bench fluid — {}", r["machine"].as_str().unwrap_or(""));
    println!("dam break (32,768 particles), per 1/60 s frame, medians");
    print!("{:>8} {:>10} {:>8}", "workers", "median_ms", "p95_ms");
    for j in Job::ALL {
        print!(" {:>10}", format!("{}_ms", j.name()));
    }
    println!();
    for x in rows.iter().filter(|x| x["what"] == "dam-break") {
        print!("{:>8} {:>10} {:>8}", x["workers"], f(x, "frame_median_ms"), f(x, "frame_p95_ms"));
        for j in Job::ALL {
            print!(" {:>10}", f(x, &format!("{}_ms", j.name())));
        }
        println!();
    }
    println!("\nscaling (dam break at the same density, 2 workers)");
    println!("{:>10} {:>10} {:>16} {:>18}", "particles", "median_ms", "ns_per_particle", "bytes_per_particle");
    for x in rows.iter().filter(|x| x["what"] == "scaling") {
        println!(
            "{:>10} {:>10} {:>16} {:>18}",
            x["particles"],
            f(x, "frame_median_ms"),
            f(x, "ns_per_particle"),
            f(x, "bytes_per_particle")
        );
    }
    println!("\ncollision cell size (dam break, 2 workers)");
    println!("{:>8} {:>10} {:>11} {:>18}", "cell_px", "median_ms", "collide_ms", "bytes_per_particle");
    for x in rows.iter().filter(|x| x["what"] == "cell-size") {
        println!(
            "{:>8} {:>10} {:>11} {:>18}",
            x["cell_px"],
            f(x, "frame_median_ms"),
            f(x, "collide_ms"),
            f(x, "bytes_per_particle")
        );
    }
    println!("\nwhat accuracy costs: the deep pool (4,096 particles, 128 deep) after settling, 2 workers");
    println!("{:<40} {:>10} {:>14} {:>10} {:>5}", "solver", "median_ms", "bottom/top", "height_px", "nan");
    for x in rows.iter().filter(|x| x["what"] == "deep-pool") {
        println!(
            "{:<40} {:>10} {:>14} {:>10} {:>5}",
            x["variant"].as_str().unwrap_or(""),
            f(x, "frame_median_ms"),
            f(x, "bottom_over_top_density"),
            f(x, "height_px"),
            x["nan_particles"]
        );
    }
    println!("\nwhat effects cost (32,768 particles, 2 workers, stepped in turn; medians)");
    println!("{:<36} {:>10} {:>10} {:>12}  effects", "stage", "particles", "median_ms", "over_bare_%");
    for x in rows.iter().filter(|x| x["what"] == "effects") {
        println!(
            "{:<36} {:>10} {:>10} {:>12}  {}",
            x["variant"].as_str().unwrap_or(""),
            x["particles"],
            f(x, "frame_median_ms"),
            f(x, "over_bare_pct"),
            x["effects"].as_str().unwrap_or("")
        );
    }
}
