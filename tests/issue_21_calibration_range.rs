//! Issue 21, the range of a calibration stated and respected: every prediction says how much of
//! its weight lies below and above the calibrated amplitudes, and one with more than 5 % above
//! is refused (before any DEM run) with the amplitude the grid would need, unless the user
//! takes it, marked, with `--extrapolate`.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `pidlab ARGS` in the repository root: (success, stdout, stderr).
fn pidlab(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const HELD: &str = "docs/results/sec33-held/calibration.json";
const SEC33: &str = "scenes/paper-sec33-white-noise.toml";

/// The share of the Rayleigh weight X³ e^(−X²/2σ²) above `a` σ: (1 + a²/2) e^(−a²/2).
fn tail(a: f64) -> f64 {
    (1.0 + 0.5 * a * a) * (-0.5 * a * a).exp()
}

#[test]
fn a_stationary_prediction_above_the_grid_is_refused_or_taken_marked() {
    // The scene's own white noise against its shipped calibration (amplitudes to 5.2 mm).
    let (ok, _, err) = pidlab(&["model", "rms", "--calibration", HELD, "--scene", SEC33]);
    assert!(!ok);
    assert!(
        err.contains("above the calibrated amplitudes")
            && err.contains("5.200e-3 m")
            && err.contains("--extrapolate"),
        "{err}"
    );
    let (ok, out, err) = pidlab(&[
        "model",
        "rms",
        "--calibration",
        HELD,
        "--scene",
        SEC33,
        "--extrapolate",
        "--json",
    ]);
    assert!(ok, "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["extrapolated"], true, "{r}");
    let c = &r["coefficients"];
    let sigma = r["sigma_xd_m"].as_f64().unwrap();
    let above = c["weight_above_grid"].as_f64().unwrap();
    let below = c["weight_below_grid"].as_f64().unwrap();
    // The shares are the Rayleigh tails at the grid's edges (0.33 and 5.2 mm) to round-off,
    // and the one above is the 5.7 % docs/calibration.md states.
    assert!(
        (above - tail(5.2e-3 / sigma)).abs() < 1e-12,
        "{above} at σ {sigma}"
    );
    assert!(
        (below - (1.0 - tail(3.3e-4 / sigma))).abs() < 1e-9,
        "{below}"
    );
    assert!((above - 0.057).abs() < 0.001, "{above}");
    assert!(c["clamped"].as_bool().unwrap());
    // The amplitude the refusal asked for covers it: the tail above it is the limit.
    let needed: f64 =
        err_number(&pidlab(&["model", "rms", "--calibration", HELD, "--scene", SEC33]).2);
    assert!((tail(needed / sigma) - 0.05).abs() < 2e-4, "{needed}");
}

/// The "a grid reaching X m" number of a refusal.
fn err_number(err: &str) -> f64 {
    let at = err.find("a grid reaching ").expect(err) + "a grid reaching ".len();
    err[at..].split(' ').next().unwrap().parse().expect(err)
}

#[test]
fn a_harmonic_prediction_above_the_grid_is_refused_naming_every_point() {
    // At 0.05 m/s² near resonance the stroke amplitude passes the top row (5.2 mm); far from
    // resonance it stays inside.
    let args = [
        "model",
        "transfer",
        "--calibration",
        HELD,
        "--ground-amplitude-m-per-s2",
        "0.05",
        "--alpha-min",
        "0.5",
        "--alpha-max",
        "2.0",
        "--points",
        "7",
        "--json",
    ];
    let (ok, _, err) = pidlab(&args);
    assert!(!ok);
    assert!(
        err.contains("of 7 points (α = ") && err.contains("--extrapolate"),
        "{err}"
    );
    let mut with = args.to_vec();
    with.push("--extrapolate");
    let (ok, out, err) = pidlab(&with);
    assert!(ok, "{err}");
    let t: serde_json::Value = serde_json::from_str(&out).unwrap();
    for p in t.as_array().unwrap() {
        let x = p["stroke_amplitude_m"].as_f64().unwrap();
        let c = &p["coefficients"];
        // A harmonic stroke lies wholly inside, below or above the grid.
        let (below, above) = (
            c["weight_below_grid"].as_f64().unwrap(),
            c["weight_above_grid"].as_f64().unwrap(),
        );
        assert_eq!(above, if x > 5.2e-3 { 1.0 } else { 0.0 }, "{p}");
        assert_eq!(below, if x < 3.3e-4 { 1.0 } else { 0.0 }, "{p}");
    }
}

#[test]
fn the_held_check_is_refused_before_any_dem_run_when_its_strokes_leave_the_grid() {
    // The harmonic step at resonance drives the stroke far past 5.2 mm: refused by the
    // pre-flight prediction, before the dry run's report and before any DEM step.
    let (ok, out, err) = pidlab(&[
        "--dry-run",
        "compare",
        SEC33,
        "--calibration",
        HELD,
        "--sweep",
        "3",
        "--seeds",
        "2",
    ]);
    assert!(!ok, "{out}");
    assert!(
        err.contains("harmonic α = 1.00 (seed 33): 100 % above") && !out.contains("dry run"),
        "{err}"
    );
    let (ok, out, err) = pidlab(&[
        "--dry-run",
        "compare",
        SEC33,
        "--calibration",
        HELD,
        "--sweep",
        "3",
        "--seeds",
        "2",
        "--extrapolate",
    ]);
    assert!(ok && out.contains("dry run"), "{err}");
}

/// A small bed of the quickstart device (its harmonic at resonance strokes about 3.3 mm).
const SMALL: [&str; 4] = [
    "--set",
    "particles.count=30",
    "--set",
    "particles.settle_s=0.05",
];

#[test]
fn calibrate_cover_extends_the_grid_until_the_prediction_lies_inside() {
    let d = std::env::temp_dir().join(format!("pidlab-i21-cover-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let (narrow, wide) = (d.join("narrow.json"), d.join("wide.json"));
    let s = |p: &std::path::Path| p.display().to_string();
    let calib = |out: &str, cover: bool| {
        let mut a = vec!["calibrate", "scenes/quickstart.toml"];
        a.extend(SMALL);
        a.extend([
            "--frequencies-hz",
            "1.5,2.5",
            "--amplitudes-m",
            "0.0003,0.0005",
            "--cycles",
            "2",
            "--out",
            out,
        ]);
        if cover {
            a.extend(["--cover", "scenes/quickstart.toml"]);
        }
        let (ok, out, err) = pidlab(&a);
        assert!(ok, "{err}");
        out
    };
    calib(&s(&narrow), false);
    let out = calib(&s(&wide), true);
    assert!(out.contains("weight above") && out.contains(" → "), "{out}");
    // The check of the scene's own motion: refused on the narrow grid before any run, taken on
    // the covered one.
    let check = |cal: &str| {
        let mut a = vec!["--dry-run", "compare", "scenes/quickstart.toml"];
        a.extend(SMALL);
        a.extend(["--calibration", cal, "--seeds", "1"]);
        pidlab(&a)
    };
    let (ok, _, err) = check(&s(&narrow));
    assert!(!ok && err.contains("100 % above"), "{err}");
    let (ok, out, err) = check(&s(&wide));
    assert!(ok && out.contains("dry run"), "{err}");
    // The covered grid keeps the asked amplitudes and doubles up from the top, and its
    // harmonic stroke lies inside it.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&wide).unwrap()).unwrap();
    let amps: Vec<f64> = v["amplitudes_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(&amps[..2], &[3e-4, 5e-4], "{amps:?}");
    for w in amps[1..].windows(2) {
        assert!((w[1] / w[0] - 2.0).abs() < 0.05, "{amps:?}");
    }
    // Bad --cover input is refused before any run: a records index without peaks, and a
    // scene of another device, each named.
    let (ok, _, err) = pidlab(
        &[
            &["calibrate", "scenes/quickstart.toml"][..],
            &SMALL,
            &["--out", &s(&d.join("x.json")), "--cover", "x/index.csv"],
        ]
        .concat(),
    );
    assert!(!ok && err.contains("--cover-peaks-m-per-s2"), "{err}");
    let (ok, _, err) = pidlab(
        &[
            &["calibrate", "scenes/quickstart.toml"][..],
            &SMALL,
            &["--out", &s(&d.join("x.json")), "--cover", SEC33],
        ]
        .concat(),
    );
    assert!(
        !ok && err.contains("not the device this calibration describes"),
        "{err}"
    );
    assert!(!d.join("x.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}
