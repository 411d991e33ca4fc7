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
/// `rows` is [`chunk_rows`] of `keys`; `hist` is scratch ([`hist_len`] of the grid's rows).
///
/// A key adds one to a histogram of keys by top-left cell and shape (wide, tall), and the
/// counts are taken from it afterwards: a cell lists the keys whose top-left cell it is, the
/// wide ones from its left, the tall ones from above and the wide and tall ones from above
/// left. Adding to the four cells a key reaches made four read-modify-writes a key, each
/// waiting on the last key's (the particles are in cell order, so keys in a row share cells);
/// here there is one, and it alternates between two histograms, so that two keys in a row never
/// wait on each other.
pub(crate) fn count(
    keys: &[u32],
    rows: &[(u32, u32)],
    shape: &GridShape,
    gy0: usize,
    gy1: usize,
    counts: &mut [u32],
    hist: &mut Vec<u32>,
) -> u32 {
    let gw = shape.gw;
    let region = gy1 - gy0;
    if counts.is_empty() {
        return 0;
    }
    // Histogram rows gy0 - 1 ..gy1 (the row above the region holds the keys that reach down
    // into it), four shapes a cell, two copies.
    let plane = (region + 1) * gw * 4;
    hist.clear();
    hist.resize(2 * plane, 0);
    let (even, odd) = hist.split_at_mut(plane);
    let last = plane - 1;
    // Where a key goes, and 1 if its top-left row is one of the histogram's (0 at an index
    // clamped into it otherwise, where adding 0 changes nothing).
    let slot = |k: u32| {
        let k = Key(k);
        let r = k.cy0() as isize - (gy0 as isize - 1);
        let inside = (r >= 0 && r <= region as isize) as u32;
        let shape = if k.cx1() > k.cx0() { WIDE } else { 0 } | if k.cy1() > k.cy0() { TALL } else { 0 };
        let at = ((r.clamp(0, region as isize) as usize * gw + k.cx0()) * 4 + shape).min(last);
        (at, inside)
    };
    for (_, chunk) in chunks_in(keys, rows, gy0, gy1) {
        let mut two = chunk.chunks_exact(2);
        for k in &mut two {
            let ((a, x), (b, y)) = (slot(k[0]), slot(k[1]));
            even[a] += x;
            odd[b] += y;
        }
        for &k in two.remainder() {
            let (a, x) = slot(k);
            even[a] += x;
        }
    }
    let h = |at: usize| even[at] + odd[at];
    let mut listed = 0;
    for (j, row) in counts.chunks_mut(gw).enumerate().take(region) {
        // Histogram rows: the one above this cell row, and this one.
        let (above, here) = (j * gw * 4, (j + 1) * gw * 4);
        for (cx, n) in row.iter_mut().enumerate() {
            let (a, u) = (here + cx * 4, above + cx * 4);
            // Its own keys, of any shape; the tall ones from above.
            let mut c = h(a) + h(a + WIDE) + h(a + TALL) + h(a + WIDE + TALL) + h(u + TALL) + h(u + WIDE + TALL);
            if cx > 0 {
                // The wide ones from the left, the wide and tall ones from above left.
                let (left, above_left) = (a - 4, u - 4);
                c += h(left + WIDE) + h(left + WIDE + TALL) + h(above_left + WIDE + TALL);
            }
            *n = c;
            listed += c;
        }
    }
    listed
}

/// A key's shape in [`count`]'s histogram (four slots a cell): its range has a second column,
/// a second row.
const WIDE: usize = 1;
const TALL: usize = 2;

/// The scratch [`count`] needs for any region of a grid `gw` wide and `gh` tall.
pub(crate) fn hist_len(gw: usize, gh: usize) -> usize {
    2 * (gh + 1) * gw * 4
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A key at cell (cx, cy), wide and tall at random where the grid has room.
    fn key_at(cx: usize, cy: usize, (gw, gh): (usize, usize), rnd: &mut impl FnMut() -> usize) -> u32 {
        Key::new(cx as u32, cy as u32, cx + 1 < gw && rnd().is_multiple_of(2), cy + 1 < gh && rnd().is_multiple_of(2)).0
    }

    /// The definition: per cell of rows `gy0..gy1` of a grid `gw` wide, the keys (by index, in
    /// order) whose range reaches it.
    fn reached(keys: &[u32], gw: usize, (gy0, gy1): (usize, usize)) -> Vec<Vec<u32>> {
        let mut lists = vec![Vec::new(); (gy1 - gy0) * gw];
        for (i, &k) in keys.iter().enumerate() {
            let k = Key(k);
            for cy in (k.cy0()..=k.cy1()).filter(|cy| (gy0..gy1).contains(cy)) {
                for cx in k.cx0()..=k.cx1() {
                    lists[(cy - gy0) * gw + cx].push(i as u32);
                }
            }
        }
        lists
    }

    /// The branch-free count equals the plain definition (every cell of every key's range that
    /// lies in the region) on random keys, grids and regions, including ranges that straddle a
    /// region's first or last row.
    #[test]
    fn count_equals_the_definition() {
        let mut next = crate::test_rng::xorshift32(0x9e37_79b9);
        let mut rnd = move || next() as usize;
        for _ in 0..300 {
            let (gw, gh) = (1 + rnd() % 20, 1 + rnd() % 20);
            let shape = GridShape { gw, gh, inv_cell: 1.0 };
            let keys: Vec<u32> = (0..rnd() % 2000)
                .map(|_| {
                    let (cx, cy) = (rnd() % gw, rnd() % gh);
                    key_at(cx, cy, (gw, gh), &mut rnd)
                })
                .collect();
            let mut rows = Vec::new();
            chunk_rows(&keys, &mut rows);
            let gy0 = rnd() % gh;
            let gy1 = gy0 + 1 + rnd() % (gh - gy0);
            let want: Vec<u32> = reached(&keys, gw, (gy0, gy1)).iter().map(|l| l.len() as u32).collect();
            let mut got = vec![7u32; want.len()];
            let listed = count(&keys, &rows, &shape, gy0, gy1, &mut got, &mut Vec::new());
            assert_eq!(got, want, "{gw}×{gh}, rows {gy0}..{gy1}");
            assert_eq!(listed, want.iter().sum::<u32>());
        }
    }

    /// The fill lists, cell by cell, the particles whose range reaches the cell, in index order:
    /// random keys (runs of equal top-left cells among them, as sorted particles give, and keys
    /// above or below the region that reach into it), grids and regions; each region's slice is
    /// filled from its own counts, as the grid job does.
    #[test]
    fn fill_lists_what_each_cell_reaches() {
        let mut next = crate::test_rng::xorshift32(0x5eed_0003);
        let mut rnd = move || next() as usize;
        for _ in 0..300 {
            let (gw, gh) = (1 + rnd() % 12, 1 + rnd() % 12);
            let shape = GridShape { gw, gh, inv_cell: 1.0 };
            let mut keys: Vec<u32> = Vec::new();
            while keys.len() < rnd() % 1500 {
                let (cx, cy) = (rnd() % gw, rnd() % gh);
                for _ in 0..1 + rnd() % 6 {
                    keys.push(key_at(cx, cy, (gw, gh), &mut rnd));
                }
            }
            let mut rows = Vec::new();
            chunk_rows(&keys, &mut rows);
            let gy0 = rnd() % gh;
            let gy1 = gy0 + 1 + rnd() % (gh - gy0);
            let want = reached(&keys, gw, (gy0, gy1));
            let mut counts = vec![0u32; want.len()];
            let total = count(&keys, &rows, &shape, gy0, gy1, &mut counts, &mut Vec::new()) as usize;
            let starts: Vec<u32> = counts.iter().scan(0, |s, &c| Some(std::mem::replace(s, *s + c))).collect();
            let (mut entries, mut cursor) = (vec![u32::MAX; total], Vec::new());
            fill(&keys, &rows, &shape, gy0, gy1, &starts, &mut entries, &mut cursor);
            for (c, want) in want.iter().enumerate() {
                let s = starts[c] as usize;
                assert_eq!(&entries[s..s + want.len()], &want[..], "{gw}x{gh}, rows {gy0}..{gy1}, cell {c}");
            }
        }
    }
}
