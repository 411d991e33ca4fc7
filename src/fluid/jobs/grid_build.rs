//! Job ⑤, per region of cell rows: every packet scans all particles' keys and buckets those whose
//! cell range meets its rows — first counting (so the cell lists can be laid out), then filling.
//! Particles are visited in index order, so every list comes out sorted by particle index.

use crate::fluid::grid::{GridShape, Key};

/// Keys per chunk of [`chunk_rows`].
const CHUNK: usize = 512;

/// For every chunk of [`CHUNK`] keys, the cell rows its keys cover (first row, last row), so that
/// a region skips the chunks that have no key in its rows: the particles are kept sorted by cell
/// (every few frames), so most chunks lie in one region, and a region's scan touches about its
/// own share of the keys instead of all of them. Skipping a chunk without a key in the region
/// changes nothing the region lists.
pub(crate) fn chunk_rows(keys: &[u32], out: &mut Vec<(u32, u32)>) {
    out.clear();
    out.extend(keys.chunks(CHUNK).map(|c| {
        let lo = c.iter().map(|&k| Key(k).cy0() as u32).min().unwrap_or(u32::MAX);
        let hi = c.iter().map(|&k| Key(k).cy1() as u32).max().unwrap_or(0);
        (lo, hi)
    }));
}

/// The chunks of keys (index offset, keys) with a key in cell rows `gy0..gy1`, in index order.
fn chunks_in<'a>(
    keys: &'a [u32],
    rows: &'a [(u32, u32)],
    gy0: usize,
    gy1: usize,
) -> impl Iterator<Item = (usize, &'a [u32])> + 'a {
    keys.chunks(CHUNK)
        .zip(rows)
        .enumerate()
        .filter(move |&(_, (_, &(lo, hi)))| (lo as usize) < gy1 && hi as usize >= gy0)
        .map(|(c, (k, _))| (c * CHUNK, k))
}

/// Counts, for cell rows `gy0..gy1`, how many particles each cell lists (`counts[c - gy0·gw]`).
/// `rows` is [`chunk_rows`] of `keys`.
pub(crate) fn count(
    keys: &[u32],
    rows: &[(u32, u32)],
    shape: &GridShape,
    gy0: usize,
    gy1: usize,
    counts: &mut [u32],
) -> u32 {
    counts.fill(0);
    let gw = shape.gw;
    let mut listed = 0;
    for &k in chunks_in(keys, rows, gy0, gy1).flat_map(|(_, c)| c) {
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
/// to `entries` (the region's slice). `cursor` is scratch; `rows` is [`chunk_rows`] of `keys`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fill(
    keys: &[u32],
    rows: &[(u32, u32)],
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
    for (i0, chunk) in chunks_in(keys, rows, gy0, gy1) {
        for (j, &k) in chunk.iter().enumerate() {
            let i = i0 + j;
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
    }
    entries.len() as u32
}
