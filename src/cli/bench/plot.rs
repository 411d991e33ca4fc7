//! The accuracy-versus-time picture of `bench field --plot`: an SVG scatter plot, log-log, one
//! labelled point per algorithm (256² rows), written by hand (no plotting crate needed for this).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use serde_json::Value;

use caldera::atomic_file::{AtomicOptions, write_atomic};

/// Errors below this are drawn on the floor line (exact is 0).
const FLOOR_PX: f64 = 1e-3;

pub fn accuracy_svg(path: &Path, rows: &[Value]) -> anyhow::Result<()> {
    if path.extension().and_then(|e| e.to_str()) != Some("svg") {
        anyhow::bail!("{}: the plot is written as SVG; give a file name ending in .svg", path.display());
    }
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
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="13">"##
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
    for (name, us, max, band) in &pts {
        let (x, y, yb) = (px(*us), py(*max), py(*band));
        let _ = writeln!(s, r##"<line x1="{x}" y1="{y}" x2="{x}" y2="{yb}" stroke="#e08" stroke-dasharray="3,3"/>"##);
        let _ = writeln!(
            s,
            r##"<circle cx="{x}" cy="{y}" r="5" fill="#c03"/><circle cx="{x}" cy="{yb}" r="4" fill="none" stroke="#06c" stroke-width="2"/>"##
        );
        let _ = writeln!(s, r##"<text x="{}" y="{}">{}</text>"##, x + 8.0, y - 6.0, escape(name));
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
    write_atomic(path, s.as_bytes(), AtomicOptions::default()).with_context(|| format!("writing {}", path.display()))
}

fn fmt_pow(e: i32) -> String {
    let v = 10f64.powi(e);
    if e >= 0 { format!("{v:.0}") } else { format!("{v}") }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
