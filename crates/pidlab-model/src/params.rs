//! Non-dimensional parameters of the controlled SDOF (docs/model.md, notation).

use crate::{Result, check};
use serde::{Deserialize, Serialize};

/// Upper bound accepted for mass, stiffness and damping ratios: far beyond any design, but it
/// keeps the state-space matrices well scaled.
const RATIO_MAX: f64 = 100.0;

/// SDOF-PID with collision (Eq. 30): μ = m_in/m, ξ1 = c/(2mω), ξ2 = c_d/(2mω), δ1 = k_s/k,
/// δ2 = k_d/k. All dimensionless; ξ2 is referred to the structure's m and ω, not to m_in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidParams {
    /// Inertance ratio μ = m_in/m.
    pub mu: f64,
    /// Inherent damping ratio of the structure ξ1.
    pub xi1: f64,
    /// Nominal damping ratio of the PID ξ2 = c_d/(2mω).
    pub xi2: f64,
    /// Series (screw/connection) stiffness ratio δ1 = k_s/k.
    pub delta1: f64,
    /// Nominal stiffness ratio of the PID δ2 = k_d/k.
    pub delta2: f64,
}

impl PidParams {
    /// Checks every parameter: finite, μ, ξ1, δ1 in (0, 100]; ξ2, δ2 in [0, 100].
    pub fn validate(&self) -> Result<()> {
        check::open_closed("mu", self.mu, 0.0, RATIO_MAX)?;
        check::open_closed("xi1", self.xi1, 0.0, RATIO_MAX)?;
        check::closed("xi2", self.xi2, 0.0, RATIO_MAX)?;
        check::open_closed("delta1", self.delta1, 0.0, RATIO_MAX)?;
        check::closed("delta2", self.delta2, 0.0, RATIO_MAX)?;
        Ok(())
    }
}

/// SDOF-TMD (docs/model.md §7): μ = m_t/m, ξ2 = c_t/(2mω), δ1 = k_t/k.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TmdParams {
    /// Mass ratio μ = m_t/m.
    pub mu: f64,
    /// Inherent damping ratio of the structure ξ1.
    pub xi1: f64,
    /// TMD damping ratio referred to the structure, ξ2 = c_t/(2mω).
    pub xi2: f64,
    /// TMD stiffness ratio δ1 = k_t/k.
    pub delta1: f64,
}

impl TmdParams {
    /// Checks every parameter: finite, μ, ξ1, ξ2, δ1 in (0, 100].
    pub fn validate(&self) -> Result<()> {
        check::open_closed("mu", self.mu, 0.0, RATIO_MAX)?;
        check::open_closed("xi1", self.xi1, 0.0, RATIO_MAX)?;
        check::open_closed("xi2", self.xi2, 0.0, RATIO_MAX)?;
        check::open_closed("delta1", self.delta1, 0.0, RATIO_MAX)?;
        Ok(())
    }

    /// Den Hartog's optimum in his own normalisation (critical damping 2·m_t·ω), docs/model.md
    /// Decision 5: ξ2 = μ·√(3μ/(8(1+μ)³)), δ1 = μ/(1+μ)².
    pub fn den_hartog(mu: f64, xi1: f64) -> Self {
        let zeta = (3.0 * mu / (8.0 * (1.0 + mu).powi(3))).sqrt();
        Self {
            mu,
            xi1,
            xi2: mu * zeta,
            delta1: mu / (1.0 + mu).powi(2),
        }
    }
}
