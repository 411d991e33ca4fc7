//! Stages as scripts, headless: the shipped levels round-trip exactly, random stages survive save
//! and load, hand-written scripts with loops and functions load, hostile and broken scripts end
//! quickly with an error at the right place, saves never lose the previous file, and a stage
//! builds the same world every time.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use caldera::stage::{self, *};
use caldera::stitch::{Placement, Target};
use caldera::template::Flip;
use glam::Vec2;
use proptest::prelude::*;

use crate::common::{repo, shipped, temp_dir};

fn levels() -> Vec<PathBuf> {
    shipped("levels", "rhai")
}

fn build(s: &Stage, file: &Path) -> World {
    let mut lib = TemplateLibrary::for_stage(Some(file));
    stage::build(s, &mut lib, file.parent()).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

#[test]
fn every_shipped_level_round_trips_to_the_same_text_and_stage() {
    let all = levels();
    let names: Vec<String> = all.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
    for want in [
        "default",
        "water-cave",
        "oil-on-water",
        "magma-meets-water",
        "ice-cave",
        "metal-and-water",
        "wading",
        "bench-32k",
    ] {
        assert!(names.iter().any(|n| n == want), "no levels/{want}.rhai among {names:?}");
    }
    for p in &all {
        let text = std::fs::read_to_string(p).expect("read");
        let s = stage::load(p).unwrap_or_else(|e| panic!("{e}"));
        let again = to_script(&s).expect("save");
        assert_eq!(again, text, "{}: load → save changed the text", p.display());
        assert_eq!(stage::from_str(p, &again).expect("reload"), s, "{}: load(save(s)) != s", p.display());
        // Every level builds: its templates exist, its fluids land in free space.
        let w = build(&s, p);
        assert_eq!((w.wall.width(), w.wall.height()), (s.width as usize, s.height as usize));
    }
}

#[test]
fn the_benchmark_stage_has_exactly_32768_particles() {
    let p = repo("levels/bench-32k.rhai");
    let w = build(&stage::load(&p).expect("load"), &p);
    assert_eq!(w.scene.particles.len(), 32_768);
}

#[test]
fn the_levels_show_what_they_promise() {
    let world = |name: &str| {
        let p = repo(&format!("levels/{name}.rhai"));
        let s = stage::load(&p).expect("load");
        let w = build(&s, &p);
        (s, w)
    };
    let count = |w: &World, m: &str| {
        let id = w.scene.materials.by_name(m).expect("material");
        w.scene.particles.iter().filter(|p| p.material == id).count()
            + w.scene.emitters.iter().filter(|e| e.material == id).count()
    };
    let (_, w) = world("oil-on-water");
    assert!(count(&w, "oil") > 1000 && count(&w, "water") > 1000);
    let (_, w) = world("magma-meets-water");
    assert!(count(&w, "magma") > 0 && count(&w, "water") > 1000);
    let (_, w) = world("ice-cave");
    assert!(w.wall.cells().contains(&caldera::terrain::material::ICE) && count(&w, "magma") > 0);
    let (_, w) = world("metal-and-water");
    assert!(count(&w, "metal") > 0 && count(&w, "water") > 1000);
    let (s, w) = world("wading");
    assert!(
        s.things.iter().any(|t| t.interactor.is_some())
            && !w.scene.attached.is_empty()
            && !w.scene.group_motion.is_empty()
    );
    let (s, _) = world("default");
    assert!(s.things.iter().any(|t| t.kind == ThingKind::PlayerStart));
    let templates: Vec<&str> = s
        .terrain
        .iter()
        .filter_map(|op| if let TerrainOp::Template(p) = op { Some(p.template.as_str()) } else { None })
        .collect();
    assert!(templates.len() >= 5, "the default stage uses the templates: {templates:?}");
}

#[test]
fn a_stage_builds_the_same_world_every_time() {
    let p = repo("levels/default.rhai");
    let s = stage::load(&p).expect("load");
    let (a, b) = (build(&s, &p), build(&s, &p));
    assert_eq!(a.wall.cells(), b.wall.cells());
    assert_eq!(a.scene.particles, b.scene.particles);
}

// ---------------------------------------------------------------------------------------------
// Hand-written scripts.

#[test]
fn a_hand_written_stage_with_a_loop_and_a_function_loads_to_the_expected_content() {
    let text = r#"
        // Three pools in a row, and a ledge built by a function.
        stage("Hand made ✓", 320, 200);
        settings(#{ seed: 9, substeps: 2 });
        rect("rock", 0, 0, 320, 200);
        erase_rect(4, 4, 312, 192);
        fn ledge(x, y) {
            brush("rock", 3, [[x, y], [x + 40, y]]);
        }
        for i in 0..3 {
            fluid_rect("water", 20 + i * 100, 150, 40, 30, #{ temperature: 10.0 + i });
            ledge(10 + i * 100, 120);
        }
        let hot = 1200.0;
        emitter("magma", 160, 20, #{ velocity: [0, 2], rate: 0.5, temperature: hot });
        pickup("coin", 50.5, 60, #{ value: 10, shiny: true, label: "gold" });
    "#;
    let s = stage::from_str(Path::new("hand.rhai"), text).expect("loads");
    assert_eq!(s.name, "Hand made ✓");
    assert_eq!((s.width, s.height), (320, 200));
    assert_eq!(s.settings.seed, 9);
    assert_eq!(s.settings.substeps, 2);
    assert_eq!(s.terrain.len(), 2 + 3);
    assert_eq!(
        s.terrain[3],
        TerrainOp::Brush {
            material: Some("rock".into()),
            radius: 3.0,
            points: vec![Vec2::new(110.0, 120.0), Vec2::new(150.0, 120.0)]
        }
    );
    assert_eq!(s.bodies.len(), 3);
    assert_eq!(s.bodies[2].shape, Shape::Rect { x: 220.0, y: 150.0, w: 40.0, h: 30.0 });
    assert_eq!(s.bodies[2].temperature, Some(12.0));
    assert_eq!(s.emitters[0].temperature, Some(1200.0));
    assert_eq!(s.emitters[0].velocity, Vec2::new(0.0, 2.0));
    let coin = &s.things[0];
    assert_eq!(coin.kind, ThingKind::Pickup);
    assert_eq!(
        coin.props,
        vec![
            ("label".to_string(), Prop::Text("gold".into())),
            ("shiny".to_string(), Prop::Bool(true)),
            ("value".to_string(), Prop::Int(10)),
        ]
    );
    // The canonical form of the hand-written script loads to the same stage.
    let canonical = to_script(&s).expect("save");
    assert_eq!(stage::from_str(Path::new("hand.rhai"), &canonical).expect("reload"), s);
    assert!(!canonical.contains("for "), "the canonical form unrolls the loop");
}

// ---------------------------------------------------------------------------------------------
// Hostile and broken scripts.

/// Loads `text` and returns its error, checking that it came back quickly: the sandbox stops a
/// script after 1 s of wall clock; 5 s leaves room for a loaded machine and still catches a hang.
fn refused(text: &str) -> String {
    let t = Instant::now();
    let r = stage::from_str(Path::new("bad.rhai"), text);
    let took = t.elapsed();
    assert!(took < Duration::from_secs(5), "took {took:?}");
    match r {
        Ok(_) => panic!("a bad script loaded:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn at(e: &str, line: usize) -> bool {
    e.starts_with(&format!("bad.rhai:{line}:"))
}

const HEAD: &str = "stage(\"x\", 256, 256);\n";

#[test]
fn an_infinite_loop_is_stopped() {
    let e = refused(&format!("{HEAD}let i = 0;\nloop {{ i += 1; }}\n"));
    assert!(at(&e, 3) && e.contains("stopped"), "{e}");
}

#[test]
fn a_slow_loop_is_stopped_by_the_clock() {
    // Each round is expensive (a growing string copied), so the operation count stays low while
    // the time runs out.
    let e = refused(&format!(
        "{HEAD}let s = \"\";\nwhile true {{ let t = s + \"x\"; s = t.sub_string(0, 100); for k in 0..1000 {{ t.len(); }} }}\n"
    ));
    assert!(at(&e, 3) && e.contains("stopped"), "{e}");
}

#[test]
fn runaway_recursion_is_stopped() {
    let e = refused(&format!("{HEAD}fn f(x) {{ f(x + 1) }}\nf(0);\n"));
    assert!(at(&e, 3) && e.contains("recursion"), "{e}");
}

#[test]
fn a_string_doubling_itself_is_stopped() {
    let e = refused(&format!("{HEAD}let s = \"ab\";\nloop {{ s += s; }}\n"));
    assert!(at(&e, 3) && e.contains("limit"), "{e}");
}

#[test]
fn a_huge_array_is_stopped() {
    let e = refused(&format!("{HEAD}let a = [];\nfor i in 0..100000000 {{ a.push(i); }}\n"));
    assert!(at(&e, 3), "{e}");
    let e = refused(&format!("{HEAD}let a = [0];\nloop {{ a += a; }}\n"));
    assert!(at(&e, 3), "{e}");
}

#[test]
fn import_and_eval_are_refused() {
    let dir = temp_dir("stage-import");
    std::fs::write(dir.join("evil.rhai"), "stage(\"evil\", 16, 16);").expect("write");
    let e = refused(&format!("import \"{}\" as m;\n{HEAD}", dir.join("evil").display()));
    assert!(at(&e, 1) && e.contains("import"), "{e}");
    let e = refused(&format!("{HEAD}eval(\"1 + 1\");\n"));
    assert!(at(&e, 2) && e.contains("eval"), "{e}");
}

#[test]
fn a_syntax_error_on_a_late_line_is_reported_there() {
    let mut text = HEAD.to_string();
    for _ in 0..300 {
        text.push_str("rect(\"rock\", 0, 0, 10, 10);\n");
    }
    text.push_str("rect(\"rock\", 0, 0, 10 10);\n");
    let e = refused(&text);
    assert!(at(&e, 302), "{e}");
}

#[test]
fn invalid_values_are_reported_at_their_call() {
    let cases = [
        ("let nan = 0.0 / 0.0;\nfluid_rect(\"water\", nan, 0, 10, 10);\n", 3, "finite"),
        ("\nfluid_rect(\"lava\", 0, 0, 10, 10);\n", 3, "unknown fluid material 'lava'"),
        ("rect(\"cheese\", 0, 0, 10, 10);\n", 2, "unknown terrain material 'cheese'"),
        ("fluid_disc(\"water\", 1e30, 0, 10);\n", 2, "must lie in"),
        ("template(\"../etc/passwd\", point(1, 2));\n", 2, "template name"),
        ("emitter(\"water\", 1, 2, #{ rat: 2.0 });\n", 2, "unknown key 'rat'"),
        ("settings(#{ workers: 0 });\n", 2, "workers"),
        ("bitmap(\"/etc/passwd.png\", 0, 0);\n", 2, "relative"),
        ("fluid_rect(\"water\", \"left\", 0, 10, 10);\n", 2, "must be a number"),
        ("nonsense(1, 2);\n", 2, "nonsense"),
        ("let x = y + 1;\n", 2, "y"),
        ("stage(\"again\", 256, 256);\n", 2, "twice"),
        ("material(\"goo\", #{ base: \"water\", mass: -1.0 });\n", 2, "mass"),
        ("reaction(#{ a: \"magma\", a_into: \"rock\" });\n", 2, "condition"),
    ];
    for (body, line, needle) in cases {
        let e = refused(&format!("{HEAD}{body}"));
        assert!(at(&e, line) && e.contains(needle), "{body}: {e}");
    }
    // Outside any function, inside a hand-written one: the place is the API call's.
    let e =
        refused(&format!("{HEAD}fn a() {{ b() }}\nfn b() {{\n  fluid_disc(\"water\", 1.0, 2.0, -3.0);\n}}\na();\n"));
    assert!(at(&e, 4) && e.contains("radius"), "{e}");
    let e = refused("fluid_rect(\"water\", 0, 0, 10, 10);\n");
    assert!(at(&e, 1) && e.contains("stage("), "{e}");
    let e = refused("let a = 1;\n");
    assert!(e.contains("no stage("), "{e}");
}

#[test]
fn a_10_mb_script_is_refused_before_it_runs() {
    let dir = temp_dir("stage-big");
    let path = dir.join("big.rhai");
    let mut text = HEAD.to_string();
    while text.len() < 10 << 20 {
        text.push_str("rect(\"rock\", 0, 0, 10, 10);\n");
    }
    std::fs::write(&path, &text).expect("write");
    let t = Instant::now();
    let e = stage::load(&path).map(|_| ()).expect_err("a 10 MB stage loaded").to_string();
    assert!(t.elapsed() < Duration::from_secs(5));
    assert!(e.contains("big.rhai") && e.contains("limit"), "{e}");
}

#[test]
fn binary_garbage_is_refused_with_its_place() {
    let dir = temp_dir("stage-garbage");
    let path = dir.join("garbage.rhai");
    std::fs::write(&path, b"stage(\"x\", 256, 256);\n\xff\xfe\x00junk").expect("write");
    let e = stage::load(&path).map(|_| ()).expect_err("garbage loaded").to_string();
    assert!(e.contains("garbage.rhai:2:1") && e.contains("UTF-8"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Saving.

#[test]
fn values_that_cannot_be_written_are_refused_before_anything_is_written() {
    let dir = temp_dir("stage-nan");
    let path = dir.join("s.rhai");
    let mut s = Stage::new("nan");
    std::fs::write(&path, "old").expect("write");
    s.bodies.push(FluidBody {
        material: "water".into(),
        shape: Shape::Disc { x: f32::NAN, y: 0.0, r: 1.0 },
        spacing: 1.0,
        temperature: None,
    });
    let e = stage::save(&s, &path).expect_err("a NaN was saved").to_string();
    assert!(e.contains("NaN"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "old");
    s.bodies[0].shape = Shape::Disc { x: 0.0, y: f32::INFINITY, r: 1.0 };
    assert!(to_script(&s).is_err());
}

#[test]
fn a_save_keeps_the_previous_version_as_a_backup() {
    let dir = temp_dir("stage-backup");
    let path = dir.join("s.rhai");
    let mut s = Stage::new("one");
    stage::save(&s, &path).expect("first save");
    s.name = "two".into();
    stage::save(&s, &path).expect("second save");
    assert_eq!(stage::load(&path).expect("load").name, "two");
    let bak = caldera::atomic_file::backup_path(&path);
    assert_eq!(stage::load(&bak).expect("backup loads").name, "one");
}

#[test]
fn a_save_onto_a_full_disk_leaves_the_old_file_intact() {
    let dir = temp_dir("stage-full");
    let path = dir.join("s.rhai");
    std::fs::write(&path, "the old stage").expect("write");
    // The temporary file beside the target is where the bytes go first: make it /dev/full,
    // which fails every write with "no space left on device".
    let tmp = dir.join(format!(".s.rhai.tmp-{}", std::process::id()));
    std::os::unix::fs::symlink("/dev/full", &tmp).expect("symlink");
    let e = stage::save(&Stage::new("new"), &path).expect_err("a save onto a full disk succeeded").to_string();
    assert!(e.contains("s.rhai") && e.to_lowercase().contains("space"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "the old stage");
    assert!(!tmp.exists(), "the temporary file was left behind");
}

#[test]
fn a_save_into_a_read_only_directory_leaves_the_old_file_intact() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("stage-ro");
    let path = dir.join("s.rhai");
    std::fs::write(&path, "the old stage").expect("write");
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o555)).expect("chmod");
    let writable_anyway = std::fs::write(dir.join("probe"), "x").is_ok();
    let r = stage::save(&Stage::new("new"), &path);
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).expect("chmod back");
    if writable_anyway {
        // Running as root: permissions do not apply, and the full-disk test covers the failure.
        eprintln!("note: the directory stayed writable (root); the read-only case is not observable here");
        return;
    }
    let e = r.expect_err("a save into a read-only directory succeeded").to_string();
    assert!(e.contains("s.rhai"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "the old stage");
}

#[test]
fn a_save_where_the_folder_is_a_file_fails_cleanly() {
    let dir = temp_dir("stage-notdir");
    std::fs::write(dir.join("file"), "x").expect("write");
    let e = stage::save(&Stage::new("s"), &dir.join("file/s.rhai")).expect_err("saved into a file").to_string();
    assert!(e.contains("s.rhai"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Random stages survive save and load.

/// Finite f32 in lo..=hi, often the ends, zero, negative zero and tiny (subnormal) values.
fn f(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    let specials: Vec<f32> = [lo, hi, 0.0, -0.0, 1.0e-30, f32::from_bits(1), 0.1, 1.0 / 3.0]
        .into_iter()
        .filter(|v| (lo..=hi).contains(v))
        .collect();
    prop_oneof![3 => lo..=hi, 1 => prop::sample::select(specials)]
}

fn coord() -> impl Strategy<Value = f32> {
    f(-1e5, 1e5)
}

fn pt() -> impl Strategy<Value = Vec2> {
    (coord(), coord()).prop_map(|(x, y)| Vec2::new(x, y))
}

fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        "[a-z][a-z0-9 ]{0,12}",
        "\\PC{0,16}",
        Just("quote \" and \\ backslash".to_string()),
        Just("tab\tnew\nline\r\u{7}".to_string()),
        Just("日本語のステージ 🌋".to_string()),
    ]
}

fn fluid() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "water",
        "oil",
        "magma",
        "rock",
        "ice",
        "steam",
        "metal",
        "toxic-gas",
        "interactor",
        "goo",
    ])
    .prop_map(String::from)
}

fn terrain_mat() -> impl Strategy<Value = Option<String>> {
    prop::option::of(prop::sample::select(vec!["rock", "ice", "soft", "metal"]).prop_map(String::from))
}

fn target() -> impl Strategy<Value = Target> {
    prop_oneof![
        prop::collection::vec(pt(), 2..6).prop_map(Target::Stroke),
        prop::collection::vec(pt(), 3..6).prop_map(Target::Region),
        (pt(), f(-3600.0, 3600.0)).prop_map(|(pos, rotation)| Target::Point { pos, rotation }),
    ]
}

fn op() -> impl Strategy<Value = TerrainOp> {
    prop_oneof![
        (terrain_mat(), coord(), coord(), f(0.0, 1e5), f(0.0, 1e5))
            .prop_map(|(material, x, y, w, h)| TerrainOp::Rect { material, x, y, w, h }),
        (terrain_mat(), f(0.5, 256.0), prop::collection::vec(pt(), 1..5))
            .prop_map(|(material, radius, points)| TerrainOp::Brush { material, radius, points }),
        ("[a-z0-9_-]{1,20}", target(), 0..=i64::MAX as u64, f(0.01, 256.0), any::<(bool, bool, bool)>()).prop_map(
            |(template, target, seed, scale, (x, y, erase))| TerrainOp::Template(Placement {
                template,
                target,
                seed,
                scale,
                flip: Flip { x, y },
                erase
            })
        ),
        ("[a-z]{1,8}(/[a-z]{1,8})?\\.png", coord(), coord()).prop_map(|(path, x, y)| TerrainOp::Bitmap { path, x, y }),
    ]
}

fn body() -> impl Strategy<Value = FluidBody> {
    let shape = prop_oneof![
        (coord(), coord(), f(0.0, 1e5), f(0.0, 1e5)).prop_map(|(x, y, w, h)| Shape::Rect { x, y, w, h }),
        (coord(), coord(), f(0.0, 4096.0)).prop_map(|(x, y, r)| Shape::Disc { x, y, r }),
        prop::collection::vec(pt(), 3..7).prop_map(Shape::Polygon),
    ];
    (fluid(), shape, f(0.25, 64.0), prop::option::of(f(-1e4, 1e4)))
        .prop_map(|(material, shape, spacing, temperature)| FluidBody { material, shape, spacing, temperature })
}

fn emitter() -> impl Strategy<Value = EmitterDef> {
    (
        fluid(),
        pt(),
        (f(-40.0, 40.0), f(-40.0, 40.0)),
        f(0.0, 4096.0),
        f(0.0, 256.0),
        prop::option::of(any::<u32>()),
        prop::option::of(f(-1e4, 1e4)),
    )
        .prop_map(|(material, pos, (vx, vy), rate, spread, frames, temperature)| EmitterDef {
            material,
            pos,
            velocity: Vec2::new(vx, vy),
            rate,
            spread,
            frames,
            temperature,
        })
}

fn prop_value() -> impl Strategy<Value = Prop> {
    prop_oneof![
        any::<bool>().prop_map(Prop::Bool),
        any::<i64>().prop_map(Prop::Int),
        f(-1e30, 1e30).prop_map(Prop::Float),
        name().prop_map(Prop::Text),
    ]
}

fn thing() -> impl Strategy<Value = Thing> {
    let key = prop_oneof!["[a-z_][a-z0-9_]{0,10}", "\\PC{1,10}", Just("fn".to_string()), Just("two words".to_string())]
        .prop_filter("reserved", |k| k != "interactor" && k.chars().count() <= 64);
    let interactor = (f(0.5, 64.0), fluid(), (f(-10.0, 10.0), f(-10.0, 10.0)), prop::option::of(1..=u32::MAX))
        .prop_map(|(radius, material, (vx, vy), period)| InteractorDef {
            radius,
            material,
            velocity: Vec2::new(vx, vy),
            period,
        });
    (
        prop::sample::select(ThingKind::ALL.to_vec()),
        name(),
        pt(),
        prop::collection::btree_map(key, prop_value(), 0..4),
        prop::option::of(interactor),
    )
        .prop_map(|(kind, name, pos, props, interactor)| Thing {
            kind,
            name,
            pos,
            props: props.into_iter().collect(),
            interactor,
        })
}

fn reaction() -> impl Strategy<Value = ReactionDef> {
    (
        fluid(),
        prop::option::of(fluid()),
        prop::option::of(f(-1e6, 1e6)),
        prop::option::of(fluid()),
        prop::option::of(fluid()),
        prop::option::of(fluid()),
        f(0.0, 1.0),
    )
        .prop_map(|(a, touching, above, a_into, b_into, spawn, chance)| {
            let b_into = if touching.is_some() { b_into } else { None };
            // A reaction needs a condition.
            let above = if touching.is_none() && above.is_none() { Some(0.0) } else { above };
            ReactionDef { a, touching, above, below: None, a_into, b_into, spawn, chance }
        })
}

fn arb_stage() -> impl Strategy<Value = Stage> {
    (
        (name(), 16u32..=4096, 16u32..=4096, name()),
        ((f(-1e4, 1e4), f(-1e4, 1e4)), 1u32..=16, 1u32..=64, f(1.0, 64.0), 0..=i64::MAX as u64),
        (any::<bool>(), prop::collection::vec(reaction(), 0..3), prop::option::of(f(0.0, 1.0))),
        prop::collection::vec(op(), 0..8),
        prop::collection::vec(body(), 0..4),
        prop::collection::vec(emitter(), 0..3),
        prop::collection::vec(thing(), 0..4),
    )
        .prop_map(
            |(
                (name, width, height, description),
                (g, substeps, workers, cell_size, seed),
                (standard, reactions, bake),
                terrain,
                bodies,
                emitters,
                things,
            )| {
                let goo = MaterialDef {
                    name: "goo".into(),
                    base: "water".into(),
                    mass: Some(1.5),
                    color: Some([1, 200, 33]),
                    lifetime: Some(600.0),
                    ..Default::default()
                };
                Stage {
                    name,
                    description,
                    width,
                    height,
                    settings: StageSettings { gravity: Vec2::new(g.0, g.1), substeps, workers, cell_size, seed },
                    materials: vec![goo],
                    standard_reactions: standard,
                    reactions,
                    terrain_rules: bake
                        .map(|chance| {
                            vec![TerrainRuleDef::Bake { material: "rock".into(), terrain: "rock".into(), chance }]
                        })
                        .unwrap_or_default(),
                    terrain,
                    bodies,
                    emitters,
                    things,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261212),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_stages_survive_save_and_load(s in arb_stage()) {
        let text = to_script(&s).expect("a valid stage saves");
        let back = stage::from_str(Path::new("random.rhai"), &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        prop_assert_eq!(&back, &s);
        // Bits too: -0.0 == 0.0, so compare the texts of a second round.
        prop_assert_eq!(to_script(&back).expect("saves again"), text);
    }
}

/// The README's library example, step for step.
#[test]
fn the_readme_library_example_runs() -> Result<(), Box<dyn std::error::Error>> {
    use caldera::render::{RenderSettings, Renderer, View};
    let path = repo("levels/oil-on-water.rhai");
    let stage = stage::load(&path)?;
    let mut templates = TemplateLibrary::for_stage(Some(&path));
    let world = stage::build(&stage, &mut templates, path.parent())?;
    let mut sim = world.scene.into_sim()?;
    let mut renderer = Renderer::new(RenderSettings::default(), 512, 512)?;
    for _ in 0..60 {
        sim.step();
    }
    let frame = renderer.render(&View::of(&sim, None))?;
    assert_eq!((frame.width, frame.height, frame.rgba.len()), (512, 512, 512 * 512 * 4));
    let png = frame.encode_png();
    assert!(caldera::terrain::WallMap::decode_png(&png).is_ok());
    Ok(())
}
