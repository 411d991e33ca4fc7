//! The editor, headless (egui_kittest, no GPU), driven through its accessibility labels: open a
//! shipped stage, paint, place and edit, pour, run, pause, step, reset, undo and redo, save, and
//! a panic that leaves a recovery file.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glam::Vec2;

use caldera::editor::{EditorApp, Selection, Tool};
use caldera::stage::{self, TerrainOp};

use crate::common::{repo, temp_dir};

fn harness(stage: &str, dir: &std::path::Path) -> Harness<'static, EditorApp> {
    harness_of(EditorApp::new(Some(&repo(stage)), dir.join("recovery.rhai")))
}

/// The app in a 1280×800 headless window, `logic()` then `ui()` every frame, as eframe runs it.
fn harness_of(app: EditorApp) -> Harness<'static, EditorApp> {
    Harness::builder().with_size(egui::Vec2::new(1280.0, 800.0)).build_ui_state(
        |ui, app: &mut EditorApp| {
            let ctx = ui.ctx().clone();
            app.logic(&ctx);
            app.ui(ui);
        },
        app,
    )
}

/// The screen position of stage point `p` on the canvas (the view fits the stage at start).
fn on_canvas(h: &Harness<'_, EditorApp>, p: Vec2) -> egui::Pos2 {
    let r = h.get_by_label("Canvas").rect();
    let (sw, sh) = (h.state().doc.stage.width as f32, h.state().doc.stage.height as f32);
    let zoom = (r.width() / sw).min(r.height() / sh);
    r.center() + egui::Vec2::new((p.x - sw * 0.5) * zoom, (p.y - sh * 0.5) * zoom)
}

fn drag(h: &mut Harness<'_, EditorApp>, from: Vec2, to: Vec2) {
    let (a, b) = (on_canvas(h, from), on_canvas(h, to));
    h.hover_at(a);
    h.run();
    h.drag_at(a);
    h.run();
    for k in 1..=8 {
        h.hover_at(a + (b - a) * (k as f32 / 8.0));
        h.run();
    }
    h.drop_at(b);
    h.run();
}

fn click_canvas(h: &mut Harness<'_, EditorApp>, p: Vec2) {
    let a = on_canvas(h, p);
    h.hover_at(a);
    h.run();
    h.drag_at(a);
    h.run();
    h.drop_at(a);
    h.run();
}

fn wall_at(h: &Harness<'_, EditorApp>, x: usize, y: usize) -> u8 {
    h.state().rt.sim.as_ref().expect("a simulation").wall().get(x, y)
}

#[test]
fn paint_a_stroke_and_the_wall_changes_then_undo_and_redo_it() {
    let dir = temp_dir("editor-paint");
    let mut h = harness("levels/default.rhai", &dir);
    h.run();
    let ops = h.state().doc.stage.terrain.len();
    assert_eq!(wall_at(&h, 128, 60), 0, "free air before painting");
    h.get_by_label("Brush").click();
    h.run();
    drag(&mut h, Vec2::new(110.0, 60.0), Vec2::new(146.0, 60.0));
    assert_eq!(h.state().doc.stage.terrain.len(), ops + 1, "one stroke, one operation");
    assert!(matches!(h.state().doc.stage.terrain.last(), Some(TerrainOp::Brush { .. })));
    assert_ne!(wall_at(&h, 128, 60), 0, "the painted stroke is wall");
    assert!(h.state().doc.dirty());
    h.get_by_label("Undo").click();
    h.run();
    assert_eq!(h.state().doc.stage.terrain.len(), ops);
    assert_eq!(wall_at(&h, 128, 60), 0, "undo took the stroke back");
    h.get_by_label("Redo").click();
    h.run();
    assert_eq!(h.state().doc.stage.terrain.len(), ops + 1);
    assert_ne!(wall_at(&h, 128, 60), 0, "redo put it back");
}

#[test]
fn place_an_item_and_edit_its_properties() {
    let dir = temp_dir("editor-item");
    let mut h = harness("levels/water-cave.rhai", &dir);
    h.run();
    let before = h.state().doc.stage.things.len();
    h.get_by_label("Item").click();
    h.run();
    h.get_by_label("pickup").click();
    h.run();
    click_canvas(&mut h, Vec2::new(150.0, 60.0));
    assert_eq!(h.state().doc.stage.things.len(), before + 1);
    let i = before;
    assert_eq!(h.state().selected, Some(Selection::Thing(i)));
    let t = &h.state().doc.stage.things[i];
    assert!((t.pos - Vec2::new(150.0, 60.0)).length() < 2.0, "placed where clicked: {:?}", t.pos);
    // Rename it and give it a property, through the inspector.
    h.get_by_label("Thing name").focus();
    h.run();
    h.get_by_label("Thing name").type_text(" gem");
    h.run();
    assert_eq!(h.state().doc.stage.things[i].name, "pickup gem");
    h.get_by_label("New property key").focus();
    h.get_by_label("New property key").type_text("value");
    h.run();
    h.get_by_label("New property value").focus();
    h.get_by_label("New property value").type_text("250");
    h.run();
    h.get_by_label("Add property").click();
    h.run();
    assert_eq!(h.state().doc.stage.things[i].props, vec![("value".to_string(), stage::Prop::Int(250))]);
    // Each change is an undo step.
    h.get_by_label("Undo").click();
    h.run();
    assert!(h.state().doc.stage.things[i].props.is_empty());
}

#[test]
fn pour_water_run_pause_step_and_reset() {
    let dir = temp_dir("editor-run");
    let mut h = harness("levels/wading.rhai", &dir);
    h.run();
    let n0 = h.state().rt.sim.as_ref().unwrap().particles().len();
    h.get_by_label("Fluid").click();
    h.run();
    drag(&mut h, Vec2::new(90.0, 40.0), Vec2::new(120.0, 60.0));
    let poured = h.state().rt.sim.as_ref().unwrap().particles().len();
    assert!(poured > n0 + 300, "{n0} → {poured} particles");
    assert_eq!(h.state().doc.stage.bodies.len(), 2);
    let y0: f32 = h.state().rt.sim.as_ref().unwrap().particles().y().iter().sum();
    h.get_by_label("Run").click();
    for _ in 0..20 {
        h.step();
    }
    assert!(h.state().rt.running);
    let frames = h.state().rt.frames;
    assert!(frames >= 10, "{frames} frames ran");
    let y1: f32 = h.state().rt.sim.as_ref().unwrap().particles().y().iter().sum();
    assert!(y1 > y0, "the poured water fell");
    h.get_by_label("Pause").click();
    h.run();
    let paused = h.state().rt.frames;
    h.run_steps(5);
    assert_eq!(h.state().rt.frames, paused, "paused: the state is kept");
    h.get_by_label("Step").click();
    h.run();
    assert_eq!(h.state().rt.frames, paused + 1);
    // The authored stage was never touched by the simulation.
    assert_eq!(h.state().doc.stage.bodies.len(), 2);
    h.get_by_label("Reset").click();
    h.run();
    assert_eq!(h.state().rt.frames, 0);
    let y2: f32 = h.state().rt.sim.as_ref().unwrap().particles().y().iter().sum();
    assert_eq!(y2, y0, "reset returns to the authored stage");
}

#[test]
fn terrain_painted_while_running_goes_into_the_simulation_at_once() {
    let dir = temp_dir("editor-live");
    let mut h = harness("levels/water-cave.rhai", &dir);
    h.run();
    h.get_by_label("Run").click();
    h.run_steps(3);
    h.get_by_label("Pause").click();
    h.run_steps(2);
    let frames = h.state().rt.frames;
    assert!(frames > 0);
    h.get_by_label("Brush").click();
    h.run();
    drag(&mut h, Vec2::new(180.0, 60.0), Vec2::new(200.0, 60.0));
    assert_eq!(h.state().rt.frames, frames, "the live edit did not restart the simulation");
    assert_ne!(wall_at(&h, 190, 60), 0);
}

#[test]
fn save_writes_what_the_stage_module_generates() {
    let dir = temp_dir("editor-save");
    let mut h = harness("levels/default.rhai", &dir);
    h.run();
    h.get_by_label("Emitter").click();
    h.run();
    click_canvas(&mut h, Vec2::new(200.0, 40.0));
    assert_eq!(h.state().doc.stage.emitters.len(), 2);
    let target = dir.join("saved.rhai");
    h.get_by_label("Save as…").click();
    h.run();
    h.get_by_label("Stage path").focus();
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run();
    h.get_by_label("Stage path").type_text(target.to_str().unwrap());
    h.run();
    h.get_by_label("Save to this file").click();
    h.run();
    let text = std::fs::read_to_string(&target).expect("saved");
    assert_eq!(text, stage::to_script(&h.state().doc.stage).unwrap());
    assert!(!h.state().doc.dirty());
    assert_eq!(stage::load(&target).unwrap(), h.state().doc.stage);
}

#[test]
fn a_panic_leaves_a_recovery_file_that_is_offered_on_the_next_start() {
    let dir = temp_dir("editor-panic");
    let recovery = dir.join("recovery.rhai");
    let mut h = harness("levels/default.rhai", &dir);
    h.run();
    h.get_by_label("Item").click();
    h.run();
    click_canvas(&mut h, Vec2::new(60.0, 60.0));
    h.run();
    let expected = stage::to_script(&h.state().doc.stage).unwrap();
    assert!(!recovery.exists());
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        h.state_mut().tool = Tool::Select;
        panic!("simulated crash in the editor");
    }));
    assert!(r.is_err());
    assert_eq!(std::fs::read_to_string(&recovery).expect("the panic hook wrote the recovery file"), expected);
    // The next start offers it back.
    let mut h2 = harness_of(EditorApp::new(None, recovery.clone()));
    h2.run();
    h2.get_by_label("Recover").click();
    h2.run();
    assert_eq!(stage::to_script(&h2.state().doc.stage).unwrap(), expected);
    assert!(h2.state().doc.dirty(), "recovered work still needs saving");
}

#[test]
fn opening_a_broken_stage_reports_file_line_col_and_keeps_the_open_one() {
    let dir = temp_dir("editor-broken");
    let bad = dir.join("bad.rhai");
    std::fs::write(&bad, "stage(\"b\", 256, 256);\nfluid_rect(\"lava\", 0, 0, 4, 4);\n").unwrap();
    let mut h = harness("levels/default.rhai", &dir);
    h.run();
    let before = h.state().doc.stage.clone();
    h.state_mut().open(&bad);
    h.run();
    let msg = h.state().message.clone().unwrap_or_default();
    assert!(msg.contains("bad.rhai:2:1"), "{msg}");
    assert_eq!(h.state().doc.stage, before);
}

#[test]
fn shortcuts_switch_tools_and_space_runs() {
    let dir = temp_dir("editor-keys");
    let mut h = harness("levels/default.rhai", &dir);
    h.run();
    h.key_press(egui::Key::F);
    h.run();
    assert_eq!(h.state().tool, Tool::Fluid);
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    assert!(h.state().rt.running);
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    assert!(!h.state().rt.running);
    h.key_press(egui::Key::F1);
    h.run();
    assert!(h.query_by_label("Shortcuts").is_some() || h.query_by_label_contains("run / pause").is_some());
}

#[test]
fn the_fluid_tool_pours_discs_polygons_and_brush_strokes() {
    let dir = temp_dir("editor-shapes");
    let mut h = harness("levels/water-cave.rhai", &dir);
    h.run();
    let n = h.state().doc.stage.bodies.len();
    h.get_by_label("Fluid").click();
    h.run();
    h.get_by_label("Disc").click();
    h.run();
    drag(&mut h, Vec2::new(150.0, 60.0), Vec2::new(160.0, 60.0));
    let bodies = &h.state().doc.stage.bodies;
    assert_eq!(bodies.len(), n + 1);
    match bodies[n].shape {
        stage::Shape::Disc { x, y, r } => {
            assert!((x - 150.0).abs() < 2.0 && (y - 60.0).abs() < 2.0 && (r - 10.0).abs() < 2.0, "{x} {y} {r}")
        }
        ref other => panic!("{other:?}"),
    }
    h.get_by_label("Polygon").click();
    h.run();
    let (a, b, c) = (
        on_canvas(&h, Vec2::new(140.0, 30.0)),
        on_canvas(&h, Vec2::new(170.0, 30.0)),
        on_canvas(&h, Vec2::new(155.0, 50.0)),
    );
    h.hover_at(a);
    h.run();
    h.drag_at(a);
    h.run();
    for p in [b, c, a] {
        h.hover_at(p);
        h.run();
    }
    h.drop_at(a);
    h.run();
    assert!(matches!(&h.state().doc.stage.bodies[n + 1].shape, stage::Shape::Polygon(v) if v.len() >= 3));
    h.get_by_label("Fluid brush").click();
    h.run();
    drag(&mut h, Vec2::new(100.0, 20.0), Vec2::new(140.0, 20.0));
    let after = h.state().doc.stage.bodies.len();
    assert!(after > n + 3, "a brush stroke pours several discs: {after}");
    // One stroke, one undo step.
    h.get_by_label("Undo").click();
    h.run();
    assert_eq!(h.state().doc.stage.bodies.len(), n + 2);
}
