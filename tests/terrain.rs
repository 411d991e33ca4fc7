//! The wall bitmap: edits, dirty rectangles, PNG round trips.

use caldera::terrain::{Rect, WallMap, cave, material};

use crate::common::{map_from, temp_dir};

#[test]
fn extent_of_bounds_every_pixel_of_a_material() {
    let mut m = WallMap::new(12, 9).unwrap();
    assert!(m.extent_of(material::ICE).is_empty(), "no ice yet");
    m.fill_rect(Rect::new(0, 0, 12, 1), material::ROCK);
    m.fill_rect(Rect::new(3, 2, 5, 4), material::ICE);
    m.set(9, 6, material::ICE);
    // One pixel in the last column and row: the extent reaches the map's edge.
    m.set(11, 8, material::ICE);
    assert_eq!(m.extent_of(material::ICE), Rect::new(3, 2, 12, 9));
    assert_eq!(m.extent_of(material::ROCK), Rect::new(0, 0, 12, 1));
    m.fill_rect(Rect::new(9, 6, 12, 9), material::FREE);
    assert_eq!(m.extent_of(material::ICE), Rect::new(3, 2, 5, 4));
}

#[test]
fn fill_rect_reports_only_changed_cells() {
    let mut m = WallMap::new(10, 8).unwrap();
    let d = m.fill_rect(Rect::new(2, 3, 6, 5), material::ROCK);
    assert_eq!(d, Rect::new(2, 3, 6, 5));
    assert_eq!(m.wall_count(), 8);
    // Repainting the same cells changes nothing.
    assert!(m.fill_rect(Rect::new(2, 3, 6, 5), material::ROCK).is_empty());
    // A rectangle sticking out of the map is clipped.
    let d = m.fill_rect(Rect::new(8, 6, 20, 20), material::ICE);
    assert_eq!(d, Rect::new(8, 6, 10, 8));
    assert_eq!(m.get(9, 7), material::ICE);
    // Erasing part of the first block reports that part only.
    let d = m.fill_rect(Rect::new(0, 0, 4, 10), material::FREE);
    assert_eq!(d, Rect::new(2, 3, 4, 5));
}

#[test]
fn disc_covers_cell_centres_within_radius() {
    let mut m = WallMap::new(21, 21).unwrap();
    let d = m.paint_disc(10.5, 10.5, 3.0, material::ROCK).unwrap();
    for y in 0..21 {
        for x in 0..21 {
            let r2 = (x as f32 + 0.5 - 10.5).powi(2) + (y as f32 + 0.5 - 10.5).powi(2);
            assert_eq!(m.get(x, y) != 0, r2 <= 9.0, "cell {x},{y}");
        }
    }
    assert_eq!(d, Rect::new(7, 7, 14, 14));
    // Erasing with a smaller disc reports a smaller rectangle.
    let e = m.paint_disc(10.5, 10.5, 1.0, material::FREE).unwrap();
    assert_eq!(e, Rect::new(9, 9, 12, 12));
    // A disc fully outside changes nothing; one at the edge is clipped.
    assert!(m.paint_disc(-50.0, -50.0, 3.0, 1).unwrap().is_empty());
    let c = m.paint_disc(0.0, 0.0, 2.0, 1).unwrap();
    assert_eq!(c, Rect::new(0, 0, 2, 2));
}

#[test]
fn disc_refuses_non_finite_and_negative_input() {
    let mut m = WallMap::new(8, 8).unwrap();
    assert!(m.paint_disc(f32::NAN, 1.0, 1.0, 1).is_err());
    assert!(m.paint_disc(1.0, f32::INFINITY, 1.0, 1).is_err());
    assert!(m.paint_disc(1.0, 1.0, -1.0, 1).is_err());
    assert!(m.paint_disc(1.0, 1.0, f32::NAN, 1).is_err());
    assert_eq!(m.wall_count(), 0, "a refused edit changes nothing");
}

#[test]
fn sizes_are_validated() {
    assert!(WallMap::new(0, 5).is_err());
    assert!(WallMap::new(5, 0).is_err());
    assert!(WallMap::new(caldera::terrain::MAX_SIDE + 1, 1).is_err());
    assert!(WallMap::new(1, 1).is_ok());
    assert!(WallMap::from_cells(2, 2, vec![0; 3]).is_err());
}

#[test]
fn png_round_trip_keeps_materials() {
    let dir = temp_dir("png-round-trip");
    let mut m = map_from(&["#..#", "....", ".##."]);
    m.set(3, 0, material::ICE);
    m.set(1, 2, material::SOFT);
    m.set(2, 2, material::METAL);
    let p = dir.join("w.png");
    m.save_png(&p).unwrap();
    let back = WallMap::load_png(&p).unwrap();
    assert_eq!(back, m);
}

#[test]
fn png_of_any_colour_type_thresholds_grey_at_128() {
    // RGB: a pixel is wall where its luma is >= 128.
    let (w, h) = (4usize, 1usize);
    let rgb: Vec<u8> = vec![255, 255, 255, 0, 0, 0, 128, 128, 128, 127, 127, 127];
    let mut bytes = Vec::new();
    {
        let mut e = png::Encoder::new(&mut bytes, w as u32, h as u32);
        e.set_color(png::ColorType::Rgb);
        e.set_depth(png::BitDepth::Eight);
        e.write_header().unwrap().write_image_data(&rgb).unwrap();
    }
    let m = WallMap::decode_png(&bytes).unwrap();
    let walls: Vec<bool> = (0..4).map(|x| m.get(x, 0) != 0).collect();
    assert_eq!(walls, vec![true, false, true, false]);
    // 16-bit grey with alpha: transparent white is free (alpha composited on black).
    let ga16: Vec<u8> = vec![0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x00, 0x00];
    let mut bytes = Vec::new();
    {
        let mut e = png::Encoder::new(&mut bytes, 2, 1);
        e.set_color(png::ColorType::GrayscaleAlpha);
        e.set_depth(png::BitDepth::Sixteen);
        e.write_header().unwrap().write_image_data(&ga16).unwrap();
    }
    let m = WallMap::decode_png(&bytes).unwrap();
    assert_eq!((m.get(0, 0) != 0, m.get(1, 0) != 0), (true, false));
}

#[test]
fn bad_png_input_names_the_file() {
    let dir = temp_dir("bad-png");
    let missing = dir.join("missing.png");
    let e = WallMap::load_png(&missing).unwrap_err().to_string();
    assert!(e.contains("missing.png") && e.contains("cannot read"), "{e}");
    let not_png = dir.join("text.png");
    std::fs::write(&not_png, b"hello, not a png").unwrap();
    let e = WallMap::load_png(&not_png).unwrap_err().to_string();
    assert!(e.contains("text.png") && e.contains("not a readable PNG"), "{e}");
    let empty = dir.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    let e = WallMap::load_png(&empty).unwrap_err().to_string();
    assert!(e.contains("empty.png"), "{e}");
}

#[test]
fn absurd_png_size_is_refused_before_decoding() {
    let dir = temp_dir("huge-png");
    let side = caldera::terrain::MAX_SIDE as u32 + 1;
    let mut bytes = Vec::new();
    {
        let mut e = png::Encoder::new(&mut bytes, side, 1);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Eight);
        e.write_header().unwrap().write_image_data(&vec![0u8; side as usize]).unwrap();
    }
    let p = dir.join("wide.png");
    std::fs::write(&p, &bytes).unwrap();
    let e = WallMap::load_png(&p).unwrap_err().to_string();
    assert!(e.contains("wide.png") && e.contains(&format!("{side}x1")), "{e}");
}

#[test]
fn cave_is_deterministic_closed_and_mixed() {
    let a = cave::cave(256, 7).unwrap();
    let b = cave::cave(256, 7).unwrap();
    let c = cave::cave(256, 8).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    // Closed border, and a real mix of rock and space.
    for i in 0..256 {
        assert!(a.get(i, 0) != 0 && a.get(0, i) != 0 && a.get(255, i) != 0 && a.get(i, 255) != 0);
    }
    let share = a.wall_count() as f64 / (256.0 * 256.0);
    assert!((0.2..0.8).contains(&share), "rock share {share}");
}

#[test]
fn shipped_cave_bitmap_matches_the_generator() {
    // tests/data/cave256.png is `cave(256, 1)`, shipped so other tools can use the same input.
    let path = crate::common::repo("tests/data/cave256.png");
    if std::env::var_os("CALDERA_REGENERATE").is_some() {
        cave::cave(256, 1).unwrap().save_png(&path).unwrap();
    }
    let shipped = WallMap::load_png(&path).unwrap();
    assert_eq!(shipped, cave::cave(256, 1).unwrap());
}
