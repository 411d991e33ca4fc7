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

/// For every block of 64 of `flags` (the last one shorter), the bits of the flags that have
/// `bit` set, lowest index first, into `out` (one word a block; its capacity kept): what
/// [`block`] gives for one flag, for the whole array at once and built for each instruction set,
/// so that it becomes vector tests (16 flags an instruction on AVX-512, where [`block`] in the
/// serial passes ran a test a particle: the motion-event pass on `mixed` took 14 µs a frame of
/// it, then 3).
#[multiversion::multiversion(targets = "simd")]
pub(crate) fn flag_masks(flags: &[u8], bit: u8, out: &mut Vec<u64>) {
    masks_of(flags, |f| f & bit != 0, out);
}

/// [`flag_masks`] for the words that are not zero (the particles that have an owner).
#[multiversion::multiversion(targets = "simd")]
pub(crate) fn nonzero_masks(words: &[u32], out: &mut Vec<u64>) {
    masks_of(words, |w| w != 0, out);
}

/// [`flag_masks`] for the bytes equal to `value` (the particles of one material).
#[multiversion::multiversion(targets = "simd")]
pub(crate) fn equal_masks(bytes: &[u8], value: u8, out: &mut Vec<u64>) {
    masks_of(bytes, |b| b == value, out);
}

/// [`flag_masks`] for the values above `t`, or NaN (the particles hot enough, or in doubt).
#[multiversion::multiversion(targets = "simd")]
pub(crate) fn above_masks(values: &[f32], t: f32, out: &mut Vec<u64>) {
    masks_of(values, |v| (v > t) | v.is_nan(), out);
}

/// The masks of the helpers above: one word a block of 64 of `values`, bit j set where `keep`
/// holds for value j of the block. Inlined into each helper's versions, so that each is built
/// with its own test for each instruction set.
#[inline(always)]
fn masks_of<T: Copy>(values: &[T], keep: impl Fn(T) -> bool, out: &mut Vec<u64>) {
    out.clear();
    let word = |c: &[T]| c.iter().enumerate().fold(0, |m, (j, &v)| m | (keep(v) as u64) << j);
    let mut chunks = values.chunks_exact(64);
    for c in &mut chunks {
        out.push(word(c));
    }
    let rest = chunks.remainder();
    if !rest.is_empty() {
        out.push(word(rest));
    }
}

/// The indices of the set bits of `words`, word k standing for indices 64k..64k + 64, lowest
/// first: how the serial passes visit the candidates of the masks above.
#[inline(always)]
pub(crate) fn set_indices(words: impl Iterator<Item = u64>) -> impl Iterator<Item = usize> {
    words.enumerate().flat_map(|(b, mask)| set_bits(mask).map(move |j| b * 64 + j))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each whole-array helper against the per-block reference [`block`], on lengths around the
    /// block size (the short last block is where an off-by-one would hide) and values that hit
    /// every branch (NaN counts as above, as the melt pass wants it).
    #[test]
    fn masks_match_block_by_block() {
        for n in [0usize, 1, 2, 63, 64, 65, 127, 128, 200] {
            let bytes: Vec<u8> = (0..n).map(|i| ((i * 37 + 11) % 7) as u8).collect();
            let words: Vec<u32> = (0..n).map(|i| ((i * 13) % 5) as u32).collect();
            let values: Vec<f32> = (0..n).map(|i| if i % 9 == 4 { f32::NAN } else { (i % 11) as f32 - 5.0 }).collect();
            let blocks = n.div_ceil(64);
            let reference =
                |keep: &dyn Fn(usize) -> bool| -> Vec<u64> { (0..blocks).map(|b| block(b * 64, n, keep)).collect() };
            let mut out = vec![u64::MAX; 3];
            flag_masks(&bytes, 2, &mut out);
            assert_eq!(out, reference(&|i| bytes[i] & 2 != 0), "flag_masks, n = {n}");
            nonzero_masks(&words, &mut out);
            assert_eq!(out, reference(&|i| words[i] != 0), "nonzero_masks, n = {n}");
            equal_masks(&bytes, 3, &mut out);
            assert_eq!(out, reference(&|i| bytes[i] == 3), "equal_masks, n = {n}");
            above_masks(&values, 1.0, &mut out);
            assert_eq!(out, reference(&|i| values[i] > 1.0 || values[i].is_nan()), "above_masks, n = {n}");
        }
    }
}
