//! Terrain templates: one SVG file each, split by hand into parts (groups with an id and `c:`
//! attributes saying their role, flips, looping, weight and join edges). Loading parses the XML
//! (with line:column errors), refuses external references, turns every part into its own usvg
//! tree (with its ancestors' transforms and styles composed in), measures its edges on the vector
//! outline and checks every claimed join in every allowed flip. Owns templates; knows nothing of
//! layouts or pixels. The format is documented in the README ("Terrain templates").

mod error;
pub mod outline;
pub mod svg_log;

use std::path::{Path, PathBuf};

use glam::Vec2;
use resvg::usvg;

pub use error::TemplateError;
pub use outline::{Outline, Profile};

/// The namespace of caldera's template attributes (prefix `c:` by convention).
pub const NAMESPACE: &str = "https://caldera.dev/template/1";
/// Largest template file accepted.
pub const MAX_BYTES: u64 = 8 << 20;
/// Largest viewBox side, template units.
pub const MAX_SIDE: f32 = 4096.0;
/// How far (template units) a measured edge may be from the claimed one: half a pixel at the
/// templates' usual scale of one unit per pixel.
pub const JOIN_TOLERANCE: f32 = 0.5;
/// Most parts per template.
pub const MAX_PARTS: usize = 256;

/// What a template makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Parts laid along a stroke: begin, middles (looping), end.
    Strip,
    /// Tiles filling a region.
    Fill,
    /// Single pieces placed at a point.
    Stamp,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Begin,
    Middle,
    End,
    Tile,
    Stamp,
}

/// A mirror: `x` flips left-right, `y` top-bottom.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Flip {
    pub x: bool,
    pub y: bool,
}

impl Flip {
    pub const NONE: Flip = Flip { x: false, y: false };
    pub const ALL: [Flip; 4] =
        [Flip::NONE, Flip { x: true, y: false }, Flip { x: false, y: true }, Flip { x: true, y: true }];
}

/// A part's box in template units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartBox {
    pub x: f32,
    pub y: f32,
    pub w: f32,
    pub h: f32,
}

/// The four edge profiles of a part (strips use left and right only).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Edges {
    pub left: Profile,
    pub right: Profile,
    pub top: Profile,
    pub bottom: Profile,
}

impl Edges {
    /// The edges of the part seen through a flip.
    pub fn flipped(&self, f: Flip, b: &PartBox) -> Edges {
        let mut e = self.clone();
        if f.x {
            e = Edges { left: e.right, right: e.left, top: e.top.reversed(b.w), bottom: e.bottom.reversed(b.w) };
        }
        if f.y {
            e = Edges { left: e.left.reversed(b.h), right: e.right.reversed(b.h), top: e.bottom, bottom: e.top };
        }
        e
    }
}

/// One part of a template.
pub struct Part {
    pub id: String,
    pub role: Role,
    /// The flips it may be placed with (always including none).
    pub flips: Vec<Flip>,
    /// It may follow itself.
    pub loops: bool,
    pub weight: f32,
    pub bbox: PartBox,
    /// The claimed edges (checked against the outline at load).
    pub edges: Edges,
    /// The part alone, in template coordinates.
    pub tree: usvg::Tree,
    pub outline: Outline,
}

impl std::fmt::Debug for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Part").field("id", &self.id).field("role", &self.role).field("bbox", &self.bbox).finish()
    }
}

/// A loaded, validated template.
#[derive(Debug)]
pub struct Template {
    /// The file stem: how stages name it.
    pub name: String,
    pub file: PathBuf,
    pub kind: Kind,
    /// The terrain material its fill becomes.
    pub material: u8,
    /// The template's size (its viewBox), template units.
    pub width: f32,
    pub height: f32,
    /// Strips: where across the band the stroke runs, template units from the band's top.
    pub baseline: f32,
    /// Never place the same part twice in a row when another would do.
    pub no_repeat: bool,
    pub parts: Vec<Part>,
    /// What usvg warned about while loading.
    pub warnings: Vec<String>,
}

impl Template {
    /// Loads and validates a template file.
    pub fn load(path: &Path) -> Result<Template, TemplateError> {
        let io = |source| TemplateError::Io { file: path.to_path_buf(), source };
        let size = std::fs::metadata(path).map_err(io)?.len();
        if size > MAX_BYTES {
            return Err(TemplateError::TooLarge { file: path.to_path_buf(), size, max: MAX_BYTES });
        }
        let bytes = crate::capped_read::read_capped(path, MAX_BYTES, "a template").map_err(io)?;
        let text = String::from_utf8(bytes).map_err(|e| TemplateError::Template {
            file: path.to_path_buf(),
            message: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        })?;
        Self::from_str(path, &text)
    }

    /// Parses and validates template text; `file` names it in errors.
    pub fn from_str(file: &Path, text: &str) -> Result<Template, TemplateError> {
        if text.len() as u64 > MAX_BYTES {
            return Err(TemplateError::TooLarge { file: file.to_path_buf(), size: text.len() as u64, max: MAX_BYTES });
        }
        parse(file, text)
    }

    /// The part with this id.
    pub fn part(&self, id: &str) -> Option<&Part> {
        self.parts.iter().find(|p| p.id == id)
    }
}

/// The XML-level reading of a template, then the checks.
fn parse(file: &Path, text: &str) -> Result<Template, TemplateError> {
    let opts = roxmltree::ParsingOptions { allow_dtd: false, nodes_limit: 200_000, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let p = e.pos();
        TemplateError::Xml { file: file.to_path_buf(), line: p.row, col: p.col, message: e.to_string() }
    })?;
    let at = |node: roxmltree::Node, message: String| {
        let p = doc.text_pos_at(node.range().start);
        TemplateError::At { file: file.to_path_buf(), line: p.row, col: p.col, message }
    };
    let whole = |message: String| TemplateError::Template { file: file.to_path_buf(), message };
    let root = doc.root_element();
    if root.tag_name().name() != "svg" {
        return Err(at(root, format!("the root element is <{}>, not <svg>", root.tag_name().name())));
    }
    check_references(&doc, &at)?;
    fn c<'a>(n: roxmltree::Node<'a, '_>, name: &str) -> Option<&'a str> {
        n.attribute((NAMESPACE, name))
    }
    let kind = match c(root, "kind") {
        Some("strip") => Kind::Strip,
        Some("fill") => Kind::Fill,
        Some("stamp") => Kind::Stamp,
        Some(other) => return Err(at(root, format!("c:kind is '{other}'; use strip, fill or stamp"))),
        None => {
            return Err(at(root, format!("no c:kind attribute (is the namespace xmlns:c=\"{NAMESPACE}\" declared?)")));
        }
    };
    let m = c(root, "material").unwrap_or("rock");
    let material = crate::terrain::material::from_name(m)
        .filter(|&id| id != crate::terrain::material::FREE)
        .ok_or_else(|| at(root, format!("c:material '{m}' is not a terrain material (rock, ice, soft, metal)")))?;
    let (width, height) = view_box(root).map_err(|m| at(root, m))?;
    let number = |n: roxmltree::Node, name: &str, default: f32, lo: f32, hi: f32| -> Result<f32, TemplateError> {
        match c(n, name) {
            None => Ok(default),
            Some(s) => match s.trim().parse::<f32>() {
                Ok(v) if v.is_finite() && (lo..=hi).contains(&v) => Ok(v),
                _ => Err(at(n, format!("c:{name} is '{s}'; expected a number in {lo}..={hi}"))),
            },
        }
    };
    let flag = |n: roxmltree::Node, name: &str, default: bool| -> Result<bool, TemplateError> {
        match c(n, name) {
            None => Ok(default),
            Some("true") | Some("yes") => Ok(true),
            Some("false") | Some("no") => Ok(false),
            Some(s) => Err(at(n, format!("c:{name} is '{s}'; expected true or false"))),
        }
    };
    let baseline = number(root, "baseline", 0.0, 0.0, height)?;
    let no_repeat = flag(root, "no-repeat", false)?;
    // Ids are unique across the file.
    let mut ids = std::collections::HashMap::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        if let Some(id) = n.attribute("id")
            && let Some(prev) = ids.insert(id, n)
        {
            let p = doc.text_pos_at(prev.range().start);
            return Err(at(n, format!("id '{id}' is used twice (first at {}:{})", p.row, p.col)));
        }
    }
    // The declared parts, and every group with a role.
    let declared: Vec<&str> = c(root, "parts").map(|s| s.split_whitespace().collect()).unwrap_or_default();
    if declared.is_empty() {
        return Err(at(root, "no c:parts attribute listing the parts' ids".into()));
    }
    let groups: Vec<roxmltree::Node> =
        doc.descendants().filter(|n| n.is_element() && c(*n, "role").is_some()).collect();
    for g in &groups {
        let id = g.attribute("id").unwrap_or("");
        if g.tag_name().name() != "g" {
            return Err(at(*g, format!("c:role is set on <{}>; parts are <g> groups", g.tag_name().name())));
        }
        if !declared.contains(&id) {
            return Err(at(*g, format!("part '{id}' has a c:role but is not listed in the root's c:parts")));
        }
    }
    if declared.len() > MAX_PARTS {
        return Err(whole(format!("{} parts; at most {MAX_PARTS}", declared.len())));
    }
    let opts = svg_options();
    let mut parts = Vec::new();
    let mut warnings = Vec::new();
    for id in &declared {
        let Some(g) = groups.iter().find(|g| g.attribute("id") == Some(id)) else {
            return Err(TemplateError::Part {
                file: file.to_path_buf(),
                part: id.to_string(),
                message: "declared in c:parts but there is no <g> with this id and a c:role".into(),
            });
        };
        let role = match c(*g, "role") {
            Some("begin") => Role::Begin,
            Some("middle") => Role::Middle,
            Some("end") => Role::End,
            Some("tile") => Role::Tile,
            Some("stamp") => Role::Stamp,
            Some(r) => return Err(at(*g, format!("c:role '{r}' is not begin, middle, end, tile or stamp"))),
            None => return Err(at(*g, "a part needs a c:role".into())),
        };
        let flips = match c(*g, "flips").unwrap_or("none") {
            "none" | "" => vec![Flip::NONE],
            "x" => vec![Flip::NONE, Flip::ALL[1]],
            "y" => vec![Flip::NONE, Flip::ALL[2]],
            "xy" => Flip::ALL.to_vec(),
            f => return Err(at(*g, format!("c:flips '{f}' is not none, x, y or xy"))),
        };
        let bbox = match c(*g, "box") {
            Some(s) => {
                let v: Vec<f32> = s.split_whitespace().filter_map(|t| t.parse().ok()).collect();
                match v[..] {
                    [x, y, w, h] if [x, y, w, h].iter().all(|v| v.is_finite()) && w > 0.0 && h > 0.0 => {
                        if x < -1e-3 || y < -1e-3 || x + w > width + 1e-3 || y + h > height + 1e-3 {
                            return Err(at(
                                *g,
                                format!("c:box '{s}' reaches outside the viewBox 0 0 {width} {height}"),
                            ));
                        }
                        PartBox { x, y, w, h }
                    }
                    _ => return Err(at(*g, format!("c:box '{s}' is not four numbers x y w h with w, h > 0"))),
                }
            }
            None => return Err(at(*g, "no c:box (the part's box: x y width height)".into())),
        };
        let profile = |name: &str| -> Result<Profile, TemplateError> {
            Profile::parse(c(*g, name).unwrap_or("")).map_err(|m| at(*g, format!("c:{name}: {m}")))
        };
        let edges = Edges {
            left: profile("left")?,
            right: profile("right")?,
            top: profile("top")?,
            bottom: profile("bottom")?,
        };
        let part_svg = part_document(text, &doc, root, *g, width, height);
        let (tree, logged) = svg_log::capture(|| usvg::Tree::from_str(&part_svg, &opts));
        warnings.extend(logged.into_iter().map(|w| format!("part '{id}': {w}")));
        let tree = tree.map_err(|e| TemplateError::Part {
            file: file.to_path_buf(),
            part: id.to_string(),
            message: format!("usvg could not read it: {e}"),
        })?;
        let outline = Outline::from_tree(&tree);
        if g.descendants().any(|n| n.tag_name().name() == "text") {
            warnings.push(format!("part '{id}': text is not rendered in templates; convert it to paths"));
        }
        parts.push(Part {
            id: id.to_string(),
            role,
            flips,
            loops: flag(*g, "loop", true)?,
            weight: number(*g, "weight", 1.0, 1e-3, 1e6)?,
            bbox,
            edges,
            tree,
            outline,
        });
    }
    let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let t = Template {
        name,
        file: file.to_path_buf(),
        kind,
        material,
        width,
        height,
        baseline,
        no_repeat,
        parts,
        warnings,
    };
    validate(&t)?;
    Ok(t)
}

/// usvg options for templates: nothing is loaded from outside the file.
fn svg_options() -> usvg::Options<'static> {
    let mut o = usvg::Options::default();
    o.image_href_resolver.resolve_string = Box::new(|_, _| None);
    o
}

/// Refuses any reference out of the file: hrefs not to `#id`, `url(...)` not to `#id`, `@import`.
fn check_references<'a>(
    doc: &'a roxmltree::Document,
    at: &impl Fn(roxmltree::Node<'a, 'a>, String) -> TemplateError,
) -> Result<(), TemplateError> {
    for n in doc.descendants() {
        if n.is_element() {
            for a in n.attributes() {
                let v = a.value().trim();
                if a.name() == "href" && !v.starts_with('#') {
                    return Err(at(n, format!("external reference '{v}' (templates may only refer inside the file)")));
                }
                if let Some(bad) = outside_url(v) {
                    return Err(at(n, format!("external reference url({bad}) in {}", a.name())));
                }
            }
        }
        if n.is_text()
            && n.parent().is_some_and(|p| p.tag_name().name() == "style")
            && let Some(t) = n.text()
        {
            if t.contains("@import") {
                return Err(at(n, "@import in a <style> (templates may only refer inside the file)".into()));
            }
            if let Some(bad) = outside_url(t) {
                return Err(at(n, format!("external reference url({bad}) in a <style>")));
            }
        }
    }
    Ok(())
}

/// The first `url(...)` in `s` that does not point at `#id`.
fn outside_url(s: &str) -> Option<String> {
    let mut rest = s;
    while let Some(i) = rest.find("url(") {
        let after = &rest[i + 4..];
        let inner = after.split(')').next().unwrap_or("").trim().trim_matches(|c| c == '\'' || c == '"');
        if !inner.starts_with('#') {
            return Some(inner.to_string());
        }
        rest = after;
    }
    None
}

/// The viewBox size, which must start at 0 0.
fn view_box(root: roxmltree::Node) -> Result<(f32, f32), String> {
    let vb = root.attribute("viewBox").ok_or("no viewBox on the <svg> (templates are measured in its units)")?;
    let v: Vec<f32> = vb.split(|c: char| c == ',' || c.is_whitespace()).filter_map(|t| t.parse().ok()).collect();
    match v[..] {
        [x, y, w, h] if x == 0.0 && y == 0.0 && w > 0.0 && h > 0.0 && w <= MAX_SIDE && h <= MAX_SIDE => Ok((w, h)),
        [x, y, _, _] if x != 0.0 || y != 0.0 => Err(format!("viewBox '{vb}' must start at 0 0")),
        [_, _, w, h] if w > MAX_SIDE || h > MAX_SIDE || !w.is_finite() || !h.is_finite() => {
            Err(format!("viewBox '{vb}' is larger than {MAX_SIDE} units"))
        }
        _ => Err(format!("viewBox '{vb}' is not four numbers with a positive size")),
    }
}

/// An SVG document holding one part: the root's namespaces, its `<defs>` and `<style>`, and the
/// part inside groups that repeat its ancestors' attributes (transforms and inherited styles),
/// so the part alone renders exactly as it does in the template.
fn part_document(
    text: &str,
    doc: &roxmltree::Document,
    root: roxmltree::Node,
    part: roxmltree::Node,
    w: f32,
    h: f32,
) -> String {
    let mut s = String::with_capacity(part.range().len() + 512);
    s.push_str(&format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}""#));
    for ns in root.namespaces() {
        if let Some(prefix) = ns.name() {
            s.push_str(&format!(r#" xmlns:{prefix}="{}""#, escape(ns.uri())));
        }
    }
    s.push('>');
    for n in root.children().filter(|n| n.is_element()) {
        if matches!(n.tag_name().name(), "defs" | "style") {
            s.push_str(&text[n.range()]);
        }
    }
    let ancestors: Vec<roxmltree::Node> =
        part.ancestors().skip(1).take_while(|a| a.id() != root.id() && a.id() != doc.root().id()).collect();
    for a in ancestors.iter().rev() {
        s.push_str("<g");
        for at in a.attributes() {
            if at.name() == "id" || at.namespace() == Some(NAMESPACE) {
                continue;
            }
            let name = match at.namespace().and_then(|uri| root.lookup_prefix(uri)) {
                Some(p) => format!("{p}:{}", at.name()),
                None => at.name().to_string(),
            };
            s.push_str(&format!(r#" {name}="{}""#, escape(at.value())));
        }
        s.push('>');
    }
    s.push_str(&text[part.range()]);
    for _ in &ancestors {
        s.push_str("</g>");
    }
    s.push_str("</svg>");
    s
}

fn escape(v: &str) -> String {
    v.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;")
}

/// The outline of a part seen through a flip (mirrored inside its box).
pub fn flipped_outline(p: &Part, f: Flip) -> Outline {
    let b = p.bbox;
    p.outline.mapped(|q| {
        Vec2::new(if f.x { 2.0 * b.x + b.w - q.x } else { q.x }, if f.y { 2.0 * b.y + b.h - q.y } else { q.y })
    })
}

/// The edges of a part as drawn, measured on its (flipped) outline just inside its box.
pub fn measured_edges(p: &Part, f: Flip) -> Edges {
    let o = flipped_outline(p, f);
    let b = p.bbox;
    const IN: f32 = 0.05;
    Edges {
        left: o.vertical(b.x + IN, b.y, b.y + b.h),
        right: o.vertical(b.x + b.w - IN, b.y, b.y + b.h),
        top: o.horizontal(b.y + IN, b.x, b.x + b.w),
        bottom: o.horizontal(b.y + b.h - IN, b.x, b.x + b.w),
    }
}

/// Whether `b` may follow `a` along a strip (or sit right of it in a fill).
pub fn joins_right(a: &Part, fa: Flip, b: &Part, fb: Flip) -> bool {
    a.edges.flipped(fa, &a.bbox).right.matches(&b.edges.flipped(fb, &b.bbox).left, JOIN_TOLERANCE)
}

/// Whether `b` may sit below `a` in a fill.
pub fn joins_below(a: &Part, fa: Flip, b: &Part, fb: Flip) -> bool {
    a.edges.flipped(fa, &a.bbox).bottom.matches(&b.edges.flipped(fb, &b.bbox).top, JOIN_TOLERANCE)
}

fn validate(t: &Template) -> Result<(), TemplateError> {
    let part_err =
        |p: &Part, message: String| TemplateError::Part { file: t.file.clone(), part: p.id.clone(), message };
    let whole = |message: String| TemplateError::Template { file: t.file.clone(), message };
    for p in &t.parts {
        if p.outline.is_empty() {
            return Err(part_err(p, "has no filled shape (terrain comes from fills)".into()));
        }
        let ok_role = match t.kind {
            Kind::Strip => matches!(p.role, Role::Begin | Role::Middle | Role::End),
            Kind::Fill => p.role == Role::Tile,
            Kind::Stamp => p.role == Role::Stamp,
        };
        if !ok_role {
            return Err(part_err(p, format!("role {:?} does not belong in a {:?} template", p.role, t.kind)));
        }
        if t.kind == Kind::Strip && p.flips.iter().any(|f| f.y) {
            return Err(part_err(p, "strip parts may flip along x only (a y flip would move the baseline)".into()));
        }
        // The claimed joins against the drawing, in every allowed flip.
        let sides: &[&str] = match t.kind {
            Kind::Strip => &["left", "right"],
            Kind::Fill => &["left", "right", "top", "bottom"],
            Kind::Stamp => &[],
        };
        for &f in &p.flips {
            let (claimed, drawn) = (p.edges.flipped(f, &p.bbox), measured_edges(p, f));
            for &side in sides {
                let (c, d) = match side {
                    "left" => (&claimed.left, &drawn.left),
                    "right" => (&claimed.right, &drawn.right),
                    "top" => (&claimed.top, &drawn.top),
                    _ => (&claimed.bottom, &drawn.bottom),
                };
                if !c.matches(d, JOIN_TOLERANCE) {
                    let how = if f == Flip::NONE { String::new() } else { format!(" (flipped {f:?})") };
                    return Err(part_err(
                        p,
                        format!("its {side} edge{how} is drawn as {d} but claims {c} (tolerance {JOIN_TOLERANCE})"),
                    ));
                }
            }
        }
    }
    match t.kind {
        Kind::Strip => {
            let middles: Vec<&Part> = t.parts.iter().filter(|p| p.role == Role::Middle).collect();
            if middles.is_empty() {
                return Err(whole("a strip needs at least one middle part".into()));
            }
            let first = &t.parts[0].bbox;
            for p in &t.parts {
                if (p.bbox.y - first.y).abs() > 1e-3 || (p.bbox.h - first.h).abs() > 1e-3 {
                    return Err(part_err(
                        p,
                        "every part of a strip spans the same band (same box y and height)".into(),
                    ));
                }
            }
            if !(first.y..=first.y + first.h).contains(&t.baseline) {
                return Err(whole(format!("c:baseline {} lies outside the parts' band", t.baseline)));
            }
            let ends: Vec<&Part> = t.parts.iter().filter(|p| p.role == Role::End).collect();
            for p in t.parts.iter().filter(|p| p.role != Role::End) {
                for &f in &p.flips {
                    let next = |set: &[&Part]| set.iter().any(|q| q.flips.iter().any(|&g| joins_right(p, f, q, g)));
                    if !next(&middles) {
                        return Err(part_err(p, format!("no middle part joins its right edge (flip {f:?})")));
                    }
                    if !ends.is_empty() && !next(&ends) {
                        return Err(part_err(p, format!("no end part joins its right edge (flip {f:?})")));
                    }
                }
            }
        }
        Kind::Fill => {
            let first = &t.parts[0].bbox;
            for p in &t.parts {
                if (p.bbox.w - first.w).abs() > 1e-3 || (p.bbox.h - first.h).abs() > 1e-3 {
                    return Err(part_err(p, "every tile of a fill has the same size".into()));
                }
                for &f in &p.flips {
                    let right = t.parts.iter().any(|q| q.flips.iter().any(|&g| joins_right(p, f, q, g)));
                    let below = t.parts.iter().any(|q| q.flips.iter().any(|&g| joins_below(p, f, q, g)));
                    if !right || !below {
                        let side = if right { "bottom" } else { "right" };
                        return Err(part_err(p, format!("no tile joins its {side} edge (flip {f:?})")));
                    }
                }
            }
        }
        Kind::Stamp => {}
    }
    Ok(())
}

/// Every template in a directory (`*.svg`), sorted by name; the first error stops.
pub fn load_dir(dir: &Path) -> Result<Vec<Template>, TemplateError> {
    let rd = std::fs::read_dir(dir).map_err(|source| TemplateError::Io { file: dir.to_path_buf(), source })?;
    let mut paths: Vec<PathBuf> =
        rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "svg")).collect();
    paths.sort();
    paths.iter().map(|p| Template::load(p)).collect()
}
