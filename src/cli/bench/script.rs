//! `caldera bench script`: load (script → stage → world → simulation ready, field included) and
//! save (stage → canonical script) times of every shipped level and of a generated stage of 1,000
//! operations. Each load starts from a fresh template library, as opening a stage would.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use caldera::fluid::Sim;
use caldera::stage::{self, Stage, TemplateLibrary};
use serde_json::{Value, json};

use super::BenchArgs;
use super::timing::{Budget, machine, measure, measure_part, median};

/// A stage of `n` operations of every kind (terrain, fluids, emitters, things).
fn thousand(n: usize) -> String {
    let mut s =
        String::from("stage(\"generated\", 256, 256);\nrect(\"rock\", 0, 0, 256, 256);\nerase_rect(4, 4, 248, 248);\n");
    for i in 0..n.saturating_sub(3) {
        let (x, y) = ((i * 37 % 240 + 8) as f32, (i * 53 % 200 + 20) as f32);
        let line = match i % 8 {
            0 => format!("rect(\"rock\", {x:.1}, {y:.1}, 6.0, 3.0);\n"),
            1 => format!("brush(\"ice\", 2.0, [[{x:.1}, {y:.1}], [{:.1}, {:.1}]]);\n", x + 5.0, y + 2.0),
            2 => format!("erase_brush(1.5, [[{x:.1}, {y:.1}]]);\n"),
            3 => format!("fluid_disc(\"water\", {x:.1}, {y:.1}, 2.0, #{{ spacing: 1.0 }});\n"),
            4 => format!("fluid_rect(\"oil\", {x:.1}, {y:.1}, 3.0, 2.0, #{{ spacing: 1.0 }});\n"),
            5 => format!("pickup(\"coin {i}\", {x:.1}, {y:.1}, #{{ value: {i} }});\n"),
            6 => format!("emitter(\"water\", {x:.1}, {y:.1}, #{{ rate: 0.1, frames: 60 }});\n"),
            _ => format!("enemy(\"bat\", {x:.1}, {y:.1}, #{{ hp: 2, speed: 1.5 }});\n"),
        };
        s.push_str(&line);
    }
    s
}

struct Row {
    what: String,
    ops: usize,
    particles: usize,
    script_ms: f64,
    world_ms: f64,
    sim_ms: f64,
    load_ms: f64,
    save_ms: f64,
}

fn bench_one(budget: Budget, what: &str, file: &Path, text: &str) -> anyhow::Result<Row> {
    let s: Stage = stage::from_str(file, text)?;
    let ops =
        s.terrain.len() + s.bodies.len() + s.emitters.len() + s.things.len() + s.materials.len() + s.reactions.len();
    let parts = |t: &mut [Duration; 3]| -> anyhow::Result<usize> {
        let t0 = Instant::now();
        let s = stage::from_str(file, text)?;
        let t1 = Instant::now();
        let mut lib = TemplateLibrary::for_stage(Some(file));
        let w = stage::build(&s, &mut lib, file.parent())?;
        let t2 = Instant::now();
        let n = w.scene.particles.len();
        let sim: Sim = w.scene.into_sim()?;
        let t3 = Instant::now();
        drop(sim);
        t[0] += t1 - t0;
        t[1] += t2 - t1;
        t[2] += t3 - t2;
        Ok(n)
    };
    let mut acc = [Duration::ZERO; 3];
    let particles = parts(&mut acc)?;
    let load = measure_part(budget, || {
        let mut t = [Duration::ZERO; 3];
        let _ = parts(&mut t);
        t[0] + t[1] + t[2]
    });
    // The split of one load into its steps, medians of separate runs.
    let mut split: [Vec<f64>; 3] = Default::default();
    for _ in 0..budget.min_runs.max(5) {
        let mut t = [Duration::ZERO; 3];
        parts(&mut t)?;
        for k in 0..3 {
            split[k].push(t[k].as_secs_f64() * 1e3);
        }
    }
    let save = measure(budget, || stage::to_script(&s).map(|t| t.len()).unwrap_or(0));
    Ok(Row {
        what: what.to_string(),
        ops,
        particles,
        script_ms: median(&mut split[0]),
        world_ms: median(&mut split[1]),
        sim_ms: median(&mut split[2]),
        load_ms: load.median() / 1e3,
        save_ms: save.median() / 1e3,
    })
}

pub fn run(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let budget = Budget::new(a.quick);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("levels");
    let dir = if dir.is_dir() { dir } else { PathBuf::from("levels") };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rhai"))
        .collect();
    files.sort();
    let mut rows = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f)?;
        let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        rows.push(bench_one(budget, &name, f, &text)?);
    }
    let generated = thousand(1000);
    rows.push(bench_one(budget, "generated, 1,000 operations", &dir.join("generated.rhai"), &generated)?);
    let json_rows: Vec<Value> = rows
        .iter()
        .map(|r| {
            json!({
                "what": r.what, "operations": r.ops, "particles": r.particles,
                "script_ms": r.script_ms, "world_ms": r.world_ms, "sim_ready_ms": r.sim_ms,
                "load_median_ms": r.load_ms, "save_median_ms": r.save_ms,
                "load_target_ms": 20.0, "save_target_ms": 5.0,
            })
        })
        .collect();
    if a.json {
        println!("{}", json!({ "bench": "script", "machine": machine(), "rows": json_rows }));
        return Ok(ExitCode::SUCCESS);
    }
    println!("caldera bench script — {}", machine());
    println!(
        "load = script run + world built (templates read, stitched, rasterised; particles) + simulation ready (field); medians"
    );
    println!(
        "{:<30} {:>5} {:>9} {:>10} {:>9} {:>9} {:>9}  {:>9}  {:>7}",
        "stage", "ops", "particles", "script_ms", "world_ms", "sim_ms", "load_ms", "save_ms", "targets"
    );
    for r in &rows {
        let met = |v: f64, t: f64| if v <= t { "yes" } else { "NO" };
        println!(
            "{:<30} {:>5} {:>9} {:>10.3} {:>9.3} {:>9.3} {:>9.3}  {:>9.4}  {}/{}",
            r.what,
            r.ops,
            r.particles,
            r.script_ms,
            r.world_ms,
            r.sim_ms,
            r.load_ms,
            r.save_ms,
            met(r.load_ms, 20.0),
            met(r.save_ms, 5.0)
        );
    }
    println!("targets: load <= 20 ms, save <= 5 ms");
    Ok(ExitCode::SUCCESS)
}
