//! `pidlab validate SCENE`: V1 and V3 of VALIDATION.md on a scene's damper, compared with the
//! analytical forms of `pidlab-model`, written as report.md / report.json / SVG.

use crate::args::finite;
use crate::output::{print_json, sig};
use anyhow::{Context, Result};
use clap::Args;
use pidlab_model::device::{self, DeviceInput};
use pidlab_scene::LoadedScene;
use pidlab_validate::runs::{self, CoefficientRow, Inertance};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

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
    /// Drive frequencies of the V3 grid, Hz (at least two).
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 2.0, 3.0, 4.0], value_parser = finite)]
    frequencies_hz: Vec<f64>,
    /// Drive amplitudes x_d of the V3 grid, m (θ = 2π x_d/P: with P = 10 mm the defaults turn
    /// the flywheel by 0.13, 0.25 and 0.5 rad).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0002, 0.0004, 0.0008], value_parser = finite)]
    amplitudes_m: Vec<f64>,
    /// Drive cycles per run (the first is the ramp, the second is discarded).
    #[arg(long, default_value_t = 4)]
    cycles: usize,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Debug, Serialize)]
struct References {
    /// Rigid-lock inertance N m_i R_i² (2π/P)² at the mid radius. kg.
    rigid_lock_inertance_kg: f64,
    /// Exact linear-particle added inertance. kg.
    linear_particle_added_inertance_kg: f64,
    /// Exact linear-particle damping. N s/m.
    linear_particle_damping_n_s_per_m: f64,
    /// Paper: c_d = λ_paper c_n. N s/m.
    paper_damping_n_s_per_m: f64,
    /// Paper: k_d = λ_paper k_n. N/m.
    paper_stiffness_n_per_m: f64,
    /// Consistent λ: c_d. N s/m.
    consistent_damping_n_s_per_m: f64,
    /// Consistent λ: k_d. N/m.
    consistent_stiffness_n_per_m: f64,
    /// How k_n and c_n were linearised for the analytical forms.
    basis: String,
}

#[derive(Debug, Serialize)]
struct Report {
    scene: String,
    scene_file: String,
    scene_hash: String,
    seed: u64,
    dt_s: f64,
    contact_law: String,
    youngs_modulus_pa: f64,
    inertance: Inertance,
    rolling_friction: runs::RollingFriction,
    coefficients: Vec<CoefficientRow>,
    references: References,
    inertance_pass: bool,
    /// V4 (coupled scenes only): the DEM against the linear model with the paper's and the
    /// identified coefficients under the scene's excitation.
    coupled: Vec<CoupledRow>,
    wall_time_s: f64,
}

pub fn run(a: ValidateArgs) -> Result<()> {
    if a.frequencies_hz.len() < 2 || a.frequencies_hz.iter().any(|f| *f <= 0.0) {
        anyhow::bail!(
            "--frequencies-hz = {:?}: allowed at least two frequencies > 0",
            a.frequencies_hz
        );
    }
    if a.amplitudes_m.is_empty() || a.amplitudes_m.iter().any(|x| *x <= 0.0) {
        anyhow::bail!(
            "--amplitudes-m = {:?}: allowed one or more amplitudes > 0",
            a.amplitudes_m
        );
    }
    if a.cycles < 3 {
        anyhow::bail!(
            "--cycles = {}: allowed >= 3 (ramp, discarded, steady)",
            a.cycles
        );
    }
    let loaded = LoadedScene::load(&a.scene, &a.sets).map_err(|e| anyhow::anyhow!("{e}"))?;
    let built = loaded.build().map_err(|e| anyhow::anyhow!("{e}"))?;
    let scene = &loaded.scene;
    let t0 = std::time::Instant::now();
    let total = (a.frequencies_hz.len() * a.amplitudes_m.len()) as u64;
    let bar = indicatif::ProgressBar::new(total + 1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} validation [{bar:40}] {pos}/{len} runs, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let v1 = runs::inertance(&built.sim, a.amplitudes_m[0]).context("V1")?;
    let v2 = runs::rolling_friction(&built.sim, 0.0002, 3.0).context("V2")?;
    bar.inc(1);
    let done = AtomicU64::new(0);
    let (rows, loops) = runs::coefficients(
        &built.sim,
        built.settle_s,
        &a.frequencies_hz,
        &a.amplitudes_m,
        a.cycles,
        &|| {
            done.fetch_add(1, Ordering::Relaxed);
            bar.inc(1);
        },
    )
    .context("V3")?;
    bar.finish_and_clear();
    // V4 for coupled scenes, with the V3 coefficients at the frequency nearest the structure's
    // (first amplitude).
    let coupled = match (&scene.structure, &scene.excitation) {
        (Some(st), Some(_)) if matches!(built.sim.drive, pidlab_dem::Drive::Coupled { .. }) => {
            let f_s = (st.stiffness_n_per_m / st.mass_kg).sqrt() / (2.0 * std::f64::consts::PI);
            let best = rows
                .iter()
                .filter(|w| w.amplitude_m == a.amplitudes_m[0])
                .min_by(|x, y| {
                    (x.frequency_hz - f_s)
                        .abs()
                        .total_cmp(&(y.frequency_hz - f_s).abs())
                });
            let given = best.map_or(Identified::No, |w| {
                Identified::Given(w.m_eq_kg, w.c_eq_n_s_per_m, w.k_eq_n_per_m)
            });
            vec![compare_one(&loaded, given, a.report.as_deref()).context("V4")?]
        }
        _ => Vec::new(),
    };

    let (c, overlap) = analytical(scene, a.frequencies_hz[0])?;
    let p = &scene.particles;
    let references = References {
        rigid_lock_inertance_kg: c.rigid_lock_inertance_kg,
        linear_particle_added_inertance_kg: c.linear_particle_added_inertance_kg,
        linear_particle_damping_n_s_per_m: c.linear_particle_damping_n_s_per_m,
        paper_damping_n_s_per_m: c.damping_n_s_per_m,
        paper_stiffness_n_per_m: c.stiffness_n_per_m,
        consistent_damping_n_s_per_m: c.damping_consistent_n_s_per_m,
        consistent_stiffness_n_per_m: c.stiffness_consistent_n_per_m,
        basis: format!(
            "Hertz tangent at the static overlap {overlap:.3e} m, zeta from e = {}, R_i = mid radius, f0 = {} Hz",
            p.restitution, a.frequencies_hz[0]
        ),
    };
    let report = Report {
        scene: scene.name.clone(),
        scene_file: loaded.file.clone(),
        scene_hash: loaded.hash(),
        seed: scene.seed,
        dt_s: pidlab_dem::Simulation::derive(&built.sim)
            .map(|x| x.dt_s)
            .unwrap_or(f64::NAN),
        contact_law: format!("{:?}", built.sim.contact),
        youngs_modulus_pa: p.youngs_modulus_pa,
        inertance_pass: v1.relative_error < 1e-6,
        coupled,
        inertance: v1,
        rolling_friction: v2,
        coefficients: rows,
        references,
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    if let Some(dir) = &a.report {
        write_report(dir, &report, &loops)?;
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

/// The analytical coefficients of the scene's device at f0 (Hertz linearised at the static
/// overlap of a particle resting on the floor, m g = k_H δ^{3/2}); returns them and δ.
fn analytical(scene: &pidlab_scene::Scene, f0_hz: f64) -> Result<(device::Coefficients, f64)> {
    let p = &scene.particles;
    let d = &scene.damper;
    let m_i = scene.particle_mass_kg();
    let wall = scene
        .walls
        .as_ref()
        .map_or((p.youngs_modulus_pa, p.poisson_ratio), |w| {
            (w.youngs_modulus_pa, w.poisson_ratio)
        });
    let e_star = device::effective_modulus_pa(p.youngs_modulus_pa, p.poisson_ratio, wall.0, wall.1);
    let k_h = device::hertz_coefficient_n_per_m1_5(e_star, p.radius_m);
    let overlap = (m_i * 9.81 / k_h).powf(2.0 / 3.0).max(1e-9);
    let input = DeviceInput {
        flywheel_mass_kg: d.flywheel_mass_kg,
        screw_radius_m: d.screw_radius_m,
        flywheel_radius_m: d.flywheel_radius_m,
        screw_lead_m: d.screw_lead_m,
        flywheel_inertia_kg_m2: d.flywheel_inertia_kg_m2,
        particle_count: p.count.max(1),
        particle_mass_kg: m_i,
        particle_radius_m: p.radius_m,
        lever_arm_m: 0.5 * (d.cavity.inner_radius_m + d.cavity.outer_radius_m),
        rolling_friction_length_m: p.rolling_friction * p.radius_m,
        particle_youngs_modulus_pa: p.youngs_modulus_pa,
        particle_poisson_ratio: p.poisson_ratio,
        wall_youngs_modulus_pa: wall.0,
        wall_poisson_ratio: wall.1,
        contact_damping_ratio: device::damping_ratio_from_restitution(p.restitution),
        linearisation_overlap_m: overlap,
        excitation_frequency_rad_per_s: 2.0 * std::f64::consts::PI * f0_hz,
        gravity_m_per_s2: 9.81,
    };
    Ok((
        device::coefficients(&input).map_err(crate::output::flag_error)?,
        overlap,
    ))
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
        r.contact_law,
        r.wall_time_s
    );
    let v = &r.inertance;
    let _ = writeln!(s, "## V1: inertance, empty cavity\n");
    let _ = writeln!(
        s,
        "| identified m_in (kg) | (2π/P)² J_s (kg) | relative error | k (N/m) | c (N s/m) | verdict (1e-6) |"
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
        "| f (Hz) | X (m) | m_eq (kg) | c_eq LS (N s/m) | c_eq 1st harm. | c_eq energy | k_eq (N/m) | E/cycle (J) | residual |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for w in &r.coefficients {
        let _ = writeln!(
            s,
            "| {} | {} | {} ± {} | {} ± {} | {} | {} | {} ± {} | {} ± {} | {:.3} |",
            w.frequency_hz,
            w.amplitude_m,
            sig(w.m_eq_kg, 4),
            sig(w.m_eq_ci95_kg, 2),
            sig(w.c_eq_n_s_per_m, 4),
            sig(w.c_eq_ci95_n_s_per_m, 2),
            sig(w.c_eq_first_harmonic_n_s_per_m, 4),
            sig(w.c_eq_energy_n_s_per_m, 4),
            sig(w.k_eq_n_per_m, 4),
            sig(w.k_eq_ci95_n_per_m, 2),
            sig(w.energy_per_cycle_j, 4),
            sig(w.energy_per_cycle_ci95_j, 2),
            w.residual_ratio
        );
    }
    let f = &r.references;
    let m0 = r.coefficients.first().map_or(f64::NAN, |w| w.m_eq_kg);
    let k0 = r.coefficients.first().map_or(f64::NAN, |w| w.k_eq_n_per_m);
    let c0 = r
        .coefficients
        .first()
        .map_or(f64::NAN, |w| w.c_eq_n_s_per_m);
    let _ = writeln!(s, "\n## Against the analytical forms (first row)\n");
    let _ = writeln!(
        s,
        "A form agrees when DEM/form lies in [0.8, 1.25] (±25 %, the spread the grid itself shows).\n"
    );
    let verdict = |ratio: f64| {
        if (0.8..=1.25).contains(&ratio) {
            "agrees".to_string()
        } else {
            format!("off ({ratio:.2e}×)")
        }
    };
    let _ = writeln!(
        s,
        "| form | quantity | form value | DEM | DEM/form | verdict |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for (form, q, fv, dem) in [
        (
            "rigid lock",
            "added inertance (kg)",
            f.rigid_lock_inertance_kg,
            m0,
        ),
        (
            "exact linear particle",
            "added inertance (kg)",
            f.linear_particle_added_inertance_kg,
            m0,
        ),
        (
            "exact linear particle",
            "damping (N s/m)",
            f.linear_particle_damping_n_s_per_m,
            c0,
        ),
        (
            "paper (λ Eq. 27)",
            "damping (N s/m)",
            f.paper_damping_n_s_per_m,
            c0,
        ),
        (
            "paper (λ Eq. 27)",
            "stiffness (N/m)",
            f.paper_stiffness_n_per_m,
            k0,
        ),
        (
            "consistent λ",
            "damping (N s/m)",
            f.consistent_damping_n_s_per_m,
            c0,
        ),
        (
            "consistent λ",
            "stiffness (N/m)",
            f.consistent_stiffness_n_per_m,
            k0,
        ),
    ] {
        let ratio = dem / fv;
        let _ = writeln!(
            s,
            "| {form} | {q} | {} | {} | {ratio:.3e} | {} |",
            sig(fv, 4),
            sig(dem, 4),
            verdict(ratio)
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

fn write_report(dir: &std::path::Path, r: &Report, loops: &[runs::ForceLoop]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating --report {}", dir.display()))?;
    std::fs::write(dir.join("report.md"), markdown(r))?;
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(r)?)?;
    let mut amps: Vec<f64> = r.coefficients.iter().map(|w| w.amplitude_m).collect();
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
        let panel = |title: &str, g: &dyn Fn(&CoefficientRow) -> f64| pidlab_plot::Panel {
            title: title.to_string(),
            xs: freqs.clone(),
            ys: amps.clone(),
            values: r.coefficients.iter().map(g).collect(),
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
}

#[derive(Debug, Serialize)]
struct CoupledRow {
    excitation: String,
    duration_s: f64,
    dt_s: f64,
    u_rms_dem_m: f64,
    u_peak_dem_m: f64,
    force_rms_dem_n: f64,
    force_peak_dem_n: f64,
    u_rms_linear_paper_m: f64,
    u_peak_linear_paper_m: f64,
    force_rms_linear_paper_n: f64,
    u_rms_linear_identified_m: Option<f64>,
    u_peak_linear_identified_m: Option<f64>,
    force_rms_linear_identified_n: Option<f64>,
    u_rms_linear_inertance_only_m: f64,
    u_peak_linear_inertance_only_m: f64,
    u_rms_linear_rigid_lock_m: f64,
    u_rms_uncontrolled_m: f64,
    /// max |u_DEM − u_linear, inertance only| / peak: the particles' effect on the response.
    particles_effect_on_u: f64,
    /// Steady amplitudes (peak |u| over the last 20 %): DEM, paper, inertance only. m.
    u_steady_dem_m: f64,
    u_steady_linear_paper_m: f64,
    u_steady_linear_inertance_only_m: f64,
}

#[derive(Debug, Serialize)]
struct TransferPoint {
    alpha: f64,
    h_u_dem: f64,
    h_u_linear_paper: f64,
    h_u_linear_inertance_only: f64,
}

#[derive(Debug, Serialize)]
struct CompareReport {
    scene: String,
    scene_hash: String,
    coupled: Vec<CoupledRow>,
    transfer: Vec<TransferPoint>,
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// Where the identified coefficients of V4 come from.
enum Identified {
    /// Not compared.
    No,
    /// Two extra V3 runs at 0.8 and 1.2 × the structure frequency.
    Run,
    /// Given (m_eq kg, c_eq N s/m, k_eq N/m), from the V3 grid.
    Given(f64, f64, f64),
}

fn compare_one(
    loaded: &LoadedScene,
    identify: Identified,
    plot: Option<&std::path::Path>,
) -> Result<CoupledRow> {
    use pidlab_model::history::{Control, LinearModel, PidDevice, Structure};
    let built = loaded.build().map_err(|e| anyhow::anyhow!("{e}"))?;
    let scene = &loaded.scene;
    let (Some(st), Some(ks), Some(exc)) = (
        &scene.structure,
        scene.damper.series_stiffness_n_per_m,
        &scene.excitation,
    ) else {
        anyhow::bail!(
            "{}: compare needs drive.kind = \"coupled\" with [structure] and [excitation]",
            loaded.file
        );
    };
    let dem =
        runs::coupled(&built.sim, built.settle_s, built.duration_s).context("coupled DEM run")?;
    let structure = Structure {
        mass_kg: st.mass_kg,
        stiffness_n_per_m: st.stiffness_n_per_m,
        damping_ratio: st.damping_ratio,
    };
    let f_s = structure.omega_rad_per_s() / (2.0 * std::f64::consts::PI);
    let m_in = built.sim.inertance_kg();
    let n = scene.damper.count;
    let (c, _) = analytical(scene, f_s)?;
    let linear = |m_add: f64, c_d: f64, k_d: f64| -> Result<(Vec<f64>, Vec<f64>)> {
        let dev = PidDevice {
            count: n,
            inertance_kg: m_in + m_add,
            damping_n_s_per_m: c_d,
            stiffness_n_per_m: k_d,
            series_stiffness_n_per_m: ks,
        };
        let h = LinearModel::new(&structure, &Control::Pid(dev))
            .map_err(crate::output::flag_error)?
            .simulate(dem.dt_s, &dem.ag_m_per_s2)
            .map_err(crate::output::flag_error)?;
        Ok((
            h.column("u").unwrap_or_default().to_vec(),
            h.column("force_total").unwrap_or_default().to_vec(),
        ))
    };
    let (u_p, f_p) = linear(0.0, c.damping_n_s_per_m, c.stiffness_n_per_m)?;
    let (u_0, _) = linear(0.0, 0.0, 0.0)?;
    let (u_r, _) = linear(c.rigid_lock_inertance_kg, 0.0, 0.0)?;
    let u_unc = LinearModel::new(&structure, &Control::None)
        .map_err(crate::output::flag_error)?
        .simulate(dem.dt_s, &dem.ag_m_per_s2)
        .map_err(crate::output::flag_error)?
        .column("u")
        .unwrap_or_default()
        .to_vec();
    let identified = if let Identified::Given(m, c, k) = identify {
        Some(linear(m, c.max(0.0), k)?)
    } else if matches!(identify, Identified::Run) {
        // Screw amplitude of the linear inertance-only response (x_d ≈ u for a stiff link).
        let x = (rms(&u_0) * 2f64.sqrt()).max(1e-5);
        let (rows, _) = runs::coefficients(
            &built.sim,
            built.settle_s,
            &[0.8 * f_s, 1.2 * f_s],
            &[x],
            4,
            &|| {},
        )
        .context("identification runs")?;
        let r0 = rows[0];
        let c_mean = 0.5 * (rows[0].c_eq_n_s_per_m + rows[1].c_eq_n_s_per_m);
        Some(linear(r0.m_eq_kg, c_mean.max(0.0), r0.k_eq_n_per_m)?)
    } else {
        None
    };
    let peak_dem = peak(&dem.u_m).max(f64::MIN_POSITIVE);
    let row = CoupledRow {
        excitation: excitation_label(exc.kind).to_string(),
        duration_s: built.duration_s,
        dt_s: dem.dt_s,
        u_rms_dem_m: rms(&dem.u_m),
        u_peak_dem_m: peak(&dem.u_m),
        force_rms_dem_n: rms(&dem.force_n),
        force_peak_dem_n: peak(&dem.force_n),
        u_rms_linear_paper_m: rms(&u_p),
        u_peak_linear_paper_m: peak(&u_p),
        force_rms_linear_paper_n: rms(&f_p),
        u_rms_linear_identified_m: identified.as_ref().map(|x| rms(&x.0)),
        u_peak_linear_identified_m: identified.as_ref().map(|x| peak(&x.0)),
        force_rms_linear_identified_n: identified.as_ref().map(|x| rms(&x.1)),
        u_rms_linear_inertance_only_m: rms(&u_0),
        u_peak_linear_inertance_only_m: peak(&u_0),
        u_rms_linear_rigid_lock_m: rms(&u_r),
        u_rms_uncontrolled_m: rms(&u_unc),
        particles_effect_on_u: dem
            .u_m
            .iter()
            .zip(&u_0)
            .fold(0.0, |m: f64, (p, q)| m.max((p - q).abs()))
            / peak_dem,
        u_steady_dem_m: steady_amplitude(&dem.u_m),
        u_steady_linear_paper_m: steady_amplitude(&u_p),
        u_steady_linear_inertance_only_m: steady_amplitude(&u_0),
    };
    if let Some(dir) = plot {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plot {}", dir.display()))?;
        let stride = (dem.u_m.len() / 4000).max(1);
        let series = |label: &str, u: &[f64]| pidlab_plot::Series {
            label: label.to_string(),
            points: u
                .iter()
                .enumerate()
                .step_by(stride)
                .map(|(k, v)| (k as f64 * dem.dt_s, *v))
                .collect(),
        };
        pidlab_plot::lines(
            &dir.join(format!("time_history_{}.svg", row.excitation)),
            &pidlab_plot::Axes {
                title: format!(
                    "{}: structure displacement under {}",
                    scene.name, row.excitation
                ),
                x_label: "t (s)".into(),
                y_label: "u (m)".into(),
                log_x: false,
                log_y: false,
            },
            &[
                series("DEM", &dem.u_m),
                series("linear, paper coefficients", &u_p),
                series("linear, inertance only", &u_0),
                series("uncontrolled", &u_unc),
            ],
        )?;
    }
    Ok(row)
}

/// The scene's spelling of an excitation kind.
fn excitation_label(k: pidlab_scene::ExcitationKind) -> &'static str {
    match k {
        pidlab_scene::ExcitationKind::Harmonic => "harmonic",
        pidlab_scene::ExcitationKind::WhiteNoise => "white-noise",
        pidlab_scene::ExcitationKind::KanaiTajimi => "kanai-tajimi",
        pidlab_scene::ExcitationKind::Record => "record",
    }
}

/// Steady amplitude: the peak |x| over the last 20 % of the record.
fn steady_amplitude(v: &[f64]) -> f64 {
    peak(&v[v.len() * 4 / 5..])
}

pub fn compare(a: CompareArgs) -> Result<()> {
    let base = LoadedScene::load(&a.scene, &a.sets).map_err(|e| anyhow::anyhow!("{e}"))?;
    let Some(st) = &base.scene.structure else {
        anyhow::bail!(
            "{}: compare needs a [structure] and drive.kind = \"coupled\"",
            a.scene.display()
        );
    };
    let f_s = (st.stiffness_n_per_m / st.mass_kg).sqrt() / (2.0 * std::f64::consts::PI);
    let with = |extra: &[String]| -> Result<LoadedScene> {
        let sets: Vec<String> = a
            .sets
            .iter()
            .cloned()
            .chain(extra.iter().cloned())
            .collect();
        LoadedScene::load(&a.scene, &sets).map_err(|e| anyhow::anyhow!("{e}"))
    };
    let harmonic = |f: f64| {
        vec![
            "excitation.kind=\"harmonic\"".to_string(),
            format!("excitation.frequency_hz={f}"),
        ]
    };
    let mut variants: Vec<Vec<String>> = vec![vec![]];
    if a.all_excitations {
        let own = base
            .scene
            .excitation
            .as_ref()
            .map(|e| excitation_label(e.kind));
        for (kind, sets) in [
            ("harmonic", harmonic(f_s)),
            (
                "white-noise",
                vec!["excitation.kind=\"white-noise\"".to_string()],
            ),
            (
                "kanai-tajimi",
                vec!["excitation.kind=\"kanai-tajimi\"".to_string()],
            ),
        ] {
            if own != Some(kind) {
                variants.push(sets);
            }
        }
    }
    let mut coupled = Vec::new();
    for v in &variants {
        coupled.push(compare_one(
            &with(v)?,
            if a.identify {
                Identified::Run
            } else {
                Identified::No
            },
            a.plot.as_deref(),
        )?);
    }
    let mut transfer = Vec::new();
    if a.sweep > 0 {
        let n = a.sweep.max(2);
        for k in 0..n {
            let f = f_s * (0.7 + 0.6 * k as f64 / (n - 1) as f64);
            let l = with(&harmonic(f))?;
            let peak_ag = l
                .scene
                .excitation
                .as_ref()
                .and_then(|e| e.peak_m_per_s2)
                .unwrap_or(1.0);
            let r = compare_one(&l, Identified::No, None)?;
            transfer.push(TransferPoint {
                alpha: f / f_s,
                h_u_dem: r.u_steady_dem_m / peak_ag,
                h_u_linear_paper: r.u_steady_linear_paper_m / peak_ag,
                h_u_linear_inertance_only: r.u_steady_linear_inertance_only_m / peak_ag,
            });
        }
        if let Some(dir) = &a.plot {
            let series = |label: &str, g: &dyn Fn(&TransferPoint) -> f64| pidlab_plot::Series {
                label: label.to_string(),
                points: transfer.iter().map(|t| (t.alpha, g(t))).collect(),
            };
            pidlab_plot::lines(
                &dir.join("transfer.svg"),
                &pidlab_plot::Axes {
                    title:
                        "|H_U| from a stepped sine (steady amplitude / peak ground acceleration)"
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
