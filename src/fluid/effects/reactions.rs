//! Reaction rules: what happens when materials meet or pass a temperature. Plain data a stage can
//! extend, validated against the material table, and the per-particle decision the update job
//! takes with them. Owns no particle state; the update job applies what `decide` says.

use crate::fluid::error::{FluidError, in_range};
use crate::fluid::materials::{self, MaterialTable};
use crate::terrain;

/// "A (touching B) (above/below T) → A becomes X, B becomes Y, spawn Z", tried once per frame per
/// particle with probability `chance`.
///
/// Each particle decides for itself, from what it touched this frame: a particle of `a` that
/// meets the conditions becomes `a_into` (and may spawn); a particle of `touching` that touched an
/// `a` becomes `b_into`. The temperature conditions are `a`'s own. A particle changes at most once
/// per frame: the first rule that fires, in table order, wins — so two neighbours reacting with
/// the same particle in one frame convert it once.
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    pub a: u8,
    pub touching: Option<u8>,
    pub above: Option<f32>,
    pub below: Option<f32>,
    pub a_into: Option<u8>,
    pub b_into: Option<u8>,
    /// A new particle of this material next to the reacting `a`.
    pub spawn: Option<u8>,
    /// Probability per frame, 0..=1 (decided by a hash of the particle's id, the frame and the
    /// rule, so it is the same on any number of workers).
    pub chance: f32,
}

impl Rule {
    /// A contact rule with every optional part unset.
    pub fn contact(a: u8, touching: u8, chance: f32) -> Rule {
        Rule { a, touching: Some(touching), above: None, below: None, a_into: None, b_into: None, spawn: None, chance }
    }
}

/// Reactions between particles and the terrain.
#[derive(Clone, Debug, PartialEq)]
pub enum TerrainRule {
    /// Terrain pixels of `terrain` within reach of a particle hotter than `above` melt: each
    /// becomes a particle of `into`, and the hot particle loses `cost` degrees per pixel.
    Melt { terrain: u8, above: f32, into: u8, cost: f32 },
    /// A particle of `material` touching the terrain becomes a terrain pixel of `terrain`
    /// (probability `chance` per frame): settled rock joins the wall.
    Bake { material: u8, terrain: u8, chance: f32 },
}

/// The rules of a stage.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reactions {
    pub rules: Vec<Rule>,
    pub terrain: Vec<TerrainRule>,
}

/// Most particle rules (a rule index fits the spawn bookkeeping).
pub const MAX_RULES: usize = 64;

impl Reactions {
    /// No reactions at all.
    pub fn none() -> Self {
        Self::default()
    }

    /// The talk's reactions over [`MaterialTable::standard`]: magma cooled by water becomes rock
    /// (and the water boils off), magma melts ice (particles and ice terrain), liquid metal
    /// touching water releases toxic gas, and rock resting on the terrain bakes into it. Heat does
    /// the rest through the materials' transitions (water boils, magma sets, steam fades).
    pub fn standard() -> Self {
        use materials::{ICE, MAGMA, METAL, ROCK, STEAM, TOXIC_GAS, WATER};
        Reactions {
            rules: vec![
                Rule { a_into: Some(ROCK), b_into: Some(STEAM), ..Rule::contact(MAGMA, WATER, 0.15) },
                Rule { a_into: Some(WATER), ..Rule::contact(ICE, MAGMA, 0.3) },
                Rule { spawn: Some(TOXIC_GAS), ..Rule::contact(METAL, WATER, 0.02) },
            ],
            terrain: vec![
                TerrainRule::Melt { terrain: terrain::material::ICE, above: 300.0, into: WATER, cost: 120.0 },
                TerrainRule::Bake { material: ROCK, terrain: terrain::material::ROCK, chance: 0.01 },
            ],
        }
    }

    /// Every id known, every number in range.
    pub fn validate(&self, m: &MaterialTable) -> Result<(), FluidError> {
        let known = |id: u8| if m.get(id).is_some() { Ok(()) } else { Err(FluidError::UnknownMaterial(id)) };
        if self.rules.len() > MAX_RULES {
            return Err(FluidError::BadSetting { what: "reactions", why: format!("at most {MAX_RULES} rules") });
        }
        for r in &self.rules {
            known(r.a)?;
            for id in [r.touching, r.a_into, r.b_into, r.spawn].into_iter().flatten() {
                known(id)?;
            }
            in_range("reaction chance", r.chance, 0.0, 1.0)?;
            for t in [r.above, r.below].into_iter().flatten() {
                in_range("reaction temperature", t, -1e6, 1e6)?;
            }
            if r.b_into.is_some() && r.touching.is_none() {
                return Err(FluidError::BadSetting {
                    what: "reaction",
                    why: "'b_into' needs a 'touching' material".into(),
                });
            }
            if r.a_into.is_none() && r.b_into.is_none() && r.spawn.is_none() {
                return Err(FluidError::BadSetting { what: "reaction", why: "a rule that changes nothing".into() });
            }
        }
        for t in &self.terrain {
            match *t {
                TerrainRule::Melt { terrain, above, into, cost } => {
                    terrain_known(terrain)?;
                    known(into)?;
                    in_range("melt temperature", above, -1e6, 1e6)?;
                    in_range("melt cost", cost, 0.0, 1e6)?;
                }
                TerrainRule::Bake { material, terrain, chance } => {
                    known(material)?;
                    terrain_known(terrain)?;
                    in_range("bake chance", chance, 0.0, 1.0)?;
                }
            }
        }
        Ok(())
    }
}

fn terrain_known(id: u8) -> Result<(), FluidError> {
    if id != terrain::material::FREE && terrain::material::name(id).is_some() {
        Ok(())
    } else {
        Err(FluidError::BadSetting { what: "terrain rule", why: format!("unknown terrain material id {id}") })
    }
}

/// The part of [`chance_draw`]'s hash input that the frame and the salt give (the id is xored
/// into it).
#[inline]
pub(crate) fn draw_key(frame: u64, salt: u32) -> u64 {
    frame.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ ((salt as u64) << 40)
}

/// The multipliers of [`chance_draw`]'s finaliser (the update's AVX2 lanes take them too).
pub(crate) const DRAW_MULTIPLIERS: [u64; 2] = [0xff51_afd7_ed55_8ccd, 0xc4ce_b9fe_1a85_ec53];

/// A uniform draw in 0..1 from a particle id, a frame and a salt: the same whoever computes it.
#[inline]
pub(crate) fn chance_draw(id: u32, frame: u64, salt: u32) -> f32 {
    let mut h = (id as u64) ^ draw_key(frame, salt);
    h ^= h >> 33;
    h = h.wrapping_mul(DRAW_MULTIPLIERS[0]);
    h ^= h >> 33;
    h = h.wrapping_mul(DRAW_MULTIPLIERS[1]);
    h ^= h >> 33;
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// What a particle does this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Decision {
    /// Its new material, if it changes.
    pub into: Option<u8>,
    /// The index of the rule whose spawn it makes.
    pub spawn_rule: Option<u8>,
}

/// Per material (at most 64), the rules of `active` it can take part in, as reactant a or as a
/// converted partner b: the only rules [`decide`] can act on for it, so that walking just those
/// (in the same order) decides the same.
pub(crate) fn rules_by_material(rules: &[Rule], active: u64) -> [u64; 64] {
    let mut of = [0u64; 64];
    let mut bits = active;
    while bits != 0 {
        let ri = bits.trailing_zeros();
        bits &= bits - 1;
        let Some(r) = rules.get(ri as usize) else { continue };
        if let Some(m) = of.get_mut(r.a as usize) {
            *m |= 1 << ri;
        }
        if let (Some(b), Some(_)) = (r.touching, r.b_into)
            && let Some(m) = of.get_mut(b as usize)
        {
            *m |= 1 << ri;
        }
    }
    of
}

/// Per material, what can make [`decide`] act on a particle of it, so that the update can tell
/// in a lane loop which particles no rule or transition can touch this frame (most of them).
/// Tables of words (no bools), so that a lane loop can gather from them.
#[derive(Clone, Copy)]
pub(crate) struct Calm {
    /// The materials whose touch one of its rules needs (as the reacting `a` or as the `b`).
    touch: [u64; 64],
    /// 1 where one of its rules needs no touch at all: then it is never calm.
    open: [u32; 64],
    /// Its transitions' temperatures (±∞ where it has none): calm from `below` to `above`.
    below: [f32; 64],
    above: [f32; 64],
}

impl Calm {
    /// From the per-material active rules (see [`rules_by_material`]) and the transitions.
    pub(crate) fn new(
        rules: &[Rule],
        rules_of: &[u64; 64],
        transitions: &[(Option<materials::Transition>, Option<materials::Transition>)],
    ) -> Calm {
        let mut c = Calm { touch: [0; 64], open: [0; 64], below: [f32::NEG_INFINITY; 64], above: [f32::INFINITY; 64] };
        for (mat, &of) in rules_of.iter().enumerate() {
            let mut bits = of;
            while bits != 0 {
                let ri = bits.trailing_zeros();
                bits &= bits - 1;
                let Some(r) = rules.get(ri as usize) else { continue };
                if r.a as usize == mat {
                    match r.touching {
                        Some(b) if b < 64 => c.touch[mat] |= 1 << b,
                        _ => c.open[mat] = 1,
                    }
                }
                if r.touching == Some(mat as u8) && r.b_into.is_some() {
                    c.touch[mat] |= 1u64.checked_shl(r.a as u32).unwrap_or(0);
                    c.open[mat] |= u32::from(r.a >= 64);
                }
            }
            if let Some((above, below)) = transitions.get(mat) {
                c.above[mat] = above.map_or(f32::INFINITY, |t| t.temperature);
                c.below[mat] = below.map_or(f32::NEG_INFINITY, |t| t.temperature);
            }
        }
        c
    }

    /// The tables (touch, open, below, above), for the vector form of [`Calm::is_calm`] in the
    /// update job.
    pub(crate) fn tables(&self) -> (&[u64; 64], &[u32; 64], &[f32; 64], &[f32; 64]) {
        (&self.touch, &self.open, &self.below, &self.above)
    }

    /// A `Calm` of given tables (tests of the vector form).
    #[cfg(test)]
    pub(crate) fn from_tables(touch: [u64; 64], open: [u32; 64], below: [f32; 64], above: [f32; 64]) -> Calm {
        Calm { touch, open, below, above }
    }

    /// True only where [`decide`] (with the same rules, transitions, material, temperature and
    /// touches) returns no decision: no rule's touch is there, none needs no touch, and no
    /// transition's temperature is crossed (compared as `decide` compares).
    #[inline(always)]
    pub(crate) fn is_calm(&self, mat: usize, temp: f32, touched: u64) -> bool {
        let m = mat.min(63);
        let crossed = temp > self.above[m] || temp < self.below[m];
        // `&`, not `&&`: a lane loop of these has no branch.
        (mat < 64) & (touched & self.touch[m] == 0) & (self.open[m] == 0) & !crossed
    }
}

/// The rules (and then the material's own transitions) for one particle of material `mat` at
/// `temp` that touched the materials of mask `touched` this frame.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn decide(
    rules: &[Rule],
    active: u64,
    transitions: &[(Option<materials::Transition>, Option<materials::Transition>)],
    mat: u8,
    temp: f32,
    touched: u64,
    id: u32,
    frame: u64,
) -> Decision {
    let mut bits = active;
    while bits != 0 {
        let ri = bits.trailing_zeros();
        bits &= bits - 1;
        let r = &rules[ri as usize];
        if r.a == mat {
            let touch_ok = r.touching.is_none_or(|b| touched & (1u64 << b) != 0);
            let temp_ok = r.above.is_none_or(|t| temp > t) && r.below.is_none_or(|t| temp < t);
            if touch_ok && temp_ok && chance_draw(id, frame, ri) < r.chance {
                return Decision { into: r.a_into, spawn_rule: r.spawn.map(|_| ri as u8) };
            }
        }
        if let (Some(b), Some(y)) = (r.touching, r.b_into)
            && b == mat
            && touched & (1u64 << r.a) != 0
            && chance_draw(id, frame, ri + 64) < r.chance
        {
            return Decision { into: Some(y), spawn_rule: None };
        }
    }
    let (above, below) = transitions[mat as usize];
    if let Some(t) = above
        && temp > t.temperature
    {
        return Decision { into: Some(t.into), spawn_rule: None };
    }
    if let Some(t) = below
        && temp < t.temperature
    {
        return Decision { into: Some(t.into), spawn_rule: None };
    }
    Decision::default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_uniform_enough_and_reproducible() {
        let n = 100_000;
        let mean: f32 = (0..n).map(|i| chance_draw(i, 7, 3)).sum::<f32>() / n as f32;
        // The mean of n uniform draws has a standard deviation of 0.29 / sqrt(n) ≈ 0.001.
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert_eq!(chance_draw(42, 9, 1), chance_draw(42, 9, 1));
        assert_ne!(chance_draw(42, 9, 1), chance_draw(42, 10, 1));
    }

    #[test]
    fn the_first_rule_that_fires_wins() {
        let rules = vec![
            Rule { a_into: Some(3), ..Rule::contact(0, 1, 1.0) },
            Rule { a_into: Some(4), ..Rule::contact(0, 2, 1.0) },
        ];
        let tr = vec![(None, None); 5];
        // Touching both 1 and 2: rule 0 wins.
        let d = decide(&rules, 0b11, &tr, 0, 20.0, 0b110, 5, 1);
        assert_eq!(d.into, Some(3));
        // Only 2: rule 1.
        assert_eq!(decide(&rules, 0b11, &tr, 0, 20.0, 0b100, 5, 1).into, Some(4));
        // Rule 0 inactive in the plan: rule 1 even when touching 1 and 2.
        assert_eq!(decide(&rules, 0b10, &tr, 0, 20.0, 0b110, 5, 1).into, Some(4));
    }

    #[test]
    fn a_materials_own_rules_decide_as_all_of_them_do() {
        // Rules with a and b sides, temperatures, chances and spawns over five materials; 3 ->
        // 4 on cooling as a transition.
        let rules = vec![
            Rule { a_into: Some(3), b_into: Some(2), ..Rule::contact(0, 1, 1.0) },
            Rule { a_into: Some(4), spawn: Some(2), ..Rule::contact(1, 2, 0.5) },
            Rule { a_into: Some(1), b_into: Some(4), above: Some(50.0), ..Rule::contact(2, 0, 0.7) },
            Rule { a_into: Some(0), below: Some(10.0), touching: None, ..Rule::contact(3, 0, 1.0) },
            Rule { b_into: Some(0), ..Rule::contact(4, 3, 0.9) },
        ];
        let mut tr = vec![(None, None); 5];
        tr[3].1 = Some(crate::fluid::materials::Transition { temperature: 5.0, into: 4 });
        for active in [0b11111u64, 0b10101, 0b01010, 0] {
            let of = rules_by_material(&rules, active);
            assert_eq!(of[5..], [0; 59], "only materials that rules name have rules");
            let mut acted = 0;
            for mat in 0..5u8 {
                for touched in 0..32u64 {
                    for (temp, id) in [(0.0, 1), (20.0, 7), (60.0, 11), (3.0, 12345)] {
                        let all = decide(&rules, active, &tr, mat, temp, touched, id, 9);
                        let own = decide(&rules, of[mat as usize], &tr, mat, temp, touched, id, 9);
                        assert_eq!(own, all, "material {mat} touching {touched:b} at {temp} (active {active:b})");
                        acted += (all != Decision::default()) as u32;
                    }
                }
            }
            // Calm means no decision, and some cases are calm.
            let calm = Calm::new(&rules, &of, &tr);
            let mut calm_cases = 0;
            for mat in 0..5u8 {
                for touched in 0..32u64 {
                    for (temp, id) in [(0.0, 1), (20.0, 7), (60.0, 11), (3.0, 12345), (f32::NAN, 3)] {
                        if calm.is_calm(mat as usize, temp, touched) {
                            calm_cases += 1;
                            let d = decide(&rules, of[mat as usize], &tr, mat, temp, touched, id, 9);
                            assert_eq!(d, Decision::default(), "calm material {mat} touching {touched:b} at {temp}");
                        }
                    }
                }
            }
            assert!(calm_cases > 0, "active {active:b}: nothing calm");
            // The comparison means something: rules fire in it whenever any is active.
            assert_eq!(acted > 0, active != 0 || tr.iter().any(|t| t.1.is_some()));
        }
    }
}
