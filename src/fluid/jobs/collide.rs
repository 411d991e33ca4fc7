//! Job ①, per cell: copy the cell's particles into the packet's local store (as the SPUs did by
//! DMA), find every overlapping pair whose top-left-most shared cell this is, and write per entry
//! the velocity impulse and the compression. Reads particles and grid; writes only its cells'
//! entry outputs.

use super::{EntryFx, EntryOut};
use crate::fluid::capacity::grow_to;
use crate::fluid::effects::heat;
use crate::fluid::grid::{Grid, GridShape, Key};
use crate::fluid::material_arrays::PairRows;
use crate::fluid::set_bits::set_bits;

/// The per-pair constants of one frame.
pub(crate) struct PairParams<'a> {
    pub stiffness: f32,
    pub damping: f32,
    /// The hard core: natural overlap tolerated before positions are shifted apart, and the
    /// fraction of the excess shifted per step.
    pub soft: f32,
    pub hard: f32,
    /// Per material: natural radius.
    pub radius: &'a [f32],
    /// For heat: per material pair, the heat coefficients (`heat::pair_coefficients`, `n × n`);
    /// and the step's share of a frame.
    pub heat_pair: &'a [[f32; 2]],
    pub heat_scale: f32,
    /// Repulsion multipliers, `n × n`.
    /// Per material pair: repulsion and each side's share (see `MaterialArrays::pair`).
    pub pair: &'a [[f32; 4]],
    /// The same as rows per material (`material_arrays::pair_rows`; empty beyond 16 materials).
    pub pair_rows: &'a [PairRows],
    pub materials: usize,
}

/// Read-only particle data the job needs.
pub(crate) struct Inputs<'a> {
    pub x: &'a [f32],
    pub y: &'a [f32],
    pub px: &'a [f32],
    pub py: &'a [f32],
    pub bias: &'a [f32],
    pub material: &'a [u8],
    pub key: &'a [u32],
    pub id: &'a [u32],
    /// Temperatures (empty while the stage keeps none).
    pub temp: &'a [f32],
}

/// The local store: one cell's particles, contiguous, and their outputs (structure of arrays,
/// so that the pair loop runs across lanes).
#[derive(Default)]
pub(crate) struct LocalStore {
    x: Vec<f32>,
    y: Vec<f32>,
    vx: Vec<f32>,
    vy: Vec<f32>,
    r: Vec<f32>,
    b: Vec<f32>,
    mat: Vec<u32>,
    /// The first cell column and row of each particle's range, packed as `row << 16 | column`
    /// ([`cell_word`]), so that the pair test compares both in one.
    cxy: Vec<u32>,
    id: Vec<u32>,
    ofx: Vec<f32>,
    ofy: Vec<f32>,
    osx: Vec<f32>,
    osy: Vec<f32>,
    osq: Vec<f32>,
    // Effects: temperature; heat and touch outputs.
    t: Vec<f32>,
    oh: Vec<f32>,
    ot: Vec<u64>,
    /// The lane tests of a cell that found a pair, in test order (see [`cell_pairs_avx512`]).
    hits: Vec<Hit>,
}

/// A lane test that found pairs: particle a, the first partner lane b0 and the lanes' mask.
#[derive(Clone, Copy, Default)]
struct Hit {
    a: u32,
    b0: u32,
    mask: u32,
}

/// The most lane tests a cell of `n` particles makes (each particle against the later ones,
/// [`HALF`] or LANES at a time), plus one: the test loop writes every test's slot before deciding
/// to keep it.
fn tests_bound(n: usize) -> usize {
    n * n.div_ceil(HALF) + 1
}

/// The lanes of one AVX2 pair test: one vector of f32.
const HALF: usize = 8;

impl LocalStore {
    /// The longest cell list this store holds without growing.
    pub(crate) fn capacity(&self) -> usize {
        self.x.capacity()
    }

    /// Grows every buffer to hold a list of `n` at once, so that which worker meets the longest
    /// list first (a scheduling accident) never decides whether a frame allocates.
    pub(crate) fn reserve(&mut self, n: usize) {
        self.size(n, Sizing::Capacity);
        Sizing::Capacity.apply(&mut self.hits, tests_bound(n));
    }

    /// Sizes every buffer, inputs and outputs alike, so that [`LocalStore::reserve`] and
    /// [`LocalStore::load`] size the same set.
    #[inline(always)]
    fn size(&mut self, n: usize, how: Sizing) {
        let (floats, words, touch) = self.buffers();
        for v in floats {
            how.apply(v, n);
        }
        for v in words {
            how.apply(v, n);
        }
        how.apply(touch, n);
    }

    /// Every buffer, by element type.
    fn buffers(&mut self) -> ([&mut Vec<f32>; 13], [&mut Vec<u32>; 3], &mut Vec<u64>) {
        (
            [
                &mut self.x,
                &mut self.y,
                &mut self.vx,
                &mut self.vy,
                &mut self.r,
                &mut self.b,
                &mut self.ofx,
                &mut self.ofy,
                &mut self.osx,
                &mut self.osy,
                &mut self.osq,
                &mut self.t,
                &mut self.oh,
            ],
            [&mut self.mat, &mut self.cxy, &mut self.id],
            &mut self.ot,
        )
    }

    /// Copies the cell's particles in (and zeroes their outputs), with the pair test's padding
    /// lanes after them. The buffers are only ever lengthened (to the longest cell seen so far),
    /// never cleared: each cell writes the part it uses, which costs no per-cell bookkeeping.
    #[inline(always)]
    fn load<const FX: bool, const AVX512: bool>(&mut self, list: &[u32], inp: &Inputs, p: &PairParams, avx2: bool) {
        let n = list.len();
        // Padding lanes sit far away: the distance test rejects them.
        let padded = n.div_ceil(LANES) * LANES + LANES;
        // The outputs are padded too: the vectorised pair step adds to LANES of them at a time.
        self.size(padded, Sizing::Length);
        if AVX512 {
            // SAFETY: `AVX512` is set only where the CPU has AVX-512F (see `run`).
            unsafe { self.pad_avx512::<FX>(n, padded, inp.temp.is_empty()) };
        } else if avx2 {
            // SAFETY: `avx2` is set only where the CPU has AVX2 (see `run`).
            unsafe { self.pad_avx2::<FX>(n, padded, inp.temp.is_empty()) };
        }
        // One gather per field, each a tight loop the compiler turns into vector gathers.
        let list = &list[..n];
        gather(&mut self.x[..n], list, inp.x, |x| x);
        gather(&mut self.y[..n], list, inp.y, |y| y);
        // The AVX2 pair step reads the velocities and ids of its few pairs' particles straight
        // from the inputs (see `cell_pairs_avx2`): a cell of ~18 lists ~6 pairs.
        if AVX512 || !avx2 {
            gather2(&mut self.vx[..n], list, (inp.x, inp.px), |x, px| x - px);
            gather2(&mut self.vy[..n], list, (inp.y, inp.py), |y, py| y - py);
            gather(&mut self.id[..n], list, inp.id, |id| id);
        }
        gather(&mut self.b[..n], list, inp.bias, |b| b);
        gather(&mut self.mat[..n], list, inp.material, |m| m as u32);
        gather(&mut self.r[..n], &self.mat[..n], p.radius, |r| r);
        gather(&mut self.cxy[..n], list, inp.key, |k| cell_word(Key(k).cx0() as u32, Key(k).cy0() as u32));
        Sizing::Length.apply(&mut self.hits, tests_bound(n));
        if AVX512 || avx2 {
            if FX && !inp.temp.is_empty() {
                gather(&mut self.t[..n], list, inp.temp, |t| t);
            }
            return;
        }
        for v in [&mut self.x, &mut self.y] {
            v[n..padded].fill(1e9);
        }
        for v in [&mut self.r, &mut self.b] {
            v[n..padded].fill(0.0);
        }
        self.cxy[n..padded].fill(0);
        for v in [&mut self.ofx, &mut self.ofy, &mut self.osx, &mut self.osy, &mut self.osq] {
            v[..n].fill(0.0);
        }
        if FX {
            if inp.temp.is_empty() {
                self.t[..n].fill(0.0);
            } else {
                gather(&mut self.t[..n], list, inp.temp, |t| t);
            }
            self.oh[..n].fill(0.0);
            self.ot[..n].fill(0);
        }
    }

    /// [`LocalStore::load`]'s padding and zeroed outputs in whole AVX-512 vectors, written before
    /// the gathers (which then put the particles' lanes over them): the padding from the last
    /// vector that holds a particle to `padded`, the outputs up to the last such vector's end
    /// (the pair step's lanes past `n` are masked off, and the packing stores none of them).
    /// The slice fills did the same with a library call each, eight a cell, ~6 % of the job.
    ///
    /// # Safety
    /// The CPU has AVX-512F; every buffer holds `padded` elements, a multiple of LANES (`load`
    /// sized them).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn pad_avx512<const FX: bool>(&mut self, n: usize, padded: usize, no_temps: bool) {
        use std::arch::x86_64::*;
        let from = n / LANES * LANES;
        // SAFETY: the caller's promise; the slicing checks every store's bounds.
        unsafe {
            let (far, zero, none) = (_mm512_set1_ps(1e9), _mm512_setzero_ps(), _mm512_setzero_si512());
            for k in (from..padded).step_by(LANES) {
                let lanes = k..k + LANES;
                _mm512_storeu_ps(self.x[lanes.clone()].as_mut_ptr(), far);
                _mm512_storeu_ps(self.y[lanes.clone()].as_mut_ptr(), far);
                _mm512_storeu_ps(self.r[lanes.clone()].as_mut_ptr(), zero);
                _mm512_storeu_ps(self.b[lanes.clone()].as_mut_ptr(), zero);
                _mm512_storeu_si512(self.cxy[lanes].as_mut_ptr().cast(), none);
            }
            for k in (0..padded - LANES).step_by(LANES) {
                let lanes = k..k + LANES;
                for v in [&mut self.ofx, &mut self.ofy, &mut self.osx, &mut self.osy, &mut self.osq] {
                    _mm512_storeu_ps(v[lanes.clone()].as_mut_ptr(), zero);
                }
                if FX {
                    _mm512_storeu_ps(self.oh[lanes.clone()].as_mut_ptr(), zero);
                    if no_temps {
                        _mm512_storeu_ps(self.t[lanes.clone()].as_mut_ptr(), zero);
                    }
                    let touch = self.ot[lanes].as_mut_ptr().cast::<__m512i>();
                    _mm512_storeu_si512(touch, none);
                    _mm512_storeu_si512(touch.add(1), none);
                }
            }
        }
    }

    /// [`LocalStore::pad_avx512`] in AVX2 vectors (two a LANES): the same values in the same
    /// places, without the eight library calls a cell.
    ///
    /// # Safety
    /// The CPU has AVX2; every buffer holds `padded` elements, a multiple of LANES (`load` sized
    /// them).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn pad_avx2<const FX: bool>(&mut self, n: usize, padded: usize, no_temps: bool) {
        use std::arch::x86_64::*;
        const { assert!(LANES == 16) };
        let from = n / LANES * LANES;
        // SAFETY: the caller's promise; the slicing checks every store's bounds (16 lanes, two
        // stores of 8 each).
        unsafe {
            let (far, zero, none) = (_mm256_set1_ps(1e9), _mm256_setzero_ps(), _mm256_setzero_si256());
            let two = |v: &mut [f32], x: __m256| {
                let p = v[..LANES].as_mut_ptr();
                _mm256_storeu_ps(p, x);
                _mm256_storeu_ps(p.add(8), x);
            };
            for k in (from..padded).step_by(LANES) {
                two(&mut self.x[k..], far);
                two(&mut self.y[k..], far);
                two(&mut self.r[k..], zero);
                two(&mut self.b[k..], zero);
                let c = self.cxy[k..k + LANES].as_mut_ptr().cast::<__m256i>();
                _mm256_storeu_si256(c, none);
                _mm256_storeu_si256(c.add(1), none);
            }
            for k in (0..padded - LANES).step_by(LANES) {
                for v in [&mut self.ofx, &mut self.ofy, &mut self.osx, &mut self.osy, &mut self.osq] {
                    two(&mut v[k..], zero);
                }
                if FX {
                    two(&mut self.oh[k..], zero);
                    if no_temps {
                        two(&mut self.t[k..], zero);
                    }
                    let touch = self.ot[k..k + LANES].as_mut_ptr().cast::<__m256i>();
                    for q in 0..4 {
                        _mm256_storeu_si256(touch.add(q), none);
                    }
                }
            }
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn pad_avx2<const FX: bool>(&mut self, _: usize, _: usize, _: bool) {
        unreachable!("AVX2 is only selected on x86_64")
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn pad_avx512<const FX: bool>(&mut self, _: usize, _: usize, _: bool) {
        unreachable!("AVX-512 is only selected on x86_64")
    }
}

/// A cell's column and row as one word, `row << 16 | column` (a key's cell coordinates have 14
/// bits, see `grid::MAX_CELLS`): the pair test's "top-left-most shared cell" compares the maxima of
/// both halves, which AVX-512 takes in one 16-bit max and one 32-bit compare.
#[inline(always)]
fn cell_word(cx: u32, cy: u32) -> u32 {
    (cy << 16) | (cx & 0xFFFF)
}

/// `dst[j] = f(src[list[j]])`. The reads are clamped into `src`, which changes nothing (a list
/// holds particle indices) and leaves no bounds test; `dst` and `src` as parameters cannot alias:
/// together this is what lets the loop become vector gathers.
#[inline(always)]
fn gather<T: Copy, U>(dst: &mut [U], list: &[u32], src: &[T], f: impl Fn(T) -> U) {
    let Some(last) = src.len().checked_sub(1) else { return };
    for (d, &i) in dst.iter_mut().zip(list) {
        *d = f(src[(i as usize).min(last)]);
    }
}

/// [`gather`] from two sources of one length.
#[inline(always)]
fn gather2(dst: &mut [f32], list: &[u32], (a, b): (&[f32], &[f32]), f: impl Fn(f32, f32) -> f32) {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let Some(last) = len.checked_sub(1) else { return };
    for (d, &i) in dst.iter_mut().zip(list) {
        let i = (i as usize).min(last);
        *d = f(a[i], b[i]);
    }
}

/// How [`LocalStore::size`] sizes a buffer: room for `n` elements ahead of a frame (exactly,
/// see [`grow_to`]), or `n` elements (new ones zero) before a cell; neither ever shrinks one.
#[derive(Clone, Copy)]
enum Sizing {
    Capacity,
    Length,
}

impl Sizing {
    #[inline(always)]
    fn apply<T: Copy + Default>(self, v: &mut Vec<T>, n: usize) {
        match self {
            Sizing::Capacity => grow_to(v, n),
            Sizing::Length if v.len() < n => v.resize(n, T::default()),
            Sizing::Length => {}
        }
    }
}

/// Where the words of 16 records sit among the five converted fields, for the three vectors
/// (32 words each, the last half used) that [`pack_avx512`] stores: word `j` of the records is
/// field `j % 5` of record `j / 5`; fields 0 and 1 side by side in one vector and 2 and 3 in
/// another are words `16 · field + record` of the pair (a two-source permute), field 4 comes from
/// a third by its record alone.
const fn record_words() -> [[u16; 32]; 3] {
    let mut idx = [[0u16; 32]; 3];
    let mut j = 0;
    while j < 96 {
        let (record, field) = ((j / 5) % 16, j % 5);
        idx[j / 32][j % 32] = if field < 4 { (16 * field + record) as u16 } else { record as u16 };
        j += 1;
    }
    idx
}

/// Which words of each vector of [`record_words`] are field 4.
const fn squeeze_words() -> [u32; 3] {
    let mut m = [0u32; 3];
    let mut j = 0;
    while j < 96 {
        if j % 5 == 4 {
            m[j / 32] |= 1 << (j % 32);
        }
        j += 1;
    }
    m
}

/// [`EntryOut::pack`] of a cell's outputs into its records, 16 at a time in AVX-512: the same
/// clamp and the same conversion (so the same bits), then three word permutes lay the five fields
/// out as records, instead of building each record's vector from five scalars.
///
/// # Safety
/// The CPU has AVX-512F, AVX-512BW and F16C, and the store's outputs hold `out.len()` rounded up
/// to LANES (`load` pads them).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pack_avx512(ls: &LocalStore, out: &mut [EntryOut]) {
    use std::arch::x86_64::*;
    const IDX: [[u16; 32]; 3] = record_words();
    const SQUEEZE: [u32; 3] = squeeze_words();
    let n = out.len();
    let fields = [&ls.ofx, &ls.ofy, &ls.osx, &ls.osy, &ls.osq];
    assert!(fields.iter().all(|f| f.len() >= n.div_ceil(LANES) * LANES));
    // Records are `repr(C)`, five `Half` (transparent u16) each: 5n words.
    let dst = out.as_mut_ptr().cast::<u16>();
    // SAFETY: the caller's promise; the reads lie inside the outputs (asserted), the stores are
    // masked to the 5n words of `out`.
    unsafe {
        let m = crate::fluid::half::Half::MAX_F32;
        let (lo, hi) = (_mm512_set1_ps(-m), _mm512_set1_ps(m));
        let mut idx = [_mm512_setzero_si512(); 3];
        for (v, words) in idx.iter_mut().zip(&IDX) {
            *v = _mm512_loadu_si512(words.as_ptr().cast());
        }
        for k in (0..n).step_by(LANES) {
            // A plain loop: `array::map`'s closure would be compiled outside this function's
            // instruction set, each intrinsic a call.
            let mut h = [_mm512_setzero_si512(); 5];
            for (h, f) in h.iter_mut().zip(fields) {
                let x = _mm512_max_ps(lo, _mm512_min_ps(hi, _mm512_loadu_ps(f.as_ptr().add(k))));
                *h = _mm512_castsi256_si512(_mm512_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(x));
            }
            let f01 = _mm512_inserti64x4::<1>(h[0], _mm512_castsi512_si256(h[1]));
            let f23 = _mm512_inserti64x4::<1>(h[2], _mm512_castsi512_si256(h[3]));
            let words = 5 * (n - k).min(LANES);
            for (v, (idx, squeeze)) in idx.iter().zip(SQUEEZE).enumerate() {
                let first = 32 * v;
                if first >= words {
                    break;
                }
                let rec = _mm512_permutex2var_epi16(f01, *idx, f23);
                let rec = _mm512_mask_permutexvar_epi16(rec, squeeze, *idx, h[4]);
                let left = words - first;
                let keep = if left >= 32 { u32::MAX } else { (1u32 << left) - 1 };
                _mm512_mask_storeu_epi16(dst.add(5 * k + first).cast(), keep, rec);
            }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn pack_avx512(_: &LocalStore, _: &mut [EntryOut]) {
    unreachable!("AVX-512 is only selected on x86_64")
}

/// [`EntryOut::pack`] of a cell's outputs into its records, eight at a time in AVX2: the same
/// clamp and the same conversion (so the same bits), then 16- and 32-bit interleaves put each
/// record's first four fields side by side, stored as one 8-byte word and the compression as
/// one 2-byte word, instead of building each record's vector from five scalars. The last
/// records short of eight take the scalar packing.
///
/// # Safety
/// The CPU has AVX2 and F16C, and the store's outputs hold `out.len()` rounded up to eight
/// (`load` pads them to LANES).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pack_avx2(ls: &LocalStore, out: &mut [EntryOut]) {
    use std::arch::x86_64::*;
    let n = out.len();
    let fields = [&ls.ofx, &ls.ofy, &ls.osx, &ls.osy, &ls.osq];
    assert!(fields.iter().all(|f| f.len() >= n.div_ceil(HALF) * HALF));
    let whole = n / HALF * HALF;
    // Records are `repr(C)`, five `Half` (transparent u16) each, 10 bytes.
    let dst = out.as_mut_ptr().cast::<u8>();
    // SAFETY: the caller's promise; the reads lie inside the outputs (asserted), the stores
    // inside records 0..whole of `out`.
    unsafe {
        let m = crate::fluid::half::Half::MAX_F32;
        let (lo, hi) = (_mm256_set1_ps(-m), _mm256_set1_ps(m));
        for k in (0..whole).step_by(HALF) {
            let mut h = [_mm_setzero_si128(); 5];
            for (h, f) in h.iter_mut().zip(fields) {
                let x = _mm256_max_ps(lo, _mm256_min_ps(hi, _mm256_loadu_ps(f.as_ptr().add(k))));
                *h = _mm256_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(x);
            }
            let (xy0, xy1) = (_mm_unpacklo_epi16(h[0], h[1]), _mm_unpackhi_epi16(h[0], h[1]));
            let (s0, s1) = (_mm_unpacklo_epi16(h[2], h[3]), _mm_unpackhi_epi16(h[2], h[3]));
            // Records k + 2q and k + 2q + 1 in the low and the high half of pairs[q].
            let pairs = [
                _mm_unpacklo_epi32(xy0, s0),
                _mm_unpackhi_epi32(xy0, s0),
                _mm_unpacklo_epi32(xy1, s1),
                _mm_unpackhi_epi32(xy1, s1),
            ];
            let mut squeeze = [0u16; HALF];
            _mm_storeu_si128(squeeze.as_mut_ptr().cast(), h[4]);
            for (q, r) in pairs.into_iter().enumerate() {
                let at = dst.add(10 * (k + 2 * q));
                _mm_storel_epi64(at.cast(), r);
                _mm_storel_epi64(at.add(10).cast(), _mm_unpackhi_epi64(r, r));
                at.add(8).cast::<u16>().write_unaligned(squeeze[2 * q]);
                at.add(18).cast::<u16>().write_unaligned(squeeze[2 * q + 1]);
            }
        }
    }
    for (k, o) in out.iter_mut().enumerate().skip(whole) {
        *o = EntryOut::pack::<true>([ls.ofx[k], ls.ofy[k], ls.osx[k], ls.osy[k], ls.osq[k]]);
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn pack_avx2(_: &LocalStore, _: &mut [EntryOut]) {
    unreachable!("AVX2 is only selected on x86_64")
}

/// A direction for a pair at exactly the same point (the pile-up trap): from a hash of the two
/// ids, so it depends on nothing else, reversed when the pair is swapped.
#[inline(never)]
fn fallback_normal(ida: u32, idb: u32) -> (f32, f32) {
    let (lo, hi) = if ida < idb { (ida, idb) } else { (idb, ida) };
    let mut h = lo ^ hi.rotate_left(16) ^ 0x9e37_79b9;
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    let x = (h & 0xFFFF) as f32 - 32767.5;
    let y = (h >> 16) as f32 - 32767.5;
    let inv = 1.0 / (x * x + y * y).sqrt();
    let sign = if ida < idb { inv } else { -inv };
    (x * sign, y * sign)
}

/// Runs the job over cells `c0..` whose entries are `out` (starting at entry `e0`), and, when
/// the plan asks for effects, their heat and touch outputs `fx`. Built for each instruction set,
/// taking the F16C conversions and the AVX-512 pair test where that set has them.
#[multiversion::multiversion(targets = "simd")]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run(
    grid: &Grid,
    shape: &GridShape,
    c0: usize,
    e0: usize,
    out: &mut [EntryOut],
    fx: Option<&mut [EntryFx]>,
    inp: &Inputs,
    p: &PairParams,
    ls: &mut LocalStore,
) -> u32 {
    let f16c = multiversion::target::target_cfg_f!(all(target_feature = "f16c", target_feature = "avx"));
    let avx512 =
        f16c && multiversion::target::target_cfg_f!(all(target_feature = "avx512f", target_feature = "avx512bw"));
    let avx2 = multiversion::target::target_cfg_f!(all(target_arch = "x86_64", target_feature = "avx2"));
    match (fx, f16c, avx512) {
        (None, true, true) => cells::<false, true, true>(grid, shape, c0, e0, out, &mut [], inp, p, ls, avx2),
        (None, true, false) => cells::<false, true, false>(grid, shape, c0, e0, out, &mut [], inp, p, ls, avx2),
        (None, false, _) => cells::<false, false, false>(grid, shape, c0, e0, out, &mut [], inp, p, ls, avx2),
        (Some(fx), true, true) => cells::<true, true, true>(grid, shape, c0, e0, out, fx, inp, p, ls, avx2),
        (Some(fx), true, false) => cells::<true, true, false>(grid, shape, c0, e0, out, fx, inp, p, ls, avx2),
        (Some(fx), false, _) => cells::<true, false, false>(grid, shape, c0, e0, out, fx, inp, p, ls, avx2),
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn cells<const FX: bool, const F16C: bool, const AVX512: bool>(
    grid: &Grid,
    shape: &GridShape,
    c0: usize,
    e0: usize,
    out: &mut [EntryOut],
    fx: &mut [EntryFx],
    inp: &Inputs,
    p: &PairParams,
    ls: &mut LocalStore,
    avx2: bool,
) -> u32 {
    let mut c = c0;
    let mut cells = 0;
    let e1 = e0 + out.len();
    while c < shape.cells() && (grid.start[c] as usize) < e1 {
        let range = grid.cell(c);
        if !range.is_empty() {
            let (cx, cy) = (c % shape.gw, c / shape.gw);
            ls.load::<FX, AVX512>(&grid.entries[range.clone()], inp, p, avx2);
            cell_pairs::<FX, AVX512>(ls, &grid.entries[range.clone()], inp, (cx as u32, cy as u32), p, avx2);
            let (a, b) = (range.start - e0, range.end - e0);
            if AVX512 {
                // SAFETY: `AVX512` is set only where the CPU has AVX-512F, BW and F16C (see `run`).
                unsafe { pack_avx512(ls, &mut out[a..b]) };
            } else if F16C && avx2 {
                // SAFETY: `F16C` and `avx2` are set only where the CPU has F16C, AVX and AVX2.
                unsafe { pack_avx2(ls, &mut out[a..b]) };
            } else {
                for (k, o) in out[a..b].iter_mut().enumerate() {
                    *o = EntryOut::pack::<F16C>([ls.ofx[k], ls.ofy[k], ls.osx[k], ls.osy[k], ls.osq[k]]);
                }
            }
            if FX {
                for (k, o) in fx[a..b].iter_mut().enumerate() {
                    *o = EntryFx::new(ls.oh[k], ls.ot[k]);
                }
            }
        }
        c += 1;
        cells += 1;
    }
    cells
}

/// All pairs of one cell. A pair whose biased discs overlap (each radius inflated by the
/// particle's bias) pushes apart along the line of centres: a velocity impulse of
/// `stiffness × biased overlap`, less a dashpot on the normal relative velocity `vn` (negative
/// when approaching), never pulling; and, where the natural overlap exceeds `soft`, a position
/// shift of `hard ×` the excess that leaves the velocity alone, so no pile of particles is ever
/// crushed into itself and correcting it adds no energy. Each particle reports its compression
/// (natural overlap, summed), which feeds its bias back. Most pairs of a cell do not touch; the
/// distance test comes first and is all they cost. `list` is the cell's particles, `n` of them.
#[inline(always)]
fn cell_pairs<const FX: bool, const AVX512: bool>(
    ls: &mut LocalStore,
    list: &[u32],
    inp: &Inputs,
    (cx, cy): (u32, u32),
    p: &PairParams,
    avx2: bool,
) {
    let nm = p.materials;
    let n = list.len();
    let cell = cell_word(cx, cy);
    if AVX512 {
        // A cell of one material (the common case) takes its pair constants once, not per
        // pair. A fold over the whole list rather than `all`, whose early exit is a branch per
        // particle: this compiles to vector compares.
        let m0 = ls.mat[0];
        let one = ls.mat[..n].iter().fold(true, |all, &m| all & (m == m0));
        // SAFETY: `AVX512` is set only where the CPU has AVX-512F and BW (see `run`).
        unsafe { cell_pairs_avx512::<FX>(ls, n, cell, p, one) };
        return;
    }
    if avx2 {
        // SAFETY: `avx2` is set only where the CPU has AVX2 (see `run`).
        unsafe { cell_pairs_avx2::<FX>(ls, list, inp, cell, p) };
        return;
    }
    for a in 0..n {
        let (xa, ya, ra, ba) = (ls.x[a], ls.y[a], ls.r[a], ls.b[a]);
        let ca = ls.cxy[a];
        let mut b0 = a + 1;
        while b0 < n {
            // The distance and cell tests of LANES pairs at once, as a bit mask.
            let lanes = b0..b0 + LANES;
            let test = LaneTest {
                xs: &ls.x[lanes.clone()],
                ys: &ls.y[lanes.clone()],
                rs: &ls.r[lanes.clone()],
                bs: &ls.b[lanes.clone()],
                cxys: &ls.cxy[lanes],
                a: (xa, ya, ra, ba),
                cell_a: ca,
                cell,
            };
            let mut mask = lane_mask(&test);
            // Lanes past the cell's last particle are padding.
            let live = n - b0;
            if live < LANES {
                mask &= (1u32 << live) - 1;
            }
            for k in set_bits(mask) {
                pair::<FX>(ls, a, b0 + k, nm, p);
            }
            b0 += LANES;
        }
    }
}

/// [`cell_pairs`] in AVX-512: the same tests in the same order ([`all_tests`]), then the pairs
/// in the tests' order, several of a test at once in vectors.
///
/// # Safety
/// The CPU has AVX-512F and AVX-512BW.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn cell_pairs_avx512<const FX: bool>(ls: &mut LocalStore, n: usize, cell: u32, p: &PairParams, one: bool) {
    // SAFETY: the CPU has AVX-512F and BW (the caller's promise); `all_tests` gives only
    // pointers valid for b0 + LANES values.
    let kept =
        all_tests::<LANES>(ls, n, cell, |lanes, b0, a, ca, cell| unsafe { lane_mask_avx512(lanes, b0, a, ca, cell) });
    for k in 0..kept {
        let Hit { a, b0, mask } = ls.hits[k];
        let (a, b0) = (a as usize, b0 as usize);
        if mask & (mask - 1) == 0 {
            // One pair (most tests that find any find one): the scalar step, the same operations
            // as a lane of the vector one, so the same bits, without a 16-lane square root and
            // two divisions for one lane.
            pair::<FX>(ls, a, b0 + mask.trailing_zeros() as usize, p.materials, p);
        } else {
            // SAFETY: as above; the store's buffers hold LANES past b0 (the padding).
            unsafe { pairs_avx512::<FX>(ls, a, b0, mask as u16, p, one) };
        }
    }
}

/// Every pair test of a cell's `n` particles, in order, into the store's hits (those that found
/// any pair kept, their count returned), without a branch on a test's outcome (a fifth find a
/// pair, at random): each writes its slot and keeps it when it found any. `mask` is a vector
/// form of [`lane_mask`] for the partners `b0..b0 + STEP` (STEP is LANES or [`HALF`]), reading
/// through pointers taken once per cell (indexing the store's vectors in the loop had the
/// compiler reload each vector's pointer and length and test the bounds at every step, as many
/// instructions as the test).
#[inline(always)]
fn all_tests<const STEP: usize>(
    ls: &mut LocalStore,
    n: usize,
    cell: u32,
    mask: impl Fn(&LanePtrs, usize, (f32, f32, f32, f32), u32, u32) -> u32,
) -> usize {
    // `load` padded the inputs to a whole number of LANES past the last particle, so a test at
    // any b0 < n reads inside them (b0 + LANES <= padded); said here once, for the pointer
    // reads. No mask for the lanes past the cell's last particle: `load` put the padding 1e9 px
    // away (x and y), with radius and bias 0, so the distance test fails there.
    let padded = n.div_ceil(LANES) * LANES + LANES;
    assert!(ls.x.len() >= padded && ls.y.len() >= padded && ls.r.len() >= padded);
    assert!(ls.b.len() >= padded && ls.cxy.len() >= padded);
    // The tests write only the hits; these vectors are neither written nor moved while the
    // pointers are in use.
    let lanes =
        LanePtrs { xs: ls.x.as_ptr(), ys: ls.y.as_ptr(), rs: ls.r.as_ptr(), bs: ls.b.as_ptr(), cxys: ls.cxy.as_ptr() };
    let hits = &mut ls.hits[..tests_bound(n)];
    // One loop over every test, (a, b0) stepped without a branch: the nested loops (a test or
    // two per particle) ended at trip counts that change with a, and their exits were
    // mispredicted; the collide job took 3 % less so on Zen 2. The tests: particle a against
    // ceil((n - 1 - a) / STEP) vectors, summed over a.
    let (q, r) = (n.saturating_sub(1) / STEP, n.saturating_sub(1) % STEP);
    let tests = STEP * q * (q + 1) / 2 + r * (q + 1);
    assert!(tests <= hits.len() && (ls.x.len().min(ls.y.len()).min(ls.r.len()).min(ls.b.len()).min(ls.cxy.len()) >= n));
    let (mut a, mut b0, mut kept) = (0usize, 1usize, 0usize);
    for _ in 0..tests {
        // SAFETY: a < n while tests remain (each a's tests end before a moves on), and the
        // store's vectors hold n (asserted).
        let (xa, ya, ra, ba, ca) =
            unsafe { (*lanes.xs.add(a), *lanes.ys.add(a), *lanes.rs.add(a), *lanes.bs.add(a), *lanes.cxys.add(a)) };
        let m = mask(&lanes, b0, (xa, ya, ra, ba), ca, cell);
        // SAFETY: kept counts tests made, fewer than `tests` <= hits.len() (asserted).
        unsafe { *hits.get_unchecked_mut(kept) = Hit { a: a as u32, b0: b0 as u32, mask: m } };
        kept += (m != 0) as usize;
        b0 += STEP;
        let next = b0 >= n;
        a += next as usize;
        b0 = if next { a + 1 } else { b0 };
    }
    kept
}

/// [`cell_pairs`] in AVX2, as [`cell_pairs_avx512`] does it: every test first, branch-free
/// (on a Zen 2 host the portable loop, a test and then its pairs, lost most of its time to the
/// branches on the tests' random outcomes), then the pairs in the tests' order, each by the
/// scalar step (AVX2 has no masked lane sums to make the vector step pay). A test takes
/// [`HALF`] partners, one vector, and the pairs come in the same order as from tests of LANES.
/// (A quarter fewer vectors are tested so, in the dam break, whose cells hold ~18 particles; that
/// alone measured no faster than tests of two vectors, on Zen 2.)
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn cell_pairs_avx2<const FX: bool>(ls: &mut LocalStore, list: &[u32], inp: &Inputs, cell: u32, p: &PairParams) {
    // SAFETY: the CPU has AVX2 (the caller's promise); `all_tests` gives only pointers valid
    // for b0 + LANES values.
    let kept = all_tests::<HALF>(ls, list.len(), cell, |lanes, b0, a, ca, cell| unsafe {
        lane_mask_avx2(lanes, b0, a, ca, cell)
    });
    // The velocity x - px as `load` computes it, and the id, from the inputs.
    let n = inp.x.len().min(inp.px.len()).min(inp.y.len()).min(inp.py.len()).min(inp.id.len());
    let (x, px, y, py, id) = (&inp.x[..n], &inp.px[..n], &inp.y[..n], &inp.py[..n], &inp.id[..n]);
    let of = |k: usize| {
        let i = list[k] as usize;
        ((x[i] - px[i], y[i] - py[i]), i)
    };
    for k in 0..kept {
        let Hit { a, b0, mask } = ls.hits[k];
        let (va, ia) = of(a as usize);
        for j in set_bits(mask) {
            let b = b0 as usize + j;
            let (vb, ib) = of(b);
            pair_with::<FX>(ls, (a as usize, b), p.materials, p, (va, vb), || (id[ia], id[ib]));
        }
    }
}

/// [`lane_mask`] in AVX2 for the partners `b0..b0 + HALF` of `lanes`: the same operations in
/// the same order as [`lane_mask_avx512`] (so the same bits), the compares gathered by one
/// move-mask.
///
/// # Safety
/// The CPU has AVX2, and every pointer of `lanes` is valid for `b0 + HALF` values.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn lane_mask_avx2(
    lanes: &LanePtrs,
    b0: usize,
    (xa, ya, ra, ba): (f32, f32, f32, f32),
    ca: u32,
    cell: u32,
) -> u32 {
    use std::arch::x86_64::*;
    const { assert!(HALF == 8) };
    // SAFETY: the caller's promise.
    unsafe {
        let dx = _mm256_sub_ps(_mm256_loadu_ps(lanes.xs.add(b0)), _mm256_set1_ps(xa));
        let dy = _mm256_sub_ps(_mm256_loadu_ps(lanes.ys.add(b0)), _mm256_set1_ps(ya));
        let reach = _mm256_add_ps(
            _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(ra), _mm256_loadu_ps(lanes.rs.add(b0))), _mm256_set1_ps(ba)),
            _mm256_loadu_ps(lanes.bs.add(b0)),
        );
        let d2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
        let near = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, _mm256_mul_ps(reach, reach));
        let m = _mm256_max_epu16(_mm256_set1_epi32(ca as i32), _mm256_loadu_si256(lanes.cxys.add(b0).cast()));
        let mine = _mm256_cmpeq_epi32(m, _mm256_set1_epi32(cell as i32));
        let both = _mm256_and_ps(near, _mm256_castsi256_ps(mine));
        _mm256_movemask_ps(both) as u32
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn cell_pairs_avx2<const FX: bool>(_: &mut LocalStore, _: &[u32], _: &Inputs, _: u32, _: &PairParams) {
    unreachable!("AVX2 is only selected on x86_64")
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn cell_pairs_avx512<const FX: bool>(_: &mut LocalStore, _: usize, _: u32, _: &PairParams, _: bool) {
    unreachable!("AVX-512 is only selected on x86_64")
}

/// Lanes of the pair test.
const LANES: usize = 16;

/// One pair test of [`cell_pairs`]: particle a against LANES partners of its cell.
struct LaneTest<'a> {
    /// The partners' positions, natural radii, biases and first cell columns and rows (LANES of
    /// each).
    xs: &'a [f32],
    ys: &'a [f32],
    rs: &'a [f32],
    bs: &'a [f32],
    cxys: &'a [u32],
    /// Particle a: position, natural radius and bias; its first cell column and row.
    a: (f32, f32, f32, f32),
    cell_a: u32,
    /// The cell the test runs in.
    cell: u32,
}

/// Bit k is set when partner k's biased disc overlaps a's and the test's cell is the
/// top-left-most one their cell ranges share.
#[inline(always)]
fn lane_mask(t: &LaneTest) -> u32 {
    let LaneTest { xs, ys, rs, bs, cxys, a: (xa, ya, ra, ba), cell_a, cell } = *t;
    let half = |w: u32| (w & 0xFFFF, w >> 16);
    let ((ca, da), (cx, cy)) = (half(cell_a), half(cell));
    let mut mask = 0u32;
    for k in 0..LANES {
        let dx = xs[k] - xa;
        let dy = ys[k] - ya;
        let reach = ra + rs[k] + ba + bs[k];
        let near = dx * dx + dy * dy < reach * reach;
        // Only in the top-left-most cell the two ranges share.
        let (cxk, cyk) = half(cxys[k]);
        let mine = ca.max(cxk) == cx && da.max(cyk) == cy;
        mask |= ((near && mine) as u32) << k;
    }
    mask
}

/// Where [`lane_mask_avx512`] reads the partners' positions, natural radii, biases and packed
/// first cells ([`cell_word`]).
#[derive(Clone, Copy)]
struct LanePtrs {
    xs: *const f32,
    ys: *const f32,
    rs: *const f32,
    bs: *const f32,
    cxys: *const u32,
}

/// [`lane_mask`] in AVX-512 for the partners `b0..b0 + LANES` of `lanes`, with the same
/// operations in the same order (so the same bits), its compares landing in a mask register
/// (the portable loop's `mask |= bit << k` compiles to a compare and then a reduction across the
/// vector). The cell test takes one 16-bit max of the packed words: both halves' maxima at once.
///
/// # Safety
/// The CPU has AVX-512F and AVX-512BW, and every pointer of `lanes` is valid for `b0 + LANES`
/// values.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn lane_mask_avx512(
    lanes: &LanePtrs,
    b0: usize,
    (xa, ya, ra, ba): (f32, f32, f32, f32),
    ca: u32,
    cell: u32,
) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: the caller's promise.
    unsafe {
        let dx = _mm512_sub_ps(_mm512_loadu_ps(lanes.xs.add(b0)), _mm512_set1_ps(xa));
        let dy = _mm512_sub_ps(_mm512_loadu_ps(lanes.ys.add(b0)), _mm512_set1_ps(ya));
        let reach = _mm512_add_ps(
            _mm512_add_ps(_mm512_add_ps(_mm512_set1_ps(ra), _mm512_loadu_ps(lanes.rs.add(b0))), _mm512_set1_ps(ba)),
            _mm512_loadu_ps(lanes.bs.add(b0)),
        );
        let d2 = _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy));
        let near = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(d2, _mm512_mul_ps(reach, reach));
        let m = _mm512_max_epu16(_mm512_set1_epi32(ca as i32), _mm512_loadu_si512(lanes.cxys.add(b0).cast()));
        let mine = _mm512_cmpeq_epi32_mask(m, _mm512_set1_epi32(cell as i32));
        (near & mine) as u32
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn lane_mask_avx512(_: &LanePtrs, _: usize, _: (f32, f32, f32, f32), _: u32, _: u32) -> u32 {
    unreachable!("AVX-512 is only selected on x86_64")
}

/// [`pair`] for the pairs of particle a with the partners `b0 + k` for every bit k of `mask`, in
/// AVX-512: the same operations in the same order, across the lanes, so the same bits (IEEE
/// add, multiply, divide and square root are exact-rounded in either form, and no sum is
/// reassociated). The partners' sums take one masked vector add each (they are distinct
/// particles); particle a's are added lane by lane in the order [`cell_pairs`] would, and kept
/// in registers meanwhile (nothing else touches them). `one`: every particle of the cell has the
/// same material.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pairs_avx512<const FX: bool>(ls: &mut LocalStore, a: usize, b0: usize, mask: u16, p: &PairParams, one: bool) {
    use std::arch::x86_64::*;
    let lanes = b0..b0 + LANES;
    // SAFETY (every block below): the caller checked the CPU; every slice indexed by `lanes`
    // holds them (the slicing checks it), and the gathers' indices are clamped into `p.pair`.
    unsafe {
        let ld = |v: &[f32]| _mm512_loadu_ps(v[lanes.clone()].as_ptr());
        let s = |v: f32| _mm512_set1_ps(v);
        let zero = _mm512_setzero_ps();
        let dx = _mm512_sub_ps(ld(&ls.x), s(ls.x[a]));
        let dy = _mm512_sub_ps(ld(&ls.y), s(ls.y[a]));
        let d = _mm512_sqrt_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)));
        let rsum = _mm512_add_ps(s(ls.r[a]), ld(&ls.r));
        let reach = _mm512_add_ps(_mm512_add_ps(rsum, s(ls.b[a])), ld(&ls.b));
        let (mut nx, mut ny) = (_mm512_div_ps(dx, d), _mm512_div_ps(dy, d));
        // Pairs at (nearly) the same point: `pair`'s fallback direction, lane by lane.
        let close = _mm512_mask_cmp_ps_mask::<_CMP_NGT_UQ>(mask, d, s(1e-6));
        if close != 0 {
            let (mut ax, mut ay) = ([0.0f32; LANES], [0.0f32; LANES]);
            _mm512_storeu_ps(ax.as_mut_ptr(), nx);
            _mm512_storeu_ps(ay.as_mut_ptr(), ny);
            for k in set_bits(close as u32) {
                (ax[k], ay[k]) = fallback_normal(ls.id[a], ls.id[b0 + k]);
            }
            (nx, ny) = (_mm512_loadu_ps(ax.as_ptr()), _mm512_loadu_ps(ay.as_ptr()));
        }
        let overlap = _mm512_max_ps(_mm512_sub_ps(rsum, d), zero);
        let nm = p.materials;
        let ma = ls.mat[a] as usize;
        let mb = _mm512_loadu_si512(ls.mat[lanes.clone()].as_ptr().cast());
        // Entry `j` of the (a, b) material pair's record in a table of `width`-float records.
        let gather = |table: *const f32, len: usize, width: i32, j: i32| {
            let at =
                _mm512_mullo_epi32(_mm512_add_epi32(_mm512_set1_epi32((ma * nm) as i32), mb), _mm512_set1_epi32(width));
            let idx = _mm512_min_epu32(_mm512_add_epi32(at, _mm512_set1_epi32(j)), _mm512_set1_epi32(len as i32 - 1));
            _mm512_mask_i32gather_ps::<4>(zero, mask, idx, table)
        };
        // Row `j` of a's pair rows, each lane taking its partner's material's entry.
        let rows = p.pair_rows.get(ma);
        let pick = |r: &PairRows, j: usize| _mm512_permutexvar_ps(mb, _mm512_loadu_ps(r[j].as_ptr()));
        let (kk, wa, wb) = if one {
            let [kk, wa, wb, _] = p.pair[ma * nm + ma];
            (s(kk), s(wa), s(wb))
        } else if let Some(r) = rows {
            (pick(r, 0), pick(r, 1), pick(r, 2))
        } else {
            let (flat, len) = (p.pair.as_ptr().cast::<f32>(), p.pair.len() * 4);
            (gather(flat, len, 4, 0), gather(flat, len, 4, 1), gather(flat, len, 4, 2))
        };
        let dvx = _mm512_sub_ps(ld(&ls.vx), s(ls.vx[a]));
        let dvy = _mm512_sub_ps(ld(&ls.vy), s(ls.vy[a]));
        let vn = _mm512_add_ps(_mm512_mul_ps(dvx, nx), _mm512_mul_ps(dvy, ny));
        let imp = _mm512_max_ps(
            _mm512_sub_ps(
                _mm512_mul_ps(_mm512_mul_ps(kk, s(p.stiffness)), _mm512_sub_ps(reach, d)),
                _mm512_mul_ps(s(p.damping), vn),
            ),
            zero,
        );
        let shift = _mm512_mul_ps(_mm512_mul_ps(kk, s(p.hard)), _mm512_max_ps(_mm512_sub_ps(overlap, s(p.soft)), zero));
        let terms =
            [_mm512_mul_ps(nx, imp), _mm512_mul_ps(ny, imp), _mm512_mul_ps(nx, shift), _mm512_mul_ps(ny, shift)];
        let outs = [&mut ls.ofx, &mut ls.ofy, &mut ls.osx, &mut ls.osy, &mut ls.osq];
        let mut mine = [[0.0f32; LANES]; 5];
        for (k, out) in outs.into_iter().enumerate() {
            let (term_b, term_a) =
                if k < 4 { (_mm512_mul_ps(terms[k], wb), _mm512_mul_ps(terms[k], wa)) } else { (overlap, overlap) };
            let dst = out[lanes.clone()].as_mut_ptr();
            _mm512_storeu_ps(dst, _mm512_mask_add_ps(_mm512_loadu_ps(dst), mask, _mm512_loadu_ps(dst), term_b));
            _mm512_storeu_ps(mine[k].as_mut_ptr(), term_a);
        }
        // Effects: what each touched (an OR) and the heat that flows, `heat::flow`'s product in
        // its order; the partners' shares as masked vector ops, a's in the loop below.
        let mut qs = [0.0f32; LANES];
        if FX {
            let bit = _mm512_set1_epi64(1i64 << ma);
            for half in 0..2 {
                let dst = ls.ot[b0 + 8 * half..b0 + 8 * half + 8].as_mut_ptr().cast::<__m512i>();
                let m8 = (mask >> (8 * half)) as u8;
                _mm512_storeu_si512(
                    dst,
                    _mm512_mask_or_epi64(_mm512_loadu_si512(dst), m8, _mm512_loadu_si512(dst), bit),
                );
            }
            let (k, reduced) = if one {
                let [k, reduced] = p.heat_pair[ma * nm + ma];
                (s(k), s(reduced))
            } else if let Some(r) = rows {
                (pick(r, 3), pick(r, 4))
            } else {
                let (flat, len) = (p.heat_pair.as_ptr().cast::<f32>(), p.heat_pair.len() * 2);
                (gather(flat, len, 2, 0), gather(flat, len, 2, 1))
            };
            let dt = _mm512_sub_ps(s(ls.t[a]), ld(&ls.t));
            let q = _mm512_mul_ps(_mm512_mul_ps(_mm512_mul_ps(s(heat::PER_CONTACT * p.heat_scale), k), reduced), dt);
            let dst = ls.oh[lanes.clone()].as_mut_ptr();
            _mm512_storeu_ps(dst, _mm512_mask_add_ps(_mm512_loadu_ps(dst), mask, _mm512_loadu_ps(dst), q));
            _mm512_storeu_ps(qs.as_mut_ptr(), q);
        }
        // Particle a's sums, each in the scalar order.
        let mut acc = [ls.ofx[a], ls.ofy[a], ls.osx[a], ls.osy[a], ls.osq[a]];
        let (mut touched, mut heat) = if FX { (ls.ot[a], ls.oh[a]) } else { (0, 0.0) };
        for k in set_bits(mask as u32) {
            acc[0] -= mine[0][k];
            acc[1] -= mine[1][k];
            acc[2] -= mine[2][k];
            acc[3] -= mine[3][k];
            acc[4] += mine[4][k];
            if FX {
                touched |= 1u64 << ls.mat[b0 + k];
                heat -= qs[k];
            }
        }
        [ls.ofx[a], ls.ofy[a], ls.osx[a], ls.osy[a], ls.osq[a]] = acc;
        if FX {
            (ls.ot[a], ls.oh[a]) = (touched, heat);
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn pairs_avx512<const FX: bool>(_: &mut LocalStore, _: usize, _: usize, _: u16, _: &PairParams, _: bool) {
    unreachable!("AVX-512 is only selected on x86_64")
}

/// One touching pair: the impulse, the shift and the compression, to both particles.
#[inline(always)]
fn pair<const FX: bool>(ls: &mut LocalStore, a: usize, b: usize, nm: usize, p: &PairParams) {
    let v = ((ls.vx[a], ls.vy[a]), (ls.vx[b], ls.vy[b]));
    let ids = (ls.id[a], ls.id[b]);
    pair_with::<FX>(ls, (a, b), nm, p, v, || ids);
}

/// [`pair`] with the two particles' velocities `v` and their ids (`ids`, asked for only when
/// the pair sits at one point) given.
#[inline(always)]
fn pair_with<const FX: bool>(
    ls: &mut LocalStore,
    (a, b): (usize, usize),
    nm: usize,
    p: &PairParams,
    ((vxa, vya), (vxb, vyb)): ((f32, f32), (f32, f32)),
    ids: impl Fn() -> (u32, u32),
) {
    let dx = ls.x[b] - ls.x[a];
    let dy = ls.y[b] - ls.y[a];
    let d = (dx * dx + dy * dy).sqrt();
    let rsum = ls.r[a] + ls.r[b];
    let reach = rsum + ls.b[a] + ls.b[b];
    let (nx, ny) = if d > 1e-6 {
        (dx / d, dy / d)
    } else {
        let (ia, ib) = ids();
        fallback_normal(ia, ib)
    };
    let overlap = (rsum - d).max(0.0);
    let [kk, wa, wb, _] = p.pair[ls.mat[a] as usize * nm + ls.mat[b] as usize];
    let vn = (vxb - vxa) * nx + (vyb - vya) * ny;
    let imp = (kk * p.stiffness * (reach - d) - p.damping * vn).max(0.0);
    let shift = kk * p.hard * (overlap - p.soft).max(0.0);
    ls.ofx[a] -= nx * imp * wa;
    ls.ofy[a] -= ny * imp * wa;
    ls.osx[a] -= nx * shift * wa;
    ls.osy[a] -= ny * shift * wa;
    ls.osq[a] += overlap;
    ls.ofx[b] += nx * imp * wb;
    ls.ofy[b] += ny * imp * wb;
    ls.osx[b] += nx * shift * wb;
    ls.osy[b] += ny * shift * wb;
    ls.osq[b] += overlap;
    if FX {
        ls.ot[a] |= 1u64 << ls.mat[b];
        ls.ot[b] |= 1u64 << ls.mat[a];
        let q = heat::flow(p.heat_pair[ls.mat[a] as usize * nm + ls.mat[b] as usize], ls.t[a], ls.t[b], p.heat_scale);
        ls.oh[a] -= q;
        ls.oh[b] += q;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_rng::xorshift32 as xorshift;

    /// The AVX2 and AVX-512 pair tests give the portable one's mask, bit for bit, on random lanes built
    /// to straddle both tests (distances around the reach, cells around the cell), with ties.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn vector_pair_tests_match_the_portable_one() {
        let avx512 = std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw");
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        if !(avx512 || avx2) {
            return;
        }
        let mut next = xorshift(0x1234_5678u32);
        let mut differing = 0;
        let mut set_bits = 0u32;
        for round in 0..20_000 {
            let f = |v: u32| (v % 4096) as f32 / 1024.0;
            let (xa, ya, ra, ba) = (f(next()), f(next()), 0.5, f(next()) / 8.0);
            let xs: Vec<f32> = (0..LANES).map(|_| f(next())).collect();
            // Some lanes exactly at a's position or one reach away along x: ties.
            let ys: Vec<f32> = (0..LANES).map(|k| if k % 5 == 0 { ya } else { f(next()) }).collect();
            let rs = [0.5f32; LANES];
            let bs: Vec<f32> = (0..LANES).map(|_| f(next()) / 8.0).collect();
            let cxys: Vec<u32> = (0..LANES).map(|_| cell_word(next() % 3, next() % 3)).collect();
            let (ca, da, cx, cy) = (next() % 3, next() % 3, 1 + round % 2, 1);
            let test = LaneTest {
                xs: &xs,
                ys: &ys,
                rs: &rs,
                bs: &bs,
                cxys: &cxys,
                a: (xa, ya, ra, ba),
                cell_a: cell_word(ca, da),
                cell: cell_word(cx, cy),
            };
            let portable = lane_mask(&test);
            let ptrs =
                LanePtrs { xs: xs.as_ptr(), ys: ys.as_ptr(), rs: rs.as_ptr(), bs: bs.as_ptr(), cxys: cxys.as_ptr() };
            if avx512 {
                // SAFETY: checked above that the CPU has AVX-512F and BW; every slice holds LANES.
                let wide = unsafe { lane_mask_avx512(&ptrs, 0, test.a, test.cell_a, test.cell) };
                differing += (portable != wide) as u32;
            }
            if avx2 {
                // SAFETY: checked above that the CPU has AVX2; every slice holds LANES, two
                // tests of HALF.
                let wide = unsafe {
                    lane_mask_avx2(&ptrs, 0, test.a, test.cell_a, test.cell)
                        | lane_mask_avx2(&ptrs, HALF, test.a, test.cell_a, test.cell) << HALF
                };
                differing += (portable != wide) as u32;
            }
            set_bits += portable.count_ones();
        }
        assert_eq!(differing, 0);
        // The inputs exercise both outcomes (a mask of all zeros everywhere would prove nothing).
        assert!(set_bits > 10_000 && set_bits < 20_000 * LANES as u32 / 2, "{set_bits} bits set");
    }

    /// The AVX2 and AVX-512 loads (padding and zeroed outputs in whole vectors, before the gathers) leave
    /// what the portable one does wherever the pair steps and the packing read: every input lane
    /// of the cell's particles, the padding lanes after them, zero outputs. Two stores with the
    /// same history of cells of random lengths, their outputs dirtied after every cell as the
    /// pair steps dirty them, so that what a longer cell left behind is there to be cleared.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn vector_loads_match_the_portable_one() {
        let avx512 = std::arch::is_x86_feature_detected!("avx512f");
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        if !(avx512 || avx2) {
            return;
        }
        let mut next = xorshift(0x10ad_5eedu32);
        let m = 400;
        let mut f = |span: f32| (next() % 4096) as f32 / 4096.0 * span;
        let (x, y): (Vec<f32>, Vec<f32>) = (0..m).map(|_| (f(50.0), f(50.0))).unzip();
        let (px, py): (Vec<f32>, Vec<f32>) = x.iter().zip(&y).map(|(&a, &b)| (a - f(1.0), b - f(1.0))).unzip();
        let bias: Vec<f32> = (0..m).map(|_| f(0.3)).collect();
        let temp: Vec<f32> = (0..m).map(|_| f(900.0)).collect();
        let mut next = xorshift(0x0dd_ba11u32);
        let material: Vec<u8> = (0..m).map(|_| (next() % 3) as u8).collect();
        let key: Vec<u32> = (0..m).map(|_| Key::new(next() % 9, next() % 9, false, true).0).collect();
        let id: Vec<u32> = (0..m as u32).map(|k| k * 7 + 1).collect();
        let p = PairParams {
            stiffness: 0.3,
            damping: 0.2,
            soft: 0.1,
            hard: 0.4,
            radius: &[0.5, 0.6, 0.45],
            heat_pair: &[],
            heat_scale: 1.0,
            pair: &[],
            pair_rows: &[],
            materials: 3,
        };
        for (fx, temps) in [(false, true), (true, true), (true, false)] {
            let inp = Inputs {
                x: &x,
                y: &y,
                px: &px,
                py: &py,
                bias: &bias,
                material: &material,
                key: &key,
                id: &id,
                temp: if temps { &temp } else { &[] },
            };
            let (mut portable, mut wide, mut avx) =
                (LocalStore::default(), LocalStore::default(), LocalStore::default());
            for round in 0..300 {
                let n = 1 + (next() % 70) as usize;
                let list: Vec<u32> = (0..n).map(|_| next() % m as u32).collect();
                match fx {
                    true => {
                        portable.load::<true, false>(&list, &inp, &p, false);
                        if avx512 {
                            wide.load::<true, true>(&list, &inp, &p, false);
                        }
                        if avx2 {
                            avx.load::<true, false>(&list, &inp, &p, true);
                        }
                    }
                    false => {
                        portable.load::<false, false>(&list, &inp, &p, false);
                        if avx512 {
                            wide.load::<false, true>(&list, &inp, &p, false);
                        }
                        if avx2 {
                            avx.load::<false, false>(&list, &inp, &p, true);
                        }
                    }
                }
                let padded = n.div_ceil(LANES) * LANES + LANES;
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                // Every lane the pair steps and the packing read, as bits; the velocities and
                // ids only where the pair step reads them from the store (not AVX2's).
                let lanes = |ls: &LocalStore, velocities: bool| {
                    let inputs = [&ls.x, &ls.y, &ls.b, &ls.r];
                    let mut v: Vec<Vec<u32>> = inputs.iter().map(|v| bits(&v[..n])).collect();
                    v.extend([&ls.x, &ls.y, &ls.r, &ls.b].map(|v| bits(&v[n..padded])));
                    v.push(ls.mat[..n].to_vec());
                    v.push(ls.cxy[..padded].to_vec());
                    if velocities {
                        v.extend([bits(&ls.vx[..n]), bits(&ls.vy[..n]), ls.id[..n].to_vec()]);
                    }
                    if fx {
                        v.push(bits(&ls.t[..n]));
                    }
                    v
                };
                let vector = [(avx512, &wide, true), (avx2, &avx, false)];
                let stores =
                    std::iter::once((&portable, true)).chain(vector.iter().filter(|v| v.0).map(|v| (v.1, v.2)));
                for (ls, velocities) in stores {
                    let got = lanes(ls, velocities);
                    let want = lanes(&portable, velocities);
                    assert!(got == want, "round {round}, {n} particles, effects {fx}, temperatures {temps}");
                    let outs = [&ls.ofx, &ls.ofy, &ls.osx, &ls.osy, &ls.osq, &ls.oh];
                    let count = if fx { 6 } else { 5 };
                    assert!(outs[..count].iter().all(|o| o[..n].iter().all(|&v| v.to_bits() == 0)), "round {round}");
                    assert!(!fx || ls.ot[..n].iter().all(|&t| t == 0), "round {round}");
                }
                // What the pair steps leave: outputs written, inputs past the cell untouched.
                for ls in [&mut portable, &mut wide, &mut avx] {
                    for o in [&mut ls.ofx, &mut ls.ofy, &mut ls.osx, &mut ls.osy, &mut ls.osq, &mut ls.oh] {
                        o.iter_mut().for_each(|v| *v = -3.5);
                    }
                    ls.ot.iter_mut().for_each(|t| *t = 0b101);
                }
            }
        }
    }

    /// The AVX2 and AVX-512 pair steps give the scalar one's sums bit for bit, with and without effects,
    /// in cells of one material (constants taken once) and of three (per pair, from rows or
    /// gathered), with particles at the same point (the fallback direction) and the cell tests in
    /// play.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn vector_pair_steps_match_the_scalar_one() {
        let avx512 = std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw");
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        if !(avx512 || avx2) {
            return;
        }
        let mut next = xorshift(0x9e37_79b9u32);
        let nm = 3;
        let pair: Vec<[f32; 4]> =
            (0..nm * nm).map(|k| [1.0 + k as f32 * 0.25, 0.5 + k as f32 * 0.05, 0.7, 0.0]).collect();
        let heat_pair: Vec<[f32; 2]> = (0..nm * nm).map(|k| [0.1 * (k + 1) as f32, 2.0 + k as f32]).collect();
        let p = PairParams {
            stiffness: 0.3,
            damping: 0.2,
            soft: 0.1,
            hard: 0.4,
            radius: &[0.5, 0.6, 0.45],
            heat_pair: &heat_pair,
            heat_scale: 1.0,
            pair: &pair,
            pair_rows: &[],
            materials: nm,
        };
        // The AVX-512 step picks a mixed cell's pair constants from per-material rows when the
        // table has them (up to 16 materials), else gathers them: both against the scalar step.
        let rows = crate::fluid::material_arrays::pair_rows(&pair, &heat_pair, nm);
        assert_eq!(rows.len(), nm);
        let with_rows = PairParams { pair_rows: &rows, ..p };
        let mut pairs_seen = 0;
        for round in 0..400 {
            let n = 1 + (next() % 60) as usize;
            let f = |v: u32, span: f32| (v % 4096) as f32 / 4096.0 * span;
            let mut x: Vec<f32> = (0..n).map(|_| f(next(), 6.0)).collect();
            let mut y: Vec<f32> = (0..n).map(|_| f(next(), 6.0)).collect();
            // A few particles on top of another: the pile-up case.
            for k in (3..n).step_by(7) {
                (x[k], y[k]) = (x[k - 3], y[k - 3]);
            }
            let px: Vec<f32> = x.iter().map(|&v| v - f(next(), 0.5) + 0.25).collect();
            let py: Vec<f32> = y.iter().map(|&v| v - f(next(), 0.5) + 0.25).collect();
            let bias: Vec<f32> = (0..n).map(|_| f(next(), 0.2)).collect();
            let one_material = round % 2 == 0;
            let material: Vec<u8> = (0..n).map(|_| if one_material { 1 } else { (next() % 3) as u8 }).collect();
            let key: Vec<u32> = (0..n).map(|_| Key::new(next() % 2, next() % 2, false, false).0).collect();
            let id: Vec<u32> = (0..n as u32).collect();
            let temp: Vec<f32> = (0..n).map(|_| f(next(), 1000.0)).collect();
            let inp = Inputs {
                x: &x,
                y: &y,
                px: &px,
                py: &py,
                bias: &bias,
                material: &material,
                key: &key,
                id: &id,
                temp: &temp,
            };
            let list: Vec<u32> = (0..n as u32).collect();
            let outputs = |ls: &LocalStore| {
                let f = [&ls.ofx, &ls.ofy, &ls.osx, &ls.osy, &ls.osq, &ls.oh];
                let mut v: Vec<u64> = f.iter().flat_map(|o| o[..n].iter().map(|x| x.to_bits() as u64)).collect();
                v.extend_from_slice(&ls.ot[..n]);
                v
            };
            for (fx, p) in [(false, &p), (true, &p), (false, &with_rows), (true, &with_rows)] {
                // The portable path, then each vector one this CPU has (0 portable, 1 AVX2,
                // 2 AVX-512).
                let mut stores: Vec<(u8, LocalStore)> = Vec::new();
                for isa in [0u8, 1, 2].into_iter().filter(|&i| i == 0 || (i == 1 && avx2) || (i == 2 && avx512)) {
                    let mut ls = LocalStore::default();
                    // Each path loads as `cells` has it load (the AVX2 one leaves the velocities
                    // and ids to its pair step).
                    match (fx, isa) {
                        (true, 2) => ls.load::<true, true>(&list, &inp, p, false),
                        (true, i) => ls.load::<true, false>(&list, &inp, p, i == 1),
                        (false, 2) => ls.load::<false, true>(&list, &inp, p, false),
                        (false, i) => ls.load::<false, false>(&list, &inp, p, i == 1),
                    }
                    let at = (1, 1);
                    match (fx, isa) {
                        (true, 2) => cell_pairs::<true, true>(&mut ls, &list, &inp, at, p, false),
                        (true, i) => cell_pairs::<true, false>(&mut ls, &list, &inp, at, p, i == 1),
                        (false, 2) => cell_pairs::<false, true>(&mut ls, &list, &inp, at, p, false),
                        (false, i) => cell_pairs::<false, false>(&mut ls, &list, &inp, at, p, i == 1),
                    }
                    stores.push((isa, ls));
                }
                let rows = !p.pair_rows.is_empty();
                let scalar = &stores[0].1;
                for (isa, ls) in &stores[1..] {
                    assert_eq!(outputs(scalar), outputs(ls), "round {round}, effects {fx}, rows {rows}, isa {isa}");
                }
                assert!(stores.len() > 1, "a vector path ran");
                pairs_seen += scalar.osq[..n].iter().filter(|&&q| q > 0.0).count();
            }
        }
        // Most rounds have touching pairs (all-zero sums would compare equal and prove nothing).
        assert!(pairs_seen > 8000, "{pairs_seen} particles with contacts");
    }

    /// The AVX-512 and AVX2 record packings give [`EntryOut::pack`]'s records, bit for bit, for every
    /// length of a cell list up to past three vectors of records, with values that round, that
    /// saturate (beyond ±65504), infinities and NaN; and it writes no record past the list's.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn vector_record_packings_match_the_scalar_one() {
        let f16c = std::arch::is_x86_feature_detected!("f16c") && std::arch::is_x86_feature_detected!("avx");
        let avx512 =
            f16c && std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw");
        let avx2 = f16c && std::arch::is_x86_feature_detected!("avx2");
        if !(avx512 || avx2) {
            return;
        }
        let mut next = xorshift(0x0bad_f00du32);
        let specials = [f32::NAN, f32::INFINITY, -f32::INFINITY, 65504.0, 65520.0, -1e9, 1e-8, -0.0];
        for n in 0..70usize {
            let mut ls = LocalStore::default();
            ls.size(n.div_ceil(LANES) * LANES + LANES, Sizing::Length);
            for f in [&mut ls.ofx, &mut ls.ofy, &mut ls.osx, &mut ls.osy, &mut ls.osq] {
                for v in f.iter_mut() {
                    let r = next();
                    *v = if r.is_multiple_of(9) {
                        specials[(r / 9) as usize % specials.len()]
                    } else {
                        (r as i32) as f32 / 3e4
                    };
                }
            }
            let want: Vec<EntryOut> = (0..n)
                .map(|k| EntryOut::pack::<false>([ls.ofx[k], ls.ofy[k], ls.osx[k], ls.osy[k], ls.osq[k]]))
                .collect();
            for (isa, present) in [("AVX-512", avx512), ("AVX2", avx2)] {
                if !present {
                    continue;
                }
                // One record more than the list, which the packing must leave alone.
                let sentinel = EntryOut { fx: crate::fluid::half::Half(0x1234), ..Default::default() };
                let mut got = vec![sentinel; n + 1];
                // SAFETY: checked above that the CPU has what each path needs; the outputs are
                // padded.
                unsafe {
                    if isa == "AVX2" {
                        pack_avx2(&ls, &mut got[..n]);
                    } else {
                        pack_avx512(&ls, &mut got[..n]);
                    }
                }
                let bits = |v: &[EntryOut]| {
                    v.iter().map(|e| [e.fx.0, e.fy.0, e.sx.0, e.sy.0, e.squeeze.0]).collect::<Vec<_>>()
                };
                assert_eq!(bits(&got[..n]), bits(&want), "{isa}: {n} records");
                assert_eq!(got[n], sentinel, "{isa}: {n} records: the next one was written");
            }
        }
    }

    /// Sharing the largest capacity among workers must be a fixed point: a store given another's
    /// capacity gets exactly that, not a doubling of its own (which would then be shared back).
    #[test]
    fn sharing_a_capacity_does_not_ratchet_it_up() {
        let (mut a, mut b) = (LocalStore::default(), LocalStore::default());
        a.reserve(1000);
        b.reserve(600);
        for _ in 0..10 {
            let most = a.capacity().max(b.capacity());
            a.reserve(most);
            b.reserve(most);
        }
        assert_eq!((a.capacity(), b.capacity()), (1000, 1000));
    }
}
