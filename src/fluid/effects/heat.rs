//! Heat conduction across particle contacts, computed pair by pair in the collide job and summed
//! per particle in the gather job (the same per-cell machinery as the forces). A pair exchanges
//! heat, never creates it: what one side loses the other gains, so the total heat
//! `Σ mass × heat_capacity × temperature` is conserved up to round-off.

/// The share of a pair's reduced heat capacity that one contact evens out per frame at
/// conductivity 1. A particle has up to about eight contacts; one eighth each keeps the explicit
/// step from overshooting the pair's common temperature, whatever the temperatures are.
pub(crate) const PER_CONTACT: f32 = 0.125;

/// The heat that flows from a to b across one contact in one step (negative: from b to a).
/// `ka`, `kb` are conductivities, `ca`, `cb` heat capacities of the two particles (mass × specific
/// heat), `scale` the step's share of a frame.
#[inline(always)]
pub(crate) fn pair_flow(ta: f32, tb: f32, ka: f32, kb: f32, ca: f32, cb: f32, scale: f32) -> f32 {
    let ks = ka + kb;
    // Harmonic mean: an insulator on either side stops the flow.
    let k = if ks > 0.0 { 2.0 * ka * kb / ks } else { 0.0 };
    let reduced = ca * cb / (ca + cb);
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
            let q = pair_flow(ta, tb, 1.0, 1.0, ca, cb, 1.0);
            ta -= q / ca;
            tb += q / cb;
            assert!(ta >= tb, "no overshoot");
        }
        let common = total / (ca + cb);
        // f32 round-off over 2000 steps of values near 1e3: well under 0.01 degree.
        assert!((ta - common).abs() < 0.01 && (tb - common).abs() < 0.01, "{ta} {tb} {common}");
        assert!(((ca * ta + cb * tb) - total).abs() / total < 1e-5);
        assert_eq!(pair_flow(100.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0), 0.0, "an insulator stops it");
    }
}
