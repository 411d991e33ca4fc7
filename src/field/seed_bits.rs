//! The seeds of the chamfer kernel as bit rows: which pixels of a window have a pixel of the other
//! class one mask step away, grouped by the weight of the cheapest such step. One bit per pixel, so
//! a 64-bit word tests 64 pixels against a step with an xor and an and. Reads the wall map only;
//! turning the bits into distance cells is the kernel's (`chamfer.rs`).

use multiversion::multiversion;

use super::chamfer::PAD;
use crate::terrain::{Rect, WallMap};

/// Horizontal offsets a step may have: -PAD..=PAD.
const SLOTS: usize = 2 * PAD + 1;

/// Bit rows of one window, reused between calls.
#[derive(Default)]
pub(crate) struct SeedBits {
    /// Words per window row (64 px each; the last one may be partial).
    nw: usize,
    /// Window rows.
    wh: usize,
    /// `[category][row][word]`: the pixels with a step of that category's weight to a pixel of
    /// the other class (a pixel may be in several; the cheapest counts).
    cats: Vec<u64>,
    /// Wall and free bits per padded row (`PAD` rows above and below the window), `nw + 2` words
    /// each: word 0 is the 64 px left of the window, word `nw + 1` the 64 px right of it. Pixels
    /// outside the map are neither wall nor free.
    wall: Vec<u64>,
    free: Vec<u64>,
    /// `[slot][padded row][word]` for slot `dx + PAD`: bit x is the wall (free) bit of x + dx.
    wall_at: Vec<u64>,
    free_at: Vec<u64>,
    /// The map's bits of one row, in map-aligned words (scratch).
    map_wall: Vec<u64>,
    map_free: Vec<u64>,
}

impl SeedBits {
    /// Computes the seed bits of `win`, a rectangle of `wall`. `cats` lists the steps `(dx, dy)`
    /// of each weight (|dx|, |dy| ≤ PAD). Neighbours outside the map are of neither class;
    /// neighbours outside the window but inside the map count, so a window sees exactly the seeds
    /// a full compute sees.
    pub fn compute(&mut self, wall: &WallMap, win: Rect, cats: &[Vec<(i32, i32)>]) {
        let h = wall.height() as i64;
        let (ww, wh) = (win.width(), win.height());
        let nw = ww.div_ceil(64);
        let rw = nw + 2;
        let rows = wh + 2 * PAD;
        self.nw = nw;
        self.wh = wh;
        // Every buffer is fully written before it is read, so a buffer of the right size is kept
        // as it is.
        fit(&mut self.wall, rows * rw);
        fit(&mut self.free, rows * rw);
        let x0 = win.x0 as i64;
        // Window word k covers map x in [x0 + (k-1)·64, x0 + k·64); these map words cover them all.
        let q_lo = (x0 - 64).div_euclid(64);
        let q_hi = (x0 + (nw as i64 + 1) * 64 - 1).div_euclid(64) + 1;
        let nq = (q_hi - q_lo + 1) as usize;
        fit(&mut self.map_wall, nq);
        fit(&mut self.map_free, nq);
        let wide = ByteBits::detect();
        // A window as wide as a map of whole words (a full compute): the map's rows give the
        // window's words as they are, all rows in one call (a call and its bookkeeping a row
        // cost more than a row's four words).
        #[cfg(target_arch = "x86_64")]
        let whole = wide == ByteBits::Avx2 && x0 == 0 && ww == wall.width() && ww.is_multiple_of(64);
        #[cfg(not(target_arch = "x86_64"))]
        let whole = false;
        #[cfg(target_arch = "x86_64")]
        if whole {
            let in_map = |cy: usize| (0..h).contains(&(win.y0 as i64 + cy as i64 - PAD as i64));
            let first = (0..rows).find(|&cy| in_map(cy)).unwrap_or(rows);
            let n = (first..rows).take_while(|&cy| in_map(cy)).count();
            let y0 = win.y0 + first - PAD;
            let bytes = &wall.cells()[y0 * ww..(y0 + n) * ww];
            let (wr, fr) = (&mut self.wall[first * rw..(first + n) * rw], &mut self.free[first * rw..(first + n) * rw]);
            // SAFETY: `Avx2` is detected only where the CPU has AVX2.
            unsafe { super::seed_avx2::byte_bits_rows(bytes, nw, wr, fr, rw) };
        }
        for cy in 0..rows {
            let y = win.y0 as i64 + cy as i64 - PAD as i64;
            let (wr, fr) = (&mut self.wall[cy * rw..(cy + 1) * rw], &mut self.free[cy * rw..(cy + 1) * rw]);
            if y < 0 || y >= h {
                wr.fill(0);
                fr.fill(0);
                continue;
            }
            if whole {
                continue;
            }
            if x0 % 64 == 0 {
                // Window words are map words: no funnel shifts.
                map_bits(wall.row(y as usize), q_lo, wide, wr, fr);
                continue;
            }
            map_bits(wall.row(y as usize), q_lo, wide, &mut self.map_wall, &mut self.map_free);
            for (k, (o, f)) in wr.iter_mut().zip(fr.iter_mut()).enumerate() {
                let s = (x0 + (k as i64 - 1) * 64 - q_lo * 64) as usize;
                let (q, r) = (s / 64, s % 64);
                let (lw, lf) = (self.map_wall[q] >> r, self.map_free[q] >> r);
                (*o, *f) = if r == 0 {
                    (lw, lf)
                } else {
                    (lw | (self.map_wall[q + 1] << (64 - r)), lf | (self.map_free[q + 1] << (64 - r)))
                };
            }
        }
        // Slot PAD (dx = 0) would be a copy of `wall` and `free`: steps and pixels read those.
        let mut used = [false; SLOTS];
        for &(dx, _) in cats.iter().flatten().filter(|s| s.0 != 0) {
            used[(dx + PAD as i32) as usize] = true;
        }
        // The planes keep the row layout of `wall` (margin words included), so each shift and
        // each step is one long loop over every row; the margin words of the results are never
        // read.
        let plane = rows * rw;
        fit(&mut self.wall_at, SLOTS * plane);
        fit(&mut self.free_at, SLOTS * plane);
        for (slot, _) in used.iter().enumerate().filter(|u| *u.1) {
            let dx = slot as i32 - PAD as i32;
            shift_plane(&self.wall, &mut self.wall_at[slot * plane..(slot + 1) * plane], dx);
            shift_plane(&self.free, &mut self.free_at[slot * plane..(slot + 1) * plane], dx);
        }
        let n = wh * rw;
        fit(&mut self.cats, cats.len() * n);
        let p = &self.wall[PAD * rw..][..n];
        // Where a step's shifted planes are (the unshifted ones for dx = 0), and its row offset.
        let (wall_at, free_at) = (&self.wall_at, &self.free_at);
        let planes = |dx: i32| {
            if dx == 0 {
                (&self.wall[..], &self.free[..])
            } else {
                let o = (dx + PAD as i32) as usize * plane;
                (&wall_at[o..o + plane], &free_at[o..o + plane])
            }
        };
        for (c, steps) in cats.iter().enumerate() {
            let out = &mut self.cats[c * n..(c + 1) * n];
            let at = |&(_, dy): &(i32, i32)| ((PAD as i32 + dy) as usize) * rw;
            // Four steps a pass (every shipped mask's categories hold a multiple of four), so
            // that `out` and `p` are read once for four steps, not once for each; the first pass
            // writes `out` rather than adding to it.
            let mut quads = steps.chunks_exact(4);
            let mut first = true;
            for q in quads.by_ref() {
                let o: [usize; 4] = std::array::from_fn(|k| at(&q[k]));
                let walls: [&[u64]; 4] = std::array::from_fn(|k| &planes(q[k].0).0[o[k]..o[k] + n]);
                let frees: [&[u64]; 4] = std::array::from_fn(|k| &planes(q[k].0).1[o[k]..o[k] + n]);
                accumulate4(out, p, walls, frees, first);
                first = false;
            }
            if first {
                out.fill(0);
            }
            for step in quads.remainder() {
                let (o, (wq, fq)) = (at(step), planes(step.0));
                accumulate(out, p, &wq[o..o + n], &fq[o..o + n]);
            }
        }
    }

    /// The words of category `cat` in window row `wy` (`nw` of them).
    #[inline(always)]
    pub fn row(&self, cat: usize, wy: usize) -> &[u64] {
        let o = (cat * self.wh + wy) * (self.nw + 2) + 1;
        &self.cats[o..o + self.nw]
    }

    /// Word `k` of category `cat` in window row `wy`.
    #[inline(always)]
    pub fn word(&self, cat: usize, wy: usize, k: usize) -> u64 {
        self.row(cat, wy)[k]
    }
}

/// `out |= (p & free_q) | (!p & wall_q)`: the pixels whose neighbour q is of the other class
/// (pixels outside the map are neither).
#[multiversion(targets = "simd")]
fn accumulate(out: &mut [u64], p: &[u64], wall_q: &[u64], free_q: &[u64]) {
    for (((o, &p), &w), &f) in out.iter_mut().zip(p).zip(wall_q).zip(free_q) {
        *o |= (p & f) | (!p & w);
    }
}

/// [`accumulate`] for four neighbours at once; with `fresh`, into an `out` taken as zero.
#[multiversion(targets = "simd")]
fn accumulate4(out: &mut [u64], p: &[u64], wall_q: [&[u64]; 4], free_q: [&[u64]; 4], fresh: bool) {
    let n = out.len().min(p.len());
    let (w, f) = (wall_q.map(|s| &s[..n]), free_q.map(|s| &s[..n]));
    let keep = if fresh { 0 } else { !0 };
    for (i, (o, &p)) in out[..n].iter_mut().zip(&p[..n]).enumerate() {
        let mut v = *o & keep;
        for k in 0..4 {
            v |= (p & f[k][i]) | (!p & w[k][i]);
        }
        *o = v;
    }
}

/// Which vector form turns a row's bytes into bit words.
#[derive(Clone, Copy, PartialEq)]
enum ByteBits {
    Portable,
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx512,
}

impl ByteBits {
    fn detect() -> ByteBits {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512bw") {
            return ByteBits::Avx512;
        } else if std::arch::is_x86_feature_detected!("avx2") {
            return ByteBits::Avx2;
        }
        ByteBits::Portable
    }
}

/// One map row's wall and free bits in map-aligned words `q_lo..`, zero outside the map.
fn map_bits(src: &[u8], q_lo: i64, wide: ByteBits, wall: &mut [u64], free: &mut [u64]) {
    let map_nw = src.len().div_ceil(64) as i64;
    let n = wall.len() as i64;
    let (a, b) = (q_lo.max(0), (q_lo + n).min(map_nw));
    if a >= b {
        wall.fill(0);
        free.fill(0);
        return;
    }
    let bytes = &src[(a * 64) as usize..];
    let (lo, hi) = ((a - q_lo) as usize, (b - q_lo) as usize);
    // Only the words outside the map are zeroed (a word or two a row: a loop, not a call to
    // `memset` for the whole row); the rest are written below.
    for plane in [&mut *wall, &mut *free] {
        let (head, tail) = plane.split_at_mut(hi);
        for w in head[..lo].iter_mut().chain(tail) {
            *w = 0;
        }
    }
    let (out, fout) = (&mut wall[lo..hi], &mut free[lo..hi]);
    let full = out.len().min(bytes.len() / 64);
    let (words, fwords) = (&mut out[..full], &mut fout[..full]);
    match wide {
        // SAFETY: `Avx512` is detected only where the CPU has AVX-512BW.
        #[cfg(target_arch = "x86_64")]
        ByteBits::Avx512 => unsafe { super::seed_avx512::byte_bits_u64(&bytes[..full * 64], words, fwords) },
        // SAFETY: `Avx2` is detected only where the CPU has AVX2.
        #[cfg(target_arch = "x86_64")]
        ByteBits::Avx2 => unsafe { super::seed_avx2::byte_bits_u64(&bytes[..full * 64], words, fwords) },
        _ => {
            for ((o, f), c) in words.iter_mut().zip(fwords.iter_mut()).zip(bytes.chunks_exact(64)) {
                *o = byte_bits(c);
                *f = !*o;
            }
        }
    }
    if full < out.len() {
        let rest = &bytes[full * 64..];
        out[full] = byte_bits(rest);
        fout[full] = !out[full] & range_bits(0, rest.len() as i64);
    }
}

/// `out[j]` = the 64 bits of the stream `src` starting dx bits after word j's start (words
/// 0 and the last are left as they are).
#[multiversion(targets = "simd")]
fn shift_plane(src: &[u64], out: &mut [u64], dx: i32) {
    match dx {
        -3 => shift_by::<-3>(src, out),
        -2 => shift_by::<-2>(src, out),
        -1 => shift_by::<-1>(src, out),
        1 => shift_by::<1>(src, out),
        2 => shift_by::<2>(src, out),
        3 => shift_by::<3>(src, out),
        _ => out.copy_from_slice(src),
    }
}

#[inline(always)]
fn shift_by<const DX: i32>(src: &[u64], out: &mut [u64]) {
    let n = src.len().min(out.len());
    if n < 3 {
        return;
    }
    for ((o, w), (&a, &b)) in out[1..n - 1].iter_mut().zip(src[1..n - 1].iter()).zip(src.iter().zip(&src[2..])) {
        *o = if DX > 0 { (*w >> DX) | (b << (64 - DX)) } else { (*w << -DX) | (a >> (64 + DX)) };
    }
}

/// Resizes `v` to `n` elements, keeping what it holds.
fn fit<T: Copy + Default>(v: &mut Vec<T>, n: usize) {
    if v.len() != n {
        v.resize(n, T::default());
    }
}

/// Bit i set where `bytes[i] != 0` (at most 64 bytes).
#[inline(always)]
fn byte_bits(bytes: &[u8]) -> u64 {
    let mut m = 0u64;
    for (i, &b) in bytes.iter().enumerate() {
        m |= ((b != 0) as u64) << i;
    }
    m
}

/// Bits j in `[lo, hi)` ∩ `[0, 64)`.
fn range_bits(lo: i64, hi: i64) -> u64 {
    let (lo, hi) = (lo.clamp(0, 64), hi.clamp(0, 64));
    if lo >= hi {
        return 0;
    }
    let upto = |n: i64| if n >= 64 { !0u64 } else { (1u64 << n) - 1 };
    upto(hi) & !upto(lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed bits against their definition, pixel by pixel: a bit of category c is set where
    /// one of c's steps lands inside the map on a pixel of the other class. Maps as wide as whole
    /// words (whose full windows take the all-rows path) and others, full windows and random
    /// ones, steps up to PAD across, a category that is not a multiple of four steps.
    #[test]
    fn seed_bits_follow_their_definition() {
        let cats: Vec<Vec<(i32, i32)>> = vec![
            vec![(-1, 0), (1, 0), (0, -1), (0, 1)],
            vec![(-1, -1), (1, -1), (-1, 1), (1, 1)],
            vec![(3, -1), (-2, 2), (0, -3)],
        ];
        let mut rnd = crate::test_rng::xorshift32(0x5eed_b175);
        let mut bits = SeedBits::default();
        for (w, h) in [(64, 1), (64, 5), (128, 7), (192, 64), (70, 9), (130, 3)] {
            for density in [1, 6, 11] {
                let cells: Vec<u8> = (0..w * h).map(|_| (rnd() % 12 < density) as u8 * 3).collect();
                let wall = WallMap::from_cells(w, h, cells).expect("map");
                let mut wins = vec![wall.bounds()];
                for _ in 0..4 {
                    let (x0, y0) = (rnd() as usize % w, rnd() as usize % h);
                    let (x1, y1) = (x0 + 1 + rnd() as usize % (w - x0), y0 + 1 + rnd() as usize % (h - y0));
                    wins.push(Rect::new(x0, y0, x1, y1));
                }
                for win in wins {
                    bits.compute(&wall, win, &cats);
                    for (c, steps) in cats.iter().enumerate() {
                        for y in win.y0..win.y1 {
                            for x in win.x0..win.x1 {
                                let me = wall.get(x, y) != 0;
                                let want = steps.iter().any(|&(dx, dy)| {
                                    let (nx, ny) = (x as i64 + dx as i64, y as i64 + dy as i64);
                                    (0..w as i64).contains(&nx)
                                        && (0..h as i64).contains(&ny)
                                        && (wall.get(nx as usize, ny as usize) != 0) != me
                                });
                                let (i, j) = (x - win.x0, y - win.y0);
                                let got = (bits.word(c, j, i / 64) >> (i % 64)) & 1 == 1;
                                assert_eq!(got, want, "{w}x{h} density {density} {win:?} category {c} pixel {x},{y}");
                            }
                        }
                    }
                }
            }
        }
    }
}
