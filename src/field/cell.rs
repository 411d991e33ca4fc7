//! The distance cell types of the chamfer kernel: u16 (saturating, twice the lanes), u32 and f32,
//! each with its own row chain. Integer chains use a log-step scan (vectorised); the f32 chain stays
//! sequential so that its rounding is that of the textbook sweep.

/// A distance value the chamfer kernel can propagate.
pub(crate) trait Cell: Copy + PartialEq + PartialOrd + Send + Sync + 'static {
    /// "No path": the identity of `min`.
    const INF: Self;
    fn from_weight(w: u32) -> Self;
    /// `self + w`, never wrapping past `INF`'s meaning.
    fn plus(self, w: Self) -> Self;
    fn min_of(self, other: Self) -> Self;
    /// The distance in cell units, or `None` for "no path".
    fn distance(self) -> Option<f32>;
    /// `row[x] = min(row[x], row[x-1] + h)` left to right (the forward sweep's row chain).
    fn chain_forward(row: &mut [Self], h: Self, tmp: &mut [Self]);
    /// `row[x] = min(row[x], row[x+1] + h)` right to left.
    fn chain_backward(row: &mut [Self], h: Self, tmp: &mut [Self]);
}

/// The chain as a log-step scan: after steps of 1, 2, 4, … each cell holds the minimum over the
/// cells up to `2s - 1` to its left; the scan stops early once the row is a fixpoint of the chain
/// (`row[x] <= row[x-1] + h` everywhere), which then equals the sequential result exactly
/// (integers: the minimum over paths does not depend on the order of additions).
#[inline(always)]
fn scan_forward<C: Cell>(row: &mut [C], h: C, tmp: &mut [C]) {
    let n = row.len();
    let mut s = 1;
    let mut step = h;
    while s < n {
        // tmp[x] = min(row[x], row[x - s] + step)
        let (dst, src) = (&mut tmp[s..n], &row[..n - s]);
        for ((t, &r), &l) in dst.iter_mut().zip(&row[s..n]).zip(src) {
            *t = r.min_of(l.plus(step));
        }
        row[s..n].copy_from_slice(&tmp[s..n]);
        if is_fixpoint_forward(row, h) {
            return;
        }
        s *= 2;
        step = step.plus(step);
    }
}

#[inline(always)]
fn is_fixpoint_forward<C: Cell>(row: &[C], h: C) -> bool {
    let mut bad = false;
    for (&r, &l) in row[1..].iter().zip(&row[..row.len() - 1]) {
        bad |= l.plus(h) < r;
    }
    !bad
}

#[inline(always)]
fn scan_backward<C: Cell>(row: &mut [C], h: C, tmp: &mut [C]) {
    let n = row.len();
    let mut s = 1;
    let mut step = h;
    while s < n {
        // tmp[x] = min(row[x], row[x + s] + step)
        for ((t, &r), &l) in tmp[..n - s].iter_mut().zip(&row[..n - s]).zip(&row[s..n]) {
            *t = r.min_of(l.plus(step));
        }
        row[..n - s].copy_from_slice(&tmp[..n - s]);
        if is_fixpoint_backward(row, h) {
            return;
        }
        s *= 2;
        step = step.plus(step);
    }
}

#[inline(always)]
fn is_fixpoint_backward<C: Cell>(row: &[C], h: C) -> bool {
    let mut bad = false;
    for (&r, &l) in row[..row.len() - 1].iter().zip(&row[1..]) {
        bad |= l.plus(h) < r;
    }
    !bad
}

impl Cell for u16 {
    const INF: u16 = u16::MAX;
    fn from_weight(w: u32) -> u16 {
        w.min(u16::MAX as u32 - 1) as u16
    }
    #[inline(always)]
    fn plus(self, w: u16) -> u16 {
        self.saturating_add(w)
    }
    #[inline(always)]
    fn min_of(self, o: u16) -> u16 {
        self.min(o)
    }
    fn distance(self) -> Option<f32> {
        (self != u16::MAX).then_some(self as f32)
    }
    #[inline(always)]
    fn chain_forward(row: &mut [u16], h: u16, tmp: &mut [u16]) {
        scan_forward(row, h, tmp)
    }
    #[inline(always)]
    fn chain_backward(row: &mut [u16], h: u16, tmp: &mut [u16]) {
        scan_backward(row, h, tmp)
    }
}

/// u32 cells keep `INF` at 2^30 so that `INF + w` never wraps; `min` keeps every stored value at
/// or below `INF`.
const U32_INF: u32 = 1 << 30;

impl Cell for u32 {
    const INF: u32 = U32_INF;
    fn from_weight(w: u32) -> u32 {
        w.min(U32_INF)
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
    fn distance(self) -> Option<f32> {
        (self < U32_INF).then_some(self as f32)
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
    fn from_weight(w: u32) -> f32 {
        w as f32
    }
    #[inline(always)]
    fn plus(self, w: f32) -> f32 {
        self + w
    }
    #[inline(always)]
    fn min_of(self, o: f32) -> f32 {
        if o < self { o } else { self }
    }
    fn distance(self) -> Option<f32> {
        self.is_finite().then_some(self)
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
