//! The calibrated model across intensities (docs/calibration.md "Across intensities"): a record
//! suite scaled to each of several peak ground accelerations, and per intensity what the
//! particles are there — their coefficients, their share of the energy the system dissipates,
//! what the response would be without their damping — and how far they are from a rigid ring
//! turning with the cavity (the bound of m_eq when nothing moves, and the centrifugal number
//! of the stroke).
//!
//! The particles damp by moving against their cavity. When the flywheel turns fast the
//! centrifugal field r θ̇² presses them to the outer wall many times harder than gravity, and
//! they turn with it: m_eq tends to the inertance of a rigid ring at the rim and the damping
//! they add becomes a vanishing part of the device's inertial force. [`Rim`] holds the two
//! closed forms that say where a row stands: the locked inertance and the centrifugal number
//! Γ = r θ̇²/g of the stroke's RMS velocity.

use crate::calibration::{Coefficients, Error, GridPolicy, Particles};
use crate::linearise::{
    ModelHistory, Pid, Prediction, Stroke, calibrated_history, piecewise_history, stochastic,
};
use crate::suite::{SuiteRecord, mean_square, peak, percentile};
use pidlab_model::history::{Control, GroundSpectrum, LinearModel, Output};
use serde::Serialize;
use std::f64::consts::PI;

/// Where the centrifuged particles sit and what a rigid ring of them weighs on the screw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rim {
    /// The radius of the centres of particles resting on the outer wall (its radius less a
    /// particle's). m.
    pub radius_m: f64,
    /// The particles' mass in one PID. kg.
    pub particles_mass_kg: f64,
    /// Screw lead P. m.
    pub screw_lead_m: f64,
    /// |g|. m/s².
    pub gravity_m_per_s2: f64,
}

impl Rim {
    /// The rim of a scene's cavity with its particles (every species) and gravity.
    pub fn of_scene(scene: &pidlab_scene::SceneFile) -> Self {
        let d = &scene.damper;
        let mix = scene.particles.mixture();
        let largest = mix.iter().map(|s| s.1).fold(0.0, f64::max);
        let mass = f64::from(scene.particles.total_count()) * scene.particle_mass_kg();
        let g = scene.world.gravity_m_per_s2;
        Self {
            radius_m: d.cavity.outer_radius_m - largest,
            particles_mass_kg: mass,
            screw_lead_m: d.screw_lead_m,
            gravity_m_per_s2: (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt(),
        }
    }

    /// The inertance of the particles turning rigidly with the cavity at the rim,
    /// 4π² (M_p r²)/P² (Eq. 7 with the ring's moment of inertia): the bound m_eq tends to when
    /// nothing moves against the cavity. kg.
    pub fn locked_inertance_kg(&self) -> f64 {
        pidlab_model::device::inertance_kg(
            self.particles_mass_kg * self.radius_m.powi(2),
            self.screw_lead_m,
        )
    }

    /// The stroke velocity at which Γ = 1, v₁ = P/(2π) √(g/r): Γ = (ẋ_d/v₁)². With
    /// m_in = (2π/P)² J this is v₁² = g J/(r m_in): the screw's amplification that makes tonnes
    /// of inertance from kilograms is what presses the particles to the rim. m/s.
    pub fn one_g_stroke_velocity_m_per_s(&self) -> f64 {
        self.screw_lead_m / (2.0 * PI) * (self.gravity_m_per_s2 / self.radius_m).sqrt()
    }

    /// Γ = r θ̇²/g with θ̇ = 2π ẋ_d/P: how many times gravity the centrifugal field at the rim
    /// is at stroke velocity `stroke_velocity_m_per_s` (Γ > 1: the particles are pressed to the
    /// outer wall harder than to the floor).
    pub fn centrifugal_number(&self, stroke_velocity_m_per_s: f64) -> f64 {
        let w = 2.0 * PI * stroke_velocity_m_per_s / self.screw_lead_m;
        self.radius_m * w * w / self.gravity_m_per_s2
    }
}

pub use crate::calibration::friction_equivalent_force_n;

/// The calibrated model on a suite at one intensity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntensityRow {
    /// Every record's peak ground acceleration. m/s².
    pub pga_m_per_s2: f64,
    /// Records.
    pub records: usize,
    /// m_eq over the suite: each record's (its windows' weighted by ∫ ẋ_d² dt), weighted by its
    /// ∫ ẋ_d² dt. kg.
    pub m_eq_kg: f64,
    /// c_eq over the suite, weighted alike. N s/m.
    pub c_eq_n_s_per_m: f64,
    /// m_eq over the inertance of the locked ring ([`Rim::locked_inertance_kg`]).
    pub m_eq_over_locked: f64,
    /// The median record's stroke RMS. m.
    pub sigma_xd_median_m: f64,
    /// The median record's stroke-velocity RMS. m/s.
    pub sigma_vd_median_m_per_s: f64,
    /// Γ at the median record's stroke-velocity RMS ([`Rim::centrifugal_number`]).
    pub centrifugal_number: f64,
    /// The largest peak stroke over the suite. m.
    pub stroke_peak_max_m: f64,
    /// The particles' dissipation over the suite, n Σ c_eq ∫ ẋ_d² dt. J.
    pub particle_dissipation_j: f64,
    /// The structure's own damping's, c ∫ u̇² dt. J.
    pub structure_dissipation_j: f64,
    /// The particles' share of the energy dissipated (the two above).
    pub particle_share: f64,
    /// √(Σ u_c²/Σ u_0²) over the suite: γ_U on the records.
    pub rms_ratio: f64,
    /// The same with c_eq = 0 in every window (m_eq and k_eq kept): the particles' damping
    /// left out.
    pub rms_ratio_without_damping: f64,
    /// Median over the records of peak |u_c| / peak |u_0|.
    pub peak_ratio_median: f64,
    /// Its 84th percentile.
    pub peak_ratio_p84: f64,
    /// The median with c_eq = 0.
    pub peak_ratio_median_without_damping: f64,
    /// The stationary γ_U under the reference spectrum scaled to this intensity (its record's
    /// peak to the PGA), when one is given.
    pub gamma_u_stationary: Option<f64>,
    /// The same with c_eq = 0 at the converged m_eq and k_eq.
    pub gamma_u_stationary_without_damping: Option<f64>,
    /// Records with more than [`crate::calibration::ABOVE_GRID_LIMIT`] of their weight above
    /// the grid (taken only under [`GridPolicy::Extrapolate`]).
    pub records_above_grid: usize,
    /// The largest share above the grid over the suite (the stationary prediction included).
    pub weight_above_grid_max: f64,
    /// The particles' dissipation's share of the weight below the grid, over the suite: there
    /// the first row's c_eq holds (c_eq falls with X, so this under-states their damping).
    pub weight_below_grid: f64,
}

/// A reference spectrum for the stationary γ_U: the spectrum of a synthetic record whose peak
/// is `peak_m_per_s2`, scaled with the record to each intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// The spectrum at the reference peak.
    pub spectrum: GroundSpectrum,
    /// The peak of the record it stands for. m/s².
    pub peak_m_per_s2: f64,
}

impl Reference {
    /// A scene's own stationary motion as the reference: its white-noise or Kanai–Tajimi
    /// spectrum at its record's peak (`None` for a harmonic or recorded motion).
    pub fn of_scene(scene: &pidlab_scene::Scene) -> Option<Self> {
        let spectrum = scene.stationary_spectrum()?;
        let record = scene.valid().record.as_ref()?;
        Some(Self {
            spectrum,
            peak_m_per_s2: record.peak(),
        })
    }
}

/// One record's share of a row.
struct OnRecord {
    ms_c: f64,
    ms_c0: f64,
    ms_0: f64,
    peak_ratio: f64,
    peak_ratio0: f64,
    weight: f64,
    coefficients: Coefficients,
    sigma_xd: f64,
    sigma_vd: f64,
    stroke_peak: f64,
    diss_p: f64,
    diss_s: f64,
}

/// One record `r` (scaled) with `u0`, the uncontrolled u on it before scaling by `factor`
/// (the model is linear from rest: u0 scales with the record).
fn on_record(
    pid: &Pid,
    particles: &dyn Particles,
    r: &SuiteRecord,
    u0: &[f64],
    factor: f64,
    policy: GridPolicy,
) -> Result<OnRecord, Error> {
    let (dt, ag) = (r.record.dt_s, &r.record.values_m_per_s2);
    let h = calibrated_history(pid, particles, Stroke::Gaussian, dt, ag)?;
    h.within_grid(
        &format!("record {} at PGA {:.3} m/s^2", r.id, r.peak_m_per_s2),
        particles,
        policy,
    )?;
    let without: ModelHistory = piecewise_history(pid, &h.pieces.with_c(&|_| 0.0), dt, ag)?;
    let (u0_peak, u0_ms) = (factor * peak(u0), factor * factor * mean_square(u0));
    let weight: f64 = h.history.vd_m_per_s.iter().map(|v| v * v).sum::<f64>() * dt;
    Ok(OnRecord {
        ms_c: mean_square(&h.history.u_m),
        ms_c0: mean_square(&without.u_m),
        ms_0: u0_ms,
        peak_ratio: peak(&h.history.u_m) / u0_peak,
        peak_ratio0: peak(&without.u_m) / u0_peak,
        weight,
        coefficients: h.coefficients,
        sigma_xd: h.sigma_xd_m,
        sigma_vd: mean_square(&h.history.vd_m_per_s).sqrt(),
        stroke_peak: peak(&h.history.xd_m),
        diss_p: h.dissipation_j,
        diss_s: h.history.structure_dissipation_j(&pid.structure, dt),
    })
}

/// The stationary γ_U under `spectrum`, with and without the particles' damping, and the
/// share of its weight above the grid.
fn stationary(
    pid: &Pid,
    particles: &dyn Particles,
    spectrum: &GroundSpectrum,
    pga: f64,
    policy: GridPolicy,
) -> Result<(f64, f64, f64), Error> {
    let s = stochastic(pid, particles, spectrum)?;
    s.within_grid(
        &format!("the stationary reference at PGA {pga:.3} m/s^2"),
        particles,
        policy,
    )?;
    let c0 = Coefficients {
        c_eq_n_s_per_m: 0.0,
        ..s.coefficients
    };
    let m = LinearModel::new(&pid.structure, &Control::Pid(pid.device(&c0)))?;
    let sigma0 = m.stationary_rms_under(spectrum)?[m.index(Output::U)?];
    Ok((
        s.gamma_u,
        sigma0 / s.sigma_u_uncontrolled_m,
        s.coefficients.weight_above_grid,
    ))
}

/// The calibrated model on `suite` (its records as given, each rescaled to every PGA of
/// `pgas_m_per_s2`), with the stationary γ_U of `reference` beside it when one is given.
/// `policy` refuses or takes a record whose stroke lies above the grid.
pub fn across_intensities(
    pid: &Pid,
    particles: &(dyn Particles + Sync),
    rim: &Rim,
    suite: &[SuiteRecord],
    pgas_m_per_s2: &[f64],
    reference: Option<&Reference>,
    policy: GridPolicy,
) -> Result<Vec<IntensityRow>, Error> {
    use rayon::prelude::*;
    if suite.is_empty() {
        return Err(Error::NoneGiven {
            needs: "an intensity table",
            of: "record",
        });
    }
    let u0 = crate::suite::uncontrolled(&pid.structure, suite)?;
    pgas_m_per_s2
        .iter()
        .map(|&pga| {
            let scaled: Vec<(SuiteRecord, f64)> = suite
                .iter()
                .map(|r| {
                    let f = pga / r.record.peak();
                    let record = SuiteRecord {
                        record: r.record.clone().scaled(f)?,
                        scale: r.scale * f,
                        peak_m_per_s2: pga,
                        ..r.clone()
                    };
                    Ok((record, f))
                })
                .collect::<Result<_, Error>>()?;
            let rows: Vec<OnRecord> = scaled
                .par_iter()
                .zip(&u0)
                .map(|((r, f), u0)| on_record(pid, particles, r, u0, *f, policy))
                .collect::<Result<_, Error>>()?;
            let total_w: f64 = rows
                .iter()
                .map(|r| r.weight)
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
            let wmean = |g: fn(&Coefficients) -> f64| {
                rows.iter()
                    .map(|r| r.weight * g(&r.coefficients))
                    .sum::<f64>()
                    / total_w
            };
            let col = |g: fn(&OnRecord) -> f64| -> Vec<f64> { rows.iter().map(g).collect() };
            let sum = |g: fn(&OnRecord) -> f64| -> f64 { rows.iter().map(g).sum() };
            let m_eq = wmean(|c| c.m_eq_kg);
            let sv = percentile(&col(|r| r.sigma_vd), 0.5);
            let (dp, ds) = (sum(|r| r.diss_p), sum(|r| r.diss_s));
            let stat = reference
                .map(|r| {
                    stationary(
                        pid,
                        particles,
                        &r.spectrum.scaled(pga / r.peak_m_per_s2),
                        pga,
                        policy,
                    )
                })
                .transpose()?;
            let above = col(|r| r.coefficients.weight_above_grid);
            Ok(IntensityRow {
                pga_m_per_s2: pga,
                records: rows.len(),
                m_eq_kg: m_eq,
                c_eq_n_s_per_m: wmean(|c| c.c_eq_n_s_per_m),
                m_eq_over_locked: m_eq / rim.locked_inertance_kg(),
                sigma_xd_median_m: percentile(&col(|r| r.sigma_xd), 0.5),
                sigma_vd_median_m_per_s: sv,
                centrifugal_number: rim.centrifugal_number(sv),
                stroke_peak_max_m: col(|r| r.stroke_peak).into_iter().fold(0.0, f64::max),
                particle_dissipation_j: dp,
                structure_dissipation_j: ds,
                particle_share: dp / (dp + ds),
                rms_ratio: (sum(|r| r.ms_c) / sum(|r| r.ms_0)).sqrt(),
                rms_ratio_without_damping: (sum(|r| r.ms_c0) / sum(|r| r.ms_0)).sqrt(),
                peak_ratio_median: percentile(&col(|r| r.peak_ratio), 0.5),
                peak_ratio_p84: percentile(&col(|r| r.peak_ratio), 0.84),
                peak_ratio_median_without_damping: percentile(&col(|r| r.peak_ratio0), 0.5),
                gamma_u_stationary: stat.map(|s| s.0),
                gamma_u_stationary_without_damping: stat.map(|s| s.1),
                records_above_grid: above
                    .iter()
                    .filter(|w| **w > crate::calibration::ABOVE_GRID_LIMIT)
                    .count(),
                weight_above_grid_max: above
                    .iter()
                    .copied()
                    .chain(stat.map(|s| s.2))
                    .fold(0.0, f64::max),
                weight_below_grid: wmean(|c| c.weight_below_grid),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use pidlab_model::ground::{Record, white_noise};
    use pidlab_model::history::Structure;

    /// A 1200 t, 2 Hz structure with 2 % damping and five PIDs of 10 t inertance on 1.2e6 N/m
    /// (the Section 3.3 scene's proportions).
    fn pid() -> Pid {
        Pid {
            structure: Structure {
                mass_kg: 1.2e6,
                stiffness_n_per_m: 1.2e6 * (2.0 * PI * 2.0).powi(2),
                damping_ratio: 0.02,
            },
            count: 5,
            inertance_kg: 1.0e4,
            series_stiffness_n_per_m: 1.2e6,
        }
    }

    /// Constant coefficients at every amplitude: a linear device.
    struct Fixed(f64, f64);

    impl Particles for Fixed {
        fn at(&self, _: f64, _: f64) -> Coefficients {
            Coefficients {
                m_eq_kg: self.0,
                c_eq_n_s_per_m: self.1,
                ..Coefficients::none()
            }
        }
        fn amplitude_range_m(&self) -> (f64, f64) {
            (0.0, f64::INFINITY)
        }
    }

    /// A friction force F sign(ẋ_d): c = 4F/(πωX) (the describing function), held below
    /// 0.1 mm as a calibration's first row is.
    struct Friction(f64);

    impl Particles for Friction {
        fn at(&self, x: f64, f: f64) -> Coefficients {
            Coefficients {
                c_eq_n_s_per_m: 4.0 * self.0 / (PI * 2.0 * PI * f * x.max(1e-4)),
                ..Coefficients::none()
            }
        }
        fn amplitude_range_m(&self) -> (f64, f64) {
            (1e-4, f64::INFINITY)
        }
    }

    fn rim() -> Rim {
        Rim {
            radius_m: 0.076,
            particles_mass_kg: 0.418,
            screw_lead_m: 0.01,
            gravity_m_per_s2: 9.81,
        }
    }

    /// Three 20 s white-noise records, then (`rest`) 40 s of rest (the free decay takes out
    /// what the record put in: e^(−ξω·40 s) = e^(−10) of the amplitude at 2 % and 2 Hz).
    fn suite_with(rest: bool) -> Vec<SuiteRecord> {
        (0..3)
            .map(|k| {
                let mut r = white_noise(0.1, 20.0, 0.005, 20.0, 7 + k).unwrap();
                if rest {
                    r.values_m_per_s2.extend(std::iter::repeat_n(0.0, 8000));
                }
                SuiteRecord {
                    id: format!("wn{k}"),
                    path: std::path::PathBuf::from(format!("wn{k}.csv")),
                    peak_m_per_s2: r.peak(),
                    scale: 1.0,
                    record: r,
                }
            })
            .collect()
    }

    fn suite() -> Vec<SuiteRecord> {
        suite_with(true)
    }

    #[test]
    fn the_rim_gives_the_ring_inertance_and_one_g_at_its_speed() {
        // A ring of mass M at radius r turning with the cavity: J = M r², m = 4π² J/P² (Eq. 7).
        let r = rim();
        let ring = 4.0 * PI * PI * 0.418 * 0.076f64.powi(2) / 0.01f64.powi(2);
        assert!((r.locked_inertance_kg() / ring - 1.0).abs() < 1e-12);
        // Γ = 1 where r (2πv/P)² = g: v = P/(2π) √(g/r); Γ grows as v².
        let v = 0.01 / (2.0 * PI) * (9.81f64 / 0.076).sqrt();
        assert!((r.centrifugal_number(v) - 1.0).abs() < 1e-12);
        assert!((r.one_g_stroke_velocity_m_per_s() / v - 1.0).abs() < 1e-12);
        assert!((r.centrifugal_number(3.0 * v) - 9.0).abs() < 1e-11);
    }

    #[test]
    fn the_friction_equivalent_of_a_viscous_damper_grows_with_its_stroke() {
        // A viscous c over one cycle of X at ω takes out π c ω X²: its friction equivalent is
        // π c ω X/4, twice as large at twice the stroke.
        let (c, w) = (120.0, 12.0);
        let e = |x: f64| PI * c * w * x * x;
        let f1 = friction_equivalent_force_n(e(0.01), 0.01);
        assert!((f1 - PI * c * w * 0.01 / 4.0).abs() < 1e-12);
        assert!((friction_equivalent_force_n(e(0.02), 0.02) / f1 - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_linear_device_gives_the_same_ratios_at_every_intensity() {
        // Constant coefficients make the model linear: every ratio is the same at any PGA, and
        // every dissipation scales with PGA².
        let rows = across_intensities(
            &pid(),
            &Fixed(800.0, 2.0e4),
            &rim(),
            &suite(),
            &[0.5, 2.0],
            None,
            GridPolicy::Refuse,
        )
        .unwrap();
        let (a, b) = (&rows[0], &rows[1]);
        for (x, y) in [
            (a.rms_ratio, b.rms_ratio),
            (a.rms_ratio_without_damping, b.rms_ratio_without_damping),
            (a.peak_ratio_median, b.peak_ratio_median),
            (a.particle_share, b.particle_share),
            (a.m_eq_kg, 800.0),
            (a.c_eq_n_s_per_m, 2.0e4),
        ] {
            assert!((x / y - 1.0).abs() < 1e-9, "{x} against {y}");
        }
        assert!((b.particle_dissipation_j / a.particle_dissipation_j / 16.0 - 1.0).abs() < 1e-9);
        // The damping does something here, and leaving it out is seen.
        assert!(a.rms_ratio < 0.95 * a.rms_ratio_without_damping, "{a:?}");
        assert!(a.particle_share > 0.05, "{a:?}");
    }

    #[test]
    fn the_two_dissipations_take_out_the_work_the_ground_puts_in() {
        // From rest to rest: −m ∫ a_g u̇ dt = c ∫ u̇² dt + n c_eq ∫ ẋ_d² dt. The rectangle rule on
        // samples 1/100 of a period apart: to 0.5 %.
        let (p, fixed) = (pid(), Fixed(800.0, 2.0e4));
        let suite = suite();
        let row = &across_intensities(&p, &fixed, &rim(), &suite, &[1.0], None, GridPolicy::Refuse)
            .unwrap()[0];
        let work: f64 = suite
            .iter()
            .map(|r| {
                let rec: Record = r.record.clone().scaled(1.0 / r.record.peak()).unwrap();
                let h =
                    LinearModel::new(&p.structure, &Control::Pid(p.device(&fixed.at(0.0, 1.0))))
                        .unwrap()
                        .simulate(rec.dt_s, &rec.values_m_per_s2)
                        .unwrap();
                let v = h.output(Output::V).unwrap();
                -p.structure.mass_kg
                    * rec
                        .values_m_per_s2
                        .iter()
                        .zip(v)
                        .map(|(a, v)| a * v)
                        .sum::<f64>()
                    * rec.dt_s
            })
            .sum();
        let out = row.particle_dissipation_j + row.structure_dissipation_j;
        assert!((out / work - 1.0).abs() < 5e-3, "{out} J out, {work} J in");
    }

    #[test]
    fn a_friction_damper_takes_a_falling_share_as_the_intensity_grows() {
        // A friction force dissipates ∝ its stroke (∝ PGA while the response stays near the
        // linear one), the structure's viscous damping ∝ PGA²: the odds s/(1 − s) of the
        // particles' share halve as the PGA doubles. To 10 % (the friction's own effect on the
        // response, a few per cent here).
        let rows = across_intensities(
            &pid(),
            &Friction(300.0),
            &rim(),
            &suite_with(false),
            &[1.0, 2.0, 4.0],
            None,
            GridPolicy::Refuse,
        )
        .unwrap();
        let odds: Vec<f64> = rows
            .iter()
            .map(|r| r.particle_share / (1.0 - r.particle_share))
            .collect();
        for w in odds.windows(2) {
            assert!((w[1] / w[0] / 0.5 - 1.0).abs() < 0.1, "{odds:?}");
        }
        // And its damping matters less and less: the ratio with and without it closes.
        let gain: Vec<f64> = rows
            .iter()
            .map(|r| r.rms_ratio_without_damping / r.rms_ratio)
            .collect();
        assert!(gain[0] > gain[1] && gain[1] > gain[2], "{gain:?}");
    }

    #[test]
    fn a_record_above_the_grid_is_refused_unless_taken() {
        struct Small;
        impl Particles for Small {
            fn at(&self, x: f64, f: f64) -> Coefficients {
                Fixed(800.0, 2.0e4).at(x, f)
            }
            fn amplitude_range_m(&self) -> (f64, f64) {
                (1e-5, 1e-4)
            }
        }
        let run =
            |policy| across_intensities(&pid(), &Small, &rim(), &suite(), &[1.0], None, policy);
        assert!(matches!(
            run(GridPolicy::Refuse),
            Err(Error::AboveGrid { .. })
        ));
        let rows = run(GridPolicy::Extrapolate).unwrap();
        assert_eq!(rows[0].records_above_grid, 3);
    }
}
