//! End-to-end tests of the `pidlab` binary: the docs/cli.md contract (commands, JSON keys) and the
//! one-line errors for bad input.

use std::process::{Command, Output};

fn pidlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .args(args)
        .output()
        .expect("run pidlab")
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = pidlab(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is one JSON object")
}

/// A failing call: non-zero exit, exactly one line on stderr that contains every `needle`.
fn fails_with(args: &[&str], needles: &[&str]) {
    let o = pidlab(args);
    assert!(!o.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "{args:?}: '{n}' missing in: {err}");
    }
    assert!(!err.to_lowercase().contains("panicked"), "{err}");
    assert!(o.stdout.is_empty(), "nothing on stdout for a failure");
}

const M1_IWN1: [&str; 10] = [
    "--mu", "0.048", "--xi1", "0.02", "--xi2", "0.015", "--delta1", "0.062", "--delta2", "0.01",
];

#[test]
fn model_rms_json_has_the_contract_keys() {
    let mut a = vec!["model", "rms"];
    a.extend(M1_IWN1);
    a.push("--json");
    let v = json(&a);
    for k in [
        "gamma_u",
        "gamma_fd",
        "sigma_u",
        "sigma_fd",
        "sigma_u0",
        "sigma_fd0",
    ] {
        assert!(v[k].as_f64().is_some_and(f64::is_finite), "key {k}");
    }
    // Paper's M1 IWN-1 row: γ_U = 0.60, γ_Fd = 1.17.
    assert!((v["gamma_u"].as_f64().unwrap() - 0.60).abs() < 0.005);
    assert!((v["gamma_fd"].as_f64().unwrap() - 1.17).abs() < 0.01);
    // The quadrature method gives the same numbers (Decision 1).
    a.extend([
        "--method",
        "quadrature",
        "--excitation",
        "kanai-tajimi",
        "--ground-damping",
        "0.6",
    ]);
    let q = json(&a);
    let mut l = a.clone();
    l.retain(|s| *s != "quadrature");
    let pos = l.iter().position(|s| *s == "--method").unwrap();
    l.insert(pos + 1, "lyapunov");
    let y = json(&l);
    let (gq, gy) = (
        q["gamma_u"].as_f64().unwrap(),
        y["gamma_u"].as_f64().unwrap(),
    );
    assert!((gq / gy - 1.0).abs() < 1e-6);
}

#[test]
fn optimize_json_has_the_contract_keys() {
    for m in ["fixed-point", "performance-cost", "tmd"] {
        let v = json(&["optimize", m, "--target-gamma-u", "0.6", "--json"]);
        for k in [
            "mu", "xi2", "delta1", "delta2", "gamma_u", "gamma_fd", "psi",
        ] {
            assert!(v[k].as_f64().is_some_and(f64::is_finite), "{m}: key {k}");
        }
        assert!((v["gamma_u"].as_f64().unwrap() - 0.6).abs() < 1e-6, "{m}");
    }
}

#[test]
fn table2_json_has_twelve_rows_with_paper_values() {
    let v = json(&["table2", "--json"]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    for r in rows {
        assert!(["M1", "M2", "TMD"].contains(&r["method"].as_str().unwrap()));
        for k in [
            "mu", "xi2", "delta1", "delta2", "gamma_u", "gamma_fd", "psi",
        ] {
            assert!(r[k].as_f64().is_some(), "key {k}");
        }
        assert!(r["paper"]["gamma_fd"].as_f64().is_some());
    }
    let conds: Vec<&str> = rows
        .iter()
        .map(|r| r["condition"].as_str().unwrap())
        .collect();
    assert!(conds.contains(&"IWN-1") && conds.contains(&"TSS-2"));
    // Readable output names the known misprint.
    let o = pidlab(&["table2"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("misprint"));
}

#[test]
fn model_coefficients_json_has_the_contract_keys() {
    let v = json(&["model", "coefficients", "--json"]);
    for k in [
        "inertance_kg",
        "inertance_ratio_mu1",
        "particle_inertance_kg",
        "mu2",
        "lambda_paper",
        "lambda_consistent",
        "damping_n_s_per_m",
        "stiffness_n_per_m",
    ] {
        assert!(v[k].as_f64().is_some_and(f64::is_finite), "key {k}");
    }
    // m_in = 2π² (r0² + r²) m0 / P² for the default device (m0 4.8 kg, r0 16 mm, r 109 mm, P 10 mm).
    let m_in =
        2.0 * std::f64::consts::PI.powi(2) * (0.016f64.powi(2) + 0.109f64.powi(2)) * 4.8 / 1e-4;
    assert!((v["inertance_kg"].as_f64().unwrap() / m_in - 1.0).abs() < 1e-12);
}

#[test]
fn model_transfer_writes_csv_and_json() {
    let dir = std::env::temp_dir().join(format!("pidlab-cli-transfer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("h.csv");
    let svg = dir.join("h.svg");
    let mut a = vec!["model", "transfer"];
    a.extend(M1_IWN1);
    let (c, s) = (
        csv.to_str().unwrap().to_string(),
        svg.to_str().unwrap().to_string(),
    );
    a.extend([
        "--alpha-min",
        "0.5",
        "--alpha-max",
        "2",
        "--points",
        "101",
        "--csv",
        &c,
        "--svg",
        &s,
        "--json",
    ]);
    let v = json(&a);
    assert_eq!(v["alpha"].as_array().unwrap().len(), 101);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("alpha,h_u,h_fd,h_u0,h_fd0,h_u1"));
    assert_eq!(text.lines().count(), 102);
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn model_map_writes_csv_and_svg() {
    let dir = std::env::temp_dir().join(format!("pidlab-cli-map-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let v = json(&[
        "model",
        "map",
        "--figure",
        "6",
        "--points",
        "9",
        "--out-dir",
        d,
        "--json",
    ]);
    assert_eq!(v["points"].as_u64(), Some(729));
    let csv = std::fs::read_to_string(dir.join("fig6_gamma_u.csv")).unwrap();
    assert!(csv.starts_with("mu,xi2,delta2,gamma_u"));
    assert_eq!(v["svg"].as_array().unwrap().len(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_gets_a_one_line_error_naming_flag_value_and_range() {
    let base = [
        "model", "rms", "--xi1", "0.02", "--xi2", "0.015", "--delta1", "0.062",
    ];
    let with = |extra: &[&'static str]| {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(extra);
        v
    };
    fails_with(&with(&["--mu", "-0.1"]), &["--mu", "-0.1", "(0, 100]"]);
    fails_with(&with(&["--mu", "NaN"]), &["--mu", "NaN", "finite"]);
    fails_with(&with(&["--mu", "inf"]), &["--mu", "finite"]);
    fails_with(&with(&["--mu", "abc"]), &["--mu", "abc"]);
    fails_with(&base, &["--mu"]);
    fails_with(
        &[
            "model",
            "rms",
            "--mu",
            "0.05",
            "--xi1",
            "0.02",
            "--xi2",
            "0.01",
            "--delta1",
            "0.05",
            "--excitation",
            "kanai-tajimi",
            "--ground-damping",
            "0",
        ],
        &["--ground-damping", "0", "(0, 10]"],
    );
    // Fixed point needs δ2 < μ < 1: a target no design reaches names the flag.
    fails_with(
        &["optimize", "fixed-point", "--target-gamma-u", "0.01"],
        &["--target-gamma-u", "0.01"],
    );
    fails_with(
        &["optimize", "fixed-point", "--target-gamma-u", "1.5"],
        &["--target-gamma-u", "1.5", "(0, 1)"],
    );
    fails_with(
        &["optimize", "tmd", "--target-gamma-u", "0.6", "--xi1", "-1"],
        &["--xi1", "-1"],
    );
    fails_with(
        &["optimize", "performance-cost", "--target-gamma-u", "0.1"],
        &["--target-gamma-u", "0.1", "performance-cost"],
    );
    fails_with(
        &["model", "coefficients", "--screw-lead-m", "0"],
        &["--screw-lead-m", "0", "> 0"],
    );
    fails_with(
        &["model", "coefficients", "--frequency-hz", "-2"],
        &["--frequency-hz", "-2"],
    );
    fails_with(
        &["model", "coefficients", "--restitution", "1.5"],
        &["--restitution", "1.5", "(0, 1]"],
    );
    fails_with(
        &["table2", "--ground-damping", "-0.45"],
        &["--ground-damping", "-0.45"],
    );
    fails_with(
        &["model", "map", "--figure", "7", "--points", "1"],
        &["--points", "1"],
    );
    fails_with(
        &[
            "model", "map", "--figure", "7", "--fixed", "0", "--points", "3",
        ],
        &["--fixed", "0"],
    );
}

#[test]
fn help_states_units() {
    let o = pidlab(&["model", "coefficients", "--help"]);
    let h = String::from_utf8_lossy(&o.stdout);
    for unit in [", kg", "lead P, m", ", Pa", ", Hz", "kg/m³"] {
        assert!(h.contains(unit), "help lacks '{unit}'");
    }
}
