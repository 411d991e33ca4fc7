//! Fluid materials: what a particle is made of (radius, mass, how gravity and drag act on it) and
//! how strongly each pair of materials repels (the matrix that gives specific gravity). The table
//! is plain data a stage can extend; the solver only reads it.

use super::error::{FluidError, in_range};

/// The three categories of the talk: each is rendered into its own buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Category {
    Solid,
    Liquid,
    Gas,
}

/// A phase change: past `temperature` (degrees), the particle becomes material `into`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    pub temperature: f32,
    pub into: u8,
}

/// One material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub category: Category,
    /// Natural radius, px.
    pub radius: f32,
    /// Mass relative to water (1). Heavier particles move less in a collision and are lifted less
    /// by the pressure, so they sink (specific gravity).
    pub mass: f32,
    /// Multiplier of the stage's gravity (negative: rises, like gas).
    pub gravity_scale: f32,
    /// Extra fraction of velocity lost per frame (viscosity-like).
    pub damping: f32,
    /// Display colour, sRGB.
    pub color: [u8; 3],
    /// Heat capacity per unit mass: a particle holds `mass × heat_capacity × temperature` of heat.
    pub heat_capacity: f32,
    /// How readily heat crosses a contact, per frame (0: an insulator). A pair conducts with the
    /// harmonic mean of its two conductivities, so an insulator on either side stops the flow.
    pub conductivity: f32,
    /// The temperature a particle of this material is born with, degrees.
    pub temperature: f32,
    /// Above this temperature the particle turns into another material (ice melts, water boils).
    pub above: Option<Transition>,
    /// Below this temperature the particle turns into another material (magma sets, steam condenses).
    pub below: Option<Transition>,
    /// Mean lifetime in frames (gas fades): every frame a particle goes with probability
    /// 1 / lifetime, decided by a hash of its id and the frame, so no age needs storing.
    pub lifetime: Option<f32>,
    /// Contacts of particles of this material are reported to the game (interactors: solid
    /// particles attached to a game object and moved by its commands).
    pub reports_contacts: bool,
}

impl Material {
    /// A liquid with water's thermal behaviour and no phase changes.
    pub fn liquid(name: &str, radius: f32, mass: f32, color: [u8; 3]) -> Self {
        Material {
            name: name.to_string(),
            category: Category::Liquid,
            radius,
            mass,
            gravity_scale: 1.0,
            damping: 0.0,
            color,
            heat_capacity: 1.0,
            conductivity: 0.0,
            temperature: 20.0,
            above: None,
            below: None,
            lifetime: None,
            reports_contacts: false,
        }
    }

    /// A solid: it stays where it is (infinite mass in collisions), an obstacle for the fluid.
    pub fn solid(name: &str, radius: f32, color: [u8; 3]) -> Self {
        Material { category: Category::Solid, ..Self::liquid(name, radius, 3.0, color) }
    }

    /// A gas: light, rising, fading.
    pub fn gas(name: &str, radius: f32, color: [u8; 3]) -> Self {
        Material {
            category: Category::Gas,
            mass: 0.1,
            gravity_scale: -0.3,
            damping: 0.04,
            lifetime: Some(300.0),
            ..Self::liquid(name, radius, 0.1, color)
        }
    }

    /// Solids (interactors among them) do not move by themselves.
    pub fn is_mobile(&self) -> bool {
        self.category != Category::Solid
    }

    /// Whether anything about this material depends on or changes temperature.
    pub fn is_thermal(&self) -> bool {
        self.conductivity > 0.0 || self.above.is_some() || self.below.is_some()
    }

    pub fn validate(&self) -> Result<(), FluidError> {
        in_range("material radius", self.radius, 0.05, 8.0)?;
        in_range("material mass", self.mass, 1e-3, 1e3)?;
        in_range("material gravity_scale", self.gravity_scale, -10.0, 10.0)?;
        in_range("material damping", self.damping, 0.0, 1.0)?;
        in_range("material heat_capacity", self.heat_capacity, 1e-3, 1e3)?;
        in_range("material conductivity", self.conductivity, 0.0, 1.0)?;
        in_range("material temperature", self.temperature, -1e6, 1e6)?;
        for t in [self.above, self.below].into_iter().flatten() {
            in_range("material transition temperature", t.temperature, -1e6, 1e6)?;
        }
        if let (Some(a), Some(b)) = (self.above, self.below)
            && a.temperature <= b.temperature
        {
            return Err(FluidError::BadSetting {
                what: "material transition",
                why: format!(
                    "'{}': 'above' ({}) must be higher than 'below' ({})",
                    self.name, a.temperature, b.temperature
                ),
            });
        }
        if let Some(l) = self.lifetime {
            in_range("material lifetime", l, 1.0, 1e9)?;
        }
        if self.name.is_empty() || self.name.len() > 64 {
            return Err(FluidError::BadSetting { what: "material name", why: "1 to 64 bytes".into() });
        }
        Ok(())
    }
}

/// The id of the built-in water (in every shipped table).
pub const WATER: u8 = 0;
/// Ids of the other materials of [`MaterialTable::standard`].
pub const OIL: u8 = 1;
pub const MAGMA: u8 = 2;
pub const ROCK: u8 = 3;
pub const ICE: u8 = 4;
pub const STEAM: u8 = 5;
pub const METAL: u8 = 6;
pub const TOXIC_GAS: u8 = 7;
pub const INTERACTOR: u8 = 8;

/// The materials of a simulation, indexed by id, with the pair repulsion matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialTable {
    materials: Vec<Material>,
    /// `repulsion[a * n + b]`: multiplier of the stiffness between materials a and b (symmetric).
    repulsion: Vec<f32>,
}

impl Default for MaterialTable {
    fn default() -> Self {
        Self::water_only()
    }
}

impl MaterialTable {
    /// Just water (id 0).
    pub fn water_only() -> Self {
        let mut t = MaterialTable { materials: Vec::new(), repulsion: Vec::new() };
        t.add(Material::liquid("water", 0.5, 1.0, [40, 110, 230])).expect("water is valid");
        t
    }

    /// The shipped materials, ids as the constants of this module: water, oil, magma, rock (solid),
    /// ice (solid), steam, liquid metal, toxic gas and the interactor. Temperatures are degrees
    /// Celsius in spirit; heat capacities and conductivities are tuned for play, not physics.
    pub fn standard() -> Self {
        let mut t = Self::water_only();
        let water = &mut t.materials[0];
        water.heat_capacity = 4.0;
        water.conductivity = 0.3;
        water.above = Some(Transition { temperature: 100.0, into: STEAM });
        water.below = Some(Transition { temperature: -5.0, into: ICE });
        let add = |t: &mut Self, m: Material, id: u8| {
            let got = t.add(m).expect("the shipped materials are valid");
            debug_assert_eq!(got, id);
        };
        add(
            &mut t,
            Material {
                damping: 0.01,
                heat_capacity: 2.0,
                conductivity: 0.1,
                ..Material::liquid("oil", 0.5, 0.7, [200, 150, 40])
            },
            OIL,
        );
        add(
            &mut t,
            Material {
                damping: 0.08,
                heat_capacity: 1.0,
                conductivity: 0.5,
                temperature: 1200.0,
                below: Some(Transition { temperature: 600.0, into: ROCK }),
                ..Material::liquid("magma", 0.5, 2.0, [255, 90, 20])
            },
            MAGMA,
        );
        add(
            &mut t,
            Material {
                heat_capacity: 0.8,
                conductivity: 0.4,
                above: Some(Transition { temperature: 1100.0, into: MAGMA }),
                ..Material::solid("rock", 0.5, [110, 90, 80])
            },
            ROCK,
        );
        add(
            &mut t,
            Material {
                mass: 0.9,
                heat_capacity: 2.0,
                conductivity: 0.5,
                temperature: -10.0,
                above: Some(Transition { temperature: 0.0, into: WATER }),
                ..Material::solid("ice", 0.5, [190, 230, 255])
            },
            ICE,
        );
        add(
            &mut t,
            Material {
                heat_capacity: 2.0,
                conductivity: 0.05,
                temperature: 110.0,
                lifetime: Some(240.0),
                ..Material::gas("steam", 0.5, [230, 230, 240])
            },
            STEAM,
        );
        add(
            &mut t,
            Material { heat_capacity: 0.5, conductivity: 0.8, ..Material::liquid("metal", 0.5, 6.0, [190, 195, 205]) },
            METAL,
        );
        add(
            &mut t,
            Material { gravity_scale: -0.2, lifetime: Some(400.0), ..Material::gas("toxic-gas", 0.5, [120, 220, 60]) },
            TOXIC_GAS,
        );
        add(
            &mut t,
            Material { reports_contacts: true, ..Material::solid("interactor", 0.5, [255, 0, 200]) },
            INTERACTOR,
        );
        // Oil and water keep apart; everything else repels alike.
        t.set_repulsion(WATER, OIL, 1.5).expect("valid pair");
        t
    }

    /// Checks what single materials cannot: every transition names a material of the table.
    pub fn validate_links(&self) -> Result<(), FluidError> {
        for m in &self.materials {
            for t in [m.above, m.below].into_iter().flatten() {
                if t.into as usize >= self.materials.len() {
                    return Err(FluidError::BadSetting {
                        what: "material transition",
                        why: format!("'{}' turns into unknown material id {}", m.name, t.into),
                    });
                }
            }
        }
        Ok(())
    }

    /// Replaces a material (same id), validated.
    pub fn set(&mut self, id: u8, m: Material) -> Result<(), FluidError> {
        m.validate()?;
        if self.materials.iter().enumerate().any(|(i, o)| o.name == m.name && i != id as usize) {
            return Err(FluidError::BadSetting { what: "materials", why: format!("'{}' defined twice", m.name) });
        }
        let slot = self.materials.get_mut(id as usize).ok_or(FluidError::UnknownMaterial(id))?;
        *slot = m;
        Ok(())
    }

    /// Adds a material (repulsion 1 with every other); returns its id.
    pub fn add(&mut self, m: Material) -> Result<u8, FluidError> {
        m.validate()?;
        if self.materials.len() >= 64 {
            return Err(FluidError::BadSetting { what: "materials", why: "at most 64 materials".into() });
        }
        if self.materials.iter().any(|o| o.name == m.name) {
            return Err(FluidError::BadSetting { what: "materials", why: format!("'{}' defined twice", m.name) });
        }
        let n = self.materials.len();
        let mut rep = vec![1.0; (n + 1) * (n + 1)];
        for a in 0..n {
            for b in 0..n {
                rep[a * (n + 1) + b] = self.repulsion[a * n + b];
            }
        }
        self.materials.push(m);
        self.repulsion = rep;
        Ok(n as u8)
    }

    /// Sets the repulsion multiplier of a pair (both orders).
    pub fn set_repulsion(&mut self, a: u8, b: u8, value: f32) -> Result<(), FluidError> {
        let n = self.materials.len();
        for id in [a, b] {
            if id as usize >= n {
                return Err(FluidError::UnknownMaterial(id));
            }
        }
        in_range("repulsion", value, 0.0, 16.0)?;
        self.repulsion[a as usize * n + b as usize] = value;
        self.repulsion[b as usize * n + a as usize] = value;
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.materials.len()
    }

    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    pub fn get(&self, id: u8) -> Option<&Material> {
        self.materials.get(id as usize)
    }

    pub fn by_name(&self, name: &str) -> Option<u8> {
        self.materials.iter().position(|m| m.name == name).map(|i| i as u8)
    }

    pub fn iter(&self) -> impl Iterator<Item = (u8, &Material)> {
        self.materials.iter().enumerate().map(|(i, m)| (i as u8, m))
    }

    #[inline]
    pub fn repulsion(&self, a: u8, b: u8) -> f32 {
        self.repulsion[a as usize * self.materials.len() + b as usize]
    }

    /// The largest natural radius of any material.
    pub fn max_radius(&self) -> f32 {
        self.materials.iter().map(|m| m.radius).fold(0.0, f32::max)
    }
}
