//! `caldera raster INPUT... --out DIR [--size N] [--seed S]`: every input (an SVG template on its
//! preview target, or a stage script at its own size) stitched and rasterised to `DIR/NAME.png` (the wall bitmap)
//! and `DIR/NAME-art.png` (the art, 4× the size), in parallel; a progress bar on a terminal;
//! one bad input reports its error and the others are still written; exit 1 if any failed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use rayon::prelude::*;

use caldera::atomic_file::{AtomicOptions, write_atomic};
use caldera::raster::{art_frame, draw_art, paint_wall};
use caldera::stitch::{preview, stitch};
use caldera::template::Template;
use caldera::terrain::WallMap;

#[derive(clap::Args, Debug)]
pub struct RasterArgs {
    /// SVG templates (or stage scripts).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Where the PNGs go (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Side of the wall bitmap, px.
    #[arg(long, default_value_t = 256)]
    pub size: usize,
    /// Seed of the stitching.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

pub fn run(a: RasterArgs) -> anyhow::Result<ExitCode> {
    if !(16..=4096).contains(&a.size) {
        anyhow::bail!("--size {} is outside 16..=4096", a.size);
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let b = indicatif::ProgressBar::new(a.inputs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let results: Vec<(PathBuf, anyhow::Result<Vec<PathBuf>>)> = a
        .inputs
        .par_iter()
        .map(|input| {
            let r = one(input, &a);
            if let Some(b) = &bar {
                b.inc(1);
            }
            (input.clone(), r)
        })
        .collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut failed = 0;
    let mut written = 0;
    for (input, r) in &results {
        match r {
            Ok(files) => written += files.len(),
            Err(e) => {
                failed += 1;
                // Most errors name the input themselves ("FILE:LINE:COL: ...").
                let (name, m) = (input.display().to_string(), super::message(e));
                if m.contains(&name) { eprintln!("caldera: {m}") } else { eprintln!("caldera: {name}: {m}") }
            }
        }
    }
    println!(
        "raster: {}, {} written to {}, {failed} failed",
        super::counted(results.len(), "input"),
        super::counted(written, "file"),
        a.out.display()
    );
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

fn one(input: &Path, a: &RasterArgs) -> anyhow::Result<Vec<PathBuf>> {
    let stem = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "template".into());
    let wall_path = a.out.join(format!("{stem}.png"));
    let art_path = a.out.join(format!("{stem}-art.png"));
    let (wall, art) = match input.extension().and_then(|e| e.to_str()) {
        Some("svg") => {
            let t = Template::load(input)?;
            for w in &t.warnings {
                eprintln!("caldera: {}: warning: {w}", input.display());
            }
            let layout = stitch(&t, &preview(&t, a.size, a.seed))?;
            let mut wall = WallMap::new(a.size, a.size)?;
            paint_wall(&t, &layout, &mut wall);
            let mut art = art_frame(4 * a.size as u32, 4 * a.size as u32)?;
            draw_art(&t, &layout, 4.0, &mut art);
            (wall, art)
        }
        // A stage is rasterised at its own size (its recipe fixes it); the art at 4×.
        Some("rhai") => {
            let (s, world) = super::stage::load_and_build(input)?;
            let mut lib = caldera::stage::TemplateLibrary::for_stage(Some(input));
            let art = caldera::stage::art::draw(&s, &world, &mut lib, 4.0)?;
            (world.wall, art)
        }
        _ => anyhow::bail!("not an SVG template (.svg) or a stage script (.rhai)"),
    };
    write_atomic(&wall_path, &wall.encode_png(), AtomicOptions::default())
        .with_context(|| format!("writing {}", wall_path.display()))?;
    let png = art.encode_png().context("encoding the art")?;
    write_atomic(&art_path, &png, AtomicOptions::default())
        .with_context(|| format!("writing {}", art_path.display()))?;
    Ok(vec![wall_path, art_path])
}
