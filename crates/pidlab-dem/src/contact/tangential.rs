//! Tangential sub-model: Mindlin spring with history ξ_t (rotated into the current tangent
//! plane every step), S_t = 8 G* √(R* δ), a tangential dashpot, and the Coulomb cap
//! |F_t| ≤ μ_s |F_n| (the spring is truncated when sliding; the energy lost is friction).

use super::normal::Elastic;
use super::{ContactLaw, History, PairProps, rotate_into_plane};
use rapier3d_f64::glamx::DVec3;

/// The tangential force of one step and its energy terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tangential {
    /// Force on body i, at the contact point. N.
    pub force_n: DVec3,
    /// Spring energy now. J.
    pub energy_j: f64,
    /// Change of the spring energy over the step. J.
    pub du_j: f64,
}

/// One step of the Mindlin spring (updates `h.xi_t`, `h.u_t`). S_t = (4 G*/E*) S_n: Hertz
/// 8 G* √(R* δ) (S_n = 2 E* √(R* δ)), the linear law's stiffness times the same ratio; the
/// tangential dashpot γ_t = √(S_t/S_n) c_n, the normal one's form with S_t for S_n.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn mindlin(
    law: &ContactLaw,
    p: &PairProps,
    el: &Elastic,
    normal_damping_n_s_per_m: f64,
    v_t: DVec3,
    n: DVec3,
    normal_force_n: f64,
    dt: f64,
    h: &mut History,
) -> Tangential {
    let mut xi = rotate_into_plane(h.xi_t, n);
    xi += v_t * dt;
    let s_t = el.stiffness_n_per_m * p.k.tangential_ratio;
    let gamma_t = p.k.sqrt_tangential_ratio * normal_damping_n_s_per_m;
    let mut f_t = -s_t * xi - gamma_t * v_t;
    let cap = law.sliding_friction * normal_force_n.abs();
    let mag2 = f_t.length_squared();
    if mag2 > cap * cap {
        // Sliding: F_t scaled to the cap, the spring to what holds it (ξ = −F_t/S_t). One
        // division serves both: q = 1/(|F_t| S_t) gives cap/|F_t| = cap S_t q and 1/S_t = |F_t| q.
        let mag = mag2.sqrt();
        if s_t > 0.0 {
            let q = 1.0 / (mag * s_t);
            f_t *= cap * s_t * q;
            xi = f_t * -(mag * q);
        } else {
            f_t *= cap / mag;
            xi = DVec3::ZERO;
        }
    }
    let u_t = if s_t > 0.0 {
        0.5 * s_t * xi.length_squared()
    } else {
        0.0
    };
    let out = Tangential {
        force_n: f_t,
        energy_j: u_t,
        du_j: u_t - h.u_t,
    };
    h.xi_t = xi;
    h.u_t = u_t;
    out
}
