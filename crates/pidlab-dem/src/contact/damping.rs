//! Normal (and tangential) damping sub-model: restitution-based (Tsuji/Antypov, as LIGGGHTS
//! `model hertz`, with its attractive end of contact or clipped at zero force) or the paper's
//! linear dashpot c_n = 2ζ√(m* k_n).

use super::{DampingLaw, NormalLaw, PairProps, RestitutionVariant};

/// Damping coefficients of one contact at its current stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// Normal dashpot c_n (F_d = c_n δ̇). N s/m. The tangential dashpot has the same form with
    /// S_t for S_n (`tangential::mindlin`).
    pub normal_n_s_per_m: f64,
}

/// c_n: restitution-based −2√(5/6) β √(S_n m*) (Hertz) or −2 β √(k m*) (linear, exact
/// restitution for a spring–dashpot); the paper's 2ζ√(m* S_n).
pub fn coefficients(law: &DampingLaw, normal: &NormalLaw, p: &PairProps, s_n: f64) -> Coefficients {
    let f = match *law {
        DampingLaw::Restitution { .. } if matches!(normal, NormalLaw::Linear { .. }) => {
            -2.0 * p.beta
        }
        DampingLaw::Restitution { .. } => -2.0 * (5.0f64 / 6.0).sqrt() * p.beta,
        DampingLaw::Paper { damping_ratio } => 2.0 * damping_ratio,
    };
    Coefficients {
        normal_n_s_per_m: f * (s_n * p.m_star).sqrt(),
    }
}

/// The total normal force and its damping part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalForce {
    /// Elastic plus damping (repulsive > 0). N.
    pub total_n: f64,
    /// The damping part actually applied (after clipping). N.
    pub damping_n: f64,
}

/// Elastic plus damping; the clipped variant and the paper's dashpot reduce the damping so the
/// total never turns attractive (LIGGGHTS' variant lets it, which is what gives e exactly).
pub fn normal_force(law: &DampingLaw, elastic_n: f64, damping_n: f64) -> NormalForce {
    let clipped = matches!(
        law,
        DampingLaw::Restitution {
            variant: RestitutionVariant::Clipped
        } | DampingLaw::Paper { .. }
    );
    let total = elastic_n + damping_n;
    if clipped && total < 0.0 {
        NormalForce {
            total_n: 0.0,
            damping_n: -elastic_n,
        }
    } else {
        NormalForce {
            total_n: total,
            damping_n,
        }
    }
}
