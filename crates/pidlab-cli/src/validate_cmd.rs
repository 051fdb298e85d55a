//! `pidlab validate SCENE`: arguments, progress, report.md, SVG plots and tables. V1–V4, the
//! references and the verdicts are `pidlab_validate`.

use crate::args::finite;
use crate::output::print_json;
use crate::store::tasks_v3;
use anyhow::{Context, Result};
use clap::Args;
use pidlab_scene::LoadedScene;
use pidlab_validate::report::{self, Grid};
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

/// Reads and validates a scene as `pidlab run` does (no `--force` here).
fn load(scene: &Path, sets: &[String]) -> Result<(LoadedScene, pidlab_scene::ValidScene)> {
    crate::args::load(scene, sets, false)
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
