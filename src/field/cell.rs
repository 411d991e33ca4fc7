//! The distance cell types of the chamfer kernel: u16 (saturating, twice the lanes), u32 and f32,
//! each with its own row chain. Integer chains use a blocked log-step scan that the compiler
//! vectorises; the f32 chain stays sequential so that its rounding is that of the textbook sweep.

use super::seed_bits::SeedBits;

/// A distance value the chamfer kernel can propagate.
pub(crate) trait Cell: Copy + PartialEq + PartialOrd + Send + Sync + 'static {
    /// "No path": the identity of `min`.
    const INF: Self;
    fn from_weight(w: u32) -> Self;
    /// A non-negative distance in cell units: rounded to the nearest integer for integer cells.
    fn from_units(u: f32) -> Self;
    /// `self + w`, never wrapping past `INF`'s meaning.
    fn plus(self, w: Self) -> Self;
    fn min_of(self, other: Self) -> Self;
    /// The value as f32 (`INF` need not map to infinity; callers test `== INF`).
    fn as_f32(self) -> f32;
    /// Integer cells: sums do not depend on the order of the sweeps (see `chamfer::sweep_n`).
    const EXACT_SUMS: bool;
    /// Writes the seeds of a window into the kernel's cells (see `chamfer::write_seeds`).
    fn write_seeds(bits: &SeedBits, weights: &[Self], ww: usize, wh: usize, d: &mut [Self], stride: usize) {
        super::chamfer::write_seeds(bits, weights, ww, wh, d, stride)
    }
    /// One raster pass (f32 cells, see `chamfer::pass_n`) by a faster kernel where one fits the
    /// mask and the CPU; false if the caller must run `pass_n` instead. Window row `wy` starts at
    /// `d[first + wy * stride]`.
    #[allow(clippy::too_many_arguments)]
    fn raster_pass(
        _d: &mut [Self],
        _first: usize,
        _stride: usize,
        _size: (usize, usize),
        _forward: &[(i32, i32, Self)],
        _horizontal: Self,
        _down: bool,
        _tmp: &mut [Self],
    ) -> bool {
        false
    }
    /// `row[x] = min(row[x], row[x-1] + h)` left to right (the forward sweep's row chain).
    fn chain_forward(row: &mut [Self], h: Self, tmp: &mut [Self]);
    /// `row[x] = min(row[x], row[x+1] + h)` right to left.
    fn chain_backward(row: &mut [Self], h: Self, tmp: &mut [Self]);
    /// Both chains of `rows` independent rows of `n` cells (the first at `first`, then every
    /// `stride`).
    fn chain_rows(d: &mut [Self], first: usize, stride: usize, rows: usize, n: usize, h: Self, tmp: &mut [Self]) {
        for r in 0..rows {
            let o = first + r * stride;
            Self::chain_forward(&mut d[o..o + n], h, tmp);
            Self::chain_backward(&mut d[o..o + n], h, tmp);
        }
    }
}

/// Lanes per block of the chain scan (one AVX-512 register of u16).
const L: usize = 32;

/// The forward chain `row[x] = min(row[x], row[x-1] + h)`, vectorised: one step of 1 over the
/// whole row, then a log-step scan (2, 4, 8, 16) inside blocks of [`L`] cells, then the carry from
/// the block before (`carry + (i + 1)·h`). Every term is a real path from the left, and together
/// they cover all of them, so the result is the sequential chain's exactly (integers).
#[inline(always)]
fn scan_forward<C: Cell>(row: &mut [C], h: C, tmp: &mut [C]) {
    let n = row.len();
    if n == 0 {
        return;
    }
    tmp[0] = row[0];
    for ((t, &r), &l) in tmp[1..n].iter_mut().zip(&row[1..n]).zip(&row[..n - 1]) {
        *t = r.min_of(l.plus(h));
    }
    let ramp = ramp(h);
    let mut carry = C::INF;
    let mut blocks = tmp[..n].chunks_exact(L);
    let mut out = row.chunks_exact_mut(L);
    for (src, dst) in (&mut blocks).zip(&mut out) {
        let mut v: [C; L] = [C::INF; L];
        v.copy_from_slice(src);
        let mut s = 2;
        let mut step = h.plus(h);
        while s < L {
            let mut sh = [C::INF; L];
            sh[s..].copy_from_slice(&v[..L - s]);
            for i in 0..L {
                v[i] = v[i].min_of(sh[i].plus(step));
            }
            s *= 2;
            step = step.plus(step);
        }
        for i in 0..L {
            v[i] = v[i].min_of(carry.plus(ramp[i]));
        }
        carry = v[L - 1];
        dst.copy_from_slice(&v);
    }
    let done = n - n % L;
    for x in done..n {
        let c = carry.plus(h);
        let t = tmp[x];
        row[x] = t.min_of(c);
        carry = row[x];
    }
}

/// The mirror image of [`scan_forward`]: `row[x] = min(row[x], row[x+1] + h)`.
#[inline(always)]
fn scan_backward<C: Cell>(row: &mut [C], h: C, tmp: &mut [C]) {
    let n = row.len();
    if n == 0 {
        return;
    }
    tmp[n - 1] = row[n - 1];
    for ((t, &r), &l) in tmp[..n - 1].iter_mut().zip(&row[..n - 1]).zip(&row[1..n]) {
        *t = r.min_of(l.plus(h));
    }
    let ramp = ramp(h);
    let mut carry = C::INF;
    // Blocks are aligned to the right end, so the scalar tail is at the left.
    let head = n % L;
    for b in (0..(n - head) / L).rev() {
        let x0 = head + b * L;
        let mut v: [C; L] = [C::INF; L];
        v.copy_from_slice(&tmp[x0..x0 + L]);
        let mut s = 2;
        let mut step = h.plus(h);
        while s < L {
            let mut sh = [C::INF; L];
            sh[..L - s].copy_from_slice(&v[s..]);
            for i in 0..L {
                v[i] = v[i].min_of(sh[i].plus(step));
            }
            s *= 2;
            step = step.plus(step);
        }
        for i in 0..L {
            v[i] = v[i].min_of(carry.plus(ramp[L - 1 - i]));
        }
        carry = v[0];
        row[x0..x0 + L].copy_from_slice(&v);
    }
    for x in (0..head).rev() {
        let c = carry.plus(h);
        row[x] = tmp[x].min_of(c);
        carry = row[x];
    }
}

/// `(i + 1)·h` for each lane (saturating).
#[inline(always)]
fn ramp<C: Cell>(h: C) -> [C; L] {
    let mut r = [h; L];
    for i in 1..L {
        r[i] = r[i - 1].plus(h);
    }
    r
}

impl Cell for u16 {
    const INF: u16 = u16::MAX;
    const EXACT_SUMS: bool = true;
    fn write_seeds(bits: &SeedBits, weights: &[u16], ww: usize, wh: usize, d: &mut [u16], stride: usize) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the feature was detected at run time.
            return unsafe { super::seed_avx512::write_seeds_u16(bits, weights, ww, wh, d, stride) };
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the feature was detected at run time.
            return unsafe { super::seed_avx2::write_seeds_u16(bits, weights, ww, wh, d, stride) };
        }
        super::chamfer::write_seeds(bits, weights, ww, wh, d, stride)
    }
    fn from_weight(w: u32) -> u16 {
        w.min(u16::MAX as u32 - 1) as u16
    }
    #[inline(always)]
    fn from_units(u: f32) -> u16 {
        // Adding a half and truncating rounds without a call to `roundf`.
        Self::from_weight((u + 0.5) as u32)
    }
    #[inline(always)]
    fn plus(self, w: u16) -> u16 {
        self.saturating_add(w)
    }
    #[inline(always)]
    fn min_of(self, o: u16) -> u16 {
        self.min(o)
    }
    #[inline(always)]
    fn as_f32(self) -> f32 {
        self as f32
    }
    #[inline(always)]
    fn chain_forward(row: &mut [u16], h: u16, tmp: &mut [u16]) {
        #[cfg(target_arch = "x86_64")]
        if h <= super::scan_avx512::MAX_H && std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the feature was detected at run time.
            return unsafe { super::scan_avx512::chain_u16(row, h, true) };
        }
        scan_forward(row, h, tmp)
    }
    #[inline(always)]
    fn chain_backward(row: &mut [u16], h: u16, tmp: &mut [u16]) {
        #[cfg(target_arch = "x86_64")]
        if h <= super::scan_avx512::MAX_H && std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the feature was detected at run time.
            return unsafe { super::scan_avx512::chain_u16(row, h, false) };
        }
        scan_backward(row, h, tmp)
    }
    fn chain_rows(d: &mut [u16], first: usize, stride: usize, rows: usize, n: usize, h: u16, tmp: &mut [u16]) {
        #[cfg(target_arch = "x86_64")]
        if h <= super::scan_avx512::MAX_H && std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the feature was detected at run time.
            return unsafe { super::scan_avx512::chain_rows_u16(d, first, stride, rows, n, h, tmp) };
        }
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the feature was detected at run time.
            done = unsafe { super::scan_avx2::chain_strips_u16(d, first, stride, rows, n, h, tmp) };
        }
        for r in done..rows {
            let o = first + r * stride;
            scan_forward(&mut d[o..o + n], h, tmp);
            scan_backward(&mut d[o..o + n], h, tmp);
        }
    }
}

/// u32 cells keep `INF` at 2^30 so that `INF + w` never wraps; `min` keeps every stored value at
/// or below `INF`.
const U32_INF: u32 = 1 << 30;

impl Cell for u32 {
    const INF: u32 = U32_INF;
    const EXACT_SUMS: bool = true;
    fn from_weight(w: u32) -> u32 {
        w.min(U32_INF)
    }
    #[inline(always)]
    fn from_units(u: f32) -> u32 {
        Self::from_weight((u + 0.5) as u32)
    }
    #[inline(always)]
    fn plus(self, w: u32) -> u32 {
        // Both operands are <= 2^30, so the sum fits; clamp keeps "no path" absorbing.
        (self + w).min(U32_INF)
    }
    #[inline(always)]
    fn min_of(self, o: u32) -> u32 {
        self.min(o)
    }
    #[inline(always)]
    fn as_f32(self) -> f32 {
        self as f32
    }
    #[inline(always)]
    fn chain_forward(row: &mut [u32], h: u32, tmp: &mut [u32]) {
        scan_forward(row, h, tmp)
    }
    #[inline(always)]
    fn chain_backward(row: &mut [u32], h: u32, tmp: &mut [u32]) {
        scan_backward(row, h, tmp)
    }
}

impl Cell for f32 {
    const INF: f32 = f32::INFINITY;
    const EXACT_SUMS: bool = false;
    fn from_weight(w: u32) -> f32 {
        w as f32
    }
    #[inline(always)]
    fn from_units(u: f32) -> f32 {
        u
    }
    #[inline(always)]
    fn plus(self, w: f32) -> f32 {
        self + w
    }
    #[inline(always)]
    fn min_of(self, o: f32) -> f32 {
        if o < self { o } else { self }
    }
    #[inline(always)]
    fn as_f32(self) -> f32 {
        self
    }
    fn raster_pass(
        d: &mut [f32],
        first: usize,
        stride: usize,
        size: (usize, usize),
        forward: &[(i32, i32, f32)],
        horizontal: f32,
        down: bool,
        tmp: &mut [f32],
    ) -> bool {
        // A band's wavefront takes 45 steps more than the window is wide: on narrower windows
        // (an incremental update's, about 70 px) the textbook pass was faster. Measured on Zen 5,
        // full computes: 64² 4.5 against 5.1 us, 96² 10.0 against 10.4, 128² 15.1 against 14.7,
        // 192² 33.7 against 30.0.
        #[cfg(target_arch = "x86_64")]
        if let &[(-1, -1, diag), (0, -1, axial), (1, -1, diag2)] = forward
            && diag == diag2
            && axial == horizontal
            && size.0 >= 128
            && tmp.len() >= super::euclid_wave_avx512::scratch_len(size.0)
            && std::arch::is_x86_feature_detected!("avx512f")
        {
            // SAFETY: the feature was detected at run time.
            unsafe { super::euclid_wave_avx512::pass(d, first, stride, size, axial, diag, down, tmp) };
            return true;
        }
        let _ = (d, first, stride, size, forward, horizontal, down, tmp);
        false
    }
    fn chain_forward(row: &mut [f32], h: f32, _tmp: &mut [f32]) {
        let mut prev = f32::INFINITY;
        for v in row.iter_mut() {
            let c = prev + h;
            if c < *v {
                *v = c;
            }
            prev = *v;
        }
    }
    fn chain_backward(row: &mut [f32], h: f32, _tmp: &mut [f32]) {
        let mut prev = f32::INFINITY;
        for v in row.iter_mut().rev() {
            let c = prev + h;
            if c < *v {
                *v = c;
            }
            prev = *v;
        }
    }
}
