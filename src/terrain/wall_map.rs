//! `WallMap`: the binary wall bitmap (plus a terrain material per wall pixel) that the distance field
//! is computed from. Owns the pixels and the edits that change them (rectangles and discs, each
//! reporting the dirty rectangle); does not know about fields, templates or the fluid.

use super::{Rect, TerrainError, material};

/// The largest side accepted, in pixels. Bigger requests are refused with an error rather than
/// attempting a multi-gigabyte allocation; the field kernels also rely on coordinates below this.
pub const MAX_SIDE: usize = 8192;

/// A `width × height` grid, row-major, `y` growing downwards. A cell is 0 for free space, otherwise
/// the terrain material id of the wall there (see [`material`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WallMap {
    width: usize,
    height: usize,
    cells: Vec<u8>,
}

fn check_size(width: usize, height: usize) -> Result<(), TerrainError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(TerrainError::Size { width, height, max: MAX_SIDE });
    }
    Ok(())
}

impl WallMap {
    /// An all-free map.
    pub fn new(width: usize, height: usize) -> Result<Self, TerrainError> {
        check_size(width, height)?;
        Ok(WallMap { width, height, cells: vec![material::FREE; width * height] })
    }

    /// A map from raw cells (row-major, 0 = free).
    pub fn from_cells(width: usize, height: usize, cells: Vec<u8>) -> Result<Self, TerrainError> {
        check_size(width, height)?;
        if cells.len() != width * height {
            return Err(TerrainError::CellCount { expected: width * height, got: cells.len() });
        }
        Ok(WallMap { width, height, cells })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn bounds(&self) -> Rect {
        Rect::full(self.width, self.height)
    }

    /// The raw cells, row-major.
    pub fn cells(&self) -> &[u8] {
        &self.cells
    }

    /// One row of cells.
    pub fn row(&self, y: usize) -> &[u8] {
        &self.cells[y * self.width..(y + 1) * self.width]
    }

    /// The smallest rectangle holding every pixel of material `value` ([`Rect::EMPTY`] when
    /// there is none).
    pub fn extent_of(&self, value: u8) -> Rect {
        let mut r = Rect::EMPTY;
        for y in 0..self.height {
            let row = self.row(y);
            // `contains` on bytes is a fast search; most rows hold none.
            if !row.contains(&value) {
                continue;
            }
            let first = row.iter().position(|&c| c == value).unwrap_or(0);
            let last = row.iter().rposition(|&c| c == value).unwrap_or(0);
            r = r.union(&Rect::new(first, y, last + 1, y + 1));
        }
        r
    }

    /// The material at `(x, y)`; panics when out of bounds like slice indexing.
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.cells[y * self.width + x]
    }

    /// Whether `(x, y)` is wall; coordinates outside the map are not wall.
    pub fn is_wall_at(&self, x: i64, y: i64) -> bool {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return false;
        }
        self.cells[y as usize * self.width + x as usize] != material::FREE
    }

    /// Sets one cell, returning the dirty rectangle (empty when the value did not change).
    pub fn set(&mut self, x: usize, y: usize, value: u8) -> Rect {
        let c = &mut self.cells[y * self.width + x];
        if *c == value {
            return Rect::EMPTY;
        }
        *c = value;
        Rect::new(x, y, x + 1, y + 1)
    }

    /// Number of wall cells.
    pub fn wall_count(&self) -> usize {
        self.cells.iter().filter(|&&c| c != material::FREE).count()
    }

    /// Fills `rect` (clipped to the map) with `value` (0 erases). Returns the bounding box of the
    /// cells that actually changed.
    pub fn fill_rect(&mut self, rect: Rect, value: u8) -> Rect {
        let r = rect.intersect(&self.bounds());
        let mut dirty = Rect::EMPTY;
        for y in r.y0..r.y1 {
            let row = &mut self.cells[y * self.width + r.x0..y * self.width + r.x1];
            let first = row.iter().position(|&c| c != value);
            let last = row.iter().rposition(|&c| c != value);
            if let (Some(a), Some(b)) = (first, last) {
                row[a..=b].fill(value);
                dirty = dirty.union(&Rect::new(r.x0 + a, y, r.x0 + b + 1, y + 1));
            }
        }
        dirty
    }

    /// Paints a disc: every cell whose centre `(x + 0.5, y + 0.5)` lies within `radius` of
    /// `(cx, cy)` (world units = pixels) gets `value` (0 erases). Returns the bounding box of the
    /// cells that changed. Non-finite or negative input is refused.
    pub fn paint_disc(&mut self, cx: f32, cy: f32, radius: f32, value: u8) -> Result<Rect, TerrainError> {
        for (what, v) in [("disc centre x", cx), ("disc centre y", cy), ("disc radius", radius)] {
            if !v.is_finite() {
                return Err(TerrainError::NotFinite { what, value: v });
            }
        }
        if radius < 0.0 {
            return Err(TerrainError::Negative { what: "disc radius", value: radius });
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let y0 = (cy - radius - 0.5).floor().clamp(0.0, h) as usize;
        let y1 = ((cy + radius - 0.5).floor() + 1.0).clamp(0.0, h) as usize;
        let r2 = radius * radius;
        let mut dirty = Rect::EMPTY;
        for y in y0..y1 {
            let dy = y as f32 + 0.5 - cy;
            let rem = r2 - dy * dy;
            if rem < 0.0 {
                continue;
            }
            let half = rem.sqrt();
            // Cells with centre in [cx - half, cx + half]: x + 0.5 >= cx - half.
            let xa = (cx - half - 0.5).ceil().clamp(0.0, w) as usize;
            let xb = ((cx + half - 0.5).floor() + 1.0).clamp(0.0, w) as usize;
            if xa < xb {
                dirty = dirty.union(&self.fill_rect(Rect::new(xa, y, xb, y + 1), value));
            }
        }
        Ok(dirty)
    }

    /// Copies another map of the same size into this one, returning the dirty rectangle.
    pub fn assign(&mut self, other: &WallMap) -> Rect {
        if self.width != other.width || self.height != other.height {
            *self = other.clone();
            return self.bounds();
        }
        let mut dirty = Rect::EMPTY;
        for y in 0..self.height {
            let a = &mut self.cells[y * self.width..(y + 1) * self.width];
            let b = other.row(y);
            if let Some(first) = a.iter().zip(b).position(|(p, q)| p != q) {
                let last = a.iter().zip(b).rposition(|(p, q)| p != q).unwrap_or(first);
                a.copy_from_slice(b);
                dirty = dirty.union(&Rect::new(first, y, last + 1, y + 1));
            }
        }
        dirty
    }
}
