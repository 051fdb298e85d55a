//! Rolling-resistance sub-model on the tangential part of the relative angular velocity:
//! constant directional torque (CDT, as LIGGGHTS `rolling_friction cdt`) or an elastic–plastic
//! spring without dashpot, |M_r| ≤ μ_r R* |F_n|.

use super::{ContactLaw, History, PairProps, rotate_into_plane};
use rapier3d_f64::glamx::DVec3;

/// The rolling couple of one step and its energy terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Couple {
    /// Couple on body i (j gets the opposite). N m.
    pub couple_n_m: DVec3,
    /// Spring energy now (EPSD). J.
    pub energy_j: f64,
    /// Change of the spring energy. J.
    pub du_j: f64,
}

/// CDT: M_r = −μ_r R* |F_n| ω̂_t, capped at the couple that would just stop the relative
/// rotation this step (so it cannot reverse it).
pub fn cdt(p: &PairProps, w_t: DVec3, m_max: f64, dt: f64) -> Couple {
    let w2 = w_t.length_squared();
    if w2 > 0.0 {
        // |M| = min(m_max, I* |ω_t|/dt) along −ω̂_t, i.e. −min(m_max/|ω_t|, I*/dt) ω_t: one
        // square root and one division (1/dt is the same for every contact of the step and
        // hoisted out of the loop), where the plain form takes a root and five divisions.
        let inv_w = 1.0 / w2.sqrt();
        let c = w_t * -(m_max * inv_w).min(p.i_star * (1.0 / dt));
        Couple {
            couple_n_m: c,
            ..Couple::default()
        }
    } else {
        Couple::default()
    }
}

/// The elastic–plastic rolling spring of Ai et al. (2011): k_r = 2.25 S_n μ_r² R*², capped at
/// μ_r R* |F_n| (updates `h.m_roll`, `h.u_r`).
#[allow(clippy::too_many_arguments)]
pub fn epsd_ai(
    law: &ContactLaw,
    p: &PairProps,
    s_n: f64,
    w_t: DVec3,
    n: DVec3,
    m_max: f64,
    dt: f64,
    h: &mut History,
) -> Couple {
    let k_r = 2.25 * s_n * law.rolling_friction.powi(2) * p.r_star.powi(2);
    let mut m = rotate_into_plane(h.m_roll, n);
    m -= k_r * w_t * dt;
    let mag = m.length();
    if mag > m_max {
        m *= m_max / mag;
    }
    let u_r = if k_r > 0.0 {
        0.5 * m.length_squared() / k_r
    } else {
        0.0
    };
    let out = Couple {
        couple_n_m: m,
        energy_j: u_r,
        du_j: u_r - h.u_r,
    };
    h.m_roll = m;
    h.u_r = u_r;
    out
}
