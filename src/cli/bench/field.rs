//! `caldera bench field`: what accuracy costs in time. Every algorithm on a deterministic cave at
//! 256² and 512²: median time of a full compute, errors against `exact` (everywhere and inside the
//! collision band |d| <= 2 px), wrong signs; `exact` on the 256² cave tiled 2 × 2 (the same
//! distances on four times the pixels); `exact` by Meijster's lower envelope on every row (linear
//! in the pixels) on both caves; how far exact's row search must look on each; the JFA's passes
//! alone, per pixel and pass; dead reckoning's sweeps in each other form this CPU can run,
//! against the one it takes; then incremental brush updates.

use std::process::ExitCode;
use std::time::Instant;

use caldera::field::{Algorithm, DistanceField, DrSweeps, EXACT_SEARCH_CHUNK_PX, FieldEngine, FieldSettings, JfaRun};
use caldera::terrain::{cave, material};
use serde_json::{Value, json};

use super::timing::{Budget, machine, measure_alternating, measure_alternating_parts, measure_part, percentile};
use super::{BenchArgs, plot};

/// Error of a field against the exact one.
struct Errors {
    max: f64,
    mean: f64,
    p99: f64,
    band_max: f64,
    band_mean: f64,
    band_p99: f64,
    wrong_sign: f64,
}

fn errors(f: &DistanceField, exact: &DistanceField) -> Errors {
    let mut all = Vec::with_capacity(f.values().len());
    let mut band = Vec::new();
    let mut wrong = 0usize;
    for (&v, &e) in f.values().iter().zip(exact.values()) {
        let err = (v as f64 - e as f64).abs();
        all.push(err);
        if e.abs() <= 2.0 {
            band.push(err);
        }
        if (v > 0.0) != (e > 0.0) {
            wrong += 1;
        }
    }
    let stats = |v: &mut Vec<f64>| -> (f64, f64, f64) {
        if v.is_empty() {
            return (0.0, 0.0, 0.0);
        }
        v.sort_by(|a, b| a.total_cmp(b));
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (*v.last().unwrap_or(&0.0), mean, percentile(v, 0.99))
    };
    let (max, mean, p99) = stats(&mut all);
    let (band_max, band_mean, band_p99) = stats(&mut band);
    Errors { max, mean, p99, band_max, band_mean, band_p99, wrong_sign: wrong as f64 / f.values().len() as f64 }
}

fn pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    Ok(rayon::ThreadPoolBuilder::new().num_threads(threads).build()?)
}

pub fn run(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    let budget = Budget::new(a.quick);
    let one = pool(1)?;
    let two = pool(2)?;
    let mut rows: Vec<Value> = Vec::new();
    // Each algorithm's two sizes are timed in alternation, so that the ratio of their medians
    // comes from one stretch of time; the rows still list every 256² one first.
    let sizes = [256usize, 512];
    let mut walls = Vec::new();
    let mut exacts = Vec::new();
    for size in sizes {
        let wall = cave::cave(size, 1)?;
        exacts.push(caldera::field::compute(&wall, FieldSettings::full(Algorithm::Exact))?);
        walls.push(wall);
    }
    let mut settings: Vec<(String, FieldSettings)> =
        Algorithm::ALL.iter().map(|&al| (al.name().to_string(), FieldSettings::full(al))).collect();
    settings.push(("exact band 16 (collision)".into(), FieldSettings::collision()));
    let mut by_size: [Vec<Value>; 2] = [Vec::new(), Vec::new()];
    for (label, s) in settings {
        let (mut e0, mut e1) = (FieldEngine::new(s)?, FieldEngine::new(s)?);
        let (w0, w1) = (&walls[0], &walls[1]);
        let (mut f0, mut f1) = (e0.compute(w0), e1.compute(w1));
        let (t0, t1) = one
            .install(|| measure_alternating(budget, || e0.compute_into(w0, &mut f0), || e1.compute_into(w1, &mut f1)));
        let is_jfa = matches!(s.algorithm, Algorithm::Jfa | Algorithm::JfaPlus1 | Algorithm::OnePlusJfa);
        let two_threads = if is_jfa {
            let (a, b) = two.install(|| {
                measure_alternating(budget, || e0.compute_into(w0, &mut f0), || e1.compute_into(w1, &mut f1))
            });
            [Some(a.median()), Some(b.median())]
        } else {
            [None, None]
        };
        let medians = [t0.median(), t1.median()];
        let ratio_2_threads = two_threads[1].zip(two_threads[0]).map(|(b, a)| b / a);
        for (i, (size, t)) in sizes.into_iter().zip([t0, t1]).enumerate() {
            let field = if i == 0 { &f0 } else { &f1 };
            // The banded collision field is compared on its own terms: against exact clamped alike.
            let reference = s.band.map_or_else(|| exacts[i].clone(), |b| exacts[i].clamped(b));
            let e = errors(field, &reference);
            by_size[i].push(json!({
                "what": "full",
                "algorithm": label,
                "size_px": size,
                "median_us": medians[i],
                "p95_us": t.p95(),
                "runs": t.runs(),
                "median_2_threads_us": two_threads[i],
                "ratio_to_256": (i == 1).then(|| medians[1] / medians[0]),
                "ratio_2_threads_to_256": ratio_2_threads.filter(|_| i == 1),
                "max_err_px": e.max,
                "mean_err_px": e.mean,
                "p99_err_px": e.p99,
                "band2_max_err_px": e.band_max,
                "band2_mean_err_px": e.band_mean,
                "band2_p99_err_px": e.band_p99,
                "wrong_sign_share": e.wrong_sign,
            }));
        }
    }
    let [small, large] = by_size;
    rows.extend(small);
    rows.extend(large);
    rows.push(exact_scaling(budget, &one, &walls[0])?);
    rows.push(exact_linear(budget, &one, &walls, &exacts)?);
    rows.push(exact_reach(&exacts)?);
    rows.push(jfa_passes(budget, &one, &walls)?);
    rows.extend(dr_sweeps(budget, &one, &walls)?);
    // Incremental: a brush painted and taken back again at the same spot, over and over.
    let wall0 = cave::cave(256, 1)?;
    for algo in Algorithm::ALL.into_iter().filter(|a| a.supports_incremental()) {
        for radius in [8.0f32, 16.0] {
            let s = FieldSettings::new(algo, Some(16.0))?;
            let mut engine = FieldEngine::new(s)?;
            let mut wall = wall0.clone();
            let mut field = engine.compute(&wall);
            let mut toggle = false;
            let mut region = 0usize;
            let t = one.install(|| {
                measure_part(budget, || {
                    toggle = !toggle;
                    let dirty = if toggle {
                        wall.paint_disc(128.0, 96.0, radius, material::ROCK).unwrap_or_default()
                    } else {
                        wall.assign(&wall0)
                    };
                    let t = Instant::now();
                    let r = engine.update_region(&wall, dirty, &mut field);
                    let dt = t.elapsed();
                    if let Ok(r) = r {
                        region = region.max(r.area());
                    }
                    dt
                })
            });
            rows.push(json!({
                "what": "incremental",
                "algorithm": algo.name(),
                "size_px": 256,
                "band_px": 16.0,
                "brush_radius_px": radius,
                "median_us": t.median(),
                "p95_us": t.p95(),
                "runs": t.runs(),
                "region_px": region,
            }));
        }
    }
    if let Some(p) = &a.plot {
        plot::accuracy_plot(p, &rows)?;
    }
    let report = json!({ "bench": "field", "machine": machine(), "threads": 1, "rows": rows });
    if a.json {
        println!("{report}");
    } else {
        print_tables(&report);
    }
    Ok(ExitCode::SUCCESS)
}

/// How `exact` scales with the pixels alone: the 256² cave against a 512² map of four copies of
/// it (the same distances), timed in alternation. The bench's own 512² cave has spaces twice as
/// wide, and the exact row search's cost grows with the distances it must look across; this row
/// tells that part from the pixel count.
fn exact_scaling(budget: Budget, one: &rayon::ThreadPool, small: &caldera::terrain::WallMap) -> anyhow::Result<Value> {
    let (w, h) = (small.width(), small.height());
    let mut cells = Vec::with_capacity(4 * w * h);
    for y in 0..2 * h {
        for _ in 0..2 {
            cells.extend_from_slice(small.row(y % h));
        }
    }
    let tiled = caldera::terrain::WallMap::from_cells(2 * w, 2 * h, cells)?;
    let s = FieldSettings::full(Algorithm::Exact);
    let (mut e0, mut e1) = (FieldEngine::new(s)?, FieldEngine::new(s)?);
    let (mut f0, mut f1) = (e0.compute(small), e1.compute(&tiled));
    let (t0, t1) = one.install(|| {
        measure_alternating(budget, || e0.compute_into(small, &mut f0), || e1.compute_into(&tiled, &mut f1))
    });
    Ok(json!({
        "what": "scaling",
        "algorithm": "exact",
        "map": "the 256² cave tiled 2 × 2",
        "size_px": 2 * w,
        "median_us": t1.median(),
        "median_256_us": t0.median(),
        "ratio_to_256": t1.median() / t0.median(),
        "runs": t1.runs(),
    }))
}

fn num(v: &Value, k: &str) -> String {
    match v.get(k).and_then(|x| x.as_f64()) {
        Some(x) if x.abs() >= 100.0 => format!("{x:.0}"),
        Some(x) => format!("{x:.3}"),
        None => "-".into(),
    }
}

/// Whether two fields hold the same values bit for bit (stricter than `==`, which takes -0 for
/// 0): what each comparison line checks before it times another way to the same field.
fn same_bits(a: &DistanceField, b: &DistanceField) -> bool {
    a.values().len() == b.values().len() && a.values().iter().zip(b.values()).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// `exact` by Meijster's lower envelope on every row, linear in the pixels, on the table's two
/// caves, timed in alternation: what a linear method costs against the row search, whose ratio
/// grows with the distances. It must give the search's bits.
fn exact_linear(
    budget: Budget,
    one: &rayon::ThreadPool,
    walls: &[caldera::terrain::WallMap],
    exacts: &[DistanceField],
) -> anyhow::Result<Value> {
    let ([w0, w1, ..], [x0, x1, ..]) = (walls, exacts) else {
        anyhow::bail!("the linear exact line needs the two caves");
    };
    let s = FieldSettings::full(Algorithm::Exact);
    let (mut e0, mut e1) = (FieldEngine::new(s)?, FieldEngine::new(s)?);
    let (mut f0, mut f1) = (DistanceField::filled(0, 0, 0.0, 0.0), DistanceField::filled(0, 0, 0.0, 0.0));
    e0.compute_exact_linear_into(w0, &mut f0);
    e1.compute_exact_linear_into(w1, &mut f1);
    for (f, x) in [(&f0, x0), (&f1, x1)] {
        anyhow::ensure!(same_bits(f, x), "exact by the envelope on every row differs from exact at {}²", f.width());
    }
    let (t0, t1) = one.install(|| {
        measure_alternating(
            budget,
            || e0.compute_exact_linear_into(w0, &mut f0),
            || e1.compute_exact_linear_into(w1, &mut f1),
        )
    });
    Ok(json!({
        "what": "linear",
        "algorithm": "exact",
        "method": "Meijster's lower envelope on every row",
        "size_px": w1.width(),
        "median_us": t1.median(),
        "median_256_us": t0.median(),
        "ratio_to_256": t1.median() / t0.median(),
        "runs": t1.runs(),
    }))
}

/// How far `exact`'s row search must look on the table's two caves, from the exact fields: each
/// chunk of [`EXACT_SEARCH_CHUNK_PX`] pixels of a row searches out to its farthest pixel's
/// distance, so the mean of those maxima is the search's work per pixel (up to its steps of 4
/// offsets), beside the plain mean |d|. The 512² cave draws the same shapes twice as fine, so
/// both grow (the mean |d| doubles), and so does the search's time per pixel.
fn exact_reach(exacts: &[DistanceField]) -> anyhow::Result<Value> {
    let [x0, x1, ..] = exacts else {
        anyhow::bail!("the exact reach line needs the two caves");
    };
    // (mean |d|, mean of each chunk's max |d|), in px; saturated values (no other class in
    // reach) are left out.
    let reach = |f: &DistanceField| {
        let (mut sum, mut chunks_sum, mut px, mut chunks) = (0.0f64, 0.0f64, 0usize, 0usize);
        for row in f.values().chunks(f.width().max(1)) {
            for chunk in row.chunks(EXACT_SEARCH_CHUNK_PX) {
                let d = chunk.iter().map(|v| v.abs()).filter(|d| *d < f.saturation());
                let (s, m, n) = d.fold((0.0f64, 0.0f32, 0usize), |(s, m, n), d| (s + d as f64, m.max(d), n + 1));
                sum += s;
                px += n;
                if n > 0 {
                    chunks_sum += m as f64;
                    chunks += 1;
                }
            }
        }
        (sum / px.max(1) as f64, chunks_sum / chunks.max(1) as f64)
    };
    let ((mean0, reach0), (mean1, reach1)) = (reach(x0), reach(x1));
    Ok(json!({
        "what": "reach",
        "algorithm": "exact",
        "size_px": x1.width(),
        "chunk_px": EXACT_SEARCH_CHUNK_PX,
        "chunk_reach_px": reach1,
        "chunk_reach_256_px": reach0,
        "mean_abs_d_px": mean1,
        "mean_abs_d_256_px": mean0,
        "ratio_to_256": reach1 / reach0,
    }))
}

/// The JFA's passes alone (not the set-up before them or the field after), on the table's two
/// caves, timed in alternation, as a cost per pixel and pass: the 512² field takes one pass more
/// (9 against 8), so its time is 4 × 9/8 = 4.5 × the 256² one times the ratio of those costs.
fn jfa_passes(budget: Budget, one: &rayon::ThreadPool, walls: &[caldera::terrain::WallMap]) -> anyhow::Result<Value> {
    let [w0, w1, ..] = walls else {
        anyhow::bail!("the JFA's passes line needs the two caves");
    };
    let (mut r0, mut r1) = (JfaRun::new(w0, Algorithm::Jfa, None), JfaRun::new(w1, Algorithm::Jfa, None));
    let passes = |wall: &caldera::terrain::WallMap, run: &mut JfaRun| {
        run.restart(wall, Algorithm::Jfa, None);
        let t = Instant::now();
        run.run(usize::MAX);
        t.elapsed()
    };
    let (t0, t1) = one.install(|| measure_alternating_parts(budget, || passes(w0, &mut r0), || passes(w1, &mut r1)));
    let per = |t: f64, run: &JfaRun, wall: &caldera::terrain::WallMap| {
        t * 1e3 / (run.passes() * wall.width() * wall.height()) as f64
    };
    let (c0, c1) = (per(t0.median(), &r0, w0), per(t1.median(), &r1, w1));
    Ok(json!({
        "what": "jfa_passes",
        "algorithm": "jfa",
        "size_px": w1.width(),
        "passes": r1.passes(),
        "passes_256": r0.passes(),
        "median_us": t1.median(),
        "median_256_us": t0.median(),
        "ns_per_px_pass": c1,
        "ns_per_px_pass_256": c0,
        "ratio_to_256": t1.median() / t0.median(),
        "pixels_and_passes_ratio": (r1.passes() * w1.width() * w1.height()) as f64
            / (r0.passes() * w0.width() * w0.height()) as f64,
        "runs": t1.runs(),
    }))
}

/// Dead reckoning's full sweeps in each other form this CPU can run, each timed in alternation
/// with the form the field takes here (`DrSweeps::best`), on the table's two caves: why it takes
/// that one. Every form must give its bits.
fn dr_sweeps(
    budget: Budget,
    one: &rayon::ThreadPool,
    walls: &[caldera::terrain::WallMap],
) -> anyhow::Result<Vec<Value>> {
    let s = FieldSettings::full(Algorithm::DeadReckoning);
    let best = DrSweeps::best();
    let mut rows = Vec::new();
    for wall in walls {
        let mut ours = FieldEngine::new(s)?;
        let mut f0 = ours.compute(wall);
        for other in DrSweeps::available().into_iter().filter(|&o| o != best) {
            let mut theirs = FieldEngine::new(s)?;
            theirs.set_dr_sweeps(Some(other));
            let mut f1 = theirs.compute(wall);
            anyhow::ensure!(
                same_bits(&f0, &f1),
                "dead reckoning {} differs from {} at {}²",
                other.name(),
                best.name(),
                wall.width()
            );
            let (t0, t1) = one.install(|| {
                measure_alternating(budget, || ours.compute_into(wall, &mut f0), || theirs.compute_into(wall, &mut f1))
            });
            rows.push(json!({
                "what": "sweeps",
                "algorithm": "dead-reckoning",
                "size_px": wall.width(),
                "form": other.name(),
                "median_us": t1.median(),
                "runs": t1.runs(),
                "default_form": best.name(),
                "default_median_us": t0.median(),
            }));
        }
    }
    Ok(rows)
}

fn print_tables(report: &Value) {
    println!(
        "caldera bench field — cave(size, seed 1), medians, one thread unless noted; {}",
        report["machine"].as_str().unwrap_or("")
    );
    println!("errors in px against exact (band2 = pixels with |exact| <= 2 px, where particles collide)");
    println!(
        "{:<26} {:>5} {:>10} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>7}",
        "algorithm",
        "size",
        "median_us",
        "2thr_us",
        "x256",
        "x256_2thr",
        "max",
        "mean",
        "p99",
        "band2max",
        "band2mean",
        "band2p99",
        "wrong"
    );
    let rows = report["rows"].as_array().cloned().unwrap_or_default();
    for r in rows.iter().filter(|r| r["what"] == "full") {
        println!(
            "{:<26} {:>5} {:>10} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>7}",
            r["algorithm"].as_str().unwrap_or(""),
            r["size_px"],
            num(r, "median_us"),
            num(r, "median_2_threads_us"),
            num(r, "ratio_to_256"),
            num(r, "ratio_2_threads_to_256"),
            num(r, "max_err_px"),
            num(r, "mean_err_px"),
            num(r, "p99_err_px"),
            num(r, "band2_max_err_px"),
            num(r, "band2_mean_err_px"),
            num(r, "band2_p99_err_px"),
            num(r, "wrong_sign_share"),
        );
    }
    for r in rows.iter().filter(|r| r["what"] == "scaling") {
        println!(
            "{} on {} ({}²): {} us against {} us at 256², x256 {} (the same distances, 4 × the pixels)",
            r["algorithm"].as_str().unwrap_or(""),
            r["map"].as_str().unwrap_or(""),
            r["size_px"],
            num(r, "median_us"),
            num(r, "median_256_us"),
            num(r, "ratio_to_256"),
        );
    }
    for r in rows.iter().filter(|r| r["what"] == "linear") {
        println!(
            "{} by {} (linear in the pixels, the same bits): {} us at 256², {} us at {}², x256 {}",
            r["algorithm"].as_str().unwrap_or(""),
            r["method"].as_str().unwrap_or(""),
            num(r, "median_256_us"),
            num(r, "median_us"),
            r["size_px"],
            num(r, "ratio_to_256"),
        );
    }
    for r in rows.iter().filter(|r| r["what"] == "reach") {
        println!(
            "{}'s row search reaches each {}-px chunk's farthest |d|: {} px at 256², {} px at {}², x256 {} \
             (mean |d| {} and {} px)",
            r["algorithm"].as_str().unwrap_or(""),
            r["chunk_px"],
            num(r, "chunk_reach_256_px"),
            num(r, "chunk_reach_px"),
            r["size_px"],
            num(r, "ratio_to_256"),
            num(r, "mean_abs_d_256_px"),
            num(r, "mean_abs_d_px"),
        );
    }
    for r in rows.iter().filter(|r| r["what"] == "jfa_passes") {
        println!(
            "{}'s passes alone: {} at 256², {} ns a pixel and pass; {} at {}², {} ns; x256 {} \
             (the pixels and passes alone: {})",
            r["algorithm"].as_str().unwrap_or(""),
            r["passes_256"],
            num(r, "ns_per_px_pass_256"),
            r["passes"],
            r["size_px"],
            num(r, "ns_per_px_pass"),
            num(r, "ratio_to_256"),
            num(r, "pixels_and_passes_ratio"),
        );
    }
    for r in rows.iter().filter(|r| r["what"] == "sweeps") {
        println!(
            "{}'s sweeps {} at {}²: {} us, against {} us {} (this CPU's form), alternated",
            r["algorithm"].as_str().unwrap_or(""),
            r["form"].as_str().unwrap_or(""),
            r["size_px"],
            num(r, "median_us"),
            num(r, "default_median_us"),
            r["default_form"].as_str().unwrap_or(""),
        );
    }
    println!();
    println!("incremental update after a brush edit (256², band 16 px), one thread");
    println!("{:<26} {:>10} {:>10} {:>10} {:>10}", "algorithm", "radius_px", "median_us", "p95_us", "region_px");
    for r in rows.iter().filter(|r| r["what"] == "incremental") {
        println!(
            "{:<26} {:>10} {:>10} {:>10} {:>10}",
            r["algorithm"].as_str().unwrap_or(""),
            r["brush_radius_px"],
            num(r, "median_us"),
            num(r, "p95_us"),
            r["region_px"]
        );
    }
}
