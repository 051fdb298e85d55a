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
    /// Drive frequencies, Hz (at least two; default: 0.6–1.25 × the structure's for a coupled
    /// scene, else 1–4 Hz).
    #[arg(long, value_delimiter = ',', value_parser = finite)]
    frequencies_hz: Option<Vec<f64>>,
    /// Stroke amplitudes x_d, m (default: 0.125–1 × the inertance-only device's stroke under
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

/// `pidlab compare SCENE --calibration CAL.json …`: the calibrated model held against the
/// coupled DEM.
pub fn check(
    scene: &std::path::Path,
    base: &pidlab_scene::LoadedScene,
    cal_path: &std::path::Path,
    a: &crate::validate_cmd::CheckArgs<'_>,
) -> Result<()> {
    use pidlab_calibrate::check::{self, Case};
    let cal = Calibration::read(cal_path)?;
    let Some(st) = &base.scene.structure else {
        anyhow::bail!("{}: needs a [structure]", scene.display());
    };
    let f_s = st.frequency_hz();
    let own = base
        .scene
        .excitation
        .as_ref()
        .map(|e| pidlab_validate::coupled::excitation_label(e.kind).to_string());
    let mut cases: Vec<Case> = Vec::new();
    match own.as_deref() {
        Some("harmonic") => cases.push(Case::harmonic(
            base.scene
                .excitation
                .as_ref()
                .and_then(|e| e.frequency_hz)
                .map_or(1.0, |f| f / f_s),
            f_s,
        )),
        Some(k @ ("white-noise" | "kanai-tajimi")) => cases.push(Case::synthetic(k)),
        _ => {}
    }
    if a.all_excitations {
        for k in ["white-noise", "kanai-tajimi"] {
            if own.as_deref() != Some(k) {
                cases.push(Case::synthetic(k));
            }
        }
        if !a.alphas.iter().any(|x| (*x - 1.0).abs() < 1e-9) {
            cases.push(Case::harmonic(1.0, f_s));
        }
    }
    for &al in a.alphas {
        cases.push(Case::harmonic(al, f_s));
    }
    if let Some(index) = a.records {
        for (id, path) in check::records(index, a.records_count)? {
            for &pga in a.intensities_m_per_s2 {
                cases.push(Case::record(&id, &path, pga));
            }
        }
    }
    if a.seeds < 1 {
        anyhow::bail!("--seeds = {} is out of range: allowed >= 1", a.seeds);
    }
    let seed0 = base.scene.seed;
    let seeds: Vec<u64> = (0..a.seeds).map(|k| seed0.wrapping_add(k)).collect();
    let bar = indicatif::ProgressBar::new((cases.len() * seeds.len()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} coupled DEM runs [{bar:40}] {pos}/{len}, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let rows = check::check(base, &cal, &cases, &seeds, &|| bar.inc(1))?;
    bar.finish_and_clear();
    #[derive(serde::Serialize)]
    struct Out<'a> {
        scene: &'a str,
        scene_hash: String,
        calibration: String,
        calibration_scene_hash: &'a str,
        tolerance: f64,
        rows: &'a [check::CheckRow],
    }
    let out = Out {
        scene: &base.scene.name,
        scene_hash: base.hash(),
        calibration: cal_path.display().to_string(),
        calibration_scene_hash: &cal.scene_hash,
        tolerance: check::TOLERANCE,
        rows: &rows,
    };
    let md = check_markdown(&out.scene_hash, base, cal_path, &cal, &rows);
    if let Some(dir) = a.report {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::write(dir.join("comparison.md"), &md)?;
        std::fs::write(
            dir.join("comparison.json"),
            serde_json::to_string_pretty(&out)?,
        )?;
        check_figure(&dir.join("comparison.svg"), &base.scene.name, &rows)?;
        eprintln!(
            "wrote {}: comparison.md, comparison.json, comparison.svg",
            dir.display()
        );
    }
    if a.json {
        return print_json(&out);
    }
    println!("{md}");
    Ok(())
}

fn check_markdown(
    scene_hash: &str,
    base: &pidlab_scene::LoadedScene,
    cal_path: &std::path::Path,
    cal: &Calibration,
    rows: &[pidlab_calibrate::check::CheckRow],
) -> String {
    use std::fmt::Write as _;
    let pm = pidlab_validate::render::pm;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# The calibrated model against the coupled DEM: `{}`\n\nScene hash {scene_hash}; \
         calibration {} (made on `{}`, hash {}). DEM: mean over {} seed(s) ± the 95 % interval \
         of that mean. Calibrated: the linear SDOF-PID with the particles' coefficients by \
         time-domain equivalent linearisation on each seed's record (harmonic: the describing \
         function at the stroke amplitude; random: the Gaussian equivalent). It should lie \
         within {:.0} % of the DEM's u_rms.\n",
        base.scene.name,
        cal_path.display(),
        cal.scene,
        cal.scene_hash,
        rows.first().map_or(0, |r| r.seeds.len()),
        100.0 * pidlab_calibrate::check::TOLERANCE
    );
    let _ = writeln!(
        s,
        "| # | excitation | u_rms DEM (m) | calibrated | paper | uncontrolled | calibrated/DEM | within | u_peak DEM (m) | calibrated | paper | uncontrolled | c_eq (N s/m) | σ_xd (m) |"
    );
    let _ = writeln!(s, "|{}", "---|".repeat(14));
    for (k, r) in rows.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {} | {}{} | {} | {} | {} | {}{} | {} | {}{} | {} | {} | {} | {}{} | {} |",
            k + 1,
            r.case.label,
            sig(r.u_rms_dem_m.value, 4),
            pm(r.u_rms_dem_m.ci95),
            sig(r.u_rms_calibrated_m, 4),
            sig(r.u_rms_paper_m, 4),
            sig(r.u_rms_uncontrolled_m, 4),
            sig(r.calibrated_over_dem.value, 3),
            pm(r.calibrated_over_dem.ci95),
            if r.within_tolerance { "yes" } else { "NO" },
            sig(r.u_peak_dem_m.value, 4),
            pm(r.u_peak_dem_m.ci95),
            sig(r.u_peak_calibrated_m, 4),
            sig(r.u_peak_paper_m, 4),
            sig(r.u_peak_uncontrolled_m, 4),
            sig(r.c_eq_n_s_per_m, 4),
            if r.clamped { " (clamped)" } else { "" },
            sig(r.sigma_xd_m, 3),
        );
    }
    let out: Vec<String> = rows
        .iter()
        .filter(|r| !r.within_tolerance)
        .map(|r| r.case.label.clone())
        .collect();
    let _ = writeln!(
        s,
        "\n{} of {} excitations within {:.0} %{}",
        rows.len() - out.len(),
        rows.len(),
        100.0 * pidlab_calibrate::check::TOLERANCE,
        if out.is_empty() {
            ".".to_string()
        } else {
            format!("; outside: {}.", out.join(", "))
        }
    );
    s
}

fn check_figure(
    path: &std::path::Path,
    scene: &str,
    rows: &[pidlab_calibrate::check::CheckRow],
) -> Result<()> {
    let x = |k: usize| (k + 1) as f64;
    let series =
        |label: &str, g: &dyn Fn(&pidlab_calibrate::check::CheckRow) -> f64| pidlab_plot::Series {
            label: label.into(),
            points: rows.iter().enumerate().map(|(k, r)| (x(k), g(r))).collect(),
        };
    let ss = [
        series("DEM (mean over seeds)", &|r| r.u_rms_dem_m.value),
        series("calibrated model", &|r| r.u_rms_calibrated_m),
        series("paper's model", &|r| r.u_rms_paper_m),
        series("uncontrolled", &|r| r.u_rms_uncontrolled_m),
    ];
    let ci = vec![
        rows.iter().map(|r| r.u_rms_dem_m.ci95).collect(),
        vec![f64::NAN; rows.len()],
        vec![f64::NAN; rows.len()],
        vec![f64::NAN; rows.len()],
    ];
    pidlab_plot::lines_with_intervals(
        path,
        &pidlab_plot::Axes {
            title: format!("{scene}: u_rms per excitation (numbers as in comparison.md)"),
            x_label: "excitation #".into(),
            y_label: "u_rms (m)".into(),
            log_x: false,
            log_y: true,
        },
        &ss,
        &ci,
    )?;
    Ok(())
}
