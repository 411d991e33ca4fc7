//! The editor window: tool bar, tool palette, canvas, inspector, status and profiler. The
//! simulation advances in `logic()`, drawing happens in `ui()`; the document (authored stage,
//! undo, files) and the runtime (what runs) are separate, and only the document is ever saved.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use egui::{Color32, Key, Pos2, Rect as URect, Role, Sense, Stroke, StrokeKind, Vec2 as UVec2, WidgetInfo};
use glam::Vec2;

use crate::editor::document::Document;
use crate::editor::recovery;
use crate::editor::runtime::Runtime;
use crate::fluid::Job;
use crate::stage::{self, EmitterDef, FluidBody, InteractorDef, Prop, Shape, Stage, TerrainOp, Thing, ThingKind};
use crate::stitch::{Placement, Target};
use crate::template::{Flip, Kind};

/// The tools of the palette, with their shortcut keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tool {
    Select,
    Brush,
    Erase,
    Template,
    Fluid,
    Emitter,
    Item,
}

impl Tool {
    pub const ALL: [Tool; 7] =
        [Tool::Select, Tool::Brush, Tool::Erase, Tool::Template, Tool::Fluid, Tool::Emitter, Tool::Item];

    pub fn label(self) -> &'static str {
        match self {
            Tool::Select => "Select",
            Tool::Brush => "Brush",
            Tool::Erase => "Erase",
            Tool::Template => "Template",
            Tool::Fluid => "Fluid",
            Tool::Emitter => "Emitter",
            Tool::Item => "Item",
        }
    }

    pub fn key(self) -> Key {
        match self {
            Tool::Select => Key::S,
            Tool::Brush => Key::B,
            Tool::Erase => Key::E,
            Tool::Template => Key::T,
            Tool::Fluid => Key::F,
            Tool::Emitter => Key::M,
            Tool::Item => Key::I,
        }
    }

    fn tip(self) -> &'static str {
        match self {
            Tool::Select => "Click a thing or emitter to inspect it; drag to move; Delete removes",
            Tool::Brush => "Paint terrain: drag a stroke",
            Tool::Erase => "Carve free space: drag a stroke",
            Tool::Template => "Place a template: drag a stroke (strips), a rectangle (fills) or click (stamps)",
            Tool::Fluid => "Pour fluid: drag a rectangle, a disc, a polygon outline or a brush stroke",
            Tool::Emitter => "Place an emitter: click",
            Tool::Item => "Place a player start, enemy, pickup or object: click",
        }
    }
}

/// What the inspector shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    Thing(usize),
    Emitter(usize),
    Op(usize),
}

/// How the fluid tool pours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pour {
    /// Drag a rectangle.
    Rect,
    /// Drag from the centre out to the radius.
    Disc,
    /// Drag around a shape: the path becomes a polygon.
    Lasso,
    /// Drag a stroke: discs of the brush radius along it.
    Brush,
}

impl Pour {
    pub const ALL: [Pour; 4] = [Pour::Rect, Pour::Disc, Pour::Lasso, Pour::Brush];

    pub fn label(self) -> &'static str {
        match self {
            Pour::Rect => "Rectangle",
            Pour::Disc => "Disc",
            Pour::Lasso => "Polygon",
            Pour::Brush => "Fluid brush",
        }
    }
}

/// The settings of the tools.
#[derive(Clone, Debug)]
pub struct ToolSettings {
    pub radius: f32,
    pub terrain: String,
    pub template: String,
    pub seed: u64,
    pub flip: Flip,
    pub fluid: String,
    pub temperature: String,
    pub thing: ThingKind,
    pub rate: f32,
    pub pour: Pour,
}

impl Default for ToolSettings {
    fn default() -> Self {
        ToolSettings {
            radius: 4.0,
            terrain: "rock".into(),
            template: "rock-surface".into(),
            seed: 1,
            flip: Flip::NONE,
            fluid: "water".into(),
            temperature: String::new(),
            thing: ThingKind::Enemy,
            rate: 1.0,
            pour: Pour::Rect,
        }
    }
}

enum Dialog {
    Open(String),
    SaveAs(String),
    /// Unsaved work would be lost by `then`.
    Discard(Then),
    Recover(String),
    Help,
    Changed,
}

#[derive(Clone)]
enum Then {
    New,
    Open(PathBuf),
    Close,
}

pub struct EditorApp {
    pub doc: Document,
    pub rt: Runtime,
    pub tool: Tool,
    pub tools: ToolSettings,
    pub selected: Option<Selection>,
    /// Screen points per stage pixel, and the stage point at the canvas centre.
    zoom: f32,
    centre: Vec2,
    fit: bool,
    stroke: Vec<Vec2>,
    moving: Option<Vec2>,
    tex: Option<egui::TextureHandle>,
    tex_serial: u64,
    pub message: Option<String>,
    dialog: Option<Dialog>,
    pub recovery_path: PathBuf,
    remembered: Option<u64>,
    last_autosave: Instant,
    pub recent: Vec<PathBuf>,
    recent_file: Option<PathBuf>,
    cursor: Option<Vec2>,
    frame_times: VecDeque<f64>,
    last_frame: Instant,
    disk: Option<SystemTime>,
    templates_seen: Option<SystemTime>,
    last_poll: Instant,
    allow_close: bool,
    title: String,
    new_key: String,
    new_value: String,
}

/// Autosave period of the recovery file.
pub const AUTOSAVE: Duration = Duration::from_secs(30);

fn mtime(p: &Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

fn parse_prop(v: &str) -> Prop {
    let t = v.trim();
    if let Ok(b) = t.parse::<bool>() {
        Prop::Bool(b)
    } else if let Ok(i) = t.parse::<i64>() {
        Prop::Int(i)
    } else if let Some(f) = t.parse::<f32>().ok().filter(|f| f.is_finite()) {
        Prop::Float(f)
    } else {
        Prop::Text(v.to_string())
    }
}

fn prop_text(p: &Prop) -> String {
    match p {
        Prop::Bool(b) => b.to_string(),
        Prop::Int(i) => i.to_string(),
        Prop::Float(f) => format!("{f:?}"),
        Prop::Text(s) => s.clone(),
    }
}

/// Gives a widget without a visible label of its own an accessible name.
fn name(r: &egui::Response, role: Role, label: &str) {
    r.widget_info(|| WidgetInfo::labeled(role, true, label));
}

fn job_color(j: Job) -> Color32 {
    match j {
        Job::Collide => Color32::from_rgb(230, 90, 80),
        Job::Gather => Color32::from_rgb(240, 170, 60),
        Job::Pressure => Color32::from_rgb(120, 190, 90),
        Job::Update => Color32::from_rgb(80, 160, 230),
        Job::Effects => Color32::from_rgb(200, 120, 220),
        Job::Compact => Color32::from_rgb(160, 160, 160),
        Job::Grid => Color32::from_rgb(90, 210, 200),
    }
}

impl EditorApp {
    /// An editor on `path` (or on a new stage), with its recovery file at `recovery_path`.
    pub fn new(path: Option<&Path>, recovery_path: PathBuf) -> Self {
        recovery::install_panic_hook();
        let (doc, message) = match path {
            Some(p) => match Document::open(p) {
                Ok(d) => (d, None),
                Err(e) => (Document::new(Stage::new("untitled")), Some(e.to_string())),
            },
            None => (Document::new(Stage::new("untitled")), None),
        };
        let mut rt = Runtime::new(doc.path.as_deref());
        rt.reset(&doc.stage, doc.revision);
        let dialog = recovery::pending(&recovery_path).map(Dialog::Recover);
        let disk = doc.path.as_deref().and_then(mtime);
        let recent = doc.path.iter().cloned().collect();
        EditorApp {
            doc,
            rt,
            tool: Tool::Brush,
            tools: ToolSettings::default(),
            selected: None,
            zoom: 2.0,
            centre: Vec2::new(128.0, 128.0),
            fit: true,
            stroke: Vec::new(),
            moving: None,
            tex: None,
            tex_serial: 0,
            message,
            dialog,
            recovery_path,
            remembered: None,
            last_autosave: Instant::now(),
            recent,
            recent_file: None,
            cursor: None,
            frame_times: VecDeque::new(),
            last_frame: Instant::now(),
            disk,
            templates_seen: None,
            last_poll: Instant::now(),
            allow_close: false,
            title: String::new(),
            new_key: String::new(),
            new_value: String::new(),
        }
    }

    /// Keeps the recent-files list in `file` between sessions (the window does; tests do not).
    pub fn with_recent_file(mut self, file: Option<PathBuf>) -> Self {
        if let Some(f) = &file {
            for p in crate::editor::recent::load(f).into_iter().rev() {
                self.push_recent(&p);
            }
        }
        self.recent_file = file;
        self.store_recent();
        self
    }

    fn store_recent(&mut self) {
        if let Some(f) = &self.recent_file
            && let Err(e) = crate::editor::recent::store(f, &self.recent)
        {
            self.message = Some(format!("recent files not kept: {e}"));
        }
    }

    // ---- actions (the buttons, the shortcuts and the tests all come through here) ----

    pub fn toggle_run(&mut self) {
        self.rt.running = !self.rt.running;
    }

    pub fn step_once(&mut self) {
        self.rt.running = false;
        self.rt.step();
    }

    pub fn reset(&mut self) {
        self.rt.reset(&self.doc.stage, self.doc.revision);
    }

    pub fn undo(&mut self) {
        if self.doc.undo() {
            self.after_history();
        }
    }

    pub fn redo(&mut self) {
        if self.doc.redo() {
            self.after_history();
        }
    }

    fn after_history(&mut self) {
        // The live simulation cannot take an edit back: the view returns to the authored stage.
        self.rt.reset(&self.doc.stage, self.doc.revision);
        self.selected = None;
    }

    /// Saves to the document's file (or asks for one).
    pub fn save(&mut self) {
        match self.doc.path.clone() {
            Some(p) => self.save_to(&p),
            None => self.dialog = Some(Dialog::SaveAs("levels/untitled.rhai".into())),
        }
    }

    pub fn save_to(&mut self, p: &Path) {
        match self.doc.save_to(p) {
            Ok(()) => {
                self.message = Some(format!("saved {}", p.display()));
                recovery::forget(&self.recovery_path);
                self.disk = mtime(p);
                self.push_recent(p);
                if self.rt.frames == 0 {
                    self.rt.set_file(Some(p));
                    self.rt.reset(&self.doc.stage, self.doc.revision);
                }
            }
            Err(e) => self.message = Some(format!("not saved: {e}")),
        }
    }

    fn push_recent(&mut self, p: &Path) {
        let p = p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
        self.recent.retain(|q| *q != p);
        self.recent.insert(0, p);
        self.recent.truncate(crate::editor::recent::MAX);
        self.store_recent();
    }

    /// Opens `p`, asking first when unsaved work would be lost.
    pub fn open(&mut self, p: &Path) {
        if self.doc.dirty() {
            self.dialog = Some(Dialog::Discard(Then::Open(p.to_path_buf())));
        } else {
            self.open_now(p);
        }
    }

    fn open_now(&mut self, p: &Path) {
        match Document::open(p) {
            Ok(d) => {
                self.doc = d;
                self.rt.set_file(Some(p));
                self.rt.reset(&self.doc.stage, self.doc.revision);
                self.selected = None;
                self.message = Some(format!("opened {}", p.display()));
                self.disk = mtime(p);
                self.push_recent(p);
                self.fit = true;
            }
            // The open stage stays as it was; the error names file, line and column.
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    pub fn new_stage(&mut self) {
        if self.doc.dirty() {
            self.dialog = Some(Dialog::Discard(Then::New));
        } else {
            self.new_now();
        }
    }

    fn new_now(&mut self) {
        let mut s = Stage::new("untitled");
        s.terrain.push(TerrainOp::Rect { material: Some("rock".into()), x: 0.0, y: 0.0, w: 256.0, h: 256.0 });
        s.terrain.push(TerrainOp::Rect { material: None, x: 6.0, y: 6.0, w: 244.0, h: 244.0 });
        self.doc = Document::new(s);
        self.rt.set_file(None);
        self.rt.reset(&self.doc.stage, self.doc.revision);
        self.selected = None;
    }

    /// A brush or erase stroke through stage points, as one undo step (and live when running).
    pub fn brush_stroke(&mut self, points: Vec<Vec2>, erase: bool) {
        if points.is_empty() {
            return;
        }
        let op = TerrainOp::Brush {
            material: (!erase).then(|| self.tools.terrain.clone()),
            radius: self.tools.radius,
            points,
        };
        self.doc.edit(if erase { "erase stroke" } else { "brush stroke" }, |s| s.terrain.push(op.clone()));
        if self.rt.frames > 0 {
            self.rt.paint_live(&op);
        }
    }

    /// Places the current template along a stroke, over a rectangle or at a point.
    pub fn place_template(&mut self, points: Vec<Vec2>) {
        let kind = match self.rt.lib.get(&self.tools.template) {
            Ok(t) => t.kind,
            Err(e) => {
                self.message = Some(e.to_string());
                return;
            }
        };
        let (Some(&a), Some(&b)) = (points.first(), points.last()) else { return };
        let target = match kind {
            Kind::Strip if points.len() >= 2 && (b - a).length() > 2.0 => Target::Stroke(points),
            Kind::Fill if (b - a).abs().min_element() > 2.0 => {
                let (lo, hi) = (a.min(b), a.max(b));
                Target::Region(vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)])
            }
            Kind::Stamp => Target::Point { pos: b, rotation: 0.0 },
            _ => return,
        };
        let p = Placement { flip: self.tools.flip, ..Placement::new(&self.tools.template, target, self.tools.seed) };
        self.doc.edit("place template", |s| s.terrain.push(TerrainOp::Template(p)));
        self.selected = Some(Selection::Op(self.doc.stage.terrain.len() - 1));
        self.tools.seed += 1;
    }

    /// Pours the current fluid into the rectangle spanned by `a` and `b`.
    pub fn pour(&mut self, a: Vec2, b: Vec2) {
        let (lo, hi) = (a.min(b), a.max(b));
        if (hi - lo).min_element() < 1.0 {
            return;
        }
        self.pour_shapes(vec![Shape::Rect { x: lo.x, y: lo.y, w: hi.x - lo.x, h: hi.y - lo.y }]);
    }

    /// Pours the current fluid along a dragged path, in the current pour mode.
    pub fn pour_path(&mut self, pts: &[Vec2]) {
        let (Some(&a), Some(&b)) = (pts.first(), pts.last()) else { return };
        match self.tools.pour {
            Pour::Rect => self.pour(a, b),
            Pour::Disc => {
                let r = (b - a).length();
                if r >= 1.0 {
                    self.pour_shapes(vec![Shape::Disc { x: a.x, y: a.y, r }]);
                }
            }
            Pour::Lasso => {
                // Every few px of the path, so a hand-drawn outline stays a modest polygon.
                let mut poly: Vec<Vec2> = Vec::new();
                for p in pts {
                    if poly.last().is_none_or(|q| (*q - *p).length() >= 3.0) {
                        poly.push(*p);
                    }
                }
                if poly.len() >= 3 {
                    self.pour_shapes(vec![Shape::Polygon(poly)]);
                }
            }
            Pour::Brush => {
                let r = self.tools.radius;
                let mut dabs: Vec<Vec2> = Vec::new();
                for p in pts {
                    if dabs.last().is_none_or(|q| (*q - *p).length() >= r) {
                        dabs.push(*p);
                    }
                }
                self.pour_shapes(dabs.into_iter().map(|p| Shape::Disc { x: p.x, y: p.y, r }).collect());
            }
        }
    }

    fn pour_shapes(&mut self, shapes: Vec<Shape>) {
        if shapes.is_empty() {
            return;
        }
        let temperature = self.tools.temperature.trim().parse::<f32>().ok().filter(|t| t.is_finite());
        let bodies: Vec<FluidBody> = shapes
            .into_iter()
            .map(|shape| FluidBody { material: self.tools.fluid.clone(), shape, spacing: 1.0, temperature })
            .collect();
        self.doc.edit("pour fluid", |s| s.bodies.extend(bodies.iter().cloned()));
        if self.rt.frames > 0 {
            self.rt.pour_live(&bodies);
        }
    }

    pub fn place_emitter(&mut self, p: Vec2) {
        let e = EmitterDef {
            material: self.tools.fluid.clone(),
            pos: p,
            velocity: Vec2::new(0.0, 1.0),
            rate: self.tools.rate,
            spread: 1.0,
            frames: None,
            temperature: None,
        };
        self.doc.edit("place emitter", |s| s.emitters.push(e));
        self.selected = Some(Selection::Emitter(self.doc.stage.emitters.len() - 1));
    }

    pub fn place_thing(&mut self, p: Vec2) {
        let kind = self.tools.thing;
        let name = match kind {
            ThingKind::PlayerStart => "player",
            ThingKind::Enemy => "enemy",
            ThingKind::Pickup => "pickup",
            ThingKind::Object => "object",
        };
        let t = Thing { kind, name: name.into(), pos: p, props: vec![], interactor: None };
        self.doc.edit("place thing", |s| s.things.push(t));
        self.selected = Some(Selection::Thing(self.doc.stage.things.len() - 1));
    }

    /// The thing or emitter nearest to `p` within 8 px.
    pub fn pick(&self, p: Vec2) -> Option<Selection> {
        let s = &self.doc.stage;
        let near = |q: Vec2| (q - p).length();
        let things = s.things.iter().enumerate().map(|(i, t)| (near(t.pos), Selection::Thing(i)));
        let emitters = s.emitters.iter().enumerate().map(|(i, e)| (near(e.pos), Selection::Emitter(i)));
        things.chain(emitters).filter(|(d, _)| *d <= 8.0).min_by(|a, b| a.0.total_cmp(&b.0)).map(|(_, s)| s)
    }

    pub fn delete_selected(&mut self) {
        let Some(sel) = self.selected.take() else { return };
        self.doc.edit("delete", |s| match sel {
            Selection::Thing(i) if i < s.things.len() => {
                s.things.remove(i);
            }
            Selection::Emitter(i) if i < s.emitters.len() => {
                s.emitters.remove(i);
            }
            Selection::Op(i) if i < s.terrain.len() => {
                s.terrain.remove(i);
            }
            _ => {}
        });
    }

    // ---- the frame ----

    /// The simulation's share of a frame: advance when running, autosave, watch the files.
    pub fn logic(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f64() * 1e3;
        self.last_frame = now;
        self.frame_times.push_back(dt);
        if self.frame_times.len() > 120 {
            self.frame_times.pop_front();
        }
        // Before the simulation has run, edits rebuild the preview; after, they went in live.
        self.rt.sync(&self.doc.stage, self.doc.revision);
        if self.rt.running {
            self.rt.step();
            ctx.request_repaint();
        }
        if self.remembered != Some(self.doc.revision) {
            self.remembered = Some(self.doc.revision);
            if self.doc.dirty()
                && let Ok(text) = stage::to_script(&self.doc.stage)
            {
                recovery::remember(&self.recovery_path, text);
            }
        }
        if self.doc.dirty() && now.duration_since(self.last_autosave) >= AUTOSAVE {
            self.last_autosave = now;
            if let Err(e) = recovery::write(&self.recovery_path) {
                self.message = Some(format!("autosave failed: {e}"));
            }
        }
        if now.duration_since(self.last_poll) >= Duration::from_secs(1) {
            self.last_poll = now;
            if let Some(p) = &self.doc.path {
                let m = mtime(p);
                if m.is_some() && m != self.disk && self.dialog.is_none() {
                    self.disk = m;
                    if self.doc.dirty() {
                        self.dialog = Some(Dialog::Changed);
                    } else {
                        let p = p.clone();
                        self.open_now(&p);
                        self.message = Some(format!("reloaded {} (changed on disk)", p.display()));
                    }
                }
            }
            let t = self.rt.lib.latest_change();
            if self.templates_seen.is_some() && t != self.templates_seen {
                self.rt.reload_templates();
                self.message = Some("templates changed on disk: reloaded".into());
            }
            self.templates_seen = t;
            ctx.request_repaint_after(Duration::from_secs(1));
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let (undo, redo, save, open, new, space, del, help) = ctx.input(|i| {
            let cmd = i.modifiers.command;
            (
                cmd && !i.modifiers.shift && i.key_pressed(Key::Z),
                cmd && (i.modifiers.shift && i.key_pressed(Key::Z) || i.key_pressed(Key::Y)),
                cmd && i.key_pressed(Key::S),
                cmd && i.key_pressed(Key::O),
                cmd && i.key_pressed(Key::N),
                i.key_pressed(Key::Space),
                i.key_pressed(Key::Delete) || i.key_pressed(Key::Backspace),
                i.key_pressed(Key::F1),
            )
        });
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        if save {
            self.save();
        }
        if open {
            self.dialog =
                Some(Dialog::Open(self.doc.path.as_ref().map_or("levels/".into(), |p| p.display().to_string())));
        }
        if new {
            self.new_stage();
        }
        if space {
            self.toggle_run();
        }
        if del {
            self.delete_selected();
        }
        if help {
            self.dialog = Some(Dialog::Help);
        }
        let plain = ctx.input(|i| !i.modifiers.command && !i.modifiers.alt);
        if plain {
            for t in Tool::ALL {
                if ctx.input(|i| i.key_pressed(t.key())) {
                    self.tool = t;
                }
            }
        }
    }

    /// Draws the whole editor into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.shortcuts(&ctx);
        let title = self.doc.title();
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if ctx.input(|i| i.viewport().close_requested()) && self.doc.dirty() && !self.allow_close {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.dialog = Some(Dialog::Discard(Then::Close));
        }
        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("status").resizable(true).default_size(150.0).show(ui, |ui| self.status(ui));
        egui::Panel::left("tools").resizable(false).exact_size(190.0).show(ui, |ui| self.palette(ui));
        egui::Panel::right("inspector")
            .resizable(true)
            .default_size(270.0)
            .show(ui, |ui| egui::ScrollArea::vertical().show(ui, |ui| self.inspector(ui)));
        egui::CentralPanel::default_margins().show(ui, |ui| self.canvas(ui));
        self.dialogs(&ctx);
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            if ui.button("New").on_hover_text("New stage (Ctrl+N)").clicked() {
                self.new_stage();
            }
            if ui.button("Open…").on_hover_text("Open a stage script (Ctrl+O)").clicked() {
                self.dialog =
                    Some(Dialog::Open(self.doc.path.as_ref().map_or("levels/".into(), |p| p.display().to_string())));
            }
            if ui.button("Save").on_hover_text("Save (Ctrl+S)").clicked() {
                self.save();
            }
            if ui.button("Save as…").clicked() {
                self.dialog = Some(Dialog::SaveAs(
                    self.doc.path.as_ref().map_or("levels/untitled.rhai".into(), |p| p.display().to_string()),
                ));
            }
            let recent = self.recent.clone();
            ui.menu_button("Recent", |ui| {
                for p in recent {
                    if ui.button(p.display().to_string()).clicked() {
                        self.open(&p);
                    }
                }
            });
            ui.separator();
            let undo_tip = self.doc.undo_name().map_or("Nothing to undo".to_string(), |n| format!("Undo {n} (Ctrl+Z)"));
            if ui.add_enabled(self.doc.can_undo(), egui::Button::new("Undo")).on_hover_text(undo_tip).clicked() {
                self.undo();
            }
            let redo_tip =
                self.doc.redo_name().map_or("Nothing to redo".to_string(), |n| format!("Redo {n} (Ctrl+Shift+Z)"));
            if ui.add_enabled(self.doc.can_redo(), egui::Button::new("Redo")).on_hover_text(redo_tip).clicked() {
                self.redo();
            }
            ui.separator();
            let run = if self.rt.running { "Pause" } else { "Run" };
            if ui.button(run).on_hover_text("Run or pause the fluid in place (Space)").clicked() {
                self.toggle_run();
            }
            if ui.button("Step").on_hover_text("One frame").clicked() {
                self.step_once();
            }
            if ui.button("Reset").on_hover_text("Back to the authored stage").clicked() {
                self.reset();
            }
            ui.separator();
            let o = &mut self.rt.overlays;
            let before = *o;
            ui.checkbox(&mut o.wall, "Wall");
            ui.checkbox(&mut o.field, "Field");
            let mut grid = o.grid_cell > 0.0;
            ui.checkbox(&mut grid, "Grid");
            o.grid_cell = if grid { self.doc.stage.settings.cell_size } else { 0.0 };
            ui.checkbox(&mut o.particles, "Dots");
            ui.checkbox(&mut o.temperature, "Temperature");
            if *o != before {
                self.rt.render();
            }
            ui.separator();
            if ui.button("Fit").on_hover_text("Fit the stage to the canvas").clicked() {
                self.fit = true;
            }
            if ui.button("Help").on_hover_text("Shortcuts (F1)").clicked() {
                self.dialog = Some(Dialog::Help);
            }
        });
    }

    fn palette(&mut self, ui: &mut egui::Ui) {
        ui.heading("Tools");
        for t in Tool::ALL {
            let r =
                ui.selectable_label(self.tool == t, t.label()).on_hover_text(format!("{} ({:?})", t.tip(), t.key()));
            if r.clicked() {
                self.tool = t;
            }
        }
        ui.separator();
        ui.spacing_mut().slider_width = 90.0;
        let tools = &mut self.tools;
        match self.tool {
            Tool::Brush | Tool::Erase => {
                ui.add(egui::Slider::new(&mut tools.radius, 0.5..=32.0).text("Radius"));
                if self.tool == Tool::Brush {
                    egui::ComboBox::from_label("Terrain").selected_text(tools.terrain.clone()).show_ui(ui, |ui| {
                        for (_, n) in crate::terrain::material::all() {
                            ui.selectable_value(&mut tools.terrain, n.to_string(), n);
                        }
                    });
                }
            }
            Tool::Template => {
                let names = self.rt.lib.available();
                egui::ComboBox::from_label("Template").selected_text(tools.template.clone()).show_ui(ui, |ui| {
                    for n in names {
                        ui.selectable_value(&mut tools.template, n.clone(), n);
                    }
                });
                ui.horizontal(|ui| {
                    ui.label("Seed");
                    let r = ui.add(egui::DragValue::new(&mut tools.seed));
                    name(&r, Role::SpinButton, "Template seed");
                });
                ui.checkbox(&mut tools.flip.x, "Flip x");
                ui.checkbox(&mut tools.flip.y, "Flip y");
            }
            Tool::Fluid | Tool::Emitter => {
                let mats: Vec<String> = stage::world::table(&self.doc.stage)
                    .map(|t| t.iter().map(|(_, m)| m.name.clone()).collect())
                    .unwrap_or_default();
                egui::ComboBox::from_label("Material").selected_text(tools.fluid.clone()).show_ui(ui, |ui| {
                    for n in mats {
                        ui.selectable_value(&mut tools.fluid, n.clone(), n);
                    }
                });
                if self.tool == Tool::Fluid {
                    for p in Pour::ALL {
                        ui.radio_value(&mut tools.pour, p, p.label());
                    }
                    if tools.pour == Pour::Brush {
                        ui.add(egui::Slider::new(&mut tools.radius, 0.5..=32.0).text("Radius"));
                    }
                    ui.horizontal(|ui| {
                        ui.label("Temperature");
                        let r = ui
                            .text_edit_singleline(&mut tools.temperature)
                            .on_hover_text("Degrees; empty: the material's own");
                        name(&r, Role::TextInput, "Temperature");
                    });
                } else {
                    ui.add(egui::Slider::new(&mut tools.rate, 0.0..=16.0).text("Rate"));
                }
            }
            Tool::Item => {
                for k in ThingKind::ALL {
                    ui.radio_value(&mut tools.thing, k, k.function());
                }
            }
            Tool::Select => {
                ui.label("Click to select, drag to move, Delete to remove.");
            }
        }
    }

    fn inspector(&mut self, ui: &mut egui::Ui) {
        ui.heading("Inspector");
        match self.selected {
            Some(Selection::Thing(i)) if i < self.doc.stage.things.len() => self.thing_inspector(ui, i),
            Some(Selection::Emitter(i)) if i < self.doc.stage.emitters.len() => {
                let e = self.doc.stage.emitters[i].clone();
                ui.label(format!("Emitter of {}", e.material));
                let mut rate = e.rate;
                if ui.add(egui::Slider::new(&mut rate, 0.0..=16.0).text("Emitter rate")).changed() {
                    self.doc.edit("emitter rate", |s| s.emitters[i].rate = rate);
                }
                let mut v = e.velocity;
                ui.horizontal(|ui| {
                    ui.label("Velocity");
                    let a = ui.add(egui::DragValue::new(&mut v.x).speed(0.05).range(-16.0..=16.0));
                    name(&a, Role::SpinButton, "Velocity x");
                    let b = ui.add(egui::DragValue::new(&mut v.y).speed(0.05).range(-16.0..=16.0));
                    name(&b, Role::SpinButton, "Velocity y");
                    let (a, b) = (a.changed(), b.changed());
                    if a || b {
                        self.doc.edit("emitter velocity", |s| s.emitters[i].velocity = v);
                    }
                });
            }
            Some(Selection::Op(i)) if i < self.doc.stage.terrain.len() => {
                if let TerrainOp::Template(p) = self.doc.stage.terrain[i].clone() {
                    ui.label(format!("Template {}", p.template));
                    ui.label(format!("Seed {}", p.seed));
                    if ui.button("Re-roll").on_hover_text("Another seed, another arrangement").clicked() {
                        self.doc.edit("re-roll template", |s| {
                            if let TerrainOp::Template(q) = &mut s.terrain[i] {
                                q.seed = q.seed.wrapping_add(1) % (i64::MAX as u64);
                            }
                        });
                    }
                    let mut f = p.flip;
                    let a = ui.checkbox(&mut f.x, "Mirror x").changed();
                    let b = ui.checkbox(&mut f.y, "Mirror y").changed();
                    if a || b {
                        self.doc.edit("flip template", |s| {
                            if let TerrainOp::Template(q) = &mut s.terrain[i] {
                                q.flip = f;
                            }
                        });
                    }
                }
            }
            _ => {
                ui.label("Nothing selected.");
            }
        }
        ui.separator();
        self.stage_panel(ui);
    }

    fn thing_inspector(&mut self, ui: &mut egui::Ui, i: usize) {
        let t = self.doc.stage.things[i].clone();
        ui.label(t.kind.function());
        ui.horizontal(|ui| {
            ui.label("Name");
            let mut text = t.name.clone();
            let r = ui.text_edit_singleline(&mut text);
            name(&r, Role::TextInput, "Thing name");
            if r.changed() {
                self.doc.edit("rename", |s| s.things[i].name = text);
            }
        });
        let mut pos = t.pos;
        ui.horizontal(|ui| {
            ui.label("Position");
            let a = ui.add(egui::DragValue::new(&mut pos.x).speed(0.5));
            name(&a, Role::SpinButton, "x");
            let b = ui.add(egui::DragValue::new(&mut pos.y).speed(0.5));
            name(&b, Role::SpinButton, "y");
            let (a, b) = (a.changed(), b.changed());
            if a || b {
                self.doc.edit("move", |s| s.things[i].pos = pos);
            }
        });
        ui.label("Properties");
        for (k, (key, value)) in t.props.iter().enumerate() {
            ui.horizontal(|ui| {
                ui.label(key);
                let mut text = prop_text(value);
                let r = ui.text_edit_singleline(&mut text);
                r.widget_info(|| WidgetInfo::labeled(Role::TextInput, true, format!("Property {key}")));
                if r.changed() {
                    self.doc.edit("property", |s| s.things[i].props[k].1 = parse_prop(&text));
                }
                if ui.small_button("Remove").on_hover_text("Remove the property").clicked() {
                    self.doc.edit("remove property", |s| {
                        s.things[i].props.remove(k);
                    });
                }
            });
        }
        ui.horizontal(|ui| {
            let r = ui.add(egui::TextEdit::singleline(&mut self.new_key).desired_width(70.0).hint_text("key"));
            r.widget_info(|| WidgetInfo::labeled(Role::TextInput, true, "New property key"));
            let r = ui.add(egui::TextEdit::singleline(&mut self.new_value).desired_width(70.0).hint_text("value"));
            r.widget_info(|| WidgetInfo::labeled(Role::TextInput, true, "New property value"));
            let key = self.new_key.trim().to_string();
            let ok = !key.is_empty() && key != "interactor" && !t.props.iter().any(|(k, _)| *k == key);
            if ui.add_enabled(ok, egui::Button::new("Add property")).clicked() {
                let v = parse_prop(&self.new_value);
                self.doc.edit("add property", |s| {
                    s.things[i].props.push((key, v));
                    s.things[i].props.sort_by(|a, b| a.0.cmp(&b.0));
                });
                self.new_key.clear();
                self.new_value.clear();
            }
        });
        let mut on = t.interactor.is_some();
        if ui.checkbox(&mut on, "Interactors").on_hover_text("Particles attached to it, reporting contacts").changed() {
            self.doc.edit("interactors", |s| {
                s.things[i].interactor = on.then(|| InteractorDef {
                    radius: 4.0,
                    material: "interactor".into(),
                    velocity: Vec2::ZERO,
                    period: None,
                })
            });
        }
    }

    fn stage_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Stage");
        let s = self.doc.stage.clone();
        ui.horizontal(|ui| {
            ui.label("Stage name");
            let mut text = s.name.clone();
            let r = ui.text_edit_singleline(&mut text);
            name(&r, Role::TextInput, "Stage name");
            if r.changed() {
                self.doc.edit("stage name", |st| st.name = text);
            }
        });
        ui.label(format!("{} × {} px, {} terrain operations", s.width, s.height, s.terrain.len()));
        let mut seed = s.settings.seed;
        let mut substeps = s.settings.substeps;
        ui.horizontal(|ui| {
            ui.label("Seed");
            let r = ui.add(egui::DragValue::new(&mut seed));
            name(&r, Role::SpinButton, "Stage seed");
            if r.changed() {
                self.doc.edit("seed", |st| st.settings.seed = seed.min(i64::MAX as u64));
            }
            ui.label("Substeps");
            let r = ui.add(egui::DragValue::new(&mut substeps).range(1..=16));
            name(&r, Role::SpinButton, "Substeps");
            if r.changed() {
                self.doc.edit("substeps", |st| st.settings.substeps = substeps);
            }
        });
        egui::CollapsingHeader::new("Materials and reactions").show(ui, |ui| {
            if let Ok(t) = stage::world::table(&s) {
                for (_, m) in t.iter() {
                    ui.horizontal(|ui| {
                        let [r, g, b] = m.color;
                        let (rect, _) = ui.allocate_exact_size(UVec2::splat(12.0), Sense::hover());
                        ui.painter().rect_filled(rect, 2.0, Color32::from_rgb(r, g, b));
                        ui.label(format!("{} ({:?}, mass {}, {}°)", m.name, m.category, m.mass, m.temperature));
                    });
                }
            }
            let mut std = s.standard_reactions;
            if ui.checkbox(&mut std, "Shipped reactions").changed() {
                self.doc.edit("reactions", |st| st.standard_reactions = std);
            }
            for r in &s.reactions {
                ui.label(format!(
                    "{} + {} -> {} / {}",
                    r.a,
                    r.touching.as_deref().unwrap_or("—"),
                    r.a_into.as_deref().unwrap_or("—"),
                    r.b_into.as_deref().unwrap_or("—")
                ));
            }
        });
    }

    fn status(&mut self, ui: &mut egui::Ui) {
        let fps = {
            let mut v: Vec<f64> = self.frame_times.iter().copied().collect();
            v.sort_by(|a, b| a.total_cmp(b));
            v.get(v.len() / 2).map_or(0.0, |m| 1000.0 / m.max(1e-3))
        };
        ui.horizontal_wrapped(|ui| {
            ui.label(format!("frame {}", self.rt.frames));
            if let Some(sim) = &self.rt.sim {
                ui.label(format!("{} particles", sim.particles().len()));
            }
            ui.label(format!("step {:.2} ms · render {:.2} ms · {:.0} FPS", self.rt.step_ms, self.rt.render_ms, fps));
            if let Some(c) = self.cursor {
                ui.label(format!("x {:.1} y {:.1}", c.x, c.y));
            }
            if let Some(m) = &self.message {
                ui.colored_label(Color32::from_rgb(240, 200, 90), m);
            }
            if let Some(e) = &self.rt.error {
                ui.colored_label(Color32::from_rgb(240, 110, 100), e);
            }
        });
        let Some(sim) = &self.rt.sim else { return };
        ui.horizontal_wrapped(|ui| {
            for (j, ms) in Job::ALL.iter().zip(sim.timing().job_ms) {
                ui.colored_label(job_color(*j), format!("{} {:.2} ms", j.name(), ms));
            }
            let counts = sim.material_counts();
            for ((_, m), n) in sim.materials().iter().zip(counts) {
                if *n > 0 {
                    ui.label(format!("{} {}", m.name, n));
                }
            }
            let ev = sim.event_counts();
            ui.label(format!("events: motion {} · contacts {}/{}", ev.motion, ev.contact_begin, ev.contact_end));
        });
        // The SPU timeline of the last frame: one lane per worker, one colour per job.
        let packets = &sim.timing().packets;
        let workers = packets.iter().map(|p| p.worker as usize + 1).max().unwrap_or(1).max(sim.settings().workers);
        let end = packets.iter().map(|p| p.end_ns).max().unwrap_or(1).max(1) as f32;
        let lane = 12.0;
        let (rect, resp) =
            ui.allocate_exact_size(UVec2::new(ui.available_width(), lane * workers as f32 + 4.0), Sense::hover());
        resp.widget_info(|| WidgetInfo::labeled(Role::Image, true, "SPU timeline"));
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 2.0, Color32::from_gray(24));
        for p in packets {
            let y = rect.top() + 2.0 + p.worker as f32 * lane;
            let x0 = rect.left() + rect.width() * p.start_ns as f32 / end;
            let x1 = (rect.left() + rect.width() * p.end_ns as f32 / end).max(x0 + 1.0);
            painter.rect_filled(
                URect::from_min_max(Pos2::new(x0, y), Pos2::new(x1, y + lane - 2.0)),
                1.0,
                job_color(p.job),
            );
        }
    }

    fn canvas(&mut self, ui: &mut egui::Ui) {
        let avail = ui.available_size();
        let (rect, resp) = ui.allocate_exact_size(avail, Sense::click_and_drag());
        resp.widget_info(|| WidgetInfo::labeled(Role::Canvas, true, "Canvas"));
        let (sw, sh) = (self.doc.stage.width as f32, self.doc.stage.height as f32);
        // In fit mode the stage follows the canvas's size (window resizes, panels settling);
        // zooming or panning leaves it.
        if self.fit {
            self.zoom = (rect.width() / sw).min(rect.height() / sh).max(0.05);
            self.centre = Vec2::new(sw * 0.5, sh * 0.5);
        }
        let to_screen = |p: Vec2, zoom: f32, centre: Vec2| {
            rect.center() + UVec2::new((p.x - centre.x) * zoom, (p.y - centre.y) * zoom)
        };
        let (zoom, centre) = (self.zoom, self.centre);
        let to_stage = |q: Pos2| {
            let d = q - rect.center();
            Vec2::new(centre.x + d.x / zoom, centre.y + d.y / zoom)
        };
        // Zoom on the wheel around the cursor, pan with the right or middle button.
        if resp.hovered() {
            let scroll = ui.ctx().input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0
                && let Some(h) = resp.hover_pos()
            {
                let before = to_stage(h);
                self.fit = false;
                self.zoom = (self.zoom * (1.0 + scroll * 0.002)).clamp(0.1, 64.0);
                let d = h - rect.center();
                self.centre = before - Vec2::new(d.x / self.zoom, d.y / self.zoom);
            }
        }
        if resp.dragged_by(egui::PointerButton::Secondary) || resp.dragged_by(egui::PointerButton::Middle) {
            let d = resp.drag_delta();
            self.fit = false;
            self.centre -= Vec2::new(d.x / self.zoom, d.y / self.zoom);
        }
        let (zoom, centre) = (self.zoom, self.centre);
        let to_stage = |q: Pos2| {
            let d = q - rect.center();
            Vec2::new(centre.x + d.x / zoom, centre.y + d.y / zoom)
        };
        self.cursor = resp.hover_pos().map(to_stage);

        // The picture.
        if let Some(f) = self.rt.frame()
            && (self.tex.is_none() || self.tex_serial != self.rt.frame_serial)
        {
            let img = egui::ColorImage::from_rgba_unmultiplied([f.width, f.height], &f.rgba);
            match &mut self.tex {
                Some(t) => t.set(img, egui::TextureOptions::LINEAR),
                None => self.tex = Some(ui.ctx().load_texture("stage-frame", img, egui::TextureOptions::LINEAR)),
            }
            self.tex_serial = self.rt.frame_serial;
        }
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(12));
        let stage_rect =
            URect::from_min_max(to_screen(Vec2::ZERO, zoom, centre), to_screen(Vec2::new(sw, sh), zoom, centre));
        if let Some(t) = &self.tex {
            painter.image(t.id(), stage_rect, URect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
        }
        painter.rect_stroke(stage_rect, 0.0, Stroke::new(1.0, Color32::from_gray(90)), StrokeKind::Outside);
        // A 32-px grid when zoomed in.
        if zoom >= 3.0 {
            let grid = Stroke::new(1.0, Color32::from_white_alpha(18));
            let mut x = 0.0;
            while x <= sw {
                painter.line_segment(
                    [to_screen(Vec2::new(x, 0.0), zoom, centre), to_screen(Vec2::new(x, sh), zoom, centre)],
                    grid,
                );
                x += 32.0;
            }
            let mut y = 0.0;
            while y <= sh {
                painter.line_segment(
                    [to_screen(Vec2::new(0.0, y), zoom, centre), to_screen(Vec2::new(sw, y), zoom, centre)],
                    grid,
                );
                y += 32.0;
            }
        }
        // Things and emitters.
        for (i, t) in self.doc.stage.things.iter().enumerate() {
            let c = match t.kind {
                ThingKind::PlayerStart => Color32::from_rgb(90, 230, 120),
                ThingKind::Enemy => Color32::from_rgb(240, 90, 90),
                ThingKind::Pickup => Color32::from_rgb(250, 220, 80),
                ThingKind::Object => Color32::from_rgb(200, 160, 250),
            };
            let p = to_screen(t.pos, zoom, centre);
            painter.circle_filled(p, 5.0, c);
            if self.selected == Some(Selection::Thing(i)) {
                painter.circle_stroke(p, 8.0, Stroke::new(2.0, Color32::WHITE));
            }
        }
        for (i, e) in self.doc.stage.emitters.iter().enumerate() {
            let p = to_screen(e.pos, zoom, centre);
            painter.arrow(
                p,
                UVec2::new(e.velocity.x, e.velocity.y).normalized() * 14.0,
                Stroke::new(2.0, Color32::from_rgb(120, 200, 255)),
            );
            if self.selected == Some(Selection::Emitter(i)) {
                painter.circle_stroke(p, 8.0, Stroke::new(2.0, Color32::WHITE));
            }
        }
        // The tool at work.
        let pointer = resp.interact_pointer_pos().map(to_stage);
        let primary = !resp.dragged_by(egui::PointerButton::Secondary) && !resp.dragged_by(egui::PointerButton::Middle);
        if resp.drag_started() && primary {
            self.stroke.clear();
            if let Some(p) = pointer {
                self.stroke.push(p);
                if self.tool == Tool::Select {
                    self.selected = self.pick(p);
                    self.moving = Some(p);
                }
            }
        }
        if resp.dragged()
            && primary
            && let Some(p) = pointer
            && self.stroke.last().is_none_or(|q| (*q - p).length() >= 0.75)
        {
            self.stroke.push(p);
        }
        if !self.stroke.is_empty() {
            let col = Color32::from_rgba_unmultiplied(255, 255, 255, 140);
            let pts: Vec<Pos2> = self.stroke.iter().map(|p| to_screen(*p, zoom, centre)).collect();
            match self.tool {
                Tool::Fluid => {
                    if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
                        painter.rect_stroke(
                            URect::from_two_pos(*a, *b),
                            0.0,
                            Stroke::new(1.5, col),
                            StrokeKind::Middle,
                        );
                    }
                }
                _ => {
                    for w in pts.windows(2) {
                        painter.line_segment([w[0], w[1]], Stroke::new((self.tools.radius * zoom * 2.0).max(1.0), col));
                    }
                }
            }
        }
        if resp.drag_stopped() && primary {
            let pts = std::mem::take(&mut self.stroke);
            match self.tool {
                Tool::Brush => self.brush_stroke(pts, false),
                Tool::Erase => self.brush_stroke(pts, true),
                Tool::Template => self.place_template(pts),
                Tool::Fluid => self.pour_path(&pts),
                Tool::Select => {
                    if let (Some(Selection::Thing(i)), Some(from), Some(&to)) =
                        (self.selected, self.moving.take(), pts.last())
                    {
                        let d = to - from;
                        if d.length() > 0.0 && i < self.doc.stage.things.len() {
                            self.doc.edit("move", |s| s.things[i].pos += d);
                        }
                    }
                }
                _ => {}
            }
        }
        if resp.clicked()
            && let Some(p) = resp.interact_pointer_pos().map(to_stage)
        {
            match self.tool {
                Tool::Brush => self.brush_stroke(vec![p], false),
                Tool::Erase => self.brush_stroke(vec![p], true),
                Tool::Template => self.place_template(vec![p]),
                Tool::Emitter => self.place_emitter(p),
                Tool::Item => self.place_thing(p),
                Tool::Select => self.selected = self.pick(p),
                Tool::Fluid => {}
            }
        }
    }

    fn dialogs(&mut self, ctx: &egui::Context) {
        let Some(mut d) = self.dialog.take() else { return };
        let mut keep = true;
        let open = matches!(d, Dialog::Open(_));
        match &mut d {
            Dialog::Open(path_text) | Dialog::SaveAs(path_text) => {
                egui::Window::new(if open { "Open stage" } else { "Save stage as" }).collapsible(false).show(
                    ctx,
                    |ui| {
                        ui.horizontal(|ui| {
                            ui.label("Path");
                            let r = ui.text_edit_singleline(path_text);
                            name(&r, Role::TextInput, "Stage path");
                        });
                        ui.horizontal(|ui| {
                            if ui.button(if open { "Open this file" } else { "Save to this file" }).clicked() {
                                let p = PathBuf::from(path_text.trim());
                                if open {
                                    self.open(&p);
                                } else {
                                    self.save_to(&p);
                                }
                                keep = false;
                            }
                            if ui.button("Cancel").clicked() {
                                keep = false;
                            }
                        });
                    },
                );
            }
            Dialog::Discard(then) => {
                let then = then.clone();
                egui::Window::new("Unsaved changes").collapsible(false).show(ctx, |ui| {
                    ui.label("The stage has changes that are not saved.");
                    ui.horizontal(|ui| {
                        if ui.button("Save first").clicked() {
                            self.save();
                            keep = false;
                            if !self.doc.dirty() {
                                self.then(then.clone(), ctx);
                            }
                        }
                        if ui.button("Discard").clicked() {
                            keep = false;
                            recovery::forget(&self.recovery_path);
                            self.then(then.clone(), ctx);
                        }
                        if ui.button("Cancel").clicked() {
                            keep = false;
                        }
                    });
                });
            }
            Dialog::Recover(text) => {
                let text = text.clone();
                egui::Window::new("Recover unsaved work").collapsible(false).show(ctx, |ui| {
                    ui.label("caldera found a stage that was not saved when it last stopped.");
                    ui.horizontal(|ui| {
                        if ui.button("Recover").clicked() {
                            match stage::from_str(&self.recovery_path, &text) {
                                Ok(s) => {
                                    self.doc = Document::new(s);
                                    self.doc.revision = 1;
                                    self.rt.set_file(None);
                                    self.rt.reset(&self.doc.stage, self.doc.revision);
                                    self.message = Some("recovered; save it under a name".into());
                                }
                                Err(e) => self.message = Some(e.to_string()),
                            }
                            keep = false;
                        }
                        if ui.button("Discard recovery").clicked() {
                            recovery::forget(&self.recovery_path);
                            keep = false;
                        }
                    });
                });
            }
            Dialog::Help => {
                egui::Window::new("Shortcuts").collapsible(false).show(ctx, |ui| {
                    egui::Grid::new("keys").show(ui, |ui| {
                        for t in Tool::ALL {
                            ui.label(format!("{:?}", t.key()));
                            ui.label(t.label());
                            ui.end_row();
                        }
                        for (k, what) in [
                            ("Space", "run / pause"),
                            ("Ctrl+Z", "undo"),
                            ("Ctrl+Shift+Z, Ctrl+Y", "redo"),
                            ("Ctrl+S", "save"),
                            ("Ctrl+O", "open"),
                            ("Ctrl+N", "new stage"),
                            ("Delete", "remove the selection"),
                            ("Wheel / right drag", "zoom / pan"),
                            ("F1", "this help"),
                        ] {
                            ui.label(k);
                            ui.label(what);
                            ui.end_row();
                        }
                    });
                    if ui.button("Close").clicked() {
                        keep = false;
                    }
                });
            }
            Dialog::Changed => {
                egui::Window::new("Changed on disk").collapsible(false).show(ctx, |ui| {
                    ui.label("The stage file changed on disk, and you have unsaved edits.");
                    ui.horizontal(|ui| {
                        if ui.button("Reload from disk").clicked() {
                            if let Some(p) = self.doc.path.clone() {
                                self.open_now(&p);
                            }
                            keep = false;
                        }
                        if ui.button("Keep mine").clicked() {
                            keep = false;
                        }
                    });
                });
            }
        }
        if keep && self.dialog.is_none() {
            self.dialog = Some(d);
        }
    }

    fn then(&mut self, then: Then, ctx: &egui::Context) {
        match then {
            Then::New => self.new_now(),
            Then::Open(p) => self.open_now(&p),
            Then::Close => {
                self.allow_close = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }
}

impl eframe::App for EditorApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        EditorApp::logic(self, ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        EditorApp::ui(self, ui);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        if self.doc.dirty() {
            let _ = recovery::write(&self.recovery_path);
        }
    }
}
