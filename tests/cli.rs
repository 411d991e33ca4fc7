//! The command line: exit codes and messages of every subcommand.

use caldera::field::DistanceField;

use crate::common::{bench_rows, caldera, repo, shipped, stderr, stdout, temp_dir};

#[test]
fn field_writes_pfm_and_picture() {
    let dir = temp_dir("cli-field");
    let (pfm, png) = (dir.join("f.pfm"), dir.join("f.png"));
    let wall = repo("tests/data/cave256.png");
    let o = caldera(&[
        "field",
        wall.to_str().unwrap(),
        "--algo",
        "chamfer-5-7-11",
        "--out",
        pfm.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("chamfer-5-7-11"));
    let f = DistanceField::load_pfm(&pfm).unwrap();
    assert_eq!((f.width(), f.height()), (256, 256));
    let pic = caldera::terrain::WallMap::load_png(&png).unwrap();
    assert_eq!(pic.width(), 256);
}

#[test]
fn field_json_names_the_algorithm_and_time() {
    let wall = repo("tests/data/cave256.png");
    let o = caldera(&["field", wall.to_str().unwrap(), "--algo", "jfa+1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(j["algorithm"], "jfa+1");
    assert!(j["compute_ms"].as_f64().unwrap() > 0.0);
}

#[test]
fn field_bad_input_exits_1_and_names_the_file() {
    let dir = temp_dir("cli-field-bad");
    let not_png = dir.join("notes.png");
    std::fs::write(&not_png, "not an image").unwrap();
    let empty = dir.join("empty.png");
    std::fs::write(&empty, "").unwrap();
    for (path, needle) in [(dir.join("missing.png"), "missing.png"), (not_png, "notes.png"), (empty, "empty.png")] {
        let o = caldera(&["field", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
    let wall = repo("tests/data/cave256.png");
    let o = caldera(&["field", wall.to_str().unwrap(), "--algo", "nope"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("unknown distance-field algorithm 'nope'"));
    let o = caldera(&["field", wall.to_str().unwrap(), "--band=-2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("band"));
    // Writing into a directory that does not exist fails cleanly.
    let o = caldera(&["field", wall.to_str().unwrap(), "--out", dir.join("no/such/dir/f.pfm").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("f.pfm"), "{}", stderr(&o));
}

#[test]
fn an_unreadable_input_is_named_once_with_its_cause_once() {
    let o = caldera(&["run", "/nonexistent/stage.rhai", "--frames", "1"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("/nonexistent/stage.rhai: cannot read"), "{e}");
    assert_eq!(e.matches("No such file or directory").count(), 1, "the cause is repeated: {e}");
    // Nor is the file named twice, where the command's own words would name it again.
    let out = temp_dir("cli-named-once");
    let o = caldera(&["raster", "/nonexistent/t.svg", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(&o).matches("/nonexistent/t.svg").count(), 1, "{}", stderr(&o));
    let o = caldera(&["field", repo("tests/data/cave256.png").to_str().unwrap(), "--out", "/proc/caldera.pfm"]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(&o).matches("/proc/caldera.pfm").count(), 1, "{}", stderr(&o));
    let o = caldera(&["fmt", "--check", "/nonexistent/s.rhai"]);
    assert!(stdout(&o).contains("fmt: 1 stage, 0 not canonical, 1 failed"), "{}", stdout(&o));
}

#[cfg(unix)]
#[test]
fn an_input_that_does_not_end_is_refused_at_its_size_limit() {
    // /dev/zero reports no size and never ends: each loader stops at its cap instead of reading
    // until memory runs out. Should a loader lose its cap, the child runs out of its 4 GiB of
    // address space and fails this test, rather than eating the machine's memory.
    let capped = |args: &[&str]| {
        use std::os::unix::process::CommandExt;
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_caldera"));
        c.args(args);
        // SAFETY: setrlimit is async-signal-safe and touches only the child's own limits.
        unsafe {
            c.pre_exec(|| {
                let lim = libc::rlimit { rlim_cur: 4 << 30, rlim_max: 4 << 30 };
                if libc::setrlimit(libc::RLIMIT_AS, &lim) == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
            });
        }
        c.output().expect("run caldera")
    };
    for (args, limit) in [
        (&["check", "/dev/zero"][..], "limit for a stage script"),
        (&["run", "/dev/zero", "--frames", "1"], "limit for a stage script"),
        (&["field", "/dev/zero"], "limit for a wall PNG"),
    ] {
        let o = capped(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(
            stderr(&o).contains("/dev/zero: cannot read: more than the") && stderr(&o).contains(limit),
            "{args:?}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn bad_command_lines_exit_2() {
    for args in [
        &["frobnicate"][..],
        &["field"],
        &["bench", "nothing"],
        &["field", "x.png", "--no-such-flag"],
        // Nothing can be made under /proc: a parser that let 0 through fails to write, not pass.
        &["run", "--scene", "pile-up", "--frames", "1", "--frames-dir", "/proc/caldera-frames", "--every", "0"],
    ] {
        let o = caldera(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn bench_field_quick_json_has_rows_with_units() {
    let rows = bench_rows("field");
    // 11 settings × 2 sizes of full computes, 7 incremental algorithms × 2 brushes.
    assert_eq!(rows.iter().filter(|r| r["what"] == "full").count(), 22);
    assert_eq!(rows.iter().filter(|r| r["what"] == "incremental").count(), 14);
    // How exact scales on the 256² cave tiled 2 × 2, beside its 256² time.
    let scaling: Vec<_> = rows.iter().filter(|r| r["what"] == "scaling").collect();
    assert_eq!(scaling.len(), 1);
    assert_eq!((scaling[0]["algorithm"].as_str(), scaling[0]["size_px"].as_u64()), (Some("exact"), Some(512)));
    assert!(scaling[0]["median_256_us"].as_f64().unwrap() > 0.0 && scaling[0]["ratio_to_256"].as_f64().unwrap() > 0.0);
    // Exact by the envelope on every row, linear in the pixels, on both caves.
    let linear: Vec<_> = rows.iter().filter(|r| r["what"] == "linear").collect();
    assert_eq!(linear.len(), 1);
    assert_eq!((linear[0]["algorithm"].as_str(), linear[0]["size_px"].as_u64()), (Some("exact"), Some(512)));
    for k in ["median_us", "median_256_us", "ratio_to_256"] {
        assert!(linear[0][k].as_f64().unwrap() > 0.0, "{k}: {}", linear[0]);
    }
    // How far exact's row search looks: the 512² cave's distances are about twice the 256² one's.
    let reach: Vec<_> = rows.iter().filter(|r| r["what"] == "reach").collect();
    assert_eq!(reach.len(), 1);
    let r = reach[0];
    assert_eq!((r["chunk_px"].as_u64(), r["size_px"].as_u64()), (Some(32), Some(512)));
    let f = |k: &str| r[k].as_f64().unwrap();
    // A chunk's farthest pixel is at least as far as the mean one.
    assert!(f("chunk_reach_256_px") >= f("mean_abs_d_256_px") && f("chunk_reach_px") >= f("mean_abs_d_px"), "{r}");
    // Same shapes twice as fine: the mean distance doubles (2.01 measured; ±10 % for what the
    // grid rounds, the 512² cave being drawn anew, not scaled).
    let mean_growth = f("mean_abs_d_px") / f("mean_abs_d_256_px");
    assert!((1.8..2.2).contains(&mean_growth), "{r}");
    // The chunks' reach grows, by less (1.68 measured): a chunk spans half as much of the shapes.
    assert!(f("ratio_to_256") > 1.2 && f("ratio_to_256") < mean_growth, "{r}");
    // The JFA's passes alone, per pixel and pass: 9 passes at 512² against 8 at 256², so
    // 4 × 9/8 the work.
    let passes: Vec<_> = rows.iter().filter(|r| r["what"] == "jfa_passes").collect();
    assert_eq!(passes.len(), 1);
    let p = passes[0];
    assert_eq!((p["passes_256"].as_u64(), p["passes"].as_u64(), p["size_px"].as_u64()), (Some(8), Some(9), Some(512)));
    assert_eq!(p["pixels_and_passes_ratio"].as_f64(), Some(4.5));
    for k in ["median_256_us", "ns_per_px_pass", "ns_per_px_pass_256", "ratio_to_256"] {
        assert!(p[k].as_f64().unwrap() > 0.0, "{k}: {p}");
    }
    // Dead reckoning's sweeps in each form this CPU runs but does not take, on both caves.
    let others = caldera::field::DrSweeps::available().len() - 1;
    let sweeps: Vec<_> = rows.iter().filter(|r| r["what"] == "sweeps").collect();
    assert_eq!(sweeps.len(), 2 * others);
    for r in &sweeps {
        assert_ne!(r["form"], r["default_form"], "{r}");
        for k in ["median_us", "default_median_us"] {
            assert!(r[k].as_f64().unwrap() > 0.0, "{k}: {r}");
        }
    }
    // The JFA family's 512² rows carry their two-thread ratio too; no other row has one.
    for r in rows.iter().filter(|r| r["what"] == "full") {
        let jfa = r["algorithm"].as_str().unwrap().contains("jfa");
        let want = jfa && r["size_px"] == 512;
        assert_eq!(r["ratio_2_threads_to_256"].as_f64().is_some(), want, "{r}");
    }
    // Every timed row has its time (the reach row holds distances).
    for r in rows.iter().filter(|r| r["what"] != "reach") {
        assert!(r["median_us"].as_f64().unwrap() > 0.0, "{r}");
    }
    let exact = rows.iter().find(|r| r["algorithm"] == "exact" && r["size_px"] == 256).unwrap();
    assert_eq!(exact["max_err_px"].as_f64(), Some(0.0));
    assert!(rows.iter().all(|r| r["what"] != "full" || r["wrong_sign_share"].as_f64() == Some(0.0)));
}

#[test]
fn bench_field_plot_is_an_svg_with_every_algorithm() {
    let dir = temp_dir("cli-plot");
    let svg = dir.join("acc.svg");
    let o = caldera(&["bench", "field", "--quick", "--plot", svg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.starts_with("<svg"));
    for name in caldera::field::Algorithm::names() {
        assert!(s.contains(&format!(">{name}<")), "{name} missing from the plot");
    }
}

#[test]
fn run_hash_is_the_same_for_any_worker_count() {
    let hash = |workers: &str| {
        let o = caldera(&["run", "--scene", "pile-up", "--frames", "40", "--workers", workers, "--hash"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = stdout(&o);
        assert!(out.starts_with("state-hash: ") && out.trim().len() == "state-hash: ".len() + 16, "{out}");
        out
    };
    let one = hash("1");
    assert_eq!(hash("3"), one);
    assert_eq!(hash("8"), one);
}

#[test]
fn run_json_reports_the_contract_fields_and_a_frame_png() {
    let dir = temp_dir("cli-run");
    let png = dir.join("last.png");
    let frames = dir.join("frames");
    let o = caldera(&[
        "run",
        "--scene",
        "jet-thin-wall",
        "--frames",
        "30",
        "--workers",
        "2",
        "--json",
        "--png",
        png.to_str().unwrap(),
        "--frames-dir",
        frames.to_str().unwrap(),
        "--every",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    for key in [
        "frames",
        "particles",
        "nan_particles",
        "inside_walls",
        "max_speed",
        "kinetic_energy",
        "frame_ms_median",
        "frame_ms_p95",
        "jobs_ms",
        "events",
    ] {
        assert!(j.get(key).is_some(), "missing {key}: {j}");
    }
    assert_eq!(j["frames"], 30);
    assert_eq!(j["nan_particles"], 0);
    assert!(j["particles"].as_u64().unwrap() > 100, "the jet emitted");
    for job in ["collide", "gather", "pressure", "update", "compact", "grid"] {
        assert!(j["jobs_ms"][job].as_f64().is_some(), "no time for {job}");
    }
    assert!(!j["timeline"].as_array().unwrap().is_empty());
    assert!(caldera::terrain::WallMap::load_png(&png).is_ok(), "the frame is a PNG");
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 3, "frames 0, 10, 20");
}

#[test]
fn run_prints_a_summary_line() {
    let o = caldera(&["run", "--scene", "pile-up", "--frames", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("pile-up: 1 frame, 1000 particles, frame median "), "{}", stdout(&o));
    assert!(stdout(&o).contains(" 0 non-finite, 0 inside walls, max speed "), "{}", stdout(&o));
}

#[test]
fn run_with_bad_input_exits_1() {
    let o = caldera(&["run", "--scene", "no-such-scene"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("unknown scene 'no-such-scene'"), "{}", stderr(&o));
    let o = caldera(&["run", "--scene", "pile-up", "--frames", "2", "--workers", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("workers"), "{}", stderr(&o));
    let o = caldera(&["run"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn raster_writes_a_bitmap_and_art_per_template() {
    let dir = temp_dir("cli-raster");
    let out = dir.join("out");
    let inputs: Vec<String> = shipped("templates", "svg").iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let mut args = vec!["raster"];
    args.extend(inputs.iter().map(|s| s.as_str()));
    args.extend(["--out", out.to_str().unwrap(), "--size", "128", "--seed", "3"]);
    let o = caldera(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains(&format!("{} inputs, {} files written", inputs.len(), 2 * inputs.len())),
        "{}",
        stdout(&o)
    );
    let wall = caldera::terrain::WallMap::load_png(&out.join("rock-surface.png")).unwrap();
    assert_eq!((wall.width(), wall.height()), (128, 128));
    assert!(wall.cells().contains(&caldera::terrain::material::ROCK), "no rock painted");
    let ice = caldera::terrain::WallMap::load_png(&out.join("ice-crystals.png")).unwrap();
    assert!(ice.cells().contains(&caldera::terrain::material::ICE), "the ice template paints ice");
    let art = resvg::tiny_skia::Pixmap::load_png(out.join("rock-surface-art.png")).unwrap();
    assert_eq!((art.width(), art.height()), (512, 512));
    // The same seed writes the same bitmap again.
    let again = dir.join("again");
    let o = caldera(&["raster", &inputs[0], "--out", again.to_str().unwrap(), "--size", "128", "--seed", "3"]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("raster: 1 input, 2 files written to"), "{}", stdout(&o));
    let name = std::path::Path::new(&inputs[0]).file_stem().unwrap().to_string_lossy().into_owned();
    let (a, b) = (
        std::fs::read(out.join(format!("{name}.png"))).unwrap(),
        std::fs::read(again.join(format!("{name}.png"))).unwrap(),
    );
    assert_eq!(a, b, "the same seed wrote a different bitmap");
}

#[test]
fn raster_reports_a_bad_input_and_still_writes_the_others() {
    let dir = temp_dir("cli-raster-bad");
    let bad = dir.join("broken.svg");
    std::fs::write(&bad, "<svg xmlns=\"http://www.w3.org/2000/svg\"><g>").unwrap();
    let good = repo("templates/pebbles.svg");
    let out = dir.join("out");
    let o = caldera(&["raster", bad.to_str().unwrap(), good.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("broken.svg:1:"), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 inputs, 2 files written") && stdout(&o).contains("1 failed"), "{}", stdout(&o));
    assert!(out.join("pebbles.png").exists() && out.join("pebbles-art.png").exists());
    assert!(!out.join("broken.png").exists());
    // Impossible settings and unknown inputs.
    let o = caldera(&["raster", good.to_str().unwrap(), "--out", out.to_str().unwrap(), "--size", "100000"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--size"), "{}", stderr(&o));
    let o = caldera(&["raster", dir.join("missing.svg").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.svg"), "{}", stderr(&o));
}

#[test]
fn bench_raster_quick_json_reports_the_targets() {
    let rows = bench_rows("raster");
    assert!(rows.len() >= 5);
    assert!(rows.iter().any(|r| r["target_ms"] == 10.0 && r["median_ms"].as_f64().unwrap() > 0.0));
    assert!(rows.iter().any(|r| r["target_s"] == 2.0 && r["median_s"].as_f64().unwrap() > 0.0));
}

#[test]
fn check_passes_every_shipped_level_and_fails_a_broken_one_at_its_place() {
    let levels: Vec<String> = shipped("levels", "rhai").iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let mut args = vec!["check"];
    args.extend(levels.iter().map(|s| s.as_str()));
    let o = caldera(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains(&format!("check: {} stages, 0 failed", levels.len())), "{}", stdout(&o));
    // The default stage has one emitter: counts are singular at 1.
    assert!(
        stdout(&o).contains(
            "levels/default.rhai: 'First cave', 256×256, 9 terrain operations, 3157 particles, 1 emitter, 3 things"
        ),
        "{}",
        stdout(&o)
    );
    let mut args = vec!["fmt", "--check"];
    args.extend(levels.iter().map(|s| s.as_str()));
    let o = caldera(&args);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));

    let dir = temp_dir("cli-check");
    let bad = dir.join("bad.rhai");
    std::fs::write(&bad, "stage(\"b\", 256, 256);\nrect(\"rock\", 0, 0, 10, 10);\nfluid_rect(\"lava\", 1, 2, 3, 4);\n")
        .unwrap();
    let o = caldera(&["check", bad.to_str().unwrap(), &levels[0]]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.rhai:3:1: unknown fluid material 'lava'"), "{}", stderr(&o));
    assert!(stdout(&o).contains("1 failed"), "{}", stdout(&o));
    // A template that does not exist is caught by check too (it builds the world).
    let missing = dir.join("missing.rhai");
    std::fs::write(&missing, "stage(\"m\", 256, 256);\ntemplate(\"no-such-template\", point(1, 2));\n").unwrap();
    let o = caldera(&["check", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no-such-template"), "{}", stderr(&o));
}

#[test]
fn fmt_rewrites_a_hand_written_stage_canonically_and_check_mode_reports_it() {
    let dir = temp_dir("cli-fmt");
    let p = dir.join("hand.rhai");
    let text = "stage(\"hand\", 256, 256);\nfor i in 0..2 { fluid_disc(\"water\", 50 + i * 50, 100, 10); }\n";
    std::fs::write(&p, text).unwrap();
    let o = caldera(&["fmt", "--check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("not in canonical form"));
    assert_eq!(std::fs::read_to_string(&p).unwrap(), text, "--check changed the file");
    let o = caldera(&["fmt", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let canonical = std::fs::read_to_string(&p).unwrap();
    assert!(canonical.contains("fluid_disc(\"water\", 100.0, 100.0, 10.0, #{ spacing: 1.0 });"), "{canonical}");
    assert_eq!(
        std::fs::read_to_string(caldera::atomic_file::backup_path(&p)).unwrap(),
        text,
        "no backup of the hand-written file"
    );
    let o = caldera(&["fmt", "--check", p.to_str().unwrap()]);
    assert!(o.status.success());
}

#[test]
fn run_and_raster_take_stages() {
    let stage = repo("levels/default.rhai");
    let s = stage.to_str().unwrap();
    let hash = |w: &str| {
        let o = caldera(&["run", s, "--frames", "30", "--workers", w, "--hash"]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o).lines().find(|l| l.starts_with("state-hash:")).unwrap().to_string()
    };
    assert_eq!(hash("1"), hash("3"), "a stage runs bit-identically on any worker count");
    let o = caldera(&["run", s, "--frames", "10", "--json"]);
    let j: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert!(j["particles"].as_u64().unwrap() > 1000);
    assert_eq!(j["nan_particles"], 0);
    let dir = temp_dir("cli-raster-stage");
    let o = caldera(&["raster", s, "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let wall = caldera::terrain::WallMap::load_png(&dir.join("default.png")).unwrap();
    assert_eq!((wall.width(), wall.height()), (256, 256));
    let art = resvg::tiny_skia::Pixmap::load_png(dir.join("default-art.png")).unwrap();
    assert_eq!(art.width(), 1024);
    let bad = dir.join("bad.rhai");
    std::fs::write(&bad, "stage(").unwrap();
    let o = caldera(&["run", bad.to_str().unwrap(), "--frames", "1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("bad.rhai:1:"), "{}", stderr(&o));
}

#[test]
fn bench_script_quick_json_reports_load_and_save_times() {
    let rows = bench_rows("script");
    assert!(rows.iter().any(|r| r["what"] == "default" && r["load_median_ms"].as_f64().unwrap() > 0.0));
    assert!(
        rows.iter().any(|r| r["operations"].as_u64().unwrap() >= 999 && r["save_median_ms"].as_f64().unwrap() > 0.0)
    );
}

#[test]
fn run_writes_rendered_frames_at_the_chosen_size_with_overlays() {
    let dir = temp_dir("cli-render");
    let png = dir.join("f.png");
    let stage = repo("levels/wading.rhai");
    let o = caldera(&[
        "run",
        stage.to_str().unwrap(),
        "--frames",
        "5",
        "--png",
        png.to_str().unwrap(),
        "--size",
        "300",
        "--overlay",
        "particles,grid",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p = resvg::tiny_skia::Pixmap::load_png(&png).unwrap();
    assert_eq!((p.width(), p.height()), (300, 300));
    let o = caldera(&[
        "run",
        "--scene",
        "pile-up",
        "--frames",
        "2",
        "--png",
        png.to_str().unwrap(),
        "--overlay",
        "sparkles",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("unknown overlay 'sparkles'"), "{}", stderr(&o));
    let o = caldera(&["run", "--scene", "pile-up", "--frames", "2", "--png", png.to_str().unwrap(), "--size", "5000"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("4096"), "{}", stderr(&o));
    let o = caldera(&[
        "run",
        "--scene",
        "pile-up",
        "--frames",
        "2",
        "--png",
        png.to_str().unwrap(),
        "--dots",
        "--size",
        "256",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn bench_render_quick_json_has_every_pass() {
    let rows = bench_rows("render");
    assert!(rows.iter().any(|r| r["size_px"] == 512 && r["target_ms"] == 3.0));
    assert!(rows.iter().any(|r| r["size_px"] == 1024 && r["target_ms"] == 6.0));
    for pass in ["vertices", "splat", "blur", "haze", "background", "compose", "overlay"] {
        assert!(rows[0][format!("{pass}_ms")].as_f64().is_some(), "no {pass}");
    }
    // The editor row: the measure (simulation + render) is part of the whole frame.
    let e = rows.iter().find(|r| r["what"] == "editor").expect("an editor row");
    let (sr, frame) = (e["sim_render_ms"].as_f64().unwrap(), e["median_ms"].as_f64().unwrap());
    assert!(sr > 0.0 && sr <= frame, "simulation + render {sr} ms of a {frame} ms frame");
    assert_eq!(e["target_ms"], 8.0);
}

/// A reader that stops early (`caldera run --json | head -c 100`) ends the run quietly, as it
/// would any Unix tool: no panic, no backtrace, and the status says the pipe closed (SIGPIPE).
/// Here the reader is gone before the run starts, so its first print meets the closed pipe.
#[cfg(unix)]
#[test]
fn output_cut_short_by_its_reader_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_caldera"))
        .args(["run", "--scene", "dam-break", "--frames", "2", "--json"])
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("run caldera");
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    // SIGPIPE is 13 on Linux and the BSDs.
    assert_eq!(o.status.signal(), Some(13), "{:?} {}", o.status, stderr(&o));
}
