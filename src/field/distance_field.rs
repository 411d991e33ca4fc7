//! `DistanceField`: the signed distance field itself (one f32 per pixel, positive inside walls) and
//! how it is read: bilinear `sample`, the talk's 4-tap `gradient`, and the 8-bit picture. Computing
//! it is the algorithms' job; this file only stores and reads.

use glam::Vec2;

/// Grey levels per pixel of distance in [`DistanceField::picture`]: 128 on the wall border, +8 per
/// px into a wall, -8 per px into free space, so ±16 px reaches white and black.
pub const PICTURE_LEVELS_PER_PX: f32 = 8.0;

/// A signed distance field over a `width × height` wall map, in pixels (= world units).
///
/// Convention (the contract): for a pixel whose centre is at distance `d` (centre to centre,
/// Euclidean, or the algorithm's approximation of it) from the nearest pixel of the other class,
/// the value is `d - 0.5` inside walls and `0.5 - d` in free space, then clamped to
/// `±saturation()`. So the zero line lies on pixel edges and no stored value is in (-0.5, 0.5).
/// Where no pixel of the other class exists at all (an all-wall or all-free map), the value is
/// `±saturation()`: finite, never NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceField {
    width: usize,
    height: usize,
    values: Vec<f32>,
    saturation: f32,
}

impl DistanceField {
    /// A field of the given size filled with `value`. The size is not validated here: fields are
    /// made from already validated wall maps.
    pub fn filled(width: usize, height: usize, saturation: f32, value: f32) -> Self {
        DistanceField { width, height, values: vec![value; width * height], saturation }
    }

    pub(crate) fn from_parts(width: usize, height: usize, values: Vec<f32>, saturation: f32) -> Self {
        debug_assert_eq!(values.len(), width * height);
        DistanceField { width, height, values, saturation }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The clamp magnitude: the band R when the field was built with one, else `width + height`
    /// (more than any distance inside the map).
    pub fn saturation(&self) -> f32 {
        self.saturation
    }

    pub fn values(&self) -> &[f32] {
        &self.values
    }

    pub(crate) fn values_mut(&mut self) -> &mut [f32] {
        &mut self.values
    }

    pub(crate) fn reset(&mut self, width: usize, height: usize, saturation: f32) {
        self.width = width;
        self.height = height;
        self.saturation = saturation;
        // Every compute writes every value, so a buffer of the right size is kept as it is.
        self.values.resize(width * height, 0.0);
    }

    /// This field clamped to `±band` (what a banded compute of the same algorithm gives).
    pub fn clamped(&self, band: f32) -> DistanceField {
        let sat = band.min(self.saturation);
        let values = self.values.iter().map(|v| v.clamp(-sat, sat)).collect();
        DistanceField { width: self.width, height: self.height, values, saturation: sat }
    }

    /// The value stored for pixel `(x, y)`.
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.values[y * self.width + x]
    }

    /// Bilinear sample at a world position (pixel `(i, j)` has its centre at `(i + 0.5, j + 0.5)`).
    /// Outside the map the border values extend; a non-finite position samples pixel (0, 0) rather
    /// than panicking (callers validate positions; this keeps a bad one from poisoning memory).
    #[inline(always)]
    pub fn sample(&self, p: Vec2) -> f32 {
        // The reads are clamped into the buffer, which changes nothing (the indices are inside it)
        // and leaves no bounds test, so that a loop of samples vectorises.
        let last = self.values.len().saturating_sub(1);
        self.sample_with(p, |k| self.values[k.min(last)])
    }

    /// [`Self::sample`] without the reads' clamps (on AVX2, which has no 64-bit min, they were a
    /// good part of a vectorised loop of samples): the same reads, so the same bits.
    ///
    /// # Safety
    /// The field is not empty (every field made from a wall map holds a value per pixel, so that
    /// all the indices the sample computes are inside it).
    #[inline(always)]
    pub(crate) unsafe fn sample_unchecked(&self, p: Vec2) -> f32 {
        debug_assert!(!self.values.is_empty() && self.values.len() == self.width * self.height);
        // SAFETY: the caller's promise; see `sample_with` for the indices.
        self.sample_with(p, |k| unsafe { *self.values.get_unchecked(k) })
    }

    /// The bilinear sample, reading value k through `at`; every k it asks for is below
    /// `width · height` when both are at least 1.
    #[inline(always)]
    fn sample_with(&self, p: Vec2, at: impl Fn(usize) -> f32) -> f32 {
        let max_x = (self.width - 1) as f32;
        let max_y = (self.height - 1) as f32;
        // max/min (not clamp) so that NaN lands on 0: f32::max returns the non-NaN operand.
        let u = (p.x - 0.5).max(0.0).min(max_x);
        let v = (p.y - 0.5).max(0.0).min(max_y);
        let (fu, fv) = (u.floor(), v.floor());
        let (tx, ty) = (u - fu, v - fv);
        // SAFETY: u and v are in 0..=max (NaN became 0 above), so their floors fit an i32; the
        // unchecked conversion skips the saturating one's cost on this hot path.
        let (i0, j0) = unsafe { (fu.to_int_unchecked::<i32>() as usize, fv.to_int_unchecked::<i32>() as usize) };
        let i1 = (i0 + 1).min(self.width - 1);
        let j1 = (j0 + 1).min(self.height - 1);
        let r0 = j0 * self.width;
        let r1 = j1 * self.width;
        let (a, b) = (at(r0 + i0), at(r0 + i1));
        let (c, d) = (at(r1 + i0), at(r1 + i1));
        let top = a + (b - a) * tx;
        let bottom = c + (d - c) * tx;
        top + (bottom - top) * ty
    }

    /// The talk's 4-tap gradient: central differences of [`Self::sample`] one pixel to each side.
    /// It points the way the value grows, that is into the wall.
    #[inline]
    pub fn gradient(&self, p: Vec2) -> Vec2 {
        let gx = self.sample(p + Vec2::X) - self.sample(p - Vec2::X);
        let gy = self.sample(p + Vec2::Y) - self.sample(p - Vec2::Y);
        Vec2::new(gx, gy) * 0.5
    }

    /// The unit normal into the wall at `p`, or `None` where the gradient vanishes (a ridge, a
    /// flat saturated region): callers must pick their own fallback instead of dividing by zero.
    #[inline]
    pub fn normal(&self, p: Vec2) -> Option<Vec2> {
        let g = self.gradient(p);
        let len = g.length();
        if len > 1e-6 && len.is_finite() { Some(g / len) } else { None }
    }

    /// The talk's 8-bit picture: 128 on the border, brighter inside walls, darker in free space,
    /// [`PICTURE_LEVELS_PER_PX`] levels per pixel of distance.
    pub fn picture(&self) -> Vec<u8> {
        self.values.iter().map(|&v| (128.0 + v * PICTURE_LEVELS_PER_PX).round().clamp(0.0, 255.0) as u8).collect()
    }
}
