//! Terrain templates end to end: every shipped template loads, stitches seamlessly in every flip
//! it allows, rasterises to the reference images, is deterministic per seed; bad templates are
//! refused with errors that name the file, the part and the place.

use std::path::{Path, PathBuf};

use caldera::raster::{art_frame, draw_art, paint_wall};
use caldera::stitch::{Layout, Placement, Target, local, preview, stitch};
use caldera::template::{Flip, Kind, Template, TemplateError, joins_below, joins_right, load_dir};
use caldera::terrain::WallMap;
use glam::{Affine2, Vec2};

use crate::common::{blessing, check_reference, temp_dir};

fn templates_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("templates")
}

fn shipped() -> Vec<Template> {
    let all = load_dir(&templates_dir()).expect("the shipped templates load");
    assert!(all.len() >= 6, "at least six shipped templates, found {}", all.len());
    all
}

fn wall_of(t: &Template, layout: &Layout, size: usize) -> WallMap {
    let mut wall = WallMap::new(size, size).expect("wall");
    paint_wall(t, layout, &mut wall);
    wall
}

#[test]
fn the_shipped_templates_cover_what_designers_start_from() {
    let all = shipped();
    let names: Vec<&str> = all.iter().map(|t| t.name.as_str()).collect();
    for want in ["rock-surface", "stalactites", "pebbles", "ice-crystals", "metal-pipes", "soft-ground"] {
        assert!(names.contains(&want), "no '{want}' template in {names:?}");
    }
    let kind = |n: &str| all.iter().find(|t| t.name == n).map(|t| t.kind);
    assert_eq!(kind("rock-surface"), Some(Kind::Strip));
    assert_eq!(kind("stalactites"), Some(Kind::Strip));
    assert_eq!(kind("pebbles"), Some(Kind::Fill));
    assert_eq!(kind("soft-ground"), Some(Kind::Fill));
    let mat = |n: &str| all.iter().find(|t| t.name == n).map(|t| t.material);
    use caldera::terrain::material;
    assert_eq!(mat("ice-crystals"), Some(material::ICE));
    assert_eq!(mat("soft-ground"), Some(material::SOFT));
    assert!(all.iter().any(|t| t.kind == Kind::Stamp), "a stamp template ships too");
    for t in &all {
        assert!(t.warnings.is_empty(), "{}: usvg warned: {:?}", t.name, t.warnings);
    }
}

// ---------------------------------------------------------------------------------------------
// Reference images.

/// Wall bitmaps are thresholded coverage: a pixel whose coverage sits within rounding of one half
/// may flip when resvg's float arithmetic changes (another CPU's SIMD path, a new resvg patch).
/// Up to 0.1 % of the pixels (65 of 65,536) may differ; any real change to a layout or a drawing
/// moves far more.
const WALL_TOLERANCE: f64 = 0.001;
/// Art: a pixel differs when a channel moves by more than 2 of 255 (anti-aliasing rounding);
/// up to 0.5 % of the pixels may differ.
const ART_CHANNEL: u8 = 2;
const ART_TOLERANCE: f64 = 0.005;

/// The wall bitmap as RGBA (its PNG greys, opaque).
fn wall_rgba(wall: &WallMap) -> Vec<u8> {
    wall.cells()
        .iter()
        .flat_map(|&m| {
            let g = caldera::terrain::material::png_grey(m);
            [g, g, g, 255]
        })
        .collect()
}

#[test]
fn every_shipped_template_matches_its_reference_images() {
    for t in shipped() {
        for seed in [1, 2] {
            let layout = stitch(&t, &preview(&t, 256, seed)).expect("stitch");
            assert_eq!(layout.seams, 0, "{}: seams", t.name);
            let wall = wall_of(&t, &layout, 256);
            check_reference(&format!("{}-wall-s{seed}.png", t.name), 256, 256, &wall_rgba(&wall), 0, WALL_TOLERANCE);
        }
        // The art of the same layout at twice the bitmap's resolution: what the README shows.
        let layout = stitch(&t, &preview(&t, 256, 1)).expect("stitch");
        let mut art = art_frame(512, 512).expect("frame");
        draw_art(&t, &layout, 2.0, &mut art);
        check_reference(&format!("{}-art.png", t.name), 512, 512, art.data(), ART_CHANNEL, ART_TOLERANCE);
    }
}

#[test]
fn a_changed_bitmap_fails_the_reference_check_and_writes_a_diff() {
    if blessing() {
        return;
    }
    let t = shipped().into_iter().find(|t| t.name == "rock-surface").expect("rock-surface");
    let layout = stitch(&t, &preview(&t, 256, 1)).expect("stitch");
    let mut wall = wall_of(&t, &layout, 256);
    // Shift the surface by one pixel: a real change of far more than the tolerance.
    for y in (1..256).rev() {
        for x in 0..256 {
            let above = wall.get(x, y - 1);
            wall.set(x, y, above);
        }
    }
    let r = std::panic::catch_unwind(|| {
        check_reference("rock-surface-wall-s1.png", 256, 256, &wall_rgba(&wall), 0, WALL_TOLERANCE)
    });
    assert!(r.is_err(), "a one-pixel shift of the surface passed the reference check");
    let diff = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reference-diffs/rock-surface-wall-s1-diff.png");
    assert!(diff.exists(), "no diff image at {}", diff.display());
}

// ---------------------------------------------------------------------------------------------
// Seams.

/// Whether the vector drawing of `layout` covers the world point `q`.
fn vector_covers(t: &Template, layout: &Layout, q: Vec2) -> bool {
    layout.items.iter().any(|it| {
        let p = &t.parts[it.part];
        let v = it.transform.inverse().transform_point2(q);
        let (b, m) = (p.bbox, 4.0);
        if v.x < b.x - m || v.x > b.x + b.w + m || v.y < b.y - m || v.y > b.y + b.h + m {
            return false;
        }
        let y0 = b.y - m;
        p.outline.vertical(v.x, y0, b.y + b.h + m).0.iter().any(|&(a, c)| (a..=c).contains(&(v.y - y0)))
    })
}

/// The vector's verdict on pixel (x, y): Some(filled) when its centre and four points 0.75 px
/// around it agree, None on an outline (where thresholded coverage may go either way).
fn certain(t: &Template, layout: &Layout, x: usize, y: usize) -> Option<bool> {
    let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let v = vector_covers(t, layout, c);
    let around = [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y];
    around.iter().all(|d| vector_covers(t, layout, c + *d * 0.75) == v).then_some(v)
}

/// Checks the pixels of the column (`vertical`) or row through `at` and one pixel either side
/// against the vector drawing; returns (pixels checked, pixels certain).
fn check_join(t: &Template, layout: &Layout, wall: &WallMap, at: f32, vertical: bool, what: &str) -> (usize, usize) {
    let n = wall.width();
    let (mut checked, mut sure) = (0, 0);
    for line in [at - 1.0, at, at + 1.0] {
        let k = line.floor();
        if k < 0.0 || k >= n as f32 {
            continue;
        }
        let k = k as usize;
        for j in 0..n {
            let (x, y) = if vertical { (k, j) } else { (j, k) };
            checked += 1;
            if let Some(want) = certain(t, layout, x, y) {
                sure += 1;
                let got = wall.get(x, y) != 0;
                assert_eq!(
                    got,
                    want,
                    "{}: {what}: pixel ({x}, {y}) next to the join at {at:.2} is {} but the drawing {} it",
                    t.name,
                    if got { "wall" } else { "free" },
                    if want { "covers" } else { "leaves" }
                );
            }
        }
    }
    (checked, sure)
}

/// The world-space box corners of a placed part, through its flip.
fn world_box(t: &Template, it: &caldera::stitch::Placed) -> (Vec2, Vec2) {
    let b = t.parts[it.part].bbox;
    let to_world: Affine2 = it.transform * local(&b, it.flip).inverse();
    (to_world.transform_point2(Vec2::ZERO), to_world.transform_point2(Vec2::new(b.w, b.h)))
}

#[test]
fn strips_have_no_gap_and_no_step_at_any_join_in_any_flip() {
    for t in shipped().into_iter().filter(|t| t.kind == Kind::Strip) {
        let mut seen: Vec<(usize, Flip)> = Vec::new();
        let mut joins = 0;
        for seed in 0..40u64 {
            // Scale 1.5 and an offset of 0.37 px put the joins between pixel centres.
            let stroke = vec![Vec2::new(0.37, 100.4), Vec2::new(255.63, 100.4)];
            let p = Placement { scale: 1.5, ..Placement::new(&t.name, Target::Stroke(stroke), seed) };
            let layout = stitch(&t, &p).expect("stitch");
            assert_eq!(layout.seams, 0, "{} seed {seed}: the stitcher found no fitting part", t.name);
            let wall = wall_of(&t, &layout, 256);
            for pair in layout.items.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                assert!(
                    joins_right(&t.parts[a.part], a.flip, &t.parts[b.part], b.flip),
                    "{} seed {seed}: '{}' {:?} is followed by '{}' {:?}, which does not join it",
                    t.name,
                    t.parts[a.part].id,
                    a.flip,
                    t.parts[b.part].id,
                    b.flip
                );
                let x = world_box(&t, a).1.x;
                let what = format!("'{}' {:?} | '{}' {:?}", t.parts[a.part].id, a.flip, t.parts[b.part].id, b.flip);
                let (checked, sure) = check_join(&t, &layout, &wall, x, true, &what);
                assert!(sure * 10 >= checked * 8, "{}: only {sure} of {checked} pixels are clear of outlines", t.name);
                joins += 1;
                for it in [a, b] {
                    if !seen.contains(&(it.part, it.flip)) {
                        seen.push((it.part, it.flip));
                    }
                }
            }
        }
        for (pi, p) in t.parts.iter().enumerate() {
            for &f in &p.flips {
                assert!(seen.contains(&(pi, f)), "{}: part '{}' flipped {f:?} never met a join", t.name, p.id);
            }
        }
        assert!(joins >= 100, "{}: only {joins} joins checked", t.name);
    }
}

#[test]
fn fills_have_no_gap_and_no_step_at_any_join_in_any_flip() {
    for t in shipped().into_iter().filter(|t| t.kind == Kind::Fill) {
        let mut seen: Vec<(usize, Flip)> = Vec::new();
        let mut joins = 0;
        for seed in 0..12u64 {
            let region = vec![
                Vec2::new(-9.63, -9.63),
                Vec2::new(270.0, -9.63),
                Vec2::new(270.0, 270.0),
                Vec2::new(-9.63, 270.0),
            ];
            let p = Placement { scale: 1.3, ..Placement::new(&t.name, Target::Region(region), seed) };
            let layout = stitch(&t, &p).expect("stitch");
            assert_eq!(layout.seams, 0, "{} seed {seed}: the stitcher found no fitting tile", t.name);
            let wall = wall_of(&t, &layout, 256);
            let (mut xs, mut ys): (Vec<f32>, Vec<f32>) = (Vec::new(), Vec::new());
            for it in &layout.items {
                let (lo, _) = world_box(&t, it);
                let (lo_x, lo_y) = (lo.x.min(world_box(&t, it).1.x), lo.y.min(world_box(&t, it).1.y));
                if !xs.iter().any(|x| (x - lo_x).abs() < 1e-3) {
                    xs.push(lo_x);
                }
                if !ys.iter().any(|y| (y - lo_y).abs() < 1e-3) {
                    ys.push(lo_y);
                }
                if !seen.contains(&(it.part, it.flip)) {
                    seen.push((it.part, it.flip));
                }
            }
            // Every neighbouring pair of the grid joins as the template claims.
            let cols = xs.len();
            for (i, it) in layout.items.iter().enumerate() {
                let here = (&t.parts[it.part], it.flip);
                if (i + 1) % cols != 0 {
                    let r = &layout.items[i + 1];
                    assert!(joins_right(here.0, here.1, &t.parts[r.part], r.flip), "{}: tiles {i}|{}", t.name, i + 1);
                }
                if let Some(d) = layout.items.get(i + cols) {
                    assert!(
                        joins_below(here.0, here.1, &t.parts[d.part], d.flip),
                        "{}: tiles {i}/{}",
                        t.name,
                        i + cols
                    );
                }
            }
            for &x in xs.iter().filter(|x| (1.0..255.0).contains(*x)) {
                let (checked, sure) = check_join(&t, &layout, &wall, x, true, "a column of tiles");
                assert!(sure * 10 >= checked * 7, "{}: only {sure} of {checked} pixels are clear of outlines", t.name);
                joins += 1;
            }
            for &y in ys.iter().filter(|y| (1.0..255.0).contains(*y)) {
                let (checked, sure) = check_join(&t, &layout, &wall, y, false, "a row of tiles");
                assert!(sure * 10 >= checked * 7, "{}: only {sure} of {checked} pixels are clear of outlines", t.name);
                joins += 1;
            }
        }
        for (pi, p) in t.parts.iter().enumerate() {
            for &f in &p.flips {
                assert!(seen.contains(&(pi, f)), "{}: tile '{}' flipped {f:?} was never laid", t.name, p.id);
            }
        }
        assert!(joins >= 50, "{}: only {joins} joins checked", t.name);
    }
}

// ---------------------------------------------------------------------------------------------
// Determinism.

#[test]
fn the_same_seed_gives_the_same_bitmap_and_different_seeds_different_layouts() {
    for t in shipped() {
        let a = stitch(&t, &preview(&t, 256, 7)).expect("stitch");
        let b = stitch(&t, &preview(&t, 256, 7)).expect("stitch");
        assert_eq!(a, b, "{}: one seed, two layouts", t.name);
        assert_eq!(wall_of(&t, &a, 256).cells(), wall_of(&t, &b, 256).cells(), "{}: one seed, two bitmaps", t.name);
        let layouts: Vec<Vec<(usize, Flip)>> = (0..10u64)
            .map(|s| stitch(&t, &preview(&t, 256, s)).expect("stitch").items.iter().map(|i| (i.part, i.flip)).collect())
            .collect();
        let mut distinct = layouts.clone();
        distinct.sort_by(|x, y| format!("{x:?}").cmp(&format!("{y:?}")));
        distinct.dedup();
        // A stamp has only as many layouts as it has (part, flip) choices.
        let choices: usize = t.parts.iter().map(|p| p.flips.len()).sum();
        let want = if t.kind == Kind::Stamp { choices.min(10) / 2 } else { 9 };
        assert!(distinct.len() >= want.max(2), "{}: 10 seeds gave only {} layouts", t.name, distinct.len());
        // What differs is the drawing; a solid fill (soft ground) rightly gives the same bitmap.
        let art = |seed: u64| {
            let mut a = art_frame(256, 256).expect("frame");
            draw_art(&t, &stitch(&t, &preview(&t, 256, seed)).expect("stitch"), 1.0, &mut a);
            a.data().to_vec()
        };
        let a0 = art(0);
        let differs = (1..10u64).filter(|&s| art(s) != a0).count();
        assert!(differs >= 1, "{}: every seed drew the same art", t.name);
    }
}

#[test]
fn strips_never_repeat_a_part_immediately_when_the_template_forbids_it() {
    for t in shipped().into_iter().filter(|t| t.kind == Kind::Strip && t.no_repeat) {
        for seed in 0..30u64 {
            let stroke = vec![Vec2::new(0.0, 100.0), Vec2::new(2000.0, 100.0)];
            let layout = stitch(&t, &Placement::new(&t.name, Target::Stroke(stroke), seed)).expect("stitch");
            for w in layout.items.windows(2) {
                assert_ne!(w[0].part, w[1].part, "{} seed {seed}: '{}' twice in a row", t.name, t.parts[w[0].part].id);
            }
        }
    }
}

#[test]
fn weights_steer_how_often_a_middle_part_is_chosen() {
    let t = shipped().into_iter().find(|t| t.name == "rock-surface").expect("rock-surface");
    assert!(t.no_repeat);
    let middles: Vec<usize> =
        (0..t.parts.len()).filter(|&i| t.parts[i].role == caldera::template::Role::Middle).collect();
    let w: Vec<f64> = middles.iter().map(|&i| t.parts[i].weight as f64).collect();
    // Without immediate repeats the choice after part i is weighted among the others, so the
    // expected shares are the stationary distribution of that chain.
    let total: f64 = w.iter().sum();
    let mut share = vec![1.0 / w.len() as f64; w.len()];
    for _ in 0..200 {
        let mut next = vec![0.0; w.len()];
        for i in 0..w.len() {
            for j in 0..w.len() {
                if i != j {
                    next[j] += share[i] * w[j] / (total - w[i]);
                }
            }
        }
        share = next;
    }
    let mut count = vec![0usize; w.len()];
    for seed in 0..50u64 {
        let stroke = vec![Vec2::new(0.0, 100.0), Vec2::new(4000.0, 100.0)];
        for it in stitch(&t, &Placement::new(&t.name, Target::Stroke(stroke), seed)).expect("stitch").items {
            if let Some(k) = middles.iter().position(|&m| m == it.part) {
                count[k] += 1;
            }
        }
    }
    let n: usize = count.iter().sum();
    assert!(n > 4000, "{n} middles");
    // About 5,000 draws: a share's standard error is under 0.007; 0.03 is more than four of them.
    for k in 0..w.len() {
        let got = count[k] as f64 / n as f64;
        assert!(
            (got - share[k]).abs() < 0.03,
            "'{}' (weight {}): share {got:.3}, expected {:.3}",
            t.parts[middles[k]].id,
            w[k],
            share[k]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Bad input.

const GOOD: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:c="https://caldera.dev/template/1"
     viewBox="0 0 64 32" c:kind="strip" c:material="rock" c:parts="a b" c:baseline="8">
  <g id="a" c:role="middle" c:box="0 0 32 32" c:flips="none" c:left="8-32" c:right="8-32">
    <path d="M0 8 L32 8 L32 32 L0 32 Z"/>
  </g>
  <g id="b" c:role="middle" c:box="32 0 32 32" c:flips="x" c:left="8-32" c:right="8-32">
    <path d="M32 8 L40 4 L56 4 L64 8 L64 32 L32 32 Z"/>
  </g>
</svg>
"#;

fn load_text(name: &str, text: &str) -> Result<Template, TemplateError> {
    Template::from_str(Path::new(name), text)
}

fn error_of(name: &str, text: &str) -> String {
    match load_text(name, text) {
        Ok(_) => panic!("{name}: a bad template loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_minimal_template_loads() {
    let t = load_text("good.svg", GOOD).expect("the minimal template is valid");
    assert_eq!(t.parts.len(), 2);
    assert_eq!(t.part("b").map(|p| p.flips.len()), Some(2));
}

#[test]
fn malformed_xml_is_reported_at_its_line_and_column() {
    let text = GOOD.replace("<path d=\"M0 8 L32 8 L32 32 L0 32 Z\"/>", "<path d=\"M0 8 L32 8\">");
    let e = error_of("broken.svg", &text);
    assert!(e.starts_with("broken.svg:"), "{e}");
    assert!(e.contains("XML"), "{e}");
    // The unclosed <path> is on line 4; the mismatch shows where </g> closes on line 5.
    let line_col: Vec<&str> = e.splitn(4, ':').collect();
    let line: u32 = line_col[1].parse().unwrap_or_else(|_| panic!("no line in {e}"));
    let col: u32 = line_col[2].parse().unwrap_or_else(|_| panic!("no column in {e}"));
    assert!((4..=5).contains(&line) && col >= 1, "{e}");
}

#[test]
fn a_missing_part_is_named() {
    let e = error_of("missing.svg", &GOOD.replace("c:parts=\"a b\"", "c:parts=\"a b ghost\""));
    assert!(e.starts_with("missing.svg"), "{e}");
    assert!(e.contains("ghost"), "{e}");
}

#[test]
fn a_claimed_edge_the_drawing_does_not_have_is_refused() {
    // Part b claims its left edge starts at 8 but is drawn from 12.
    let text = GOOD.replace("M32 8 L40 4", "M32 12 L40 4");
    let e = error_of("edges.svg", &text);
    assert!(e.contains("edges.svg") && e.contains("'b'") && e.contains("left"), "{e}");
}

#[test]
fn a_part_no_middle_can_follow_is_refused() {
    // a's right edge is drawn and claimed from 12, matching nothing's left edge.
    let text =
        GOOD.replace("c:right=\"8-32\">\n    <path d=\"M0 8 L32 8", "c:right=\"12-32\">\n    <path d=\"M0 8 L32 12");
    let e = error_of("nojoin.svg", &text);
    assert!(e.contains("nojoin.svg") && e.contains("'a'") && e.contains("joins"), "{e}");
}

#[test]
fn a_flip_is_checked_too() {
    // b may flip along x. Unflipped, its right edge (from 10) fits the end part; mirrored, its
    // right edge is its left one (from 8), which no end part fits: refused for that flip only.
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:c="https://caldera.dev/template/1"
     viewBox="0 0 96 32" c:kind="strip" c:material="rock" c:parts="a b e" c:baseline="8">
  <g id="a" c:role="middle" c:box="0 0 32 32" c:flips="none" c:left="10-32" c:right="10-32">
    <path d="M0 10 L32 10 L32 32 L0 32 Z"/>
  </g>
  <g id="b" c:role="middle" c:box="32 0 32 32" c:flips="x" c:left="8-32" c:right="10-32">
    <path d="M32 8 L64 10 L64 32 L32 32 Z"/>
  </g>
  <g id="e" c:role="end" c:box="64 0 32 32" c:flips="none" c:left="10-32" c:right="10-32">
    <path d="M64 10 L96 10 L96 32 L64 32 Z"/>
  </g>
</svg>"#;
    let e = error_of("flip.svg", text);
    assert!(e.contains("flip.svg") && e.contains("'b'") && e.contains("end part") && e.contains("x: true"), "{e}");
    // Without the flip the same drawing is valid.
    load_text("noflip.svg", &text.replace("c:flips=\"x\"", "c:flips=\"none\"")).expect("valid without the flip");
}

#[test]
fn duplicate_ids_are_refused_with_both_places() {
    let text = GOOD.replace("<g id=\"b\"", "<g id=\"a\"");
    let e = error_of("dup.svg", &text);
    assert!(e.starts_with("dup.svg:") && e.contains("'a'") && e.contains("twice"), "{e}");
}

#[test]
fn an_empty_file_is_refused() {
    let e = error_of("empty.svg", "");
    assert!(e.starts_with("empty.svg"), "{e}");
    let dir = temp_dir("empty-template");
    let path = dir.join("empty.svg");
    std::fs::write(&path, "").expect("write");
    let e = Template::load(&path).map(|_| ()).expect_err("an empty file loaded").to_string();
    assert!(e.contains("empty.svg"), "{e}");
}

#[test]
fn a_huge_view_box_is_refused() {
    let text = GOOD.replace("viewBox=\"0 0 64 32\"", "viewBox=\"0 0 100000000 32\"");
    let e = error_of("huge.svg", &text);
    assert!(e.starts_with("huge.svg:") && e.contains("viewBox"), "{e}");
    let nan = GOOD.replace("viewBox=\"0 0 64 32\"", "viewBox=\"0 0 NaN 32\"");
    assert!(error_of("nan.svg", &nan).contains("viewBox"));
}

#[test]
fn a_50_mb_file_is_refused_before_it_is_read() {
    let dir = temp_dir("big-template");
    let path = dir.join("big.svg");
    let mut text = GOOD.replace("</svg>", "<!--");
    text.push_str(&"x".repeat(50 * 1024 * 1024));
    text.push_str("--></svg>");
    std::fs::write(&path, &text).expect("write");
    let e = Template::load(&path).map(|_| ()).expect_err("a 50 MB template loaded");
    assert!(matches!(e, TemplateError::TooLarge { .. }), "{e}");
    assert!(e.to_string().contains("big.svg"), "{e}");
    // And as text in memory.
    assert!(error_of("big.svg", &text).contains("limit"));
}

#[test]
fn external_references_are_refused_and_never_fetched() {
    let dir = temp_dir("external-template");
    // A file the reference points at: if it were read, the template would load.
    let secret = dir.join("secret.png");
    std::fs::write(&secret, caldera::terrain::encode_rgba_png(1, 1, &[0, 0, 0, 255])).expect("write");
    let cases = [
        format!("<image href=\"{}\" width=\"8\" height=\"8\"/>", secret.display()),
        format!(
            "<image xlink:href=\"file://{}\" width=\"8\" height=\"8\" xmlns:xlink=\"http://www.w3.org/1999/xlink\"/>",
            secret.display()
        ),
        "<image href=\"http://127.0.0.1:9/x.png\" width=\"8\" height=\"8\"/>".to_string(),
        "<path d=\"M0 0 L4 0 L4 4 Z\" fill=\"url(http://127.0.0.1:9/p.svg#g)\"/>".to_string(),
        "<style>@import url(http://127.0.0.1:9/a.css);</style>".to_string(),
        "<use href=\"other.svg#part\"/>".to_string(),
    ];
    for (k, extra) in cases.iter().enumerate() {
        let text = GOOD.replace(
            "<path d=\"M0 8 L32 8 L32 32 L0 32 Z\"/>",
            &format!("<path d=\"M0 8 L32 8 L32 32 L0 32 Z\"/>{extra}"),
        );
        let name = format!("external{k}.svg");
        let e = error_of(&name, &text);
        assert!(e.starts_with(&format!("{name}:4:")), "case {k} ({extra}): {e}");
        assert!(e.contains("external") || e.contains("outside"), "case {k}: {e}");
    }
}

#[test]
fn hostile_numbers_in_attributes_are_refused() {
    for (what, text) in [
        ("box", GOOD.replace("c:box=\"0 0 32 32\"", "c:box=\"0 0 NaN 32\"")),
        ("box", GOOD.replace("c:box=\"0 0 32 32\"", "c:box=\"0 0 -5 32\"")),
        ("weight", GOOD.replace("c:flips=\"none\"", "c:flips=\"none\" c:weight=\"inf\"")),
        (
            "left",
            GOOD.replace(
                "c:left=\"8-32\" c:right=\"8-32\">\n    <path d=\"M0",
                "c:left=\"9-3\" c:right=\"8-32\">\n    <path d=\"M0",
            ),
        ),
        ("baseline", GOOD.replace("c:baseline=\"8\"", "c:baseline=\"1e40\"")),
    ] {
        let e = error_of("numbers.svg", &text);
        assert!(e.starts_with("numbers.svg:") && e.contains(what), "{what}: {e}");
    }
}

#[test]
fn stitching_refuses_impossible_targets() {
    let t = load_text("good.svg", GOOD).expect("valid");
    let bad = [
        Placement::new("good", Target::Stroke(vec![Vec2::new(0.0, 0.0)]), 1),
        Placement::new("good", Target::Stroke(vec![Vec2::new(f32::NAN, 0.0), Vec2::new(1.0, 0.0)]), 1),
        Placement::new("good", Target::Stroke(vec![Vec2::new(5.0, 5.0), Vec2::new(5.0, 5.0)]), 1),
        Placement::new("good", Target::Region(vec![Vec2::ZERO, Vec2::X, Vec2::Y]), 1),
        Placement { scale: 0.0, ..Placement::new("good", Target::Stroke(vec![Vec2::ZERO, Vec2::X * 10.0]), 1) },
        Placement::new("good", Target::Stroke(vec![Vec2::ZERO, Vec2::X * 2.0e6]), 1),
    ];
    for p in bad {
        let e = stitch(&t, &p).map(|_| ()).expect_err("an impossible target stitched");
        assert!(e.to_string().contains("good"), "{e}");
    }
}

#[test]
fn the_readme_worked_example_loads_and_stitches_without_seams() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).expect("README");
    let after = readme.split("<!-- readme-template -->").nth(1).expect("the README marks its worked example");
    let xml = after.split("```xml").nth(1).and_then(|s| s.split("```").next()).expect("an xml block");
    let t = load_text("README.md", xml).expect("the README's example template is valid");
    assert_eq!(t.parts.len(), 2);
    let stroke = Target::Stroke(vec![Vec2::new(0.0, 100.0), Vec2::new(256.0, 100.0)]);
    let layout = stitch(&t, &Placement::new(&t.name, stroke, 42)).expect("stitch");
    assert_eq!(layout.seams, 0);
    let wall = wall_of(&t, &layout, 256);
    // Ground below the surface line (100 + 8 - 8 = the baseline on the stroke), free above the bump.
    assert_ne!(wall.get(128, 120), 0);
    assert_eq!(wall.get(128, 80), 0);
}
