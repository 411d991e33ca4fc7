//! Heat conduction across particle contacts, computed pair by pair in the collide job and summed
//! per particle in the gather job (the same per-cell machinery as the forces). A pair exchanges
//! heat, never creates it: what one side loses the other gains, so the total heat
//! `Σ mass × heat_capacity × temperature` is conserved up to round-off.

/// The share of a pair's reduced heat capacity that one contact evens out per frame at
/// conductivity 1. A particle has up to about eight contacts; one eighth each keeps the explicit
/// step from overshooting the pair's common temperature, whatever the temperatures are.
pub(crate) const PER_CONTACT: f32 = 0.125;

/// What [`flow`] needs of the pair's materials alone: the pair's conductivity from the two
/// conductivities `ka`, `kb` (the harmonic mean: an insulator on either side stops the flow) and
/// its reduced heat capacity from the two particles' heat capacities `ca`, `cb` (mass × specific
/// heat). A material pair's are computed once per table (`MaterialArrays::heat_pair`), not per
/// contact.
pub(crate) fn pair_coefficients(ka: f32, kb: f32, ca: f32, cb: f32) -> [f32; 2] {
    let ks = ka + kb;
    let k = if ks > 0.0 { 2.0 * ka * kb / ks } else { 0.0 };
    [k, ca * cb / (ca + cb)]
}

/// The heat that flows from a to b across one contact in one step (negative: from b to a), from
/// the pair's [`pair_coefficients`], the temperatures and `scale`, the step's share of a frame.
#[inline(always)]
pub(crate) fn flow([k, reduced]: [f32; 2], ta: f32, tb: f32, scale: f32) -> f32 {
    PER_CONTACT * scale * k * reduced * (ta - tb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_moves_towards_its_common_temperature_without_overshoot() {
        let (ca, cb) = (2.0, 4.0);
        let (mut ta, mut tb) = (1200.0f32, 20.0f32);
        let total = ca * ta + cb * tb;
        for _ in 0..2000 {
            let q = flow(pair_coefficients(1.0, 1.0, ca, cb), ta, tb, 1.0);
            ta -= q / ca;
            tb += q / cb;
            assert!(ta >= tb, "no overshoot");
        }
        let common = total / (ca + cb);
        // f32 round-off over 2000 steps of values near 1e3: well under 0.01 degree.
        assert!((ta - common).abs() < 0.01 && (tb - common).abs() < 0.01, "{ta} {tb} {common}");
        assert!(((ca * ta + cb * tb) - total).abs() / total < 1e-5);
        assert_eq!(flow(pair_coefficients(0.0, 1.0, 1.0, 1.0), 100.0, 0.0, 1.0), 0.0, "an insulator stops it");
    }
}
