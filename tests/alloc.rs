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
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..frames {
        sim.step();
    }
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCS.load(Ordering::SeqCst)
}

fn main() {
    let mut failed = 0;
    // The dam break is in full motion after 60 frames: cells fill and empty every frame, which is
    // what would make a buffer grow. The deep pool is checked once it has settled.
    for (name, workers, warm, frames) in
        [("dam-break", 1, 60, 60), ("dam-break", 2, 60, 60), ("dam-break", 5, 60, 60), ("deep-pool", 2, 200, 100)]
    {
        let n = allocations(name, workers, warm, frames);
        let verdict = if n == 0 { "ok" } else { "FAILED" };
        println!("alloc: {name}, {workers} workers, {frames} frames after {warm}: {n} allocations ... {verdict}");
        if n != 0 {
            failed += 1;
        }
    }
    if failed > 0 {
        eprintln!("{failed} case(s) allocated during frames after warm-up");
        std::process::exit(1);
    }
}
