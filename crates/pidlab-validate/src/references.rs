//! The analytical forms the DEM is held against (docs/validation.md), and the verdicts.

use crate::runs::{CoefficientRow, Error};
use pidlab_model::device;
use pidlab_scene::{Linearisation, SceneFile as Scene};
use serde::Serialize;

/// A form agrees with the DEM when DEM/form lies in this closed range (±25 %, the spread the
/// V3 grid itself shows between neighbouring cells).
pub const AGREEMENT: (f64, f64) = (0.8, 1.25);

/// The analytical coefficients of a scene's device at one frequency.
#[derive(Debug, Clone, Serialize)]
pub struct References {
    /// Rigid-lock inertance N m_i R_i² (2π/P)² at the mid radius. kg.
    pub rigid_lock_inertance_kg: f64,
    /// Exact linear-particle added inertance. kg.
    pub linear_particle_added_inertance_kg: f64,
    /// Exact linear-particle damping. N s/m.
    pub linear_particle_damping_n_s_per_m: f64,
    /// Paper: c_d = λ_paper c_n. N s/m.
    pub paper_damping_n_s_per_m: f64,
    /// Paper: k_d = λ_paper k_n. N/m.
    pub paper_stiffness_n_per_m: f64,
    /// Consistent λ: c_d. N s/m.
    pub consistent_damping_n_s_per_m: f64,
    /// Consistent λ: k_d. N/m.
    pub consistent_stiffness_n_per_m: f64,
    /// Overlap at which the Hertz law was linearised. m.
    pub linearisation_overlap_m: f64,
    /// Frequency of the forms. Hz.
    pub frequency_hz: f64,
    /// How k_n and c_n were linearised for the analytical forms.
    pub basis: String,
}

/// The forms at `f0_hz`, Hertz linearised at the static overlap of a particle resting on the
/// floor under the scene's gravity.
pub fn at(scene: &Scene, f0_hz: f64) -> Result<References, Error> {
    let input = scene.device_input(f0_hz, Linearisation::StaticOverlap);
    let c = device::coefficients(&input)
        .map_err(|e| Error::Config(format!("analytical forms at f0 = {f0_hz} Hz: {e}")))?;
    Ok(References {
        rigid_lock_inertance_kg: c.rigid_lock_inertance_kg,
        linear_particle_added_inertance_kg: c.linear_particle_added_inertance_kg,
        linear_particle_damping_n_s_per_m: c.linear_particle_damping_n_s_per_m,
        paper_damping_n_s_per_m: c.damping_n_s_per_m,
        paper_stiffness_n_per_m: c.stiffness_n_per_m,
        consistent_damping_n_s_per_m: c.damping_consistent_n_s_per_m,
        consistent_stiffness_n_per_m: c.stiffness_consistent_n_per_m,
        linearisation_overlap_m: input.linearisation_overlap_m,
        frequency_hz: f0_hz,
        basis: format!(
            "Hertz tangent at the static overlap {:.3e} m (g = {} m/s²), zeta from e = {}, \
             R_i = mid radius, f0 = {f0_hz} Hz",
            input.linearisation_overlap_m, input.gravity_m_per_s2, scene.particles.restitution
        ),
    })
}

/// One analytical form against the DEM.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// The form (`rigid lock`, `exact linear particle`, `paper (λ Eq. 27)`, `consistent λ`).
    pub form: String,
    /// The quantity compared, with its unit.
    pub quantity: String,
    /// The form's value.
    pub form_value: f64,
    /// The DEM's value (first row of the V3 grid).
    pub dem: f64,
    /// DEM / form.
    pub ratio: f64,
    /// Whether the ratio lies in [`AGREEMENT`].
    pub agrees: bool,
}

/// The verdict of every analytical form against the first row of the grid.
pub fn verdicts(r: &References, first: &CoefficientRow) -> Vec<Verdict> {
    let (m0, c0, k0) = (first.m_eq_kg, first.c_eq_n_s_per_m, first.k_eq_n_per_m);
    [
        (
            "rigid lock",
            "added inertance (kg)",
            r.rigid_lock_inertance_kg,
            m0,
        ),
        (
            "exact linear particle",
            "added inertance (kg)",
            r.linear_particle_added_inertance_kg,
            m0,
        ),
        (
            "exact linear particle",
            "damping (N s/m)",
            r.linear_particle_damping_n_s_per_m,
            c0,
        ),
        (
            "paper (λ Eq. 27)",
            "damping (N s/m)",
            r.paper_damping_n_s_per_m,
            c0,
        ),
        (
            "paper (λ Eq. 27)",
            "stiffness (N/m)",
            r.paper_stiffness_n_per_m,
            k0,
        ),
        (
            "consistent λ",
            "damping (N s/m)",
            r.consistent_damping_n_s_per_m,
            c0,
        ),
        (
            "consistent λ",
            "stiffness (N/m)",
            r.consistent_stiffness_n_per_m,
            k0,
        ),
    ]
    .into_iter()
    .map(|(form, quantity, form_value, dem)| {
        let ratio = dem / form_value;
        Verdict {
            form: form.into(),
            quantity: quantity.into(),
            form_value,
            dem,
            ratio,
            agrees: (AGREEMENT.0..=AGREEMENT.1).contains(&ratio),
        }
    })
    .collect()
}
