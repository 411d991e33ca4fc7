//! A tiny deterministic generator (xorshift32) for the unit tests' random cases, so that every
//! test draws the same cases on every machine. Test-only; owns nothing else.

/// A generator of `u32`s from `seed` (not 0), the same sequence everywhere.
pub(crate) fn xorshift32(mut seed: u32) -> impl FnMut() -> u32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed
    }
}
