//! How the simulation's reused buffers grow: the two capacity rules every buffer sized by a
//! particle, entry or cell count follows, so that no frame allocates once warm and no buffer
//! holds much more than its peak. Knows nothing of what the buffers hold.

/// Capacity for `n` elements, exactly. `reserve` may double instead, and since every worker is
/// given the largest capacity any has (see `Sim::share_scratch`), doubling could ratchet the
/// shared capacity up frame after frame once one buffer's capacity is not a power of two.
pub(crate) fn grow_to<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve_exact(n - v.len());
    }
}

/// Capacity for at least `n` elements, with an eighth more when it has to grow: buffers sized by
/// the particle or entry count grow once to a little above their peak, instead of doubling (which
/// would hold up to twice the memory for good).
pub(crate) fn reserve_with_headroom<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve_exact(n + n / 8 - v.len());
    }
}
