//! Design with the calibrated model: from a scene's device, the physical parameters a designer
//! controls — the flywheel mass, the series stiffness and the particles (count of each
//! calibrated shot size, so a mixture) — chosen to reach a target γ_U at the least added mass,
//! by statistical equivalent linearisation of each candidate; then the design as scene keys for
//! a confirming coupled DEM run.
//!
//! A mixture's coefficients are the sum of its species' calibrated coefficients, each scaled by
//! its count over the count it was calibrated with (superposition: exact when the species do not
//! interact, an assumption otherwise, which the confirming DEM run tests).

use crate::calibration::{Calibration, Coefficients, Error, GridPolicy, Particles};
use crate::linearise::{Pid, Prediction, StochasticSolution, pid_of, stochastic};
use pidlab_model::history::GroundSpectrum;
use pidlab_scene::{Change, Species};
use pidlab_validate::identify::{Estimate, mean_ci95};
use pidlab_validate::{Observed, Observers};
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
                .map(|(c, &k)| (c, f64::from(k) / f64::from(c.meta.device.particles.max(1))))
                .collect(),
        }
    }
}

impl Particles for Mixture<'_> {
    fn at(&self, amplitude_m: f64, frequency_hz: f64) -> Coefficients {
        self.along(frequency_hz, &[amplitude_m])[0]
    }

    fn along(&self, frequency_hz: f64, amplitudes_m: &[f64]) -> Vec<Coefficients> {
        let parts: Vec<(Vec<Coefficients>, f64)> = self
            .parts
            .iter()
            .filter(|(_, s)| *s != 0.0)
            .map(|(cal, s)| (cal.along(frequency_hz, amplitudes_m), *s))
            .collect();
        (0..amplitudes_m.len())
            .map(|i| {
                let mut c = Coefficients {
                    m_eq_kg: 0.0,
                    c_eq_n_s_per_m: 0.0,
                    k_eq_n_per_m: 0.0,
                    c_eq_ci95_n_s_per_m: 0.0,
                    m_eq_ci95_kg: 0.0,
                    clamped: false,
                    weight_below_grid: 0.0,
                    weight_above_grid: 0.0,
                };
                let (mut vc, mut vm) = (0.0, 0.0);
                for (along, s) in &parts {
                    let p = &along[i];
                    c.m_eq_kg += s * p.m_eq_kg;
                    c.c_eq_n_s_per_m += s * p.c_eq_n_s_per_m;
                    c.k_eq_n_per_m += s * p.k_eq_n_per_m;
                    vc += (s * p.c_eq_ci95_n_s_per_m).powi(2);
                    vm += (s * p.m_eq_ci95_kg).powi(2);
                    c.clamped |= p.clamped;
                    c.weight_below_grid = c.weight_below_grid.max(p.weight_below_grid);
                    c.weight_above_grid = c.weight_above_grid.max(p.weight_above_grid);
                }
                c.c_eq_ci95_n_s_per_m = vc.sqrt();
                c.m_eq_ci95_kg = vm.sqrt();
                c
            })
            .collect()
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
    /// What is built.
    #[serde(flatten)]
    pub hardware: Hardware,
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
    /// Candidates left out because their prediction put more than
    /// [`crate::calibration::ABOVE_GRID_LIMIT`] of its weight above the calibrated amplitudes
    /// (under `GridPolicy::Refuse`; 0 under `Extrapolate`).
    pub left_outside_grid: usize,
    /// The chosen design's prediction lies above the grid, taken under
    /// `GridPolicy::Extrapolate`.
    pub extrapolated: bool,
    /// The scene's own device, for comparison.
    pub baseline: Candidate,
    /// The calibrations it was searched with (the first is the scene's own particles): what
    /// [`Design::confirm`] holds the DEM against.
    #[serde(skip)]
    pub species: Vec<Calibration>,
}

/// A design search about to run: [`Design::for_target`].
#[derive(Debug, Clone)]
pub struct DesignSearch<'a> {
    target_gamma_u: f64,
    species: &'a [Calibration],
    spectrum: Option<GroundSpectrum>,
    space: Space,
    policy: GridPolicy,
}

impl Design {
    /// The search for the least added mass that brings the stationary γ_U to
    /// `target_gamma_u` (0 < G < 1), over [`Space::default`], under the scene's own stationary
    /// spectrum unless given, refusing predictions above the calibrated amplitudes unless told
    /// to extrapolate: `Design::for_target(0.9).species(&[cal]).search(&scene)`.
    pub fn for_target(target_gamma_u: f64) -> DesignSearch<'static> {
        DesignSearch {
            target_gamma_u,
            species: &[],
            spectrum: None,
            space: Space::default(),
            policy: GridPolicy::Refuse,
        }
    }

    /// The confirming coupled DEM runs of this design on `scene` (the scene it was searched
    /// on: the design's hardware is set on it), [`DesignConfirm::seeds`] of them.
    pub fn confirm<'a>(&'a self, scene: &'a pidlab_scene::Scene) -> DesignConfirm<'a> {
        DesignConfirm {
            design: self,
            scene,
            seeds: 3,
            observers: Observers::default(),
        }
    }

    /// `scene` carrying this design's hardware (typed changes, validated again).
    pub fn scene_of(&self, scene: &pidlab_scene::Scene) -> Result<pidlab_scene::Scene, Error> {
        Ok(scene.with(&design_changes(&self.chosen, &self.species))?)
    }
}

impl<'a> DesignSearch<'a> {
    /// The shot sizes' calibrations (the first is the scene's own particles; each must
    /// describe the scene's device).
    pub fn species<'b>(self, species: &'b [Calibration]) -> DesignSearch<'b> {
        DesignSearch {
            target_gamma_u: self.target_gamma_u,
            species,
            spectrum: self.spectrum,
            space: self.space,
            policy: self.policy,
        }
    }

    /// The ground motion's stationary spectrum (default: the scene's white noise or
    /// Kanai–Tajimi).
    pub fn spectrum(mut self, spectrum: GroundSpectrum) -> Self {
        self.spectrum = Some(spectrum);
        self
    }

    /// What the search varies.
    pub fn space(mut self, space: Space) -> Self {
        self.space = space;
        self
    }

    /// Takes predictions above the calibrated amplitudes, the top row held, marked.
    pub fn extrapolate(mut self) -> Self {
        self.policy = GridPolicy::Extrapolate;
        self
    }

    /// Searches ([`search`]).
    pub fn search(self, scene: &pidlab_scene::Scene) -> Result<Design, Error> {
        if !(self.target_gamma_u > 0.0 && self.target_gamma_u < 1.0) {
            return Err(Error::OutOfRange {
                key: "target_gamma_u",
                value: self.target_gamma_u.to_string(),
                allowed: "0 < G < 1".into(),
            });
        }
        let spectrum = match self.spectrum {
            Some(s) => s,
            None => scene
                .stationary_spectrum()
                .ok_or_else(|| Error::NotStationary {
                    file: scene.path().to_string(),
                })?,
        };
        search(
            scene,
            self.species,
            &spectrum,
            self.target_gamma_u,
            &self.space,
            self.policy,
        )
    }
}

/// A design's confirmation about to run: [`Design::confirm`].
pub struct DesignConfirm<'a> {
    design: &'a Design,
    scene: &'a pidlab_scene::Scene,
    seeds: u64,
    observers: Observers<'a>,
}

impl<'a> Observed<'a> for DesignConfirm<'a> {
    fn observers(&mut self) -> &mut Observers<'a> {
        &mut self.observers
    }
}

impl<'a> DesignConfirm<'a> {
    /// Seeds (packings and, for a synthetic motion, its realisations): the scene's and the
    /// ones after it. Default 3.
    pub fn seeds(mut self, seeds: u64) -> Self {
        self.seeds = seeds;
        self
    }

    /// Runs them ([`confirm`]).
    pub fn run(self) -> Result<Confirmation, Error> {
        let d = self.design;
        let variant = d.scene_of(self.scene)?;
        let seeds = pidlab_scene::ensemble_seeds(self.scene.file().seed, self.seeds);
        let watch = self.observers.watch();
        confirm(variant.loaded(), &d.species, &d.chosen, &seeds, &watch)
    }
}

/// A design as it is filed ([`Design::report`]): the search, the scene that carries it (its
/// keys, and its text for design.toml), how one record's γ_U scatters about the stationary
/// prediction, and the confirming coupled DEM runs, or why the DEM could not make them.
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    /// The scene's name.
    pub scene: String,
    /// The hash of the scene's text.
    pub scene_hash: String,
    /// The search.
    #[serde(flatten)]
    pub design: Design,
    /// The scene keys the design sets (`damper.flywheel_mass_kg = …`).
    pub scene_keys: Vec<String>,
    /// The spread of one record's γ_U (`None` for a recorded or harmonic motion, or 0 records).
    pub record_scatter: Option<RecordScatter>,
    /// The confirmation (`None` when not asked for, or when the DEM stopped).
    pub confirmed: Option<Confirmed>,
    /// Why the DEM stopped on a confirming run (its overlap guard, say): the design lies
    /// outside what the DEM can confirm.
    pub confirm_error: Option<String>,
    /// Wall time. s.
    pub wall_time_s: f64,
    /// The scene carrying the design, as TOML (design.toml).
    #[serde(skip)]
    pub scene_toml: String,
}

impl DesignReport {
    /// Writes design.toml (the scene with the design) and design.json (this) into `dir`.
    pub fn write(&self, dir: &std::path::Path) -> Result<(), Error> {
        write_design(dir, &self.scene_toml, self)
    }
}

/// Writes a design's scene (design.toml) and report (design.json) into `dir`, created if
/// missing.
pub fn write_design(
    dir: &std::path::Path,
    scene_toml: &str,
    report: &impl Serialize,
) -> Result<(), Error> {
    let io = crate::calibration::io_at;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let toml = dir.join("design.toml");
    std::fs::write(&toml, scene_toml).map_err(io(&toml))?;
    let json = dir.join("design.json");
    let text = serde_json::to_string_pretty(report).expect("a design report serialises");
    std::fs::write(&json, text).map_err(io(&json))
}

/// A design's report about to be made: [`Design::report`].
pub struct DesignStudy<'a> {
    design: &'a Design,
    scene: &'a pidlab_scene::Scene,
    scatter_records: usize,
    confirm_seeds: Option<u64>,
    observers: Observers<'a>,
}

impl<'a> Observed<'a> for DesignStudy<'a> {
    fn observers(&mut self) -> &mut Observers<'a> {
        &mut self.observers
    }
}

impl Design {
    /// The report of this design on `scene` (the scene it was searched on): by default the
    /// scatter over 200 records and a confirmation on 3 seeds.
    pub fn report<'a>(&'a self, scene: &'a pidlab_scene::Scene) -> DesignStudy<'a> {
        DesignStudy {
            design: self,
            scene,
            scatter_records: 200,
            confirm_seeds: Some(3),
            observers: Observers::default(),
        }
    }
}

impl<'a> DesignStudy<'a> {
    /// Realisations of the scene's synthetic motion for [`RecordScatter`] (0: none).
    pub fn scatter_records(mut self, records: usize) -> Self {
        self.scatter_records = records;
        self
    }

    /// Confirming coupled DEM runs on this many seeds ([`Design::confirm`]); `None`: none.
    pub fn confirm_seeds(mut self, seeds: Option<u64>) -> Self {
        self.confirm_seeds = seeds;
        self
    }

    /// Makes the report.
    pub fn run(self) -> Result<DesignReport, Error> {
        let t0 = std::time::Instant::now();
        let d = self.design;
        let loaded = self.scene.loaded();
        let changes = design_changes(&d.chosen, &d.species);
        let variant = loaded.with_changes(&changes)?;
        let record_scatter = record_scatter(&variant, &d.species, &d.chosen, self.scatter_records)?;
        let (confirmed, confirm_error) = match self.confirm_seeds {
            None => (None, None),
            Some(seeds) => {
                let mut c = d.confirm(self.scene).seeds(seeds);
                c.observers = self.observers;
                match c.run()? {
                    Confirmation::Confirmed(c) => (Some(c), None),
                    Confirmation::BeyondTheDem { reason } => (None, Some(reason)),
                }
            }
        };
        Ok(DesignReport {
            scene: loaded.scene.name.clone(),
            scene_hash: loaded.hash(),
            design: d.clone(),
            scene_keys: changes.iter().flat_map(|c| c.labels()).collect(),
            record_scatter,
            confirmed,
            confirm_error,
            wall_time_s: t0.elapsed().as_secs_f64(),
            scene_toml: variant.text,
        })
    }
}

/// The flywheel inertance of the scene's damper with another flywheel mass. kg.
fn inertance_with(scene: &pidlab_scene::SceneFile, flywheel_mass_kg: f64) -> f64 {
    let mut s = scene.clone();
    s.damper.flywheel_mass_kg = flywheel_mass_kg;
    pidlab_model::device::inertance_kg(s.flywheel_inertia_kg_m2(), s.damper.screw_lead_m)
}

/// The physical part of a candidate design: what a designer builds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hardware {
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
}

/// What the design varies, from the scene's device and the species' calibrations.
pub struct HardwareSpace<'a> {
    scene: &'a pidlab_scene::SceneFile,
    species: &'a [Calibration],
    /// The calibrated structure and PIDs of the first species.
    pub base: Pid,
    /// The scene's flywheel mass. kg.
    pub flywheel_mass_kg: f64,
}

impl<'a> HardwareSpace<'a> {
    /// The scene's device with the species' calibrations (the first is the scene's own
    /// particles), each checked to describe the scene's device, material, cavity and structure
    /// ([`crate::compatible::require`]); refused when the scene gives the flywheel's inertia
    /// instead of its mass.
    pub fn served(
        scene: &'a pidlab_scene::Scene,
        species: &'a [Calibration],
    ) -> Result<Self, Error> {
        for cal in species {
            crate::compatible::require(cal, scene, crate::compatible::Aspects::SPECIES)?;
        }
        Self::of(scene.file(), species)
    }

    /// [`HardwareSpace::served`] without the device check, for a scene already served (a
    /// design's own variant, whose flywheel and particles are the design's).
    pub(crate) fn of(
        scene: &'a pidlab_scene::SceneFile,
        species: &'a [Calibration],
    ) -> Result<Self, Error> {
        let first = species.first().ok_or(Error::NoneGiven {
            needs: "a design",
            of: "calibration",
        })?;
        if scene.damper.flywheel_inertia_kg_m2.is_some() {
            return Err(Error::InertiaGiven);
        }
        Ok(Self {
            scene,
            species,
            base: pid_of(first)?,
            flywheel_mass_kg: scene.damper.flywheel_mass_kg,
        })
    }

    /// The hardware and the linear SDOF-PID less the particles of one candidate.
    pub fn at(&self, fly: f64, ks: f64, counts: &[u32]) -> (Hardware, Pid) {
        let mass_of = |cal: &Calibration| {
            pidlab_model::device::sphere_mass_kg(
                cal.meta.device.particle_radius_m,
                cal.meta.device.particle_density_kg_per_m3,
            )
        };
        let inertance = inertance_with(self.scene, fly);
        let particle_mass: f64 = self
            .species
            .iter()
            .zip(counts)
            .map(|(c, &k)| f64::from(k) * mass_of(c))
            .sum();
        (
            Hardware {
                flywheel_mass_kg: fly,
                series_stiffness_n_per_m: ks,
                counts: counts.to_vec(),
                particle_mass_kg: particle_mass,
                added_mass_kg: f64::from(self.base.count) * (fly + particle_mass),
                inertance_kg: inertance,
            },
            Pid {
                structure: self.base.structure,
                count: self.base.count,
                inertance_kg: inertance,
                series_stiffness_n_per_m: ks,
            },
        )
    }

    /// The scene's own particle counts (its particles are the first species).
    pub fn own_counts(&self) -> Vec<u32> {
        self.species
            .iter()
            .enumerate()
            .map(|(k, c)| if k == 0 { c.meta.device.particles } else { 0 })
            .collect()
    }

    /// Every combination of the space's count multiples over the species.
    pub fn combos(&self, space: &Space) -> Vec<Vec<u32>> {
        let mut combos: Vec<Vec<u32>> = vec![vec![]];
        for cal in self.species {
            let mut next = Vec::new();
            for c in &combos {
                for &m in &space.counts {
                    let mut v = c.clone();
                    v.push((m * f64::from(cal.meta.device.particles)).round() as u32);
                    next.push(v);
                }
            }
            combos = next;
        }
        combos
    }
}

/// Searches `space` for the design with the least added mass that reaches `target_gamma_u`
/// under `spectrum`. `species` are the shot sizes' calibrations (the first is the scene's own
/// particles); all must be of the scene's device, material, cavity and structure (refused
/// with [`Error::OtherDevice`] otherwise). Under `GridPolicy::Refuse` a candidate whose
/// prediction lies above the calibrated amplitudes is not a design (it is counted in
/// [`Design::left_outside_grid`]); when every candidate is, the search is refused with the
/// amplitude the grid would need.
pub fn search(
    scene: &pidlab_scene::Scene,
    species: &[Calibration],
    spectrum: &GroundSpectrum,
    target_gamma_u: f64,
    space: &Space,
    policy: GridPolicy,
) -> Result<Design, Error> {
    let hw = HardwareSpace::served(scene, species)?;
    let eval = |fly: f64, ks: f64, counts: &[u32]| -> Result<Candidate, Error> {
        let (hardware, pid) = hw.at(fly, ks, counts);
        let predicted = stochastic(&pid, &Mixture::of(species, counts), spectrum)?;
        Ok(Candidate {
            hardware,
            predicted,
        })
    };
    let (m0, ks0) = (hw.flywheel_mass_kg, hw.base.series_stiffness_n_per_m);
    let own = hw.own_counts();
    let baseline = eval(m0, ks0, &own)?;
    let combos = hw.combos(space);
    let mut best_feasible: Option<Candidate> = None;
    let mut best_any: Option<Candidate> = None;
    let (mut evaluated, mut left_outside_grid) = (0, 0);
    // The candidate that needs the least reach of the grid, for the refusal's message.
    let mut least_reach: Option<Candidate> = None;
    for &fm in &space.flywheel {
        for &km in &space.series_stiffness {
            for counts in &combos {
                let c = match eval(fm * m0, km * ks0, counts) {
                    Ok(c) => c,
                    // An unstable or non-converging candidate is not a design.
                    Err(_) => continue,
                };
                evaluated += 1;
                if policy == GridPolicy::Refuse && c.predicted.coefficients.above_grid() {
                    left_outside_grid += 1;
                    if least_reach
                        .as_ref()
                        .is_none_or(|b| c.predicted.sigma_xd_m < b.predicted.sigma_xd_m)
                    {
                        least_reach = Some(c);
                    }
                    continue;
                }
                let g = c.predicted.gamma_u;
                if g <= target_gamma_u
                    && best_feasible.as_ref().is_none_or(|b| {
                        (c.hardware.added_mass_kg, g)
                            < (b.hardware.added_mass_kg, b.predicted.gamma_u)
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
    let Some(chosen) = best_feasible.or(best_any) else {
        if let Some(c) = least_reach {
            // Every candidate was above the grid: refused with the least reach any needs.
            c.predicted.within_grid(
                &format!("every one of {evaluated} candidate designs"),
                &Mixture::of(species, &c.hardware.counts),
                GridPolicy::Refuse,
            )?;
        }
        return Err(Error::NoCandidate {
            evaluated,
            outside: left_outside_grid,
        });
    };
    Ok(Design {
        target_gamma_u,
        extrapolated: chosen.predicted.coefficients.above_grid(),
        chosen,
        reached,
        evaluated,
        left_outside_grid,
        baseline,
        species: species.to_vec(),
    })
}

/// The typed changes that make the scene carry a design ([`hardware_changes`]).
pub fn design_changes(c: &Candidate, species: &[Calibration]) -> Vec<Change> {
    hardware_changes(
        c.hardware.flywheel_mass_kg,
        c.hardware.series_stiffness_n_per_m,
        &c.hardware.counts,
        species,
    )
}

/// The scene changes of a flywheel mass (kg), a series stiffness (N/m) and the species'
/// counts: the first species is the scene's own particles; with more than one calibration the
/// design is the whole mixture, each further species with a count above zero becoming a
/// `particles.species` entry of its calibration's radius and density.
pub fn hardware_changes(
    flywheel_mass_kg: f64,
    series_stiffness_n_per_m: f64,
    counts: &[u32],
    species: &[Calibration],
) -> Vec<Change> {
    let added: Vec<Species> = species
        .iter()
        .zip(counts)
        .skip(1)
        .filter(|&(_, &k)| k > 0)
        .map(|(cal, &count)| Species {
            count,
            radius_m: cal.meta.device.particle_radius_m,
            density_kg_per_m3: cal.meta.device.particle_density_kg_per_m3,
        })
        .collect();
    let mut changes = vec![
        Change::FlywheelMassKg(flywheel_mass_kg),
        Change::SeriesStiffnessNPerM(series_stiffness_n_per_m),
        Change::ParticleCount(counts.first().copied().unwrap_or(0)),
    ];
    if species.len() > 1 {
        changes.push(Change::Species(added));
    }
    changes
}

/// The linear SDOF-PID of a design and its particles' mixture, from the calibrations.
fn linear_design<'a>(
    species: &'a [Calibration],
    chosen: &Candidate,
) -> Result<(Pid, Mixture<'a>), Error> {
    let first = species.first().ok_or(Error::NoneGiven {
        needs: "a design",
        of: "calibration",
    })?;
    let pid = Pid {
        structure: pid_of(first)?.structure,
        count: first.meta.device.count,
        inertance_kg: chosen.hardware.inertance_kg,
        series_stiffness_n_per_m: chosen.hardware.series_stiffness_n_per_m,
    };
    Ok((pid, Mixture::of(species, &chosen.hardware.counts)))
}

use pidlab_model::signal::rms;

/// One seed of a design's confirming run (its packing and, for a synthetic motion, its
/// record's realisation).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConfirmedSeed {
    /// The seed.
    pub seed: u64,
    /// u_rms of the DEM-coupled design. m.
    pub u_rms_dem_m: f64,
    /// u_rms of the uncontrolled structure under the same record. m.
    pub u_rms_uncontrolled_m: f64,
    /// γ_U measured by the DEM.
    pub gamma_u_dem: f64,
    /// γ_U of the calibrated model on the same record (time-domain linearisation).
    pub gamma_u_calibrated_on_record: f64,
    /// γ_U of the paper's model on the same record.
    pub gamma_u_paper_on_record: f64,
    /// Wall time of the DEM run. s.
    pub wall_time_s: f64,
}

/// The confirming coupled DEM runs of a design: per seed, and the means over the seeds with
/// their 95 % intervals (null for one seed). A record's γ_U scatters about the stationary one
/// that the design predicts: a lightly damped structure's RMS over a record of T seconds has a
/// relative sampling scatter of about (ξ ω T)^−1/2, so the stationary prediction is confirmed by
/// the mean over seeds, and the calibrated model by its γ_U on each seed's own record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Confirmed {
    /// Each seed's run.
    pub seeds: Vec<ConfirmedSeed>,
    /// γ_U of the DEM over the seeds.
    pub gamma_u_dem: Estimate,
    /// γ_U of the calibrated model on the seeds' records.
    pub gamma_u_calibrated_on_record: Estimate,
    /// γ_U of the paper's model on the seeds' records.
    pub gamma_u_paper_on_record: Estimate,
    /// The calibrated model's γ_U over the DEM's, per seed.
    pub calibrated_over_dem: Estimate,
    /// u_rms of the DEM, mean over the seeds. m.
    pub u_rms_dem_m: f64,
    /// u_rms of the uncontrolled structure, mean over the seeds' records. m.
    pub u_rms_uncontrolled_m: f64,
    /// Simulated time of each run. s.
    pub duration_s: f64,
    /// Wall time of all the DEM runs. s.
    pub wall_time_s: f64,
}

/// Runs the design (`design`: the scene with the design's keys) coupled in the DEM on each of
/// `seeds` (in parallel) and holds the calibrated model (`species`, mixed as `chosen.counts`) and
/// the paper's against it on each run's record. [`Confirmation::BeyondTheDem`]: the DEM
/// stopped (its overlap guard, say), so the design lies outside what the DEM can confirm;
/// `Err`: anything else.
pub fn confirm(
    design: &pidlab_scene::LoadedScene,
    species: &[Calibration],
    chosen: &Candidate,
    seeds: &[u64],
    watch: &dyn pidlab_validate::Watch,
) -> Result<Confirmation, Error> {
    use rayon::prelude::*;
    if seeds.is_empty() {
        return Err(Error::NoneGiven {
            needs: "a confirmation",
            of: "seed",
        });
    }
    let (pid, mixture) = linear_design(species, chosen)?;
    let runs: Vec<Result<(ConfirmedSeed, f64), String>> = seeds
        .par_iter()
        .map(
            |&seed| -> Result<Result<(ConfirmedSeed, f64), String>, Error> {
                let (variant, valid) = pidlab_scene::Scene::validated(
                    design.with_changes(&[pidlab_scene::Change::Seed(seed)])?,
                    &Default::default(),
                )?
                .into_parts();
                let t = std::time::Instant::now();
                let r = pidlab_validate::coupled::compare_watched(
                    &variant,
                    &valid,
                    pidlab_validate::coupled::Identified::No,
                    watch,
                );
                watch.tick();
                let (row, series) = match r {
                    Ok(r) => r,
                    Err(
                        e @ (pidlab_validate::runs::Error::Coupled { .. }
                        | pidlab_validate::runs::Error::Dem { .. }),
                    ) => return Ok(Err(format!("seed {seed}: {e}"))),
                    Err(e) => return Err(e.into()),
                };
                let wall_time_s = t.elapsed().as_secs_f64();
                let h = crate::linearise::calibrated_history(
                    &pid,
                    &mixture,
                    crate::linearise::Stroke::Gaussian,
                    series.dt_s,
                    &series.ag_m_per_s2,
                )?;
                let unc = row.u_rms_uncontrolled_m;
                Ok(Ok((
                    ConfirmedSeed {
                        seed,
                        u_rms_dem_m: row.u_rms_dem_m,
                        u_rms_uncontrolled_m: unc,
                        gamma_u_dem: row.u_rms_dem_m / unc,
                        gamma_u_calibrated_on_record: rms(&h.history.u_m) / unc,
                        gamma_u_paper_on_record: row.u_rms_linear_paper_m / unc,
                        wall_time_s,
                    },
                    row.duration_s,
                )))
            },
        )
        .collect::<Result<_, Error>>()?;
    let mut done = Vec::with_capacity(runs.len());
    let mut duration_s = f64::NAN;
    for r in runs {
        match r {
            Ok((s, d)) => {
                duration_s = d;
                done.push(s);
            }
            Err(reason) => return Ok(Confirmation::BeyondTheDem { reason }),
        }
    }
    let col = |f: fn(&ConfirmedSeed) -> f64| -> Vec<f64> { done.iter().map(f).collect() };
    let mean = |v: Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
    Ok(Confirmation::Confirmed(Confirmed {
        gamma_u_dem: mean_ci95(&col(|s| s.gamma_u_dem)),
        gamma_u_calibrated_on_record: mean_ci95(&col(|s| s.gamma_u_calibrated_on_record)),
        gamma_u_paper_on_record: mean_ci95(&col(|s| s.gamma_u_paper_on_record)),
        calibrated_over_dem: mean_ci95(&col(|s| s.gamma_u_calibrated_on_record / s.gamma_u_dem)),
        u_rms_dem_m: mean(col(|s| s.u_rms_dem_m)),
        u_rms_uncontrolled_m: mean(col(|s| s.u_rms_uncontrolled_m)),
        duration_s,
        wall_time_s: col(|s| s.wall_time_s).iter().sum(),
        seeds: done,
    }))
}

/// What the confirming runs found.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Confirmation {
    /// Every seed ran.
    Confirmed(Confirmed),
    /// The DEM stopped on a seed (its overlap guard, say): the design lies outside what the
    /// DEM can confirm.
    BeyondTheDem {
        /// Which seed, and the DEM's error.
        reason: String,
    },
}

/// How γ_U of one record scatters about the stationary prediction: the calibrated model (time-
/// domain equivalent linearisation) and the uncontrolled structure on many realisations of the
/// scene's synthetic motion, each as long as the scene's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordScatter {
    /// Realisations (the scene's seed and the N − 1 after it).
    pub records: usize,
    /// Length of each. s.
    pub duration_s: f64,
    /// Mean γ_U over the records.
    pub mean: f64,
    /// Standard deviation of γ_U over the records.
    pub std: f64,
    /// 5th, 50th and 95th percentiles of γ_U (linear interpolation between order statistics).
    pub percentiles_5_50_95: [f64; 3],
    /// Share of the records on which γ_U exceeds 1 (the device does worse than none).
    pub fraction_above_one: f64,
}

/// [`RecordScatter`] of the design `chosen` on `records` realisations of `design`'s synthetic
/// motion (white noise or Kanai–Tajimi; `Ok(None)` for a recorded or harmonic motion, which has
/// one realisation). Each realisation is the scene's with `seed` = its seed + k.
pub fn record_scatter(
    design: &pidlab_scene::LoadedScene,
    species: &[Calibration],
    chosen: &Candidate,
    records: usize,
) -> Result<Option<RecordScatter>, Error> {
    use pidlab_model::history::{Control, LinearModel};
    use pidlab_scene::schema::ExcitationKind;
    use rayon::prelude::*;
    let kind = design.scene.excitation.as_ref().map(|e| e.kind);
    let synthetic = matches!(
        kind,
        Some(ExcitationKind::WhiteNoise | ExcitationKind::KanaiTajimi)
    );
    if !synthetic || records < 2 {
        return Ok(None);
    }
    let (pid, mixture) = linear_design(species, chosen)?;
    let uncontrolled = LinearModel::new(&pid.structure, &Control::None)?;
    let out: Vec<(f64, f64)> = pidlab_scene::ensemble_seeds(design.scene.seed, records as u64)
        .into_par_iter()
        .map(|seed| -> Result<(f64, f64), Error> {
            let v = design
                .with_changes(&[pidlab_scene::Change::Seed(seed)])?
                .validate()?;
            let rec = v.record.ok_or_else(|| Error::NoMotion {
                file: design.file.clone(),
            })?;
            let h = crate::linearise::calibrated_history(
                &pid,
                &mixture,
                crate::linearise::Stroke::Gaussian,
                rec.dt_s,
                &rec.values_m_per_s2,
            )?;
            let u0 = uncontrolled.simulate(rec.dt_s, &rec.values_m_per_s2)?;
            let u0 = u0.u_m();
            Ok((
                rms(&h.history.u_m) / rms(u0),
                rec.dt_s * rec.values_m_per_s2.len() as f64,
            ))
        })
        .collect::<Result<_, Error>>()?;
    let mut g: Vec<f64> = out.iter().map(|r| r.0).collect();
    let n = g.len() as f64;
    let mean = g.iter().sum::<f64>() / n;
    let std = (g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    g.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        let x = p * (n - 1.0);
        let (i, f) = (x.floor() as usize, x - x.floor());
        g[i] + f * (g[(i + 1).min(g.len() - 1)] - g[i])
    };
    Ok(Some(RecordScatter {
        records,
        duration_s: out[0].1,
        mean,
        std,
        percentiles_5_50_95: [pct(0.05), pct(0.5), pct(0.95)],
        fraction_above_one: g.iter().filter(|&&x| x > 1.0).count() as f64 / n,
    }))
}
