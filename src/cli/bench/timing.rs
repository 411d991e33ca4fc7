//! Repeated timing with medians, and a description of the machine for the report.

use std::time::{Duration, Instant};

/// How long and how often to repeat a measurement.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    pub min_runs: usize,
    pub max_runs: usize,
    pub min_time: Duration,
}

impl Budget {
    pub fn new(quick: bool) -> Self {
        if quick {
            Budget { min_runs: 3, max_runs: 50, min_time: Duration::from_millis(20) }
        } else {
            Budget { min_runs: 21, max_runs: 5000, min_time: Duration::from_millis(400) }
        }
    }
}

/// Sorted samples of one measurement, in microseconds.
#[derive(Clone, Debug)]
pub struct Samples(Vec<f64>);

impl Samples {
    pub fn median(&self) -> f64 {
        percentile(&self.0, 0.5)
    }
    pub fn p95(&self) -> f64 {
        percentile(&self.0, 0.95)
    }
    pub fn runs(&self) -> usize {
        self.0.len()
    }
}

/// The `q` quantile of sorted data (nearest rank).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The median of unsorted samples (sorts them in place).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    percentile(v, 0.5)
}

/// Times `f` repeatedly.
pub fn measure<T>(budget: Budget, mut f: impl FnMut() -> T) -> Samples {
    measure_part(budget, || {
        let t = Instant::now();
        std::hint::black_box(f());
        t.elapsed()
    })
}

/// Repeats `f`, which times the part of its work that counts and returns that duration (so that
/// set-up work between measurements stays out of the figures).
pub fn measure_part(budget: Budget, mut f: impl FnMut() -> Duration) -> Samples {
    // One warm-up call fills caches and scratch buffers.
    f();
    let mut v = Vec::new();
    let start = Instant::now();
    while v.len() < budget.max_runs && (v.len() < budget.min_runs || start.elapsed() < budget.min_time) {
        v.push(f().as_secs_f64() * 1e6);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Samples(v)
}

/// "Intel(R) Xeon(R) Processor, 2 cores" from /proc/cpuinfo (or what the OS reports).
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model}, {cores} cores")
}
