//! Chamfer 3-4: the 3×3 window with integer weights 3 (axial) and 4 (diagonal), scaled by 1/3.
//! Relative error between -5.7 % (diagonals) and +5.4 %, inside Borgefors' 8.1 % bound.

use super::chamfer::Mask;

pub(crate) const MASK: Mask = Mask { scale: 3, horizontal: 3, taps: &[(-1, -1, 4), (0, -1, 3), (1, -1, 4)] };
