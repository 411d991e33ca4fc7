//! `caldera run (STAGE.rhai | --scene NAME) …`: a headless simulation with timings, a state hash,
//! JSON and frames on request.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use caldera::atomic_file::{AtomicOptions, write_atomic};
use caldera::fluid::{Job, Sim, scenes};
use caldera::render::{Overlays, RenderSettings, Renderer, View, dots};
use serde_json::json;

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// A stage script.
    pub stage: Option<PathBuf>,
    /// A built-in scene instead of a stage (see the README for the list).
    #[arg(long, conflicts_with = "stage")]
    pub scene: Option<String>,
    /// Frames to run (1/60 s each).
    #[arg(long, default_value_t = 600)]
    pub frames: u64,
    /// Worker threads ("SPUs"); default: the stage's setting.
    #[arg(long)]
    pub workers: Option<usize>,
    /// Substeps per frame; default: the stage's setting.
    #[arg(long)]
    pub substeps: Option<u32>,
    /// Seed; default: the stage's setting.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write the last frame as PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Write every K-th frame into this directory (frame-000000.png, …).
    #[arg(long)]
    pub frames_dir: Option<PathBuf>,
    /// With --frames-dir: write frame 0, K, 2K, … (K at least 1).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Width of the written frames, px (the height keeps the stage's aspect), at most 4096.
    #[arg(long, default_value_t = 512)]
    pub size: usize,
    /// Write the debug view (particles as dots over the wall bitmap) instead of the rendered one.
    #[arg(long)]
    pub dots: bool,
    /// Overlays on the rendered frames, comma-separated: wall, field, grid, particles, temperature.
    #[arg(long, value_delimiter = ',')]
    pub overlay: Vec<String>,
    /// Print `state-hash: <hex>` over the final particle state.
    #[arg(long)]
    pub hash: bool,
    /// Print one JSON object at the end.
    #[arg(long)]
    pub json: bool,
}

fn median(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let name;
    let mut art = None;
    let mut scene = match (&a.stage, &a.scene) {
        (Some(path), _) => {
            let (s, world) = super::stage::load_and_build(path)?;
            name = s.name.clone();
            let scene = world.scene.clone();
            let lib = std::cell::RefCell::new(caldera::stage::TemplateLibrary::for_stage(Some(path)));
            art = Some((s, world, lib));
            scene
        }
        (None, Some(s)) => {
            name = s.clone();
            scenes::by_name(s, a.seed.unwrap_or(1))?
        }
        (None, None) => anyhow::bail!("give a stage script or --scene NAME (one of {})", scenes::NAMES.join(", ")),
    };
    if let Some(w) = a.workers {
        scene.settings.workers = w;
    }
    if let Some(s) = a.substeps {
        scene.settings.substeps = s;
    }
    if let Some(s) = a.seed {
        scene.settings.seed = s;
    }
    let mut sim: Sim = scene.into_sim()?;
    if let Some(dir) = &a.frames_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let (ww, wh) = (sim.wall().width(), sim.wall().height());
    let (out_w, out_h) = (a.size, (a.size * wh).div_ceil(ww).max(1));
    let wants_frames = a.png.is_some() || a.frames_dir.is_some();
    let mut overlays = Overlays::default();
    for o in &a.overlay {
        match o.as_str() {
            "wall" => overlays.wall = true,
            "field" => overlays.field = true,
            "grid" => overlays.grid_cell = sim.settings().cell_size,
            "particles" => overlays.particles = true,
            "temperature" => overlays.temperature = true,
            other => anyhow::bail!("unknown overlay '{other}' (wall, field, grid, particles, temperature)"),
        }
    }
    let mut renderer = if wants_frames && !a.dots {
        let settings =
            RenderSettings { workers: sim.settings().workers.clamp(1, 64), overlays, ..RenderSettings::default() };
        Some(Renderer::new(settings, out_w, out_h)?)
    } else {
        None
    };
    if wants_frames && a.dots && !(16..=4096).contains(&a.size) {
        anyhow::bail!("--size {} is outside 16..=4096", a.size);
    }
    let art_pixmap = match (&art, &renderer) {
        (Some((stage, world, lib)), Some(_)) => {
            let mut lib = lib.borrow_mut();
            Some(caldera::stage::art::draw(stage, world, &mut lib, out_w as f32 / ww as f32)?)
        }
        _ => None,
    };
    let art_bytes: Option<Vec<u8>> = art_pixmap
        .as_ref()
        .and_then(|p| (p.width() as usize == out_w && p.height() as usize == out_h).then(|| p.data().to_vec()));
    let draw = |sim: &Sim, renderer: &mut Option<Renderer>| -> anyhow::Result<Vec<u8>> {
        Ok(match renderer {
            Some(r) => r.render(&View::of(sim, art_bytes.as_deref()))?.encode_png(),
            None => dots::draw(sim, (a.size / ww).max(1)).encode_png(),
        })
    };
    let progress = (!a.json && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let bar = indicatif::ProgressBar::new(a.frames);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {per_sec} eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    });
    let mut frame_ms = Vec::with_capacity(a.frames as usize);
    let mut jobs: Vec<Vec<f64>> = vec![Vec::with_capacity(a.frames as usize); Job::ALL.len()];
    let mut deleted = 0usize;
    let mut spawned = 0usize;
    let mut last_png = None;
    for f in 0..a.frames {
        let report = sim.step();
        deleted += report.deleted;
        spawned += report.spawned;
        frame_ms.push(sim.timing().frame_ms);
        for (k, j) in jobs.iter_mut().enumerate() {
            j.push(sim.timing().job_ms[k]);
        }
        let to_dir = a.frames_dir.as_ref().filter(|_| f % a.every == 0);
        // The last frames are rendered in turn so that the afterimage of the picture written
        // with --png has its history.
        let warm_last = a.png.is_some() && f + 8 >= a.frames;
        if to_dir.is_some() || warm_last {
            let png = draw(&sim, &mut renderer)?;
            if let Some(dir) = to_dir {
                let path = dir.join(format!("frame-{f:06}.png"));
                write_atomic(&path, &png, AtomicOptions::default())
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            last_png = Some(png);
        }
        if let Some(b) = &progress {
            b.inc(1);
        }
    }
    if let Some(b) = progress {
        b.finish_and_clear();
    }
    if let Some(png) = &a.png {
        let bytes = match last_png {
            Some(b) => b,
            None => draw(&sim, &mut renderer)?,
        };
        write_atomic(png, &bytes, AtomicOptions::default()).with_context(|| format!("writing {}", png.display()))?;
    }
    let stats = sim.stats();
    let hash = sim.particles().state_hash();
    if a.hash {
        println!("state-hash: {hash:016x}");
    }
    if a.json {
        let ev = sim.event_counts();
        let materials: serde_json::Map<String, serde_json::Value> = sim
            .materials()
            .iter()
            .zip(sim.material_counts())
            .filter(|(_, n)| **n > 0)
            .map(|((_, m), n)| (m.name.clone(), json!(n)))
            .collect();
        let jobs_ms: serde_json::Map<String, serde_json::Value> =
            Job::ALL.iter().zip(jobs.iter_mut()).map(|(j, v)| (j.name().to_string(), json!(median(v, 0.5)))).collect();
        let timeline: Vec<_> = sim
            .timing()
            .packets
            .iter()
            .map(|r| json!({"job": r.job.name(), "worker": r.worker, "start_us": r.start_ns as f64 / 1e3, "end_us": r.end_ns as f64 / 1e3, "items": r.items}))
            .collect();
        let j = json!({
            "scene": name,
            "frames": a.frames,
            "particles": stats.particles,
            "nan_particles": stats.nan_particles,
            "inside_walls": stats.inside_walls,
            "max_speed": stats.max_speed,
            "kinetic_energy": stats.kinetic_energy,
            "frame_ms_median": median(&mut frame_ms.clone(), 0.5),
            "frame_ms_p95": median(&mut frame_ms, 0.95),
            "jobs_ms": jobs_ms,
            "events": {
                "motion": ev.motion,
                "contact_begin": ev.contact_begin,
                "contact_end": ev.contact_end,
                "spawned": spawned,
                "deleted": deleted,
            },
            "effects": sim.plan().names(),
            "materials": materials,
            "terrain_edits": sim.terrain_edits(),
            "workers": sim.settings().workers,
            "substeps": sim.settings().substeps,
            "seed": sim.settings().seed,
            "state_hash": format!("{hash:016x}"),
            "timeline": timeline,
        });
        println!("{j}");
    } else if !a.hash {
        println!(
            "{name}: {}, {}, frame median {:.3} ms, {} non-finite, {} inside walls, max speed {:.2} px/frame",
            super::counted(a.frames as usize, "frame"),
            super::counted(stats.particles, "particle"),
            median(&mut frame_ms, 0.5),
            stats.nan_particles,
            stats.inside_walls,
            stats.max_speed
        );
    }
    Ok(ExitCode::SUCCESS)
}
