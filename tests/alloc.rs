//! Zero allocations per frame after warm-up: a counting global allocator around the system one.
//! It lives in its own test binary (without the libtest harness, which allocates on its own
//! threads) because a global allocator counts every thread of the process.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use caldera::fluid::scenes;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `frames` frames of `name` after `warm` frames of warm-up, on `workers`.
fn allocations(name: &str, workers: usize, warm: usize, frames: usize) -> usize {
    let mut scene = scenes::by_name(name, 1).expect("built-in scene");
    scene.settings.workers = workers;
    let mut sim = scene.into_sim().expect("scene builds");
    for _ in 0..warm {
        sim.step();
    }
    counted(|| {
        for _ in 0..frames {
            sim.step();
        }
    })
}

/// Allocations made by `f`.
fn counted(f: impl FnOnce()) -> usize {
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    f();
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCS.load(Ordering::SeqCst)
}

/// Allocations made by adding `batches` batches of `per` particles (each `Sim::spawn_many`) to a
/// running dam break.
fn batch_allocations(batches: usize, per: usize) -> usize {
    let mut sim = scenes::by_name("dam-break", 1).expect("built-in scene").into_sim().expect("scene builds");
    sim.step();
    let new: Vec<_> = (0..batches * per)
        .map(|k| caldera::fluid::NewParticle::at(glam::Vec2::new(10.0 + (k % 200) as f32, 10.0 + (k / 200) as f32), 0))
        .collect();
    counted(|| {
        for b in new.chunks(per) {
            sim.spawn_many(b).expect("room for them");
        }
    })
}

fn main() {
    let mut failed = 0;
    // Batches added to a running simulation grow its arrays by an eighth when they must grow, not
    // to the exact new length each time (which would copy every array per batch): 20,000
    // particles onto 32,768 in 200 batches need at most ln(52,768 / 32,768) / ln(9/8) + 1 = 5
    // growths of each of the 13 per-particle arrays and id tables (6 allowed).
    let n = batch_allocations(200, 100);
    let verdict = if n <= 13 * 6 { "ok" } else { "FAILED" };
    println!("alloc: 200 batches of 100 particles added: {n} allocations (at most 78) ... {verdict}");
    if n > 13 * 6 {
        failed += 1;
    }
    // The dam break is in full motion after 60 frames: cells fill and empty every frame, which is
    // what would make a buffer grow. The deep pool is checked once it has settled.
    for (name, workers, warm, frames) in
        [("dam-break", 1, 60, 60), ("dam-break", 2, 60, 60), ("dam-break", 5, 60, 60), ("deep-pool", 2, 200, 100)]
    {
        let n = allocations(name, workers, warm, frames);
        let verdict = if n == 0 { "ok" } else { "FAILED" };
        let on = if workers == 1 { "1 worker".to_string() } else { format!("{workers} workers") };
        println!("alloc: {name}, {on}, {frames} frames after {warm}: {n} allocations ... {verdict}");
        if n != 0 {
            failed += 1;
        }
    }
    if failed > 0 {
        eprintln!("{failed} case(s) allocated during frames after warm-up");
        std::process::exit(1);
    }
}
