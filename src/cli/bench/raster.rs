//! `caldera bench raster`: loading the shipped templates, stitching one stage's terrain, painting
//! it into a 256² wall bitmap, drawing its art at 1024², and a batch of 100 stages' terrain on
//! every core. The stage is a cave built from every shipped template (floor and ceiling strips,
//! fills, stamps), each placement reseeded per stage.

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use caldera::raster::{art_frame, draw_art, paint_wall};
use caldera::stitch::{Layout, Placement, Target, stitch};
use caldera::template::{Template, load_dir};
use caldera::terrain::WallMap;
use glam::Vec2;
use rayon::prelude::*;
use serde_json::{Value, json};

use super::BenchArgs;
use super::timing::{Budget, machine, measure, measure_part};

/// A cave's terrain recipe over a `size`² stage: what a designer would place with the templates.
fn cave(templates: &[Template], size: f32, seed: u64) -> Vec<(usize, Placement)> {
    let s = size;
    let p = |x: f32, y: f32| Vec2::new(x * s, y * s);
    let mut out = Vec::new();
    let mut add = |name: &str, target: Target, k: u64| {
        if let Some(i) = templates.iter().position(|t| t.name == name) {
            let seed = seed.wrapping_mul(0x9e37_79b9).wrapping_add(k);
            out.push((i, Placement { scale: s / 256.0, ..Placement::new(name, target, seed) }));
        }
    };
    add("soft-ground", Target::Region(vec![p(0.0, 0.78), p(1.0, 0.74), p(1.0, 1.0), p(0.0, 1.0)]), 1);
    add("pebbles", Target::Region(vec![p(0.05, 0.86), p(0.6, 0.84), p(0.6, 1.0), p(0.05, 1.0)]), 2);
    add("rock-surface", Target::Stroke(vec![p(0.0, 0.8), p(0.3, 0.74), p(0.62, 0.82), p(1.0, 0.76)]), 3);
    add("stalactites", Target::Stroke(vec![p(1.0, 0.12), p(0.55, 0.08), p(0.0, 0.14)]), 4);
    add("ice-crystals", Target::Stroke(vec![p(0.62, 0.48), p(0.95, 0.44)]), 5);
    add("metal-pipes", Target::Stroke(vec![p(0.05, 0.4), p(0.4, 0.4)]), 6);
    add("boulders", Target::Point { pos: p(0.3, 0.66), rotation: 10.0 }, 7);
    add("boulders", Target::Point { pos: p(0.8, 0.66), rotation: -25.0 }, 8);
    out
}

fn stitch_all(templates: &[Template], recipe: &[(usize, Placement)]) -> anyhow::Result<Vec<Layout>> {
    recipe.iter().map(|(i, p)| Ok(stitch(&templates[*i], p)?)).collect()
}

fn paint(templates: &[Template], recipe: &[(usize, Placement)], layouts: &[Layout], wall: &mut WallMap) {
    for ((i, _), l) in recipe.iter().zip(layouts) {
        paint_wall(&templates[*i], l, wall);
    }
}

/// One stage's terrain from its recipe: stitched and painted into a fresh bitmap.
fn terrain(templates: &[Template], recipe: &[(usize, Placement)], size: usize) -> anyhow::Result<WallMap> {
    let layouts = stitch_all(templates, recipe)?;
    let mut wall = WallMap::new(size, size)?;
    paint(templates, recipe, &layouts, &mut wall);
    Ok(wall)
}

pub fn run(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let budget = Budget::new(a.quick);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("templates");
    let dir = if dir.is_dir() { dir } else { Path::new("templates").to_path_buf() };
    let load = measure(budget, || load_dir(&dir).map(|v| v.len()).unwrap_or(0));
    let templates = load_dir(&dir)?;
    let recipe = cave(&templates, 256.0, 1);
    let layouts = stitch_all(&templates, &recipe)?;
    let items: usize = layouts.iter().map(|l| l.items.len()).sum();
    let t_stitch = measure(budget, || stitch_all(&templates, &recipe).map(|l| l.len()).unwrap_or(0));
    let t_paint = measure_part(budget, || {
        let mut wall = WallMap::new(256, 256).expect("256² is a valid size");
        let t = Instant::now();
        paint(&templates, &recipe, &layouts, &mut wall);
        t.elapsed()
    });
    let t_terrain = measure(budget, || terrain(&templates, &recipe, 256).map(|w| w.width()).unwrap_or(0));
    let t_art = measure_part(budget, || {
        let Ok(mut frame) = art_frame(1024, 1024) else { return Duration::ZERO };
        let t = Instant::now();
        for ((i, _), l) in recipe.iter().zip(&layouts) {
            draw_art(&templates[*i], l, 4.0, &mut frame);
        }
        t.elapsed()
    });
    // The batch: 100 different stages (every placement reseeded), on every core.
    let stages = if a.quick { 20 } else { 100 };
    let recipes: Vec<_> = (0..stages as u64).map(|s| cave(&templates, 256.0, s)).collect();
    let mut batch = Vec::new();
    for _ in 0..if a.quick { 1 } else { 5 } {
        let t = Instant::now();
        let done: anyhow::Result<Vec<usize>> =
            recipes.par_iter().map(|r| terrain(&templates, r, 256).map(|w| w.cells().len())).collect();
        done?;
        batch.push(t.elapsed().as_secs_f64());
    }
    batch.sort_by(|a, b| a.total_cmp(b));
    let batch_s = batch[batch.len() / 2] * 100.0 / stages as f64;
    let ms = |us: f64| us / 1000.0;
    let rows: Vec<Value> = vec![
        json!({"what": "load the shipped templates", "templates": templates.len(), "median_ms": ms(load.median())}),
        json!({"what": "stitch one stage", "placements": recipe.len(), "parts": items, "median_ms": ms(t_stitch.median())}),
        json!({"what": "paint one stage into 256² wall", "median_ms": ms(t_paint.median()), "target_ms": 10.0}),
        json!({"what": "stitch + paint one stage, 256²", "median_ms": ms(t_terrain.median()), "target_ms": 10.0}),
        json!({"what": "art of one stage at 1024²", "median_ms": ms(t_art.median())}),
        json!({"what": "100 stages' terrain, 256², all cores", "stages_timed": stages, "workers": rayon::current_num_threads(), "median_s": batch_s, "target_s": 2.0}),
    ];
    let report = json!({ "bench": "raster", "machine": machine(), "rows": rows });
    if a.json {
        println!("{report}");
        return Ok(ExitCode::SUCCESS);
    }
    println!("caldera bench raster — {}", machine());
    println!("one stage: {} placements of {} templates, {items} parts in all; medians", recipe.len(), templates.len());
    println!("{:<40} {:>12} {:>10}  met", "step", "median", "target");
    let line = |what: &str, v: f64, unit: &str, target: Option<f64>| {
        let (t, met) = match target {
            Some(t) => (format!("{t} {unit}"), if v <= t { "yes" } else { "NO" }),
            None => (String::new(), ""),
        };
        println!("{what:<40} {:>9.3} {unit} {t:>10}  {met}", v);
    };
    line("load the shipped templates", ms(load.median()), "ms", None);
    line("stitch one stage", ms(t_stitch.median()), "ms", None);
    line("paint one stage into a 256² wall", ms(t_paint.median()), "ms", Some(10.0));
    line("stitch + paint one stage, 256²", ms(t_terrain.median()), "ms", Some(10.0));
    line("art of one stage at 1024²", ms(t_art.median()), "ms", None);
    line(&format!("100 stages' terrain, {} threads", rayon::current_num_threads()), batch_s, "s", Some(2.0));
    Ok(ExitCode::SUCCESS)
}
