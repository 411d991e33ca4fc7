//! A deterministic cave-like wall bitmap for tests and benchmarks: value-noise rock with a closed
//! border, so fields see the mix of thin walls, open chambers and long boundaries that real stages
//! have. Scale-invariant: the same seed at 512² draws the same cave as at 256², twice as fine.

use super::{TerrainError, WallMap, material};

/// A 32-bit mixing hash (lowbias32); stable across platforms and releases.
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

fn lattice(ix: i32, iy: i32, seed: u32) -> f32 {
    let h = hash32((ix as u32).wrapping_mul(0x9e37_79b9) ^ hash32((iy as u32) ^ hash32(seed)));
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Smooth value noise in [0, 1).
fn value_noise(x: f32, y: f32, seed: u32) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ix, iy) = (fx as i32, fy as i32);
    let (tx, ty) = (x - fx, y - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = lattice(ix, iy, seed);
    let b = lattice(ix + 1, iy, seed);
    let c = lattice(ix, iy + 1, seed);
    let d = lattice(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// A `size × size` rock cave (a border at least 3 % of the size thick) for the given seed.
pub fn cave(size: usize, seed: u32) -> Result<WallMap, TerrainError> {
    if size == 0 || size > super::MAX_SIDE {
        return Err(TerrainError::Size { width: size, height: size, max: super::MAX_SIDE });
    }
    let mut cells = vec![material::FREE; size * size];
    let border = (size as f32 * 0.03).max(1.0);
    for y in 0..size {
        for x in 0..size {
            // Normalised coordinates keep the cave the same shape at any resolution.
            let u = (x as f32 + 0.5) / size as f32;
            let v = (y as f32 + 0.5) / size as f32;
            let mut n = 0.0;
            let mut amp = 0.5;
            let mut freq = 6.0;
            for octave in 0..4 {
                n += amp * value_noise(u * freq, v * freq, seed.wrapping_add(octave));
                amp *= 0.5;
                freq *= 2.0;
            }
            let edge = (x.min(y).min(size - 1 - x).min(size - 1 - y)) as f32;
            let rock = n > 0.56 || edge < border;
            if rock {
                cells[y * size + x] = material::ROCK;
            }
        }
    }
    WallMap::from_cells(size, size, cells)
}
