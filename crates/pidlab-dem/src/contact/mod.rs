//! Contact laws as swappable sub-models (docs/dem.md, contact law), one file each as in LAMMPS'
//! GRANULAR package: [`normal`] (Hertz, linear), [`damping`] (restitution-based as LIGGGHTS
//! `model hertz`, optionally clipped at zero force; the paper's linear dashpot), [`tangential`]
//! (Mindlin history with the Coulomb cap) and [`rolling`] (CDT, the Ai et al. elastic–plastic spring). A contact is a pure
//! function of the overlap, the relative motion and its history; [`evaluate`] composes the
//! sub-models.

pub mod damping;
pub mod normal;
pub mod rolling;
pub mod tangential;

use rapier3d_f64::glamx::DVec3;
use serde::{Deserialize, Serialize};

/// Normal elastic law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum NormalLaw {
    /// F = (4/3) E* √R* δ^{3/2}.
    Hertz,
    /// F = k δ (the paper's equivalent-model assumption).
    Linear {
        /// k. N/m.
        stiffness_n_per_m: f64,
    },
}

/// How the restitution-based damping treats the end of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestitutionVariant {
    /// As LIGGGHTS `model hertz`: the total normal force may turn slightly attractive at the
    /// end of a contact; with the closed-form β the effective restitution equals e.
    #[default]
    Liggghts,
    /// The total normal force is clipped at zero (as Yade); β is recalibrated numerically so
    /// that the effective restitution still equals e.
    Clipped,
}

/// Normal damping law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum DampingLaw {
    /// F_d = −2√(5/6) β √(S_n m*) v_n, β = ln e/√(ln² e + π²) (Hertz); for the linear law
    /// F_d = −2β√(k m*) v_n (exact restitution for a linear spring–dashpot).
    Restitution {
        /// Attractive end of contact allowed (LIGGGHTS) or clipped.
        variant: RestitutionVariant,
    },
    /// The paper's linear dashpot c_n = 2ζ√(m* k_n,lin), with k_n,lin the linear stiffness or
    /// the Hertz tangent S_n at the current overlap.
    Paper {
        /// ζ.
        damping_ratio: f64,
    },
}

/// Rolling resistance law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RollingLaw {
    /// No rolling resistance.
    None,
    /// Constant directional torque M_r = −μ_r R* |F_n| ω̂_rel (LIGGGHTS `rolling_friction cdt`),
    /// limited so that it cannot reverse ω_rel within one step.
    Cdt,
    /// Elastic–plastic rolling spring with the stiffness of Ai et al. (2011, Powder Technol.
    /// 206), k_r = 2.25 S_n μ_r² R*², |M_r| ≤ μ_r R* |F_n|, no dashpot. Not LIGGGHTS' `epsd2`,
    /// whose stiffness is k_t R*² (serialised `"epsd-ai"`; `"epsd"` reads as the older name).
    #[serde(alias = "epsd")]
    EpsdAi,
}

/// The complete contact model for one material pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Normal elastic law.
    pub normal: NormalLaw,
    /// Normal (and tangential) damping.
    pub damping: DampingLaw,
    /// Rolling resistance law.
    pub rolling: RollingLaw,
    /// Coefficient of restitution e in (0, 1] (used by [`DampingLaw::Restitution`]).
    pub restitution: f64,
    /// Sliding friction μ_s ≥ 0 (0 disables the tangential force).
    pub sliding_friction: f64,
    /// Dimensionless rolling friction μ_r (the paper's μ_f = μ_r·R is a length).
    pub rolling_friction: f64,
}

/// Properties of one interacting pair (particle–particle or particle–wall), fixed per pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairProps {
    /// E*. Pa.
    pub e_star: f64,
    /// G*. Pa.
    pub g_star: f64,
    /// R*. m.
    pub r_star: f64,
    /// m*. kg.
    pub m_star: f64,
    /// Effective rolling inertia I* (I_i I_j/(I_i + I_j), wall: I_i). kg m².
    pub i_star: f64,
    /// β of the restitution damping (≤ 0), already recalibrated for the clipped variant.
    pub beta: f64,
    /// The pair's constants of the contact law, computed once ([`PairProps::new`]).
    pub k: PairConstants,
}

/// What the contact law computes once per pair rather than at every contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairConstants {
    /// k_H = (4/3) E* √R* of F = k_H δ^{3/2} (Hertz, Eq. 17). N/m^1.5.
    pub hertz_n_per_m1_5: f64,
    /// S_t / S_n = 4 G*/E*: the Mindlin tangential stiffness over the normal tangent stiffness
    /// (Hertz: 8 G* √(R* δ) over 2 E* √(R* δ); the same ratio for the linear law).
    pub tangential_ratio: f64,
    /// √(S_t / S_n): the tangential dashpot over the normal one.
    pub sqrt_tangential_ratio: f64,
}

impl PairProps {
    /// A pair's properties and its constants of the contact law.
    pub fn new(e_star: f64, g_star: f64, r_star: f64, m_star: f64, i_star: f64, beta: f64) -> Self {
        let tangential_ratio = 4.0 * g_star / e_star;
        Self {
            e_star,
            g_star,
            r_star,
            m_star,
            i_star,
            beta,
            k: PairConstants {
                hertz_n_per_m1_5: pidlab_model::device::hertz_coefficient_n_per_m1_5(
                    e_star, r_star,
                ),
                tangential_ratio,
                sqrt_tangential_ratio: tangential_ratio.sqrt(),
            },
        }
    }

    /// 1/E* = (1−ν_i²)/E_i + (1−ν_j²)/E_j ; 1/G* = 2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j.
    pub fn moduli(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> (f64, f64) {
        // One definition of E* and G* for the DEM and the equivalent model.
        (
            pidlab_model::device::effective_modulus_pa(e_i, nu_i, e_j, nu_j),
            pidlab_model::device::effective_shear_modulus_pa(e_i, nu_i, e_j, nu_j),
        )
    }
}

/// β = ln e/√(ln² e + π²), the closed form of the restitution-based damping (0 for e = 1).
pub fn beta_of_restitution(e: f64) -> f64 {
    // β = −ζ of the linear spring–dashpot (pidlab_model::device, the one place it is written).
    -pidlab_model::device::damping_ratio_from_restitution(e)
}

/// History of one contact: the tangential spring ξ_t and the EPSD rolling moment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct History {
    /// Accumulated tangential displacement. m.
    pub xi_t: DVec3,
    /// EPSD rolling spring moment. N m.
    pub m_roll: DVec3,
    /// Tangential elastic energy stored at the end of the last step. J.
    pub u_t: f64,
    /// Rolling elastic energy stored at the end of the last step. J.
    pub u_r: f64,
}

/// Kinematics of one contact at the current positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Overlap δ > 0. m.
    pub overlap_m: f64,
    /// Unit normal from body i towards body j (or the wall).
    pub normal: DVec3,
    /// Velocity of i minus velocity of j at the contact point. m/s.
    pub v_rel: DVec3,
    /// Angular velocity of i minus that of j. rad/s.
    pub w_rel: DVec3,
}

/// Forces of one contact and what the energy audit needs of it. What the contact dissipates
/// is not here: the audit takes it from these forces over the step's actual displacement
/// (`sim/audit.rs`), the work the integrator does.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// The unit normal used (from i towards j or the wall).
    pub normal: DVec3,
    /// Force on body i (body j gets the opposite). N.
    pub force_on_i: DVec3,
    /// Tangential part of `force_on_i`, which acts at the contact point. N.
    pub tangential_on_i: DVec3,
    /// Rolling-resistance couple on i (j gets the opposite). N m.
    pub couple_on_i: DVec3,
    /// |F_n|, the total normal force (may be negative for the LIGGGHTS variant). N.
    pub normal_force_n: f64,
    /// Normal damping force actually applied (after clipping), along the normal: the damping
    /// part of `normal_force_n`. N.
    pub damping_normal_n: f64,
    /// Elastic energy stored now: normal, tangential and rolling springs. J.
    pub stored_j: f64,
    /// Change of the tangential spring energy over this evaluation. J.
    pub du_tangential_j: f64,
    /// Change of the rolling spring energy over this evaluation. J.
    pub du_rolling_j: f64,
}

/// A history vector turned into the plane normal to `n`, keeping its length (the contact
/// frame rotates between steps): p = v − (v·n) n scaled by |v|/|p| = (1 − ε)^(−1/2), ε =
/// (v·n)²/|v|². Between two steps the normal turns by ω dt, ε ~ 1e-8: there the series
/// 1 + ε/2 + 3ε²/8 + 5ε³/16 (next term 35ε⁴/128 < 3e-17 for ε < 1e-4, below half an ulp)
/// takes one division where √(|v|²/|p|²) takes a division and a square root, both on the
/// contact's critical path; larger turns take the root.
pub(crate) fn rotate_into_plane(v: DVec3, n: DVec3) -> DVec3 {
    let vn = v.dot(n);
    let p = v - vn * n;
    let v2 = v.length_squared();
    if v2 == 0.0 {
        return p;
    }
    let e = vn * vn / v2;
    if e < 1e-4 {
        return p * (1.0 + e * (0.5 + e * (0.375 + e * 0.3125)));
    }
    let l2 = p.length_squared();
    if l2 > 0.0 { p * (v2 / l2).sqrt() } else { p }
}

/// Evaluates one contact. `h` is updated in place (rotate, accumulate, truncate).
#[inline(always)]
pub fn evaluate(
    law: &ContactLaw,
    p: &PairProps,
    k: &Kinematics,
    dt: f64,
    h: &mut History,
) -> ContactForce {
    let d = k.overlap_m.max(0.0);
    let n = k.normal;
    let vn = k.v_rel.dot(n); // δ̇ > 0 approaching
    let el = normal::elastic(&law.normal, p, d);
    let dm = damping::coefficients(&law.damping, &law.normal, p, el.stiffness_n_per_m);
    let nf = damping::normal_force(&law.damping, el.force_n, dm.normal_n_s_per_m * vn);
    let mut out = ContactForce {
        normal: n,
        normal_force_n: nf.total_n,
        damping_normal_n: nf.damping_n,
        stored_j: el.energy_j,
        ..Default::default()
    };
    let mut force = -nf.total_n * n;
    if law.sliding_friction > 0.0 {
        let t = tangential::mindlin(
            law,
            p,
            &el,
            dm.normal_n_s_per_m,
            k.v_rel - vn * n,
            n,
            nf.total_n,
            dt,
            h,
        );
        out.du_tangential_j = t.du_j;
        out.stored_j += t.energy_j;
        out.tangential_on_i = t.force_n;
        force += t.force_n;
    }
    if law.rolling_friction > 0.0 {
        let w_t = k.w_rel - k.w_rel.dot(n) * n;
        let m_max = law.rolling_friction * p.r_star * nf.total_n.abs();
        let r = match law.rolling {
            RollingLaw::None => rolling::Couple::default(),
            RollingLaw::Cdt => rolling::cdt(p, w_t, m_max, dt),
            RollingLaw::EpsdAi => {
                rolling::epsd_ai(law, p, el.stiffness_n_per_m, w_t, n, m_max, dt, h)
            }
        };
        out.couple_on_i = r.couple_n_m;
        out.du_rolling_j = r.du_j;
        out.stored_j += r.energy_j;
    }
    out.force_on_i = force;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The series branch of `rotate_into_plane` against the square root, across its threshold:
    /// the same vector to 4e-16 relative, in the plane, and the length kept.
    #[test]
    fn rotation_into_the_plane_keeps_length_on_both_branches() {
        let v = DVec3::new(3e-6, -1e-6, 2e-6);
        for k in 0..2000 {
            // Tilts of the normal from 1e-7 to 0.5 rad away from v's plane.
            let tilt = 1e-7 * (5e6f64).powf(k as f64 / 1999.0);
            let t = DVec3::new(1.0, 2.0, -1.0).cross(v).normalize();
            let n = (t * tilt.cos() + v.normalize() * tilt.sin()).normalize();
            let r = rotate_into_plane(v, n);
            let p = v - v.dot(n) * n;
            let exact = p * (v.length_squared() / p.length_squared()).sqrt();
            assert!(
                (r - exact).length() <= 4e-16 * v.length(),
                "tilt {tilt}: {r} vs {exact}"
            );
            assert!(r.dot(n).abs() <= 1e-15 * v.length());
            assert!((r.length() / v.length() - 1.0).abs() <= 4e-16);
        }
        assert_eq!(rotate_into_plane(DVec3::ZERO, DVec3::Z), DVec3::ZERO);
    }

    #[test]
    fn beta_closed_form() {
        assert_eq!(beta_of_restitution(1.0), 0.0);
        let b = beta_of_restitution(0.5);
        assert!((b + 0.2154537).abs() < 1e-6);
    }

    #[test]
    fn coulomb_cap_holds_and_friction_dissipates() {
        let law = ContactLaw {
            normal: NormalLaw::Hertz,
            damping: DampingLaw::Restitution {
                variant: RestitutionVariant::Liggghts,
            },
            rolling: RollingLaw::None,
            restitution: 0.9,
            sliding_friction: 0.3,
            rolling_friction: 0.0,
        };
        let (e, g) = PairProps::moduli(1e8, 0.3, 1e8, 0.3);
        let p = PairProps::new(e, g, 0.004, 2e-3, 1e-8, beta_of_restitution(0.9));
        let v = DVec3::new(0.5, 0.0, 0.0);
        let k = Kinematics {
            overlap_m: 1e-5,
            normal: DVec3::Z,
            v_rel: v,
            w_rel: DVec3::ZERO,
        };
        let mut h = History::default();
        let mut diss = 0.0;
        for _ in 0..1000 {
            let f = evaluate(&law, &p, &k, 1e-5, &mut h);
            assert!(f.tangential_on_i.length() <= 0.3 * f.normal_force_n.abs() * (1.0 + 1e-12));
            // The work the tangential force takes over the step, less what its spring stores.
            diss += -f.tangential_on_i.dot(v) * 1e-5 - f.du_tangential_j;
        }
        assert!(diss > 0.0);
    }
}
