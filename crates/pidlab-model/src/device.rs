//! Device coefficients of the PID (docs/model.md §1, §3, §4): flywheel inertia and inertance,
//! rolling friction, Hertz contact, the particle transmissibility, and the equivalent damping
//! and stiffness through λ in the paper's forms and the consistent form, with the exact
//! linear-particle impedance beside them.

use crate::{Result, check};
use nalgebra::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// J_s = ½ (r0² + r²) m0, annular disc (Eq. 3). kg m².
pub fn flywheel_inertia_kg_m2(
    flywheel_mass_kg: f64,
    screw_radius_m: f64,
    flywheel_radius_m: f64,
) -> f64 {
    0.5 * (screw_radius_m.powi(2) + flywheel_radius_m.powi(2)) * flywheel_mass_kg
}

/// The ball screw's ratio 2π/P: the flywheel turns 2π/P radians per metre of stroke,
/// θ = 2π x_d/P (Eq. 5, ω_s = 2π ẋ_d/P). rad/m.
pub fn screw_ratio_rad_per_m(screw_lead_m: f64) -> f64 {
    2.0 * PI / screw_lead_m
}

/// m_in = 4π² J_s/P² = (2π/P)² J_s (Eq. 7): the inertance of a moment of inertia J_s turned
/// through the screw (the flywheel's, or a ring of particles locked to it). kg.
pub fn inertance_kg(inertia_kg_m2: f64, screw_lead_m: f64) -> f64 {
    screw_ratio_rad_per_m(screw_lead_m).powi(2) * inertia_kg_m2
}

/// μ1 = m_in/m0 = 2π² r0² (1 + φ²)/P², φ = r/r0 (Eq. 8).
pub fn mu1(screw_radius_m: f64, flywheel_radius_m: f64, screw_lead_m: f64) -> f64 {
    let phi = flywheel_radius_m / screw_radius_m;
    2.0 * PI * PI * screw_radius_m.powi(2) * (1.0 + phi * phi) / screw_lead_m.powi(2)
}

/// m_i0 = 2π R_i μ_f m_i/(r_i P) (Eq. 7), with μ_f the rolling-friction lever arm (a length).
/// The friction force on the screw is ± m_i0 g. kg.
pub fn particle_inertance_kg(
    lever_arm_m: f64,
    rolling_friction_length_m: f64,
    particle_mass_kg: f64,
    particle_radius_m: f64,
    screw_lead_m: f64,
) -> f64 {
    2.0 * PI * lever_arm_m * rolling_friction_length_m * particle_mass_kg
        / (particle_radius_m * screw_lead_m)
}

/// Mass of a solid sphere, (4/3) π R³ ρ. kg. (The one place the sphere mass is written out.)
pub fn sphere_mass_kg(radius_m: f64, density_kg_per_m3: f64) -> f64 {
    density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * radius_m.powi(3)
}

/// Moment of inertia of a solid sphere about a diameter, (2/5) m R². kg m².
pub fn sphere_inertia_kg_m2(mass_kg: f64, radius_m: f64) -> f64 {
    0.4 * mass_kg * radius_m * radius_m
}

/// Effective shear modulus G*, 1/G* = 2(2 − ν_i)(1 + ν_i)/E_i + 2(2 − ν_j)(1 + ν_j)/E_j
/// (Mindlin's tangential stiffness S_t = 8 G* √(R* δ)). Pa.
pub fn effective_shear_modulus_pa(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / e_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / e_j)
}

/// Effective modulus E*, 1/E* = (1 − ν_i²)/E_i + (1 − ν_j²)/E_j. Pa.
pub fn effective_modulus_pa(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / ((1.0 - nu_i * nu_i) / e_i + (1.0 - nu_j * nu_j) / e_j)
}

/// Hertz coefficient k_n = (4/3) E* √r_i of F = k_n δ^{3/2} (Eq. 17, best reading).
/// Unit N/m^1.5, **not** N/m (docs/model.md Decision 7).
pub fn hertz_coefficient_n_per_m1_5(effective_modulus_pa: f64, particle_radius_m: f64) -> f64 {
    4.0 / 3.0 * effective_modulus_pa * particle_radius_m.sqrt()
}

/// Tangent linearisation of Hertz at overlap δ0: k_lin = 1.5 k_n √δ0. N/m.
pub fn hertz_tangent_stiffness_n_per_m(hertz_coefficient: f64, overlap_m: f64) -> f64 {
    1.5 * hertz_coefficient * overlap_m.sqrt()
}

/// Linear dashpot c_n = 2ζ√(m_i k_n) (Eq. 16). N s/m.
pub fn dashpot_n_s_per_m(damping_ratio: f64, mass_kg: f64, stiffness_n_per_m: f64) -> f64 {
    2.0 * damping_ratio * (mass_kg * stiffness_n_per_m).sqrt()
}

/// Damping ratio of a linear spring–dashpot contact with restitution e:
/// ζ = −ln e/√(π² + ln² e).
pub fn damping_ratio_from_restitution(restitution: f64) -> f64 {
    let l = restitution.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// Normalised transmissibility |T| = √{(1 + 4ζ²α_i²)/[(1 − α_i²)² + 4ζ²α_i²]}, α_i = ω0/ω_i
/// (Eq. 21 without the 2πr/P factor: κ = (2πr/P)|T|).
pub fn transmissibility(alpha_i: f64, damping_ratio: f64) -> f64 {
    let a2 = alpha_i * alpha_i;
    let d = 4.0 * damping_ratio * damping_ratio * a2;
    ((1.0 + d) / ((1.0 - a2).powi(2) + d)).sqrt()
}

/// Linearisation stage of Appendix A: stage 1 has x_i = −κ x_d (Φ1 = 1 + |T|), stage 3 has
/// x_i = +κ x_d (Φ1 = 1 − |T|); stages 2 and 4 of the paper's simplified forms share the "−"
/// sign of √(2πr/P − 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Stage {
    /// Stage 1 (both signs "−").
    One,
    /// Stages 2–4.
    Other,
}

/// Prefactor 4π² R_i r/P² of λ (Eq. 25/27; the printed "r r" is R_i·r).
fn lambda_prefactor(lever_arm_m: f64, flywheel_radius_m: f64, lead_m: f64) -> f64 {
    4.0 * PI * PI * lever_arm_m * flywheel_radius_m / lead_m.powi(2)
}

/// Consistent λ (docs/model.md §4 (C), Decision 6): (4π² R_i r/P²)(1 ± |T|), "+" for stage 1.
pub fn lambda_consistent(
    lever_arm_m: f64,
    flywheel_radius_m: f64,
    lead_m: f64,
    t_abs: f64,
    stage: Stage,
) -> f64 {
    let phi1 = match stage {
        Stage::One => 1.0 + t_abs,
        Stage::Other => 1.0 - t_abs,
    };
    lambda_prefactor(lever_arm_m, flywheel_radius_m, lead_m) * phi1
}

/// The paper's simplified λ of A5 (stage 1, "+") and A7–A11 (stages 2–4, "−"):
/// (4π² R_i r/P²) √(2πr/P ± 1), the √Q reading in the quasi-static limit.
pub fn lambda_paper_a5(lever_arm_m: f64, flywheel_radius_m: f64, lead_m: f64, stage: Stage) -> f64 {
    let sign = match stage {
        Stage::One => 1.0,
        Stage::Other => -1.0,
    };
    lambda_prefactor(lever_arm_m, flywheel_radius_m, lead_m)
        * (2.0 * PI * flywheel_radius_m / lead_m + sign)
            .max(0.0)
            .sqrt()
}

/// The paper's λ of Eqs. 26/27/A13: 4π² R_i r √(2πr P)/P³.
pub fn lambda_paper_eq27(lever_arm_m: f64, flywheel_radius_m: f64, lead_m: f64) -> f64 {
    lambda_prefactor(lever_arm_m, flywheel_radius_m, lead_m)
        * (2.0 * PI * flywheel_radius_m / lead_m).sqrt()
}

/// The paper's Φ1 read as √Q at a finite frequency, Q of A5 (with "+"):
/// Q_A5 = 1 + (2πr/P)|T|².
pub fn q_a5(flywheel_radius_m: f64, lead_m: f64, t_abs: f64) -> f64 {
    1.0 + 2.0 * PI * flywheel_radius_m / lead_m * t_abs * t_abs
}

/// Q of Eq. 25 (the sign lost in the print is "−"):
/// Q_25 = 1 + (2πr/P)(k_n² − c_n²ω0²)/|k_n − m_iω0² + i c_nω0|².
pub fn q_eq25(
    flywheel_radius_m: f64,
    lead_m: f64,
    mass_kg: f64,
    k_n: f64,
    c_n: f64,
    omega0: f64,
) -> f64 {
    let den = Complex::new(k_n - mass_kg * omega0 * omega0, c_n * omega0).norm_sqr();
    1.0 + 2.0 * PI * flywheel_radius_m / lead_m * (k_n * k_n - c_n * c_n * omega0 * omega0) / den
}

/// Impedance of one particle treated exactly as a linear oscillator on the cavity wall
/// (docs/model.md §4, caveat): Z(iω0) = −m_iω0²(k_n + iω0c_n)/(k_n − m_iω0² + iω0c_n), so that the
/// wall force is Z·x_wall. N/m (complex).
pub fn linear_particle_impedance(mass_kg: f64, k_n: f64, c_n: f64, omega0: f64) -> Complex<f64> {
    let num = Complex::new(k_n, omega0 * c_n) * (-mass_kg * omega0 * omega0);
    num / Complex::new(k_n - mass_kg * omega0 * omega0, omega0 * c_n)
}

/// Geometry, particles and contact of one PID, as the inputs of [`coefficients`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeviceInput {
    /// Flywheel mass m0. kg.
    pub flywheel_mass_kg: f64,
    /// Ball-screw radius r0 (inner radius of the flywheel). m.
    pub screw_radius_m: f64,
    /// Flywheel (outer) radius r. m.
    pub flywheel_radius_m: f64,
    /// Ball-screw lead P. m.
    pub screw_lead_m: f64,
    /// Flywheel inertia J_s; `None` = ½ m0 (r0² + r²) (Eq. 3). kg m².
    pub flywheel_inertia_kg_m2: Option<f64>,
    /// Number of particles N.
    pub particle_count: u32,
    /// Mass of one particle m_i. kg.
    pub particle_mass_kg: f64,
    /// Particle radius r_i. m.
    pub particle_radius_m: f64,
    /// Distance R_i from the particle to the flywheel axis (its lever arm). m.
    pub lever_arm_m: f64,
    /// Rolling-friction lever arm μ_f (a length; μ_f = μ_r·r_i). m.
    pub rolling_friction_length_m: f64,
    /// Young's modulus and Poisson ratio of the particles. Pa, –.
    pub particle_youngs_modulus_pa: f64,
    /// Poisson ratio of the particles.
    pub particle_poisson_ratio: f64,
    /// Young's modulus of the cavity wall. Pa.
    pub wall_youngs_modulus_pa: f64,
    /// Poisson ratio of the cavity wall.
    pub wall_poisson_ratio: f64,
    /// Contact damping ratio ζ of c_n = 2ζ√(m_i k_n) (Eq. 16).
    pub contact_damping_ratio: f64,
    /// Overlap δ0 at which Hertz is linearised (Decision 7). m.
    pub linearisation_overlap_m: f64,
    /// Excitation frequency ω0 used by |T|, Q and the impedance. rad/s.
    pub excitation_frequency_rad_per_s: f64,
    /// Gravity g. m/s².
    pub gravity_m_per_s2: f64,
}

impl DeviceInput {
    /// Checks every input; names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check::positive("flywheel_mass_kg", self.flywheel_mass_kg)?;
        check::positive("screw_radius_m", self.screw_radius_m)?;
        check::open_closed(
            "flywheel_radius_m",
            self.flywheel_radius_m,
            self.screw_radius_m,
            100.0,
        )?;
        check::positive("screw_lead_m", self.screw_lead_m)?;
        if let Some(j) = self.flywheel_inertia_kg_m2 {
            check::positive("flywheel_inertia_kg_m2", j)?;
        }
        check::open_closed("particle_count", f64::from(self.particle_count), 0.0, 1e9)?;
        check::positive("particle_mass_kg", self.particle_mass_kg)?;
        check::positive("particle_radius_m", self.particle_radius_m)?;
        check::positive("lever_arm_m", self.lever_arm_m)?;
        check::non_negative("rolling_friction_length_m", self.rolling_friction_length_m)?;
        check::positive(
            "particle_youngs_modulus_pa",
            self.particle_youngs_modulus_pa,
        )?;
        check::open(
            "particle_poisson_ratio",
            self.particle_poisson_ratio,
            -1.0,
            0.5,
        )?;
        check::positive("wall_youngs_modulus_pa", self.wall_youngs_modulus_pa)?;
        check::open("wall_poisson_ratio", self.wall_poisson_ratio, -1.0, 0.5)?;
        check::closed(
            "contact_damping_ratio",
            self.contact_damping_ratio,
            0.0,
            10.0,
        )?;
        check::positive("linearisation_overlap_m", self.linearisation_overlap_m)?;
        check::positive(
            "excitation_frequency_rad_per_s",
            self.excitation_frequency_rad_per_s,
        )?;
        check::non_negative("gravity_m_per_s2", self.gravity_m_per_s2)?;
        Ok(())
    }
}

/// Every coefficient of the equivalent model for one device.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coefficients {
    /// J_s (Eq. 3). kg m².
    pub flywheel_inertia_kg_m2: f64,
    /// m_in = 4π² J_s/P² (Eq. 7). kg.
    pub inertance_kg: f64,
    /// μ1 = m_in/m0 (Eq. 8).
    pub inertance_ratio_mu1: f64,
    /// m_i0 of all N particles (Eq. 7); the friction force is ± m_i0 g. kg.
    pub particle_inertance_kg: f64,
    /// μ2 = m_i0/m0 (Eq. 8).
    pub mu2: f64,
    /// Friction force on the screw m_i0 g. N.
    pub friction_force_n: f64,
    /// E* of particle and wall. Pa.
    pub effective_modulus_pa: f64,
    /// Hertz coefficient k_n of Eq. 17. N/m^1.5 (the paper uses it as N/m).
    pub hertz_coefficient_n_per_m1_5: f64,
    /// Linear contact stiffness used below, 1.5 k_n √δ0. N/m.
    pub contact_stiffness_n_per_m: f64,
    /// c_n = 2ζ√(m_i k_n,lin) (Eq. 16). N s/m.
    pub contact_damping_n_s_per_m: f64,
    /// ω_i = √(k_n,lin/m_i). rad/s.
    pub particle_frequency_rad_per_s: f64,
    /// |T| at α_i = ω0/ω_i (Eq. 21).
    pub transmissibility: f64,
    /// κ = (2πr/P)|T| (Eq. 21).
    pub kappa: f64,
    /// λ of the paper, Eq. 27: 4π² R_i r √(2πrP)/P³ (the main equivalent model).
    pub lambda_paper: f64,
    /// λ of A5, stage 1: (4π² R_i r/P²)√(2πr/P + 1).
    pub lambda_paper_a5_stage1: f64,
    /// λ of A7–A11, stages 2–4: (4π² R_i r/P²)√(2πr/P − 1).
    pub lambda_paper_a5_stages234: f64,
    /// λ with Φ1 = √Q_A5 at ω0.
    pub lambda_paper_sqrt_q_a5: f64,
    /// λ with Φ1 = √Q_25 at ω0.
    pub lambda_paper_sqrt_q_eq25: f64,
    /// Consistent λ, stage 1: (4π² R_i r/P²)(1 + |T|) (Decision 6).
    pub lambda_consistent: f64,
    /// c_d = λ_paper c_n (Eq. 25). N s/m.
    pub damping_n_s_per_m: f64,
    /// k_d = λ_paper k_n (Eq. 25). N/m.
    pub stiffness_n_per_m: f64,
    /// c_d with the consistent λ. N s/m.
    pub damping_consistent_n_s_per_m: f64,
    /// k_d with the consistent λ. N/m.
    pub stiffness_consistent_n_per_m: f64,
    /// Exact linear-particle model, all N particles: added inertance −Re(F/x_d)/ω0². kg.
    pub linear_particle_added_inertance_kg: f64,
    /// Exact linear-particle model: damping Im(F/x_d)/ω0. N s/m.
    pub linear_particle_damping_n_s_per_m: f64,
    /// Particles locked to the flywheel: N m_i R_i² (2π/P)². kg.
    pub rigid_lock_inertance_kg: f64,
}

/// One row of the coefficients' table (`pidlab model coefficients`): the quantity, its value,
/// unit and where it comes from (the paper's equation, or docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Row {
    /// What it is, with its symbol.
    pub quantity: &'static str,
    /// Its value.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
    /// The equation (or the decision) it comes from.
    pub source: &'static str,
}

impl Coefficients {
    /// Every coefficient with its symbol, unit and equation, in the order the paper derives
    /// them; `particle_mass_kg` is the input's m_i.
    pub fn rows(&self, particle_mass_kg: f64) -> Vec<Row> {
        let rows: Vec<(&'static str, f64, &'static str, &'static str)> = vec![
            (
                "flywheel inertia J_s",
                self.flywheel_inertia_kg_m2,
                "kg m^2",
                "Eq. 3",
            ),
            ("inertance m_in", self.inertance_kg, "kg", "Eq. 7"),
            (
                "inertance ratio mu1 = m_in/m0",
                self.inertance_ratio_mu1,
                "-",
                "Eq. 8",
            ),
            (
                "particle mass m_i (one)",
                particle_mass_kg,
                "kg",
                "rho 4/3 pi r^3",
            ),
            (
                "friction inertance m_i0 (all N)",
                self.particle_inertance_kg,
                "kg",
                "Eq. 7",
            ),
            ("mu2 = m_i0/m0", self.mu2, "-", "Eq. 8"),
            ("friction force m_i0 g", self.friction_force_n, "N", "Eq. 7"),
            (
                "effective modulus E*",
                self.effective_modulus_pa,
                "Pa",
                "Eq. 17",
            ),
            (
                "Hertz coefficient k_H",
                self.hertz_coefficient_n_per_m1_5,
                "N/m^1.5",
                "Eq. 17 (not N/m)",
            ),
            (
                "linear contact stiffness k_n",
                self.contact_stiffness_n_per_m,
                "N/m",
                "1.5 k_H sqrt(d0)",
            ),
            (
                "contact damping c_n",
                self.contact_damping_n_s_per_m,
                "N s/m",
                "Eq. 16",
            ),
            (
                "particle frequency w_i",
                self.particle_frequency_rad_per_s,
                "rad/s",
                "Eq. 20",
            ),
            ("transmissibility |T|", self.transmissibility, "-", "Eq. 21"),
            ("kappa = (2 pi r/P)|T|", self.kappa, "-", "Eq. 21"),
            ("lambda, paper (Eq. 27)", self.lambda_paper, "-", "Eq. 27"),
            (
                "lambda, paper A5 stage 1",
                self.lambda_paper_a5_stage1,
                "-",
                "A5",
            ),
            (
                "lambda, paper A7-A11 stages 2-4",
                self.lambda_paper_a5_stages234,
                "-",
                "A7-A11",
            ),
            (
                "lambda, paper sqrt(Q_A5) at f0",
                self.lambda_paper_sqrt_q_a5,
                "-",
                "A4/A5",
            ),
            (
                "lambda, paper sqrt(Q_25) at f0",
                self.lambda_paper_sqrt_q_eq25,
                "-",
                "Eq. 25",
            ),
            (
                "lambda, consistent (1 + |T|)",
                self.lambda_consistent,
                "-",
                "model.md D6",
            ),
            (
                "c_d = lambda_paper c_n",
                self.damping_n_s_per_m,
                "N s/m",
                "Eq. 25",
            ),
            (
                "k_d = lambda_paper k_n",
                self.stiffness_n_per_m,
                "N/m",
                "Eq. 25",
            ),
            (
                "c_d, consistent",
                self.damping_consistent_n_s_per_m,
                "N s/m",
                "model.md D6",
            ),
            (
                "k_d, consistent",
                self.stiffness_consistent_n_per_m,
                "N/m",
                "model.md D6",
            ),
            (
                "linear particles: added inertance",
                self.linear_particle_added_inertance_kg,
                "kg",
                "exact impedance",
            ),
            (
                "linear particles: damping",
                self.linear_particle_damping_n_s_per_m,
                "N s/m",
                "exact impedance",
            ),
            (
                "rigid-lock inertance N m_i R_i^2 (2pi/P)^2",
                self.rigid_lock_inertance_kg,
                "kg",
                "particles locked",
            ),
        ];
        rows.into_iter()
            .map(|(quantity, value, unit, source)| Row {
                quantity,
                value,
                unit,
                source,
            })
            .collect()
    }
}

/// Computes every coefficient (see [`Coefficients`]) for one device.
pub fn coefficients(d: &DeviceInput) -> Result<Coefficients> {
    d.validate()?;
    let p = d.screw_lead_m;
    let r = d.flywheel_radius_m;
    let ri = d.lever_arm_m;
    let n = f64::from(d.particle_count);
    let j_s = d
        .flywheel_inertia_kg_m2
        .unwrap_or_else(|| flywheel_inertia_kg_m2(d.flywheel_mass_kg, d.screw_radius_m, r));
    let m_in = inertance_kg(j_s, p);
    let m_i0 = particle_inertance_kg(
        ri,
        d.rolling_friction_length_m,
        n * d.particle_mass_kg,
        d.particle_radius_m,
        p,
    );
    let e_star = effective_modulus_pa(
        d.particle_youngs_modulus_pa,
        d.particle_poisson_ratio,
        d.wall_youngs_modulus_pa,
        d.wall_poisson_ratio,
    );
    let k_hertz = hertz_coefficient_n_per_m1_5(e_star, d.particle_radius_m);
    let k_n = hertz_tangent_stiffness_n_per_m(k_hertz, d.linearisation_overlap_m);
    let m_i = d.particle_mass_kg;
    let c_n = dashpot_n_s_per_m(d.contact_damping_ratio, m_i, k_n);
    let w_i = (k_n / m_i).sqrt();
    let w0 = d.excitation_frequency_rad_per_s;
    let t_abs = transmissibility(w0 / w_i, d.contact_damping_ratio);
    let pref = lambda_prefactor(ri, r, p);
    let lambda_paper = lambda_paper_eq27(ri, r, p);
    let lambda_c = lambda_consistent(ri, r, p, t_abs, Stage::One);
    let z = linear_particle_impedance(m_i, k_n, c_n, w0) * ((2.0 * PI * ri / p).powi(2) * n);
    Ok(Coefficients {
        flywheel_inertia_kg_m2: j_s,
        inertance_kg: m_in,
        inertance_ratio_mu1: m_in / d.flywheel_mass_kg,
        particle_inertance_kg: m_i0,
        mu2: m_i0 / d.flywheel_mass_kg,
        friction_force_n: m_i0 * d.gravity_m_per_s2,
        effective_modulus_pa: e_star,
        hertz_coefficient_n_per_m1_5: k_hertz,
        contact_stiffness_n_per_m: k_n,
        contact_damping_n_s_per_m: c_n,
        particle_frequency_rad_per_s: w_i,
        transmissibility: t_abs,
        kappa: 2.0 * PI * r / p * t_abs,
        lambda_paper,
        lambda_paper_a5_stage1: lambda_paper_a5(ri, r, p, Stage::One),
        lambda_paper_a5_stages234: lambda_paper_a5(ri, r, p, Stage::Other),
        lambda_paper_sqrt_q_a5: pref * q_a5(r, p, t_abs).sqrt(),
        lambda_paper_sqrt_q_eq25: pref * q_eq25(r, p, m_i, k_n, c_n, w0).max(0.0).sqrt(),
        lambda_consistent: lambda_c,
        damping_n_s_per_m: lambda_paper * c_n,
        stiffness_n_per_m: lambda_paper * k_n,
        damping_consistent_n_s_per_m: lambda_c * c_n,
        stiffness_consistent_n_per_m: lambda_c * k_n,
        linear_particle_added_inertance_kg: -z.re / (w0 * w0),
        linear_particle_damping_n_s_per_m: z.im / w0,
        rigid_lock_inertance_kg: inertance_kg(n * m_i * ri * ri, p),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertance_ratio_matches_its_two_forms() {
        // Eq. 7 and Eq. 8 must agree: m_in/m0 = 2π² r0² (1 + φ²)/P².
        let (m0, r0, r, p) = (4.8, 0.016, 0.109, 0.01);
        let m_in = inertance_kg(flywheel_inertia_kg_m2(m0, r0, r), p);
        assert!((m_in / m0 / mu1(r0, r, p) - 1.0).abs() < 1e-14);
        // Table 2 implies μ1 ≈ 2170–2530 (Decision 10).
        assert!((2170.0..2530.0).contains(&mu1(r0, r, p)));
    }

    #[test]
    fn hertz_coefficient_is_not_a_linear_stiffness() {
        // Unit-scaling test (Decision 7): measuring lengths in mm instead of m must scale a
        // linear stiffness N/m by 1e-3; the Hertz coefficient scales by 1e-4.5 (N/m^1.5).
        let e_star = effective_modulus_pa(2.06e11, 0.3, 2.06e11, 0.3);
        let k_m = hertz_coefficient_n_per_m1_5(e_star, 0.005);
        // In N/mm^1.5 with r in mm: E* in N/mm² = e_star·1e-6.
        let k_mm = hertz_coefficient_n_per_m1_5(e_star * 1e-6, 5.0);
        assert!((k_mm / k_m / 10f64.powf(-4.5) - 1.0).abs() < 1e-12);
        // Steel, r_i = 5 mm: 1.07e10 N/m^1.5 (docs/model.md §3); tangent at 1 µm ≈ 1.6e7 N/m.
        assert!((k_m / 1.07e10 - 1.0).abs() < 0.01);
        let k_lin = hertz_tangent_stiffness_n_per_m(k_m, 1e-6);
        assert!((k_lin / 1.6e7 - 1.0).abs() < 0.01);
    }

    #[test]
    fn lambda_forms_relate_as_the_spec_says() {
        // λ_A5/λ_C ≈ ½√(1 + 2πr/P) quasi-statically; e.g. 4.0 at r = 0.10 m, P = 10 mm, R_i = r.
        let (r, p) = (0.10, 0.010);
        let la5 = lambda_paper_a5(r, r, p, Stage::One);
        let lc = lambda_consistent(r, r, p, 1.0, Stage::One);
        assert!((la5 / lc - 0.5 * (1.0 + 2.0 * PI * r / p).sqrt()).abs() < 1e-12);
        assert!((la5 / lc - 4.0).abs() < 0.05);
        // Quasi-static √Q_A5 equals the simplified A5 stage-1 form.
        assert!((lambda_prefactor(r, r, p) * q_a5(r, p, 1.0).sqrt() / la5 - 1.0).abs() < 1e-12);
        // λ_27/λ_A5 in 0.98–1.00 at P = 10 mm.
        let ratio = lambda_paper_eq27(r, r, p) / la5;
        assert!((0.98..=1.0).contains(&ratio));
    }

    #[test]
    fn linear_particle_is_added_inertance_at_low_frequency() {
        // ω0 ≪ ω_i: Z ≈ −m_i ω0² (pure mass) plus the damping Im Z/ω0 = m_i² ω0⁴ c_n/k_n² to
        // leading order. (docs/model.md §4 prints "m_i² ω0² c_n/k_n²", which is not a damping
        // coefficient dimensionally: the exact expansion has ω0⁴.)
        let (m, k, c, w) = (2e-3, 1.6e7, 5.0, 10.0);
        let z = linear_particle_impedance(m, k, c, w);
        assert!((-z.re / (w * w) / m - 1.0).abs() < 1e-6);
        let c_eq = z.im / w;
        assert!((c_eq / (m * m * w.powi(4) * c / (k * k)) - 1.0).abs() < 1e-3);
        // Restitution ↔ damping ratio of a linear contact.
        let zeta = damping_ratio_from_restitution(0.5);
        assert!((zeta - 0.2154537).abs() < 1e-6);
    }
}
