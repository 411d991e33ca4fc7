//! Distance fields: every algorithm against analytic shapes and the brute-force reference, the
//! sign rule, edge cases, reading (sample, gradient, picture) and files (PFM).

use caldera::field::{Algorithm, DistanceField, FieldEngine, FieldSettings, JfaRun, compute};
use caldera::terrain::WallMap;
use glam::Vec2;
use proptest::prelude::*;

use crate::common::{brute_force, map_where};

fn full(wall: &WallMap, algo: Algorithm) -> DistanceField {
    compute(wall, FieldSettings::full(algo)).unwrap()
}

/// The tolerance for `exact` against the f64 reference: f32 rounding of values up to a few
/// hundred px is below 1e-4.
const EXACT_TOL: f64 = 1e-4;

/// The full exact field computed with the lower envelope on every row must give the row
/// search's bits (the two are the same function; the search is the fast path).
fn assert_linear_same_bits(wall: &WallMap, f: &DistanceField) {
    let mut lin = DistanceField::filled(0, 0, 0.0, 0.0);
    FieldEngine::new(FieldSettings::full(Algorithm::Exact)).unwrap().compute_exact_linear_into(wall, &mut lin);
    assert_eq!((lin.width(), lin.height(), lin.saturation()), (f.width(), f.height(), f.saturation()));
    for (i, (&a, &b)) in lin.values().iter().zip(f.values()).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "pixel {} {}: linear {a}, search {b}", i % wall.width(), i / wall.width());
    }
}

fn assert_exact(wall: &WallMap, f: &DistanceField) {
    let r = brute_force(wall, f.saturation() as f64);
    for (i, (&a, &b)) in f.values().iter().zip(&r).enumerate() {
        assert!(
            (a as f64 - b).abs() <= EXACT_TOL,
            "pixel {} {}: got {a}, reference {b}",
            i % wall.width(),
            i / wall.width()
        );
    }
}

/// The relative-error bounds of each approximation on the distance d = |value| + 0.5, as
/// (lowest, highest) ratio to the exact distance.
/// - Chamfer: the masks' own extreme ratios over all directions (computed from the weights;
///   Borgefors' published bounds are looser or equal: 3-4 8.1 %, 5-7-11 2.0 %, 7×7 1.4 %).
/// - Dead reckoning and jump flooding return the distance to a real pixel of the other class, so
///   they are never short; how long they can be has no closed form. Their upper bounds are
///   empirical: the worst ratio over 3,000 random blob maps up to 64² was 1.080 (dead
///   reckoning), 1.357 (jfa), 1.263 (jfa+1) and 1.123 (1+jfa) — where two objects' wavefronts
///   meet far from both — and the bounds below add a margin. The maps of these tests come from a
///   fixed seed, so they are checks of that statement, not a lottery.
fn ratio_bounds(algo: Algorithm) -> (f64, f64) {
    let eps = 1e-5;
    match algo {
        Algorithm::Manhattan => (1.0 - eps, std::f64::consts::SQRT_2 + eps),
        Algorithm::Chamfer34 => (0.942_809 - eps, 1.054_093 + eps),
        Algorithm::Chamfer5711 => (0.983_869 - eps, 1.019_804 + eps),
        Algorithm::Chamfer7x7 => (0.993_838 - eps, 1.013_794 + eps),
        Algorithm::Euclid3x3 => (1.0 - eps, 1.082_393 + eps),
        Algorithm::DeadReckoning => (1.0 - eps, 1.10),
        Algorithm::Jfa => (1.0 - eps, 1.40),
        Algorithm::JfaPlus1 => (1.0 - eps, 1.30),
        Algorithm::OnePlusJfa => (1.0 - eps, 1.15),
        Algorithm::Exact => (1.0 - eps, 1.0 + eps),
    }
}

fn assert_within_bounds(wall: &WallMap, algo: Algorithm) {
    let f = full(wall, algo);
    let ex = full(wall, Algorithm::Exact);
    for (i, (&a, &e)) in f.values().iter().zip(ex.values()).enumerate() {
        let (x, y) = (i % wall.width(), i / wall.width());
        assert_eq!(a > 0.0, wall.get(x, y) != 0, "{algo}: sign at {x},{y}");
        assert!(a.abs() >= 0.5, "{algo}: |value| < 0.5 at {x},{y}");
        if e.abs() >= f.saturation() || a.abs() >= f.saturation() {
            assert_eq!(a.abs(), e.abs(), "{algo}: saturation differs at {x},{y}");
            continue;
        }
        let (da, de) = (a.abs() as f64 + 0.5, e.abs() as f64 + 0.5);
        let (lo, hi) = ratio_bounds(algo);
        let r = da / de;
        assert!(r >= lo && r <= hi, "{algo}: ratio {r} outside [{lo}, {hi}] at {x},{y} (got {da}, exact {de})");
    }
}

#[test]
fn single_wall_pixel_gives_euclidean_distances() {
    let wall = map_where(9, 7, |x, y| x == 4 && y == 3);
    let f = full(&wall, Algorithm::Exact);
    assert_eq!(f.at(4, 3), 0.5);
    for y in 0..7 {
        for x in 0..9 {
            if (x, y) != (4, 3) {
                let d = ((x as f32 - 4.0).powi(2) + (y as f32 - 3.0).powi(2)).sqrt();
                assert!((f.at(x, y) - (0.5 - d)).abs() < 1e-5, "{x},{y}");
            }
        }
    }
    assert_exact(&wall, &f);
}

#[test]
fn analytic_shapes_match_the_reference() {
    let shapes: Vec<(&str, WallMap)> = vec![
        ("line", map_where(20, 12, |_, y| y == 5)),
        ("disc", map_where(31, 31, |x, y| (x as f32 - 15.0).powi(2) + (y as f32 - 15.0).powi(2) <= 64.0)),
        ("square", map_where(24, 24, |x, y| (6..18).contains(&x) && (6..18).contains(&y))),
        ("thin wall", map_where(25, 9, |x, _| x == 12)),
        ("checkerboard", map_where(16, 16, |x, y| (x + y) % 2 == 0)),
        ("non-square", map_where(37, 5, |x, y| x * 3 + y * 7 < 40)),
    ];
    for (name, wall) in &shapes {
        let f = full(wall, Algorithm::Exact);
        assert_exact(wall, &f);
        for algo in Algorithm::ALL {
            assert_within_bounds(wall, algo);
            let _ = name;
        }
    }
}

#[test]
fn checkerboard_is_half_a_pixel_everywhere_for_every_algorithm() {
    let wall = map_where(16, 16, |x, y| (x + y) % 2 == 0);
    for algo in Algorithm::ALL {
        let f = full(&wall, algo);
        for (i, &v) in f.values().iter().enumerate() {
            let expect = if wall.cells()[i] != 0 { 0.5 } else { -0.5 };
            assert_eq!(v, expect, "{algo} pixel {i}");
        }
    }
}

#[test]
fn thin_wall_axial_distances_are_exact_for_every_algorithm() {
    // Along an axis every chamfer mask is exact: the free pixel k columns from a 1-px wall is at k.
    let wall = map_where(25, 9, |x, _| x == 12);
    for algo in Algorithm::ALL {
        let f = full(&wall, algo);
        for x in 0..25usize {
            let k = x.abs_diff(12) as f32;
            let expect = if k == 0.0 { 0.5 } else { 0.5 - k };
            assert!((f.at(x, 4) - expect).abs() < 1e-5, "{algo} x={x}: {} vs {expect}", f.at(x, 4));
        }
    }
}

#[test]
fn all_wall_and_no_wall_saturate_without_nan() {
    for wall_value in [0u8, 1u8] {
        let wall = WallMap::from_cells(13, 6, vec![wall_value; 78]).unwrap();
        for algo in Algorithm::ALL {
            for band in [None, Some(5.0)] {
                let f = compute(&wall, FieldSettings::new(algo, band).unwrap()).unwrap();
                let sat = band.unwrap_or(19.0);
                assert_eq!(f.saturation(), sat);
                let expect = if wall_value != 0 { sat } else { -sat };
                assert!(f.values().iter().all(|&v| v == expect), "{algo} {band:?}");
            }
        }
    }
}

#[test]
fn one_by_one_maps() {
    for v in [0u8, 1] {
        let wall = WallMap::from_cells(1, 1, vec![v]).unwrap();
        for algo in Algorithm::ALL {
            let f = full(&wall, algo);
            assert_eq!(f.values().len(), 1);
            assert!(f.at(0, 0).is_finite());
            assert_eq!(f.at(0, 0) > 0.0, v != 0);
        }
    }
}

#[test]
fn band_clamps_values() {
    let wall = map_where(64, 64, |x, _| x < 2);
    let f = compute(&wall, FieldSettings::new(Algorithm::Exact, Some(10.0)).unwrap()).unwrap();
    assert_eq!(f.at(63, 10), -10.0);
    assert_eq!(f.at(5, 10), -3.5);
    assert!(FieldSettings::new(Algorithm::Exact, Some(0.0)).is_err());
    assert!(FieldSettings::new(Algorithm::Exact, Some(f32::NAN)).is_err());
    assert!(FieldSettings::new(Algorithm::Exact, Some(-3.0)).is_err());
}

#[test]
fn banded_exact_equals_clamped_envelope() {
    // The windowed search (band) and the full field (no band) agree bit for bit inside
    // the band, and both clamp the same outside it.
    let wall = caldera::terrain::cave::cave(128, 3).unwrap();
    for band in [1.0f32, 2.5, 7.0, 16.0, 40.0] {
        let banded = compute(&wall, FieldSettings::new(Algorithm::Exact, Some(band)).unwrap()).unwrap();
        let unbanded = full(&wall, Algorithm::Exact);
        for (i, (&a, &b)) in banded.values().iter().zip(unbanded.values()).enumerate() {
            let clamped = b.clamp(-band, band);
            assert_eq!(a.to_bits(), clamped.to_bits(), "band {band} pixel {i}: {a} vs {clamped}");
        }
    }
}

#[test]
fn large_4096_square_map_works_for_every_algorithm() {
    // A disc of rock in a 4096² map: every algorithm finishes, keeps the sign, and (exact) gives
    // the analytic distance at a few far pixels.
    let n = 4096;
    let wall = map_where(n, n, |x, y| (x as f32 - 2048.0).powi(2) + (y as f32 - 2048.0).powi(2) < 100.0 * 100.0);
    for algo in Algorithm::ALL {
        let f = full(&wall, algo);
        assert!(f.values().iter().all(|v| v.is_finite()), "{algo}");
        for &(x, y) in &[(0usize, 0usize), (2048, 2048), (4095, 17), (2048, 1000)] {
            assert_eq!(f.at(x, y) > 0.0, wall.get(x, y) != 0, "{algo} sign at {x},{y}");
        }
        if algo == Algorithm::Exact {
            // Pixel (2048, 1000): nearest rock pixel is (2048, 1949) (the disc's top row).
            assert_eq!(f.at(2048, 1000), 0.5 - 949.0);
        }
    }
}

#[test]
fn jfa_in_slices_equals_jfa_at_once() {
    let wall = caldera::terrain::cave::cave(256, 5).unwrap();
    for algo in [Algorithm::Jfa, Algorithm::JfaPlus1, Algorithm::OnePlusJfa] {
        let whole = full(&wall, algo);
        let mut run = JfaRun::new(&wall, algo, None);
        let total = run.passes();
        assert_eq!(total, if algo == Algorithm::Jfa { 8 } else { 9 });
        assert!(!run.run(4), "4 of {total} passes is not done");
        assert_eq!(run.passes_done(), 4);
        assert!(run.run(4) == (total == 8));
        run.run(usize::MAX);
        assert!(run.finish().values() == whole.values(), "{algo}: sliced run differs");
    }
}

#[test]
fn jfa_does_not_depend_on_thread_count() {
    let wall = caldera::terrain::cave::cave(256, 9).unwrap();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| full(&wall, Algorithm::Jfa));
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| full(&wall, Algorithm::Jfa));
    assert_eq!(one, two);
}

#[test]
fn sample_is_bilinear_between_pixel_centres() {
    let wall = map_where(8, 8, |x, _| x >= 4);
    let f = full(&wall, Algorithm::Exact);
    // At pixel centres the sample is the stored value.
    assert_eq!(f.sample(Vec2::new(4.5, 3.5)), f.at(4, 3));
    // Halfway between the two border pixels (the wall edge at x = 4) the field is 0.
    assert!(f.sample(Vec2::new(4.0, 3.5)).abs() < 1e-6);
    // A quarter of the way: a quarter of the difference.
    let q = f.sample(Vec2::new(3.75, 3.5));
    assert!((q - (f.at(3, 3) + 0.25 * (f.at(4, 3) - f.at(3, 3)))).abs() < 1e-6);
    // Outside the map the border extends; NaN does not panic.
    assert_eq!(f.sample(Vec2::new(-10.0, 3.5)), f.at(0, 3));
    assert!(f.sample(Vec2::new(f32::NAN, f32::NAN)).is_finite());
}

#[test]
fn gradient_points_into_the_wall() {
    let wall = map_where(32, 32, |x, y| x + y > 40);
    let f = full(&wall, Algorithm::Exact);
    let n = f.normal(Vec2::new(18.0, 18.0)).unwrap();
    let expect = Vec2::new(1.0, 1.0).normalize();
    assert!(n.dot(expect) > 0.99, "{n:?}");
    // On a saturated flat region there is no normal rather than a NaN one.
    let flat = compute(&WallMap::new(8, 8).unwrap(), FieldSettings::full(Algorithm::Exact)).unwrap();
    assert_eq!(flat.normal(Vec2::new(4.0, 4.0)), None);
}

#[test]
fn picture_is_128_on_the_border_and_brighter_inside() {
    let wall = map_where(40, 4, |x, _| x >= 20);
    let f = full(&wall, Algorithm::Exact);
    let pic = f.picture();
    // ±0.5 px next to the border: 128 ± 4.
    assert_eq!(pic[20], 132);
    assert_eq!(pic[19], 124);
    assert!(pic[39] > pic[25] && pic[0] < pic[15]);
    assert_eq!(pic[39], 255, "19.5 px inside is past the white end");
}

#[test]
fn pfm_round_trip_is_bit_exact_and_bottom_up() {
    let wall = map_where(7, 3, |x, y| x == y);
    let f = full(&wall, Algorithm::Exact);
    let bytes = f.encode_pfm();
    assert!(bytes.starts_with(b"Pf\n7 3\n-1.0\n"));
    // The first sample in the file is the bottom-left pixel.
    let first = f32::from_le_bytes(bytes[12..16].try_into().unwrap());
    assert_eq!(first, f.at(0, 2));
    let back = DistanceField::decode_pfm(&bytes).unwrap();
    assert_eq!(back.values(), f.values());
    assert!(DistanceField::decode_pfm(b"P6\n1 1\n255\n").is_err());
    assert!(DistanceField::decode_pfm(b"Pf\n2 2\n-1.0\n\0\0").is_err());
}

#[test]
fn engine_reuses_buffers_across_sizes() {
    let mut e = FieldEngine::new(FieldSettings::full(Algorithm::Chamfer5711)).unwrap();
    let a = map_where(30, 20, |x, y| (x * y) % 7 == 0);
    let b = map_where(11, 40, |x, y| (x + 2 * y) % 5 == 0);
    let fa = e.compute(&a);
    let fb = e.compute(&b);
    assert_eq!(fa, full(&a, Algorithm::Chamfer5711));
    assert_eq!(fb, full(&b, Algorithm::Chamfer5711));
}

fn arb_map(max: usize) -> impl Strategy<Value = WallMap> {
    (1..=max, 1..=max, 0.05f64..0.7, any::<u64>()).prop_map(|(w, h, density, seed)| {
        let mut s = seed | 1;
        map_where(w, h, |_, _| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 10_000) as f64 / 10_000.0 < density
        })
    })
}

/// Random blobs: the shapes where propagation errors show (rather than salt-and-pepper noise).
fn arb_blobs(max: usize) -> impl Strategy<Value = WallMap> {
    (8..=max, 8..=max, prop::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.5f32..6.0), 1..6)).prop_map(
        |(w, h, discs)| {
            map_where(w, h, |x, y| {
                discs.iter().any(|&(u, v, r)| {
                    let (cx, cy) = (u * w as f32, v * h as f32);
                    (x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2) <= r * r
                })
            })
        },
    )
}

/// Wide maps of blobs, walls in free space or free caves in rock: rows of whole 32-pixel chunks,
/// of one class and of both, for the exact field's vectorised row search.
fn arb_wide_blobs() -> impl Strategy<Value = WallMap> {
    (33usize..=100, 4usize..=24, any::<bool>(), prop::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.5f32..12.0), 1..6))
        .prop_map(|(w, h, invert, discs)| {
            map_where(w, h, |x, y| {
                let inside = discs.iter().any(|&(u, v, r)| {
                    let (cx, cy) = (u * w as f32, v * h as f32);
                    (x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2) <= r * r
                });
                inside != invert
            })
        })
}

/// Fixed-seed cases for the empirical bounds (see `ratio_bounds`).
fn fixed(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261212),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn exact_equals_brute_force(wall in arb_map(24)) {
        let f = full(&wall, Algorithm::Exact);
        assert_exact(&wall, &f);
        assert_linear_same_bits(&wall, &f);
        for band in [1.5f32, 4.0] {
            let f = compute(&wall, FieldSettings::new(Algorithm::Exact, Some(band)).unwrap()).unwrap();
            assert_exact(&wall, &f);
        }
    }

    #[test]
    fn exact_equals_brute_force_on_wide_maps(wall in arb_wide_blobs()) {
        let f = full(&wall, Algorithm::Exact);
        assert_exact(&wall, &f);
        assert_linear_same_bits(&wall, &f);
        let f = compute(&wall, FieldSettings::new(Algorithm::Exact, Some(4.0)).unwrap()).unwrap();
        assert_exact(&wall, &f);
    }

}

proptest! {
    #![proptest_config(fixed(96))]

    #[test]
    fn approximations_stay_within_their_bounds(wall in arb_map(28)) {
        for algo in Algorithm::ALL {
            assert_within_bounds(&wall, algo);
        }
    }

    #[test]
    fn approximations_stay_within_their_bounds_on_blobs(wall in arb_blobs(64)) {
        for algo in Algorithm::ALL {
            assert_within_bounds(&wall, algo);
        }
    }
}

/// The chamfer distance of a displacement in free space, by Dijkstra over the mask's steps (the
/// definition, independent of any sweep order): `table[(dy + n) * (2n + 1) + dx + n]`.
fn chamfer_table(steps: &[(i32, i32, u32)], n: i32) -> Vec<u32> {
    let side = (2 * n + 1) as usize;
    let mut dist = vec![u32::MAX; side * side];
    let idx = |x: i32, y: i32| ((y + n) as usize) * side + (x + n) as usize;
    let mut heap = std::collections::BinaryHeap::new();
    dist[idx(0, 0)] = 0;
    heap.push(std::cmp::Reverse((0u32, 0i32, 0i32)));
    while let Some(std::cmp::Reverse((d, x, y))) = heap.pop() {
        if d > dist[idx(x, y)] {
            continue;
        }
        for &(sx, sy, w) in steps {
            for (mx, my) in [(sx, sy), (-sx, sy), (sx, -sy), (-sx, -sy), (sy, sx), (-sy, sx), (sy, -sx), (-sy, -sx)] {
                let (nx, ny) = (x + mx, y + my);
                if nx.abs() <= n && ny.abs() <= n && d + w < dist[idx(nx, ny)] {
                    dist[idx(nx, ny)] = d + w;
                    heap.push(std::cmp::Reverse((d + w, nx, ny)));
                }
            }
        }
    }
    dist
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every integer chamfer algorithm gives exactly min over other-class pixels q of the chamfer
    /// distance from p to q (Dijkstra), whatever order its passes run in.
    #[test]
    fn integer_chamfers_equal_the_chamfer_metric(wall in arb_map(20)) {
        type Steps = &'static [(i32, i32, u32)];
        let cases: [(Algorithm, u32, Steps); 4] = [
            (Algorithm::Manhattan, 1, &[(1, 0, 1)]),
            (Algorithm::Chamfer34, 3, &[(1, 0, 3), (1, 1, 4)]),
            (Algorithm::Chamfer5711, 5, &[(1, 0, 5), (1, 1, 7), (2, 1, 11)]),
            (Algorithm::Chamfer7x7, 12, &[(1, 0, 12), (1, 1, 17), (2, 1, 27), (3, 1, 38), (3, 2, 43)]),
        ];
        let n = 24;
        let side = (2 * n + 1) as usize;
        for (algo, scale, steps) in cases {
            let table = chamfer_table(steps, n);
            let f = full(&wall, algo);
            let (w, h) = (wall.width(), wall.height());
            for y in 0..h {
                for x in 0..w {
                    let c = wall.get(x, y) != 0;
                    let mut best = u32::MAX;
                    for qy in 0..h {
                        for qx in 0..w {
                            if (wall.get(qx, qy) != 0) != c {
                                let (dx, dy) = (qx as i32 - x as i32, qy as i32 - y as i32);
                                best = best.min(table[((dy + n) as usize) * side + (dx + n) as usize]);
                            }
                        }
                    }
                    let expect = if best == u32::MAX {
                        f.saturation()
                    } else {
                        (best as f32 * (1.0 / scale as f32) - 0.5).min(f.saturation())
                    };
                    let expect = if c { expect } else { -expect };
                    prop_assert_eq!(f.at(x, y), expect, "{} at {},{}", algo, x, y);
                }
            }
        }
    }
}

#[test]
fn exact_rows_beyond_the_search_reach_use_the_envelope() {
    // A 600-px-wide strip with rock only at its left end: pixels more than 255 px away are
    // answered by the lower envelope (Meijster's) instead, the rest by the row search.
    let wall = map_where(600, 3, |x, _| x == 0);
    assert_exact(&wall, &full(&wall, Algorithm::Exact));
    let wall = map_where(3, 600, |_, y| y == 599);
    assert_exact(&wall, &full(&wall, Algorithm::Exact));
}
