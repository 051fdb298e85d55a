//! Design with the calibrated model: from a scene's device, the physical parameters a designer
//! controls — the flywheel mass, the series stiffness and the particles (count of each
//! calibrated shot size, so a mixture) — chosen to reach a target γ_U at the least added mass,
//! by statistical equivalent linearisation of each candidate; then the design as scene keys for
//! a confirming coupled DEM run.
//!
//! A mixture's coefficients are the sum of its species' calibrated coefficients, each scaled by
//! its count over the count it was calibrated with (superposition: exact when the species do not
//! interact, an assumption otherwise, which the confirming DEM run tests).

use crate::calibration::{Calibration, Coefficients, Error, Particles};
use crate::linearise::{Pid, StochasticSolution, pid_of, stochastic};
use pidlab_model::history::GroundSpectrum;
use serde::Serialize;

/// Species of a mixture: each calibration scaled by count / calibrated count.
pub struct Mixture<'a> {
    /// (calibration, scale).
    pub parts: Vec<(&'a Calibration, f64)>,
}

impl<'a> Mixture<'a> {
    /// The mixture of `counts[k]` particles of each calibrated species `species[k]`.
    pub fn of(species: &'a [Calibration], counts: &[u32]) -> Self {
        Self {
            parts: species
                .iter()
                .zip(counts)
                .map(|(c, &k)| (c, f64::from(k) / f64::from(c.device.particles.max(1))))
                .collect(),
        }
    }
}

impl Particles for Mixture<'_> {
    fn at(&self, amplitude_m: f64, frequency_hz: f64) -> Coefficients {
        let mut c = Coefficients {
            m_eq_kg: 0.0,
            c_eq_n_s_per_m: 0.0,
            k_eq_n_per_m: 0.0,
            c_eq_ci95_n_s_per_m: 0.0,
            m_eq_ci95_kg: 0.0,
            clamped: false,
        };
        let (mut vc, mut vm) = (0.0, 0.0);
        for (cal, s) in &self.parts {
            if *s == 0.0 {
                continue;
            }
            let p = cal.at(amplitude_m, frequency_hz);
            c.m_eq_kg += s * p.m_eq_kg;
            c.c_eq_n_s_per_m += s * p.c_eq_n_s_per_m;
            c.k_eq_n_per_m += s * p.k_eq_n_per_m;
            vc += (s * p.c_eq_ci95_n_s_per_m).powi(2);
            vm += (s * p.m_eq_ci95_kg).powi(2);
            c.clamped |= p.clamped;
        }
        c.c_eq_ci95_n_s_per_m = vc.sqrt();
        c.m_eq_ci95_kg = vm.sqrt();
        c
    }

    fn amplitude_range_m(&self) -> (f64, f64) {
        self.parts
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|p| p.0.amplitude_range_m())
            .fold((0.0, f64::INFINITY), |(lo, hi), (a, b)| {
                (lo.max(a), hi.min(b))
            })
    }
}

/// What the designer may change, as multiples of the scene's values (and of each species'
/// calibrated count).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Space {
    /// Flywheel mass multiples.
    pub flywheel: Vec<f64>,
    /// Series stiffness multiples.
    pub series_stiffness: Vec<f64>,
    /// Particle count multiples of each species.
    pub counts: Vec<f64>,
}

impl Default for Space {
    fn default() -> Self {
        Self {
            flywheel: vec![0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0],
            series_stiffness: vec![0.25, 0.5, 1.0, 2.0, 4.0, 8.0],
            counts: vec![0.0, 0.5, 1.0, 1.5, 2.0],
        }
    }
}

/// One candidate design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Flywheel mass of one PID. kg.
    pub flywheel_mass_kg: f64,
    /// Series stiffness of one PID. N/m.
    pub series_stiffness_n_per_m: f64,
    /// Particles of each species in one PID (the calibrations' order).
    pub counts: Vec<u32>,
    /// Particle mass in one PID. kg.
    pub particle_mass_kg: f64,
    /// Added mass of all PIDs (flywheels and particles): the cost. kg.
    pub added_mass_kg: f64,
    /// Inertance of one PID's flywheel. kg.
    pub inertance_kg: f64,
    /// The calibrated model's prediction.
    pub predicted: StochasticSolution,
}

/// The result of a design search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// The target γ_U.
    pub target_gamma_u: f64,
    /// The chosen design (the least added mass reaching the target), or the best reachable.
    pub chosen: Candidate,
    /// Whether the target is reached.
    pub reached: bool,
    /// Candidates evaluated.
    pub evaluated: usize,
    /// The scene's own device, for comparison.
    pub baseline: Candidate,
}

/// The flywheel inertance of the scene's damper with another flywheel mass. kg.
fn inertance_with(scene: &pidlab_scene::Scene, flywheel_mass_kg: f64) -> f64 {
    let mut s = scene.clone();
    s.damper.flywheel_mass_kg = flywheel_mass_kg;
    (2.0 * std::f64::consts::PI / s.damper.screw_lead_m).powi(2) * s.flywheel_inertia_kg_m2()
}

/// Searches `space` for the design with the least added mass that reaches `target_gamma_u`
/// under `spectrum`. `species` are the shot sizes' calibrations (the first is the scene's own
/// particles); all must be of the scene's device.
pub fn search(
    scene: &pidlab_scene::Scene,
    species: &[Calibration],
    spectrum: &GroundSpectrum,
    target_gamma_u: f64,
    space: &Space,
) -> Result<Design, Error> {
    let first = species
        .first()
        .ok_or_else(|| Error::Mismatch("a design needs at least one calibration".into()))?;
    let base = pid_of(first)?;
    if scene.damper.flywheel_inertia_kg_m2.is_some() {
        return Err(Error::Mismatch(
            "damper.flywheel_inertia_kg_m2 is given: the design varies damper.flywheel_mass_kg, \
             so the scene must give the mass"
                .into(),
        ));
    }
    let mass_of = |cal: &Calibration| {
        4.0 / 3.0
            * std::f64::consts::PI
            * cal.device.particle_radius_m.powi(3)
            * cal.device.particle_density_kg_per_m3
    };
    let m0 = scene.damper.flywheel_mass_kg;
    let ks0 = base.series_stiffness_n_per_m;
    let n = f64::from(base.count);
    let eval = |fly: f64, ks: f64, counts: &[u32]| -> Result<Candidate, Error> {
        let mix = Mixture::of(species, counts);
        let inertance = inertance_with(scene, fly);
        let pid = Pid {
            structure: base.structure,
            count: base.count,
            inertance_kg: inertance,
            series_stiffness_n_per_m: ks,
        };
        let predicted = stochastic(&pid, &mix, spectrum)?;
        let particle_mass: f64 = species
            .iter()
            .zip(counts)
            .map(|(c, &k)| f64::from(k) * mass_of(c))
            .sum();
        Ok(Candidate {
            flywheel_mass_kg: fly,
            series_stiffness_n_per_m: ks,
            counts: counts.to_vec(),
            particle_mass_kg: particle_mass,
            added_mass_kg: n * (fly + particle_mass),
            inertance_kg: inertance,
            predicted,
        })
    };
    let own: Vec<u32> = species
        .iter()
        .enumerate()
        .map(|(k, c)| if k == 0 { c.device.particles } else { 0 })
        .collect();
    let baseline = eval(m0, ks0, &own)?;
    // Every combination of the count multiples over the species.
    let mut combos: Vec<Vec<u32>> = vec![vec![]];
    for cal in species {
        let mut next = Vec::new();
        for c in &combos {
            for &m in &space.counts {
                let mut v = c.clone();
                v.push((m * f64::from(cal.device.particles)).round() as u32);
                next.push(v);
            }
        }
        combos = next;
    }
    let mut best_feasible: Option<Candidate> = None;
    let mut best_any: Option<Candidate> = None;
    let mut evaluated = 0;
    for &fm in &space.flywheel {
        for &km in &space.series_stiffness {
            for counts in &combos {
                let c = match eval(fm * m0, km * ks0, counts) {
                    Ok(c) => c,
                    // An unstable or non-converging candidate is not a design.
                    Err(_) => continue,
                };
                evaluated += 1;
                let g = c.predicted.gamma_u;
                if g <= target_gamma_u
                    && best_feasible.as_ref().is_none_or(|b| {
                        (c.added_mass_kg, g) < (b.added_mass_kg, b.predicted.gamma_u)
                    })
                {
                    best_feasible = Some(c.clone());
                }
                if best_any.as_ref().is_none_or(|b| g < b.predicted.gamma_u) {
                    best_any = Some(c);
                }
            }
        }
    }
    let reached = best_feasible.is_some();
    let chosen = best_feasible
        .or(best_any)
        .ok_or_else(|| Error::Mismatch("no candidate design could be evaluated".into()))?;
    Ok(Design {
        target_gamma_u,
        chosen,
        reached,
        evaluated,
        baseline,
    })
}

/// The scene keys that make a candidate (for `--set`, or to write the design scene): the flywheel
/// mass, the series stiffness, the first species' count and one `[[particles.species]]` per
/// further calibrated shot size with a count.
pub fn scene_keys(c: &Candidate, species: &[Calibration]) -> (Vec<String>, String) {
    let sets = vec![
        format!("damper.flywheel_mass_kg={:e}", c.flywheel_mass_kg),
        format!(
            "damper.series_stiffness_n_per_m={:e}",
            c.series_stiffness_n_per_m
        ),
        format!("particles.count={}", c.counts.first().copied().unwrap_or(0)),
    ];
    let mut extra = String::new();
    for (cal, &k) in species.iter().zip(&c.counts).skip(1) {
        if k > 0 {
            extra.push_str(&format!(
                "\n[[particles.species]]\ncount = {k}\nradius_m = {:e}\ndensity_kg_per_m3 = {:e}\n",
                cal.device.particle_radius_m, cal.device.particle_density_kg_per_m3
            ));
        }
    }
    (sets, extra)
}
