//! Issue 21, the range of a calibration stated and respected: every prediction says how much of
//! its weight lies below and above the calibrated amplitudes, and one with more than 5 % above
//! is refused (before any DEM run) with the amplitude the grid would need, unless the user
//! takes it, marked, with `--extrapolate`.

mod common;

use common::pidlab_in_root as pidlab;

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
    // The covered grid keeps the asked amplitudes and doubles up from the top (the last step
    // at most to the reach), and its harmonic stroke lies inside it.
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
        assert!(w[1] / w[0] > 1.0 && w[1] / w[0] < 2.05, "{amps:?}");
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
        !ok && err.contains("--cover") && err.contains("does not describe"),
        "{err}"
    );
    assert!(!d.join("x.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A records index of `n` short records (sines of rising frequency, 4 s at 100 Hz) in `dir`.
fn write_index(dir: &std::path::Path, n: usize) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let mut index = String::from("id,record,file\n");
    for k in 1..=n {
        let mut text = String::from("t_s,a_m_per_s2\n");
        for i in 0..400 {
            let t = i as f64 * 0.01;
            let f = 1.5 + 0.2 * k as f64;
            text.push_str(&format!(
                "{t:.2},{:.6e}\n",
                (2.0 * std::f64::consts::PI * f * t).sin() * (1.0 - t / 4.0)
            ));
        }
        std::fs::write(dir.join(format!("{k:02}-a.csv")), text).unwrap();
        index.push_str(&format!("{k:02}-a,{k},{k:02}-a.csv\n"));
    }
    let p = dir.join("index.csv");
    std::fs::write(&p, index).unwrap();
    p
}

#[test]
fn design_on_a_record_suite_holds_the_peak_drift_percentile_within_the_limits() {
    let d = std::env::temp_dir().join(format!("pidlab-i21-suite-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let index = write_index(&d.join("records"), 4);
    let s = |p: &std::path::Path| p.display().to_string();
    let cal = d.join("cal.json");
    // 5 % structural damping: the uncontrolled peak drift is then Sa/ω² of the suite's own
    // spectrum, which the Sa scaling must reproduce.
    let sets = [
        "--set",
        "particles.count=30",
        "--set",
        "particles.settle_s=0.05",
        "--set",
        "structure.damping_ratio=0.05",
    ];
    let mut a = vec!["calibrate", "scenes/quickstart.toml"];
    a.extend(sets);
    let (idx, out) = (s(&index), s(&cal));
    a.extend([
        "--frequencies-hz",
        "1.5,2.5",
        "--amplitudes-m",
        "0.0002,0.0005",
        "--cycles",
        "2",
        "--cover",
        &idx,
        "--cover-peaks-m-per-s2",
        "0.01",
        "--cover-records-count",
        "4",
        "--out",
        &out,
    ]);
    let (ok, _, err) = pidlab(&a);
    assert!(ok, "{err}");
    let design = |extra: &[&str]| {
        let mut a = vec!["design", "scenes/quickstart.toml"];
        a.extend(sets);
        a.extend(["--calibration", &out, "--suite", &idx, "--suite-count", "4"]);
        a.extend(extra);
        pidlab(&a)
    };
    // Bad input is refused before any work, naming the flag.
    let (ok, _, err) = design(&["--suite-pga-m-per-s2", "0.01", "--no-confirm"]);
    assert!(!ok && err.contains("--target-peak-drift-m"), "{err}");
    let (ok, _, err) = design(&["--target-peak-drift-m", "1e-3", "--no-confirm"]);
    assert!(!ok && err.contains("--suite-pga-m-per-s2"), "{err}");
    let (ok, _, err) = design(&[
        "--target-peak-drift-m",
        "1e-3",
        "--suite-pga-m-per-s2",
        "0.01",
        "--percentile",
        "70",
    ]);
    assert!(!ok && err.contains("--percentile = 70"), "{err}");
    // A target between the scene's device and no device: the least added mass that reaches it
    // at the 84th percentile, within a stroke limit, confirmed by the DEM on two records.
    let (ok, out_json, err) = design(&[
        "--suite-pga-m-per-s2",
        "0.01",
        "--target-peak-drift-m",
        "1e-3",
        "--stroke-limit-m",
        "0.01",
        "--confirm-records",
        "2",
        "--json",
    ]);
    assert!(ok, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out_json).unwrap();
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let c = &j["chosen"]["score"];
    assert_eq!(c["records"].as_array().unwrap().len(), 4);
    if j["reached"] == true {
        assert!(f(&c["peak_drift_p84_m"]) <= 1e-3, "{c}");
    }
    assert!(f(&c["max_stroke_m"]) <= 0.01, "{c}");
    // The 84th percentile lies between the median and the largest record's peak.
    let peaks: Vec<f64> = c["records"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| f(&r["peak_drift_m"]))
        .collect();
    let max = peaks.iter().cloned().fold(0.0, f64::max);
    assert!(f(&c["peak_drift_median_m"]) <= f(&c["peak_drift_p84_m"]));
    assert!(f(&c["peak_drift_p84_m"]) <= max);
    // Every record scaled to the asked PGA.
    for r in j["suite"].as_array().unwrap() {
        assert!((f(&r["peak_m_per_s2"]) / 0.01 - 1.0).abs() < 1e-12, "{r}");
    }
    let cf = j["confirmed"].as_array().unwrap();
    assert_eq!(cf.len(), 2);
    for r in cf {
        assert!(r["dem_error"].is_null(), "{r}");
        assert!(f(&r["peak_drift_dem_m"]) > 0.0 && f(&r["calibrated_over_dem"]) > 0.0);
    }
    // A target no candidate reaches is said to be missed, and the least drift within the
    // limits is shown: no smaller than the reached design's.
    let (ok, miss_json, err) = design(&[
        "--suite-pga-m-per-s2",
        "0.01",
        "--target-peak-drift-m",
        "1e-9",
        "--stroke-limit-m",
        "0.01",
        "--no-confirm",
        "--json",
    ]);
    assert!(ok, "{err}");
    let m: serde_json::Value = serde_json::from_str(&miss_json).unwrap();
    assert_eq!(m["reached"], false);
    assert_eq!(m["within_limits"], true);
    let least = f(&m["chosen"]["score"]["peak_drift_p84_m"]);
    assert!(
        least <= f(&c["peak_drift_p84_m"]) && least > 1e-9,
        "{least}"
    );
    // Scaled on Sa(T1, 5 %): the uncontrolled structure (5 % damped, at T1) peaks at Sa/ω² on
    // every record, to round-off.
    let (ok, out_json, err) = design(&[
        "--suite-sa-m-per-s2",
        "0.02",
        "--target-peak-drift-m",
        "1e-3",
        "--no-confirm",
        "--extrapolate",
        "--json",
    ]);
    assert!(ok, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out_json).unwrap();
    let w2 = (2.0 * std::f64::consts::PI * 1.9492_f64).powi(2);
    for r in j["chosen"]["score"]["records"].as_array().unwrap() {
        let sa = f(&r["uncontrolled_peak_drift_m"]) * w2;
        assert!((sa / 0.02 - 1.0).abs() < 1e-3, "{r}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn model_intensities_reports_the_particles_share_and_the_locked_ring_per_intensity() {
    let d = std::env::temp_dir().join(format!("pidlab-i21-int-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let index = write_index(&d.join("records"), 4);
    let idx = index.display().to_string();
    let run = |extra: &[&str]| {
        let mut a = vec![
            "model",
            "intensities",
            "--calibration",
            HELD,
            "--scene",
            SEC33,
            "--records",
            &idx,
            "--records-count",
            "4",
        ];
        a.extend(extra);
        pidlab(&a)
    };
    // Bad input is refused first, naming the flag and the range.
    let (ok, _, err) = run(&["--pga-m-per-s2", "0.05,0"]);
    assert!(
        !ok && err.contains("--pga-m-per-s2 = 0") && err.contains("> 0"),
        "{err}"
    );
    // 2 m/s² drives strokes far above the 5.2 mm grid: refused, with the reach.
    let (ok, _, err) = run(&["--pga-m-per-s2", "2"]);
    assert!(
        !ok && err.contains("--extrapolate") && err.contains("--amplitudes-m"),
        "{err}"
    );
    let (ok, out, err) = run(&["--pga-m-per-s2", "0.02,0.04", "--extrapolate", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // The locked ring: 200 spheres of 4 mm (7800 kg/m³) at 80 − 4 mm on a 10 mm lead,
    // 4π² M r²/P² (Eq. 7 with the ring's J).
    let pi = std::f64::consts::PI;
    let mass = 200.0 * 4.0 / 3.0 * pi * 0.004f64.powi(3) * 7800.0;
    let ring = 4.0 * pi * pi * mass * 0.076f64.powi(2) / 0.01f64.powi(2);
    let m_lock = v["locked_inertance_kg"].as_f64().unwrap();
    assert!(
        (m_lock / ring - 1.0).abs() < 1e-12,
        "{m_lock} against {ring}"
    );
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    for r in rows {
        let share = f(r, "particle_share");
        assert!(share > 0.0 && share < 1.0, "{r}");
        // The particles' damping can only lower the response it is left out of.
        assert!(
            f(r, "rms_ratio") <= f(r, "rms_ratio_without_damping"),
            "{r}"
        );
        assert!(f(r, "gamma_u_stationary") < f(r, "gamma_u_stationary_without_damping"));
        assert!((f(r, "m_eq_over_locked") - f(r, "m_eq_kg") / m_lock).abs() < 1e-12);
        // Γ = r (2π σ_vd/P)²/g at the median record's stroke velocity.
        let w = 2.0 * pi * f(r, "sigma_vd_median_m_per_s") / 0.01;
        assert!((f(r, "centrifugal_number") / (0.076 * w * w / 9.81) - 1.0).abs() < 1e-12);
    }
    // Twice the intensity: about twice the stroke (the model is nearly linear here) and four
    // times Γ.
    let (a, b) = (&rows[0], &rows[1]);
    let x = f(b, "sigma_xd_median_m") / f(a, "sigma_xd_median_m");
    assert!((x - 2.0).abs() < 0.3, "stroke ratio {x}");
    let g = f(b, "centrifugal_number") / f(a, "centrifugal_number");
    assert!(
        (g / (x * x) - 1.0).abs() < 0.15,
        "Γ ratio {g}, stroke ratio {x}"
    );
}
