//! The SPU pool: N rayon workers, one of which stays parked as the frame's *driver*. A frame is
//! handed to the driver through a mutex and a condition variable and runs entirely inside the
//! pool, so every `join` of its jobs goes to a worker's own deque. Entering a rayon pool from
//! outside (`install`) pushes onto the pool's global injector, which allocates a fresh block every
//! 63 entries; with the driver, a warmed-up frame allocates nothing at all.
//!
//! As many further workers as the machine has other cores are *helpers*: parked between frames,
//! and during one polling the pool for work (`rayon::yield_now`) instead of going to sleep when
//! they find none. An idle rayon worker falls asleep within tens of microseconds, and waking it
//! costs the pushing thread a system call and the job the sleeper's wake-up time (measured here:
//! ~20 µs and ~40 µs more, five times a frame); a frame's serial stretches (the pressure
//! solve's) are longer than that. While the caller steps frames back to back, the driver and the
//! helpers also watch for the next frame for a while before they park (see `linger`). Parked
//! workers run no other rayon work, so the pool is used only inside [`SpuPool::run`]. Owns only
//! the threads and the hand-off; knows nothing of particles or jobs.
//!
//! A pool of one worker has no threads: the frame runs on the caller's own thread ("inline"),
//! every split serially. Handing a frame to a parked driver and back costs two wake-ups, which
//! on this kind of machine are 50-150 us each, and one worker gains nothing from them.

use std::any::Any;
use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// A task borrowed for the length of one [`SpuPool::run`] call, its lifetime erased.
struct TaskPtr(*mut (dyn FnMut() + Send + 'static));

// SAFETY: the pointee is `Send`; `run` keeps it alive and untouched until the driver is done.
unsafe impl Send for TaskPtr {}

#[derive(Default)]
struct Slot {
    task: Option<TaskPtr>,
    finished: bool,
    panic: Option<Box<dyn Any + Send>>,
    quit: bool,
    /// Driver and helpers that have started their loops.
    started: usize,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    go: Condvar,
    done: Condvar,
    /// A frame is running: helpers poll for work. Set under the slot's lock (so that a helper
    /// checking it there cannot miss the wake-up), cleared by the driver when the frame is done.
    frame: AtomicBool,
    help: Condvar,
    /// The driver's wait for the last frame (from the end of the one before), ns; the caller
    /// steps frames back to back when it is shorter than [`LINGER`] (see [`linger`]).
    last_gap_ns: AtomicU64,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // No code runs user work while holding the lock, so a poisoned lock holds a valid slot.
        self.slot.lock().unwrap_or_else(|e| e.into_inner())
    }
}

pub(crate) struct SpuPool {
    /// The workers and the hand-off to the driver; `None` for one worker (inline frames).
    threads: Option<(rayon::ThreadPool, Arc<Shared>)>,
}

thread_local! {
    /// This thread is running an inline frame (see the module's comment).
    static INLINE: Cell<bool> = const { Cell::new(false) };
}

/// Whether the current thread runs a frame inline, where every split is serial.
pub(crate) fn inline_frame() -> bool {
    INLINE.with(|c| c.get())
}

/// The index of the worker running this code inside a frame (0 in an inline frame).
pub(crate) fn worker_index() -> usize {
    if inline_frame() { 0 } else { rayon::current_thread_index().unwrap_or(0) }
}

/// Sets [`INLINE`] for its lifetime (a panic included), restoring what it was.
struct InlineGuard(bool);

impl InlineGuard {
    fn enter() -> InlineGuard {
        InlineGuard(INLINE.with(|c| c.replace(true)))
    }
}

impl Drop for InlineGuard {
    fn drop(&mut self) {
        INLINE.with(|c| c.set(self.0));
    }
}

impl SpuPool {
    pub(crate) fn new(workers: usize) -> Result<SpuPool, rayon::ThreadPoolBuildError> {
        if workers <= 1 {
            return Ok(SpuPool { threads: None });
        }
        let pool =
            rayon::ThreadPoolBuilder::new().num_threads(workers).thread_name(|i| format!("caldera-spu-{i}")).build()?;
        // No frame has come back to back yet: nobody lingers before the first.
        let shared = Arc::new(Shared { last_gap_ns: AtomicU64::new(u64::MAX), ..Shared::default() });
        let s = shared.clone();
        pool.spawn(move || drive(&s));
        // Helpers on the other cores, never more: a helper polls, so two on one core would take
        // turns at nothing.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let helpers = workers.min(cores).saturating_sub(1);
        for _ in 0..helpers {
            let s = shared.clone();
            pool.spawn(move || help(&s));
        }
        // Until every loop has a thread of its own, the others' jobs wait in the pool's queue,
        // and a worker looking for work (the driver inside a frame, a helper) would run one
        // nested, never to return. So no frame starts before they all have.
        let mut slot = shared.lock();
        while slot.started < 1 + helpers {
            slot = shared.done.wait(slot).unwrap_or_else(|e| e.into_inner());
        }
        drop(slot);
        Ok(SpuPool { threads: Some((pool, shared)) })
    }

    /// Runs `f` inside the frame's pool, for jobs that split themselves with `join`, inside
    /// [`SpuPool::run`] only: on the calling worker, without entering the pool from outside
    /// (outside a frame every worker may be parked, and a job entered from outside would wait
    /// forever); in an inline frame, on this thread.
    pub(crate) fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.threads {
            None => {
                assert!(inline_frame(), "the SPU pool is used only inside SpuPool::run");
                f()
            }
            Some((pool, _)) => {
                assert!(pool.current_thread_index().is_some(), "the SPU pool is used only inside SpuPool::run");
                pool.install(f)
            }
        }
    }

    /// `par` (a rayon parallel iterator's work) inside the pool, or `seq`, the same work as a
    /// plain iterator, in an inline frame: rayon's iterators outside a pool would enter the
    /// global one. Both take `data`, the slices the work writes.
    pub(crate) fn rows<D: Send, R: Send>(
        &self,
        data: D,
        par: impl FnOnce(D) -> R + Send,
        seq: impl FnOnce(D) -> R,
    ) -> R {
        if self.threads.is_none() {
            assert!(inline_frame(), "the SPU pool is used only inside SpuPool::run");
            seq(data)
        } else {
            self.install(move || par(data))
        }
    }

    /// Runs `f` on the driver worker (inline, on this thread, for one worker) and returns its
    /// result; a panic in `f` is re-raised here.
    pub(crate) fn run<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        let Some((_, shared)) = &self.threads else {
            let _inline = InlineGuard::enter();
            return f();
        };
        let mut f = Some(f);
        let mut out: Option<R> = None;
        let mut call = || {
            if let Some(f) = f.take() {
                out = Some(f());
            }
        };
        let short: &mut (dyn FnMut() + Send + '_) = &mut call;
        // SAFETY: only the lifetime is changed. The driver calls the task and reports back before
        // this function returns, and nothing else touches `call` meanwhile, so the borrow never
        // outlives its referent.
        let task: *mut (dyn FnMut() + Send + 'static) = unsafe { std::mem::transmute(short) };
        let mut slot = shared.lock();
        slot.task = Some(TaskPtr(task));
        slot.finished = false;
        shared.frame.store(true, Ordering::Release);
        shared.go.notify_one();
        shared.help.notify_all();
        while !slot.finished {
            slot = shared.done.wait(slot).unwrap_or_else(|e| e.into_inner());
        }
        let panic = slot.panic.take();
        drop(slot);
        if let Some(p) = panic {
            resume_unwind(p);
        }
        out.expect("the driver ran the task")
    }
}

impl Drop for SpuPool {
    fn drop(&mut self) {
        if let Some((_, shared)) = &self.threads {
            shared.lock().quit = true;
            shared.go.notify_one();
            shared.help.notify_all();
        }
    }
}

/// The driver's loop: wait for a task, run it, report, until told to quit.
fn drive(shared: &Shared) {
    started(shared);
    // When the last frame ended; none yet.
    let mut ended: Option<Instant> = None;
    loop {
        linger(shared);
        let mut slot = shared.lock();
        while slot.task.is_none() && !slot.quit {
            slot = shared.go.wait(slot).unwrap_or_else(|e| e.into_inner());
        }
        if slot.quit {
            return;
        }
        let Some(TaskPtr(task)) = slot.task.take() else { continue };
        drop(slot);
        let gap = ended.map_or(u64::MAX, |t| t.elapsed().as_nanos().min(u64::MAX as u128) as u64);
        shared.last_gap_ns.store(gap, Ordering::Relaxed);
        // SAFETY: `run` is blocked until `finished` is set below, keeping the task alive.
        let result = catch_unwind(AssertUnwindSafe(|| unsafe { (*task)() }));
        shared.frame.store(false, Ordering::Release);
        ended = Some(Instant::now());
        let mut slot = shared.lock();
        slot.panic = result.err();
        slot.finished = true;
        shared.done.notify_one();
    }
}

/// How long the driver and the helpers keep watching for the next frame after one ends, when
/// frames come back to back, before they park.
const LINGER: Duration = Duration::from_micros(500);

/// After a frame, while the caller steps frames back to back (the driver waited less than
/// [`LINGER`] for the last one): waits up to [`LINGER`] for the next frame, giving the core up to
/// anyone else who wants it all the while. Parked, the workers cost every frame two wake-ups
/// (measured here, two workers: medians of 30-60 µs from the hand-off to the frame's start and
/// of 65-80 µs from its end to the caller's return, mostly the host waking an idle virtual
/// core); watching, 2-11 µs and 3-50 µs. A caller that paces its frames (an editor at 60 Hz)
/// waits longer than that between them, and the workers park at once.
fn linger(shared: &Shared) {
    if shared.last_gap_ns.load(Ordering::Relaxed) >= LINGER.as_nanos() as u64 {
        return;
    }
    let t = Instant::now();
    while !shared.frame.load(Ordering::Acquire) && t.elapsed() < LINGER {
        std::thread::yield_now();
    }
}

/// Counts a loop in as started.
fn started(shared: &Shared) {
    shared.lock().started += 1;
    shared.done.notify_all();
}

/// A helper's loop: parked between frames; during one, take any job the pool has, and when there
/// is none poll again (after a while letting the OS run others: the machine may be shared).
fn help(shared: &Shared) {
    started(shared);
    loop {
        linger(shared);
        {
            let mut slot = shared.lock();
            while !shared.frame.load(Ordering::Acquire) && !slot.quit {
                slot = shared.help.wait(slot).unwrap_or_else(|e| e.into_inner());
            }
            if slot.quit {
                return;
            }
        }
        let mut idle = 0u32;
        while shared.frame.load(Ordering::Acquire) {
            if rayon::yield_now() == Some(rayon::Yield::Executed) {
                idle = 0;
            } else {
                idle = idle.saturating_add(1);
                if idle < 4096 {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The driver measures the caller's pace: a caller that pauses between frames is seen to (the
    /// gap is at least the pause, so the workers park at once), one that steps frames back to
    /// back gets every result while the workers watch for the next frame (no frame lost or
    /// run twice), and a pool whose workers linger is dropped as cleanly as one whose workers
    /// park.
    #[test]
    fn lingers_only_for_a_caller_that_steps_back_to_back() {
        let pool = SpuPool::new(2).unwrap();
        let gap = |pool: &SpuPool| pool.threads.as_ref().map(|(_, s)| s.last_gap_ns.load(Ordering::Relaxed));
        assert_eq!(gap(&pool), Some(u64::MAX), "no frame yet");
        let pause = Duration::from_millis(3);
        for k in 0..5u64 {
            assert_eq!(pool.run(|| k * 3), k * 3);
            std::thread::sleep(pause);
        }
        assert!(gap(&pool).is_some_and(|g| g >= pause.as_nanos() as u64), "gap {:?} ns", gap(&pool));
        let mut sum = 0;
        for k in 0..2_000u64 {
            sum += pool.run(|| pool.install(|| rayon::join(|| k, || 1)).0 + 1);
        }
        assert_eq!(sum, (0..2_000u64).map(|k| k + 1).sum::<u64>());
        drop(pool);
    }

    #[test]
    fn runs_tasks_in_the_pool_and_returns_their_results() {
        let pool = SpuPool::new(3).unwrap();
        for k in 0..100u64 {
            let mut v = vec![0u64; 1000];
            let sum = pool.run(|| {
                assert!(rayon::current_thread_index().is_some(), "the task runs on a worker");
                let (a, b) = v.split_at_mut(500);
                pool.install(|| {
                    rayon::join(|| a.iter_mut().for_each(|x| *x = k), || b.iter_mut().for_each(|x| *x = 2 * k))
                });
                v.iter().sum::<u64>()
            });
            assert_eq!(sum, 500 * k + 1000 * k);
        }
    }

    /// One worker: the task runs on the caller's thread, marked inline, as worker 0, and the
    /// pool's `install` and `rows` run there too (serially); the mark ends with the task, a
    /// panicking one included.
    #[test]
    fn one_worker_runs_tasks_inline_on_the_callers_thread() {
        let pool = SpuPool::new(1).unwrap();
        let caller = std::thread::current().id();
        assert!(!inline_frame());
        let (on_caller, marked, index, via_rows) = pool.run(|| {
            let mut v = [0u32; 4];
            let n = pool.rows(
                &mut v[..],
                |v| v.len(),
                |v| {
                    v.fill(7);
                    v.len()
                },
            );
            let same = pool.install(|| std::thread::current().id()) == caller;
            (same, inline_frame(), worker_index(), (n, v))
        });
        assert!(on_caller && marked);
        assert_eq!((index, via_rows), (0, (4, [7; 4])));
        assert!(!inline_frame(), "the mark ends with the task");
        let r = catch_unwind(AssertUnwindSafe(|| pool.run(|| panic!("boom"))));
        assert!(r.is_err() && !inline_frame());
        assert_eq!(pool.run(|| 7), 7);
    }

    #[test]
    fn a_panic_in_a_task_reaches_the_caller_and_the_pool_still_works() {
        let pool = SpuPool::new(2).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| pool.run(|| panic!("boom"))));
        assert!(r.is_err());
        assert_eq!(pool.run(|| 7), 7);
    }
}
