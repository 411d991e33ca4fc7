//! Job ⑤, per region of cell rows: every packet scans all particles' keys and buckets those whose
//! cell range meets its rows — first counting (so the cell lists can be laid out), then filling.
//! Particles are visited in index order, so every list comes out sorted by particle index.

use crate::fluid::grid::{GridShape, Key};

/// Counts, for cell rows `gy0..gy1`, how many particles each cell lists (`counts[c - gy0·gw]`).
pub(crate) fn count(keys: &[u32], shape: &GridShape, gy0: usize, gy1: usize, counts: &mut [u32]) -> u32 {
    counts.fill(0);
    let gw = shape.gw;
    let mut listed = 0;
    for &k in keys {
        let k = Key(k);
        let (ya, yb) = (k.cy0().max(gy0), (k.cy1() + 1).min(gy1));
        for cy in ya..yb {
            for cx in k.cx0()..=k.cx1() {
                counts[(cy - gy0) * gw + cx] += 1;
                listed += 1;
            }
        }
    }
    listed
}

/// Fills the lists of cell rows `gy0..gy1`. `starts[c]` is where cell `gy0·gw + c` begins, relative
/// to `entries` (the region's slice). `cursor` is scratch.
pub(crate) fn fill(
    keys: &[u32],
    shape: &GridShape,
    gy0: usize,
    gy1: usize,
    starts: &[u32],
    entries: &mut [u32],
    cursor: &mut Vec<u32>,
) -> u32 {
    let gw = shape.gw;
    cursor.clear();
    cursor.extend_from_slice(&starts[..(gy1 - gy0) * gw]);
    for (i, &k) in keys.iter().enumerate() {
        let k = Key(k);
        let (ya, yb) = (k.cy0().max(gy0), (k.cy1() + 1).min(gy1));
        for cy in ya..yb {
            for cx in k.cx0()..=k.cx1() {
                let c = (cy - gy0) * gw + cx;
                entries[cursor[c] as usize] = i as u32;
                cursor[c] += 1;
            }
        }
    }
    entries.len() as u32
}
