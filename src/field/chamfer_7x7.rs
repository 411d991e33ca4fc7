//! Chamfer 7×7: steps (1,0), (1,1), (2,1), (3,1), (3,2) with weights 12, 17, 27, 38, 43 (and all
//! their mirror images), scaled by 1/12. Borgefors' bound on the relative error: about 1.4 %.

use super::chamfer::Mask;

pub(crate) const MASK: Mask = Mask {
    scale: 12,
    horizontal: 12,
    taps: &[
        (-3, -1, 38),
        (-2, -1, 27),
        (-1, -1, 17),
        (0, -1, 12),
        (1, -1, 17),
        (2, -1, 27),
        (3, -1, 38),
        (-3, -2, 43),
        (-1, -2, 27),
        (1, -2, 27),
        (3, -2, 43),
        (-2, -3, 43),
        (-1, -3, 38),
        (1, -3, 38),
        (2, -3, 43),
    ],
};
