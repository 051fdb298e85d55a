//! `pidlab run`, `scene check` and `inspect` end to end: outputs complete and readable, failed
//! runs not pretending to be complete, Ctrl-C leaving a closed log.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;

fn pidlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pidlab"))
}

fn scene(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pidlab-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn args(dir: &Path) -> Vec<String> {
    [
        "--out",
        "run.mcap",
        "--summary",
        "run.json",
        "--csv",
        "run.csv",
    ]
    .iter()
    .enumerate()
    .map(|(i, a)| {
        if i % 2 == 1 {
            dir.join(a).display().to_string()
        } else {
            a.to_string()
        }
    })
    .collect()
}

#[test]
fn impact_run_writes_a_complete_log_summary_and_csv() {
    let d = tmp("impact");
    let o = pidlab()
        .arg("run")
        .arg(scene("impact.toml"))
        .args(args(&d))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
    for k in [
        "duration_s",
        "steps",
        "dt_s",
        "particles",
        "u_rms_m",
        "u_peak_m",
        "force_rms_n",
        "force_peak_n",
        "energy_closure_error",
        "wall_time_s",
        "particle_steps_per_s",
    ] {
        assert!(s[k].is_number(), "summary key {k}");
    }
    assert_eq!(s["status"], "completed");
    assert!(s["energy_closure_error"].as_f64().unwrap() < 0.01);
    let csv = std::fs::read_to_string(d.join("run.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for c in [
        "t_s",
        "u_m",
        "v_m_per_s",
        "xd_m",
        "theta_rad",
        "omega_rad_per_s",
        "force_is_n",
        "torque_particles_n_m",
        "ke_particles_j",
        "contacts",
        "max_overlap_ratio",
        "input_j",
    ] {
        assert!(header.split(',').any(|h| h == c), "csv column {c}");
    }
    // The count column is written as a whole number (it read 1.000000000e2).
    let k = header.split(',').position(|h| h == "contacts").unwrap();
    for row in csv.lines().skip(1) {
        let v = row.split(',').nth(k).unwrap();
        assert!(v.parse::<u64>().is_ok(), "contacts {v:?}");
    }
    // The rebound: the particle's kinetic energy after the contact is e² of the initial one.
    let ke: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(12).unwrap().parse().unwrap())
        .collect();
    let ratio = ke.last().unwrap() / ke[0];
    assert!(
        (ratio.sqrt() / 0.7 - 1.0).abs() < 0.01,
        "restitution {}",
        ratio.sqrt()
    );
    let (ok, text) = common::mcap_check(
        &d.join("run.mcap"),
        &[
            "--strict",
            "--require-topic",
            "/tf",
            "--require-topic",
            "/sdof/state",
            "--require-topic",
            "/damper/state",
            "--require-topic",
            "/energy",
            "--require-topic",
            "/run/info",
            "--require-topic",
            "/particles",
        ],
    );
    assert!(ok, "{text}");
    let o = pidlab()
        .arg("inspect")
        .arg(d.join("run.mcap"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["run_info"]["status"], "completed");
    assert!(
        v["attachments"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a == "scene.toml")
    );
    assert!((v["duration_s"].as_f64().unwrap() - 0.01).abs() < 1e-4);
}

#[test]
fn a_failed_run_leaves_closed_partial_outputs_and_a_failed_summary() {
    let d = tmp("failed");
    let o = pidlab()
        .arg("run")
        .arg(scene("impact.toml"))
        .args(args(&d))
        .args(["--quiet", "--set", "solver.max_overlap_ratio=0.005"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("overlap") && err.contains("impact.toml"),
        "{err}"
    );
    assert!(
        !d.join("run.mcap").exists() && !d.join("run.csv").exists(),
        "no output pretends to be complete"
    );
    assert!(d.join("run.mcap.partial").exists() && d.join("run.csv.partial").exists());
    let (ok, text) = common::mcap_check(&d.join("run.mcap.partial"), &[]);
    assert!(ok, "the failed log is still readable: {text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "failed");
    assert!(s["error"].as_str().unwrap().contains("overlap"));
}

#[test]
fn bad_scene_input_reports_every_problem_and_writes_nothing() {
    let d = tmp("bad");
    let o = pidlab()
        .arg("run")
        .arg(scene("quickstart.toml"))
        .args(args(&d))
        .args([
            "--set",
            "particles.restitution=2",
            "--set",
            "structure.mass_kg=-1",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("quickstart.toml:")
            && err.contains("particles.restitution = 2")
            && err.contains("structure.mass_kg = -1"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
    let o = pidlab()
        .args(["scene", "check"])
        .arg(scene("quickstart.toml"))
        .arg("--json")
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["mu"].as_f64().unwrap() - 0.041).abs() < 1e-3);
}

#[test]
fn ctrl_c_closes_the_log_and_marks_the_run_interrupted() {
    let d = tmp("interrupt");
    let child = pidlab()
        .arg("run")
        .arg(scene("annulus-riggle.toml"))
        .args(args(&d))
        .args([
            "--quiet",
            "--set",
            "duration_s=1000",
            "--set",
            "particles.count=20",
            "--set",
            "particles.settle_s=0",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The handler is installed before the log is opened: wait for the log, then a little
    // running, so the signal lands in the stepping loop even on a loaded machine.
    let start = std::time::Instant::now();
    while !d.join("run.mcap.partial").exists() && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success(), "an interrupted run exits non-zero");
    assert!(String::from_utf8_lossy(&o.stderr).contains("interrupted"));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "interrupted");
    let (ok, text) = common::mcap_check(&d.join("run.mcap"), &["--require-topic", "/run/info"]);
    assert!(ok, "{text}");
}

#[test]
fn compare_without_particles_reproduces_the_linear_time_history() {
    // No particles: the coupled DEM is the SDOF-inerter that pidlab-model integrates exactly.
    // Symplectic Euler at the automatic step (1/2000 of the period, ω dt = 3e-3) is first order;
    // 2e-3 of the peak bounds its error over 3 s (measured 4e-4).
    let o = pidlab()
        .arg("compare")
        .arg(scene("quickstart.toml"))
        .args([
            "--set",
            "particles.count=0",
            "--set",
            "duration_s=3",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let row = &v["coupled"][0];
    for k in [
        "excitation",
        "u_rms_dem_m",
        "u_rms_linear_paper_m",
        "u_rms_linear_identified_m",
        "u_peak_dem_m",
        "force_rms_dem_n",
    ] {
        assert!(row.get(k).is_some(), "key {k}");
    }
    assert!(
        row["particles_effect_on_u"].as_f64().unwrap() < 2e-3,
        "{row}"
    );
    let (d, l) = (
        row["u_rms_dem_m"].as_f64().unwrap(),
        row["u_rms_linear_inertance_only_m"].as_f64().unwrap(),
    );
    assert!((d / l - 1.0).abs() < 1e-3);
}

#[test]
fn validate_writes_the_report_with_stable_keys() {
    let d = tmp("validate");
    let o = pidlab()
        .arg("validate")
        .arg(scene("annulus-riggle.toml"))
        .args([
            "--set",
            "particles.count=30",
            "--set",
            "particles.settle_s=0.05",
            "--frequencies-hz",
            "4,3",
            "--amplitudes-m",
            "0.0004",
            "--cycles",
            "3",
            "--report",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(v["inertance_pass"], true);
    let rows = v["coefficients"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    // Given unsorted, the grid runs (and reports, and maps) in ascending order.
    assert_eq!(rows[0]["frequency_hz"], 3.0);
    assert_eq!(rows[1]["frequency_hz"], 4.0);
    // The verdicts are in report.json, with the range they were judged by.
    let verdicts = v["verdicts"].as_array().unwrap();
    assert_eq!(verdicts.len(), 7);
    assert!(verdicts.iter().all(|x| x["agrees"].is_boolean()));
    assert_eq!(v["agreement_range"][0], 0.8);
    assert!(v["dt_s"].as_f64().unwrap() > 0.0);
    for k in [
        "frequency_hz",
        "amplitude_m",
        "m_eq_kg",
        "c_eq_n_s_per_m",
        "k_eq_n_per_m",
        "c_eq_ci95_n_s_per_m",
        "energy_per_cycle_j",
    ] {
        assert!(rows[0][k].is_number(), "key {k}");
    }
    // Two frequencies fix m_eq and k_eq exactly: their intervals are absent (null), never ±0.
    for k in ["m_eq_ci95_kg", "k_eq_ci95_n_per_m"] {
        assert!(rows[0][k].is_null(), "key {k}: {}", rows[0][k]);
    }
    assert!(rows[0]["c_eq_ci95_n_s_per_m"].as_f64().unwrap() > 0.0);
    assert!(v["rolling_friction"]["ratio"].is_number());
    // The error budget, at the grid's one amplitude (its middle and its largest): the scene,
    // dt/2, the two moduli that are not the scene's 1e8 Pa, and the restitution (0.5) and the
    // sliding friction (0.3) ± 0.1.
    assert_eq!(v["budget"].as_array().unwrap().len(), 1);
    let budget = &v["budget"][0];
    let variants: Vec<&str> = budget["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["variant"].as_str().unwrap())
        .collect();
    assert_eq!(
        variants,
        [
            "scene",
            "dt/2",
            "E = 1e9 Pa",
            "E = 1e10 Pa",
            "e = 0.40",
            "e = 0.60",
            "μ_s = 0.20",
            "μ_s = 0.40"
        ]
    );
    for k in ["restitution_c_eq_change", "friction_c_eq_change"] {
        assert!(budget[k].is_number(), "{k}: {budget}");
    }
    assert_eq!(budget["c_eq_curvature_told"].as_array().unwrap().len(), 2);
    assert!(budget["dt_c_eq_change"].is_number());
    assert_eq!(
        budget["steel_c_eq_change"].as_array().unwrap().len(),
        2,
        "one per frequency"
    );
    assert!(
        budget["rows"][1]["dt_s"].as_f64().unwrap() * 2.0
            == budget["rows"][0]["dt_s"].as_f64().unwrap()
    );
    // V1 coupled ran and passed; every row carries its loop fill (between 0 and 1 for any
    // dissipative loop).
    assert_eq!(
        v["inertance_coupled_pass"], true,
        "{}",
        v["inertance_coupled"]
    );
    let fill = rows[0]["loop_fill"].as_f64().unwrap();
    assert!(fill > 0.0 && fill <= 1.0, "{fill}");
    for f in [
        "report.md",
        "report.html",
        "c_eq.svg",
        "m_eq.svg",
        "loops_0.svg",
        "energy_per_cycle.svg",
        "c_eq_map.svg",
        "dynamic_stiffness_map.svg",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    let (ok, text) = common::mcap_check(
        &d.join("runs.mcap"),
        &["--strict", "--require-topic", "/validate/loop"],
    );
    assert!(ok, "{text}");
    report_renders_in_a_headless_browser(&d);
}

/// report.html is one self-contained page: no reference outside it, and in a real headless
/// Chromium it renders with no console message, every table and every figure drawn (the page's
/// own load check sets data-rendered="ok" only when every inline SVG has a non-empty box). A
/// page with a figure that draws nothing must fail the same check: it can fail.
fn report_renders_in_a_headless_browser(d: &std::path::Path) {
    let page = std::fs::read_to_string(d.join("report.html")).unwrap();
    for external in ["src=\"http", "href=\"http", "<link", "src=\"/", "url(http"] {
        assert!(
            !page.contains(external),
            "report.html refers outside itself: {external}"
        );
    }
    let figures = page.matches("<figure").count();
    // c_eq, energy, m_eq, the two maps and the one amplitude's loops.
    assert_eq!(figures, 6, "figures inline");
    assert!(page.contains("<table>") && page.contains("Systematic-error budget"));
    let Some(browser) = common::chromium() else {
        return;
    };
    let (dom, console) = common::render_in_browser(&browser, &d.join("report.html"));
    assert!(console.is_empty(), "console messages: {console:#?}");
    assert!(
        dom.contains("data-rendered=\"ok\""),
        "not rendered: {}",
        &dom[..dom.len().min(400)]
    );
    assert!(dom.contains(&format!("data-figures=\"{figures}\"")));
    // The negative control: the first figure emptied.
    let i = page.find("<svg").unwrap();
    let j = page[i..].find("</svg>").unwrap() + i + "</svg>".len();
    let broken = format!("{}<svg></svg>{}", &page[..i], &page[j..]);
    std::fs::write(d.join("broken.html"), broken).unwrap();
    let (dom, console) = common::render_in_browser(&browser, &d.join("broken.html"));
    assert!(
        console.iter().any(|l| l.contains("figure 1 drew nothing")),
        "the check missed an empty figure: {console:#?}"
    );
    assert!(dom.contains("data-rendered=\"failed\""));
}
