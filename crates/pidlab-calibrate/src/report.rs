//! The check's report (`compare --calibration … --report DIR`): comparison.md, the rows as
//! markdown with their verdicts, and comparison.svg.

use crate::Calibration;
use crate::calibration::Error;
use pidlab_plot::sig;

/// comparison.json of a check: the scene and calibration it held, its tolerances and rows.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckReport<'a> {
    /// The scene's name.
    pub scene: &'a str,
    /// The hash of the scene's text.
    pub scene_hash: String,
    /// The calibration's file.
    pub calibration: String,
    /// The hash of the scene the calibration was made on.
    pub calibration_scene_hash: &'a str,
    /// The u_rms tolerance ([`crate::check::TOLERANCE`]).
    pub tolerance: f64,
    /// The dissipation tolerance ([`crate::check::ENERGY_TOLERANCE`]).
    pub energy_tolerance: f64,
    /// One row per case.
    pub rows: &'a [crate::check::CheckRow],
    #[serde(skip)]
    base: &'a pidlab_scene::LoadedScene,
    #[serde(skip)]
    cal_path: &'a std::path::Path,
    #[serde(skip)]
    cal: &'a Calibration,
}

impl<'a> CheckReport<'a> {
    /// The report of a check of `cal` (read from `cal_path`) on `base`.
    pub fn of(
        base: &'a pidlab_scene::LoadedScene,
        cal_path: &'a std::path::Path,
        cal: &'a Calibration,
        rows: &'a [crate::check::CheckRow],
    ) -> Self {
        Self {
            scene: &base.scene.name,
            scene_hash: base.hash(),
            calibration: cal_path.display().to_string(),
            calibration_scene_hash: &cal.meta.scene_hash,
            tolerance: crate::check::TOLERANCE,
            energy_tolerance: crate::check::ENERGY_TOLERANCE,
            rows,
            base,
            cal_path,
            cal,
        }
    }

    /// comparison.md ([`markdown`]).
    pub fn markdown(&self) -> String {
        markdown(
            &self.scene_hash,
            self.base,
            self.cal_path,
            self.cal,
            self.rows,
        )
    }

    /// Writes comparison.md, comparison.json and comparison.svg into `dir` (created if
    /// missing); the file names.
    pub fn write(&self, dir: &std::path::Path) -> Result<[&'static str; 3], Error> {
        let io = crate::calibration::io_at;
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let md = dir.join("comparison.md");
        std::fs::write(&md, self.markdown()).map_err(io(&md))?;
        let json = dir.join("comparison.json");
        let text = serde_json::to_string_pretty(self).expect("a report serialises");
        std::fs::write(&json, text).map_err(io(&json))?;
        figure(&dir.join("comparison.svg"), self.scene, self.rows)?;
        Ok(["comparison.md", "comparison.json", "comparison.svg"])
    }
}

/// comparison.md of a check: the scene and calibration it held, one row per case with the
/// DEM's, the calibrated, the paper's and the uncontrolled u_rms and peaks, the strokes, the
/// energy verdict with its ×0.5 and ×2 columns, and what each row can and cannot tell.
pub fn markdown(
    scene_hash: &str,
    base: &pidlab_scene::LoadedScene,
    cal_path: &std::path::Path,
    cal: &Calibration,
    rows: &[crate::check::CheckRow],
) -> String {
    use crate::check::{ENERGY_TOLERANCE, Resolution, TOLERANCE};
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
    let done: Vec<(usize, &crate::check::CheckRow)> = rows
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
        100.0 * crate::calibration::ABOVE_GRID_LIMIT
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
    let names = |f: &dyn Fn(&crate::check::CheckRow) -> bool| -> Vec<String> {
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

/// comparison.svg: u_rms per case, the DEM's (with its interval over the seeds) beside the
/// models'.
pub fn figure(
    path: &std::path::Path,
    scene: &str,
    rows: &[crate::check::CheckRow],
) -> Result<(), Error> {
    let x = |k: usize| (k + 1) as f64;
    let series = |label: &str, g: &dyn Fn(&crate::check::CheckRow) -> f64| pidlab_plot::Series {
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
