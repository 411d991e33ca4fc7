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

/// Times `f` and `g` in alternation, so that the two sets of samples span the same stretch of
/// time: a ratio of their medians then does not move with the spells of a shared machine between
/// two measurements taken apart. Each round calls `f` `WARM` + `BLOCK` times, then `g` as
/// often, and keeps the last `BLOCK` calls of each: the first ones run with the other's state
/// in the caches and the branch predictor, and the figures are of warm calls, as [`measure`]'s
/// are.
pub fn measure_alternating<T, U>(
    budget: Budget,
    mut f: impl FnMut() -> T,
    mut g: impl FnMut() -> U,
) -> (Samples, Samples) {
    let time = |h: &mut dyn FnMut()| {
        let t = Instant::now();
        h();
        t.elapsed()
    };
    let (mut f, mut g) = (move || drop(std::hint::black_box(f())), move || drop(std::hint::black_box(g())));
    measure_alternating_parts(budget, || time(&mut f), || time(&mut g))
}

/// [`measure_alternating`] for calls that time the part of their work that counts and return
/// that duration, as [`measure_part`]'s do.
pub fn measure_alternating_parts(
    budget: Budget,
    mut f: impl FnMut() -> Duration,
    mut g: impl FnMut() -> Duration,
) -> (Samples, Samples) {
    const BLOCK: usize = 4;
    // Dead reckoning's wavefront branches on its data: after four 512² computes, its 256² calls
    // took (medians by call, Zen 3) 429, 379, 354, 335, 325, 324, 318, 315, 315, 313 us, where
    // back to back they take 290-305 (the branch-free chamfers: the same from the first call).
    // One call of warm-up left that kernel 15 % slow; five leave it within 3 %.
    const WARM: usize = 5;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let start = Instant::now();
    // Twice a single measurement's time, since each round runs both.
    while a.len() + BLOCK <= budget.max_runs && (a.len() < budget.min_runs || start.elapsed() < 2 * budget.min_time) {
        for (h, v) in [(&mut f as &mut dyn FnMut() -> Duration, &mut a), (&mut g, &mut b)] {
            for _ in 0..WARM {
                h();
            }
            for _ in 0..BLOCK {
                v.push(h().as_secs_f64() * 1e6);
            }
        }
    }
    a.sort_by(|x, y| x.total_cmp(y));
    b.sort_by(|x, y| x.total_cmp(y));
    (Samples(a), Samples(b))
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

/// "AMD EPYC (family 26 model 2), 2 cores, AVX-512" from /proc/cpuinfo (or what the OS reports):
/// the model, which the family and model numbers tell apart where the name does not (Zen 3 and
/// Zen 5 both say "AMD EPYC"), the cores, and the widest vectors the kernels take here, so that
/// figures from different hosts can be told apart.
pub fn machine() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    describe(&info, cores, vectors())
}

/// [`machine`]'s words from a /proc/cpuinfo text (its first processor's lines).
fn describe(info: &str, cores: usize, vectors: &str) -> String {
    let field = |name: &str| {
        info.lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == name))
            .and_then(|l| l.split(':').nth(1))
            .map(|m| m.trim().to_string())
    };
    let mut model = field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string());
    if let (Some(family), Some(number)) = (field("cpu family"), field("model")) {
        model = format!("{model} (family {family} model {number})");
    }
    format!("{model}, {cores} cores, {vectors}")
}

/// The widest vectors the field kernels take on this CPU.
fn vectors() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512bw") {
            return "AVX-512";
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return "AVX2";
        }
    }
    "no AVX2"
}

#[cfg(test)]
mod tests {
    use super::describe;

    #[test]
    fn the_machine_is_named_by_model_family_cores_and_vectors() {
        let info = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 26\nmodel\t\t: 2\n\
                    model name\t: AMD EPYC\nprocessor\t: 1\ncpu family\t: 25\nmodel\t\t: 1\n";
        assert_eq!(describe(info, 2, "AVX-512"), "AMD EPYC (family 26 model 2), 2 cores, AVX-512");
        // Without the numbers (another OS, another CPU) the name stands alone; without a name,
        // the architecture.
        assert_eq!(describe("model name\t: Some CPU\n", 4, "AVX2"), "Some CPU, 4 cores, AVX2");
        assert_eq!(describe("", 1, "no AVX2"), format!("{}, 1 cores, no AVX2", std::env::consts::ARCH));
    }
}
