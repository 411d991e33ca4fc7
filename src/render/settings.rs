//! Renderer settings: the off-screen buffer's resolution, the metaball kernel, blur, thresholds,
//! afterimage, flow and haze, and the overlays. Plain data with documented units.

use crate::render::RenderError;

/// Debug overlays drawn over the composed frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overlays {
    /// The wall bitmap, tinted.
    pub wall: bool,
    /// The signed distance field as isolines.
    pub field: bool,
    /// Collision grid cell lines, every `grid_cell` world px (0: off).
    pub grid_cell: f32,
    /// Every particle as a dot in its material's colour.
    pub particles: bool,
    /// Particles coloured by temperature (blue cold … red hot).
    pub temperature: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Off-screen buffer pixels per world px (0.25..=4; 1 = one buffer pixel per wall pixel).
    pub buffer_scale: f32,
    /// Metaball kernel radius, world px.
    pub kernel_radius: f32,
    /// Separable blur passes of the [1 2 1] kernel on the buffer (0..=4).
    pub blur_passes: u32,
    /// Density at which fluid begins (one particle's centre is 1.0).
    pub threshold: f32,
    /// Half-width of the anti-aliasing smoothstep around the threshold, in density.
    pub edge: f32,
    /// Below this density the fluid is drawn as its lighter surface band.
    pub surface: f32,
    /// Fraction of the buffer kept from the last frame (0: cleared every frame; the talk's
    /// afterimage keeps falling streams continuous).
    pub afterimage: f32,
    /// Draw the flow pattern on liquids.
    pub flow: bool,
    /// Half-width around 0.5 of the mean UV where the flow pattern shows.
    pub flow_width: f32,
    /// Refraction behind water and shimmer near hot material.
    pub haze: bool,
    /// Largest displacement of the haze, output px per unit of UV deviation.
    pub haze_strength: f32,
    /// Temperature above which a particle heats the air (degrees).
    pub haze_temperature: f32,
    /// Worker threads of the build, splat and compose jobs (the result does not depend on it).
    pub workers: usize,
    pub overlays: Overlays,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            buffer_scale: 1.0,
            kernel_radius: 1.3,
            blur_passes: 1,
            threshold: 0.55,
            edge: 0.12,
            surface: 0.9,
            afterimage: 0.55,
            flow: true,
            flow_width: 0.03,
            haze: true,
            haze_strength: 6.0,
            haze_temperature: 400.0,
            workers: 2,
            overlays: Overlays::default(),
        }
    }
}

impl RenderSettings {
    pub fn validate(&self) -> Result<(), RenderError> {
        let check = |what: &'static str, v: f32, lo: f32, hi: f32| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(RenderError::Setting { what, why: format!("{v} is outside {lo}..={hi}") })
            }
        };
        check("buffer_scale", self.buffer_scale, 0.25, 4.0)?;
        check("kernel_radius", self.kernel_radius, 0.5, 8.0)?;
        check("threshold", self.threshold, 0.01, 16.0)?;
        check("edge", self.edge, 0.0, 4.0)?;
        check("surface", self.surface, 0.0, 16.0)?;
        check("afterimage", self.afterimage, 0.0, 0.99)?;
        check("flow_width", self.flow_width, 0.0, 0.5)?;
        check("haze_strength", self.haze_strength, 0.0, 64.0)?;
        check("haze_temperature", self.haze_temperature, -1e6, 1e6)?;
        check("grid_cell", self.overlays.grid_cell, 0.0, 4096.0)?;
        if self.blur_passes > 4 {
            return Err(RenderError::Setting {
                what: "blur_passes",
                why: format!("{} is more than 4", self.blur_passes),
            });
        }
        if !(1..=64).contains(&self.workers) {
            return Err(RenderError::Setting { what: "workers", why: format!("{} is outside 1..=64", self.workers) });
        }
        Ok(())
    }
}
