//! Cutting a job's outputs into disjoint packets and running the packets in parallel without
//! allocating: a recursive split along the packet bounds with `rayon::join` (kept awake, see
//! [`join_awake`]). Every packet writes only its own slice, so the result cannot depend on which
//! worker ran what.

/// Something that can be cut in two at an element index (a slice, or several slices cut alike).
pub(crate) trait Split: Sized + Send {
    fn split_at(self, mid: usize) -> (Self, Self);
}

impl<T: Send> Split for &mut [T] {
    fn split_at(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

/// An optional output (an effect the plan leaves out) splits into two `None`s.
impl<S: Split> Split for Option<S> {
    fn split_at(self, mid: usize) -> (Self, Self) {
        match self {
            Some(s) => {
                let (a, b) = s.split_at(mid);
                (Some(a), Some(b))
            }
            None => (None, None),
        }
    }
}

impl<A: Split, B: Split> Split for (A, B) {
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at(mid);
        let (b0, b1) = self.1.split_at(mid);
        ((a0, b0), (a1, b1))
    }
}

impl<A: Split, B: Split, C: Split> Split for (A, B, C) {
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at(mid);
        let (b0, b1) = self.1.split_at(mid);
        let (c0, c1) = self.2.split_at(mid);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

impl<A: Split, B: Split, C: Split, D: Split> Split for (A, B, C, D) {
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at(mid);
        let (b0, b1) = self.1.split_at(mid);
        let (c0, c1) = self.2.split_at(mid);
        let (d0, d1) = self.3.split_at(mid);
        ((a0, b0, c0, d0), (a1, b1, c1, d1))
    }
}

/// Runs `f(packet, first_element, data_of_packet)` for every packet, in parallel. `bounds` are the
/// element indices where packets start and end (`bounds[0]` is the first element of `data`,
/// `bounds.last()` one past its end); packet k covers `bounds[k]..bounds[k + 1]`.
pub(crate) fn run_packets<D: Split, F>(data: D, bounds: &[usize], packet0: usize, f: &F)
where
    F: Fn(usize, usize, D) + Sync,
{
    let n = bounds.len().saturating_sub(1);
    if n == 0 {
        return;
    }
    if n == 1 {
        f(packet0, bounds[0], data);
        return;
    }
    let mid = n / 2;
    let (left, right) = data.split_at(bounds[mid] - bounds[0]);
    join_awake(
        || run_packets(left, &bounds[..=mid], packet0, f),
        || run_packets(right, &bounds[mid..], packet0 + mid, f),
    );
}

/// `f` on every element of `items`, in parallel, split in halves with [`join_awake`].
pub(crate) fn each_awake<T: Send>(items: &mut [T], f: &(impl Fn(&mut T) + Sync)) {
    match items {
        [] => {}
        [one] => f(one),
        _ => {
            let (a, b) = items.split_at_mut(items.len() / 2);
            join_awake(|| each_awake(a, f), || each_awake(b, f));
        }
    }
}

/// `rayon::join`, except that a thread done with `a` while another still runs `b` keeps looking
/// for work instead of going to sleep. A rayon worker that waits on a stolen job falls asleep
/// after some 30 empty rounds, and waking it when `b` ends costs the frame 50-200 us on this
/// kind of machine (seen in the timeline as gaps between jobs) whenever the packets end unevenly.
/// If nobody has taken `b` when `a` ends, `join` runs it here as usual.
/// In an inline frame (one worker, see `spu_pool`), `a` then `b` on this thread.
pub(crate) fn join_awake<A: FnOnce() + Send, B: FnOnce() + Send>(a: A, b: B) {
    use std::sync::atomic::{AtomicBool, Ordering};
    if super::spu_pool::inline_frame() {
        a();
        b();
        return;
    }
    /// Marks `b` finished however it ends (a panic included, which `join` then passes on).
    struct Finished<'a>(&'a AtomicBool);
    impl Drop for Finished<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Release);
        }
    }
    let (started, done) = (AtomicBool::new(false), AtomicBool::new(false));
    rayon::join(
        || {
            a();
            if !started.load(Ordering::Acquire) {
                return;
            }
            // Busy: run what the pool has (b's own packets among it), and give the core up now
            // and then, for the case of more workers than cores.
            let mut idle = 0u32;
            while !done.load(Ordering::Acquire) {
                if rayon::yield_now() == Some(rayon::Yield::Executed) {
                    idle = 0;
                } else if idle < 64 {
                    idle += 1;
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
        },
        || {
            started.store(true, Ordering::Release);
            let _finished = Finished(&done);
            b();
        },
    );
}
