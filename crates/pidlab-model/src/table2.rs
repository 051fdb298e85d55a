//! Table 2 of the paper recomputed (docs/model.md Decisions 1–5, 11, 12), beside the printed values.

use crate::design::{self, Design, DesignMethod, DesignTarget};
use crate::{Result, Spectrum};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The values printed in the paper's Table 2 for one row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Printed {
    /// μ.
    pub mu: f64,
    /// μ0, the actual damper mass over the structure's mass.
    pub mu0: f64,
    /// ξ2.
    pub xi2: f64,
    /// δ1.
    pub delta1: f64,
    /// γ_U.
    pub gamma_u: f64,
    /// γ_Fd.
    pub gamma_fd: f64,
}

/// One recomputed row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// `M1`, `M2` or `TMD`.
    pub method: DesignMethod,
    /// `IWN-1`, …, `TSS-2` (Table 1).
    pub condition: &'static str,
    /// μ (PID: inertance ratio; TMD: mass ratio).
    pub mu: f64,
    /// μ0 = actual damper mass / m: μ/μ1 for the PID, μ for the TMD.
    pub mu0: f64,
    /// ξ2.
    pub xi2: f64,
    /// δ1.
    pub delta1: f64,
    /// δ2 (0 for the TMD).
    pub delta2: f64,
    /// γ_U reached.
    pub gamma_u: f64,
    /// γ_Fd.
    pub gamma_fd: f64,
    /// ψ (Eq. 47).
    pub psi: f64,
    /// The printed values.
    pub paper: Printed,
    /// A remark on the row (e.g. a known misprint), empty if none.
    pub note: &'static str,
}

/// Options of the recomputation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// Kanai–Tajimi ground damping ξ_g for the seismic rows (default 0.45, Decision 4).
    pub ground_damping: f64,
    /// Flywheel amplification μ1 = m_in/m0, turning μ into μ0 = μ/μ1 (Decision 10). The default
    /// 2396 is the example device of docs/scenes.md: r0 = 16 mm, r = 109 mm, P = 10 mm.
    pub mu1: f64,
    /// Inherent damping ratio ξ1 (0.02).
    pub xi1: f64,
    /// Nominal stiffness ratio δ2 of the PID (0.01, which δ1* of the M2 rows implies).
    pub delta2: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            ground_damping: Spectrum::DEFAULT_GROUND_DAMPING,
            mu1: crate::device::mu1(0.016, 0.109, 0.010),
            xi1: 0.02,
            delta2: 0.01,
        }
    }
}

const fn printed(mu: f64, mu0: f64, xi2: f64, delta1: f64, gamma_u: f64, gamma_fd: f64) -> Printed {
    Printed {
        mu,
        mu0,
        xi2,
        delta1,
        gamma_u,
        gamma_fd,
    }
}

/// The rows of Table 2 as printed: (method, condition, seismic?, target γ_U, printed values).
pub const PRINTED: [(DesignMethod, &str, bool, f64, Printed); 12] = [
    (
        DesignMethod::M1,
        "IWN-1",
        false,
        0.6,
        printed(0.048, 0.00002, 0.015, 0.062, 0.60, 1.17),
    ),
    (
        DesignMethod::M1,
        "IWN-2",
        false,
        0.5,
        printed(0.076, 0.00003, 0.020, 0.093, 0.50, 1.75),
    ),
    (
        DesignMethod::M1,
        "ISS-1",
        true,
        0.6,
        printed(0.046, 0.00002, 0.014, 0.060, 0.60, 1.07),
    ),
    (
        DesignMethod::M1,
        "ISS-2",
        true,
        0.5,
        printed(0.069, 0.00003, 0.019, 0.086, 0.50, 1.54),
    ),
    (
        DesignMethod::M2,
        "IWN-1",
        false,
        0.6,
        printed(0.041, 0.00002, 0.004, 0.032, 0.60, 1.45),
    ),
    (
        DesignMethod::M2,
        "IWN-2",
        false,
        0.5,
        printed(0.076, 0.00003, 0.012, 0.071, 0.50, 2.02),
    ),
    (
        DesignMethod::M2,
        "ISS-1",
        true,
        0.6,
        printed(0.038, 0.00002, 0.003, 0.029, 0.60, 1.48),
    ),
    (
        DesignMethod::M2,
        "ISS-2",
        true,
        0.5,
        printed(0.065, 0.00003, 0.009, 0.059, 0.50, 1.84),
    ),
    (
        DesignMethod::Tmd,
        "TWN-1",
        false,
        0.6,
        printed(0.026, 0.026, 0.003, 0.025, 0.60, 1.43),
    ),
    (
        DesignMethod::Tmd,
        "TWN-2",
        false,
        0.5,
        printed(0.068, 0.068, 0.010, 0.060, 0.50, 1.94),
    ),
    (
        DesignMethod::Tmd,
        "TSS-1",
        true,
        0.6,
        printed(0.023, 0.023, 0.002, 0.022, 0.60, 1.39),
    ),
    (
        DesignMethod::Tmd,
        "TSS-2",
        true,
        0.5,
        printed(0.057, 0.057, 0.008, 0.051, 0.50, 1.84),
    ),
];

/// The known misprint (docs/model.md, Decisions): no ξ_g reproduces the printed 1.48.
const MISPRINT_NOTE: &str = "printed gamma_fd 1.48 is reproduced by no ground damping; most likely a misprint of about 1.39";

/// Recomputes all twelve rows (in parallel; each row is independent).
pub fn recompute(opts: &Options) -> Result<Vec<Row>> {
    PRINTED
        .par_iter()
        .map(|&(method, condition, seismic, target, paper)| {
            let spectrum = if seismic {
                Spectrum::most_severe(opts.ground_damping)
            } else {
                Spectrum::WhiteNoise
            };
            let t = DesignTarget {
                xi1: opts.xi1,
                delta2: opts.delta2,
                ..DesignTarget::new(target, spectrum)
            };
            let d: Design = match method {
                DesignMethod::M1 => design::performance_cost(&t)?.design,
                DesignMethod::M2 => design::fixed_point(&t)?,
                DesignMethod::Tmd => design::tmd(&t)?,
            };
            let mu0 = match method {
                DesignMethod::Tmd => d.mu,
                _ => d.mu / opts.mu1,
            };
            Ok(Row {
                method,
                condition,
                mu: d.mu,
                mu0,
                xi2: d.xi2,
                delta1: d.delta1,
                delta2: d.delta2,
                gamma_u: d.gamma_u,
                gamma_fd: d.gamma_fd,
                psi: d.psi,
                paper,
                note: if method == DesignMethod::M2 && condition == "ISS-1" {
                    MISPRINT_NOTE
                } else {
                    ""
                },
            })
        })
        .collect()
}
