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
            let kh = p.k.hertz_n_per_m1_5;
            let sq = d.sqrt();
            let f = kh * d * sq;
            Elastic {
                force_n: f,
                // dF/dδ = 1.5 k_H √δ = 2 E* √(R* δ) (pidlab_model::device::
                // hertz_tangent_stiffness_n_per_m, with √δ shared).
                stiffness_n_per_m: 1.5 * kh * sq,
                energy_j: 0.4 * f * d,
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
