//! The material table flattened into the per-material arrays the jobs index by material id
//! (structure of arrays again: a job reads only the columns it needs). Rebuilt when the table
//! changes; derived data only, never edited directly.

use super::materials::{Category, MaterialTable, Transition};

#[derive(Clone, Debug, Default)]
pub(crate) struct MaterialArrays {
    pub radius: Vec<f32>,
    pub mass: Vec<f32>,
    /// 1 / mass, or 0 for solids (they do not give way in a collision).
    pub inv_mass: Vec<f32>,
    pub gravity: Vec<f32>,
    pub damping: Vec<f32>,
    /// Heat capacity of one particle: mass × specific heat.
    pub heat_cap: Vec<f32>,
    pub conductivity: Vec<f32>,
    /// Birth temperature.
    pub temperature: Vec<f32>,
    pub transitions: Vec<(Option<Transition>, Option<Transition>)>,
    pub mobile: Vec<bool>,
    pub liquid: Vec<bool>,
    /// Chance per substep of fading (0: never).
    pub fade: Vec<f32>,
    pub reports: Vec<bool>,
    /// `n × n` repulsion multipliers.
    pub repulsion: Vec<f32>,
    /// `n × n`, per pair (a, b): the repulsion multiplier and the share of a push each side takes
    /// (in proportion to its inverse mass; two solids take nothing). A collision reads one entry
    /// instead of dividing per pair.
    pub pair: Vec<[f32; 4]>,
}

impl MaterialArrays {
    pub(crate) fn new(m: &MaterialTable, substeps: u32) -> Self {
        let col = |f: &dyn Fn(&super::materials::Material) -> f32| m.iter().map(|(_, x)| f(x)).collect::<Vec<f32>>();
        let n = m.len();
        MaterialArrays {
            radius: col(&|x| x.radius),
            mass: col(&|x| x.mass),
            inv_mass: col(&|x| if x.category == Category::Solid { 0.0 } else { 1.0 / x.mass }),
            gravity: col(&|x| x.gravity_scale),
            damping: col(&|x| x.damping),
            heat_cap: col(&|x| x.mass * x.heat_capacity),
            conductivity: col(&|x| x.conductivity),
            temperature: col(&|x| x.temperature),
            transitions: m.iter().map(|(_, x)| (x.above, x.below)).collect(),
            mobile: m.iter().map(|(_, x)| x.is_mobile()).collect(),
            liquid: m.iter().map(|(_, x)| x.category == Category::Liquid).collect(),
            fade: col(&|x| x.lifetime.map_or(0.0, |l| 1.0 / (l * substeps as f32))),
            reports: m.iter().map(|(_, x)| x.reports_contacts).collect(),
            repulsion: (0..n * n).map(|k| m.repulsion((k / n) as u8, (k % n) as u8)).collect(),
            pair: Vec::new(),
        }
        .with_pairs()
    }

    fn with_pairs(mut self) -> Self {
        let n = self.len();
        self.pair = (0..n * n)
            .map(|k| {
                let (ia, ib) = (self.inv_mass[k / n], self.inv_mass[k % n]);
                let s = ia + ib;
                let (wa, wb) = if s > 0.0 { (ia / s, ib / s) } else { (0.0, 0.0) };
                [self.repulsion[k], wa, wb, 0.0]
            })
            .collect();
        self
    }

    pub(crate) fn len(&self) -> usize {
        self.radius.len()
    }
}
