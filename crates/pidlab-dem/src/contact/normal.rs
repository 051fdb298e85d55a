//! Normal elastic sub-model: Hertz F = (4/3) E* √R* δ^{3/2} or linear F = k δ.

use super::{NormalLaw, PairProps};

/// The elastic part of a normal contact at overlap δ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elastic {
    /// Elastic normal force (repulsive > 0). N.
    pub force_n: f64,
    /// Tangent stiffness dF/dδ (Hertz: S_n = 2 E* √(R* δ)). N/m.
    pub stiffness_n_per_m: f64,
    /// Stored elastic energy (Hertz: (2/5) k_H δ^{5/2}). J.
    pub energy_j: f64,
}

/// The elastic normal force, stiffness and energy at overlap `d` ≥ 0.
pub fn elastic(law: &NormalLaw, p: &PairProps, d: f64) -> Elastic {
    match *law {
        NormalLaw::Hertz => {
            let kh = pidlab_model::device::hertz_coefficient_n_per_m1_5(p.e_star, p.r_star);
            let sq = d.sqrt();
            Elastic {
                force_n: kh * d * sq,
                stiffness_n_per_m: 2.0 * p.e_star * (p.r_star * d).sqrt(),
                energy_j: 0.4 * kh * d * d * sq,
            }
        }
        NormalLaw::Linear {
            stiffness_n_per_m: kl,
        } => Elastic {
            force_n: kl * d,
            stiffness_n_per_m: kl,
            energy_j: 0.5 * kl * d * d,
        },
    }
}
