//! Shared helpers: the brute-force distance reference, bitmap builders, running the binary.

use std::path::{Path, PathBuf};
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

/// The shipped files in the repository folder `dir` whose name ends in `.ext`, sorted.
pub fn shipped(dir: &str, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo(dir))
        .unwrap_or_else(|e| panic!("{dir}/: {e}"))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v
}

/// `caldera bench TARGET --quick --json`: it succeeds, and its rows.
pub fn bench_rows(target: &str) -> Vec<serde_json::Value> {
    let o = caldera(&["bench", target, "--quick", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(stdout(&o).trim()).expect("one JSON object");
    j["rows"].as_array().expect("rows").clone()
}

/// The repository root (for shipped files).
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

// ---------------------------------------------------------------------------------------------
// Reference images.

pub fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference")
}

pub fn blessing() -> bool {
    std::env::var_os("CALDERA_BLESS").is_some_and(|v| v == "1")
}

/// Premultiplied RGBA (tiny-skia's) to straight RGBA (PNG's).
pub fn straight(premul: &[u8]) -> Vec<u8> {
    premul
        .chunks_exact(4)
        .flat_map(|p| {
            let c = resvg::tiny_skia::PremultipliedColorU8::from_rgba(p[0], p[1], p[2], p[3])
                .map(|c| c.demultiply())
                .unwrap_or(resvg::tiny_skia::ColorU8::from_rgba(0, 0, 0, 0));
            [c.red(), c.green(), c.blue(), c.alpha()]
        })
        .collect()
}

/// Compares premultiplied RGBA `got` to the reference PNG `name`; on a mismatch writes `got` and a diff image
/// (red where they differ) beside the build's temporary files and fails naming them.
pub fn check_reference(name: &str, w: u32, h: u32, got: &[u8], channel: u8, tolerance: f64) {
    let path = reference_dir().join(name);
    if blessing() {
        std::fs::create_dir_all(reference_dir()).expect("reference dir");
        let png = caldera::terrain::encode_rgba_png(w as usize, h as usize, &straight(got));
        std::fs::write(&path, png).expect("write reference");
        eprintln!("blessed {}", path.display());
        return;
    }
    let want = resvg::tiny_skia::Pixmap::load_png(&path).unwrap_or_else(|e| {
        panic!("{}: cannot read the reference ({e}); run with CALDERA_BLESS=1 to create it", path.display())
    });
    assert_eq!((want.width(), want.height()), (w, h), "{name}: the reference has another size");
    let want = want.data();
    let mut diff = vec![0u8; got.len()];
    let mut differing = 0usize;
    for (i, (a, b)) in got.chunks_exact(4).zip(want.chunks_exact(4)).enumerate() {
        let bad = a.iter().zip(b).any(|(x, y)| x.abs_diff(*y) > channel);
        let grey = (a[0] as u16 + a[1] as u16 + a[2] as u16) / 6;
        let px = if bad { [255, 0, 0, 255] } else { [grey as u8, grey as u8, grey as u8, 255] };
        diff[i * 4..i * 4 + 4].copy_from_slice(&px);
        differing += bad as usize;
    }
    let share = differing as f64 / (w as f64 * h as f64);
    if share > tolerance {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reference-diffs");
        std::fs::create_dir_all(&out).expect("diff dir");
        let got_path = out.join(name);
        let diff_path = out.join(name.replace(".png", "-diff.png"));
        std::fs::write(&got_path, caldera::terrain::encode_rgba_png(w as usize, h as usize, &straight(got)))
            .expect("write");
        std::fs::write(&diff_path, caldera::terrain::encode_rgba_png(w as usize, h as usize, &diff)).expect("write");
        panic!(
            "{name}: {differing} pixels ({:.3} %) differ from the reference, more than {:.3} %; got {}, diff {} \
             (CALDERA_BLESS=1 regenerates the references after an intended change)",
            share * 100.0,
            tolerance * 100.0,
            got_path.display(),
            diff_path.display()
        );
    }
}
