//! The set bits of a mask, lowest first: the order in which the collide job sums a cell's pairs
//! and the serial effects passes visit a block's candidates; and those blocks' masks. Owns
//! nothing else.

/// The indices of the set bits of `mask`, lowest first.
#[inline(always)]
pub(crate) fn set_bits(mask: impl Into<u64>) -> impl Iterator<Item = usize> {
    let mut mask: u64 = mask.into();
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            k
        })
    })
}

/// Which of the (up to) 64 indices from `k0` below `n` `keep` holds for, as bits: evaluated for
/// the whole block, branch-free (a lane loop the compiler vectorises, where a test per particle
/// in a pass's loop was most of the pass when few particles are candidates), before any index
/// of the block is handled; so `keep` must not depend on what is done to another index of its
/// block.
#[inline(always)]
pub(crate) fn block(k0: usize, n: usize, keep: impl Fn(usize) -> bool) -> u64 {
    let mut mask = 0u64;
    for j in 0..64.min(n - k0) {
        mask |= (keep(k0 + j) as u64) << j;
    }
    mask
}
