//! `pidlab calibrate SCENE --out CAL.json`: the particles' equivalent coefficients over a stroke
//! amplitude × frequency grid (`pidlab_calibrate`), as a table and a calibration file.

use crate::args::finite;
use crate::output::{print_json, sig, table};
use anyhow::{Context, Result};
use clap::Args;
use pidlab_calibrate::calibration::{self, Calibration};
use pidlab_scene::ExcitationKind;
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
    /// Stroke amplitudes x_d, m (default: from the inertance-only device's stroke under the
    /// scene's motion: 0.125–1 × its peak for a harmonic or recorded motion, 0.125–2 × √2 σ_xd
    /// for a random one; else 0.2–0.8 mm).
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
    /// Extend the amplitudes until the predictions this calibration will serve have at least
    /// 95 % of their weight inside them (repeatable): a coupled scene of this device (its
    /// white noise or Kanai–Tajimi stationary; its harmonic or record motion on its record),
    /// or a records index (its first --cover-records-count records, each scaled to every
    /// --cover-peaks-m-per-s2 peak, on this scene's structure). A covered scene takes the same
    /// --set overrides.
    #[arg(long, value_name = "SCENE.toml|INDEX.csv", conflicts_with = "tasks")]
    cover: Vec<PathBuf>,
    /// With a records index in --cover: the peaks its records are scaled to. m/s².
    #[arg(long, value_delimiter = ',', value_parser = finite)]
    cover_peaks_m_per_s2: Vec<f64>,
    /// With a records index in --cover: how many of its records.
    #[arg(long, default_value_t = 10)]
    cover_records_count: usize,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print the calibration as JSON on stdout too.
    #[arg(long)]
    json: bool,
}

/// The predictions `--cover` names, each read and checked against the calibrated scene before
/// any run.
fn served(
    a: &CalibrateArgs,
    loaded: &pidlab_scene::LoadedScene,
    valid: &pidlab_scene::ValidScene,
) -> Result<Vec<pidlab_calibrate::cover::Served>> {
    use pidlab_calibrate::cover::Served;
    let meta = calibration::meta(loaded, valid, vec![valid.sim.seed], a.cycles);
    let mut out = Vec::new();
    for p in &a.cover {
        if p.extension().is_some_and(|e| e == "csv") {
            if a.cover_peaks_m_per_s2.is_empty() {
                anyhow::bail!(
                    "--cover {}: a records index needs --cover-peaks-m-per-s2 A,B (the peaks \
                     its records are scaled to, m/s²)",
                    p.display()
                );
            }
            if let Some(bad) = a.cover_peaks_m_per_s2.iter().find(|x| **x <= 0.0) {
                anyhow::bail!("--cover-peaks-m-per-s2 = {bad} is out of range: allowed > 0 (m/s²)");
            }
            out.extend(
                Served::from_records(p, a.cover_records_count, &a.cover_peaks_m_per_s2)
                    .with_context(|| format!("--cover {}", p.display()))?,
            );
            continue;
        }
        // The same overrides as the calibrated scene: a covered scene describes the same device.
        let (l, v) = crate::run_cmd::load(p, &a.sets, false)?;
        let diffs = pidlab_calibrate::compatible::differences_from(
            &meta,
            &l,
            &v,
            pidlab_calibrate::compatible::Aspects::ALL,
        );
        if !diffs.is_empty() {
            anyhow::bail!(
                "--cover {}: not the device this calibration describes ({}): {}",
                p.display(),
                loaded.file,
                pidlab_calibrate::compatible::describe(&diffs)
            );
        }
        out.push(
            Served::from_scene(p.display().to_string(), &l, &v)
                .with_context(|| format!("--cover {}", p.display()))?,
        );
    }
    Ok(out)
}

pub fn run(a: CalibrateArgs) -> Result<()> {
    let scene = crate::run_cmd::load_scene(&a.scene, &a.sets, false)?;
    let (loaded, valid) = (scene.loaded(), scene.valid());
    // Every output checked before the first run: the calibration is never lost to a folder
    // that does not exist.
    pidlab_run::OutputPaths::new()
        .input("scene", &a.scene)
        .output("--out", Some(&a.out))
        .folder("--tasks", a.tasks.as_deref())
        .check()?;
    let planned = Calibration::of(&scene).options(pidlab_calibrate::CalibrationOptions {
        frequencies_hz: a.frequencies_hz.clone(),
        amplitudes_m: a.amplitudes_m.clone(),
        cycles: a.cycles,
        seeds: match a.seeds {
            None => 1,
            Some(n) if n >= 2 => n,
            Some(n) => anyhow::bail!(
                "--seeds = {n} is out of range: allowed >= 2 (one seed has no scatter)"
            ),
        },
    });
    let grid = planned.planned_grid().map_err(crate::args::flag_error)?;
    let seeds = planned.planned_seeds().map_err(crate::args::flag_error)?;
    let served = served(&a, loaded, valid)?;
    if crate::output::dry_run_stops(format_args!(
        "run {} calibration points ({} frequencies x {} amplitudes x {} seed(s)){} and write {}",
        grid.len() * seeds.len(),
        grid.frequencies_hz.len(),
        grid.amplitudes_m.len(),
        seeds.len(),
        if served.is_empty() {
            String::new()
        } else {
            format!(
                ", then more amplitudes until {} prediction(s) lie inside the grid",
                served.len()
            )
        },
        a.out.display()
    )) {
        return Ok(());
    }
    if !served.is_empty() {
        return cover_run(&a, loaded, valid, &grid, &seeds, &served);
    }
    let bar = crate::output::Progress::new(
        (grid.len() * seeds.len()) as u64,
        "calibration points (DEM runs)",
    );
    let cal = match &a.tasks {
        None => planned
            .on_progress(&|| bar.inc())
            .run()
            .context("calibration")?,
        Some(dir) => {
            let then = format!("the run that finds them all writes {}", a.out.display());
            let shard = a.shard.as_deref();
            let what = "calibration points";
            let tasks = crate::validate_cmd::tasks_v3;
            match tasks(dir, shard, a.jobs, loaded, valid, &grid, &bar, what, &then)? {
                None => return Ok(()),
                Some((rows, _)) => Calibration::from_rows(
                    calibration::meta(loaded, valid, seeds.clone(), grid.cycles),
                    &grid,
                    &rows,
                )?,
            }
        }
    };
    bar.finish();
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
        "F = E/4X (N)",
        "Gamma",
    ]);
    let pm = pidlab_validate::render::pm;
    let rim = pidlab_calibrate::intensity::Rim::of_scene(&loaded.scene);
    for p in &cal.points {
        let peak_velocity = 2.0 * std::f64::consts::PI * p.frequency_hz * p.amplitude_m;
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
            sig(
                pidlab_calibrate::intensity::friction_equivalent_force_n(
                    p.energy_per_cycle_j.value,
                    p.amplitude_m,
                ),
                3,
            ),
            sig(rim.centrifugal_number(peak_velocity), 3),
        ]);
    }
    println!("{t}");
    println!(
        "F: the friction force that takes out E/cycle at X; Gamma: the centrifugal field at the \
         rim (r = {} m) over g at the peak stroke velocity 2 pi f X",
        sig(rim.radius_m, 4)
    );
    println!(
        "{} (scene {}, hash {}): {} points, intervals over {} ({} seed(s), {} cycles each); wrote {}",
        cal.meta.scene,
        cal.meta.scene_file,
        cal.meta.scene_hash,
        cal.points.len(),
        match cal.interval {
            calibration::IntervalSource::Cycles => "the steady cycles",
            calibration::IntervalSource::Seeds => "the seeds",
        },
        cal.meta.seeds.len(),
        cal.meta.cycles,
        a.out.display()
    );
    Ok(())
}

/// Refuses a calibration made on another device, particles, material, cavity or structure
/// than the scene's (over `aspects`), naming each difference; with `allow`, warns instead.
pub fn same_device(
    cal: &Calibration,
    cal_path: &std::path::Path,
    loaded: &pidlab_scene::LoadedScene,
    valid: &pidlab_scene::ValidScene,
    aspects: pidlab_calibrate::compatible::Aspects,
    allow: bool,
) -> Result<()> {
    let diffs = pidlab_calibrate::compatible::differences(cal, loaded, valid, aspects);
    if diffs.is_empty() {
        return Ok(());
    }
    let text = format!(
        "the calibration {} (made on {}) does not describe {}: {}",
        cal_path.display(),
        cal.meta.scene_file,
        loaded.file,
        pidlab_calibrate::compatible::describe(&diffs)
    );
    if allow {
        eprintln!("warning: {text} (used anyway: --allow-other-device)");
        Ok(())
    } else {
        anyhow::bail!("{text}; calibrate this scene, or pass --allow-other-device to use it anyway")
    }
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
    let checked = pidlab_scene::Scene::validated(base.clone(), &Default::default())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let valid = checked.valid();
    same_device(
        &cal,
        cal_path,
        base,
        valid,
        pidlab_calibrate::compatible::Aspects::ALL,
        a.allow_other_device,
    )?;
    let f_s = st.frequency_hz();
    let own = base.scene.excitation.as_ref().map(|e| e.kind);
    let mut cases: Vec<Case> = Vec::new();
    match own {
        Some(ExcitationKind::Harmonic) => cases.push(Case::harmonic(
            base.scene
                .excitation
                .as_ref()
                .and_then(|e| e.frequency_hz)
                .map_or(1.0, |f| f / f_s),
            f_s,
        )),
        Some(k) => cases.extend(Case::synthetic(k)),
        None => {}
    }
    if a.all_excitations {
        for k in [ExcitationKind::WhiteNoise, ExcitationKind::KanaiTajimi] {
            if own != Some(k) {
                cases.extend(Case::synthetic(k));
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
    let seeds = pidlab_scene::ensemble_seeds(seed0, a.seeds);
    let policy = crate::args::policy(a.extrapolate);
    let trust = if a.allow_other_device {
        pidlab_calibrate::compatible::Trust::AllowOtherDevice
    } else {
        pidlab_calibrate::compatible::Trust::SameDevice
    };
    let cleared = check::preflight(&checked, &cal, &cases, &seeds, policy, trust)
        .map_err(crate::args::above_grid_hint)?;
    if crate::output::dry_run_stops(format_args!(
        "run {} coupled DEM runs ({} excitations x {} seed(s)) against the calibration{}",
        cleared.runs(),
        cases.len(),
        seeds.len(),
        a.report
            .map_or(String::new(), |d| format!(" and write {}", d.display()))
    )) {
        return Ok(());
    }
    let bar = crate::output::Progress::new(cleared.runs() as u64, "coupled DEM runs");
    let rows = match a.tasks {
        None => check::check(base, &cal, cleared, &|| bar.inc())?,
        Some(dir) => {
            let (selection, jobs) = crate::args::shard_and_jobs(a.shard, 0)?;
            match pidlab_sweep::grid::calibration_check(
                dir,
                base,
                &cal,
                cleared,
                &selection,
                jobs,
                &|| bar.inc(),
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?
            {
                pidlab_sweep::grid::CalibrationCheck::Complete(rows) => rows,
                pidlab_sweep::grid::CalibrationCheck::Partial { done, total } => {
                    bar.finish();
                    eprintln!(
                        "{}: {done} of {total} coupled DEM runs done in {}; the same command \
                         without --shard, once every shard is done, writes the comparison",
                        scene.display(),
                        dir.display()
                    );
                    return Ok(());
                }
            }
        }
    };
    bar.finish();
    #[derive(serde::Serialize)]
    struct Out<'a> {
        scene: &'a str,
        scene_hash: String,
        calibration: String,
        calibration_scene_hash: &'a str,
        tolerance: f64,
        energy_tolerance: f64,
        rows: &'a [check::CheckRow],
    }
    let out = Out {
        scene: &base.scene.name,
        scene_hash: base.hash(),
        calibration: cal_path.display().to_string(),
        calibration_scene_hash: &cal.meta.scene_hash,
        tolerance: check::TOLERANCE,
        energy_tolerance: check::ENERGY_TOLERANCE,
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
    use pidlab_calibrate::check::{ENERGY_TOLERANCE, Resolution, TOLERANCE};
    use std::fmt::Write as _;
    let pm = pidlab_validate::render::pm;
    // An estimate as "value ± half-width".
    let est = |e: pidlab_validate::identify::Estimate, digits: usize| {
        format!("{}{}", sig(e.value, digits), pm(e.ci95))
    };
    let pct = |x: f64| format!("{:.0} %", 100.0 * x);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# The calibrated model against the coupled DEM: `{}`\n\nScene hash {scene_hash}; \
         calibration {} (made on `{}`, hash {}). DEM: mean over {} seed(s) ± the 95 % interval \
         of that mean. Calibrated: the linear SDOF-PID with the particles' coefficients by \
         time-domain equivalent linearisation on each seed's record (harmonic: the describing \
         function at the stroke amplitude; random: the Gaussian equivalent). Its u_rms should \
         lie within {:.0} % of the DEM's, and the particles' dissipation it implies, \
         n c_eq ∫ ẋ_d² dt, within {:.0} % of the DEM's energy audit (normal + tangential + \
         rolling).\n",
        base.scene.name,
        cal_path.display(),
        cal.meta.scene,
        cal.meta.scene_hash,
        rows.first().map_or(0, |r| r.seeds.len()),
        100.0 * TOLERANCE,
        100.0 * ENERGY_TOLERANCE,
    );
    let done: Vec<(usize, &pidlab_calibrate::check::CheckRow)> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.dem_error.is_none())
        .collect();
    let table = |s: &mut String, head: &[&str], body: Vec<Vec<String>>| {
        let _ = writeln!(s, "| {} |", head.join(" | "));
        let _ = writeln!(s, "|{}", "---|".repeat(head.len()));
        for r in body {
            let _ = writeln!(s, "| {} |", r.join(" | "));
        }
        s.push('\n');
    };
    let _ = writeln!(
        s,
        "## u_rms, and what it can tell\n\nBeside the calibrated model: the same model with \
         c = 0 (flywheel + m_eq, no particle damping), with c_eq × 0.5 and × 2, the paper's \
         coefficients, the flywheel alone (no particles at all) and the uncontrolled \
         structure. A row tells c_eq from zero only when the c = 0 model misses the DEM by \
         more than {:.0} %.\n",
        100.0 * TOLERANCE
    );
    table(
        &mut s,
        &[
            "#",
            "excitation",
            "u_rms DEM (m)",
            "calibrated",
            "calibrated/DEM",
            "within",
            "c = 0 / DEM",
            "c × 0.5 / DEM",
            "c × 2 / DEM",
            "tells c_eq from 0",
            "paper",
            "flywheel alone",
            "uncontrolled",
        ],
        rows.iter()
            .enumerate()
            .map(|(k, r)| match &r.dem_error {
                Some(e) => {
                    let mut v = vec![
                        (k + 1).to_string(),
                        r.case.label.clone(),
                        format!("DEM stopped: {}", e.replace('|', "/")),
                    ];
                    v.extend(std::iter::repeat_n(String::new(), 10));
                    v
                }
                None => vec![
                    (k + 1).to_string(),
                    r.case.label.clone(),
                    est(r.u_rms_dem_m, 4),
                    sig(r.u_rms_calibrated_m, 4),
                    est(r.calibrated_over_dem, 3),
                    if r.within_tolerance { "yes" } else { "NO" }.into(),
                    sig(r.sensitivity.no_damping_over_dem, 3),
                    sig(r.sensitivity.half_c_over_dem, 3),
                    sig(r.sensitivity.double_c_over_dem, 3),
                    match r.sensitivity.resolution {
                        Resolution::Informative => "yes".into(),
                        Resolution::NotInformative => "not informative".into(),
                    },
                    sig(r.u_rms_paper_m, 4),
                    sig(r.u_rms_flywheel_alone_m, 4),
                    sig(r.u_rms_uncontrolled_m, 4),
                ],
            })
            .collect(),
    );
    let _ = writeln!(
        s,
        "## The particles' dissipation: the verdict that scales with c_eq\n\nThe DEM's \
         dissipation by the particles' contacts over the record (all PIDs) against the \
         calibrated model's n c_eq ∫ ẋ_d² dt (± from c_eq's own 95 % interval), and what \
         c_eq × 0.5 and × 2 would have given.\n"
    );
    table(
        &mut s,
        &[
            "#",
            "excitation",
            "DEM (J)",
            "share of the ground's work",
            "calibrated (J)",
            "calibrated/DEM",
            "within",
            "c × 0.5 / DEM",
            "c × 2 / DEM",
        ],
        done.iter()
            .map(|(k, r)| {
                let e = &r.energy;
                vec![
                    (k + 1).to_string(),
                    r.case.label.clone(),
                    est(e.dem_j, 3),
                    format!("{:.1} %", 100.0 * e.particle_share_of_input),
                    format!("{}{}", sig(e.calibrated_j, 3), pm(e.calibrated_ci95_j)),
                    est(e.calibrated_over_dem, 3),
                    if e.within_tolerance { "yes" } else { "NO" }.into(),
                    sig(e.half_c_over_dem, 3),
                    sig(e.double_c_over_dem, 3),
                ]
            })
            .collect(),
    );
    let _ = writeln!(
        s,
        "## Stroke, peaks and the coefficients\n\nx_d of one PID; the weight of the \
         prediction below and above the calibrated amplitudes (below, the smallest \
         amplitude's row holds; above, the top row is held and the row says `clamped` beyond \
         {:.0} %).\n",
        100.0 * pidlab_calibrate::calibration::ABOVE_GRID_LIMIT
    );
    table(
        &mut s,
        &[
            "#",
            "excitation",
            "x_d rms DEM (m)",
            "calibrated",
            "calibrated/DEM",
            "x_d peak DEM (m)",
            "calibrated",
            "u_peak DEM (m)",
            "calibrated",
            "paper",
            "uncontrolled",
            "c_eq (N s/m)",
            "m_eq (kg)",
            "σ_xd (m)",
            "weight below / above grid",
        ],
        done.iter()
            .map(|(k, r)| {
                vec![
                    (k + 1).to_string(),
                    r.case.label.clone(),
                    est(r.xd_rms_dem_m, 4),
                    sig(r.xd_rms_calibrated_m, 4),
                    est(r.xd_calibrated_over_dem, 3),
                    est(r.xd_peak_dem_m, 4),
                    sig(r.xd_peak_calibrated_m, 4),
                    est(r.u_peak_dem_m, 4),
                    sig(r.u_peak_calibrated_m, 4),
                    sig(r.u_peak_paper_m, 4),
                    sig(r.u_peak_uncontrolled_m, 4),
                    format!("{}{}", sig(r.c_eq_n_s_per_m, 4), pm(r.c_eq_ci95_n_s_per_m)),
                    sig(r.m_eq_kg, 4),
                    sig(r.sigma_xd_m, 3),
                    format!(
                        "{} / {}{}",
                        pct(r.weight_below_grid),
                        pct(r.weight_above_grid),
                        if r.extrapolated {
                            " (extrapolated)"
                        } else if r.clamped {
                            " (clamped)"
                        } else {
                            ""
                        }
                    ),
                ]
            })
            .collect(),
    );
    let names = |f: &dyn Fn(&pidlab_calibrate::check::CheckRow) -> bool| -> Vec<String> {
        done.iter()
            .filter(|(_, r)| f(r))
            .map(|(_, r)| r.case.label.clone())
            .collect()
    };
    let stopped: Vec<String> = rows
        .iter()
        .filter(|r| r.dem_error.is_some())
        .map(|r| r.case.label.clone())
        .collect();
    if !stopped.is_empty() {
        let _ = writeln!(
            s,
            "The DEM stopped (outside the softened contact's validity) for: {}.\n",
            stopped.join(", ")
        );
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            ".".to_string()
        } else {
            format!(": {}.", v.join(", "))
        }
    };
    let out = names(&|r| !r.within_tolerance);
    let informative = names(&|r| r.sensitivity.resolution == Resolution::Informative);
    let energy_out = names(&|r| !r.energy.within_tolerance);
    let n = done.len();
    let _ = writeln!(
        s,
        "u_rms: {} of {n} excitations the DEM finished are within {:.0} %{}\n\n\
         What that tests: {} of {n} rows can tell c_eq from zero{}\n\n\
         The particles' dissipation: {} of {n} within {:.0} %{}",
        n - out.len(),
        100.0 * TOLERANCE,
        if out.is_empty() {
            ".".to_string()
        } else {
            format!("; outside: {}.", out.join(", "))
        },
        informative.len(),
        if informative.is_empty() {
            " (on every other row the model without particle damping agrees as well: \
             the u_rms agreement there tests m_eq and the inertance, not c_eq)."
                .to_string()
        } else {
            list(&informative)
        },
        n - energy_out.len(),
        100.0 * ENERGY_TOLERANCE,
        if energy_out.is_empty() {
            ".".to_string()
        } else {
            format!("; outside: {}.", energy_out.join(", "))
        },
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

/// `calibrate --cover`: the grid calibrated, then extended until its predictions lie inside.
fn cover_run(
    a: &CalibrateArgs,
    loaded: &pidlab_scene::LoadedScene,
    valid: &pidlab_scene::ValidScene,
    grid: &Grid,
    seeds: &[u64],
    served: &[pidlab_calibrate::cover::Served],
) -> Result<()> {
    // The number of grids is not known ahead: a bar for each (each extension calibrates the
    // whole grid again).
    let bar: std::sync::Mutex<Option<crate::output::Progress>> = std::sync::Mutex::new(None);
    let round = std::sync::atomic::AtomicUsize::new(0);
    let started = |g: &Grid| {
        let k = round.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if let Ok(mut b) = bar.lock() {
            if let Some(old) = b.take() {
                old.finish();
            }
            *b = Some(crate::output::Progress::new(
                (g.len() * seeds.len()) as u64,
                &format!(
                    "calibration points (DEM runs), grid {k}: {} amplitudes",
                    g.amplitudes_m.len()
                ),
            ));
        }
    };
    let inc = || {
        if let Ok(b) = bar.lock()
            && let Some(b) = b.as_ref()
        {
            b.inc();
        }
    };
    let c = pidlab_calibrate::cover::cover(loaded, valid, grid, seeds, served, &started, &inc)
        .context("calibration with --cover")?;
    if let Ok(mut b) = bar.lock()
        && let Some(b) = b.take()
    {
        b.finish();
    }
    c.calibration.write(&a.out)?;
    if a.json {
        return print_json(&c.calibration);
    }
    let mut t = table(&["prediction", "sigma_xd (m)", "weight below", "weight above"]);
    for r in &c.coverage {
        t.add_row(vec![
            r.label.clone(),
            sig(r.sigma_xd_m, 3),
            format!("{:.1} %", 100.0 * r.weight_below_grid),
            format!("{:.1} %", 100.0 * r.weight_above_grid),
        ]);
    }
    println!("{t}");
    println!(
        "amplitudes (m): {}; wrote {}",
        c.grids_m
            .iter()
            .map(|g| g.iter().map(|x| sig(*x, 2)).collect::<Vec<_>>().join(", "))
            .collect::<Vec<_>>()
            .join(" → "),
        a.out.display()
    );
    Ok(())
}

/// Arguments of `pidlab design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// A coupled scene: its structure, its device (the starting point) and its motion.
    pub(crate) scene: PathBuf,
    /// The γ_U = σ_u/σ_u,uncontrolled to reach (0 < G < 1): the stationary objective.
    #[arg(long, value_parser = finite, required_unless_present = "suite")]
    pub(crate) target_gamma_u: Option<f64>,
    /// Design on a record suite instead (a records index, docs/scenes.md "Records index"): the
    /// peak drift at --percentile over its records, scaled by --suite-pga-m-per-s2 or
    /// --suite-sa-m-per-s2, within --stroke-limit-m and --force-limit-n.
    #[arg(long, value_name = "INDEX.csv", conflicts_with_all = ["target_gamma_u", "s0"])]
    pub(crate) suite: Option<PathBuf>,
    /// With --suite: how many of its records (the FEMA P695 far-field set has 44 components).
    #[arg(long, default_value_t = 44, requires = "suite")]
    pub(crate) suite_count: usize,
    /// With --suite: every record scaled to this peak ground acceleration. m/s².
    #[arg(long, value_parser = finite, requires = "suite", conflicts_with = "suite_sa_m_per_s2")]
    pub(crate) suite_pga_m_per_s2: Option<f64>,
    /// With --suite: every record scaled to this 5 %-damped pseudo-spectral acceleration at
    /// the structure's period. m/s².
    #[arg(long, value_parser = finite, requires = "suite")]
    pub(crate) suite_sa_m_per_s2: Option<f64>,
    /// With --suite: the peak drift not to exceed at --percentile. m.
    #[arg(long, value_parser = finite, requires = "suite")]
    pub(crate) target_peak_drift_m: Option<f64>,
    /// With --suite: the percentile the peak drift is held at (50 or 84).
    #[arg(long, default_value_t = 84, requires = "suite")]
    pub(crate) percentile: u32,
    /// With --suite: the peak stroke |x_d| allowed on every record (the screw's travel). m.
    #[arg(long, value_parser = finite, requires = "suite")]
    pub(crate) stroke_limit_m: Option<f64>,
    /// With --suite: the peak axial force of one PID allowed on every record. N.
    #[arg(long, value_parser = finite, requires = "suite")]
    pub(crate) force_limit_n: Option<f64>,
    /// With --suite: hold the design at the lower ends of c_eq's and m_eq's 95 % intervals.
    #[arg(long, requires = "suite")]
    pub(crate) robust: bool,
    /// With --suite: confirming coupled DEM runs on the suite's first N records (≥ 1).
    #[arg(long, default_value_t = 3, requires = "suite")]
    pub(crate) confirm_records: usize,
    /// Calibrations of the shot sizes the design may use, the scene's own particles first
    /// (repeatable; default: calibrate the scene now).
    #[arg(long = "calibration", value_name = "CAL.json")]
    pub(crate) calibrations: Vec<PathBuf>,
    /// The one-sided density S0 of the ground acceleration, m²/s³ (default: the scene's
    /// white-noise or Kanai–Tajimi motion).
    #[arg(long, value_parser = finite)]
    pub(crate) s0: Option<f64>,
    /// Skip the confirming coupled DEM runs.
    #[arg(long)]
    pub(crate) no_confirm: bool,
    /// Confirming coupled DEM runs: the scene's seed and the N − 1 after it, each its own packing and, for a
    /// synthetic motion, its own record; the report gives γ_U's mean over them with its 95 %
    /// interval (at least 2 for an interval: one record's γ_U scatters about the stationary one).
    #[arg(long, default_value_t = 3)]
    pub(crate) confirm_seeds: u64,
    /// Realisations of the scene's synthetic motion (each as long as the scene's) on which the
    /// calibrated model gives the spread of one record's γ_U about the stationary prediction
    /// (0: none).
    #[arg(long, default_value_t = 200)]
    pub(crate) scatter_records: usize,
    /// Write design.toml (the scene with the design) and design.json into DIR.
    #[arg(long, value_name = "DIR")]
    pub(crate) out: Option<PathBuf>,
    /// Let candidates whose stroke puts more than 5 % of its weight above the calibrated
    /// amplitudes (the top row held there) be designs, the chosen one marked `extrapolated`;
    /// by default they are left out.
    #[arg(long)]
    pub(crate) extrapolate: bool,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) sets: Vec<String>,
    /// Print design.json on stdout.
    #[arg(long)]
    pub(crate) json: bool,
}

pub fn design(a: DesignArgs) -> Result<()> {
    use pidlab_calibrate::design;
    if let Some(g) = a.target_gamma_u
        && !(g > 0.0 && g < 1.0)
    {
        anyhow::bail!("--target-gamma-u = {g} is out of range: allowed 0 < G < 1");
    }
    let scene = crate::run_cmd::load_scene(&a.scene, &a.sets, false)?;
    let (loaded, valid) = (scene.loaded(), scene.valid());
    pidlab_run::OutputPaths::new()
        .input("scene", &a.scene)
        .folder("--out", a.out.as_deref())
        .check()?;
    // A suite is read (every record, and the goal) before any work.
    let suite = crate::suite_cmd::read(&a)?;
    if !a.no_confirm && a.confirm_seeds == 0 {
        anyhow::bail!("--confirm-seeds = 0 is out of range: allowed >= 1 (or --no-confirm)");
    }
    let t0 = std::time::Instant::now();
    // Each shot size's calibration must be of this scene's device, material, cavity and
    // structure (its particles are the shot size's own).
    let read: Vec<Calibration> = a
        .calibrations
        .iter()
        .map(|p| Calibration::read(p).map_err(anyhow::Error::from))
        .collect::<Result<_>>()?;
    for (c, p) in read.iter().zip(&a.calibrations) {
        same_device(
            c,
            p,
            loaded,
            valid,
            pidlab_calibrate::compatible::Aspects::SPECIES,
            false,
        )?;
    }
    let (f, x) = calibration::default_grid(loaded, valid);
    let grid = Grid::new(f, x, 4)?;
    let calibrate_runs = if read.is_empty() { grid.len() } else { 0 };
    let confirm_runs = match (&suite, a.no_confirm) {
        (_, true) => 0,
        (Some(s), false) => a.confirm_records.min(s.len()) as u64,
        (None, false) => a.confirm_seeds,
    };
    if crate::output::dry_run_stops(format_args!(
        "run {calibrate_runs} calibration points, search the design, and confirm it with \
         {confirm_runs} coupled DEM run(s){}",
        a.out
            .as_ref()
            .map_or(String::new(), |d| format!("; write {}", d.display()))
    )) {
        return Ok(());
    }
    let species: Vec<Calibration> = if read.is_empty() {
        let bar = crate::output::Progress::new(grid.len() as u64, "calibration points (DEM runs)");
        let c = pidlab_calibrate::calibrate(loaded, valid, &grid, &[valid.sim.seed], &|| bar.inc())
            .context("calibrating the scene")?;
        bar.finish();
        vec![c]
    } else {
        read
    };
    if let Some(suite) = suite {
        return crate::suite_cmd::run(&a, &scene, &species, suite, t0);
    }
    let target_gamma_u = a
        .target_gamma_u
        .ok_or_else(|| anyhow::anyhow!("give --target-gamma-u G or --suite INDEX.csv"))?;
    let mut search = design::Design::for_target(target_gamma_u).species(&species);
    match a.s0 {
        Some(s0) if s0 > 0.0 => {
            search = search.spectrum(pidlab_model::history::GroundSpectrum::WhiteNoise { s0 })
        }
        Some(s0) => anyhow::bail!("--s0 = {s0} is out of range: allowed > 0 (m²/s³)"),
        None if pidlab_calibrate::linearise::scene_spectrum(loaded, valid).is_none() => {
            anyhow::bail!(
                "{}: excitation.kind is not white-noise or kanai-tajimi; give --s0",
                a.scene.display()
            )
        }
        None => {}
    }
    if a.extrapolate {
        search = search.extrapolate();
    }
    let d = search
        .search(&scene)
        .map_err(crate::args::above_grid_hint)?;
    let changes = design::design_changes(&d.chosen, &species);
    let variant = loaded
        .with_changes(&changes)
        .context("the design as a scene")?;
    let scatter = design::record_scatter(&variant, &species, &d.chosen, a.scatter_records)?;
    // A design outside the DEM's validity (its guard stops a run) is reported as such.
    let (confirmed, confirm_error) = if a.no_confirm {
        (None, None)
    } else {
        variant
            .validate()
            .context("the design as a scene (its particles may not fit the cavity)")?;
        let bar = crate::output::Progress::new(a.confirm_seeds, "confirming coupled DEM runs");
        let r = d
            .confirm(&scene)
            .seeds(a.confirm_seeds)
            .on_progress(&|| bar.inc())
            .run()?;
        bar.finish();
        match r {
            design::Confirmation::Confirmed(c) => (Some(c), None),
            design::Confirmation::BeyondTheDem { reason } => (None, Some(reason)),
        }
    };
    finish_design(
        &a,
        loaded,
        &d,
        &changes,
        &variant,
        scatter,
        confirmed,
        confirm_error,
        t0,
    )
}

/// Writes a design's scene (design.toml) and report (design.json) into `dir`.
pub fn write_design(
    dir: &std::path::Path,
    scene: &str,
    report: &impl serde::Serialize,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    std::fs::write(dir.join("design.toml"), scene)?;
    std::fs::write(
        dir.join("design.json"),
        serde_json::to_string_pretty(report)?,
    )?;
    Ok(())
}

/// Writes and prints a design and its confirmation (or why the DEM could not confirm it).
#[allow(clippy::too_many_arguments)]
fn finish_design(
    a: &DesignArgs,
    loaded: &pidlab_scene::LoadedScene,
    d: &pidlab_calibrate::design::Design,
    changes: &[pidlab_scene::Change],
    variant: &pidlab_scene::LoadedScene,
    record_scatter: Option<pidlab_calibrate::design::RecordScatter>,
    confirmed: Option<pidlab_calibrate::design::Confirmed>,
    confirm_error: Option<String>,
    t0: std::time::Instant,
) -> Result<()> {
    use pidlab_calibrate::design;
    #[derive(serde::Serialize)]
    struct Out<'a> {
        scene: &'a str,
        scene_hash: String,
        #[serde(flatten)]
        design: &'a design::Design,
        scene_keys: Vec<String>,
        record_scatter: Option<pidlab_calibrate::design::RecordScatter>,
        confirmed: Option<pidlab_calibrate::design::Confirmed>,
        confirm_error: Option<String>,
        wall_time_s: f64,
    }
    let out = Out {
        scene: &loaded.scene.name,
        scene_hash: loaded.hash(),
        design: d,
        scene_keys: changes.iter().flat_map(|c| c.labels()).collect(),
        record_scatter,
        confirmed,
        confirm_error,
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    if let Some(dir) = &a.out {
        write_design(dir, &variant.text, &out)?;
    }
    if a.json {
        return print_json(&out);
    }
    let c = &d.chosen;
    let mut t = table(&["", "scene's device", "design"]);
    let b = &d.baseline;
    for (k, x, y) in [
        (
            "flywheel mass (kg, one PID)",
            sig(b.hardware.flywheel_mass_kg, 4),
            sig(c.hardware.flywheel_mass_kg, 4),
        ),
        (
            "series stiffness (N/m)",
            sig(b.hardware.series_stiffness_n_per_m, 4),
            sig(c.hardware.series_stiffness_n_per_m, 4),
        ),
        (
            "particles per species",
            format!("{:?}", b.hardware.counts),
            format!("{:?}", c.hardware.counts),
        ),
        (
            "added mass, all PIDs (kg)",
            sig(b.hardware.added_mass_kg, 4),
            sig(c.hardware.added_mass_kg, 4),
        ),
        (
            "inertance, one PID (kg)",
            sig(b.hardware.inertance_kg, 4),
            sig(c.hardware.inertance_kg, 4),
        ),
        (
            "gamma_u predicted (stationary)",
            sig(b.predicted.gamma_u, 4),
            sig(c.predicted.gamma_u, 4),
        ),
        (
            "c_eq (N s/m, one PID)",
            sig(b.predicted.coefficients.c_eq_n_s_per_m, 4),
            sig(c.predicted.coefficients.c_eq_n_s_per_m, 4),
        ),
        (
            "stroke sigma_xd (m)",
            sig(b.predicted.sigma_xd_m, 4),
            sig(c.predicted.sigma_xd_m, 4),
        ),
        (
            "Rayleigh weight below / above the calibration",
            format!(
                "{:.0} % / {:.0} %",
                100.0 * b.predicted.coefficients.weight_below_grid,
                100.0 * b.predicted.coefficients.weight_above_grid
            ),
            format!(
                "{:.0} % / {:.0} %{}",
                100.0 * c.predicted.coefficients.weight_below_grid,
                100.0 * c.predicted.coefficients.weight_above_grid,
                if d.extrapolated {
                    " (extrapolated)"
                } else {
                    ""
                }
            ),
        ),
    ] {
        t.add_row(vec![k.to_string(), x, y]);
    }
    println!("{t}");
    if d.left_outside_grid > 0 {
        println!(
            "{} of {} candidates were left out: their stroke puts more than 5 % of its weight \
             above the calibrated amplitudes (--extrapolate admits them; a calibration reaching \
             further covers them)",
            d.left_outside_grid, d.evaluated
        );
    }
    println!(
        "target gamma_u {}: {} ({} candidates evaluated)",
        d.target_gamma_u,
        if d.reached {
            "reached at the least added mass".to_string()
        } else {
            format!(
                "NOT reachable with this device's parameters; the best reachable is {:.4}",
                c.predicted.gamma_u
            )
        },
        d.evaluated
    );
    if let Some(r) = &out.record_scatter {
        println!(
            "one record's gamma_u (calibrated model on {} realisations of {} s): mean {:.4}, \
             std {:.3}, 5-50-95 % {:.3} / {:.3} / {:.3}, above 1 on {:.0} %",
            r.records,
            r.duration_s,
            r.mean,
            r.std,
            r.percentiles_5_50_95[0],
            r.percentiles_5_50_95[1],
            r.percentiles_5_50_95[2],
            100.0 * r.fraction_above_one
        );
    }
    if let Some(e) = &out.confirm_error {
        let why = if e.contains("overlap guard") {
            "; the design lies outside the DEM's validity for this material, and its prediction \
             rests on clamped coefficients (see the Rayleigh weight outside the calibration)"
        } else {
            ""
        };
        println!("NOT confirmed: the coupled DEM of the design stopped ({e}){why}");
    }
    if let Some(cf) = &out.confirmed {
        let est = |e: &pidlab_validate::identify::Estimate| {
            if e.ci95.is_finite() {
                format!("{:.4} ± {:.2}", e.value, e.ci95)
            } else {
                format!("{:.4}", e.value)
            }
        };
        println!(
            "confirmed by the coupled DEM ({} seed(s), {} s simulated each, {:.0} s wall in all): \
             gamma_u DEM {}, calibrated model on the same records {} (calibrated/DEM {}), paper's \
             model {}; gamma_u predicted (stationary) {:.4}",
            cf.seeds.len(),
            cf.duration_s,
            cf.wall_time_s,
            est(&cf.gamma_u_dem),
            est(&cf.gamma_u_calibrated_on_record),
            est(&cf.calibrated_over_dem),
            est(&cf.gamma_u_paper_on_record),
            d.chosen.predicted.gamma_u,
        );
    }
    Ok(())
}
