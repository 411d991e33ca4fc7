//! Stage → script: the canonical generated form. A header comment, then one statement per
//! setting, material, rule, terrain operation, fluid body, emitter and thing, in the model's
//! order, each on one line; optional fields only when set. Every number is checked before any
//! text is produced, so a stage holding NaN or infinity is refused whole. Writing to disk is
//! atomic (temporary file, fsync, rename) and keeps the previous version as `NAME.bak`.

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec2;

use super::text::{float, string};
use crate::atomic_file::{AtomicOptions, write_atomic};
use crate::stage::StageError;
use crate::stage::model::*;
use crate::stitch::Target;

/// The generated header (the loader ignores comments; `fmt --check` compares all of it).
pub const HEADER: &str = "// caldera stage: generated, one statement per operation. Edit freely; `caldera fmt` rewrites\n// a stage in this form. Units: px (1 px = 1 wall-bitmap pixel), y down, frames of 1/60 s.\n";

/// Rhai's reserved words, which a map key cannot be written as bare.
const KEYWORDS: &[&str] = &[
    "true",
    "false",
    "let",
    "const",
    "if",
    "else",
    "switch",
    "do",
    "while",
    "until",
    "loop",
    "for",
    "in",
    "continue",
    "break",
    "return",
    "throw",
    "try",
    "catch",
    "import",
    "export",
    "as",
    "global",
    "fn",
    "private",
    "this",
    "Fn",
    "call",
    "curry",
    "is_def_var",
    "is_def_fn",
    "is_shared",
    "type_of",
    "print",
    "debug",
    "eval",
    "var",
    "static",
    "shared",
    "with",
    "module",
    "package",
    "super",
    "thread",
    "spawn",
    "go",
    "await",
    "async",
    "sync",
    "yield",
    "default",
    "void",
    "null",
    "nil",
    "goto",
    "exit",
    "match",
    "case",
    "public",
    "protected",
    "new",
    "use",
    "static",
];

struct Out {
    text: String,
    stage: String,
}

impl Out {
    fn num(&self, what: &str, v: f32) -> Result<String, StageError> {
        float(v).ok_or_else(|| StageError::Unsaveable { stage: self.stage.clone(), what: format!("{what} is {v}") })
    }

    fn pt(&self, what: &str, p: Vec2) -> Result<String, StageError> {
        Ok(format!("[{}, {}]", self.num(what, p.x)?, self.num(what, p.y)?))
    }

    fn pts(&self, what: &str, ps: &[Vec2]) -> Result<String, StageError> {
        let v: Result<Vec<String>, StageError> = ps.iter().map(|p| self.pt(what, *p)).collect();
        Ok(format!("[{}]", v?.join(", ")))
    }

    fn line(&mut self, s: String) {
        self.text.push_str(&s);
        self.text.push_str(";\n");
    }
}

/// A map literal from (key, value text) pairs; empty when there are none.
fn map(fields: &[(String, String)]) -> String {
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("{}: {v}", key(k))).collect();
    format!("#{{ {} }}", body.join(", "))
}

/// A map key: bare when it is a plain identifier, quoted otherwise.
pub fn key(k: &str) -> String {
    // Rhai refuses some identifiers (`__`, `_1`), so a bare key starts with a letter.
    let ident = k.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ident && !KEYWORDS.contains(&k) { k.to_string() } else { string(k) }
}

fn rgb(c: [u8; 3]) -> String {
    string(&format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]))
}

/// The canonical script of `stage`.
pub fn to_script(stage: &Stage) -> Result<String, StageError> {
    let mut o = Out { text: String::with_capacity(4096), stage: stage.name.clone() };
    o.text.push_str(HEADER);
    o.line(format!("stage({}, {}, {})", string(&stage.name), stage.width, stage.height));
    if !stage.description.is_empty() {
        o.line(format!("describe({})", string(&stage.description)));
    }
    let s = &stage.settings;
    if s.seed > i64::MAX as u64 {
        return Err(StageError::Unsaveable { stage: o.stage, what: format!("seed {} is above {}", s.seed, i64::MAX) });
    }
    let fields = vec![
        ("gravity".to_string(), o.pt("gravity", s.gravity)?),
        ("substeps".to_string(), s.substeps.to_string()),
        ("workers".to_string(), s.workers.to_string()),
        ("cell_size".to_string(), o.num("cell_size", s.cell_size)?),
        ("seed".to_string(), s.seed.to_string()),
    ];
    o.line(format!("settings({})", map(&fields)));

    if !stage.materials.is_empty()
        || !stage.standard_reactions
        || !stage.reactions.is_empty()
        || !stage.terrain_rules.is_empty()
    {
        o.text.push_str("\n// materials and rules\n");
    }
    for m in &stage.materials {
        let mut f = vec![("base".to_string(), string(&m.base))];
        let opt = [
            ("radius", m.radius),
            ("mass", m.mass),
            ("gravity_scale", m.gravity_scale),
            ("damping", m.damping),
            ("heat_capacity", m.heat_capacity),
            ("conductivity", m.conductivity),
            ("temperature", m.temperature),
            ("lifetime", m.lifetime),
        ];
        for (k, v) in opt {
            if let Some(v) = v {
                f.push((k.to_string(), o.num(&format!("material '{}' {k}", m.name), v)?));
            }
        }
        if let Some(c) = m.color {
            f.push(("color".to_string(), rgb(c)));
        }
        o.line(format!("material({}, {})", string(&m.name), map(&f)));
    }
    if !stage.standard_reactions {
        o.line("standard_reactions(false)".to_string());
    }
    for r in &stage.reactions {
        let mut f = vec![("a".to_string(), string(&r.a))];
        if let Some(t) = &r.touching {
            f.push(("touching".into(), string(t)));
        }
        if let Some(v) = r.above {
            f.push(("above".into(), o.num("reaction above", v)?));
        }
        if let Some(v) = r.below {
            f.push(("below".into(), o.num("reaction below", v)?));
        }
        for (k, v) in [("a_into", &r.a_into), ("b_into", &r.b_into), ("spawn", &r.spawn)] {
            if let Some(v) = v {
                f.push((k.into(), string(v)));
            }
        }
        f.push(("chance".into(), o.num("reaction chance", r.chance)?));
        o.line(format!("reaction({})", map(&f)));
    }
    for r in &stage.terrain_rules {
        match r {
            TerrainRuleDef::Melt { terrain, above, into, cost } => {
                let f = vec![
                    ("terrain".into(), string(terrain)),
                    ("above".into(), o.num("melt above", *above)?),
                    ("into".into(), string(into)),
                    ("cost".into(), o.num("melt cost", *cost)?),
                ];
                o.line(format!("melt({})", map(&f)));
            }
            TerrainRuleDef::Bake { material, terrain, chance } => {
                let f = vec![
                    ("material".into(), string(material)),
                    ("terrain".into(), string(terrain)),
                    ("chance".into(), o.num("bake chance", *chance)?),
                ];
                o.line(format!("bake({})", map(&f)));
            }
        }
    }

    if !stage.terrain.is_empty() {
        o.text.push_str("\n// terrain, in order\n");
    }
    for op in &stage.terrain {
        let l = match op {
            TerrainOp::Rect { material, x, y, w, h } => {
                let r = format!(
                    "{}, {}, {}, {}",
                    o.num("rect x", *x)?,
                    o.num("rect y", *y)?,
                    o.num("rect w", *w)?,
                    o.num("rect h", *h)?
                );
                match material {
                    Some(m) => format!("rect({}, {r})", string(m)),
                    None => format!("erase_rect({r})"),
                }
            }
            TerrainOp::Brush { material, radius, points } => {
                let r = format!("{}, {}", o.num("brush radius", *radius)?, o.pts("brush point", points)?);
                match material {
                    Some(m) => format!("brush({}, {r})", string(m)),
                    None => format!("erase_brush({r})"),
                }
            }
            TerrainOp::Template(p) => {
                let target = match &p.target {
                    Target::Stroke(v) => format!("stroke({})", o.pts("stroke point", v)?),
                    Target::Region(v) => format!("region({})", o.pts("region point", v)?),
                    Target::Point { pos, rotation } => format!(
                        "point({}, {}, {})",
                        o.num("point x", pos.x)?,
                        o.num("point y", pos.y)?,
                        o.num("point rotation", *rotation)?
                    ),
                };
                if p.seed > i64::MAX as u64 {
                    return Err(StageError::Unsaveable { stage: o.stage, what: format!("template seed {}", p.seed) });
                }
                let mut f = vec![("seed".to_string(), p.seed.to_string())];
                if p.scale != 1.0 {
                    f.push(("scale".into(), o.num("template scale", p.scale)?));
                }
                let flip = match (p.flip.x, p.flip.y) {
                    (false, false) => None,
                    (true, false) => Some("x"),
                    (false, true) => Some("y"),
                    (true, true) => Some("xy"),
                };
                if let Some(fl) = flip {
                    f.push(("flip".into(), string(fl)));
                }
                if p.erase {
                    f.push(("erase".into(), "true".into()));
                }
                format!("template({}, {target}, {})", string(&p.template), map(&f))
            }
            TerrainOp::Bitmap { path, x, y } => {
                format!("bitmap({}, {}, {})", string(path), o.num("bitmap x", *x)?, o.num("bitmap y", *y)?)
            }
        };
        o.line(l);
    }

    if !stage.bodies.is_empty() || !stage.emitters.is_empty() {
        o.text.push_str("\n// fluids\n");
    }
    for b in &stage.bodies {
        let mut f = vec![("spacing".to_string(), o.num("spacing", b.spacing)?)];
        if let Some(t) = b.temperature {
            f.push(("temperature".into(), o.num("temperature", t)?));
        }
        let m = string(&b.material);
        let l = match &b.shape {
            Shape::Rect { x, y, w, h } => format!(
                "fluid_rect({m}, {}, {}, {}, {}, {})",
                o.num("x", *x)?,
                o.num("y", *y)?,
                o.num("w", *w)?,
                o.num("h", *h)?,
                map(&f)
            ),
            Shape::Disc { x, y, r } => {
                format!("fluid_disc({m}, {}, {}, {}, {})", o.num("x", *x)?, o.num("y", *y)?, o.num("r", *r)?, map(&f))
            }
            Shape::Polygon(v) => format!("fluid_polygon({m}, {}, {})", o.pts("polygon point", v)?, map(&f)),
        };
        o.line(l);
    }
    for e in &stage.emitters {
        let mut f = vec![
            ("velocity".to_string(), o.pt("emitter velocity", e.velocity)?),
            ("rate".to_string(), o.num("emitter rate", e.rate)?),
            ("spread".to_string(), o.num("emitter spread", e.spread)?),
        ];
        if let Some(n) = e.frames {
            f.push(("frames".into(), n.to_string()));
        }
        if let Some(t) = e.temperature {
            f.push(("temperature".into(), o.num("emitter temperature", t)?));
        }
        let l = format!(
            "emitter({}, {}, {}, {})",
            string(&e.material),
            o.num("emitter x", e.pos.x)?,
            o.num("emitter y", e.pos.y)?,
            map(&f)
        );
        o.line(l);
    }

    if !stage.things.is_empty() {
        o.text.push_str("\n// items and characters\n");
    }
    for t in &stage.things {
        let mut f: Vec<(String, String)> = Vec::new();
        for (k, v) in &t.props {
            let v = match v {
                Prop::Bool(b) => b.to_string(),
                Prop::Int(i) => i.to_string(),
                Prop::Float(x) => o.num(&format!("property {k}"), *x)?,
                Prop::Text(s) => string(s),
            };
            f.push((k.clone(), v));
        }
        if let Some(i) = &t.interactor {
            let mut g = vec![
                ("radius".to_string(), o.num("interactor radius", i.radius)?),
                ("material".to_string(), string(&i.material)),
            ];
            if i.velocity != Vec2::ZERO {
                g.push(("velocity".into(), o.pt("interactor velocity", i.velocity)?));
            }
            if let Some(p) = i.period {
                g.push(("period".into(), p.to_string()));
            }
            f.push(("interactor".into(), map(&g)));
        }
        let mut l =
            format!("{}({}, {}, {}", t.kind.function(), string(&t.name), o.num("x", t.pos.x)?, o.num("y", t.pos.y)?);
        if !f.is_empty() {
            let _ = write!(l, ", {}", map(&f));
        }
        l.push(')');
        o.line(l);
    }
    Ok(o.text)
}

/// Writes `stage` to `path` atomically, keeping the previous file as `NAME.bak`.
pub fn save(stage: &Stage, path: &Path) -> Result<(), StageError> {
    let text = to_script(stage)?;
    write_atomic(path, text.as_bytes(), AtomicOptions { keep_backup: true })
        .map_err(|source| StageError::Write { file: path.to_path_buf(), source })
}
