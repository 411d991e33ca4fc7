//! `caldera check STAGE...` and `caldera fmt STAGE... [--check]`: load every stage (and build its
//! world, so unknown templates are caught), report `file:line:col` errors; fmt rewrites each in
//! canonical form (atomically, keeping a `.bak`), or with `--check` only says which are not.

use std::path::Path;
use std::process::ExitCode;

use super::counted;
use caldera::stage::{self, Stage, StageError, TemplateLibrary};

/// Loads `path` and builds its world (the wall bitmap and particles, no simulation).
pub fn load_and_build(path: &Path) -> Result<(Stage, stage::World), StageError> {
    let s = stage::load(path)?;
    let mut lib = TemplateLibrary::for_stage(Some(path));
    let world = stage::build(&s, &mut lib, path.parent()).map_err(|e| match e {
        StageError::Build { stage, message } => {
            StageError::Incomplete { file: path.to_path_buf(), message: format!("stage '{stage}': {message}") }
        }
        other => other,
    })?;
    Ok((s, world))
}

pub fn check(stages: &[std::path::PathBuf]) -> anyhow::Result<ExitCode> {
    let mut failed = 0;
    for p in stages {
        match load_and_build(p) {
            Ok((s, w)) => println!(
                "ok: {}: '{}', {}×{}, {}, {}, {}, {}",
                p.display(),
                s.name,
                s.width,
                s.height,
                counted(s.terrain.len(), "terrain operation"),
                counted(w.scene.particles.len(), "particle"),
                counted(s.emitters.len(), "emitter"),
                counted(s.things.len(), "thing")
            ),
            Err(e) => {
                failed += 1;
                eprintln!("{e}");
            }
        }
    }
    if stages.len() > 1 {
        println!("check: {}, {failed} failed", counted(stages.len(), "stage"));
    }
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

pub fn fmt(stages: &[std::path::PathBuf], check_only: bool) -> anyhow::Result<ExitCode> {
    let (mut failed, mut changed) = (0, 0);
    for p in stages {
        let result = (|| -> Result<bool, StageError> {
            let text = std::fs::read_to_string(p).map_err(|source| StageError::Read { file: p.clone(), source })?;
            let s = stage::from_str(p, &text)?;
            let canonical = stage::to_script(&s)?;
            if canonical == text {
                return Ok(false);
            }
            if !check_only {
                stage::save(&s, p)?;
            }
            Ok(true)
        })();
        match result {
            Ok(false) => {}
            Ok(true) => {
                changed += 1;
                println!("{}: {}", p.display(), if check_only { "not in canonical form" } else { "rewritten" });
            }
            Err(e) => {
                failed += 1;
                eprintln!("{e}");
            }
        }
    }
    println!(
        "fmt: {}, {changed} {}, {failed} failed",
        counted(stages.len(), "stage"),
        if check_only { "not canonical" } else { "rewritten" }
    );
    Ok(if failed > 0 || (check_only && changed > 0) { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
