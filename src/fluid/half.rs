//! IEEE binary16 ("half") packing of the collide job's per-entry outputs, which are written once and
//! read once and are the largest per-particle buffer of a frame. Branch-free, so that the loops
//! that pack a cell's outputs vectorise; rounding is to nearest, ties to even (the same bits as
//! F16C's `vcvtps2ph`), so the result is the same on every machine. Owns nothing else.

/// A binary16 value, as its bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(transparent)]
pub(crate) struct Half(pub u16);

/// The largest finite binary16, 65504.
const MAX_FINITE: u16 = 0x7bff;

impl Half {
    /// The largest finite binary16 as an f32: the bound the vector conversions (which round
    /// larger magnitudes to infinity) clamp to first, so that they saturate as [`Half::from_f32`]
    /// does.
    pub(crate) const MAX_F32: f32 = 65504.0;

    /// Rounds `x` to the nearest binary16 (ties to even). Values beyond ±65504 saturate to ±65504
    /// instead of becoming infinite, so that an absurd impulse stays a finite one; NaN stays NaN.
    #[inline(always)]
    pub(crate) fn from_f32(x: f32) -> Half {
        // After F. Giesen's float_to_half_fast3_rtne (public domain).
        let bits = x.to_bits();
        let sign = bits & 0x8000_0000;
        let a = bits ^ sign;
        // 2^16: the first magnitude that rounds past the largest finite half.
        const OVERFLOW: u32 = (127 + 16) << 23;
        // Magnitudes below 2^-14 become subnormal halves (or 0).
        const SUBNORMAL: u32 = 113 << 23;
        const DENORM_MAGIC: u32 = ((127 - 15) + (23 - 10) + 1) << 23;
        let o = if a >= OVERFLOW {
            if a > 0x7f80_0000 { 0x7e00 } else { MAX_FINITE as u32 }
        } else if a < SUBNORMAL {
            // Adding 0.5 shifts the mantissa so that the FPU's own rounding (to nearest even)
            // rounds at the half's subnormal precision.
            (f32::from_bits(a) + f32::from_bits(DENORM_MAGIC)).to_bits().wrapping_sub(DENORM_MAGIC)
        } else {
            let odd = (a >> 13) & 1;
            // Rebias the exponent (127 -> 15) and round the 13 dropped mantissa bits.
            // Magnitudes from 65520 up round past the largest finite half: saturate them too.
            (a.wrapping_add((((15i32 - 127) << 23) as u32).wrapping_add(0xfff)).wrapping_add(odd) >> 13)
                .min(MAX_FINITE as u32)
        };
        Half((o | (sign >> 16)) as u16)
    }

    /// The exact f32 of this value.
    #[inline(always)]
    pub(crate) fn get(self) -> f32 {
        // After F. Giesen's half_to_float_fast2 (public domain): the half's exponent and mantissa
        // bits, moved into place, are an f32 2^112 times too small, subnormals included; one
        // multiply fixes both, with no branch (the gather decodes five of these per entry, and
        // zeros, subnormals and normals come mixed).
        let h = self.0 as u32;
        let scaled = f32::from_bits((h & 0x7fff) << 13) * f32::from_bits((254 - 15) << 23);
        // Inf and NaN (exponent all ones) land at 2^16 and up: give them the f32's all-ones
        // exponent back.
        let bits = scaled.to_bits();
        let bits = if scaled >= 65536.0 { bits | (255 << 23) } else { bits };
        f32::from_bits(bits | ((h & 0x8000) << 16))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every half decodes to the value the `half` crate gives it, and encodes back to itself.
    #[test]
    fn every_half_round_trips() {
        for h in 0..=u16::MAX {
            let reference = half::f16::from_bits(h).to_f32();
            let v = Half(h).get();
            if reference.is_nan() {
                assert!(v.is_nan(), "{h:#06x}");
                continue;
            }
            assert_eq!(v.to_bits(), reference.to_bits(), "decode {h:#06x}");
            // ±inf saturate to ±max on the way back: the one intended difference.
            let back = if reference.is_infinite() { MAX_FINITE | (h & 0x8000) } else { h };
            assert_eq!(Half::from_f32(v).0, back, "encode {h:#06x}");
        }
    }

    /// Rounding matches the `half` crate (IEEE round to nearest, ties to even) on the values
    /// between and around the halves: every midpoint, its neighbours one f32 ulp away, and a
    /// spread of f32 bit patterns; beyond the range, saturation.
    #[test]
    fn rounding_is_to_nearest_even() {
        let check = |x: f32| {
            let want = half::f16::from_f32(x);
            let got = Half::from_f32(x);
            if want.is_infinite() {
                assert_eq!(got.0 & 0x7fff, MAX_FINITE, "{x:e}");
            } else if want.is_nan() {
                assert!(got.get().is_nan(), "{x:e}");
            } else {
                assert_eq!(got.0, want.to_bits(), "{x:e} ({:#010x})", x.to_bits());
            }
        };
        for h in 0..0x7c00u16 {
            let (a, b) = (Half(h).get(), Half(h + 1).get());
            let mid = (a as f64 + b as f64) / 2.0;
            let mid = mid as f32;
            for x in [mid, f32::from_bits(mid.to_bits() - 1), f32::from_bits(mid.to_bits() + 1), a] {
                check(x);
                check(-x);
            }
        }
        for bits in (0..=u32::MAX).step_by(65_521) {
            check(f32::from_bits(bits));
        }
        for x in [65504.0, 65519.0, 65520.0, 1e9, f32::INFINITY, f32::MAX, f32::MIN_POSITIVE, 0.0, -0.0] {
            check(x);
        }
    }
}
