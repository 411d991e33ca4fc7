//! The names of the distance-field algorithms (the contract's `--algo` values) and what each can do.

use std::fmt;
use std::str::FromStr;

use super::FieldError;

/// A distance-field algorithm. All give the contract's signed field; all but `Exact` approximate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algorithm {
    /// Chamfer with the 4-neighbour city-block window (weight 1): the game's choice.
    Manhattan,
    /// Chamfer 3×3 with integer weights (3, 4), scaled by 1/3.
    Chamfer34,
    /// Chamfer 5×5 with integer weights (5, 7, 11), scaled by 1/5.
    Chamfer5711,
    /// Chamfer 7×7 with integer weights (12, 17, 27, 38, 43), scaled by 1/12.
    Chamfer7x7,
    /// Chamfer 3×3 with the "exact" Euclidean weights (1, √2) in floating point.
    Euclid3x3,
    /// Grevera's dead reckoning: a 3×3 sweep that carries each pixel's nearest point.
    DeadReckoning,
    /// Jump flooding (Rong & Tan), steps N/2 … 1.
    Jfa,
    /// Jump flooding followed by one more step-1 pass.
    JfaPlus1,
    /// One step-1 pass, then jump flooding.
    OnePlusJfa,
    /// Exact Euclidean distance (a vectorised exact row search, with Meijster's linear envelope for
    /// rows it cannot settle within 255 px; the search alone, windowed, inside a band).
    Exact,
}

impl Algorithm {
    pub const ALL: [Algorithm; 10] = [
        Algorithm::Manhattan,
        Algorithm::Chamfer34,
        Algorithm::Chamfer5711,
        Algorithm::Chamfer7x7,
        Algorithm::Euclid3x3,
        Algorithm::DeadReckoning,
        Algorithm::Jfa,
        Algorithm::JfaPlus1,
        Algorithm::OnePlusJfa,
        Algorithm::Exact,
    ];

    /// The contract's name (`--algo`).
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Manhattan => "manhattan",
            Algorithm::Chamfer34 => "chamfer-3-4",
            Algorithm::Chamfer5711 => "chamfer-5-7-11",
            Algorithm::Chamfer7x7 => "chamfer-7x7",
            Algorithm::Euclid3x3 => "euclid-3x3",
            Algorithm::DeadReckoning => "dead-reckoning",
            Algorithm::Jfa => "jfa",
            Algorithm::JfaPlus1 => "jfa+1",
            Algorithm::OnePlusJfa => "1+jfa",
            Algorithm::Exact => "exact",
        }
    }

    pub fn names() -> Vec<&'static str> {
        Self::ALL.iter().map(|a| a.name()).collect()
    }

    /// Whether [`super::FieldEngine::update_region`] works for this algorithm.
    pub fn supports_incremental(self) -> bool {
        !matches!(self, Algorithm::Jfa | Algorithm::JfaPlus1 | Algorithm::OnePlusJfa)
    }

    /// Why an algorithm has no incremental update (empty when it has one).
    pub fn why_no_incremental(self) -> &'static str {
        if self.supports_incremental() {
            ""
        } else {
            "jump flooding's first passes look N/2 pixels away, so one edit can change any pixel; only a full run is bit-identical to a full run"
        }
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Algorithm {
    type Err = FieldError;
    fn from_str(s: &str) -> Result<Self, FieldError> {
        Self::ALL.iter().copied().find(|a| a.name() == s).ok_or_else(|| FieldError::UnknownAlgorithm(s.to_string()))
    }
}
