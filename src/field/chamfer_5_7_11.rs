//! Chamfer 5-7-11: the 5×5 window (axial 5, diagonal 7, knight move 11), scaled by 1/5.
//! Borgefors' bound on the relative error: about 2.0 %.

use super::chamfer::Mask;

pub(crate) const MASK: Mask = Mask {
    scale: 5,
    horizontal: 5,
    taps: &[(-2, -1, 11), (-1, -1, 7), (0, -1, 5), (1, -1, 7), (2, -1, 11), (-1, -2, 11), (1, -2, 11)],
};
