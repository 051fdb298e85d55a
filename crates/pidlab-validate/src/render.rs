//! The validation report as a reader gets it: `report.md`, `report.json`, the figures (SVG),
//! `runs.mcap`, and one self-contained `report.html` with the tables and figures inline.
//! Every figure carries the interval its values have.

use crate::coupled::{CoupledRow, CoupledSeries};
use crate::report::{Extras, Report};
use crate::runs::CoefficientRow;
use pidlab_plot::{Axes, Panel, Series, sig};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writing the report failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] pidlab_plot::Error),
    /// The log of the runs could not be written.
    #[error("runs.mcap: {0}")]
    Log(String),
    /// The report could not be serialised.
    #[error("report.json: {0}")]
    Json(#[from] serde_json::Error),
}

/// A figure of the report: its file (in the report's directory) and caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name, e.g. `c_eq.svg`.
    pub file: String,
    /// What it shows, with its interval.
    pub caption: String,
}

fn write_file(path: &Path, text: impl AsRef<[u8]>) -> Result<(), Error> {
    std::fs::write(path, text).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// " ± half-width" of a 95 % interval, or " (no interval)" where there is none (two frequencies
/// fix m_eq and k_eq exactly): a zero width is never printed as an interval.
pub fn pm(ci95: f64) -> String {
    if ci95.is_finite() {
        format!(" ± {}", sig(ci95, 2))
    } else {
        " (no interval)".to_string()
    }
}

/// A markdown table: the header, its rule, and the rows.
fn table(s: &mut String, header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) {
    let _ = writeln!(s, "| {} |", header.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(header.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s.push('\n');
}

fn verdict(pass: bool) -> String {
    if pass { "pass" } else { "FAIL" }.to_string()
}

/// report.md.
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Validation of `{}`\n", r.scene);
    let _ = writeln!(
        s,
        "Scene `{}` (hash {}), seed {}, dt = {:.3e} s, E = {:.3e} Pa (softening is the scene's \
         choice; the error budget below says what it costs), contact law `{}`. Wall time {:.1} s.\n",
        r.scene_file,
        r.scene_hash,
        r.seed,
        r.dt_s,
        r.youngs_modulus_pa,
        serde_json::to_string(&r.contact_law).unwrap_or_default(),
        r.wall_time_s
    );
    let _ = writeln!(
        s,
        "**Reading the intervals.** Every ± is a 95 % interval. On a V3 row it comes from the \
         scatter between the steady cycles of one run (Student t over the cycles): it says how \
         well that run pins its mean, not how far another packing would be. The ensemble table \
         (when run with `--seeds N`) puts the packings' scatter in: mean over the seeds ± the \
         interval of that mean. \"no interval\" means the value is fixed exactly by its inputs \
         (two frequencies fix m_eq and k_eq); it is never printed as ± 0. The budget table gives \
         the systematic errors (time step, softening) that no interval contains.\n"
    );
    let v = &r.inertance;
    let _ = writeln!(s, "## V1: inertance, empty cavity\n");
    let _ = writeln!(s, "Displacement-driven at 1 and 2 Hz:\n");
    table(
        &mut s,
        &[
            "identified m_in (kg)",
            "(2π/P)² J_s (kg)",
            "relative error",
            "k (N/m)",
            "c (N s/m)",
            &format!("verdict ({:.0e})", r.inertance_tolerance),
        ],
        [vec![
            sig(v.identified_kg, 9),
            sig(v.expected_kg, 9),
            format!("{:.2e}", v.relative_error),
            format!("{:.2e}", v.stiffness_n_per_m),
            format!("{:.2e}", v.damping_n_s_per_m),
            verdict(r.inertance_pass),
        ]],
    );
    let c = &r.inertance_coupled;
    let _ = writeln!(
        s,
        "Coupled (force-driven): the empty cavity's PID between a structure ({} kg, {} Hz, ξ = \
         {}) and the ground, series stiffness {} N/m, ground motion {} m/s² at {} Hz for {} s \
         from rest, against the exact solution of the linear SDOF with an inerter of (2π/P)² J_s \
         (matrix exponential):\n",
        sig(c.structure_mass_kg, 4),
        sig(c.structure_frequency_hz, 3),
        c.structure_damping_ratio,
        sig(c.series_stiffness_n_per_m, 4),
        sig(c.ground_amplitude_m_per_s2, 3),
        sig(c.ground_frequency_hz, 3),
        sig(c.duration_s, 3),
    );
    table(
        &mut s,
        &[
            "peak u (m)",
            "max \\|Δu\\| / peak",
            "peak x_d (m)",
            "max \\|Δx_d\\| / peak",
            "m_in from F_IS (kg)",
            "relative error",
            &format!(
                "verdict ({:.0e}, {:.0e})",
                crate::runs::COUPLED_TOLERANCE,
                r.inertance_tolerance
            ),
        ],
        [vec![
            sig(c.u_peak_m, 4),
            format!("{:.2e}", c.u_error),
            sig(c.xd_peak_m, 4),
            format!("{:.2e}", c.xd_error),
            sig(c.identified_kg, 9),
            format!("{:.2e}", c.relative_error),
            verdict(r.inertance_coupled_pass),
        ]],
    );
    let w2 = &r.rolling_friction;
    let _ = writeln!(s, "## V2: rolling friction, no collisions\n");
    let _ = writeln!(
        s,
        "{} spheres rolling on the floor (x_d = 0.2 mm at 3 Hz, no wall reached). A rolling \
         sphere passes 5/7 of its rolling resistance to the floor.\n",
        w2.particles
    );
    table(
        &mut s,
        &[
            "friction force DEM (N)",
            "paper m_i0 g, Eq. 7 (N)",
            "ratio",
            "expected ratio (rolling)",
            "added inertance DEM (kg)",
            "(2/7) Σ m ρ² (2π/P)² (kg)",
        ],
        [vec![
            sig(w2.identified_offset_n, 4),
            sig(w2.paper_offset_n, 4),
            format!("{:.3}", w2.ratio),
            format!("{:.3}", 5.0 / 7.0),
            sig(w2.added_inertance_kg, 4),
            sig(w2.rolling_inertance_kg, 4),
        ]],
    );
    let _ = writeln!(s, "## V3: equivalent coefficients of the particles\n");
    let _ = writeln!(
        s,
        "m_eq and k_eq come from the straight line of the dynamic stiffness k − m ω² over the \
         frequencies at each amplitude (one frequency cannot separate them). c_eq is given three \
         ways, least squares, first harmonic and energy per cycle, but over whole cycles the \
         three are one projection of the force on ẋ: they agree for any periodic force, and \
         their agreement is not evidence of linearity. The non-linearity is measured instead: \
         the residual of the linear fit over its RMS (0 linear), the third harmonic over the \
         first (0 linear, 1/3 Coulomb), and the loop fill E / (4 X F_d,max) of the mean steady \
         loop (π/4 = 0.785 for a viscous ellipse, 1 for a Coulomb rectangle, lower for a loop \
         pinched by impacts). The drift is c_eq of the second half of the steady cycles less the \
         first's, over the mean (stationarity: beyond the interval, the run had not settled into \
         a steady state).\n"
    );
    table(
        &mut s,
        &[
            "f (Hz)",
            "X (m)",
            "m_eq (kg)",
            "c_eq LS (N s/m)",
            "c_eq 1st harm.",
            "c_eq energy",
            "k_eq (N/m)",
            "E/cycle (J)",
            "residual",
            "F3/F1",
            "loop fill",
            "c_eq drift",
        ],
        r.coefficients.iter().map(|w| {
            vec![
                w.frequency_hz.to_string(),
                w.amplitude_m.to_string(),
                format!("{}{}", sig(w.m_eq_kg, 4), pm(w.m_eq_ci95_kg)),
                format!("{}{}", sig(w.c_eq_n_s_per_m, 4), pm(w.c_eq_ci95_n_s_per_m)),
                sig(w.c_eq_first_harmonic_n_s_per_m, 4),
                sig(w.c_eq_energy_n_s_per_m, 4),
                format!("{}{}", sig(w.k_eq_n_per_m, 4), pm(w.k_eq_ci95_n_per_m)),
                format!(
                    "{}{}",
                    sig(w.energy_per_cycle_j, 4),
                    pm(w.energy_per_cycle_ci95_j)
                ),
                format!("{:.3}", w.residual_ratio),
                format!("{:.3}", w.third_harmonic_ratio),
                format!("{:.3}", w.loop_fill),
                format!("{:+.3}", w.c_eq_drift),
            ]
        }),
    );
    if !r.ensemble.is_empty() {
        let _ = writeln!(
            s,
            "## Over an ensemble of {} seeds (packings)\n\nMean over the seeds ± the 95 % \
             interval of that mean; the last column is the largest distance of one seed's c_eq \
             from the mean in units of its own cycle interval (above ~2, packings scatter more \
             than cycles).\n",
            r.ensemble[0].seeds.len()
        );
        table(
            &mut s,
            &[
                "f (Hz)",
                "X (m)",
                "c_eq (N s/m)",
                "m_eq (kg)",
                "k_eq (N/m)",
                "E/cycle (J)",
                "seed scatter / cycle interval",
            ],
            r.ensemble.iter().map(|e| {
                let f = |x: crate::identify::Estimate| format!("{}{}", sig(x.value, 4), pm(x.ci95));
                vec![
                    e.frequency_hz.to_string(),
                    e.amplitude_m.to_string(),
                    f(e.c_eq_n_s_per_m),
                    f(e.m_eq_kg),
                    f(e.k_eq_n_per_m),
                    f(e.energy_per_cycle_j),
                    format!("{:.2}", e.scatter_over_cycle_interval),
                ]
            }),
        );
    }
    for (k, b) in r.budget.iter().flatten().enumerate() {
        let _ = writeln!(
            s,
            "## Systematic-error budget{}\n\nAt X = {} m and f = {} Hz: the scene as it is, the \
             time step halved, the particles' and walls' Young's modulus at 1e8, 1e9 and 1e10 \
             Pa (the step shrinks with a stiffer contact), and the restitution and the sliding \
             friction ± 0.1. Changes are against the scene's row.\n",
            match (k, r.budget.as_ref().map_or(0, Vec::len)) {
                (_, 1) => " (the grid's middle and largest amplitude)",
                (0, _) => " (the grid's middle amplitude)",
                _ => " (the grid's largest amplitude)",
            },
            b.amplitude_m,
            b.frequencies_hz
                .iter()
                .map(|f| f.to_string())
                .collect::<Vec<_>>()
                .join(" and ")
        );
        let mut header = vec!["variant".to_string(), "dt (s)".into(), "E (Pa)".into()];
        header.extend(
            b.frequencies_hz
                .iter()
                .map(|f| format!("c_eq at {f} Hz (N s/m)")),
        );
        header.extend([
            "m_eq (kg)".into(),
            "k_eq (N/m)".into(),
            "max \\|Δc_eq\\|/c_eq".into(),
            "Δm_eq/m_eq".into(),
        ]);
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        table(
            &mut s,
            &header,
            b.rows.iter().map(|row| {
                let mut v = vec![
                    row.variant.clone(),
                    format!("{:.3e}", row.dt_s),
                    format!("{:.0e}", row.youngs_modulus_pa),
                ];
                if let Some(why) = &row.stopped {
                    v.push(format!("stopped: {}", why.replace('|', "/")));
                    v.extend(std::iter::repeat_n(
                        "-".to_string(),
                        b.frequencies_hz.len() + 3,
                    ));
                    return v;
                }
                v.extend(
                    row.c_eq_n_s_per_m
                        .iter()
                        .map(|e| format!("{}{}", sig(e.value, 4), pm(e.ci95))),
                );
                v.extend([
                    sig(row.m_eq_kg, 4),
                    sig(row.k_eq_n_per_m, 4),
                    format!("{:.3}", row.c_eq_change),
                    format!("{:+.3}", row.m_eq_change),
                ]);
                v
            }),
        );
        let _ = writeln!(s, "{}\n", b.statement);
    }
    let _ = writeln!(s, "## Against the analytical forms (first row)\n");
    let _ = writeln!(
        s,
        "A form agrees when DEM/form lies in [{}, {}] (±25 %, the spread the grid itself shows).\n",
        r.agreement_range.0, r.agreement_range.1
    );
    table(
        &mut s,
        &[
            "form",
            "quantity",
            "form value",
            "DEM",
            "DEM/form",
            "verdict",
        ],
        r.verdicts.iter().map(|v| {
            vec![
                v.form.clone(),
                v.quantity.clone(),
                sig(v.form_value, 4),
                sig(v.dem, 4),
                format!("{:.3e}", v.ratio),
                if v.agrees {
                    "agrees".to_string()
                } else {
                    format!("off ({:.2e}×)", v.ratio)
                },
            ]
        }),
    );
    let _ = writeln!(
        s,
        "Basis of the analytical forms: {}.\n",
        r.references.basis
    );
    if !r.coupled.is_empty() {
        let _ = writeln!(
            s,
            "## V4: coupled structure, DEM against the linear SDOF-PID\n"
        );
        table(
            &mut s,
            &[
                "excitation",
                "u_rms DEM (m)",
                "paper (m)",
                "identified (m)",
                "inertance only (m)",
                "uncontrolled (m)",
                "u_peak DEM (m)",
                "paper (m)",
                "F_rms DEM (N)",
                "paper (N)",
            ],
            r.coupled.iter().map(|c| {
                vec![
                    c.excitation.clone(),
                    sig(c.u_rms_dem_m, 4),
                    sig(c.u_rms_linear_paper_m, 4),
                    c.u_rms_linear_identified_m
                        .map_or("–".into(), |v| sig(v, 4)),
                    sig(c.u_rms_linear_inertance_only_m, 4),
                    sig(c.u_rms_uncontrolled_m, 4),
                    sig(c.u_peak_dem_m, 4),
                    sig(c.u_peak_linear_paper_m, 4),
                    sig(c.force_rms_dem_n, 4),
                    sig(c.force_rms_linear_paper_n, 4),
                ]
            }),
        );
    }
    s
}

fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn axes(title: &str, x: &str, y: &str, log_x: bool) -> Axes {
    Axes {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        log_x,
        log_y: false,
    }
}

/// The figures of the V3 grid: curves with their intervals, the annotated maps over a log
/// amplitude axis, and the loops (mean steady cycle bold over the raw cycles faint).
pub fn figures(dir: &Path, r: &Report, extras: &Extras) -> Result<Vec<Figure>, Error> {
    let rows = &r.coefficients;
    let amps = distinct(rows.iter().map(|w| w.amplitude_m));
    let freqs = distinct(rows.iter().map(|w| w.frequency_hz));
    let mut out = Vec::new();
    // Curves over f, one per amplitude, with error bars.
    let by_amplitude = |val: &dyn Fn(&CoefficientRow) -> (f64, f64)| {
        let mut series = Vec::new();
        let mut ci = Vec::new();
        for &x in &amps {
            let at: Vec<&CoefficientRow> = rows.iter().filter(|w| w.amplitude_m == x).collect();
            series.push(Series {
                label: format!("X = {} mm", x * 1e3),
                points: at.iter().map(|w| (w.frequency_hz, val(w).0)).collect(),
            });
            ci.push(at.iter().map(|w| val(w).1).collect());
        }
        (series, ci)
    };
    let (s, ci) = by_amplitude(&|w| (w.c_eq_n_s_per_m, w.c_eq_ci95_n_s_per_m));
    pidlab_plot::lines_with_intervals(
        &dir.join("c_eq.svg"),
        &axes(
            "Equivalent damping of the particles (least squares over whole cycles)",
            "f (Hz)",
            "c_eq (N s/m)",
            false,
        ),
        &s,
        &ci,
    )?;
    out.push(Figure {
        file: "c_eq.svg".into(),
        caption: "c_eq over the drive frequency, one curve per amplitude; bars: 95 % intervals \
                  over the steady cycles of each run."
            .into(),
    });
    let (s, ci) = by_amplitude(&|w| (w.energy_per_cycle_j, w.energy_per_cycle_ci95_j));
    pidlab_plot::lines_with_intervals(
        &dir.join("energy_per_cycle.svg"),
        &axes("Energy dissipated per cycle", "f (Hz)", "E (J)", false),
        &s,
        &ci,
    )?;
    out.push(Figure {
        file: "energy_per_cycle.svg".into(),
        caption: "Energy the particles dissipate per cycle; bars: 95 % intervals over the \
                  steady cycles."
            .into(),
    });
    // m_eq is one value per amplitude (the frequency split).
    let m: Vec<&CoefficientRow> = amps
        .iter()
        .filter_map(|&x| rows.iter().find(|w| w.amplitude_m == x))
        .collect();
    pidlab_plot::lines_with_intervals(
        &dir.join("m_eq.svg"),
        &axes(
            "Added inertance of the particles (frequency split)",
            "X (mm, log)",
            "m_eq (kg)",
            amps.len() > 1,
        ),
        &[Series {
            label: "m_eq".into(),
            points: m.iter().map(|w| (w.amplitude_m * 1e3, w.m_eq_kg)).collect(),
        }],
        &[m.iter().map(|w| w.m_eq_ci95_kg).collect()],
    )?;
    out.push(Figure {
        file: "m_eq.svg".into(),
        caption: format!(
            "m_eq over the amplitude; bars: 95 % intervals of the straight-line fit over the \
             frequencies{}.",
            if freqs.len() < 3 {
                " (none with two frequencies: two points fix the line exactly)"
            } else {
                ""
            }
        ),
    });
    // Maps over frequency × amplitude (log), every cell annotated.
    if freqs.len() * amps.len() == rows.len() {
        let panel = |title: &str, g: &dyn Fn(&CoefficientRow) -> (f64, String)| {
            let mut values = vec![f64::NAN; freqs.len() * amps.len()];
            let mut labels = vec![String::new(); values.len()];
            for w in rows {
                let i = freqs.iter().position(|f| *f == w.frequency_hz);
                let j = amps.iter().position(|x| *x == w.amplitude_m);
                if let (Some(i), Some(j)) = (i, j) {
                    let (v, l) = g(w);
                    values[j * freqs.len() + i] = v;
                    labels[j * freqs.len() + i] = l;
                }
            }
            Panel {
                title: title.to_string(),
                xs: freqs.clone(),
                ys: amps.iter().map(|x| x * 1e3).collect(),
                values,
                labels,
            }
        };
        let map_axes = Axes {
            title: "Equivalent damping of the particles over the drive grid".into(),
            x_label: "f (Hz)".into(),
            y_label: "X (mm, log)".into(),
            log_x: false,
            log_y: amps.len() > 1,
        };
        pidlab_plot::heatmaps(
            &dir.join("c_eq_map.svg"),
            &map_axes,
            "c_eq (N s/m)",
            &[panel("c_eq (least squares), ± 95 % over cycles", &|w| {
                (
                    w.c_eq_n_s_per_m,
                    format!(
                        "{}{}",
                        sig(w.c_eq_n_s_per_m, 3),
                        if w.c_eq_ci95_n_s_per_m.is_finite() {
                            format!("±{}", sig(w.c_eq_ci95_n_s_per_m, 1))
                        } else {
                            String::new()
                        }
                    ),
                )
            })],
        )?;
        out.push(Figure {
            file: "c_eq_map.svg".into(),
            caption: "c_eq over the grid (amplitude on a log axis); each cell carries its value \
                      and its 95 % interval over the steady cycles."
                .into(),
        });
        let map_axes = Axes {
            title: "Dynamic stiffness k - m w^2 of the particles over the drive grid".into(),
            ..map_axes
        };
        pidlab_plot::heatmaps(
            &dir.join("dynamic_stiffness_map.svg"),
            &map_axes,
            "N/m",
            &[panel("k_eq - m_eq w^2, ± 95 % over cycles", &|w| {
                let d = w.dynamic_stiffness_n_per_m;
                (
                    d.value,
                    format!(
                        "{}{}",
                        sig(d.value, 3),
                        if d.ci95.is_finite() {
                            format!("±{}", sig(d.ci95, 1))
                        } else {
                            String::new()
                        }
                    ),
                )
            })],
        )?;
        out.push(Figure {
            file: "dynamic_stiffness_map.svg".into(),
            caption: "The dynamic stiffness k_eq − m_eq ω² at each point, with its 95 % interval \
                      over the steady cycles."
                .into(),
        });
    }
    // Loops, one figure per amplitude.
    for (k, &x) in amps.iter().enumerate() {
        let at: Vec<&crate::runs::ForceLoop> =
            extras.loops.iter().filter(|l| l.amplitude_m == x).collect();
        if at.is_empty() {
            continue;
        }
        let row_of = |f: f64| {
            rows.iter()
                .find(|w| w.amplitude_m == x && w.frequency_hz == f)
        };
        let mean: Vec<Series> = at
            .iter()
            .map(|l| Series {
                label: match row_of(l.frequency_hz) {
                    Some(w) => format!(
                        "f = {} Hz: c_eq = {}{} N s/m, fill {:.2}",
                        l.frequency_hz,
                        sig(w.c_eq_n_s_per_m, 3),
                        pm(w.c_eq_ci95_n_s_per_m),
                        w.loop_fill
                    ),
                    None => format!("f = {} Hz", l.frequency_hz),
                },
                points: l
                    .mean_x_m
                    .iter()
                    .zip(&l.mean_force_n)
                    .map(|(a, b)| (a * 1e3, *b))
                    .collect(),
            })
            .collect();
        let raw: Vec<Series> = at
            .iter()
            .map(|l| Series {
                label: String::new(),
                points: l
                    .x_m
                    .iter()
                    .zip(&l.force_n)
                    .map(|(a, b)| (a * 1e3, *b))
                    .collect(),
            })
            .collect();
        let file = format!("loops_{k}.svg");
        pidlab_plot::loops(
            &dir.join(&file),
            &axes(
                &format!(
                    "Force-displacement loops of the particles, X = {} mm",
                    x * 1e3
                ),
                "x_d (mm)",
                "-(2 pi/P) T_p (N)",
                false,
            ),
            &mean,
            &raw,
        )?;
        out.push(Figure {
            file,
            caption: format!(
                "The particles' force over the screw stroke at X = {} mm: the mean steady cycle \
                 (bold, by phase) over every steady cycle as it ran (faint); the legend gives \
                 c_eq with its 95 % interval and the loop fill (π/4 viscous, 1 Coulomb).",
                x * 1e3
            ),
        });
    }
    Ok(out)
}

/// The DEM, the linear model with the paper's coefficients, the inertance alone and the
/// uncontrolled structure under one excitation, as `time_history_<excitation>.svg` in `dir`.
pub fn time_history(
    dir: &Path,
    scene: &str,
    row: &CoupledRow,
    s: &CoupledSeries,
) -> Result<Figure, Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let stride = (s.dem_m.len() / 4000).max(1);
    let series = |label: &str, u: &[f64]| Series {
        label: label.to_string(),
        points: u
            .iter()
            .enumerate()
            .step_by(stride)
            .map(|(k, v)| (k as f64 * s.dt_s, *v))
            .collect(),
    };
    let file = format!("time_history_{}.svg", row.excitation);
    pidlab_plot::lines(
        &dir.join(&file),
        &axes(
            &format!("{scene}: structure displacement under {}", row.excitation),
            "t (s)",
            "u (m)",
            false,
        ),
        &[
            series("DEM", &s.dem_m),
            series("linear, paper coefficients", &s.paper_m),
            series("linear, inertance only", &s.inertance_only_m),
            series("uncontrolled", &s.uncontrolled_m),
        ],
    )?;
    Ok(Figure {
        file,
        caption: format!(
            "Structure displacement under the {} excitation: one DEM run (no interval: a single \
             packing) against the linear models.",
            row.excitation
        ),
    })
}

/// The stepped sine's |H_U| (steady amplitude over the peak ground acceleration) of the DEM,
/// the paper's linear model and the inertance alone, as `transfer.svg` in `dir`.
pub fn transfer(dir: &Path, points: &[crate::coupled::TransferPoint]) -> Result<PathBuf, Error> {
    let series = |label: &str, g: &dyn Fn(&crate::coupled::TransferPoint) -> f64| Series {
        label: label.to_string(),
        points: points.iter().map(|t| (t.alpha, g(t))).collect(),
    };
    let path = dir.join("transfer.svg");
    pidlab_plot::lines(
        &path,
        &axes(
            "|H_U| from a stepped sine (steady amplitude / peak ground acceleration)",
            "alpha = f/f_s",
            "|H_U| (s^2)",
            false,
        ),
        &[
            series("DEM", &|t| t.h_u_dem),
            series("linear, paper", &|t| t.h_u_linear_paper),
            series("linear, inertance only", &|t| t.h_u_linear_inertance_only),
        ],
    )?;
    Ok(path)
}

/// Escapes text for HTML.
fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// One self-contained page: the markdown's tables and text, then every figure inline (its SVG
/// text, no external reference), and a check that each figure rendered (a figure that draws
/// nothing logs a console error, which the browser test catches).
pub fn html(r: &Report, markdown: &str, figures: &[(Figure, String)]) -> String {
    let mut opts = pulldown_cmark::Options::empty();
    opts.insert(pulldown_cmark::Options::ENABLE_TABLES);
    let parser = pulldown_cmark::Parser::new_ext(markdown, opts);
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, parser);
    let mut figs = String::new();
    for (k, (f, svg)) in figures.iter().enumerate() {
        // The SVG's own prologue, if any, cannot stand inside HTML.
        let svg = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
        let _ = writeln!(
            figs,
            "<figure id=\"fig-{k}\">{svg}<figcaption>Figure {}. {} <code>{}</code></figcaption></figure>",
            k + 1,
            escape(&f.caption),
            escape(&f.file)
        );
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>Validation of {title}</title>
<style>
body {{ font-family: sans-serif; max-width: 70rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.45; color: #111; }}
table {{ border-collapse: collapse; margin: 1rem 0; font-size: 0.9rem; }}
th, td {{ border: 1px solid #bbb; padding: 0.25rem 0.5rem; text-align: right; }}
th {{ background: #eee; }}
td:first-child, th:first-child {{ text-align: left; }}
figure {{ margin: 2rem 0; }}
figure svg {{ max-width: 100%; height: auto; display: block; }}
figcaption {{ font-size: 0.9rem; color: #333; }}
</style>
</head>
<body>
{body}
<h2>Figures</h2>
{figs}
<script>
window.addEventListener("load", function () {{
  var figs = document.querySelectorAll("figure svg");
  var bad = 0;
  figs.forEach(function (s, i) {{
    var b = s.getBBox();
    if (!(b.width > 0 && b.height > 0)) {{ console.error("figure " + (i + 1) + " drew nothing"); bad += 1; }}
  }});
  if (figs.length !== {n}) {{ console.error("expected {n} figures, found " + figs.length); bad += 1; }}
  document.body.setAttribute("data-figures", String(figs.length));
  document.body.setAttribute("data-rendered", bad === 0 ? "ok" : "failed");
}});
</script>
</body>
</html>
"#,
        title = escape(&r.scene),
        n = figures.len()
    )
}

/// Writes the whole report into `dir`: report.md, report.json, the figures, runs.mcap (each V3
/// run's steady cycles on `/validate/loop`, one run after another in time, the report
/// attached) and report.html. Returns the figures.
pub fn write(dir: &Path, r: &Report, extras: &Extras) -> Result<Vec<Figure>, Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let md = markdown(r);
    let json = serde_json::to_string_pretty(r)?;
    write_file(&dir.join("report.md"), &md)?;
    write_file(&dir.join("report.json"), &json)?;
    let mut figs = figures(dir, r, extras)?;
    for (row, series) in r.coupled.iter().zip(&extras.coupled_series) {
        figs.push(time_history(dir, &r.scene, row, series)?);
    }
    write_log(dir, r, extras, &json)?;
    let mut inline = Vec::with_capacity(figs.len());
    for f in &figs {
        let path = dir.join(&f.file);
        let svg = std::fs::read_to_string(&path).map_err(|source| Error::Io { path, source })?;
        inline.push((f.clone(), svg));
    }
    write_file(&dir.join("report.html"), html(r, &md, &inline))?;
    Ok(figs)
}

fn write_log(dir: &Path, r: &Report, extras: &Extras, json: &str) -> Result<(), Error> {
    let e = |e: pidlab_log::Error| Error::Log(e.to_string());
    use pidlab_log::field;
    let fields = [
        field("t", "time along the runs laid end to end, s"),
        field("x_m", "stroke x_d of the prescribed motion, m"),
        field("force_n", "force the drive delivers (one PID), N"),
        field("frequency_hz", "frequency of the run, Hz"),
        field("amplitude_m", "stroke amplitude of the run, m"),
    ];
    let mut log = pidlab_log::RunLog::create(
        &dir.join("runs.mcap"),
        pidlab_log::ParticlesAs::Points,
        &[("/validate/loop", &fields)],
        pidlab_log::Frames::default(),
    )
    .map_err(e)?;
    log.attach("report.json", "application/json", json.as_bytes())
        .map_err(e)?;
    let mut t0 = 0.0;
    for l in &extras.loops {
        for i in 0..l.t_s.len() {
            let t = t0 + l.t_s[i];
            log.json(
                "/validate/loop",
                t,
                &serde_json::json!({"t": t, "x_m": l.x_m[i], "force_n": l.force_n[i], "frequency_hz": l.frequency_hz, "amplitude_m": l.amplitude_m}),
            )
            .map_err(e)?;
        }
        t0 += l.t_s.last().copied().unwrap_or(0.0) + 0.1;
    }
    let mut info = pidlab_log::RunInfo {
        phase: "start".into(),
        status: "running".into(),
        scene: r.scene.clone(),
        scene_file: r.scene_file.clone(),
        scene_hash: r.scene_hash.clone(),
        seed: r.seed,
        dt_s: r.dt_s,
        particles: u64::from(r.particles),
        dampers: 1,
        inertance_kg: r.inertance.expected_kg,
        youngs_modulus_pa: r.youngs_modulus_pa,
        contact_law: serde_json::to_value(r.contact_law).unwrap_or_default(),
        pidlab_version: env!("CARGO_PKG_VERSION").to_string(),
        summary: None,
    };
    log.run_info(0.0, &info).map_err(e)?;
    info.phase = "end".into();
    info.status = "completed".into();
    info.summary = Some(serde_json::json!({"runs": extras.loops.len()}));
    log.run_info(t0, &info).map_err(e)?;
    log.finish().map_err(e)?;
    Ok(())
}
