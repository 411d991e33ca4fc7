//! Terrain materials: what a wall pixel is made of. A wall-map cell holds 0 for free space or one of
//! these ids. Only names, ids, the PNG grey levels and the flat display colours live here; how a
//! material reacts (ice melting, baking) belongs to the fluid's rules.

/// Free space (not a wall).
pub const FREE: u8 = 0;
/// Plain rock: the default wall.
pub const ROCK: u8 = 1;
/// Ice: melts into water when hot fluid touches it.
pub const ICE: u8 = 2;
/// Soft ground: diggable earth.
pub const SOFT: u8 = 3;
/// Metal plates and pipes: never melts.
pub const METAL: u8 = 4;

/// `(id, name, grey level in a saved PNG, flat display colour)`. Every grey level is >= 128 so any
/// of them reads back as wall under the contract's rule, and distinct, so a saved bitmap keeps its
/// materials.
const TABLE: &[(u8, &str, u8, [u8; 3])] = &[
    (ROCK, "rock", 255, [92, 79, 68]),
    (ICE, "ice", 224, [168, 214, 240]),
    (SOFT, "soft", 192, [122, 92, 60]),
    (METAL, "metal", 160, [124, 133, 144]),
];

/// The known terrain materials, in id order.
pub fn all() -> impl Iterator<Item = (u8, &'static str)> {
    TABLE.iter().map(|&(id, name, _, _)| (id, name))
}

pub fn name(id: u8) -> Option<&'static str> {
    if id == FREE {
        return Some("free");
    }
    TABLE.iter().find(|e| e.0 == id).map(|e| e.1)
}

pub fn from_name(name: &str) -> Option<u8> {
    if name == "free" {
        return Some(FREE);
    }
    TABLE.iter().find(|e| e.1 == name).map(|e| e.0)
}

/// Grey level written for `id` in a saved wall PNG (0 for free space; unknown ids as rock).
pub fn png_grey(id: u8) -> u8 {
    if id == FREE {
        return 0;
    }
    TABLE.iter().find(|e| e.0 == id).map_or(255, |e| e.2)
}

/// The flat colour terrain of `id` is drawn in where it has no template art (magenta for an
/// unknown id, so that it shows).
pub fn color(id: u8) -> [u8; 3] {
    TABLE.iter().find(|e| e.0 == id).map_or([200, 0, 200], |e| e.3)
}

/// Material for a grey level read from a PNG: below 128 free, a known level its material, any other
/// bright value rock.
pub fn from_png_grey(grey: u8) -> u8 {
    if grey < 128 {
        return FREE;
    }
    TABLE.iter().find(|e| e.2 == grey).map_or(ROCK, |e| e.0)
}
