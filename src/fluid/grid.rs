//! The uniform grid of the talk: a particle is listed in every cell its contact disc touches; its
//! cell range is recorded (the particle's *key*); a pair is handled only in the top-left-most cell
//! the two ranges share, so no pair is handled twice. Storage is CSR: per-cell starts into one
//! entry array of particle indices, each cell's list in particle-index order.

/// A particle's cell range, packed: `cx0` (14 bits), `cy0` (14 bits), and whether the range
/// spans a second column (bit 28) and a second row (bit 29). The cell size is at least the
/// contact diameter, so a range is at most 2 × 2 cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Key(pub u32);

/// Largest grid side in cells (14 bits).
pub(crate) const MAX_CELLS: usize = 1 << 14;

impl Key {
    /// The key of a range from cell (cx0, cy0), one cell wider and taller where `wide` and
    /// `tall` say. In u32, not usize: through usize, lane loops of keys ran scalar.
    #[inline(always)]
    pub fn new(cx0: u32, cy0: u32, wide: bool, tall: bool) -> Key {
        Key(cx0 | cy0 << 14 | u32::from(wide) << 28 | u32::from(tall) << 29)
    }
    #[inline(always)]
    pub fn cx0(self) -> usize {
        (self.0 & 0x3FFF) as usize
    }
    #[inline(always)]
    pub fn cy0(self) -> usize {
        ((self.0 >> 14) & 0x3FFF) as usize
    }
    #[inline(always)]
    pub fn cx1(self) -> usize {
        self.cx0() + ((self.0 >> 28) & 1) as usize
    }
    #[inline(always)]
    pub fn cy1(self) -> usize {
        self.cy0() + ((self.0 >> 29) & 1) as usize
    }
}

/// The geometry of the grid (the cell lists live in [`Grid`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GridShape {
    pub gw: usize,
    pub gh: usize,
    pub inv_cell: f32,
}

impl GridShape {
    pub fn new(width: usize, height: usize, cell: f32) -> GridShape {
        let gw = ((width as f32 / cell).ceil() as usize).clamp(1, MAX_CELLS);
        let gh = ((height as f32 / cell).ceil() as usize).clamp(1, MAX_CELLS);
        GridShape { gw, gh, inv_cell: 1.0 / cell }
    }

    pub fn cells(&self) -> usize {
        self.gw * self.gh
    }

    /// The key of a contact disc of radius `reach` at (x, y). Positions outside the stage clamp
    /// to the border cells (such particles are deleted by the update job anyway); NaN clamps to 0.
    #[inline(always)]
    pub fn key(&self, x: f32, y: f32, reach: f32) -> Key {
        // max/min first (NaN becomes 0), then truncation, which is the floor for values >= 0:
        // the same cell as floor-then-clamp, without the saturating conversion's cost.
        // Cells as i32 (compared as i32 below): AVX2 has no 64-bit unsigned compare.
        #[allow(clippy::manual_clamp)]
        let fx = |v: f32, n: usize| {
            let c = (v * self.inv_cell).max(0.0).min((n - 1) as f32);
            // SAFETY: c is in 0..=n - 1 < 2^14, so it fits an i32.
            unsafe { c.to_int_unchecked::<i32>() }
        };
        let (cx0, cx1) = (fx(x - reach, self.gw), fx(x + reach, self.gw));
        let (cy0, cy1) = (fx(y - reach, self.gh), fx(y + reach, self.gh));
        Key::new(cx0 as u32, cy0 as u32, cx1 > cx0, cy1 > cy0)
    }
}

/// The cell lists.
#[derive(Clone, Debug, Default)]
pub(crate) struct Grid {
    /// `start[c]..start[c + 1]` are cell c's entries.
    pub start: Vec<u32>,
    /// Particle indices.
    pub entries: Vec<u32>,
}

impl Grid {
    pub fn cell(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }
}
