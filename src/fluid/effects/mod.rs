//! Effects on demand: from the stage's materials, rules and content, the frame plan says which
//! passes and per-pair terms run — heat, touch masks, reactions, phase changes, fading, terrain
//! reactions, interactor reports, motion events, solids and gases. A water-only stage gets the
//! empty plan and runs the bare core. The plan is rebuilt when the content changes (a spawn of a
//! new material, a reaction, an edit). Owns the plan logic; the jobs read the plan.

pub(crate) mod contacts;
pub(crate) mod heat;
pub(crate) mod motion;
pub mod reactions;
pub(crate) mod terrain;

use super::materials::{Category, MaterialTable};
use reactions::{Reactions, TerrainRule};

/// What runs this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EffectsPlan {
    /// Heat conduction in the collide and gather jobs.
    pub heat: bool,
    /// Temperatures are kept (heat, phase changes, temperature rules or melting need them).
    pub temperatures: bool,
    /// Touch masks (what each particle touched) in the collide and gather jobs.
    pub contacts: bool,
    /// The rules whose reactants are present, as bits of rule indices.
    pub rules: u64,
    /// Materials with temperature thresholds are present.
    pub transitions: bool,
    /// Some active rule spawns particles.
    pub spawns: bool,
    /// A fading material (gas) is present.
    pub fade: bool,
    /// Terrain that melts, and something hot enough to melt it.
    pub melt: bool,
    /// A baking material is present.
    pub bake: bool,
    /// Particles attached to game objects that report contacts.
    pub interactors: bool,
    /// Someone listens for motion events.
    pub motion_events: bool,
    /// Solids are present (they do not move; the pressure leaves them out).
    pub solids: bool,
    /// Non-liquids are present (the pressure projection holds only liquids).
    pub non_liquids: bool,
}

impl EffectsPlan {
    /// Nothing beyond the bare core.
    pub fn is_bare(&self) -> bool {
        *self == Self::default()
    }

    /// The update job needs its per-particle effects path.
    pub fn particle_effects(&self) -> bool {
        self.rules != 0 || self.transitions || self.fade || self.motion_events || self.solids || self.non_liquids
    }

    /// The collide and gather jobs need their effects path.
    pub fn pair_effects(&self) -> bool {
        self.heat || self.contacts
    }

    /// The names of what runs, for reports (`run --json`, the editor's profiler).
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        for (on, name) in [
            (self.heat, "heat"),
            (self.contacts, "contacts"),
            (self.rules != 0, "reactions"),
            (self.transitions, "phase-changes"),
            (self.spawns, "spawns"),
            (self.fade, "fade"),
            (self.melt, "melt"),
            (self.bake, "bake"),
            (self.interactors, "interactors"),
            (self.motion_events, "motion-events"),
            (self.solids, "solids"),
            (self.non_liquids, "non-liquids"),
        ] {
            if on {
                v.push(name);
            }
        }
        v
    }
}

/// What the plan is built from: the stage's tables and a summary of its content.
pub(crate) struct Content<'a> {
    pub materials: &'a MaterialTable,
    pub reactions: &'a Reactions,
    /// Particles per material id.
    pub counts: &'a [u32],
    /// Lowest and highest temperature of any particle.
    pub temp_range: (f32, f32),
    /// Lowest and highest temperature among particles of conducting materials (equal when there
    /// are none or all are alike).
    pub conducting_range: (f32, f32),
    /// Terrain materials present in the wall bitmap, as bits.
    pub terrain_bits: u64,
    pub owners: bool,
    pub listen_motion: bool,
}

pub(crate) fn build(c: &Content) -> EffectsPlan {
    let present = |id: u8| c.counts.get(id as usize).is_some_and(|&n| n > 0);
    let mats = || c.materials.iter().filter(|(id, _)| present(*id));
    let mut plan = EffectsPlan {
        heat: mats().any(|(_, m)| m.conductivity > 0.0) && c.conducting_range.0 < c.conducting_range.1,
        // A threshold matters only if some temperature can reach it: heat flows, or a particle
        // already sits past its material's threshold.
        transitions: mats().any(|(_, m)| {
            m.above.is_some_and(|t| t.temperature < c.temp_range.1)
                || m.below.is_some_and(|t| t.temperature > c.temp_range.0)
        }),
        fade: mats().any(|(_, m)| m.lifetime.is_some()),
        solids: mats().any(|(_, m)| m.category == Category::Solid),
        non_liquids: mats().any(|(_, m)| m.category != Category::Liquid),
        interactors: c.owners && mats().any(|(_, m)| m.reports_contacts),
        motion_events: c.listen_motion,
        ..EffectsPlan::default()
    };
    plan.transitions |= plan.heat && mats().any(|(_, m)| m.above.is_some() || m.below.is_some());
    let mut temp_rules = false;
    let mut touch_rules = false;
    for (i, r) in c.reactions.rules.iter().enumerate() {
        if present(r.a) && r.touching.is_none_or(present) {
            plan.rules |= 1u64 << i;
            plan.spawns |= r.spawn.is_some();
            temp_rules |= r.above.is_some() || r.below.is_some();
            touch_rules |= r.touching.is_some();
        }
    }
    for t in &c.reactions.terrain {
        match *t {
            TerrainRule::Melt { terrain, above, .. } => {
                plan.melt |= c.terrain_bits & (1u64 << terrain) != 0 && c.temp_range.1 > above;
            }
            TerrainRule::Bake { material, .. } => plan.bake |= present(material),
        }
    }
    plan.spawns |= plan.melt;
    plan.contacts = touch_rules || plan.interactors;
    plan.temperatures = plan.heat || plan.transitions || plan.melt || temp_rules;
    plan
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::materials::{self, MaterialTable};

    fn content<'a>(m: &'a MaterialTable, r: &'a Reactions, counts: &'a [u32]) -> Content<'a> {
        Content {
            materials: m,
            reactions: r,
            counts,
            temp_range: (20.0, 20.0),
            conducting_range: (20.0, 20.0),
            terrain_bits: 0b10,
            owners: false,
            listen_motion: false,
        }
    }

    #[test]
    fn water_alone_gets_the_bare_core_even_with_every_rule_loaded() {
        let (m, r) = (MaterialTable::standard(), Reactions::standard());
        let mut counts = vec![0u32; m.len()];
        counts[materials::WATER as usize] = 1000;
        let mut c = content(&m, &r, &counts);
        // Water could boil or freeze, but at an even 20 degrees nothing can get it there.
        assert!(build(&c).is_bare());
        c.temp_range = (20.0, 150.0);
        assert!(build(&c).transitions, "some water is past its boiling point");
        // The water-only table: nothing at all.
        let w = MaterialTable::water_only();
        c.materials = &w;
        assert!(build(&c).is_bare());
    }

    #[test]
    fn reactions_turn_on_only_with_both_reactants() {
        let (m, r) = (MaterialTable::standard(), Reactions::standard());
        let mut counts = vec![0u32; m.len()];
        counts[materials::MAGMA as usize] = 10;
        let mut c = content(&m, &r, &counts);
        c.temp_range = (1200.0, 1200.0);
        c.conducting_range = (1200.0, 1200.0);
        let plan = build(&c);
        assert_eq!(plan.rules, 0, "magma alone reacts with nothing");
        assert!(!plan.melt, "the map holds only rock");
        c.terrain_bits |= 1 << crate::terrain::material::ICE;
        assert!(build(&c).melt, "hot magma and ice terrain");
        let mut counts2 = counts.clone();
        counts2[materials::WATER as usize] = 10;
        let mut c2 = content(&m, &r, &counts2);
        c2.temp_range = (20.0, 1200.0);
        c2.conducting_range = (20.0, 1200.0);
        let plan = build(&c2);
        assert_eq!(plan.rules, 0b001, "magma + water");
        assert!(plan.heat && plan.contacts && plan.temperatures);
    }
}
