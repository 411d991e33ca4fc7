//! Incremental field updates equal full recomputes, bit for bit, on random edit sequences; and
//! the algorithms that cannot update locally say so.

use caldera::field::{Algorithm, FieldEngine, FieldError, FieldSettings};
use caldera::terrain::{Rect, WallMap, cave, material};
use proptest::prelude::*;

/// One edit: a disc or a rectangle, painting (with a material) or erasing.
#[derive(Clone, Debug)]
enum Edit {
    Disc { x: f32, y: f32, r: f32, value: u8 },
    Rect { x: usize, y: usize, w: usize, h: usize, value: u8 },
}

fn apply(wall: &mut WallMap, e: &Edit) -> Rect {
    match *e {
        Edit::Disc { x, y, r, value } => wall.paint_disc(x, y, r, value).unwrap(),
        Edit::Rect { x, y, w, h, value } => wall.fill_rect(Rect::new(x, y, x + w, y + h), value),
    }
}

fn arb_edit(size: usize) -> impl Strategy<Value = Edit> {
    let s = size as f32;
    let value = prop_oneof![Just(material::FREE), Just(material::ROCK), Just(material::ICE)];
    prop_oneof![
        (0.0..s, 0.0..s, 0.0f32..12.0, value.clone()).prop_map(|(x, y, r, value)| Edit::Disc { x, y, r, value }),
        (0..size, 0..size, 1usize..20, 1usize..20, value).prop_map(|(x, y, w, h, value)| Edit::Rect {
            x,
            y,
            w,
            h,
            value
        }),
    ]
}

const INCREMENTAL: [Algorithm; 7] = [
    Algorithm::Manhattan,
    Algorithm::Chamfer34,
    Algorithm::Chamfer5711,
    Algorithm::Chamfer7x7,
    Algorithm::Euclid3x3,
    Algorithm::DeadReckoning,
    Algorithm::Exact,
];

fn check_sequence(size: usize, seed: u32, band: f32, edits: &[Edit]) {
    for algo in INCREMENTAL {
        let settings = FieldSettings::new(algo, Some(band)).unwrap();
        let mut wall = cave::cave(size, seed).unwrap();
        let mut engine = FieldEngine::new(settings).unwrap();
        let mut field = engine.compute(&wall);
        for (k, e) in edits.iter().enumerate() {
            let dirty = apply(&mut wall, e);
            let touched = engine.update_region(&wall, dirty, &mut field).unwrap();
            let reference = FieldEngine::new(settings).unwrap().compute(&wall);
            let bad = field.values().iter().zip(reference.values()).position(|(a, b)| a.to_bits() != b.to_bits());
            if let Some(i) = bad {
                panic!(
                    "{algo} band {band}: edit {k} {e:?} (dirty {dirty}, touched {touched}): pixel {},{} is {} but a full compute gives {}",
                    i % size,
                    i / size,
                    field.values()[i],
                    reference.values()[i]
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn incremental_equals_full_on_random_edits(
        seed in 0u32..1000,
        band in prop_oneof![Just(1.5f32), Just(4.0), Just(16.0), Just(30.0)],
        edits in prop::collection::vec(arb_edit(96), 1..8),
    ) {
        check_sequence(96, seed, band, &edits);
    }
}

#[test]
fn a_brush_stroke_touches_only_its_neighbourhood() {
    let mut wall = cave::cave(256, 1).unwrap();
    let settings = FieldSettings::collision();
    let mut engine = FieldEngine::new(settings).unwrap();
    let mut field = engine.compute(&wall);
    let before = field.clone();
    let dirty = wall.paint_disc(128.0, 128.0, 16.0, material::FREE).unwrap();
    let touched = engine.update_region(&wall, dirty, &mut field).unwrap();
    // 16 px brush, band 16: the reach is band + 0.5 rounded up, plus one.
    assert!(touched.width() <= dirty.width() + 2 * 18 && touched.height() <= dirty.height() + 2 * 18, "{touched}");
    for y in 0..256 {
        for x in 0..256 {
            if !touched.contains(x, y) {
                assert_eq!(
                    field.at(x, y).to_bits(),
                    before.at(x, y).to_bits(),
                    "pixel {x},{y} outside {touched} changed"
                );
            }
        }
    }
}

#[test]
fn jump_flooding_refuses_incremental_updates_and_says_why() {
    let mut wall = cave::cave(64, 1).unwrap();
    for algo in [Algorithm::Jfa, Algorithm::JfaPlus1, Algorithm::OnePlusJfa] {
        let mut engine = FieldEngine::new(FieldSettings::new(algo, Some(8.0)).unwrap()).unwrap();
        let mut field = engine.compute(&wall);
        let dirty = wall.paint_disc(30.0, 30.0, 4.0, material::ROCK).unwrap();
        let err = engine.update_region(&wall, dirty, &mut field).unwrap_err();
        assert!(matches!(err, FieldError::NoIncremental(_)));
        assert!(err.to_string().contains("N/2"), "{err}");
    }
}

#[test]
fn incremental_needs_a_band_and_a_base() {
    let mut wall = cave::cave(64, 2).unwrap();
    let mut unbanded = FieldEngine::new(FieldSettings::full(Algorithm::Exact)).unwrap();
    let mut field = unbanded.compute(&wall);
    let dirty = wall.paint_disc(10.0, 10.0, 3.0, material::FREE).unwrap();
    assert!(matches!(unbanded.update_region(&wall, dirty, &mut field), Err(FieldError::IncrementalNeedsBand)));
    let mut fresh = FieldEngine::new(FieldSettings::collision()).unwrap();
    assert!(matches!(fresh.update_region(&wall, dirty, &mut field), Err(FieldError::NoBase { .. })));
}
