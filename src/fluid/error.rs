//! Errors of the fluid: bad input to the API is refused with one of these, never a panic and never
//! a half-applied change.

#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum FluidError {
    #[error("{what} must be a finite number, got {value}")]
    NotFinite { what: &'static str, value: f32 },
    #[error("{what} is {value}, outside {min}..={max}")]
    OutOfRange { what: &'static str, value: f64, min: f64, max: f64 },
    #[error("particle cap reached: {cap} particles (the setting `max_particles`)")]
    Full { cap: usize },
    #[error("no particle with id {0}")]
    NoSuchParticle(u32),
    #[error("unknown material id {0}")]
    UnknownMaterial(u8),
    #[error("setting {what}: {why}")]
    BadSetting { what: &'static str, why: String },
    #[error("unknown scene '{0}'; known: {list}", list = super::scenes::NAMES.join(", "))]
    UnknownScene(String),
    #[error("terrain: {0}")]
    Terrain(String),
}

/// Checks that a value is finite.
pub(crate) fn finite(what: &'static str, value: f32) -> Result<f32, FluidError> {
    if value.is_finite() { Ok(value) } else { Err(FluidError::NotFinite { what, value }) }
}

/// Checks that a value is finite and inside `min..=max`.
pub(crate) fn in_range(what: &'static str, value: f32, min: f32, max: f32) -> Result<f32, FluidError> {
    finite(what, value)?;
    if value < min || value > max {
        return Err(FluidError::OutOfRange { what, value: value as f64, min: min as f64, max: max as f64 });
    }
    Ok(value)
}
