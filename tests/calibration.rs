//! `pidlab calibrate`, `model rms --calibration`, `model transfer --calibration` and
//! `compare --calibration` end to end on a small bed of the quickstart device.

use std::path::PathBuf;
use std::process::Command;

fn pidlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pidlab"))
}

fn scene(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

const SMALL: [&str; 4] = [
    "--set",
    "particles.count=30",
    "--set",
    "particles.settle_s=0.05",
];

/// A motion that drives the quickstart's softened contacts past the DEM's 5 % overlap guard.
const PAST_THE_GUARD: [&str; 4] = [
    "--set",
    "duration_s=1",
    "--set",
    "excitation.peak_m_per_s2=20",
];

#[test]
fn calibrate_then_design_quantities_from_the_calibration() {
    let d = std::env::temp_dir().join(format!("pidlab-cal-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let cal = d.join("cal.json");
    // Refuses to write over its scene.
    let o = pidlab()
        .arg("calibrate")
        .arg(scene("quickstart.toml"))
        .arg("--out")
        .arg(scene("quickstart.toml"))
        .args(SMALL)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out"));
    let o = pidlab()
        .arg("calibrate")
        .arg(scene("quickstart.toml"))
        .args(SMALL)
        .args([
            "--frequencies-hz",
            "1.5,2.5",
            "--amplitudes-m",
            "0.0002,0.0005",
            "--cycles",
            "2",
            "--out",
        ])
        .arg(&cal)
        .output()
        .unwrap();
    ok(&o);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(v["points"].as_array().unwrap().len(), 4);
    assert_eq!(v["interval"], "cycles");
    assert!(v["scene_hash"].as_str().unwrap().len() >= 8);
    assert!(v["structure"]["mass_kg"].as_f64().unwrap() > 0.0);
    // Stationary: the statistical equivalent linearisation reaches a fixed point, and the
    // calibrated device reduces the response (γ_U < 1) without beating the inertance-free bound
    // of zero.
    let out = ok(&pidlab()
        .args(["model", "rms", "--calibration"])
        .arg(&cal)
        .args(["--s0", "1e-4", "--extrapolate", "--json"])
        .output()
        .unwrap());
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    let g = r["gamma_u"].as_f64().unwrap();
    assert!(g > 0.0 && g < 1.0, "{r}");
    assert!(r["iterations"].as_u64().unwrap() >= 1);
    assert!(r["coefficients"]["c_eq_n_s_per_m"].as_f64().unwrap() >= 0.0);
    // Kanai–Tajimi through the same flags as the non-dimensional analysis.
    ok(&pidlab()
        .args(["model", "rms", "--calibration"])
        .arg(&cal)
        .args([
            "--s0",
            "1e-4",
            "--excitation",
            "kanai-tajimi",
            "--extrapolate",
            "--json",
        ])
        .output()
        .unwrap());
    // Harmonic: at resonance the calibrated structure responds less than the uncontrolled one.
    let out = ok(&pidlab()
        .args(["model", "transfer", "--calibration"])
        .arg(&cal)
        .args([
            "--ground-amplitude-m-per-s2",
            "0.05",
            "--alpha-min",
            "0.9",
            "--alpha-max",
            "1.1",
            "--points",
            "3",
            "--extrapolate",
            "--json",
        ])
        .output()
        .unwrap());
    let t: serde_json::Value = serde_json::from_str(&out).unwrap();
    let mid = &t[1];
    assert!((mid["alpha"].as_f64().unwrap() - 1.0).abs() < 0.01);
    assert!(
        mid["h_u"].as_f64().unwrap() < mid["h_u0"].as_f64().unwrap(),
        "{mid}"
    );
    // Flags that need each other say so.
    let o = pidlab()
        .args(["model", "transfer", "--calibration"])
        .arg(&cal)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--ground-amplitude-m-per-s2"));
    // Held against the coupled DEM on a short run (two seeds: the interval exists).
    let rep = d.join("check");
    // `compare --calibration` on a 0.5 s run of the small bed: the check every case below makes.
    let short_check = || {
        let mut c = pidlab();
        c.arg("compare")
            .arg(scene("quickstart.toml"))
            .args(SMALL)
            .args(["--set", "duration_s=0.5", "--calibration"])
            .arg(&cal);
        c
    };
    let o = short_check()
        .args(["--seeds", "2", "--report"])
        .arg(&rep)
        .output()
        .unwrap();
    ok(&o);
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("comparison.json")).unwrap())
            .unwrap();
    let row = &c["rows"][0];
    assert_eq!(row["seeds"].as_array().unwrap().len(), 2);
    for k in [
        "u_rms_calibrated_m",
        "u_rms_paper_m",
        "u_rms_uncontrolled_m",
        "u_peak_calibrated_m",
    ] {
        assert!(row[k].as_f64().unwrap() > 0.0, "{k}: {row}");
    }
    assert!(row["u_rms_dem_m"]["ci95"].as_f64().unwrap() >= 0.0);
    assert!(rep.join("comparison.svg").exists() && rep.join("comparison.md").exists());
    assert!(row["dem_error"].is_null());
    // The same check kept in a store and run as two shards (each one run, as a job array or two
    // sessions would): the shard that finds both done writes the same rows to the bit, and a
    // run after it reads them back without a run of its own.
    let store = d.join("store");
    let stored = d.join("check-stored");
    for shard in [Some("0/2"), Some("1/2"), None] {
        let mut cmd = short_check();
        cmd.args(["--seeds", "2", "--report"])
            .arg(&stored)
            .arg("--tasks")
            .arg(&store);
        if let Some(s) = shard {
            cmd.args(["--shard", s]);
        }
        let o = cmd.output().unwrap();
        ok(&o);
        let err = String::from_utf8_lossy(&o.stderr);
        let first = shard == Some("0/2");
        assert_eq!(err.contains("1 of 2 coupled DEM runs done"), first, "{err}");
        assert_eq!(stored.join("comparison.json").exists(), !first);
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(stored.join("comparison.json")).unwrap())
            .unwrap();
    assert_eq!(s["rows"], c["rows"]);
    // A stored record run is keyed by the motion's samples, not the record's path: the same
    // records in a folder moved elsewhere find their runs done (no new one in the store).
    let mut text = String::from("# a test record\nt_s,a_m_per_s2\n");
    for k in 0..60 {
        let t = k as f64 * 0.01;
        text.push_str(&format!("{t:.6},{:.9e}\n", (12.0 * t).sin()));
    }
    let held_by = |folder: &str| {
        let r = d.join(folder);
        std::fs::create_dir_all(&r).unwrap();
        std::fs::write(r.join("r1.csv"), &text).unwrap();
        std::fs::write(r.join("index.csv"), "id,record,file\nr1,1,r1.csv\n").unwrap();
        let o = short_check()
            .arg("--records")
            .arg(r.join("index.csv"))
            .args(["--records-count", "1", "--intensities-m-per-s2", "0.5"])
            .args(["--seeds", "1", "--extrapolate", "--json", "--tasks"])
            .arg(d.join("record-store"))
            .output()
            .unwrap();
        let mut j: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
        let runs = std::fs::read_dir(d.join("record-store/points"))
            .unwrap()
            .count();
        // The rows name the record's path (case.sets); every number must be the same.
        for row in j["rows"].as_array_mut().unwrap() {
            row.as_object_mut().unwrap().remove("case");
        }
        (j["rows"].clone(), runs)
    };
    let (first, n1) = held_by("records-here");
    let (moved, n2) = held_by("records-moved");
    assert_eq!(
        (n1, n2),
        (2, 2),
        "the scene's own motion and the record, once each"
    );
    assert_eq!(first, moved);
    // The verdict that scales with c_eq: the particles' dissipation, the DEM's audit against
    // the model's n c_eq ∫ ẋ_d² dt. On this light device (c_eq far below the flywheel branch's
    // optimal damping) the stroke hardly moves with c, so the model's dissipation scales with
    // c_eq to within 10 %: the ×0.5 and ×2 columns sit at half and twice the calibrated one,
    // and a c_eq wrong by two would move the verdict by two.
    let e = &row["energy"];
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let (dem, cal_e) = (f(&e["dem_j"]["value"]), f(&e["calibrated_j"]));
    assert!(dem > 0.0 && cal_e > 0.0, "{e}");
    let share = f(&e["particle_share_of_input"]);
    assert!(share > 0.0 && share < 1.0, "{e}");
    let r1 = f(&e["calibrated_over_dem"]["value"]);
    let (half, double) = (
        f(&e["half_c_over_dem"]) / r1,
        f(&e["double_c_over_dem"]) / r1,
    );
    assert!((half / 0.5 - 1.0).abs() < 0.1, "{e}");
    assert!((double / 2.0 - 1.0).abs() < 0.1, "{e}");
    assert!(e["within_tolerance"].is_boolean());
    // u_rms cannot tell c_eq from zero here (the model with c = 0 is as close to the DEM), and
    // the row says so.
    assert_eq!(row["sensitivity"]["resolution"], "not-informative", "{row}");
    assert!((f(&row["sensitivity"]["no_damping_over_dem"]) - 1.0).abs() < 0.1);
    // The stroke, DEM against model, and the prediction's weight against the grid.
    assert!(f(&row["xd_rms_dem_m"]["value"]) > 0.0 && f(&row["xd_rms_calibrated_m"]) > 0.0);
    for k in ["weight_below_grid", "weight_above_grid"] {
        assert!((0.0..=1.0).contains(&f(&row[k])), "{k}: {row}");
    }
    let md = std::fs::read_to_string(rep.join("comparison.md")).unwrap();
    for t in [
        "tells c_eq from 0",
        "not informative",
        "The particles' dissipation",
        "c × 2 / DEM",
    ] {
        assert!(md.contains(t), "{t}: {md}");
    }
    // A motion that drives the softened contacts past the DEM's overlap guard marks its row
    // (the DEM stopped, and why) instead of ending the check.
    let out = ok(&pidlab()
        .arg("compare")
        .arg(scene("quickstart.toml"))
        .args(SMALL)
        .args(PAST_THE_GUARD)
        .arg("--calibration")
        .arg(&cal)
        .args(["--seeds", "1", "--extrapolate", "--json"])
        .output()
        .unwrap());
    let c: serde_json::Value = serde_json::from_str(&out).unwrap();
    let e = c["rows"][0]["dem_error"].as_str().unwrap();
    assert!(e.contains("overlap guard"), "{e}");
    assert!(c["rows"][0]["u_rms_dem_m"]["value"].is_null());
    // Design with it, confirmed by a short coupled DEM run of the design scene.
    let des = d.join("design");
    let out = ok(&pidlab()
        .arg("design")
        .arg(scene("quickstart.toml"))
        .args(SMALL)
        .args(["--set", "duration_s=0.5"])
        .args([
            "--set",
            "excitation.kind=\"white-noise\"",
            "--set",
            "excitation.cutoff_hz=25",
        ])
        .arg("--calibration")
        .arg(&cal)
        .args([
            "--target-gamma-u",
            "0.99",
            "--s0",
            "1e-4",
            "--confirm-seeds",
            "2",
            "--scatter-records",
            "40",
            "--json",
            "--out",
        ])
        .arg(&des)
        .output()
        .unwrap());
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(j["reached"].is_boolean());
    assert!(j["evaluated"].as_u64().unwrap() > 100);
    let g = j["chosen"]["predicted"]["gamma_u"].as_f64().unwrap();
    if j["reached"] == true {
        assert!(g <= 0.99, "{g}");
    }
    // Inside the calibration: a candidate whose stroke puts more than 5 % of its weight above
    // the calibrated amplitudes is not a design (this small grid reaches 0.5 mm only).
    assert_eq!(j["extrapolated"], false);
    let above = |c: &serde_json::Value| {
        c["predicted"]["coefficients"]["weight_above_grid"]
            .as_f64()
            .unwrap()
    };
    assert!(above(&j["chosen"]) <= 0.05, "{}", j["chosen"]);
    assert!(j["left_outside_grid"].as_u64().unwrap() < j["evaluated"].as_u64().unwrap());
    // Never heavier than needed: the chosen design adds no more mass than the scene's own
    // device when that already reaches the target inside the calibration.
    if j["baseline"]["predicted"]["gamma_u"].as_f64().unwrap() <= 0.99
        && above(&j["baseline"]) <= 0.05
    {
        assert!(
            j["chosen"]["added_mass_kg"].as_f64().unwrap()
                <= j["baseline"]["added_mass_kg"].as_f64().unwrap() + 1e-9
        );
    }
    // One record's γ_U over 40 realisations of the scene's white noise: ordered percentiles, a
    // spread, a share above 1 that is a fraction.
    let sc = &j["record_scatter"];
    assert_eq!(sc["records"], 40, "{sc}");
    let p: Vec<f64> = (0..3)
        .map(|k| sc["percentiles_5_50_95"][k].as_f64().unwrap())
        .collect();
    assert!(p[0] > 0.0 && p[0] <= p[1] && p[1] <= p[2], "{sc}");
    assert!(sc["std"].as_f64().unwrap() > 0.0, "{sc}");
    let above = sc["fraction_above_one"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&above), "{sc}");
    // Confirmed over two seeds: each its own run, the γ_U's the mean of theirs, with an interval.
    let cf = &j["confirmed"];
    let per = cf["seeds"].as_array().unwrap();
    assert_eq!(per.len(), 2, "{cf}");
    assert_ne!(per[0]["seed"], per[1]["seed"]);
    let g: Vec<f64> = per
        .iter()
        .map(|s| s["gamma_u_dem"].as_f64().unwrap())
        .collect();
    assert!(g.iter().all(|&g| g > 0.0), "{cf}");
    let mean = cf["gamma_u_dem"]["value"].as_f64().unwrap();
    assert!((mean - (g[0] + g[1]) / 2.0).abs() < 1e-12, "{cf}");
    assert!(cf["gamma_u_dem"]["ci95"].as_f64().unwrap() >= 0.0, "{cf}");
    for s in per {
        let r = s["gamma_u_calibrated_on_record"].as_f64().unwrap()
            / s["gamma_u_dem"].as_f64().unwrap();
        assert!(r > 0.0 && r.is_finite(), "{cf}");
    }
    assert!(
        cf["gamma_u_calibrated_on_record"]["value"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(j["confirm_error"].is_null());
    // A design the DEM cannot run (its overlap guard stops it) is reported, not an error.
    let out = ok(&pidlab()
        .arg("design")
        .arg(scene("quickstart.toml"))
        .args(SMALL)
        .args(PAST_THE_GUARD)
        .arg("--calibration")
        .arg(&cal)
        .args(["--target-gamma-u", "0.99", "--s0", "1e-4", "--json"])
        .args(["--confirm-seeds", "1", "--extrapolate"])
        .output()
        .unwrap());
    let j2: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(j2["confirmed"].is_null());
    // A harmonic motion has one realisation: no record scatter.
    assert!(j2["record_scatter"].is_null(), "{j2}");
    assert!(
        j2["confirm_error"]
            .as_str()
            .unwrap()
            .contains("overlap guard"),
        "{j2}"
    );
    let toml = std::fs::read_to_string(des.join("design.toml")).unwrap();
    assert!(toml.contains("flywheel_mass_kg"));
    assert!(des.join("design.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}
