//! The accuracy-versus-time picture of `bench field --plot`: an SVG scatter plot, log-log, one
//! labelled point per algorithm (256² rows), written by hand (no plotting crate needed for this).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use serde_json::Value;

use caldera::atomic_file::{AtomicOptions, write_atomic};

/// Errors below this are drawn on the floor line (exact is 0).
const FLOOR_PX: f64 = 1e-3;

/// Writes the plot as `.svg`, or as `.png` (the same SVG rendered by resvg with the system fonts).
pub fn accuracy_plot(path: &Path, rows: &[Value]) -> anyhow::Result<()> {
    let svg = accuracy_svg(rows);
    let bytes = match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => svg.into_bytes(),
        Some("png") => render_png(&svg)?,
        _ => anyhow::bail!(
            "{}: the plot is written as .svg or .png; give a file name ending in one of them",
            path.display()
        ),
    };
    write_atomic(path, &bytes, AtomicOptions::default()).with_context(|| format!("writing {}", path.display()))
}

fn render_png(svg: &str) -> anyhow::Result<Vec<u8>> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    let tree = usvg::Tree::from_str(svg, &opt)?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| anyhow::anyhow!("plot has no size"))?;
    resvg::render(&tree, tiny_skia::Transform::identity(), &mut pixmap.as_mut());
    Ok(pixmap.encode_png()?)
}

fn accuracy_svg(rows: &[Value]) -> String {
    let pts: Vec<(String, f64, f64, f64)> = rows
        .iter()
        .filter(|r| r["what"] == "full" && r["size_px"] == 256)
        .filter_map(|r| {
            Some((
                r["algorithm"].as_str()?.to_string(),
                r["median_us"].as_f64()?,
                r["max_err_px"].as_f64()?.max(FLOOR_PX),
                r["band2_max_err_px"].as_f64()?.max(FLOOR_PX),
            ))
        })
        .collect();
    let (w, h) = (900.0, 560.0);
    let (l, r, t, b) = (80.0, 40.0, 50.0, 60.0);
    let xs: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let xmin = xs.iter().cloned().fold(f64::INFINITY, f64::min).max(1e-3).log10().floor();
    let xmax = xs.iter().cloned().fold(0.0, f64::max).max(1e-3).log10().ceil().max(xmin + 1.0);
    let ymin = FLOOR_PX.log10();
    let ymax = pts.iter().map(|p| p.2).fold(1.0, f64::max).log10().ceil().max(ymin + 1.0);
    let px = |v: f64| l + (v.log10() - xmin) / (xmax - xmin) * (w - l - r);
    let py = |v: f64| h - b - (v.log10() - ymin) / (ymax - ymin) * (h - t - b);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="DejaVu Sans, Arial, sans-serif" font-size="13">"##
    );
    let _ = writeln!(s, r##"<rect width="100%" height="100%" fill="white"/>"##);
    let _ = writeln!(
        s,
        r##"<text x="{}" y="28" font-size="17" text-anchor="middle">What accuracy costs in time (256² cave, one thread)</text>"##,
        w / 2.0
    );
    for e in (xmin as i32)..=(xmax as i32) {
        let x = px(10f64.powi(e));
        let _ = writeln!(
            s,
            r##"<line x1="{x}" y1="{t}" x2="{x}" y2="{}" stroke="#ddd"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"##,
            h - b,
            h - b + 18.0,
            fmt_pow(e)
        );
    }
    for e in (ymin as i32)..=(ymax as i32) {
        let y = py(10f64.powi(e));
        let _ = writeln!(
            s,
            r##"<line x1="{l}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end">{}</text>"##,
            w - r,
            l - 8.0,
            y + 4.0,
            fmt_pow(e)
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="{}" y="{}" text-anchor="middle">median time of a full compute (µs, log)</text>"##,
        w / 2.0,
        h - 15.0
    );
    let _ = writeln!(
        s,
        r##"<text x="20" y="{}" transform="rotate(-90 20 {})" text-anchor="middle">error against exact (px, log; exact drawn at 0.001)</text>"##,
        h / 2.0,
        h / 2.0
    );
    for (k, (name, us, max, band)) in pts.iter().enumerate() {
        let (x, y, yb) = (px(*us), py(*max), py(*band));
        let _ = writeln!(s, r##"<line x1="{x}" y1="{y}" x2="{x}" y2="{yb}" stroke="#e08" stroke-dasharray="3,3"/>"##);
        let _ = writeln!(
            s,
            r##"<circle cx="{x}" cy="{y}" r="5" fill="#c03"/><circle cx="{x}" cy="{yb}" r="4" fill="none" stroke="#06c" stroke-width="2"/>"##
        );
        // Staggered so that neighbouring labels do not print over each other.
        let dy = -6.0 + 14.0 * (k % 3) as f64;
        let _ = writeln!(s, r##"<text x="{}" y="{}">{}</text>"##, x + 8.0, y + dy, escape(name));
    }
    let _ = writeln!(
        s,
        r##"<circle cx="{}" cy="{}" r="5" fill="#c03"/><text x="{}" y="{}">max error, whole field</text>"##,
        w - 260.0,
        t + 10.0,
        w - 248.0,
        t + 14.0
    );
    let _ = writeln!(
        s,
        r##"<circle cx="{}" cy="{}" r="4" fill="none" stroke="#06c" stroke-width="2"/><text x="{}" y="{}">max error where |d| ≤ 2 px</text>"##,
        w - 260.0,
        t + 30.0,
        w - 248.0,
        t + 34.0
    );
    s.push_str("</svg>\n");
    s
}

fn fmt_pow(e: i32) -> String {
    let v = 10f64.powi(e);
    if e >= 0 { format!("{v:.0}") } else { format!("{v}") }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
