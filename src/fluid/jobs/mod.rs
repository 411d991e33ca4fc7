//! The jobs of a frame, one file each, run in this order: collide (per cell), gather (per
//! particle), pressure (one worker, on the cells), update (per particle), compact (one worker),
//! grid (per region). Each job function handles one packet and writes only that packet's outputs.

pub(crate) mod collide;
pub(crate) mod compact;
pub(crate) mod gather;
pub(crate) mod grid_build;
pub(crate) mod pressure;
pub(crate) mod update;

use super::half::Half;

/// One entry's output of the collide job: what its cell's pairs gave the particle — a velocity
/// impulse (px per step), a position shift that moves it without changing its velocity (px), and
/// its compression: how deeply it sinks into those neighbours (px, natural radii). Summed in f32
/// in the collide job and stored at half precision (10 bytes instead of 20; a relative rounding
/// of at most 2^-11, ±65504 at most), because this buffer holds one record per grid entry and is
/// the largest a frame keeps; the gather sums the records in f32 again.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub(crate) struct EntryOut {
    pub fx: Half,
    pub fy: Half,
    pub sx: Half,
    pub sy: Half,
    pub squeeze: Half,
}

impl EntryOut {
    /// Rounds impulse x, y, shift x, y and compression to half precision; with `F16C` on the
    /// CPU's conversion (the caller must have checked that it can), which gives the same bits
    /// for the clamped values (see [`Half::from_f32`]).
    #[inline(always)]
    pub(crate) fn pack<const F16C: bool>(v: [f32; 5]) -> EntryOut {
        #[cfg(target_arch = "x86_64")]
        if F16C {
            use std::arch::x86_64::*;
            // SAFETY: see above. The vector is built in registers and the record written as one
            // 8-byte store and one 2-byte store (it is `repr(C)`), so that nothing goes through
            // the stack in pieces.
            unsafe {
                // The CPU rounds magnitudes from 65520 up to infinity; saturate first, as
                // `from_f32` does. min/max return their second operand when either is NaN, so NaN
                // stays NaN, as with `f32::clamp`.
                let m = Half::MAX_F32;
                let x = _mm256_setr_ps(v[0], v[1], v[2], v[3], v[4], 0.0, 0.0, 0.0);
                let x = _mm256_max_ps(_mm256_set1_ps(-m), _mm256_min_ps(_mm256_set1_ps(m), x));
                let h = _mm256_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(x);
                let mut e = EntryOut::default();
                _mm_storel_epi64((&mut e as *mut EntryOut).cast::<__m128i>(), h);
                e.squeeze = Half(_mm_extract_epi16::<4>(h) as u16);
                return e;
            }
        }
        let [fx, fy, sx, sy, squeeze] = v.map(Half::from_f32);
        EntryOut { fx, fy, sx, sy, squeeze }
    }

    /// Adds the five values to lanes 0..5 of `sum`, lane by lane (the same bits as adding
    /// [`Self::unpack`]'s lanes); with `F16C` (which the caller checked, with AVX) as one vector
    /// add, which keeps the sum in a register across a particle's entries.
    #[inline(always)]
    pub(crate) fn add_to<const F16C: bool>(&self, sum: &mut [f32; 8]) {
        #[cfg(target_arch = "x86_64")]
        if F16C {
            use std::arch::x86_64::{_mm256_add_ps, _mm256_loadu_ps, _mm256_storeu_ps};
            let v = self.unpack::<true>();
            // SAFETY: `F16C` is set only by callers that checked the CPU has F16C and AVX; both
            // arrays hold eight f32.
            unsafe {
                let (s, v) = (_mm256_loadu_ps(sum.as_ptr()), _mm256_loadu_ps(v.as_ptr()));
                _mm256_storeu_ps(sum.as_mut_ptr(), _mm256_add_ps(s, v));
            }
            return;
        }
        for (s, v) in sum.iter_mut().zip(self.unpack::<F16C>()) {
            *s += v;
        }
    }

    /// The five values in f32, in lanes 0..5 of eight (the rest 0), so that a sum of entries is
    /// one lane-wise add. With `F16C` the CPU converts all five at once (the caller must have
    /// checked that it can); the bits are the same either way, conversion to f32 being exact.
    #[inline(always)]
    pub(crate) fn unpack<const F16C: bool>(&self) -> [f32; 8] {
        #[cfg(target_arch = "x86_64")]
        if F16C {
            use std::arch::x86_64::{__m128i, __m256, _mm_insert_epi16, _mm_loadl_epi64, _mm256_cvtph_ps};
            // SAFETY: `F16C` is set only by callers that checked the CPU has F16C and AVX. The
            // record is `repr(C)`: its first 8 bytes are fx, fy, sx, sy, read as one word
            // straight from memory (building the vector on the stack from five 2-byte stores
            // would stall on store forwarding), the compression goes in lane 4.
            return unsafe {
                let lo = _mm_loadl_epi64((self as *const EntryOut).cast::<__m128i>());
                let h = _mm_insert_epi16::<4>(lo, self.squeeze.0 as i32);
                std::mem::transmute::<__m256, [f32; 8]>(_mm256_cvtph_ps(h))
            };
        }
        [self.fx, self.fy, self.sx, self.sy, self.squeeze, Half(0), Half(0), Half(0)].map(Half::get)
    }
}

/// One entry's effects output of the collide job, when the frame plan asks for them: the heat the
/// cell's contacts brought the particle (in heat units; negative when it lost heat) and the
/// materials it touched there, as bits. The mask is kept as two words, so that an entry takes 12
/// bytes, not 16 (a `u64` field would align the entry to 8): the gather job reads one an entry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct EntryFx {
    pub heat: f32,
    touch: [u32; 2],
}

impl EntryFx {
    #[inline(always)]
    pub(crate) fn new(heat: f32, touch: u64) -> EntryFx {
        EntryFx { heat, touch: [touch as u32, (touch >> 32) as u32] }
    }

    #[inline(always)]
    pub(crate) fn touch(&self) -> u64 {
        self.touch[0] as u64 | (self.touch[1] as u64) << 32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CPU's conversions give the software's bits: every half decodes alike, and values
    /// around every half, past the range and NaN encode alike (NaN only as some NaN). On a CPU
    /// without F16C there is only the software path, and nothing to compare.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn f16c_and_software_agree() {
        if !(std::arch::is_x86_feature_detected!("f16c") && std::arch::is_x86_feature_detected!("avx")) {
            return;
        }
        let h = |b: u16| Half(b);
        for b in 0..=u16::MAX {
            let e = EntryOut { fx: h(b), fy: h(b ^ 0x8000), sx: h(b.wrapping_add(1)), sy: h(!b), squeeze: h(b / 3) };
            let (hw, sw) = (e.unpack::<true>(), e.unpack::<false>());
            for (a, b) in hw.iter().zip(&sw) {
                assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{e:?}: {hw:?} {sw:?}");
            }
        }
        let same = |v: [f32; 5]| {
            let (hw, sw) = (EntryOut::pack::<true>(v), EntryOut::pack::<false>(v));
            let bits = |e: EntryOut| [e.fx, e.fy, e.sx, e.sy, e.squeeze];
            for (a, b) in bits(hw).into_iter().zip(bits(sw)) {
                assert!(a == b || (a.get().is_nan() && b.get().is_nan()), "{v:?}: {hw:?} {sw:?}");
            }
        };
        for b in 0..0x7c00u16 {
            let (lo, hi) = (h(b).get(), h(b + 1).get());
            let mid = ((lo as f64 + hi as f64) / 2.0) as f32;
            let around = [mid, f32::from_bits(mid.to_bits() - 1), f32::from_bits(mid.to_bits() + 1), lo, -mid];
            same(around);
        }
        for bits in (0..=u32::MAX).step_by(4_099 * 5) {
            same(std::array::from_fn(|k| f32::from_bits(bits.wrapping_add(k as u32 * 4_099))));
        }
        same([65520.0, -1e30, f32::INFINITY, f32::NAN, f32::MIN_POSITIVE]);
    }
}
