//! `pidlab validate SCENE` and `pidlab compare SCENE`: arguments, progress, report.md, SVG
//! plots and tables. V1–V4, the references and the verdicts are `pidlab_validate`.

use crate::args::finite;
use crate::output::{print_json, sig};
use anyhow::{Context, Result};
use clap::Args;
use pidlab_scene::LoadedScene;
use pidlab_validate::coupled::{self, CoupledRow, Excitation, Identified, TransferPoint};
use pidlab_validate::report::{self, Grid};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Arguments of `pidlab validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The scene whose damper (cavity, particles, contact law) is validated.
    scene: PathBuf,
    /// Write report.md, report.json and SVG plots into this directory.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Print report.json on stdout.
    #[arg(long)]
    json: bool,
    /// Drive frequencies of the V3 grid, Hz (at least two; sorted before use).
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 2.0, 3.0, 4.0], value_parser = finite)]
    frequencies_hz: Vec<f64>,
    /// Drive amplitudes x_d of the V3 grid, m (θ = 2π x_d/P: with P = 10 mm the defaults turn
    /// the flywheel by 0.13, 0.25 and 0.5 rad).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0002, 0.0004, 0.0008], value_parser = finite)]
    amplitudes_m: Vec<f64>,
    /// Steady cycles identified per run, exactly (each run adds a ramp cycle and a discarded
    /// one before them); at least 2, since one cycle has no interval.
    #[arg(long, default_value_t = 3)]
    cycles: usize,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Keep the V3 runs in DIR (DIR/points/ID.json, one settled bed in DIR/beds): finished
    /// points are not run again, so an interrupted validation resumes, and shards of a job
    /// array share the work (docs/sweeps.md).
    #[arg(long, value_name = "DIR")]
    tasks: Option<PathBuf>,
    /// With --tasks: run only shard i of n (0-based) of the V3 grid; the run that finds every
    /// point done writes the report.
    #[arg(long, value_name = "i/n", requires = "tasks")]
    shard: Option<String>,
    /// V3 runs at once (default: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Also run the V3 grid over N seeds (the scene's seed and the N − 1 after it, each its own packing and
    /// bed) and report each coefficient's mean over the seeds with its interval (N ≥ 2).
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Leave out the systematic-error budget (the coefficients at dt/2, at E = 1e8, 1e9 and
    /// 1e10 Pa, and at the restitution and friction ± 0.1, at the grid's middle and largest
    /// amplitudes: up to 32 more runs, the stiffest the longest).
    #[arg(long)]
    no_budget: bool,
}

/// Runs this shard's points of the V3 grid in the task directory `dir` (resumable, shardable)
/// and returns every row and loop once the grid is complete, or `None` after saying on stderr
/// how far the grid is (`what` names the points, `then` what the completing run writes).
#[allow(clippy::too_many_arguments)]
pub fn tasks_v3(
    dir: &Path,
    shard: Option<&str>,
    jobs: usize,
    loaded: &LoadedScene,
    valid: &pidlab_scene::ValidScene,
    grid: &Grid,
    bar: &crate::output::Progress,
    what: &str,
    then: &str,
) -> Result<
    Option<(
        Vec<pidlab_validate::runs::CoefficientRow>,
        Vec<pidlab_validate::runs::ForceLoop>,
    )>,
> {
    let (selection, jobs) = crate::args::shard_and_jobs(shard, jobs)?;
    match pidlab_sweep::grid::v3(dir, loaded, valid, grid, &selection, jobs, &|| bar.inc())
        .map_err(|e| anyhow::anyhow!("{e}"))?
    {
        pidlab_sweep::grid::V3::Partial { done, total } => {
            bar.finish();
            eprintln!(
                "{}: {done} of {total} {what} done in {}; {then}",
                loaded.file,
                dir.display(),
            );
            Ok(None)
        }
        pidlab_sweep::grid::V3::Complete(rows, loops) => Ok(Some((rows, loops))),
    }
}

/// Reads and validates a scene as `pidlab run` does (no `--force` here).
fn load(scene: &Path, sets: &[String]) -> Result<(LoadedScene, pidlab_scene::ValidScene)> {
    crate::run_cmd::load(scene, sets, false)
}

pub fn run(a: ValidateArgs) -> Result<()> {
    let grid = Grid::new(a.frequencies_hz.clone(), a.amplitudes_m.clone(), a.cycles)
        .map_err(crate::args::flag_error)?;
    let (loaded, valid) = load(&a.scene, &a.sets)?;
    pidlab_run::OutputPaths::new()
        .input("scene", &a.scene)
        .folder("--report", a.report.as_deref())
        .folder("--tasks", a.tasks.as_deref())
        .check()?;
    let seeds = match a.seeds {
        None => None,
        Some(n) if n >= 2 => Some(pidlab_scene::ensemble_seeds(valid.sim.seed, n)),
        Some(n) => {
            anyhow::bail!("--seeds = {n} is out of range: allowed >= 2 (one seed has no scatter)")
        }
    };
    let budget_runs = if a.no_budget {
        0
    } else {
        report::budget_runs(&valid.sim, &grid)
    };
    let ensemble_runs = seeds.as_ref().map_or(0, |s| s.len() * grid.len());
    if crate::output::dry_run_stops(format_args!(
        "make {} DEM runs ({} V3 grid points and V1/V2, {ensemble_runs} over seeds, {budget_runs} \
         for the error budget){}",
        grid.len() + 1 + ensemble_runs + budget_runs,
        grid.len(),
        a.report.as_ref().map_or(String::new(), |d| format!(
            " and write the report into {}",
            d.display()
        ))
    )) {
        return Ok(());
    }
    let bar = crate::output::Progress::new(grid.len() as u64 + 1, "validation runs");
    let (report, extras) = match &a.tasks {
        None => report::validate(&loaded, &valid, &grid, &|| bar.inc()).context("validation")?,
        Some(dir) => {
            let t0 = std::time::Instant::now();
            let then = format!(
                "the run that finds them all (pidlab validate {} --tasks {}) writes the report",
                a.scene.display(),
                dir.display()
            );
            let shard = a.shard.as_deref();
            match tasks_v3(
                dir,
                shard,
                a.jobs,
                &loaded,
                &valid,
                &grid,
                &bar,
                "V3 points",
                &then,
            )? {
                None => return Ok(()),
                Some((rows, loops)) => {
                    report::validate_given(&loaded, &valid, &grid, rows, loops, t0, &|| bar.inc())
                        .context("validation")?
                }
            }
        }
    };
    bar.finish();
    let mut report = report;
    if let Some(seeds) = &seeds {
        let bar = crate::output::Progress::new(ensemble_runs as u64, "ensemble runs over seeds");
        report.ensemble = report::ensemble(&valid.sim, valid.settle_s, &grid, seeds, &|| bar.inc())
            .context("the ensemble over seeds")?;
        bar.finish();
    }
    if !a.no_budget {
        let bar = crate::output::Progress::new(budget_runs as u64, "error-budget runs");
        report.budget = Some(
            report::budget(&valid.sim, valid.settle_s, &grid, &|| bar.inc()).context(
                "the error budget (dt/2; E = 1e8, 1e9, 1e10 Pa; restitution and friction ± 0.1)",
            )?,
        );
        bar.finish();
    }
    if let Some(dir) = &a.report {
        let figures = pidlab_validate::render::write(dir, &report, &extras)
            .with_context(|| format!("--report {}", dir.display()))?;
        eprintln!(
            "wrote {}: report.md, report.html, report.json, runs.mcap and {} figures",
            dir.display(),
            figures.len()
        );
    }
    if a.json {
        return print_json(&report);
    }
    if a.report.is_none() {
        println!("{}", pidlab_validate::render::markdown(&report));
    }
    Ok(())
}

/// Arguments of `pidlab compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A coupled scene (structure, dampers, excitation).
    scene: PathBuf,
    /// Also identify the particles' m_eq, c_eq, k_eq at 0.8 and 1.2 × the structure frequency
    /// and the DEM's screw amplitude (two more DEM runs) and compare that linear model too.
    #[arg(long)]
    identify: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Also run the structure under harmonic (at its frequency), white-noise and Kanai–Tajimi
    /// motions of the scene's peak.
    #[arg(long)]
    all_excitations: bool,
    /// Stepped sine: N harmonic runs over 0.7–1.3 × the structure frequency for |H_U|.
    #[arg(long, default_value_t = 0, value_name = "N")]
    sweep: usize,
    /// Write time-history (and, with --sweep, |H_U|) SVG plots into this directory.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Keep the stepped-sine runs (with --calibration: every excitation × seed run) in DIR
    /// (DIR/points/ID.json): finished runs are not made again, and shards share the work
    /// (docs/sweeps.md).
    #[arg(long, value_name = "DIR")]
    tasks: Option<PathBuf>,
    /// With --tasks: run only shard i of n (0-based) of the stepped sine (or of the
    /// calibration check's runs).
    #[arg(long, value_name = "i/n", requires = "tasks")]
    shard: Option<String>,
    /// Hold a calibration (`pidlab calibrate`) against the coupled DEM: for the scene's motion,
    /// --all-excitations, the --sweep steps and --records, over --seeds, the DEM's u_rms and
    /// peak (with their interval over the seeds) beside the calibrated model's, the paper's and
    /// the uncontrolled structure's (docs/calibration.md).
    #[arg(long, value_name = "CAL.json")]
    calibration: Option<PathBuf>,
    /// With --calibration: recorded motions from this index (tools/fema-p695-records.sh writes
    /// one), the first --records-count of them, each at every --intensities-m-per-s2.
    #[arg(long, value_name = "INDEX.csv", requires = "calibration")]
    records: Option<PathBuf>,
    /// How many records of --records.
    #[arg(long, default_value_t = 10, requires = "records")]
    records_count: usize,
    /// Peak ground accelerations the records are scaled to, m/s².
    #[arg(long, value_delimiter = ',', default_values_t = [0.5, 1.0], requires = "records", value_parser = finite)]
    intensities_m_per_s2: Vec<f64>,
    /// With --calibration: seeds per excitation (the scene's seed and the N − 1 after it; at least 2 for an
    /// interval).
    #[arg(long, default_value_t = 2, requires = "calibration")]
    seeds: u64,
    /// With --calibration: write comparison.md, comparison.json and a figure into DIR.
    #[arg(long, value_name = "DIR", requires = "calibration")]
    report: Option<PathBuf>,
    /// With --calibration: warn instead of refusing when the scene's device, particles,
    /// material, cavity or structure differ from the calibration's.
    #[arg(long, requires = "calibration")]
    allow_other_device: bool,
    /// With --calibration: take predictions whose stroke puts more than 5 % of its weight above
    /// the calibrated amplitudes (the top row held there), marked `extrapolated`, instead of
    /// refusing them before any run.
    #[arg(long, requires = "calibration")]
    extrapolate: bool,
}

/// What `compare --calibration` was asked for.
pub struct CheckArgs<'a> {
    /// Harmonic at f_s, white noise and Kanai–Tajimi too.
    pub all_excitations: bool,
    /// Harmonic steps at these α.
    pub alphas: &'a [f64],
    /// The record index.
    pub records: Option<&'a Path>,
    /// How many records.
    pub records_count: usize,
    /// Their peaks. m/s².
    pub intensities_m_per_s2: &'a [f64],
    /// Seeds per excitation.
    pub seeds: u64,
    /// Report directory.
    pub report: Option<&'a Path>,
    /// JSON on stdout.
    pub json: bool,
    /// Warn instead of refusing a calibration of another device.
    pub allow_other_device: bool,
    /// Take predictions above the calibrated amplitudes, marked.
    pub extrapolate: bool,
    /// Keep each (case, seed) run in this store (resumable, shardable).
    pub tasks: Option<&'a Path>,
    /// With `tasks`: this shard (`i/n`) only.
    pub shard: Option<&'a str>,
}

#[derive(Debug, Serialize)]
struct CompareReport {
    scene: String,
    scene_hash: String,
    coupled: Vec<CoupledRow>,
    transfer: Vec<TransferPoint>,
}

pub fn compare(a: CompareArgs) -> Result<()> {
    let (base, _) = load(&a.scene, &a.sets)?;
    pidlab_run::OutputPaths::new()
        .input("scene", &a.scene)
        .folder("--plot", a.plot.as_deref())
        .folder("--tasks", a.tasks.as_deref())
        .folder("--report", a.report.as_deref())
        .check()?;
    let Some(st) = &base.scene.structure else {
        anyhow::bail!(
            "{}: compare needs a [structure] and drive.kind = \"coupled\"",
            a.scene.display()
        );
    };
    let f_s = st.frequency_hz();
    let alphas = coupled::stepped_sine_alphas(a.sweep)
        .map_err(|e| anyhow::anyhow!("--sweep = {}: {e}", a.sweep))?;
    if let Some(cal) = &a.calibration {
        return crate::calibrate_cmd::check(
            &a.scene,
            &base,
            cal,
            &CheckArgs {
                all_excitations: a.all_excitations,
                alphas: &alphas,
                records: a.records.as_deref(),
                records_count: a.records_count,
                intensities_m_per_s2: &a.intensities_m_per_s2,
                seeds: a.seeds,
                report: a.report.as_deref(),
                json: a.json,
                allow_other_device: a.allow_other_device,
                extrapolate: a.extrapolate,
                tasks: a.tasks.as_deref(),
                shard: a.shard.as_deref(),
            },
        );
    }
    // A shard of the stepped sine runs only its points (the comparison is written by the run
    // that finds them all).
    if let (Some(dir), Some(shard)) = (&a.tasks, &a.shard) {
        let (selection, jobs) = crate::args::shard_and_jobs(Some(shard), 0)?;
        let r = pidlab_sweep::grid::stepped_sine(dir, &base, &alphas, &selection, jobs, &|| {})
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let (done, total) = match r {
            pidlab_sweep::grid::SteppedSine::Complete(t) => (t.len(), t.len()),
            pidlab_sweep::grid::SteppedSine::Partial { done, total } => (done, total),
        };
        eprintln!(
            "{}: {done} of {total} stepped-sine points done in {}; pidlab compare {} --sweep {} \
             --tasks {} (no --shard) writes the comparison",
            a.scene.display(),
            dir.display(),
            a.scene.display(),
            a.sweep,
            dir.display()
        );
        return Ok(());
    }
    if crate::output::dry_run_stops(format_args!(
        "run {} coupled DEM runs ({} excitation(s), {} stepped-sine points{})",
        1 + if a.all_excitations { 3 } else { 0 } + alphas.len() + if a.identify { 2 } else { 0 },
        1 + if a.all_excitations { 3 } else { 0 },
        alphas.len(),
        if a.identify { ", 2 to identify" } else { "" }
    )) {
        return Ok(());
    }
    let mut variants = vec![Excitation::Scene];
    if a.all_excitations {
        let own = base.scene.excitation.as_ref().map(|e| e.kind);
        for v in [
            Excitation::Harmonic(f_s),
            Excitation::WhiteNoise,
            Excitation::KanaiTajimi,
        ] {
            if own != v.kind() {
                variants.push(v);
            }
        }
    }
    let identify = if a.identify {
        Identified::Run
    } else {
        Identified::No
    };
    let mut coupled = Vec::new();
    for v in variants {
        let (l, valid) = coupled::with_excitation(&base, v)?;
        let (row, series) = coupled::compare(&l, &valid, identify)?;
        if let Some(dir) = &a.plot {
            pidlab_validate::render::time_history(dir, &base.scene.name, &row, &series)?;
        }
        coupled.push(row);
    }
    let transfer = match &a.tasks {
        None => coupled::stepped_sine(&base, &alphas)?,
        Some(dir) => {
            let (selection, jobs) = crate::args::shard_and_jobs(a.shard.as_deref(), 0)?;
            match pidlab_sweep::grid::stepped_sine(dir, &base, &alphas, &selection, jobs, &|| {})
                .map_err(|e| anyhow::anyhow!("{e}"))?
            {
                pidlab_sweep::grid::SteppedSine::Complete(t) => t,
                pidlab_sweep::grid::SteppedSine::Partial { done, total } => {
                    anyhow::bail!(
                        "{done} of {total} stepped-sine points done in {}",
                        dir.display()
                    )
                }
            }
        }
    };
    if let Some(dir) = &a.plot
        && !transfer.is_empty()
    {
        let series = |label: &str, g: &dyn Fn(&TransferPoint) -> f64| pidlab_plot::Series {
            label: label.to_string(),
            points: transfer.iter().map(|t| (t.alpha, g(t))).collect(),
        };
        pidlab_plot::lines(
            &dir.join("transfer.svg"),
            &pidlab_plot::Axes {
                title: "|H_U| from a stepped sine (steady amplitude / peak ground acceleration)"
                    .into(),
                x_label: "alpha = f/f_s".into(),
                y_label: "|H_U| (s^2)".into(),
                log_x: false,
                log_y: false,
            },
            &[
                series("DEM", &|t| t.h_u_dem),
                series("linear, paper", &|t| t.h_u_linear_paper),
                series("linear, inertance only", &|t| t.h_u_linear_inertance_only),
            ],
        )?;
    }
    let report = CompareReport {
        scene: base.scene.name.clone(),
        scene_hash: base.hash(),
        coupled,
        transfer,
    };
    if a.json {
        return print_json(&report);
    }
    let mut t = crate::output::table(&[
        "excitation",
        "model",
        "u_rms (m)",
        "u_peak (m)",
        "F_rms (N)",
    ]);
    for r in &report.coupled {
        t.add_row(vec![
            r.excitation.clone(),
            "DEM".into(),
            sig(r.u_rms_dem_m, 5),
            sig(r.u_peak_dem_m, 5),
            sig(r.force_rms_dem_n, 5),
        ]);
        t.add_row(vec![
            "".into(),
            "linear, paper coefficients".into(),
            sig(r.u_rms_linear_paper_m, 5),
            sig(r.u_peak_linear_paper_m, 5),
            sig(r.force_rms_linear_paper_n, 5),
        ]);
        if let (Some(u), Some(p), Some(f)) = (
            r.u_rms_linear_identified_m,
            r.u_peak_linear_identified_m,
            r.force_rms_linear_identified_n,
        ) {
            t.add_row(vec![
                "".into(),
                "linear, identified".into(),
                sig(u, 5),
                sig(p, 5),
                sig(f, 5),
            ]);
        }
        t.add_row(vec![
            "".into(),
            "linear, inertance only".into(),
            sig(r.u_rms_linear_inertance_only_m, 5),
            sig(r.u_peak_linear_inertance_only_m, 5),
            "-".into(),
        ]);
        t.add_row(vec![
            "".into(),
            "linear, rigid-lock particles".into(),
            sig(r.u_rms_linear_rigid_lock_m, 5),
            "-".into(),
            "-".into(),
        ]);
        t.add_row(vec![
            "".into(),
            "uncontrolled".into(),
            sig(r.u_rms_uncontrolled_m, 5),
            "-".into(),
            "-".into(),
        ]);
    }
    println!("{t}");
    for r in &report.coupled {
        println!(
            "{} ({} s): the particles change u by up to {:.2} % of its peak",
            r.excitation,
            r.duration_s,
            100.0 * r.particles_effect_on_u
        );
    }
    // |H_U| as `pidlab model transfer` gives it, |U| w^2 / A (dimensionless), beside the
    // steady |u| over the peak |a_g| (s^2) that report.json carries.
    for p in &report.transfer {
        let w = 2.0 * std::f64::consts::PI * p.alpha * f_s;
        println!(
            "alpha = {:.3}: |H_U| = |U| w^2/A: DEM {}, linear paper {}, inertance only {} (|U|/A: \
             DEM {} s^2)",
            p.alpha,
            sig(p.h_u_dem * w * w, 4),
            sig(p.h_u_linear_paper * w * w, 4),
            sig(p.h_u_linear_inertance_only * w * w, 4),
            sig(p.h_u_dem, 4),
        );
    }
    Ok(())
}
