//! The material table flattened into the per-material arrays the jobs index by material id
//! (structure of arrays again: a job reads only the columns it needs). Rebuilt when the table
//! changes; derived data only, never edited directly.

use super::materials::{Category, MaterialTable, Transition};

#[derive(Clone, Debug, Default)]
pub(crate) struct MaterialArrays {
    pub radius: Vec<f32>,
    pub mass: Vec<f32>,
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
    /// `n × n`, per pair (a, b): the repulsion multiplier and the share of a push each side takes
    /// (in proportion to its inverse mass, 0 for solids; two solids take nothing). A collision
    /// reads one entry instead of dividing per pair.
    pub pair: Vec<[f32; 4]>,
    /// `n × n`, per pair (a, b): its heat coefficients (`heat::pair_coefficients`).
    pub heat_pair: Vec<[f32; 2]>,
    /// The same per material a, as rows over b (see [`PairRows`]); empty for tables of more
    /// than 16 materials.
    pub pair_rows: Vec<PairRows>,
}

/// Per material a, for every b (up to 16): repulsion, a's and b's shares, heat coefficients; one
/// row each, so that the collide job's AVX-512 step picks a lane's value by a permute instead of
/// a gather.
pub(crate) type PairRows = [[f32; 16]; 5];

/// The rows of `pair` and `heat_pair` (`n × n` each), or none when `n` exceeds 16.
pub(crate) fn pair_rows(pair: &[[f32; 4]], heat_pair: &[[f32; 2]], n: usize) -> Vec<PairRows> {
    if n > 16 || pair.len() < n * n || heat_pair.len() < n * n {
        return Vec::new();
    }
    (0..n)
        .map(|a| {
            let mut r = [[0.0f32; 16]; 5];
            for b in 0..n {
                let ([k, wa, wb, _], [hk, hr]) = (pair[a * n + b], heat_pair[a * n + b]);
                for (row, v) in r.iter_mut().zip([k, wa, wb, hk, hr]) {
                    row[b] = v;
                }
            }
            r
        })
        .collect()
}

impl MaterialArrays {
    pub(crate) fn new(m: &MaterialTable, substeps: u32) -> Self {
        let col = |f: &dyn Fn(&super::materials::Material) -> f32| m.iter().map(|(_, x)| f(x)).collect::<Vec<f32>>();
        let n = m.len();
        // Solids do not give way in a collision.
        let inv_mass = col(&|x| if x.category == Category::Solid { 0.0 } else { 1.0 / x.mass });
        let pair: Vec<[f32; 4]> = (0..n * n)
            .map(|k| {
                let (ia, ib) = (inv_mass[k / n], inv_mass[k % n]);
                let s = ia + ib;
                let (wa, wb) = if s > 0.0 { (ia / s, ib / s) } else { (0.0, 0.0) };
                [m.repulsion((k / n) as u8, (k % n) as u8), wa, wb, 0.0]
            })
            .collect();
        let (heat_cap, conductivity) = (col(&|x| x.mass * x.heat_capacity), col(&|x| x.conductivity));
        let heat_pair: Vec<[f32; 2]> = (0..n * n)
            .map(|k| {
                let (a, b) = (k / n, k % n);
                super::effects::heat::pair_coefficients(conductivity[a], conductivity[b], heat_cap[a], heat_cap[b])
            })
            .collect();
        MaterialArrays {
            radius: col(&|x| x.radius),
            mass: col(&|x| x.mass),
            gravity: col(&|x| x.gravity_scale),
            damping: col(&|x| x.damping),
            heat_cap,
            conductivity,
            temperature: col(&|x| x.temperature),
            transitions: m.iter().map(|(_, x)| (x.above, x.below)).collect(),
            mobile: m.iter().map(|(_, x)| x.is_mobile()).collect(),
            liquid: m.iter().map(|(_, x)| x.category == Category::Liquid).collect(),
            fade: col(&|x| x.lifetime.map_or(0.0, |l| 1.0 / (l * substeps as f32))),
            reports: m.iter().map(|(_, x)| x.reports_contacts).collect(),
            pair_rows: pair_rows(&pair, &heat_pair, n),
            pair,
            heat_pair,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.radius.len()
    }
}
