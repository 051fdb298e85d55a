//! Ground-acceleration spectra for the stationary analysis (Eq. 36, docs/model.md §6).

use crate::{Result, check};
use serde::{Deserialize, Serialize};

/// One-sided power spectral density of the ground acceleration, per unit S0, as a function of
/// the frequency ratio α = ω0/ω (ω = structure frequency).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Spectrum {
    /// Ideal white noise, S(α) = 1.
    WhiteNoise,
    /// Kanai–Tajimi, S(α) = (1 + 4ξ_g²r²)/[(1 − r²)² + 4ξ_g²r²], r = α/α_g.
    /// "Most severe" (Table 1) means α_g = 1; ξ_g defaults to 0.45 (docs/model.md Decision 4).
    KanaiTajimi {
        /// Ground damping ratio ξ_g.
        ground_damping: f64,
        /// Ground frequency over structure frequency, α_g = ω_g/ω.
        frequency_ratio: f64,
    },
}

impl Spectrum {
    /// Default ground damping ratio for reproducing Table 2 (docs/model.md Decision 4, §10).
    pub const DEFAULT_GROUND_DAMPING: f64 = 0.45;

    /// The paper's "most severe" Kanai–Tajimi spectrum (α_g = 1) with ground damping ξ_g.
    pub fn most_severe(ground_damping: f64) -> Self {
        Self::KanaiTajimi {
            ground_damping,
            frequency_ratio: 1.0,
        }
    }

    /// Checks the filter parameters: ξ_g in (0, 10], α_g in (0, 100].
    pub fn validate(&self) -> Result<()> {
        if let Self::KanaiTajimi {
            ground_damping,
            frequency_ratio,
        } = *self
        {
            check::open_closed("ground_damping", ground_damping, 0.0, 10.0)?;
            check::open_closed("ground_frequency_ratio", frequency_ratio, 0.0, 100.0)?;
        }
        Ok(())
    }

    /// S(α)/S0.
    pub fn density(&self, alpha: f64) -> f64 {
        match *self {
            Self::WhiteNoise => 1.0,
            Self::KanaiTajimi {
                ground_damping: xg,
                frequency_ratio: ag,
            } => {
                let r2 = (alpha / ag).powi(2);
                let d = 4.0 * xg * xg * r2;
                (1.0 + d) / ((1.0 - r2).powi(2) + d)
            }
        }
    }

    /// Short label used in tables (`white-noise`, `kanai-tajimi`).
    pub fn label(&self) -> &'static str {
        match self {
            Self::WhiteNoise => "white-noise",
            Self::KanaiTajimi { .. } => "kanai-tajimi",
        }
    }
}
