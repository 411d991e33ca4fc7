//! `caldera bench render`: the metaball renderer on the dam break (32,768 particles, after 60
//! frames of flow) at 512² and 1024² output, 1 and 2 workers: median time per pass and in total,
//! with flat walls and with terrain art behind.

use std::process::ExitCode;

use caldera::fluid::scenes;
use caldera::render::{Pass, RenderSettings, Renderer, View};
use serde_json::{Value, json};

use super::BenchArgs;
use super::timing::{machine, percentile};

pub fn run(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let mut sim = scenes::by_name("dam-break", 1)?.into_sim()?;
    for _ in 0..60 {
        sim.step();
    }
    let frames = if a.quick { 8 } else { 60 };
    let mut rows: Vec<Value> = Vec::new();
    for size in [512usize, 1024] {
        // A plain art frame (opaque where there is wall) stands for the template art.
        let art: Vec<u8> = {
            let wall = sim.wall();
            let mut v = vec![0u8; size * size * 4];
            for y in 0..size {
                for x in 0..size {
                    if wall.get(x * wall.width() / size, y * wall.height() / size) != 0 {
                        v[(y * size + x) * 4..(y * size + x) * 4 + 4].copy_from_slice(&[90, 80, 70, 255]);
                    }
                }
            }
            v
        };
        for workers in [1usize, 2] {
            for with_art in [false, true] {
                let mut r = Renderer::new(RenderSettings { workers, ..RenderSettings::default() }, size, size)?;
                let view = View::of(&sim, with_art.then_some(&art[..]));
                r.render(&view)?;
                let mut total = Vec::new();
                let mut passes: Vec<Vec<f64>> = vec![Vec::new(); Pass::ALL.len()];
                for _ in 0..frames {
                    let t = std::time::Instant::now();
                    r.render(&view)?;
                    total.push(t.elapsed().as_secs_f64() * 1e3);
                    for (k, (_, ms)) in r.pass_ms().iter().enumerate() {
                        passes[k].push(*ms);
                    }
                }
                total.sort_by(|a, b| a.total_cmp(b));
                let mut row = json!({
                    "what": format!("dam-break {size}²{}", if with_art { ", art" } else { "" }),
                    "particles": sim.particles().len(),
                    "size_px": size,
                    "workers": workers,
                    "art": with_art,
                    "median_ms": percentile(&total, 0.5),
                    "p95_ms": percentile(&total, 0.95),
                    "target_ms": if size == 512 { 3.0 } else { 6.0 },
                    "plan": r.plan().names(),
                });
                for (k, p) in Pass::ALL.iter().enumerate() {
                    let v = &mut passes[k];
                    v.sort_by(|a, b| a.total_cmp(b));
                    row[format!("{}_ms", p.name())] = json!(percentile(v, 0.5));
                }
                rows.push(row);
            }
        }
    }
    let report = json!({ "bench": "render", "machine": machine(), "rows": rows });
    if a.json {
        println!("{report}");
        return Ok(ExitCode::SUCCESS);
    }
    println!("caldera bench render — {}", machine());
    println!("the dam break, 32,768 particles; medians of {frames} frames (the background is cached between frames)");
    print!("{:<22} {:>7} {:>9} {:>7}", "output", "workers", "total_ms", "target");
    for p in Pass::ALL {
        print!(" {:>10}", p.name());
    }
    println!();
    for r in &rows {
        let (m, t) = (r["median_ms"].as_f64().unwrap_or(0.0), r["target_ms"].as_f64().unwrap_or(0.0));
        print!(
            "{:<22} {:>7} {:>9.3} {:>4} {}",
            r["what"].as_str().unwrap_or(""),
            r["workers"],
            m,
            t,
            if m <= t { "ok" } else { "NO" }
        );
        for p in Pass::ALL {
            print!(" {:>10.3}", r[format!("{}_ms", p.name())].as_f64().unwrap_or(0.0));
        }
        println!();
    }
    Ok(ExitCode::SUCCESS)
}
