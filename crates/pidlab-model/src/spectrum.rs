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
            } => crate::ground::kanai_tajimi_shape(alpha / ag, xg),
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

/// The state-space model (A, b) driven by a_g, with the Kanai–Tajimi filter appended so that
/// unit white noise w drives it (docs/model.md §6 (b)): x_g'' + 2ξ_g ω_g x_g' + ω_g² x_g = −w,
/// a_g = −(ω_g² x_g + 2ξ_g ω_g x_g'). Returns (Ã, b̃) of n + 2 states; outputs are padded with
/// two zeros.
pub(crate) fn kanai_tajimi_augmented(
    a: &nalgebra::DMatrix<f64>,
    b: &nalgebra::DVector<f64>,
    omega_g: f64,
    ground_damping: f64,
) -> (nalgebra::DMatrix<f64>, nalgebra::DVector<f64>) {
    let (wg, xg) = (omega_g, ground_damping);
    let n = a.nrows();
    let mut aa = nalgebra::DMatrix::<f64>::zeros(n + 2, n + 2);
    aa.view_mut((0, 0), (n, n)).copy_from(a);
    let ag = [-wg * wg, -2.0 * xg * wg];
    for i in 0..n {
        aa[(i, n)] = b[i] * ag[0];
        aa[(i, n + 1)] = b[i] * ag[1];
    }
    aa[(n, n + 1)] = 1.0;
    aa[(n + 1, n)] = -wg * wg;
    aa[(n + 1, n + 1)] = -2.0 * xg * wg;
    let mut bb = nalgebra::DVector::<f64>::zeros(n + 2);
    bb[n + 1] = -1.0;
    (aa, bb)
}
