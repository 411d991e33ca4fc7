//! `caldera field WALL.png [--algo A] [--band R] [--out F.pfm] [--png F.png]`: one field, timed.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use caldera::field::{Algorithm, FieldEngine, FieldSettings, PICTURE_LEVELS_PER_PX};
use caldera::terrain::WallMap;

#[derive(clap::Args, Debug)]
pub struct FieldArgs {
    /// The wall bitmap (PNG; wall where grey >= 128).
    pub wall: PathBuf,
    /// Algorithm: manhattan, chamfer-3-4, chamfer-5-7-11, chamfer-7x7, euclid-3x3,
    /// dead-reckoning, jfa, jfa+1, 1+jfa, exact.
    #[arg(long, default_value = "exact")]
    pub algo: String,
    /// Clamp the field to ±R px (default: the full field).
    #[arg(long)]
    pub band: Option<f32>,
    /// Write the field as PFM (f32 px, positive inside walls).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the talk's 8-bit picture (128 on the border, 8 levels per px).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Print one JSON object instead of a line of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: FieldArgs) -> anyhow::Result<ExitCode> {
    let algo: Algorithm = a.algo.parse()?;
    let settings = FieldSettings::new(algo, a.band)?;
    let wall = WallMap::load_png(&a.wall)?;
    let mut engine = FieldEngine::new(settings)?;
    let t = Instant::now();
    let field = engine.compute(&wall);
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if let Some(out) = &a.out {
        // The library's error names the file and the cause.
        field.save_pfm(out)?;
    }
    if let Some(png) = &a.png {
        field.save_picture_png(png)?;
    }
    let (min, max) = field.values().iter().fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if a.json {
        let j = serde_json::json!({
            "wall": a.wall.display().to_string(),
            "width": wall.width(),
            "height": wall.height(),
            "algorithm": algo.name(),
            "band_px": a.band,
            "compute_ms": ms,
            "min_px": min,
            "max_px": max,
            "out": a.out.as_ref().map(|p| p.display().to_string()),
            "png": a.png.as_ref().map(|p| p.display().to_string()),
            "png_levels_per_px": PICTURE_LEVELS_PER_PX,
        });
        println!("{j}");
    } else {
        println!(
            "{}: {}x{} {} in {ms:.3} ms, field from {min:.2} to {max:.2} px{}{}",
            a.wall.display(),
            wall.width(),
            wall.height(),
            algo,
            a.out.as_ref().map_or(String::new(), |p| format!(", PFM {}", p.display())),
            a.png.as_ref().map_or(String::new(), |p| format!(", PNG {}", p.display())),
        );
    }
    Ok(ExitCode::SUCCESS)
}
