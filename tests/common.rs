//! Shared helpers: the brute-force distance reference, bitmap builders, running the binary.

use std::path::PathBuf;
use std::process::{Command, Output};

use caldera::terrain::{WallMap, material};

/// The contract's reference, by brute force in f64: for every pixel the centre-to-centre distance
/// to the nearest pixel of the other class, as `±(d - 0.5)`, clamped to `±sat`.
pub fn brute_force(wall: &WallMap, sat: f64) -> Vec<f64> {
    let (w, h) = (wall.width(), wall.height());
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let c = wall.get(x, y) != 0;
            let mut best = f64::INFINITY;
            for qy in 0..h {
                for qx in 0..w {
                    if (wall.get(qx, qy) != 0) != c {
                        let d = ((x as f64 - qx as f64).powi(2) + (y as f64 - qy as f64).powi(2)).sqrt();
                        best = best.min(d);
                    }
                }
            }
            let v = (best - 0.5).min(sat);
            out[y * w + x] = if c { v } else { -v };
        }
    }
    out
}

/// A map from rows of text: `#` wall, anything else free.
pub fn map_from(rows: &[&str]) -> WallMap {
    let h = rows.len();
    let w = rows[0].len();
    let cells = rows.iter().flat_map(|r| r.bytes().map(|b| if b == b'#' { material::ROCK } else { 0 })).collect();
    WallMap::from_cells(w, h, cells).expect("valid test map")
}

/// A map from a predicate on pixel coordinates.
pub fn map_where(w: usize, h: usize, mut wall: impl FnMut(usize, usize) -> bool) -> WallMap {
    let mut cells = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            if wall(x, y) {
                cells[y * w + x] = material::ROCK;
            }
        }
    }
    WallMap::from_cells(w, h, cells).expect("valid test map")
}

/// A fresh, empty temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caldera-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Runs the `caldera` binary with `args`.
pub fn caldera(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caldera")).args(args).output().expect("run caldera")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The repository root (for shipped files).
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}
