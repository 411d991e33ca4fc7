//! Manhattan (city-block) chamfer distance: the 4-neighbour window with weight 1, the algorithm the
//! game ran on one SPU. Never underestimates; up to √2 too long on diagonals.

use super::chamfer::Mask;

pub(crate) const MASK: Mask = Mask { scale: 1, horizontal: 1, taps: &[(0, -1, 1)] };
