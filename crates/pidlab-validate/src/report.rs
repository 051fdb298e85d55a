//! `pidlab validate` as a library call: V1, V2, V3 on a scene's damper, V4 when the scene is
//! coupled, the analytical references and the verdicts, in one [`Report`] whose JSON is
//! `report.json`.

use crate::coupled::{self, CoupledRow, CoupledSeries, Identified};
use crate::identify::Estimate;
use crate::references::{self, References, Verdict};
use crate::runs::{self, CoefficientRow, Error, ForceLoop, Inertance, RollingFriction};
use pidlab_dem::contact::ContactLaw;
use pidlab_scene::{LoadedScene, ValidScene};
use serde::Serialize;

/// V1 passes when the identified inertance is within this relative error of (2π/P)² J_s (the
/// empty cavity is a linear system the DEM integrates to round-off; 1e-6 leaves room for the
/// identification's own least squares over a finite record).
pub const INERTANCE_TOLERANCE: f64 = 1e-6;

/// The drive grid of V3.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Drive frequencies, ascending, distinct. Hz.
    pub frequencies_hz: Vec<f64>,
    /// Drive amplitudes x_d, ascending, distinct. m.
    pub amplitudes_m: Vec<f64>,
    /// Steady cycles identified per run (each run adds a ramp cycle and a discarded one first).
    pub cycles: usize,
}

impl Grid {
    /// A grid from values in any order: sorted and deduplicated (the rows of the report are
    /// then amplitude-major, frequency-minor, both ascending). Refuses fewer than two
    /// frequencies, no amplitude, values ≤ 0 and fewer than 2 steady cycles (one has no interval).
    pub fn new(
        mut frequencies_hz: Vec<f64>,
        mut amplitudes_m: Vec<f64>,
        cycles: usize,
    ) -> Result<Self, Error> {
        let bad = |v: &[f64]| v.iter().any(|x| !(x.is_finite() && *x > 0.0));
        frequencies_hz.sort_by(f64::total_cmp);
        frequencies_hz.dedup();
        amplitudes_m.sort_by(f64::total_cmp);
        amplitudes_m.dedup();
        if frequencies_hz.len() < 2 || bad(&frequencies_hz) {
            return Err(Error::Config(format!(
                "--frequencies-hz = {frequencies_hz:?}: allowed at least two distinct \
                 frequencies > 0"
            )));
        }
        if amplitudes_m.is_empty() || bad(&amplitudes_m) {
            return Err(Error::Config(format!(
                "--amplitudes-m = {amplitudes_m:?}: allowed one or more amplitudes > 0"
            )));
        }
        if cycles < crate::identify::MIN_CYCLES {
            return Err(Error::Config(format!(
                "--cycles = {cycles}: allowed >= {} steady cycles (one cycle has no interval; each \
                 run adds a ramp cycle and a discarded one)",
                crate::identify::MIN_CYCLES
            )));
        }
        Ok(Self {
            frequencies_hz,
            amplitudes_m,
            cycles,
        })
    }

    /// Runs in the grid.
    pub fn len(&self) -> usize {
        self.frequencies_hz.len() * self.amplitudes_m.len()
    }

    /// Never: a grid has at least two points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Everything `pidlab validate` found (report.json).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Scene name.
    pub scene: String,
    /// Scene file.
    pub scene_file: String,
    /// Hash of the scene text.
    pub scene_hash: String,
    /// Seed.
    pub seed: u64,
    /// Time step of the runs. s.
    pub dt_s: f64,
    /// The contact law.
    pub contact_law: ContactLaw,
    /// Young's modulus of the particles. Pa.
    pub youngs_modulus_pa: f64,
    /// V1.
    pub inertance: Inertance,
    /// V1 within [`INERTANCE_TOLERANCE`].
    pub inertance_pass: bool,
    /// The tolerance V1 was judged by.
    pub inertance_tolerance: f64,
    /// V1 coupled: the empty cavity's PID force-driven between a structure and the ground,
    /// against the exact linear solution.
    pub inertance_coupled: runs::CoupledInertance,
    /// V1 coupled within [`runs::COUPLED_TOLERANCE`] (u and x_d) and its identified m_in within
    /// [`INERTANCE_TOLERANCE`].
    pub inertance_coupled_pass: bool,
    /// V2.
    pub rolling_friction: RollingFriction,
    /// V3 rows, amplitude-major, frequency-minor, ascending.
    pub coefficients: Vec<CoefficientRow>,
    /// The analytical forms at the first frequency.
    pub references: References,
    /// Each form against the first row, with the agreement range.
    pub verdicts: Vec<Verdict>,
    /// The range DEM/form must lie in to agree.
    pub agreement_range: (f64, f64),
    /// V4 (coupled scenes only), with the V3 coefficients nearest the structure frequency.
    pub coupled: Vec<CoupledRow>,
    /// The V3 grid over an ensemble of seeds (packings), when asked: the run-to-run scatter.
    pub ensemble: Vec<EnsembleRow>,
    /// Wall time. s.
    pub wall_time_s: f64,
}

/// One grid point over an ensemble of seeds: each coefficient's mean over the seeds with the
/// 95 % Student-t half-width of that mean (the packings' scatter, not the cycles').
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnsembleRow {
    /// Drive frequency. Hz.
    pub frequency_hz: f64,
    /// Drive amplitude. m.
    pub amplitude_m: f64,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// c_eq over the seeds. N s/m.
    pub c_eq_n_s_per_m: Estimate,
    /// m_eq over the seeds. kg.
    pub m_eq_kg: Estimate,
    /// k_eq over the seeds. N/m.
    pub k_eq_n_per_m: Estimate,
    /// Energy per cycle over the seeds. J.
    pub energy_per_cycle_j: Estimate,
    /// Largest |c_eq of a seed − mean| over the mean's cycle interval half-width of that seed:
    /// above ~2, packings scatter more than cycles do.
    pub scatter_over_cycle_interval: f64,
}

/// The V3 grid for `seeds` (each its own packing and bed), then per point the mean over the
/// seeds and its interval. `rows_of` runs the grid for one seed's configuration.
pub fn ensemble(
    base: &pidlab_dem::SimConfig,
    settle_s: f64,
    grid: &Grid,
    seeds: &[u64],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<EnsembleRow>, Error> {
    use crate::identify::mean_ci95;
    let mut per_seed = Vec::new();
    for &seed in seeds {
        let mut cfg = base.clone();
        cfg.seed = seed;
        let (rows, _) = runs::coefficients(
            &cfg,
            settle_s,
            &grid.frequencies_hz,
            &grid.amplitudes_m,
            grid.cycles,
            progress,
        )?;
        per_seed.push(rows);
    }
    let n_points = per_seed.first().map_or(0, Vec::len);
    let mut out = Vec::with_capacity(n_points);
    for p in 0..n_points {
        let col = |f: &dyn Fn(&CoefficientRow) -> f64| -> Vec<f64> {
            per_seed.iter().map(|rows| f(&rows[p])).collect()
        };
        let c = mean_ci95(&col(&|w| w.c_eq_n_s_per_m));
        let ci = col(&|w| w.c_eq_ci95_n_s_per_m);
        let scatter = per_seed
            .iter()
            .zip(&ci)
            .map(|(rows, h)| (rows[p].c_eq_n_s_per_m - c.value).abs() / h.max(f64::MIN_POSITIVE))
            .fold(0.0_f64, f64::max);
        out.push(EnsembleRow {
            frequency_hz: per_seed[0][p].frequency_hz,
            amplitude_m: per_seed[0][p].amplitude_m,
            seeds: seeds.to_vec(),
            c_eq_n_s_per_m: c,
            m_eq_kg: mean_ci95(&col(&|w| w.m_eq_kg)),
            k_eq_n_per_m: mean_ci95(&col(&|w| w.k_eq_n_per_m)),
            energy_per_cycle_j: mean_ci95(&col(&|w| w.energy_per_cycle_j)),
            scatter_over_cycle_interval: scatter,
        });
    }
    Ok(out)
}

/// What a validation produced besides the report: the loops and the V4 time histories.
#[derive(Debug, Clone)]
pub struct Extras {
    /// The last steady cycle of every V3 run.
    pub loops: Vec<ForceLoop>,
    /// The V4 time histories (one per coupled row).
    pub coupled_series: Vec<CoupledSeries>,
}

/// V1–V4 on a scene (V3 in parallel; `progress` is called once per finished run, V1+V2
/// counting as one).
pub fn validate(
    loaded: &LoadedScene,
    valid: &ValidScene,
    grid: &Grid,
    progress: &(dyn Fn() + Sync),
) -> Result<(Report, Extras), Error> {
    let t0 = std::time::Instant::now();
    let (rows, loops) = runs::coefficients(
        &valid.sim,
        valid.settle_s,
        &grid.frequencies_hz,
        &grid.amplitudes_m,
        grid.cycles,
        progress,
    )?;
    validate_given(loaded, valid, grid, rows, loops, t0, progress)
}

/// [`validate`] with the V3 rows and loops already computed (a sharded grid, `pidlab_sweep`):
/// V1, V2, V4, the references and the verdicts. `t0` starts the wall time.
pub fn validate_given(
    loaded: &LoadedScene,
    valid: &ValidScene,
    grid: &Grid,
    rows: Vec<CoefficientRow>,
    loops: Vec<ForceLoop>,
    t0: std::time::Instant,
    progress: &(dyn Fn() + Sync),
) -> Result<(Report, Extras), Error> {
    let scene = &loaded.scene;
    let v1 = runs::inertance(&valid.sim, grid.amplitudes_m[0])?;
    let v1c = runs::inertance_coupled(&valid.sim)?;
    let v2 = runs::rolling_friction(&valid.sim, 0.0002, 3.0)?;
    progress();
    let mut coupled = Vec::new();
    let mut coupled_series = Vec::new();
    if let (Some(st), Some(_), pidlab_dem::Drive::Coupled { .. }) =
        (&scene.structure, &scene.excitation, &valid.sim.drive)
    {
        // The V3 coefficients at the frequency nearest the structure's, first amplitude.
        let f_s = st.frequency_hz();
        let best = rows
            .iter()
            .filter(|w| w.amplitude_m == grid.amplitudes_m[0])
            .min_by(|x, y| {
                (x.frequency_hz - f_s)
                    .abs()
                    .total_cmp(&(y.frequency_hz - f_s).abs())
            });
        let given = best.map_or(Identified::No, |w| {
            Identified::Given(w.m_eq_kg, w.c_eq_n_s_per_m, w.k_eq_n_per_m)
        });
        let (row, series) = coupled::compare(loaded, valid, given)?;
        coupled.push(row);
        coupled_series.push(series);
    }
    let references = references::at(scene, grid.frequencies_hz[0])?;
    let verdicts = rows
        .first()
        .map(|first| references::verdicts(&references, first))
        .unwrap_or_default();
    let report = Report {
        scene: scene.name.clone(),
        scene_file: loaded.file.clone(),
        scene_hash: loaded.hash(),
        seed: scene.seed,
        dt_s: valid.derived.dt_s,
        contact_law: valid.sim.contact,
        youngs_modulus_pa: scene.particles.youngs_modulus_pa,
        inertance_pass: v1.relative_error < INERTANCE_TOLERANCE,
        inertance_tolerance: INERTANCE_TOLERANCE,
        inertance: v1,
        inertance_coupled_pass: v1c.u_error < runs::COUPLED_TOLERANCE
            && v1c.xd_error < runs::COUPLED_TOLERANCE
            && v1c.relative_error < INERTANCE_TOLERANCE,
        inertance_coupled: v1c,
        rolling_friction: v2,
        coefficients: rows,
        references,
        verdicts,
        agreement_range: references::AGREEMENT,
        coupled,
        ensemble: Vec::new(),
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((
        report,
        Extras {
            loops,
            coupled_series,
        },
    ))
}
