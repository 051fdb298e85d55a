//! Issue 19: a newcomer's first hour. Each test reproduces a user's command: a records index
//! read relative to itself and checked before any run, outputs that cannot be written refused
//! before any work, a calibration of another device refused in words and units, record units
//! read from the header, an override's error named as the override's, runs that say what they
//! do (no outputs, no structure, a clamped time), and long commands that report progress.

mod common;

use common::pidlab_in_root as pidlab;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pidlab-i19-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

const HELD: &str = "docs/results/sec33-held/calibration.json";
const SEC33: &str = "scenes/paper-sec33-white-noise.toml";

/// A short record in the format `tools/fema-p695-records.py` writes.
fn write_record(path: &Path, header: &str) {
    let mut text = format!("# a test record\n{header}\n");
    for k in 0..400 {
        let t = k as f64 * 0.01;
        text.push_str(&format!("{t:.6},{:.9e}\n", 0.5 * (2.0 * t).sin()));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_records_index_is_read_relative_to_itself_and_checked_before_any_run() {
    // docs/calibration.md's command failed as written: the record's path was resolved against
    // the scene's folder, and the error named a scene line the user never wrote.
    let d = tmp("index");
    std::fs::create_dir_all(d.join("records")).unwrap();
    write_record(&d.join("records/01-a.csv"), "t_s,a_m_per_s2");
    write_record(&d.join("records/01-b.csv"), "t_s,a_m_per_s2");
    let index = d.join("records/index.csv");
    std::fs::write(
        &index,
        "id,record,file\n01-a,1,01-a.csv\n01-b,1,\"01-b.csv\"\n",
    )
    .unwrap();
    let args = |index: &Path| {
        vec![
            "--dry-run".to_string(),
            "compare".into(),
            SEC33.into(),
            "--calibration".into(),
            HELD.into(),
            "--records".into(),
            s(index),
            "--records-count".into(),
            "2".into(),
            "--intensities-m-per-s2".into(),
            "0.05,0.1".into(),
            "--seeds".into(),
            "2".into(),
        ]
    };
    let a = args(&index);
    let (ok, out, err) = pidlab(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(ok, "{err}");
    assert!(
        out.contains("dry run") && out.contains("coupled DEM runs"),
        "{out}"
    );
    // A row whose record is missing: named by the index's file and row, before any run.
    std::fs::write(&index, "id,record,file\n01-a,1,01-a.csv\n02-a,2,02-a.csv\n").unwrap();
    let a: Vec<String> = args(&index).into_iter().skip(1).collect(); // not a dry run
    let (ok, _, err) = pidlab(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok);
    assert!(
        err.contains("index.csv:3") && err.contains("02-a.csv") && !err.contains(SEC33),
        "{err}"
    );
    assert!(!err.contains("coupled DEM runs"), "nothing ran: {err}");
    // A record the reader cannot understand is reported at the index row too.
    write_record(&d.join("records/01-b.csv"), "t (s),a (ft/s^2)");
    std::fs::write(&index, "id,record,file\n01-a,1,01-a.csv\n01-b,1,01-b.csv\n").unwrap();
    let (ok, _, err) = pidlab(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        !ok && err.contains("index.csv:3") && err.contains("ft/s^2"),
        "{err}"
    );
}

#[test]
fn an_output_that_cannot_be_written_is_refused_before_any_work() {
    let d = tmp("outputs");
    let nodir = d.join("nodir");
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let missing = |name: &str| s(&nodir.join(name));
    let under_file = s(&file.join("sub"));
    for args in [
        vec!["run", "scenes/impact.toml", "--summary", &missing("x.json")],
        vec!["run", "scenes/impact.toml", "--out", &missing("x.mcap")],
        vec!["run", "scenes/impact.toml", "--csv", &missing("x.csv")],
        vec![
            "calibrate",
            "scenes/annulus-riggle.toml",
            "--out",
            &missing("cal.json"),
        ],
        vec![
            "settle",
            "scenes/annulus-riggle.toml",
            "--out",
            &missing("bed.json"),
        ],
        vec![
            "plot",
            "top-view",
            "docs/results/none.mcap",
            "--out",
            &missing("top.svg"),
        ],
        vec![
            "model",
            "transfer",
            "--mu",
            "0.041",
            "--xi1",
            "0.02",
            "--xi2",
            "0.004",
            "--delta1",
            "0.032",
            "--delta2",
            "0.01",
            "--alpha-min",
            "0.5",
            "--alpha-max",
            "1.5",
            "--points",
            "11",
            "--csv",
            &missing("h.csv"),
        ],
    ] {
        let (ok, _, err) = pidlab(&args);
        assert!(!ok, "{args:?}");
        assert!(
            err.contains("the folder") && err.contains("nodir does not exist"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("os error"), "{args:?}: {err}");
    }
    for args in [
        vec![
            "validate",
            "scenes/annulus-riggle.toml",
            "--report",
            &under_file,
        ],
        vec![
            "design",
            SEC33,
            "--target-gamma-u",
            "0.95",
            "--calibration",
            HELD,
            "--out",
            &under_file,
        ],
        vec![
            "sweep",
            "run",
            "scenes/sweeps/quickstart-grid.toml",
            "--out",
            &under_file,
        ],
    ] {
        let (ok, _, err) = pidlab(&args);
        assert!(!ok, "{args:?}");
        assert!(err.contains("cannot be made"), "{args:?}: {err}");
    }
    // A folder output that does not exist yet is made: the dry run accepts it.
    let (ok, out, err) = pidlab(&[
        "--dry-run",
        "validate",
        "scenes/annulus-riggle.toml",
        "--report",
        &s(&d.join("new/report")),
    ]);
    assert!(ok && out.contains("dry run"), "{err}");
    assert!(!d.join("new").exists(), "a dry run creates nothing");
}

#[test]
fn a_calibration_of_another_device_is_refused_naming_each_difference() {
    // The same γ_U came out for 50 particles at E = 1e8 Pa as for the calibration's 200 at 1e9.
    let d = tmp("device");
    let text = std::fs::read_to_string(root().join(SEC33)).unwrap();
    let other = text
        .replace("\ncount = 200\n", "\ncount = 50\n")
        .replace("youngs_modulus_pa = 1.0e9", "youngs_modulus_pa = 1.0e8");
    assert_ne!(text, other);
    let scene = d.join("other.toml");
    std::fs::write(&scene, other).unwrap();
    let (ok, _, err) = pidlab(&["model", "rms", "--calibration", HELD, "--scene", &s(&scene)]);
    assert!(!ok);
    assert!(
        err.contains("particles in one PID: 200 in the calibration, 50 in the scene")
            && err.contains("Young's modulus of the particles (Pa): 1e9 in the calibration, 1e8"),
        "{err}"
    );
    assert!(!err.contains("None") && !err.contains("Some("), "{err}");
    // With the flag it warns and goes on; the JSON names the scene that was used.
    let (ok, out, err) = pidlab(&[
        "model",
        "rms",
        "--calibration",
        HELD,
        "--scene",
        &s(&scene),
        "--allow-other-device",
        // The scene's own white noise puts 5.7 % of its weight above this calibration's grid
        // (issue 21's range check, apart from the device's): taken, marked.
        "--extrapolate",
        "--json",
    ]);
    assert!(ok && err.contains("warning"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_ne!(v["scene_hash"], v["calibration_scene_hash"]);
    // The scene it was made on passes.
    let (ok, out, _) = pidlab(&[
        "model",
        "rms",
        "--calibration",
        HELD,
        "--scene",
        SEC33,
        "--extrapolate",
        "--json",
    ]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["spectrum"]["s0"].is_number());
}

#[test]
fn a_record_names_its_unit_and_extra_columns_need_a_choice() {
    let d = tmp("units");
    let scene_text = |record: &str| {
        std::fs::read_to_string(root().join("scenes/quickstart.toml"))
            .unwrap()
            .replace(
                "kind = \"harmonic\"\nfrequency_hz = 1.9492              # sqrt(k/m)/(2 pi)\npeak_m_per_s2 = 0.02",
                &format!("kind = \"record\"\npath = \"{record}\""),
            )
    };
    // Three columns: refused at `scene check` (it took the second silently).
    let mut text = String::from("time_s;v_m_per_s;accel_g\n");
    for k in 0..400 {
        let t = k as f64 * 0.01;
        text.push_str(&format!("{t};{};{}\n", 0.1 * t, 0.01 * (3.0 * t).sin()));
    }
    std::fs::write(d.join("three.csv"), text).unwrap();
    let scene = d.join("record.toml");
    std::fs::write(&scene, scene_text("three.csv")).unwrap();
    assert!(
        std::fs::read_to_string(&scene)
            .unwrap()
            .contains("three.csv")
    );
    let (ok, _, err) = pidlab(&["scene", "check", &s(&scene)]);
    assert!(!ok && err.contains("excitation.column"), "{err}");
    let (ok, _, err) = pidlab(&[
        "scene",
        "check",
        &s(&scene),
        "--set",
        "excitation.column=\"accel\"",
    ]);
    assert!(ok, "{err}");
}

#[test]
fn an_overrides_error_is_reported_as_the_overrides() {
    let (ok, _, err) = pidlab(&[
        "scene",
        "check",
        "scenes/quickstart.toml",
        "--set",
        "particles.restitution=1.5",
    ]);
    assert!(!ok);
    assert!(
        err.contains("set by the override particles.restitution=1.5")
            && err.contains("particles.restitution = 1.5 is out of range"),
        "{err}"
    );
    // Not at a line:column of the file: the user wrote no such line.
    assert!(err.contains("quickstart.toml: (set by"), "{err}");
}

#[test]
fn a_run_says_what_it_wrote_and_what_it_measured() {
    // No outputs: said so. A prescribed drive: no structure, so no u to report.
    let (ok, _, err) = pidlab(&["run", "scenes/impact.toml", "--set", "duration_s=0.001"]);
    assert!(ok, "{err}");
    assert!(err.contains("no --out, --summary or --csv"), "{err}");
    assert!(
        err.contains("no structure (prescribed drive)") && !err.contains("u_rms = 0"),
        "{err}"
    );
}

#[test]
fn a_top_view_beyond_the_log_says_which_instant_it_drew() {
    let d = tmp("top");
    let log = d.join("q.mcap");
    let (ok, _, err) = pidlab(&[
        "run",
        "scenes/quickstart.toml",
        "--quiet",
        "--set",
        "duration_s=0.2",
        "--out",
        &s(&log),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = pidlab(&[
        "plot",
        "top-view",
        &s(&log),
        "--times-s",
        "0,5",
        "--out",
        &s(&d.join("top.svg")),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("--times-s 5") && err.contains("drew those"),
        "{err}"
    );
    assert!(!err.contains("--times-s 0:"), "t = 0 is in the log: {err}");
}

#[test]
fn a_long_command_reports_its_progress_when_not_on_a_terminal() {
    // calibrate printed nothing for 80 s: off a terminal it prints a line per point done.
    let d = tmp("progress");
    let (ok, _, err) = pidlab(&[
        "calibrate",
        "scenes/annulus-riggle.toml",
        "--set",
        "particles.count=20",
        "--frequencies-hz",
        "2,4",
        "--amplitudes-m",
        "0.0004",
        "--cycles",
        "2",
        "--out",
        &s(&d.join("cal.json")),
    ]);
    assert!(ok, "{err}");
    for k in 0..=2 {
        assert!(
            err.contains(&format!("calibration points (DEM runs): {k} of 2 done")),
            "{err}"
        );
    }
    assert!(err.contains("left"), "{err}");
}
