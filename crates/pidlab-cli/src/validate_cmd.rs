//! `pidlab validate SCENE` and `pidlab compare SCENE`: arguments, progress, report.md, SVG
//! plots and tables. V1–V4, the references and the verdicts are `pidlab_validate`.

use crate::args::finite;
use crate::output::{print_json, sig};
use anyhow::{Context, Result};
use clap::Args;
use pidlab_scene::LoadedScene;
use pidlab_validate::coupled::{
    self, CoupledRow, CoupledSeries, Excitation, Identified, TransferPoint,
};
use pidlab_validate::report::{self, Grid, Report};
use pidlab_validate::runs::{CoefficientRow, ForceLoop};
use serde::Serialize;
use std::fmt::Write as _;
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
    /// Also run the V3 grid over N seeds (the scene's seed + 0..N, each its own packing and
    /// bed) and report each coefficient's mean over the seeds with its interval (N ≥ 2).
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
}

/// " ± half-width" of a 95 % interval, or " (no interval)" where there is none (two frequencies
/// fix m_eq and k_eq exactly): a zero width is never printed as an interval.
fn pm(ci95: f64) -> String {
    if ci95.is_finite() {
        format!(" ± {}", sig(ci95, 2))
    } else {
        " (no interval)".to_string()
    }
}

/// Reads and validates a scene as `pidlab run` does (no `--force` here).
fn load(scene: &Path, sets: &[String]) -> Result<(LoadedScene, pidlab_scene::ValidScene)> {
    crate::run_cmd::load(scene, sets, false)
}

pub fn run(a: ValidateArgs) -> Result<()> {
    let grid = Grid::new(a.frequencies_hz.clone(), a.amplitudes_m.clone(), a.cycles)?;
    let (loaded, valid) = load(&a.scene, &a.sets)?;
    if let Some(dir) = &a.report {
        pidlab_run::OutputPaths::new()
            .input("scene", &a.scene)
            .output("--report", Some(&dir.join("report.json")))
            .check()?;
    }
    let bar = indicatif::ProgressBar::new(grid.len() as u64 + 1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} validation [{bar:40}] {pos}/{len} runs, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let (report, extras) = match &a.tasks {
        None => report::validate(&loaded, &valid, &grid, &|| bar.inc(1)).context("validation")?,
        Some(dir) => {
            let t0 = std::time::Instant::now();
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
                        "{}: {done} of {total} V3 points done in {}; the run that finds them all \
                         (pidlab validate {} --tasks {}) writes the report",
                        a.scene.display(),
                        dir.display(),
                        a.scene.display(),
                        dir.display()
                    );
                    return Ok(());
                }
                pidlab_sweep::grid::V3::Complete(rows, loops) => {
                    report::validate_given(&loaded, &valid, &grid, rows, loops, t0, &|| bar.inc(1))
                        .context("validation")?
                }
            }
        }
    };
    bar.finish_and_clear();
    let mut report = report;
    if let Some(n) = a.seeds {
        if n < 2 {
            anyhow::bail!("--seeds = {n} is out of range: allowed >= 2 (one seed has no scatter)");
        }
        let seeds: Vec<u64> = (0..n).map(|k| valid.sim.seed.wrapping_add(k)).collect();
        let bar = indicatif::ProgressBar::new(n * grid.len() as u64);
        report.ensemble =
            report::ensemble(&valid.sim, valid.settle_s, &grid, &seeds, &|| bar.inc(1))
                .context("the ensemble over seeds")?;
        bar.finish_and_clear();
    }
    if let Some(dir) = &a.report {
        write_report(dir, &report, &extras.loops)?;
        if let Some(s) = extras.coupled_series.first() {
            plot_time_history(dir, &loaded.scene.name, &report.coupled[0], s)?;
        }
        eprintln!(
            "wrote {}: report.md, report.json, runs.mcap and SVG plots",
            dir.display()
        );
    }
    if a.json {
        return print_json(&report);
    }
    if a.report.is_none() {
        println!("{}", markdown(&report));
    }
    Ok(())
}

fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Validation of `{}`\n", r.scene);
    let _ = writeln!(
        s,
        "Scene `{}` (hash {}), seed {}, dt = {:.3e} s, E = {:.3e} Pa (softening is the scene's choice), contact law `{}`. Wall time {:.1} s.\n",
        r.scene_file,
        r.scene_hash,
        r.seed,
        r.dt_s,
        r.youngs_modulus_pa,
        serde_json::to_string(&r.contact_law).unwrap_or_default(),
        r.wall_time_s
    );
    let v = &r.inertance;
    let _ = writeln!(s, "## V1: inertance, empty cavity\n");
    let _ = writeln!(
        s,
        "| identified m_in (kg) | (2π/P)² J_s (kg) | relative error | k (N/m) | c (N s/m) | verdict ({:.0e}) |",
        r.inertance_tolerance
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    let _ = writeln!(
        s,
        "| {} | {} | {:.2e} | {:.2e} | {:.2e} | {} |\n",
        sig(v.identified_kg, 9),
        sig(v.expected_kg, 9),
        v.relative_error,
        v.stiffness_n_per_m,
        v.damping_n_s_per_m,
        if r.inertance_pass { "pass" } else { "FAIL" }
    );
    let w2 = &r.rolling_friction;
    let _ = writeln!(s, "## V2: rolling friction, no collisions\n");
    let _ = writeln!(
        s,
        "{} spheres rolling on the floor (x_d = 0.2 mm at 3 Hz, no wall reached). A rolling sphere passes 5/7 of its rolling resistance to the floor.\n",
        w2.particles
    );
    let _ = writeln!(
        s,
        "| friction force DEM (N) | paper m_i0 g, Eq. 7 (N) | ratio | expected ratio (rolling) | added inertance DEM (kg) | (2/7) Σ m ρ² (2π/P)² (kg) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    let _ = writeln!(
        s,
        "| {} | {} | {:.3} | {:.3} | {} | {} |\n",
        sig(w2.identified_offset_n, 4),
        sig(w2.paper_offset_n, 4),
        w2.ratio,
        5.0 / 7.0,
        sig(w2.added_inertance_kg, 4),
        sig(w2.rolling_inertance_kg, 4)
    );
    let _ = writeln!(s, "## V3: equivalent coefficients of the particles\n");
    let _ = writeln!(
        s,
        "m_eq and k_eq come from the straight line of the dynamic stiffness k − m ω² over the frequencies at each amplitude (one frequency cannot separate them); c_eq three ways. ± are 95 % intervals from the cycle-to-cycle scatter.\n"
    );
    let _ = writeln!(
        s,
        "| f (Hz) | X (m) | m_eq (kg) | c_eq LS (N s/m) | c_eq 1st harm. | c_eq energy | k_eq (N/m) | E/cycle (J) | residual | F3/F1 | c_eq drift |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for w in &r.coefficients {
        let _ = writeln!(
            s,
            "| {} | {} | {}{} | {}{} | {} | {} | {}{} | {}{} | {:.3} | {:.3} | {:+.3} |",
            w.frequency_hz,
            w.amplitude_m,
            sig(w.m_eq_kg, 4),
            pm(w.m_eq_ci95_kg),
            sig(w.c_eq_n_s_per_m, 4),
            pm(w.c_eq_ci95_n_s_per_m),
            sig(w.c_eq_first_harmonic_n_s_per_m, 4),
            sig(w.c_eq_energy_n_s_per_m, 4),
            sig(w.k_eq_n_per_m, 4),
            pm(w.k_eq_ci95_n_per_m),
            sig(w.energy_per_cycle_j, 4),
            pm(w.energy_per_cycle_ci95_j),
            w.residual_ratio,
            w.third_harmonic_ratio,
            w.c_eq_drift
        );
    }
    if !r.ensemble.is_empty() {
        let _ = writeln!(
            s,
            "\n## Over an ensemble of {} seeds (packings)\n\nMean over the seeds ± the 95 % \
             interval of that mean; the last column is the largest distance of one seed's c_eq \
             from the mean in units of its own cycle interval (above ~2, packings scatter more \
             than cycles).\n",
            r.ensemble[0].seeds.len()
        );
        let _ = writeln!(
            s,
            "| f (Hz) | X (m) | c_eq (N s/m) | m_eq (kg) | k_eq (N/m) | E/cycle (J) | seed scatter / cycle interval |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for e in &r.ensemble {
            let _ = writeln!(
                s,
                "| {} | {} | {}{} | {}{} | {}{} | {}{} | {:.2} |",
                e.frequency_hz,
                e.amplitude_m,
                sig(e.c_eq_n_s_per_m.value, 4),
                pm(e.c_eq_n_s_per_m.ci95),
                sig(e.m_eq_kg.value, 4),
                pm(e.m_eq_kg.ci95),
                sig(e.k_eq_n_per_m.value, 4),
                pm(e.k_eq_n_per_m.ci95),
                sig(e.energy_per_cycle_j.value, 4),
                pm(e.energy_per_cycle_j.ci95),
                e.scatter_over_cycle_interval
            );
        }
    }
    let f = &r.references;
    let _ = writeln!(s, "\n## Against the analytical forms (first row)\n");
    let _ = writeln!(
        s,
        "A form agrees when DEM/form lies in [{}, {}] (±25 %, the spread the grid itself shows).\n",
        r.agreement_range.0, r.agreement_range.1
    );
    let _ = writeln!(
        s,
        "| form | quantity | form value | DEM | DEM/form | verdict |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for v in &r.verdicts {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3e} | {} |",
            v.form,
            v.quantity,
            sig(v.form_value, 4),
            sig(v.dem, 4),
            v.ratio,
            if v.agrees {
                "agrees".to_string()
            } else {
                format!("off ({:.2e}×)", v.ratio)
            }
        );
    }
    let _ = writeln!(s, "\nBasis of the analytical forms: {}.", f.basis);
    if !r.coupled.is_empty() {
        let _ = writeln!(
            s,
            "\n## V4: coupled structure, DEM against the linear SDOF-PID\n"
        );
        let _ = writeln!(
            s,
            "| excitation | u_rms DEM (m) | paper (m) | identified (m) | inertance only (m) | uncontrolled (m) | u_peak DEM (m) | paper (m) | F_rms DEM (N) | paper (N) |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        for c in &r.coupled {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                c.excitation,
                sig(c.u_rms_dem_m, 4),
                sig(c.u_rms_linear_paper_m, 4),
                c.u_rms_linear_identified_m
                    .map_or("–".into(), |v| sig(v, 4)),
                sig(c.u_rms_linear_inertance_only_m, 4),
                sig(c.u_rms_uncontrolled_m, 4),
                sig(c.u_peak_dem_m, 4),
                sig(c.u_peak_linear_paper_m, 4),
                sig(c.force_rms_dem_n, 4),
                sig(c.force_rms_linear_paper_n, 4)
            );
        }
    }
    s
}

fn write_report(dir: &std::path::Path, r: &Report, loops: &[ForceLoop]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating --report {}", dir.display()))?;
    std::fs::write(dir.join("report.md"), markdown(r))?;
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(r)?)?;
    let mut amps: Vec<f64> = r.coefficients.iter().map(|w| w.amplitude_m).collect();
    amps.sort_by(f64::total_cmp);
    amps.dedup();
    let series = |val: &dyn Fn(&CoefficientRow) -> f64| -> Vec<pidlab_plot::Series> {
        amps.iter()
            .map(|&x| pidlab_plot::Series {
                label: format!("X = {x} m"),
                points: r
                    .coefficients
                    .iter()
                    .filter(|w| w.amplitude_m == x)
                    .map(|w| (w.frequency_hz, val(w)))
                    .collect(),
            })
            .collect()
    };
    let axes = |title: &str, y: &str| pidlab_plot::Axes {
        title: title.into(),
        x_label: "f (Hz)".into(),
        y_label: y.into(),
        log_x: false,
        log_y: false,
    };
    pidlab_plot::lines(
        &dir.join("c_eq.svg"),
        &axes(
            "Equivalent damping of the particles (least squares)",
            "c_eq (N s/m)",
        ),
        &series(&|w| w.c_eq_n_s_per_m),
    )?;
    pidlab_plot::lines(
        &dir.join("energy_per_cycle.svg"),
        &axes("Energy dissipated per cycle", "E (J)"),
        &series(&|w| w.energy_per_cycle_j),
    )?;
    pidlab_plot::lines(
        &dir.join("m_eq.svg"),
        &axes("Added inertance of the particles", "m_eq (kg)"),
        &series(&|w| w.m_eq_kg),
    )?;
    // Maps over amplitude × frequency (rows are amplitude-major, frequency-minor).
    let mut freqs: Vec<f64> = r.coefficients.iter().map(|w| w.frequency_hz).collect();
    freqs.sort_by(f64::total_cmp);
    freqs.dedup();
    if freqs.len() * amps.len() == r.coefficients.len() {
        // Each value goes to the cell of its own (frequency, amplitude), whatever the order of
        // the rows (regression: an unsorted --frequencies-hz put values under wrong columns).
        let panel = |title: &str, g: &dyn Fn(&CoefficientRow) -> f64| {
            let mut values = vec![f64::NAN; freqs.len() * amps.len()];
            for w in &r.coefficients {
                let i = freqs.iter().position(|f| *f == w.frequency_hz);
                let j = amps.iter().position(|x| *x == w.amplitude_m);
                if let (Some(i), Some(j)) = (i, j) {
                    values[j * freqs.len() + i] = g(w);
                }
            }
            pidlab_plot::Panel {
                title: title.to_string(),
                xs: freqs.clone(),
                ys: amps.clone(),
                values,
            }
        };
        let axes = pidlab_plot::Axes {
            title: "Equivalent damping of the particles over the drive grid".into(),
            x_label: "f (Hz)".into(),
            y_label: "X (m)".into(),
            log_x: false,
            log_y: false,
        };
        pidlab_plot::heatmaps(
            &dir.join("c_eq_map.svg"),
            &axes,
            "c_eq (N s/m)",
            &[panel("c_eq (least squares)", &|w| w.c_eq_n_s_per_m)],
        )?;
        let axes = pidlab_plot::Axes {
            title: "Dynamic stiffness k - m w^2 of the particles over the drive grid".into(),
            ..axes
        };
        pidlab_plot::heatmaps(
            &dir.join("dynamic_stiffness_map.svg"),
            &axes,
            "N/m",
            &[panel("k_eq - m_eq w^2", &|w| {
                w.dynamic_stiffness_n_per_m.value
            })],
        )?;
    }
    // Force–displacement loops of the particles, one plot per amplitude.
    for (k, &x) in amps.iter().enumerate() {
        let ss: Vec<pidlab_plot::Series> = loops
            .iter()
            .filter(|l| l.amplitude_m == x)
            .map(|l| pidlab_plot::Series {
                label: format!("f = {} Hz", l.frequency_hz),
                points: l
                    .x_m
                    .iter()
                    .zip(&l.force_n)
                    .map(|(a, b)| (*a, *b))
                    .collect(),
            })
            .collect();
        pidlab_plot::lines(
            &dir.join(format!("loops_{k}.svg")),
            &pidlab_plot::Axes {
                title: format!("Force-displacement loops of the particles, X = {x} m (last cycle)"),
                x_label: "x_d (m)".into(),
                y_label: "-(2 pi/P) T_p (N)".into(),
                log_x: false,
                log_y: false,
            },
            &ss,
        )?;
    }
    // The runs as an MCAP: each run's last cycle on /validate/loop, one run after another in
    // time, with the report attached.
    let fields: Vec<String> = ["t", "x_m", "force_n", "frequency_hz", "amplitude_m"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut log = pidlab_log::RunLog::create(
        &dir.join("runs.mcap"),
        pidlab_log::ParticlesAs::Points,
        &[("/validate/loop", fields)],
    )?;
    log.attach(
        "report.json",
        "application/json",
        serde_json::to_string_pretty(r)?.as_bytes(),
    )?;
    let mut t0 = 0.0;
    for l in loops {
        for i in 0..l.t_s.len() {
            let t = t0 + l.t_s[i];
            log.json(
                "/validate/loop",
                t,
                &serde_json::json!({"t": t, "x_m": l.x_m[i], "force_n": l.force_n[i], "frequency_hz": l.frequency_hz, "amplitude_m": l.amplitude_m}),
            )?;
        }
        t0 += l.t_s.last().copied().unwrap_or(0.0) + 0.1;
    }
    log.json(
        "/run/info",
        t0,
        &serde_json::json!({"status": "completed", "scene": r.scene, "runs": loops.len()}),
    )?;
    log.finish()?;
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
    /// Keep the stepped-sine runs in DIR (DIR/points/ID.json): finished points are not run
    /// again, and shards share the work (docs/sweeps.md).
    #[arg(long, value_name = "DIR")]
    tasks: Option<PathBuf>,
    /// With --tasks: run only shard i of n (0-based) of the stepped sine.
    #[arg(long, value_name = "i/n", requires = "tasks")]
    shard: Option<String>,
}

#[derive(Debug, Serialize)]
struct CompareReport {
    scene: String,
    scene_hash: String,
    coupled: Vec<CoupledRow>,
    transfer: Vec<TransferPoint>,
}

/// The DEM, the linear model with the paper's coefficients, the inertance alone and the
/// uncontrolled structure under one excitation (SVG).
fn plot_time_history(dir: &Path, scene: &str, row: &CoupledRow, s: &CoupledSeries) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let stride = (s.dem_m.len() / 4000).max(1);
    let series = |label: &str, u: &[f64]| pidlab_plot::Series {
        label: label.to_string(),
        points: u
            .iter()
            .enumerate()
            .step_by(stride)
            .map(|(k, v)| (k as f64 * s.dt_s, *v))
            .collect(),
    };
    pidlab_plot::lines(
        &dir.join(format!("time_history_{}.svg", row.excitation)),
        &pidlab_plot::Axes {
            title: format!("{scene}: structure displacement under {}", row.excitation),
            x_label: "t (s)".into(),
            y_label: "u (m)".into(),
            log_x: false,
            log_y: false,
        },
        &[
            series("DEM", &s.dem_m),
            series("linear, paper coefficients", &s.paper_m),
            series("linear, inertance only", &s.inertance_only_m),
            series("uncontrolled", &s.uncontrolled_m),
        ],
    )?;
    Ok(())
}

pub fn compare(a: CompareArgs) -> Result<()> {
    let (base, _) = load(&a.scene, &a.sets)?;
    let Some(st) = &base.scene.structure else {
        anyhow::bail!(
            "{}: compare needs a [structure] and drive.kind = \"coupled\"",
            a.scene.display()
        );
    };
    let f_s = st.frequency_hz();
    let alphas = coupled::stepped_sine_alphas(a.sweep)
        .map_err(|e| anyhow::anyhow!("--sweep = {}: {e}", a.sweep))?;
    // A shard of the stepped sine runs only its points (the comparison is written by the run
    // that finds them all).
    if let (Some(dir), Some(shard)) = (&a.tasks, &a.shard) {
        let selection =
            pidlab_sweep::Selection::shard(shard).map_err(|e| anyhow::anyhow!("{e}"))?;
        let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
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
            plot_time_history(dir, &base.scene.name, &row, &series)?;
        }
        coupled.push(row);
    }
    let transfer = match &a.tasks {
        None => coupled::stepped_sine(&base, &alphas)?,
        Some(dir) => {
            let selection = match &a.shard {
                Some(s) => pidlab_sweep::Selection::shard(s).map_err(|e| anyhow::anyhow!("{e}"))?,
                None => pidlab_sweep::Selection::All,
            };
            let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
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
    for p in &report.transfer {
        println!(
            "alpha = {:.3}: |H_U| DEM {}, linear paper {}, inertance only {}",
            p.alpha,
            sig(p.h_u_dem, 4),
            sig(p.h_u_linear_paper, 4),
            sig(p.h_u_linear_inertance_only, 4)
        );
    }
    Ok(())
}
