//! `caldera bench render`: the metaball renderer on the dam break (32,768 particles, after 60
//! frames of flow) at 512² and 1024² output, 1 and 2 workers: median time per pass and in total,
//! with flat walls and with terrain art behind.

use std::process::ExitCode;

use caldera::fluid::scenes;
use caldera::render::{Pass, RenderSettings, Renderer, View};
use serde_json::{Value, json};

use super::BenchArgs;
use super::timing::{machine, median, percentile};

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
                    row[format!("{}_ms", p.name())] = json!(median(&mut passes[k]));
                }
                rows.push(row);
            }
        }
    }
    rows.push(editor_frames(if a.quick { 10 } else { 120 })?);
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
    for r in rows.iter().filter(|r| r["size_px"].is_number()) {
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
    if let Some(e) = rows.iter().find(|r| r["what"] == "editor") {
        let f = |k: &str| e[k].as_f64().unwrap_or(0.0);
        println!(
            "\neditor, headless, levels/bench-32k.rhai running at 1280×800: simulation + render {:.3} ms median \
             (p95 {:.3}; step {:.3} + render {:.3}), target ≤ {} ms {}; whole frame with egui ui and tessellation \
             {:.3} ms (p95 {:.3}, {} FPS; 60 FPS needs ≤ 16.7) {}",
            f("sim_render_ms"),
            f("sim_render_p95_ms"),
            f("step_ms"),
            f("render_ms"),
            f("target_ms"),
            if f("sim_render_ms") <= f("target_ms") { "ok" } else { "NO" },
            f("median_ms"),
            f("p95_ms"),
            (1000.0 / f("median_ms")).round(),
            if f("median_ms") <= 1000.0 / 60.0 { "ok" } else { "NO" }
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The editor's own frame, headless: `logic()` (one simulation step and its render) and `ui()`
/// on a 1280×800 screen, then egui's tessellation — everything but the GPU's drawing.
fn editor_frames(frames: usize) -> anyhow::Result<Value> {
    use caldera::editor::EditorApp;
    let stage = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("levels/bench-32k.rhai");
    let stage = if stage.is_file() { stage } else { std::path::PathBuf::from("levels/bench-32k.rhai") };
    let recovery = std::env::temp_dir().join(format!("caldera-bench-recovery-{}.rhai", std::process::id()));
    let mut app = EditorApp::new(Some(&stage), recovery.clone());
    app.toggle_run();
    let ctx = egui::Context::default();
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::Vec2::new(1280.0, 800.0))),
        ..Default::default()
    };
    let mut total = Vec::new();
    let (mut step, mut render, mut ui, mut sim_render) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..frames + 10 {
        let t = std::time::Instant::now();
        let out = ctx.run_ui(input(), |u| {
            let c = u.ctx().clone();
            app.logic(&c);
            app.ui(u);
        });
        let _meshes = ctx.tessellate(out.shapes, out.pixels_per_point);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        if k >= 10 {
            total.push(ms);
            step.push(app.rt.step_ms);
            render.push(app.rt.render_ms);
            sim_render.push(app.rt.step_ms + app.rt.render_ms);
            ui.push(ms - app.rt.step_ms - app.rt.render_ms);
        }
    }
    let _ = std::fs::remove_file(&recovery);
    let mut sorted = total.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    // The measure: what the simulation and the renderer take of a frame.
    sim_render.sort_by(|a, b| a.total_cmp(b));
    Ok(json!({
        "what": "editor",
        "stage": "levels/bench-32k.rhai",
        "particles": app.rt.sim.as_ref().map_or(0, |s| s.particles().len()),
        "frames": frames,
        "median_ms": percentile(&sorted, 0.5),
        "p95_ms": percentile(&sorted, 0.95),
        "sim_render_ms": percentile(&sim_render, 0.5),
        "sim_render_p95_ms": percentile(&sim_render, 0.95),
        "step_ms": median(&mut step),
        "render_ms": median(&mut render),
        "ui_ms": median(&mut ui),
        "target_ms": 8.0,
    }))
}
