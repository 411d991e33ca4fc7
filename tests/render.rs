//! The metaball renderer: reference images of small scenes, bit-identical frames for any worker
//! count, the edge cases (nothing, one particle, 100,000 particles on one pixel, impossible
//! sizes), the afterimage, and a plan that runs only what the scene needs.

use caldera::fluid::{MaterialTable, materials, scenes};
use caldera::render::{Overlays, RenderError, RenderSettings, Renderer, View};
use caldera::terrain::{Rect, WallMap, material};

use crate::common::check_reference;

/// Particles given as (x, y, material, temperature) over a small closed box.
struct Setup {
    wall: WallMap,
    x: Vec<f32>,
    y: Vec<f32>,
    m: Vec<u8>,
    t: Vec<f32>,
    id: Vec<u32>,
    table: MaterialTable,
}

impl Setup {
    fn new(size: usize) -> Setup {
        let mut wall = WallMap::new(size, size).expect("wall");
        wall.fill_rect(Rect::new(0, size - 6, size, size), material::ROCK);
        wall.fill_rect(Rect::new(0, 0, 3, size), material::ROCK);
        Setup { wall, x: vec![], y: vec![], m: vec![], t: vec![], id: vec![], table: MaterialTable::standard() }
    }

    fn add(&mut self, x: f32, y: f32, m: u8, t: f32) {
        self.x.push(x);
        self.y.push(y);
        self.m.push(m);
        self.t.push(t);
        self.id.push(self.id.len() as u32 * 7 + 3);
    }

    fn block(&mut self, x0: f32, y0: f32, w: usize, h: usize, m: u8, t: f32) {
        for j in 0..h {
            for i in 0..w {
                self.add(x0 + i as f32, y0 + j as f32, m, t);
            }
        }
    }

    fn view(&self) -> View<'_> {
        View {
            x: &self.x,
            y: &self.y,
            material: &self.m,
            temperature: &self.t,
            id: &self.id,
            materials: &self.table,
            wall: &self.wall,
            field: None,
            art: None,
        }
    }
}

fn render(s: &Setup, settings: RenderSettings, size: usize, frames: usize) -> Vec<u8> {
    let mut r = Renderer::new(settings, size, size).expect("renderer");
    let mut last = Vec::new();
    for _ in 0..frames {
        last = r.render(&s.view()).expect("render").rgba.clone();
    }
    last
}

/// A pool of water under oil, a blob of hot magma, a puff of steam, a rock particle.
fn mixed_small() -> Setup {
    let mut s = Setup::new(64);
    s.block(6.0, 44.0, 40, 14, materials::WATER, 20.0);
    s.block(8.0, 40.0, 30, 4, materials::OIL, 20.0);
    s.block(50.0, 40.0, 8, 8, materials::MAGMA, 1200.0);
    s.block(20.0, 10.0, 6, 4, materials::STEAM, 110.0);
    s.block(48.0, 20.0, 5, 5, materials::ROCK, 20.0);
    s
}

/// Frames are exact per machine; across CPUs only float rounding in the compose step could move
/// a channel by one: a pixel differs when a channel moves by more than 2 of 255, and at most
/// 0.5 % of the pixels may.
const CHANNEL: u8 = 2;
const SHARE: f64 = 0.005;

/// Opaque RGBA is its own premultiplied form, which `check_reference` compares.
#[test]
fn small_scenes_match_their_reference_images() {
    let s = mixed_small();
    let frame = render(&s, RenderSettings { workers: 2, ..RenderSettings::default() }, 128, 3);
    check_reference("render-mixed.png", 128, 128, &frame, CHANNEL, SHARE);
    let flat = RenderSettings { flow: false, haze: false, afterimage: 0.0, workers: 2, ..RenderSettings::default() };
    let frame = render(&s, flat, 128, 1);
    check_reference("render-mixed-plain.png", 128, 128, &frame, CHANNEL, SHARE);
    let dots = RenderSettings {
        overlays: Overlays { particles: true, wall: true, ..Overlays::default() },
        workers: 1,
        ..RenderSettings::default()
    };
    let frame = render(&s, dots, 128, 1);
    check_reference("render-mixed-overlays.png", 128, 128, &frame, CHANNEL, SHARE);
}

#[test]
fn frames_are_bit_identical_for_1_2_and_5_workers() {
    let mut sim = scenes::by_name("mixed", 1).expect("scene").into_sim().expect("sim");
    for _ in 0..40 {
        sim.step();
    }
    let frames = |workers: usize| {
        let mut r = Renderer::new(RenderSettings { workers, ..RenderSettings::default() }, 300, 300).expect("renderer");
        // Several frames, so that the afterimage and the heat feedback take part.
        let mut out = Vec::new();
        for _ in 0..4 {
            out.push(r.render(&View::of(&sim, None)).expect("render").rgba.clone());
        }
        out
    };
    let one = frames(1);
    assert_eq!(frames(2), one, "2 workers");
    assert_eq!(frames(5), one, "5 workers");
}

#[test]
fn an_empty_scene_is_the_background() {
    let s = Setup::new(32);
    let mut r = Renderer::new(RenderSettings::default(), 64, 64).expect("renderer");
    let f = r.render(&s.view()).expect("render").clone();
    assert_eq!(r.plan().names(), Vec::<&str>::new(), "nothing to draw, nothing run");
    // Wall pixels show the rock colour, free ones the dark cave.
    let px = |x: usize, y: usize| &f.rgba[(y * 64 + x) * 4..(y * 64 + x) * 4 + 4];
    assert_eq!(&px(2, 2)[..3], &[92, 79, 68], "rock at the left wall");
    assert!(px(40, 20)[..3].iter().all(|&c| c < 40), "dark free space: {:?}", px(40, 20));
}

#[test]
fn one_particle_makes_a_small_round_drop() {
    let mut s = Setup::new(32);
    s.add(16.0, 16.0, materials::WATER, 20.0);
    let empty = render(&Setup::new(32), RenderSettings::default(), 64, 1);
    let flat = RenderSettings { haze: false, flow: false, threshold: 0.2, ..RenderSettings::default() };
    let one = render(&s, flat, 64, 1);
    let changed: Vec<(usize, usize)> =
        (0..64 * 64).filter(|&i| one[i * 4..i * 4 + 3] != empty[i * 4..i * 4 + 3]).map(|i| (i % 64, i / 64)).collect();
    assert!(!changed.is_empty(), "one particle drew nothing");
    // Near the particle (world 16, 16 = output 32, 32), within the kernel and blur reach.
    for &(x, y) in &changed {
        let d = ((x as f32 + 0.5 - 32.0).powi(2) + (y as f32 + 0.5 - 32.0).powi(2)).sqrt();
        assert!(d < 8.0, "pixel ({x}, {y}) changed {d:.1} px from the particle");
    }
    // Blue, like water.
    let c = &one[(32 * 64 + 32) * 4..(32 * 64 + 32) * 4 + 3];
    assert!(c[2] > c[0] && c[2] > c[1], "{c:?}");
}

#[test]
fn a_hundred_thousand_particles_on_one_pixel_saturate_without_overflow() {
    let mut s = Setup::new(32);
    for _ in 0..100_000 {
        s.add(16.5, 16.5, materials::MAGMA, 1500.0);
    }
    let mut r =
        Renderer::new(RenderSettings { afterimage: 0.95, ..RenderSettings::default() }, 64, 64).expect("renderer");
    for _ in 0..5 {
        r.render(&s.view()).expect("render");
    }
    let f = r.frame();
    let c = &f.rgba[(33 * 64 + 33) * 4..(33 * 64 + 33) * 4 + 4];
    // Glowing magma, fully opaque, not wrapped around to black.
    assert!(c[0] > 200 && c[3] == 255, "{c:?}");
}

#[test]
fn impossible_frames_and_settings_are_refused() {
    assert!(matches!(Renderer::new(RenderSettings::default(), 4097, 16), Err(RenderError::FrameSize(4097, 16))));
    assert!(matches!(Renderer::new(RenderSettings::default(), 0, 16), Err(RenderError::FrameSize(0, 16))));
    for bad in [
        RenderSettings { buffer_scale: f32::NAN, ..RenderSettings::default() },
        RenderSettings { afterimage: 1.0, ..RenderSettings::default() },
        RenderSettings { workers: 0, ..RenderSettings::default() },
        RenderSettings { kernel_radius: -1.0, ..RenderSettings::default() },
    ] {
        assert!(matches!(Renderer::new(bad, 64, 64), Err(RenderError::Setting { .. })), "{bad:?}");
    }
    // A background of the wrong size.
    let s = Setup::new(32);
    let art = vec![0u8; 10];
    let mut r = Renderer::new(RenderSettings::default(), 64, 64).expect("renderer");
    let v = View { art: Some(&art), ..s.view() };
    assert!(matches!(r.render(&v), Err(RenderError::Background { .. })));
}

#[test]
fn the_afterimage_keeps_a_stream_visible_after_it_moved_on() {
    let mut s = Setup::new(32);
    s.block(10.0, 10.0, 3, 3, materials::WATER, 20.0);
    let moved = {
        let mut m = Setup::new(32);
        m.block(22.0, 10.0, 3, 3, materials::WATER, 20.0);
        m
    };
    let at = |f: &[u8]| f[(22 * 64 + 22) * 4..(22 * 64 + 22) * 4 + 3].to_vec();
    for (keep, visible) in [(0.8, true), (0.0, false)] {
        let settings = RenderSettings { afterimage: keep, haze: false, flow: false, ..RenderSettings::default() };
        let mut r = Renderer::new(settings, 64, 64).expect("renderer");
        let empty = r.render(&Setup::new(32).view()).expect("render").rgba.clone();
        r.reset();
        for _ in 0..6 {
            r.render(&s.view()).expect("render");
        }
        let after = r.render(&moved.view()).expect("render").rgba.clone();
        assert_eq!(at(&after) != at(&empty), visible, "afterimage {keep}: {:?} vs {:?}", at(&after), at(&empty));
    }
}

#[test]
fn only_what_the_scene_needs_runs() {
    let plan = |s: &Setup, settings: RenderSettings| {
        let mut r = Renderer::new(settings, 64, 64).expect("renderer");
        r.render(&s.view()).expect("render");
        r.plan()
    };
    let mut water = Setup::new(32);
    water.block(5.0, 5.0, 5, 5, materials::WATER, 20.0);
    let p = plan(&water, RenderSettings::default());
    assert_eq!(p.layers, [true, false, false], "water only: the liquid buffer only");
    assert!(p.flow && p.haze, "water flows and refracts");
    let p = plan(&water, RenderSettings { flow: false, haze: false, ..RenderSettings::default() });
    assert!(!p.flow && !p.haze);
    let mut rock = Setup::new(32);
    rock.block(5.0, 5.0, 5, 5, materials::ROCK, 20.0);
    let p = plan(&rock, RenderSettings::default());
    assert_eq!(p.layers, [false, true, false]);
    assert!(!p.haze && !p.flow, "cold solids need no haze and no flow");
    let mut hot = Setup::new(32);
    hot.block(5.0, 5.0, 5, 5, materials::ROCK, 900.0);
    assert!(plan(&hot, RenderSettings::default()).haze, "hot rock shimmers");
    let mut gas = Setup::new(32);
    gas.block(5.0, 5.0, 5, 5, materials::STEAM, 110.0);
    assert_eq!(plan(&gas, RenderSettings::default()).layers, [false, false, true]);
}
