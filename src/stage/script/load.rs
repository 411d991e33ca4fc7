//! Script → stage: compile and run a stage script in the sandbox, with a small registered API
//! that builds the stage. Every value is checked where it is given (finite, in range, a known
//! material, template or key), and every error comes back as `file:line:col: message`.

use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

use glam::Vec2;
use rhai::{Dynamic, EvalAltResult, ImmutableString, Map, NativeCallContext, Position};

use super::engine::{Limits, sandboxed};
use crate::fluid::MaterialTable;
use crate::stage::StageError;
use crate::stage::model::*;
use crate::stitch::{Placement, Target};
use crate::template::Flip;

type R<T> = Result<T, Box<EvalAltResult>>;

/// Largest coordinate a stage accepts, px (either sign).
pub const MAX_COORD: f32 = 1e5;
/// Most points in one stroke, region or polygon.
pub const MAX_POINTS: usize = 65_536;

fn fail<T>(pos: Position, msg: impl Into<String>) -> R<T> {
    Err(Box::new(EvalAltResult::ErrorRuntime(Dynamic::from(msg.into()), pos)))
}

fn number(pos: Position, what: &str, v: &Dynamic) -> R<f32> {
    let x = if let Ok(f) = v.as_float() {
        f
    } else if let Ok(i) = v.as_int() {
        i as f32
    } else {
        return fail(pos, format!("{what} must be a number, not {}", v.type_name()));
    };
    if !x.is_finite() {
        return fail(pos, format!("{what} is {x}; it must be a finite number"));
    }
    Ok(x)
}

fn ranged(pos: Position, what: &str, v: &Dynamic, lo: f32, hi: f32) -> R<f32> {
    let x = number(pos, what, v)?;
    if !(lo..=hi).contains(&x) {
        return fail(pos, format!("{what} is {x}; it must lie in {lo}..={hi}"));
    }
    Ok(x)
}

fn coord(pos: Position, what: &str, v: &Dynamic) -> R<f32> {
    ranged(pos, what, v, -MAX_COORD, MAX_COORD)
}

fn integer(pos: Position, what: &str, v: &Dynamic, lo: i64, hi: i64) -> R<i64> {
    match v.as_int() {
        Ok(i) if (lo..=hi).contains(&i) => Ok(i),
        Ok(i) => fail(pos, format!("{what} is {i}; it must lie in {lo}..={hi}")),
        Err(t) => fail(pos, format!("{what} must be a whole number, not {t}")),
    }
}

fn text(pos: Position, what: &str, v: &Dynamic) -> R<String> {
    match v.clone().into_immutable_string() {
        Ok(s) => Ok(s.to_string()),
        Err(t) => fail(pos, format!("{what} must be a string, not {t}")),
    }
}

fn point(pos: Position, what: &str, v: &Dynamic) -> R<Vec2> {
    let Some(a) = v.read_lock::<rhai::Array>() else {
        return fail(pos, format!("{what} must be a point [x, y], not {}", v.type_name()));
    };
    if a.len() != 2 {
        return fail(pos, format!("{what} must be a point [x, y], not an array of {}", a.len()));
    }
    Ok(Vec2::new(coord(pos, &format!("{what} x"), &a[0])?, coord(pos, &format!("{what} y"), &a[1])?))
}

fn points(pos: Position, what: &str, v: &Dynamic, min: usize) -> R<Vec<Vec2>> {
    let Some(a) = v.read_lock::<rhai::Array>() else {
        return fail(pos, format!("{what} must be an array of points [[x, y], ...], not {}", v.type_name()));
    };
    if a.len() < min || a.len() > MAX_POINTS {
        return fail(pos, format!("{what} has {} points; it needs {min}..={MAX_POINTS}", a.len()));
    }
    a.iter().enumerate().map(|(i, p)| point(pos, &format!("{what} point {}", i + 1), p)).collect()
}

/// The options map of a call, read key by key; keys never read are refused at the end.
struct Opts<'a> {
    pos: Position,
    what: &'a str,
    map: Map,
    known: Vec<&'static str>,
}

impl<'a> Opts<'a> {
    fn new(pos: Position, what: &'a str, map: Map) -> Self {
        Opts { pos, what, map, known: Vec::new() }
    }
    fn take(&mut self, key: &'static str) -> Option<Dynamic> {
        self.known.push(key);
        self.map.remove(key)
    }
    fn f32(&mut self, key: &'static str, lo: f32, hi: f32) -> R<Option<f32>> {
        let what = format!("{} {key}", self.what);
        self.take(key).map(|v| ranged(self.pos, &what, &v, lo, hi)).transpose()
    }
    fn int(&mut self, key: &'static str, lo: i64, hi: i64) -> R<Option<i64>> {
        let what = format!("{} {key}", self.what);
        self.take(key).map(|v| integer(self.pos, &what, &v, lo, hi)).transpose()
    }
    fn string(&mut self, key: &'static str) -> R<Option<String>> {
        let what = format!("{} {key}", self.what);
        self.take(key).map(|v| text(self.pos, &what, &v)).transpose()
    }
    fn point(&mut self, key: &'static str) -> R<Option<Vec2>> {
        let what = format!("{} {key}", self.what);
        self.take(key).map(|v| point(self.pos, &what, &v)).transpose()
    }
    fn bool(&mut self, key: &'static str) -> R<Option<bool>> {
        let pos = self.pos;
        let what = format!("{} {key}", self.what);
        self.take(key)
            .map(|v| v.as_bool().or_else(|t| fail(pos, format!("{what} must be true or false, not {t}"))))
            .transpose()
    }
    fn finish(self) -> R<()> {
        if let Some(k) = self.map.keys().next() {
            return fail(
                self.pos,
                format!("unknown key '{k}' in the {} options (known: {})", self.what, self.known.join(", ")),
            );
        }
        Ok(())
    }
}

/// What the script has built so far.
struct Builder {
    stage: Option<Stage>,
    /// The materials known at this point of the script (shipped, then the stage's).
    table: MaterialTable,
}

impl Builder {
    fn stage(&mut self, pos: Position) -> R<&mut Stage> {
        match self.stage.as_mut() {
            Some(s) => Ok(s),
            None => fail(pos, "the script must begin with stage(name, width, height)"),
        }
    }

    fn fluid(&self, pos: Position, what: &str, name: &str) -> R<String> {
        if self.table.by_name(name).is_some() {
            return Ok(name.to_string());
        }
        let known: Vec<&str> = self.table.iter().map(|(_, m)| m.name.as_str()).collect();
        fail(pos, format!("unknown {what} '{name}' (known: {})", known.join(", ")))
    }
}

fn terrain_material(pos: Position, name: &str) -> R<String> {
    match crate::terrain::material::from_name(name) {
        Some(id) if id != crate::terrain::material::FREE => Ok(name.to_string()),
        _ => {
            let known: Vec<&str> = crate::terrain::material::all().map(|(_, n)| n).collect();
            fail(pos, format!("unknown terrain material '{name}' (known: {})", known.join(", ")))
        }
    }
}

fn template_name(pos: Position, name: &str) -> R<String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
    if !ok {
        return fail(pos, format!("template name '{name}' must be 1-64 of a-z, 0-9, - and _ (a file in templates/)"));
    }
    Ok(name.to_string())
}

fn thing_name(pos: Position, name: &str) -> R<String> {
    if name.chars().count() > 256 {
        return fail(pos, "a name may have at most 256 characters");
    }
    Ok(name.to_string())
}

fn color(pos: Position, what: &str, s: &str) -> R<[u8; 3]> {
    let hex = s.strip_prefix('#').filter(|h| h.len() == 6 && h.chars().all(|c| c.is_ascii_hexdigit()));
    let Some(h) = hex else { return fail(pos, format!("{what} '{s}' must be a colour like \"#3070e0\"")) };
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).unwrap_or(0);
    Ok([byte(0), byte(2), byte(4)])
}

/// Loads the stage script at `path`.
pub fn load(path: &Path) -> Result<Stage, StageError> {
    let limits = Limits::default();
    let meta = std::fs::metadata(path).map_err(|source| StageError::Read { file: path.to_path_buf(), source })?;
    if meta.len() > limits.max_bytes {
        return Err(StageError::TooLarge { file: path.to_path_buf(), size: meta.len(), max: limits.max_bytes });
    }
    let bytes = crate::capped_read::read_capped(path, limits.max_bytes, "a stage script")
        .map_err(|source| StageError::Read { file: path.to_path_buf(), source })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let before = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let col = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
        StageError::Script { file: path.to_path_buf(), line, col, message: "the file is not UTF-8 text".into() }
    })?;
    from_str(path, &text)
}

/// Loads a stage from script text; `file` names it in errors.
pub fn from_str(file: &Path, text: &str) -> Result<Stage, StageError> {
    let limits = Limits::default();
    if text.len() as u64 > limits.max_bytes {
        return Err(StageError::TooLarge { file: file.to_path_buf(), size: text.len() as u64, max: limits.max_bytes });
    }
    let b = Rc::new(RefCell::new(Builder { stage: None, table: MaterialTable::standard() }));
    let mut engine = sandboxed(limits);
    register(&mut engine, &b);
    let at = |pos: Position, message: String| StageError::Script {
        file: file.to_path_buf(),
        line: pos.line().unwrap_or(1),
        col: pos.position().unwrap_or(1),
        message,
    };
    let ast = engine.compile(text).map_err(|e| at(e.position(), e.err_type().to_string()))?;
    engine.run_ast(&ast).map_err(|e| {
        let (pos, message) = describe(&e, &limits);
        at(pos, message)
    })?;
    drop(engine);
    let b = Rc::try_unwrap(b).map_err(|_| StageError::Incomplete {
        file: file.to_path_buf(),
        message: "internal: the engine outlived the script".into(),
    })?;
    b.into_inner().stage.ok_or_else(|| StageError::Incomplete {
        file: file.to_path_buf(),
        message: "no stage(name, width, height) statement: this is not a stage script".into(),
    })
}

/// The innermost error's place and a message a designer can act on.
fn describe(e: &EvalAltResult, limits: &Limits) -> (Position, String) {
    let inner = e.unwrap_inner();
    let pos = if inner.position().is_none() { e.position() } else { inner.position() };
    let message = match inner {
        EvalAltResult::ErrorRuntime(v, _) => v.to_string(),
        EvalAltResult::ErrorTooManyOperations(_) => {
            format!("the script ran more than {} operations and was stopped (an endless loop?)", limits.operations)
        }
        EvalAltResult::ErrorStackOverflow(_) => {
            format!("functions call each other deeper than {} levels (runaway recursion?)", limits.call_levels)
        }
        EvalAltResult::ErrorTerminated(v, _) => v.to_string(),
        EvalAltResult::ErrorDataTooLarge(what, _) => format!("{what} grew past its limit"),
        other => {
            let s = other.to_string();
            // Rhai appends " (line L, position P)"; the place is already in front.
            match s.rfind(" (line ") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    };
    (pos, message)
}

fn register(engine: &mut rhai::Engine, b: &Rc<RefCell<Builder>>) {
    engine.register_type_with_name::<Target>("Target");

    let s = b.clone();
    engine.register_fn("stage", move |ctx: NativeCallContext, name: Dynamic, w: Dynamic, h: Dynamic| -> R<()> {
        let pos = ctx.call_position();
        let mut s = s.borrow_mut();
        if s.stage.is_some() {
            return fail(pos, "stage(...) is given twice");
        }
        let name = text(pos, "the stage name", &name)?;
        if name.chars().count() > 256 {
            return fail(pos, "a stage name may have at most 256 characters");
        }
        let w = integer(pos, "the stage width", &w, 16, crate::terrain::MAX_SIDE as i64)?;
        let h = integer(pos, "the stage height", &h, 16, crate::terrain::MAX_SIDE as i64)?;
        s.stage = Some(Stage { width: w as u32, height: h as u32, ..Stage::new(&name) });
        Ok(())
    });

    let s = b.clone();
    engine.register_fn("describe", move |ctx: NativeCallContext, text: ImmutableString| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        let st = bd.stage(pos)?;
        if text.chars().count() > 4096 {
            return fail(pos, "a description may have at most 4096 characters");
        }
        st.description = text.to_string();
        Ok(())
    });

    let s = b.clone();
    engine.register_fn("settings", move |ctx: NativeCallContext, m: Map| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        let st = bd.stage(pos)?;
        let mut o = Opts::new(pos, "settings", m);
        let d = st.settings;
        let g = o.point("gravity")?.unwrap_or(d.gravity);
        if g.length() > 1e5 {
            return fail(pos, "settings gravity is stronger than 100000 px/s²");
        }
        st.settings = StageSettings {
            gravity: g,
            substeps: o.int("substeps", 1, 16)?.map_or(d.substeps, |v| v as u32),
            workers: o.int("workers", 1, 64)?.map_or(d.workers, |v| v as u32),
            cell_size: o.f32("cell_size", 1.0, 64.0)?.unwrap_or(d.cell_size),
            seed: o.int("seed", 0, i64::MAX)?.map_or(d.seed, |v| v as u64),
        };
        o.finish()
    });

    let s = b.clone();
    engine.register_fn("material", move |ctx: NativeCallContext, name: ImmutableString, m: Map| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        bd.stage(pos)?;
        let mut o = Opts::new(pos, "material", m);
        let base = o.string("base")?.unwrap_or_else(|| name.to_string());
        let base = bd.fluid(pos, "base material", &base)?;
        let mut def = MaterialDef { name: name.to_string(), base, ..Default::default() };
        def.radius = o.f32("radius", 0.05, 4.0)?;
        def.mass = o.f32("mass", 0.01, 100.0)?;
        def.gravity_scale = o.f32("gravity_scale", -10.0, 10.0)?;
        def.damping = o.f32("damping", 0.0, 1.0)?;
        def.heat_capacity = o.f32("heat_capacity", 0.0, 1e3)?;
        def.conductivity = o.f32("conductivity", 0.0, 1.0)?;
        def.temperature = o.f32("temperature", -1e4, 1e4)?;
        def.lifetime = o.f32("lifetime", 1.0, 1e7)?;
        if let Some(c) = o.string("color")? {
            def.color = Some(color(pos, "material color", &c)?);
        }
        o.finish()?;
        if def.name.is_empty() || def.name.chars().count() > 64 {
            return fail(pos, "a material name needs 1 to 64 characters");
        }
        let m = apply_material(&bd.table, &def)
            .map_err(|e| fail::<()>(pos, format!("material '{}': {e}", def.name)).unwrap_err())?;
        let res = match bd.table.by_name(&def.name) {
            Some(id) => bd.table.set(id, m),
            None => bd.table.add(m).map(|_| ()),
        };
        res.or_else(|e| fail(pos, format!("material '{}': {e}", def.name)))?;
        bd.stage(pos)?.materials.push(def);
        Ok(())
    });

    let s = b.clone();
    engine.register_fn("standard_reactions", move |ctx: NativeCallContext, on: bool| -> R<()> {
        let pos = ctx.call_position();
        s.borrow_mut().stage(pos)?.standard_reactions = on;
        Ok(())
    });

    let s = b.clone();
    engine.register_fn("reaction", move |ctx: NativeCallContext, m: Map| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        bd.stage(pos)?;
        let mut o = Opts::new(pos, "reaction", m);
        let Some(a) = o.string("a")? else { return fail(pos, "a reaction needs a: the material that reacts") };
        let mut r = ReactionDef { a: bd.fluid(pos, "material", &a)?, ..Default::default() };
        r.touching = o.string("touching")?.map(|v| bd.fluid(pos, "material", &v)).transpose()?;
        r.above = o.f32("above", -1e6, 1e6)?;
        r.below = o.f32("below", -1e6, 1e6)?;
        r.a_into = o.string("a_into")?.map(|v| bd.fluid(pos, "material", &v)).transpose()?;
        r.b_into = o.string("b_into")?.map(|v| bd.fluid(pos, "material", &v)).transpose()?;
        r.spawn = o.string("spawn")?.map(|v| bd.fluid(pos, "material", &v)).transpose()?;
        r.chance = o.f32("chance", 0.0, 1.0)?.unwrap_or(1.0);
        o.finish()?;
        if r.b_into.is_some() && r.touching.is_none() {
            return fail(pos, "b_into needs touching: the material that changes with a");
        }
        if r.touching.is_none() && r.above.is_none() && r.below.is_none() {
            return fail(pos, "a reaction needs a condition: touching, above or below");
        }
        bd.stage(pos)?.reactions.push(r);
        Ok(())
    });

    let s = b.clone();
    engine.register_fn("melt", move |ctx: NativeCallContext, m: Map| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        bd.stage(pos)?;
        let mut o = Opts::new(pos, "melt", m);
        let terrain = terrain_material(pos, &o.string("terrain")?.unwrap_or_else(|| "ice".into()))?;
        let above = o.f32("above", -1e6, 1e6)?.unwrap_or(300.0);
        let into = bd.fluid(pos, "material", &o.string("into")?.unwrap_or_else(|| "water".into()))?;
        let cost = o.f32("cost", 0.0, 1e6)?.unwrap_or(120.0);
        o.finish()?;
        bd.stage(pos)?.terrain_rules.push(TerrainRuleDef::Melt { terrain, above, into, cost });
        Ok(())
    });

    let s = b.clone();
    engine.register_fn("bake", move |ctx: NativeCallContext, m: Map| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        bd.stage(pos)?;
        let mut o = Opts::new(pos, "bake", m);
        let material = bd.fluid(pos, "material", &o.string("material")?.unwrap_or_else(|| "rock".into()))?;
        let terrain = terrain_material(pos, &o.string("terrain")?.unwrap_or_else(|| "rock".into()))?;
        let chance = o.f32("chance", 0.0, 1.0)?.unwrap_or(0.01);
        o.finish()?;
        bd.stage(pos)?.terrain_rules.push(TerrainRuleDef::Bake { material, terrain, chance });
        Ok(())
    });

    // Terrain.
    let s = b.clone();
    engine.register_fn(
        "rect",
        move |ctx: NativeCallContext, m: ImmutableString, x: Dynamic, y: Dynamic, w: Dynamic, h: Dynamic| -> R<()> {
            let pos = ctx.call_position();
            let material = Some(terrain_material(pos, &m)?);
            let op = rect_op(pos, material, &x, &y, &w, &h)?;
            s.borrow_mut().stage(pos)?.terrain.push(op);
            Ok(())
        },
    );
    let s = b.clone();
    engine.register_fn(
        "erase_rect",
        move |ctx: NativeCallContext, x: Dynamic, y: Dynamic, w: Dynamic, h: Dynamic| -> R<()> {
            let pos = ctx.call_position();
            let op = rect_op(pos, None, &x, &y, &w, &h)?;
            s.borrow_mut().stage(pos)?.terrain.push(op);
            Ok(())
        },
    );
    let s = b.clone();
    engine.register_fn("brush", move |ctx: NativeCallContext, m: ImmutableString, r: Dynamic, pts: Dynamic| -> R<()> {
        let pos = ctx.call_position();
        let material = Some(terrain_material(pos, &m)?);
        let radius = ranged(pos, "the brush radius", &r, 0.5, 256.0)?;
        let points = points(pos, "the brush stroke", &pts, 1)?;
        s.borrow_mut().stage(pos)?.terrain.push(TerrainOp::Brush { material, radius, points });
        Ok(())
    });
    let s = b.clone();
    engine.register_fn("erase_brush", move |ctx: NativeCallContext, r: Dynamic, pts: Dynamic| -> R<()> {
        let pos = ctx.call_position();
        let radius = ranged(pos, "the brush radius", &r, 0.5, 256.0)?;
        let points = points(pos, "the brush stroke", &pts, 1)?;
        s.borrow_mut().stage(pos)?.terrain.push(TerrainOp::Brush { material: None, radius, points });
        Ok(())
    });
    engine.register_fn("stroke", |ctx: NativeCallContext, pts: Dynamic| -> R<Target> {
        Ok(Target::Stroke(points(ctx.call_position(), "the stroke", &pts, 2)?))
    });
    engine.register_fn("region", |ctx: NativeCallContext, pts: Dynamic| -> R<Target> {
        Ok(Target::Region(points(ctx.call_position(), "the region", &pts, 3)?))
    });
    engine.register_fn("point", |ctx: NativeCallContext, x: Dynamic, y: Dynamic, rot: Dynamic| -> R<Target> {
        let pos = ctx.call_position();
        let p = Vec2::new(coord(pos, "the point x", &x)?, coord(pos, "the point y", &y)?);
        Ok(Target::Point { pos: p, rotation: ranged(pos, "the rotation", &rot, -3600.0, 3600.0)? })
    });
    engine.register_fn("point", |ctx: NativeCallContext, x: Dynamic, y: Dynamic| -> R<Target> {
        let pos = ctx.call_position();
        Ok(Target::Point {
            pos: Vec2::new(coord(pos, "the point x", &x)?, coord(pos, "the point y", &y)?),
            rotation: 0.0,
        })
    });
    let s = b.clone();
    let template = move |ctx: NativeCallContext, name: ImmutableString, target: Target, m: Map| -> R<()> {
        let pos = ctx.call_position();
        let name = template_name(pos, &name)?;
        let mut o = Opts::new(pos, "template", m);
        let seed = o.int("seed", 0, i64::MAX)?.unwrap_or(1) as u64;
        let scale = o.f32("scale", 0.01, 256.0)?.unwrap_or(1.0);
        let flip = match o.string("flip")?.as_deref() {
            None | Some("none") => Flip::NONE,
            Some("x") => Flip { x: true, y: false },
            Some("y") => Flip { x: false, y: true },
            Some("xy") => Flip { x: true, y: true },
            Some(other) => return fail(pos, format!("template flip '{other}' is not none, x, y or xy")),
        };
        let erase = o.bool("erase")?.unwrap_or(false);
        o.finish()?;
        let p = Placement { template: name, target, seed, scale, flip, erase };
        s.borrow_mut().stage(pos)?.terrain.push(TerrainOp::Template(p));
        Ok(())
    };
    let t2 = template.clone();
    engine.register_fn("template", template);
    engine.register_fn("template", move |ctx: NativeCallContext, name: ImmutableString, target: Target| -> R<()> {
        t2(ctx, name, target, Map::new())
    });
    let s = b.clone();
    engine.register_fn(
        "bitmap",
        move |ctx: NativeCallContext, path: ImmutableString, x: Dynamic, y: Dynamic| -> R<()> {
            let pos = ctx.call_position();
            let p = Path::new(path.as_str());
            let safe = p.is_relative()
                && p.components().all(|c| matches!(c, std::path::Component::Normal(_)))
                && p.extension().is_some_and(|e| e == "png");
            if !safe {
                return fail(
                    pos,
                    format!("bitmap '{path}' must be a .png path relative to the stage's folder, without .."),
                );
            }
            let (x, y) = (coord(pos, "the bitmap x", &x)?, coord(pos, "the bitmap y", &y)?);
            s.borrow_mut().stage(pos)?.terrain.push(TerrainOp::Bitmap { path: path.to_string(), x, y });
            Ok(())
        },
    );

    // Fluids.
    let s = b.clone();
    let body = move |pos: Position, m: &str, shape: Shape, opts: Map| -> R<()> {
        let mut bd = s.borrow_mut();
        bd.stage(pos)?;
        let material = bd.fluid(pos, "fluid material", m)?;
        let mut o = Opts::new(pos, "fluid", opts);
        let spacing = o.f32("spacing", 0.25, 64.0)?.unwrap_or(1.0);
        let temperature = o.f32("temperature", -1e4, 1e4)?;
        o.finish()?;
        bd.stage(pos)?.bodies.push(FluidBody { material, shape, spacing, temperature });
        Ok(())
    };
    let (b1, b2, b3) = (body.clone(), body.clone(), body.clone());
    let fluid_rect = move |ctx: NativeCallContext,
                           m: ImmutableString,
                           x: Dynamic,
                           y: Dynamic,
                           w: Dynamic,
                           h: Dynamic,
                           o: Map|
          -> R<()> {
        let pos = ctx.call_position();
        let (x, y, w, h) = rect_dims(pos, &x, &y, &w, &h)?;
        b1(pos, &m, Shape::Rect { x, y, w, h }, o)
    };
    let fr2 = fluid_rect.clone();
    engine.register_fn("fluid_rect", fluid_rect);
    engine.register_fn(
        "fluid_rect",
        move |ctx: NativeCallContext, m: ImmutableString, x: Dynamic, y: Dynamic, w: Dynamic, h: Dynamic| -> R<()> {
            fr2(ctx, m, x, y, w, h, Map::new())
        },
    );
    let fluid_disc =
        move |ctx: NativeCallContext, m: ImmutableString, x: Dynamic, y: Dynamic, r: Dynamic, o: Map| -> R<()> {
            let pos = ctx.call_position();
            let shape = Shape::Disc {
                x: coord(pos, "the disc x", &x)?,
                y: coord(pos, "the disc y", &y)?,
                r: ranged(pos, "the disc radius", &r, 0.0, 4096.0)?,
            };
            b2(pos, &m, shape, o)
        };
    let fd2 = fluid_disc.clone();
    engine.register_fn("fluid_disc", fluid_disc);
    engine.register_fn(
        "fluid_disc",
        move |ctx: NativeCallContext, m: ImmutableString, x: Dynamic, y: Dynamic, r: Dynamic| -> R<()> {
            fd2(ctx, m, x, y, r, Map::new())
        },
    );
    let fluid_polygon = move |ctx: NativeCallContext, m: ImmutableString, pts: Dynamic, o: Map| -> R<()> {
        let pos = ctx.call_position();
        b3(pos, &m, Shape::Polygon(points(pos, "the polygon", &pts, 3)?), o)
    };
    let fp2 = fluid_polygon.clone();
    engine.register_fn("fluid_polygon", fluid_polygon);
    engine.register_fn("fluid_polygon", move |ctx: NativeCallContext, m: ImmutableString, pts: Dynamic| -> R<()> {
        fp2(ctx, m, pts, Map::new())
    });

    let s = b.clone();
    let emitter = move |ctx: NativeCallContext, m: ImmutableString, x: Dynamic, y: Dynamic, opts: Map| -> R<()> {
        let pos = ctx.call_position();
        let mut bd = s.borrow_mut();
        bd.stage(pos)?;
        let material = bd.fluid(pos, "emitter material", &m)?;
        let p = Vec2::new(coord(pos, "the emitter x", &x)?, coord(pos, "the emitter y", &y)?);
        let mut o = Opts::new(pos, "emitter", opts);
        let velocity = o.point("velocity")?.unwrap_or(Vec2::new(0.0, 1.0));
        if velocity.length() > 64.0 {
            return fail(pos, "the emitter velocity is faster than 64 px per frame");
        }
        let rate = o.f32("rate", 0.0, 4096.0)?.unwrap_or(1.0);
        let spread = o.f32("spread", 0.0, 256.0)?.unwrap_or(1.0);
        let frames = o.int("frames", 0, u32::MAX as i64)?.map(|v| v as u32);
        let temperature = o.f32("temperature", -1e4, 1e4)?;
        o.finish()?;
        bd.stage(pos)?.emitters.push(EmitterDef { material, pos: p, velocity, rate, spread, frames, temperature });
        Ok(())
    };
    let e2 = emitter.clone();
    engine.register_fn("emitter", emitter);
    engine.register_fn("emitter", move |ctx: NativeCallContext, m: ImmutableString, x: Dynamic, y: Dynamic| -> R<()> {
        e2(ctx, m, x, y, Map::new())
    });

    // Items and characters.
    for kind in ThingKind::ALL {
        let s = b.clone();
        let place = move |ctx: NativeCallContext, name: ImmutableString, x: Dynamic, y: Dynamic, props: Map| -> R<()> {
            let pos = ctx.call_position();
            let mut bd = s.borrow_mut();
            bd.stage(pos)?;
            let name = thing_name(pos, &name)?;
            let p = Vec2::new(coord(pos, "x", &x)?, coord(pos, "y", &y)?);
            let mut interactor = None;
            let mut list = Vec::new();
            for (k, v) in props {
                if k == "interactor" {
                    let Some(m) = v.try_cast::<Map>() else {
                        return fail(pos, "interactor must be a map #{ radius: .., material: .. }");
                    };
                    let mut o = Opts::new(pos, "interactor", m);
                    let radius = o.f32("radius", 0.5, 64.0)?.unwrap_or(3.0);
                    let material = bd.fluid(
                        pos,
                        "interactor material",
                        &o.string("material")?.unwrap_or_else(|| "interactor".into()),
                    )?;
                    let velocity = o.point("velocity")?.unwrap_or(Vec2::ZERO);
                    if velocity.length() > 16.0 {
                        return fail(pos, "the interactor velocity is faster than 16 px per frame");
                    }
                    let period = o.int("period", 1, u32::MAX as i64)?.map(|v| v as u32);
                    o.finish()?;
                    interactor = Some(InteractorDef { radius, material, velocity, period });
                    continue;
                }
                if k.chars().count() > 64 || k.is_empty() {
                    return fail(pos, format!("property name '{k}' needs 1 to 64 characters"));
                }
                let what = format!("property {k}");
                let prop = if let Ok(b) = v.as_bool() {
                    Prop::Bool(b)
                } else if let Ok(i) = v.as_int() {
                    Prop::Int(i)
                } else if v.is_float() {
                    Prop::Float(number(pos, &what, &v)?)
                } else if v.is_string() {
                    let t = text(pos, &what, &v)?;
                    Prop::Text(t)
                } else {
                    return fail(pos, format!("{what} must be a bool, number or string, not {}", v.type_name()));
                };
                list.push((k.to_string(), prop));
            }
            list.sort_by(|a, b| a.0.cmp(&b.0));
            bd.stage(pos)?.things.push(Thing { kind, name, pos: p, props: list, interactor });
            Ok(())
        };
        let p2 = place.clone();
        engine.register_fn(kind.function(), place);
        engine.register_fn(
            kind.function(),
            move |ctx: NativeCallContext, name: ImmutableString, x: Dynamic, y: Dynamic| -> R<()> {
                p2(ctx, name, x, y, Map::new())
            },
        );
    }
}

fn rect_dims(pos: Position, x: &Dynamic, y: &Dynamic, w: &Dynamic, h: &Dynamic) -> R<(f32, f32, f32, f32)> {
    Ok((
        coord(pos, "x", x)?,
        coord(pos, "y", y)?,
        ranged(pos, "the width", w, 0.0, MAX_COORD)?,
        ranged(pos, "the height", h, 0.0, MAX_COORD)?,
    ))
}

fn rect_op(
    pos: Position,
    material: Option<String>,
    x: &Dynamic,
    y: &Dynamic,
    w: &Dynamic,
    h: &Dynamic,
) -> R<TerrainOp> {
    let (x, y, w, h) = rect_dims(pos, x, y, w, h)?;
    Ok(TerrainOp::Rect { material, x, y, w, h })
}

/// The material `def` describes, from its base in `table`.
pub(crate) fn apply_material(table: &MaterialTable, def: &MaterialDef) -> Result<crate::fluid::Material, String> {
    let base =
        table.by_name(&def.base).and_then(|id| table.get(id)).ok_or_else(|| format!("unknown base '{}'", def.base))?;
    let mut m = base.clone();
    m.name = def.name.clone();
    if let Some(v) = def.radius {
        m.radius = v;
    }
    if let Some(v) = def.mass {
        m.mass = v;
    }
    if let Some(v) = def.gravity_scale {
        m.gravity_scale = v;
    }
    if let Some(v) = def.damping {
        m.damping = v;
    }
    if let Some(v) = def.color {
        m.color = v;
    }
    if let Some(v) = def.heat_capacity {
        m.heat_capacity = v;
    }
    if let Some(v) = def.conductivity {
        m.conductivity = v;
    }
    if let Some(v) = def.temperature {
        m.temperature = v;
    }
    if let Some(v) = def.lifetime {
        m.lifetime = Some(v);
    }
    m.validate().map_err(|e| e.to_string())?;
    Ok(m)
}
