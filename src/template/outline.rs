//! The vector outline of a part, flattened to line segments, and its edge profiles: where along
//! an edge of the part's box the filled shape touches it. Profiles are measured on the vector
//! data (not on pixels), so a join is checked exactly as drawn, in every flip.

use glam::Vec2;
use resvg::usvg;

/// Intervals of an edge covered by fill, in part-local units from the edge's start, sorted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile(pub Vec<(f32, f32)>);

impl Profile {
    /// Parses `"12-32"`, `"0-4 10-32"`, `"none"` or `""`.
    pub fn parse(text: &str) -> Result<Profile, String> {
        let t = text.trim();
        if t.is_empty() || t == "none" {
            return Ok(Profile(vec![]));
        }
        let mut v = Vec::new();
        for span in t.split_whitespace() {
            let (a, b) = span.split_once('-').ok_or_else(|| format!("'{span}' is not a span like 12-32"))?;
            let a: f32 = a.trim().parse().map_err(|_| format!("'{a}' in '{span}' is not a number"))?;
            let b: f32 = b.trim().parse().map_err(|_| format!("'{b}' in '{span}' is not a number"))?;
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(format!("'{span}': the span must run from a smaller to a larger number"));
            }
            if let Some(&(_, last)) = v.last()
                && a <= last
            {
                return Err(format!("'{span}' overlaps or precedes the span before it"));
            }
            v.push((a, b));
        }
        Ok(Profile(v))
    }

    /// The same profile read from the other end of an edge of length `len`.
    pub fn reversed(&self, len: f32) -> Profile {
        Profile(self.0.iter().rev().map(|&(a, b)| (len - b, len - a)).collect())
    }

    /// Same spans within `tol` at every end.
    pub fn matches(&self, other: &Profile, tol: f32) -> bool {
        self.0.len() == other.0.len()
            && self.0.iter().zip(&other.0).all(|(a, b)| (a.0 - b.0).abs() <= tol && (a.1 - b.1).abs() <= tol)
    }
}

impl std::fmt::Display for Profile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_empty() {
            return write!(f, "none");
        }
        let spans: Vec<String> = self.0.iter().map(|(a, b)| format!("{a:.2}-{b:.2}")).collect();
        write!(f, "{}", spans.join(" "))
    }
}

#[derive(Clone, Copy, Debug)]
struct Seg {
    a: Vec2,
    b: Vec2,
}

/// One filled path: its segments and fill rule.
#[derive(Clone, Debug)]
struct Shape {
    segs: Vec<Seg>,
    even_odd: bool,
}

/// The filled outline of a part, in template units.
#[derive(Clone, Debug, Default)]
pub struct Outline {
    shapes: Vec<Shape>,
}

/// Line pieces per curve when flattening: fine enough that the chord error of the templates'
/// curves stays far below the join tolerance.
const CURVE_PIECES: usize = 16;

impl Outline {
    /// Every visible filled path of a tree, transformed to the tree's root coordinates.
    pub fn from_tree(tree: &usvg::Tree) -> Outline {
        let mut o = Outline::default();
        collect(tree.root(), &mut o);
        o
    }

    pub fn is_empty(&self) -> bool {
        self.shapes.iter().all(|s| s.segs.is_empty())
    }

    /// The outline with every point mapped by `f` (a flip or any affine map).
    pub fn mapped(&self, f: impl Fn(Vec2) -> Vec2) -> Outline {
        Outline {
            shapes: self
                .shapes
                .iter()
                .map(|s| Shape {
                    segs: s.segs.iter().map(|g| Seg { a: f(g.a), b: f(g.b) }).collect(),
                    even_odd: s.even_odd,
                })
                .collect(),
        }
    }

    /// The filled spans of the vertical line at `x` between `y0` and `y1`, relative to `y0`.
    pub fn vertical(&self, x: f32, y0: f32, y1: f32) -> Profile {
        self.spans(|p| (p.x, p.y), x, y0, y1)
    }

    /// The filled spans of the horizontal line at `y` between `x0` and `x1`, relative to `x0`.
    pub fn horizontal(&self, y: f32, x0: f32, x1: f32) -> Profile {
        self.spans(|p| (p.y, p.x), y, x0, x1)
    }

    fn spans(&self, axes: impl Fn(Vec2) -> (f32, f32), at: f32, lo: f32, hi: f32) -> Profile {
        let mut all: Vec<(f32, f32)> = Vec::new();
        let mut hits: Vec<(f32, i32)> = Vec::new();
        for s in &self.shapes {
            hits.clear();
            for g in &s.segs {
                let (ua, va) = axes(g.a);
                let (ub, vb) = axes(g.b);
                if ua == ub {
                    continue;
                }
                // Half-open, so a vertex on the line counts once.
                let (min, max) = if ua < ub { (ua, ub) } else { (ub, ua) };
                if at < min || at >= max {
                    continue;
                }
                let t = (at - ua) / (ub - ua);
                hits.push((va + (vb - va) * t, if ub > ua { 1 } else { -1 }));
            }
            hits.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut winding = 0;
            let mut start = 0.0;
            for &(v, d) in &hits {
                let was = if s.even_odd { winding % 2 != 0 } else { winding != 0 };
                winding += d;
                let now = if s.even_odd { winding % 2 != 0 } else { winding != 0 };
                if !was && now {
                    start = v;
                } else if was && !now {
                    all.push((start, v));
                }
            }
        }
        // Union, clipped to lo..hi, relative to lo.
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut out: Vec<(f32, f32)> = Vec::new();
        for (a, b) in all {
            let (a, b) = (a.max(lo), b.min(hi));
            if b - a <= 1e-4 {
                continue;
            }
            match out.last_mut() {
                Some(last) if a <= last.1 + 1e-4 => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        Profile(out.into_iter().map(|(a, b)| (a - lo, b - lo)).collect())
    }
}

fn collect(g: &usvg::Group, o: &mut Outline) {
    for node in g.children() {
        match node {
            usvg::Node::Group(g) => collect(g, o),
            usvg::Node::Path(p) => {
                if !p.is_visible() {
                    continue;
                }
                let Some(fill) = p.fill() else { continue };
                let t = p.abs_transform();
                let map = |pt: usvg::tiny_skia_path::Point| {
                    let mut q = pt;
                    t.map_point(&mut q);
                    Vec2::new(q.x, q.y)
                };
                let mut segs = Vec::new();
                let (mut start, mut last) = (Vec2::ZERO, Vec2::ZERO);
                for seg in p.data().segments() {
                    use usvg::tiny_skia_path::PathSegment as S;
                    match seg {
                        S::MoveTo(a) => {
                            if last != start {
                                segs.push(Seg { a: last, b: start });
                            }
                            start = map(a);
                            last = start;
                        }
                        S::LineTo(a) => {
                            let b = map(a);
                            segs.push(Seg { a: last, b });
                            last = b;
                        }
                        S::QuadTo(c, a) => {
                            let (p0, p1, p2) = (last, map(c), map(a));
                            for k in 1..=CURVE_PIECES {
                                let t = k as f32 / CURVE_PIECES as f32;
                                let q = p0 * (1.0 - t) * (1.0 - t) + p1 * 2.0 * t * (1.0 - t) + p2 * t * t;
                                segs.push(Seg { a: last, b: q });
                                last = q;
                            }
                        }
                        S::CubicTo(c1, c2, a) => {
                            let (p0, p1, p2, p3) = (last, map(c1), map(c2), map(a));
                            for k in 1..=CURVE_PIECES {
                                let t = k as f32 / CURVE_PIECES as f32;
                                let u = 1.0 - t;
                                let q = p0 * u * u * u + p1 * 3.0 * u * u * t + p2 * 3.0 * u * t * t + p3 * t * t * t;
                                segs.push(Seg { a: last, b: q });
                                last = q;
                            }
                        }
                        S::Close => {
                            if last != start {
                                segs.push(Seg { a: last, b: start });
                            }
                            last = start;
                        }
                    }
                }
                // A fill closes every subpath implicitly.
                if last != start {
                    segs.push(Seg { a: last, b: start });
                }
                o.shapes.push(Shape { segs, even_odd: fill.rule() == usvg::FillRule::EvenOdd });
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_parse_and_reverse() {
        let p = Profile::parse("0-4 10-32").unwrap();
        assert_eq!(p.0, vec![(0.0, 4.0), (10.0, 32.0)]);
        assert_eq!(p.reversed(32.0).0, vec![(0.0, 22.0), (28.0, 32.0)]);
        assert!(Profile::parse("none").unwrap().0.is_empty());
        assert!(Profile::parse("4-2").is_err());
        assert!(Profile::parse("0-4 3-8").is_err());
        assert!(Profile::parse("a-b").is_err());
    }

    #[test]
    fn spans_of_a_drawn_shape() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="32" height="32" viewBox="0 0 32 32">
            <path d="M0 12 L32 20 L32 32 L0 32 Z"/><rect x="10" y="2" width="4" height="4"/></svg>"#;
        let tree = usvg::Tree::from_str(svg, &usvg::Options::default()).unwrap();
        let o = Outline::from_tree(&tree);
        let left = o.vertical(0.05, 0.0, 32.0);
        assert!(left.matches(&Profile(vec![(12.0, 32.0)]), 0.1), "{left}");
        let right = o.vertical(31.95, 0.0, 32.0);
        assert!(right.matches(&Profile(vec![(20.0, 32.0)]), 0.1), "{right}");
        let mid = o.vertical(12.0, 0.0, 32.0);
        assert!(mid.matches(&Profile(vec![(2.0, 6.0), (15.0, 32.0)]), 0.1), "{mid}");
        let top = o.horizontal(0.05, 0.0, 32.0);
        assert!(top.0.is_empty());
        let flipped = o.mapped(|p| Vec2::new(32.0 - p.x, p.y));
        assert!(flipped.vertical(0.05, 0.0, 32.0).matches(&right, 0.1));
    }
}
