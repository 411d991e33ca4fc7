//! The "exact Euclidean" 3×3 chamfer: weights 1 and √2 in f32. Despite its name it is the least
//! accurate 3×3 window (up to +8.2 % on the 22.5° directions); the talk's point that integer
//! windows beat it is one of the rows of `caldera bench field`.

use super::chamfer::Taps;

pub(crate) fn taps() -> Taps<f32> {
    let d = std::f32::consts::SQRT_2;
    Taps::new(&[(-1, -1, d), (0, -1, 1.0), (1, -1, d)], 1.0)
}
