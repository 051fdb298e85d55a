//! `pidlab calibrate SCENE --out CAL.json`: the particles' equivalent coefficients over a stroke
//! amplitude × frequency grid (`pidlab_calibrate`), as a table and a calibration file.

use crate::args::finite;
use crate::output::{print_json, sig, table};
use anyhow::{Context, Result};
use clap::Args;
use pidlab_calibrate::calibration::{self, Calibration};
use pidlab_validate::report::Grid;
use std::path::PathBuf;

/// Arguments of `pidlab calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The scene whose damper is calibrated (a coupled scene also stores its structure).
    scene: PathBuf,
    /// Write the calibration (JSON) here.
    #[arg(long)]
    out: PathBuf,
    /// Drive frequencies, Hz (at least two; default: 0.6–1.6 × the structure's for a coupled
    /// scene, else 1–4 Hz).
    #[arg(long, value_delimiter = ',', value_parser = finite)]
    frequencies_hz: Option<Vec<f64>>,
    /// Stroke amplitudes x_d, m (default: 0.25–4 × the inertance-only device's stroke under
    /// the scene's motion, else 0.2–0.8 mm).
    #[arg(long, value_delimiter = ',', value_parser = finite)]
    amplitudes_m: Option<Vec<f64>>,
    /// Steady cycles identified per run (at least 2).
    #[arg(long, default_value_t = 4)]
    cycles: usize,
    /// Run the grid over N seeds (each its own packing) and keep the intervals of the mean
    /// over the seeds (N ≥ 2); default one seed with the cycles' intervals.
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Keep the runs in DIR (resumable, shardable like `pidlab validate --tasks`; one seed).
    #[arg(long, value_name = "DIR", conflicts_with = "seeds")]
    tasks: Option<PathBuf>,
    /// With --tasks: run only shard i of n (0-based).
    #[arg(long, value_name = "i/n", requires = "tasks")]
    shard: Option<String>,
    /// Runs at once with --tasks (default: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print the calibration as JSON on stdout too.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CalibrateArgs) -> Result<()> {
    let (loaded, valid) = crate::run_cmd::load(&a.scene, &a.sets, false)?;
    pidlab_run::OutputPaths::new()
        .input("scene", &a.scene)
        .output("--out", Some(&a.out))
        .check()?;
    let (df, dx) = calibration::default_grid(&loaded, &valid);
    let grid = Grid::new(
        a.frequencies_hz.clone().unwrap_or(df),
        a.amplitudes_m.clone().unwrap_or(dx),
        a.cycles,
    )?;
    let seeds: Vec<u64> = match a.seeds {
        None => vec![valid.sim.seed],
        Some(n) if n >= 2 => (0..n).map(|k| valid.sim.seed.wrapping_add(k)).collect(),
        Some(n) => {
            anyhow::bail!("--seeds = {n} is out of range: allowed >= 2 (one seed has no scatter)")
        }
    };
    let bar = indicatif::ProgressBar::new((grid.len() * seeds.len()) as u64);
    let cal = match &a.tasks {
        None => pidlab_calibrate::calibrate(&loaded, &valid, &grid, &seeds, &|| bar.inc(1))
            .context("calibration")?,
        Some(dir) => {
            let selection = match &a.shard {
                Some(s) => pidlab_sweep::Selection::shard(s).map_err(|e| anyhow::anyhow!("{e}"))?,
                None => pidlab_sweep::Selection::All,
            };
            let jobs = if a.jobs == 0 {
                std::thread::available_parallelism().map_or(1, |n| n.get())
            } else {
                a.jobs
            };
            match pidlab_sweep::grid::v3(dir, &loaded, &valid, &grid, &selection, jobs, &|| {
                bar.inc(1)
            })
            .map_err(|e| anyhow::anyhow!("{e}"))?
            {
                pidlab_sweep::grid::V3::Partial { done, total } => {
                    bar.finish_and_clear();
                    eprintln!(
                        "{}: {done} of {total} calibration points done in {}; the run that finds \
                         them all writes {}",
                        a.scene.display(),
                        dir.display(),
                        a.out.display()
                    );
                    return Ok(());
                }
                pidlab_sweep::grid::V3::Complete(rows, _) => Calibration::from_rows(
                    calibration::meta(&loaded, &valid, seeds.clone(), grid.cycles),
                    &grid,
                    &rows,
                )?,
            }
        }
    };
    bar.finish_and_clear();
    cal.write(&a.out)?;
    if a.json {
        return print_json(&cal);
    }
    let mut t = table(&[
        "f (Hz)",
        "X (m)",
        "m_eq (kg)",
        "c_eq (N s/m)",
        "k_eq (N/m)",
        "E/cycle (J)",
    ]);
    let pm = pidlab_validate::render::pm;
    for p in &cal.points {
        t.add_row(vec![
            sig(p.frequency_hz, 4),
            sig(p.amplitude_m, 3),
            format!("{}{}", sig(p.m_eq_kg.value, 4), pm(p.m_eq_kg.ci95)),
            format!(
                "{}{}",
                sig(p.c_eq_n_s_per_m.value, 4),
                pm(p.c_eq_n_s_per_m.ci95)
            ),
            format!(
                "{}{}",
                sig(p.k_eq_n_per_m.value, 4),
                pm(p.k_eq_n_per_m.ci95)
            ),
            format!(
                "{}{}",
                sig(p.energy_per_cycle_j.value, 4),
                pm(p.energy_per_cycle_j.ci95)
            ),
        ]);
    }
    println!("{t}");
    println!(
        "{} (scene {}, hash {}): {} points, intervals over {} ({} seed(s), {} cycles each); wrote {}",
        cal.scene,
        cal.scene_file,
        cal.scene_hash,
        cal.points.len(),
        match cal.interval {
            calibration::IntervalSource::Cycles => "the steady cycles",
            calibration::IntervalSource::Seeds => "the seeds",
        },
        cal.seeds.len(),
        cal.cycles,
        a.out.display()
    );
    Ok(())
}
