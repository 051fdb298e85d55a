//! `pidlab design SCENE --suite INDEX.csv …`: the design on a record suite
//! (`pidlab_calibrate::suite`), its tables and files.

use crate::calibrate_cmd::DesignArgs;
use crate::output::{print_json, sig, table};
use anyhow::{Context, Result};
use pidlab_calibrate::Calibration;
use pidlab_calibrate::suite::{self, Goal, Percentile, Scaling};
use pidlab_model::ground::Record;
use std::path::PathBuf;

/// A suite as asked for, read and checked before any work.
pub struct SuiteInput {
    records: Vec<(String, PathBuf, Record)>,
    scaling: Scaling,
    goal: Goal,
}

impl SuiteInput {
    /// How many records.
    pub fn len(&self) -> usize {
        self.records.len()
    }
}

/// The suite `--suite` names (`None` without it): every flag checked and every record read.
pub fn read(a: &DesignArgs) -> Result<Option<SuiteInput>> {
    let Some(index) = &a.suite else {
        return Ok(None);
    };
    let positive = |flag: &str, v: Option<f64>| -> Result<Option<f64>> {
        match v {
            Some(x) if x.is_nan() || x <= 0.0 => {
                anyhow::bail!("{flag} = {x} is out of range: allowed > 0")
            }
            v => Ok(v),
        }
    };
    let drift = positive("--target-peak-drift-m", a.target_peak_drift_m)?.ok_or_else(|| {
        anyhow::anyhow!("--suite needs --target-peak-drift-m D (the peak drift to stay under, m)")
    })?;
    let scaling = match (
        positive("--suite-pga-m-per-s2", a.suite_pga_m_per_s2)?,
        positive("--suite-sa-m-per-s2", a.suite_sa_m_per_s2)?,
    ) {
        (Some(p), None) => Scaling::Pga { peak_m_per_s2: p },
        (None, Some(sa)) => Scaling::SpectralAcceleration { sa_m_per_s2: sa },
        _ => anyhow::bail!(
            "--suite needs one intensity: --suite-pga-m-per-s2 A (peak ground acceleration) or \
             --suite-sa-m-per-s2 S (5 %-damped Sa at the structure's period), m/s²"
        ),
    };
    let percentile = match a.percentile {
        50 => Percentile::Median,
        84 => Percentile::P84,
        p => anyhow::bail!("--percentile = {p} is out of range: allowed 50 or 84"),
    };
    if !a.no_confirm && a.confirm_records == 0 {
        anyhow::bail!("--confirm-records = 0 is out of range: allowed >= 1 (or --no-confirm)");
    }
    let goal = Goal {
        peak_drift_m: drift,
        percentile,
        stroke_limit_m: positive("--stroke-limit-m", a.stroke_limit_m)?,
        force_limit_n: positive("--force-limit-n", a.force_limit_n)?,
        robust: a.robust,
    };
    let records = pidlab_calibrate::check::read_records(index, a.suite_count)?;
    Ok(Some(SuiteInput {
        records,
        scaling,
        goal,
    }))
}

/// Searches, confirms and reports the suite design.
pub fn run(
    a: &DesignArgs,
    scene: &pidlab_scene::Scene,
    species: &[Calibration],
    input: SuiteInput,
    t0: std::time::Instant,
) -> Result<()> {
    let first = species
        .first()
        .ok_or_else(|| anyhow::anyhow!("a design needs at least one calibration"))?;
    let structure = pidlab_calibrate::linearise::pid_of(first)?.structure;
    let records = suite::scale_suite(input.records, input.scaling, &structure)?;
    let space = pidlab_calibrate::design::Space::default();
    let bar = crate::output::Progress::new(
        suite::candidates(species, &space) as u64,
        &format!("candidate designs, each on {} records", records.len()),
    );
    let loaded = scene.loaded();
    let d = suite::search_suite(
        scene,
        species,
        records,
        input.scaling,
        input.goal,
        &space,
        crate::args::policy(a.extrapolate),
        &|| bar.inc(),
    )?;
    bar.finish();
    let h = &d.chosen.hardware;
    let changes = pidlab_calibrate::design::hardware_changes(
        h.flywheel_mass_kg,
        h.series_stiffness_n_per_m,
        &h.counts,
        species,
    );
    let variant = loaded
        .with_changes(&changes)
        .context("the design as a scene")?;
    let confirmed = if a.no_confirm {
        None
    } else {
        variant
            .validate()
            .context("the design as a scene (its particles may not fit the cavity)")?;
        let n = a.confirm_records.min(d.suite.len());
        let bar = crate::output::Progress::new(n as u64, "confirming coupled DEM runs");
        let c = suite::confirm_suite(&variant, species, &d.chosen, &d.suite[..n], &|| bar.inc())?;
        bar.finish();
        Some(c)
    };
    #[derive(serde::Serialize)]
    struct Out<'a> {
        scene: &'a str,
        scene_hash: String,
        #[serde(flatten)]
        design: &'a suite::SuiteDesign,
        scene_keys: Vec<String>,
        confirmed: Option<Vec<suite::ConfirmedRecord>>,
        wall_time_s: f64,
    }
    let out = Out {
        scene: &loaded.scene.name,
        scene_hash: loaded.hash(),
        design: &d,
        scene_keys: changes.iter().flat_map(|c| c.labels()).collect(),
        confirmed,
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    if let Some(dir) = &a.out {
        crate::calibrate_cmd::write_design(dir, &variant.text, &out)?;
    }
    if a.json {
        return print_json(&out);
    }
    let (b, c) = (&d.baseline, &d.chosen);
    let p = d.goal.percentile;
    let mut t = table(&["", "scene's device", "design", "uncontrolled"]);
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    for (k, x, y, z) in [
        (
            "flywheel mass (kg, one PID)",
            sig(b.hardware.flywheel_mass_kg, 4),
            sig(c.hardware.flywheel_mass_kg, 4),
            String::new(),
        ),
        (
            "series stiffness (N/m)",
            sig(b.hardware.series_stiffness_n_per_m, 4),
            sig(c.hardware.series_stiffness_n_per_m, 4),
            String::new(),
        ),
        (
            "particles per species",
            format!("{:?}", b.hardware.counts),
            format!("{:?}", c.hardware.counts),
            String::new(),
        ),
        (
            "added mass, all PIDs (kg)",
            sig(b.hardware.added_mass_kg, 4),
            sig(c.hardware.added_mass_kg, 4),
            String::new(),
        ),
        (
            "peak drift, median (m)",
            sig(b.score.peak_drift_median_m, 4),
            sig(c.score.peak_drift_median_m, 4),
            sig(c.score.uncontrolled_median_m, 4),
        ),
        (
            "peak drift, 84th percentile (m)",
            sig(b.score.peak_drift_p84_m, 4),
            sig(c.score.peak_drift_p84_m, 4),
            sig(c.score.uncontrolled_p84_m, 4),
        ),
        (
            "suite mean-square ratio (Σu²/Σu0²)",
            sig(b.score.suite_mean_square_ratio, 4),
            sig(c.score.suite_mean_square_ratio, 4),
            String::new(),
        ),
        (
            "mean of per-record mean-square ratios",
            sig(b.score.mean_of_mean_square_ratios, 4),
            sig(c.score.mean_of_mean_square_ratios, 4),
            String::new(),
        ),
        (
            "largest peak stroke (m)",
            sig(b.score.max_stroke_m, 4),
            sig(c.score.max_stroke_m, 4),
            String::new(),
        ),
        (
            "largest peak force, one PID (N)",
            sig(b.score.max_force_n, 4),
            sig(c.score.max_force_n, 4),
            String::new(),
        ),
        (
            "records above the calibration",
            b.score.records_above_grid.to_string(),
            c.score.records_above_grid.to_string(),
            String::new(),
        ),
    ] {
        t.add_row(vec![k.to_string(), x, y, z]);
    }
    println!("{t}");
    let target = d.goal.peak_drift_m;
    println!(
        "{} records scaled to {}; target: peak drift at the {} percentile <= {} m{}{}: {} ({} \
         candidates evaluated{})",
        d.suite.len(),
        match d.scaling {
            Scaling::Pga { peak_m_per_s2 } => format!("PGA {peak_m_per_s2} m/s²"),
            Scaling::SpectralAcceleration { sa_m_per_s2 } =>
                format!("Sa(T1, 5 %) {sa_m_per_s2} m/s²"),
        },
        match p {
            Percentile::Median => "50th",
            Percentile::P84 => "84th",
        },
        target,
        d.goal
            .stroke_limit_m
            .map_or(String::new(), |s| format!(", stroke <= {s} m")),
        d.goal
            .force_limit_n
            .map_or(String::new(), |f| format!(", force <= {f} N")),
        if d.reached {
            "reached at the least added mass".to_string()
        } else if d.within_limits {
            format!(
                "NOT reachable within the limits; the least drift within them is {:.4} m ({})",
                c.score.peak_drift_m(p),
                pct(c.score.peak_drift_m(p) / target - 1.0)
            )
        } else {
            "NOT reachable: no candidate is within the limits; the least drift is shown".into()
        },
        d.evaluated,
        if d.left_outside_grid > 0 {
            format!(
                "; {} left out as above the calibrated amplitudes on some record",
                d.left_outside_grid
            )
        } else {
            String::new()
        },
    );
    if d.goal.robust {
        println!("robust: every response at the lower ends of c_eq's and m_eq's 95 % intervals");
    }
    if let Some(cf) = &out.confirmed {
        let mut t = table(&[
            "record",
            "peak drift DEM (m)",
            "calibrated",
            "calibrated/DEM",
            "peak stroke DEM (m)",
            "calibrated",
            "uncontrolled peak drift (m)",
        ]);
        for r in cf {
            match &r.dem_error {
                Some(e) => t.add_row(vec![r.id.clone(), format!("DEM stopped: {e}")]),
                None => t.add_row(vec![
                    r.id.clone(),
                    sig(r.peak_drift_dem_m, 4),
                    sig(r.peak_drift_calibrated_m, 4),
                    sig(r.calibrated_over_dem, 4),
                    sig(r.stroke_peak_dem_m, 4),
                    sig(r.stroke_peak_calibrated_m, 4),
                    sig(r.uncontrolled_peak_drift_m, 4),
                ]),
            };
        }
        println!("{t}");
    }
    if let Some(dir) = &a.out {
        println!("wrote {}: design.toml, design.json", dir.display());
    }
    Ok(())
}
