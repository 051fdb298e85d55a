//! Regression tests of the defects of issue 8 ("stand alone"), one test each.

use pidlab_scene::{LoadedScene, ValidateOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> PathBuf {
    root().join("scenes").join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pidlab-i8-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pidlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn an_output_that_names_the_scene_is_refused_and_the_scene_survives() {
    let d = tmp("out-is-scene");
    let q = d.join("q.toml");
    std::fs::copy(scene("impact.toml"), &q).unwrap();
    let before = std::fs::read(&q).unwrap();
    let o = pidlab(&["run", s(&q), "--out", s(&q), "--quiet"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("--out") && e.contains("input scene"), "{e}");
    assert_eq!(std::fs::read(&q).unwrap(), before, "the scene was changed");
    assert!(!d.join("q.toml.partial").exists());
    // The same file through another spelling of its path.
    let other = format!("{}/./q.toml", d.display());
    let o = pidlab(&["run", s(&q), "--csv", &other, "--quiet"]);
    assert!(!o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&q).unwrap(), before);
}

#[test]
fn two_outputs_on_one_file_are_refused_before_the_first_step() {
    let d = tmp("same-outputs");
    let x = d.join("same.x");
    let o = pidlab(&[
        "run",
        s(&scene("impact.toml")),
        "--out",
        s(&x),
        "--csv",
        s(&x),
        "--quiet",
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("--csv") && e.contains("--out"), "{e}");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "nothing written");
    // An output named like another's .partial file.
    let o = pidlab(&[
        "run",
        s(&scene("impact.toml")),
        "--out",
        s(&d.join("r.mcap")),
        "--summary",
        s(&d.join("r.mcap.partial")),
        "--quiet",
    ]);
    assert!(!o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_string_where_a_number_belongs_names_its_key() {
    let l = LoadedScene::load(
        &scene("quickstart.toml"),
        &["structure.mass_kg=\"heavy\"".into()],
    );
    let e = l.unwrap_err().to_string();
    assert!(e.contains("structure.mass_kg"), "{e}");
    assert!(e.contains("heavy") || e.contains("string"), "{e}");
    // In the file too: the key, and the line of the value.
    let text = std::fs::read_to_string(scene("quickstart.toml"))
        .unwrap()
        .replace("restitution = 0.5", "restitution = \"bouncy\"");
    let e = LoadedScene::from_text(&text, "s.toml", root().join("scenes"), &[])
        .unwrap_err()
        .to_string();
    let line = text.lines().position(|l| l.contains("bouncy")).unwrap() + 1;
    assert!(
        e.starts_with(&format!("s.toml:{line}:")) && e.contains("particles.restitution"),
        "{e}"
    );
}

#[test]
fn scene_check_and_run_derive_the_same_dt_without_a_peak() {
    // A coupled scene scaled by `scale` instead of `peak_m_per_s2`: the check used a placeholder
    // peak of 1 m/s² for the impact speed (so a smaller dt) where the run used the record.
    let d = tmp("same-dt");
    let text = std::fs::read_to_string(scene("quickstart.toml"))
        .unwrap()
        .replace("peak_m_per_s2 = 0.02", "scale = 0.02");
    let p = d.join("scaled.toml");
    std::fs::write(&p, text).unwrap();
    let o = pidlab(&["scene", "check", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let check: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = pidlab(&[
        "run",
        s(&p),
        "--quiet",
        "--set",
        "duration_s=0.002",
        "--set",
        "particles.settle_s=0",
        "--summary",
        s(&d.join("run.json")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
    assert_eq!(check["dt_s"], run["dt_s"], "check and run disagree on dt");
    // And the library says the same.
    let l = LoadedScene::load(&p, &[]).unwrap();
    assert_eq!(
        l.validate().unwrap().derived.dt_s,
        check["dt_s"].as_f64().unwrap()
    );
}

#[test]
fn a_tiny_dt_is_refused_unless_forced_and_its_cost_is_stated() {
    let sets = ["solver.dt_s=1e-30".to_string()];
    let l = LoadedScene::load(&scene("annulus-riggle.toml"), &sets).unwrap();
    let e = l.validate().unwrap_err().to_string();
    assert!(
        e.contains("solver.dt_s") && e.contains("--force") && e.contains(":"),
        "{e}"
    );
    let v = l.validate_with(&ValidateOptions { force: true }).unwrap();
    assert!(
        v.derived.particle_steps > 1e30,
        "{}",
        v.derived.particle_steps
    );
    // scene check prints the cost before anyone waits for it.
    let o = pidlab(&[
        "scene",
        "check",
        s(&scene("annulus-riggle.toml")),
        "--set",
        "solver.dt_s=1e-30",
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("particle-steps") && out.contains("estimated wall time"),
        "{out}"
    );
    let o = pidlab(&[
        "scene",
        "check",
        s(&scene("annulus-riggle.toml")),
        "--set",
        "solver.dt_s=1e-30",
    ]);
    assert!(!o.status.success());
}

#[test]
fn a_user_dt_above_the_automatic_step_warns() {
    let auto = LoadedScene::load(&scene("annulus-riggle.toml"), &[])
        .unwrap()
        .validate()
        .unwrap()
        .derived
        .dt_auto_s;
    // Twice the automatic step is still under half the critical time (safety 0.15).
    let sets = [format!("solver.dt_s={:e}", 2.0 * auto)];
    let v = LoadedScene::load(&scene("annulus-riggle.toml"), &sets)
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!(v.derived.dt_auto_s, auto);
    assert!(
        v.warnings
            .iter()
            .any(|w| w.contains("above the automatic step")),
        "{:?}",
        v.warnings
    );
    let sets = [format!("solver.dt_s={:e}", 0.5 * auto)];
    let v = LoadedScene::load(&scene("annulus-riggle.toml"), &sets)
        .unwrap()
        .validate()
        .unwrap();
    assert!(v.warnings.is_empty(), "{:?}", v.warnings);
}

#[test]
fn the_contact_law_is_a_structured_object_in_summary_and_log() {
    let d = tmp("contact-law");
    let o = pidlab(&[
        "run",
        s(&scene("impact.toml")),
        "--quiet",
        "--summary",
        s(&d.join("run.json")),
        "--out",
        s(&d.join("run.mcap")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
    let law = &v["contact_law"];
    assert_eq!(law["normal"]["kind"], "hertz", "{law}");
    assert_eq!(law["damping"]["kind"], "restitution", "{law}");
    assert_eq!(law["restitution"], 0.7, "{law}");
    // The log's metadata holds the same object as JSON text.
    let o = pidlab(&["inspect", s(&d.join("run.mcap")), "--json"]);
    let ins: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let info = &ins["run_info"];
    assert_eq!(info["contact_law"]["normal"]["kind"], "hertz", "{info}");
}

#[test]
fn compare_refuses_a_stepped_sine_of_one_point() {
    let o = pidlab(&["compare", s(&scene("quickstart.toml")), "--sweep", "1"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("--sweep") && e.contains(">= 2"), "{e}");
}

#[test]
fn an_unsorted_grid_is_sorted_before_the_runs() {
    use pidlab_validate::report::Grid;
    let g = Grid::new(vec![3.0, 1.0, 2.0, 1.0], vec![0.0008, 0.0002], 4).unwrap();
    assert_eq!(g.frequencies_hz, vec![1.0, 2.0, 3.0]);
    assert_eq!(g.amplitudes_m, vec![0.0002, 0.0008]);
    assert!(Grid::new(vec![2.0, 2.0], vec![0.001], 4).is_err());
    // One steady cycle has no interval (issue 11): refused; two are the fewest.
    assert!(Grid::new(vec![1.0, 2.0], vec![0.001], 1).is_err());
    assert!(Grid::new(vec![1.0, 2.0], vec![0.001], 2).is_ok());
    // The library names its field; the CLI names its flag (issue 22).
    let e = Grid::new(vec![1.0, 2.0], vec![0.001], 1)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cycles = 1 is out of range") && !e.contains("--"),
        "{e}"
    );
    let o = pidlab(&["validate", s(&scene("quickstart.toml")), "--cycles", "1"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("--cycles = 1 is out of range: allowed >= 2"),
        "{e}"
    );
}

#[test]
fn rolling_friction_without_motion_is_an_error_not_zero() {
    use pidlab_validate::runs::{Error, rolling_friction};
    let cfg = pidlab_dem::bench_scene::annulus_riggle(8, pidlab_dem::Threads::Fixed(1));
    // A floor that does not move: ẍ_d ≡ 0, so m_add and F_r cannot be separated.
    match rolling_friction(&cfg, 0.0, 3.0) {
        Err(Error::Singular { .. }) => {}
        other => panic!("expected a singular fit, got {other:?}"),
    }
    // No species at all: an error naming the problem, not an index out of bounds.
    let mut none = cfg.clone();
    none.species.clear();
    assert!(rolling_friction(&none, 0.0002, 3.0).is_err());
}

#[test]
fn a_record_that_goes_back_in_time_names_its_line_in_scene_check() {
    let d = tmp("record-back");
    std::fs::write(d.join("back.csv"), "t,a\n0,0\n0.01,0.1\n0.005,0.2\n").unwrap();
    let text = std::fs::read_to_string(scene("quickstart.toml"))
        .unwrap()
        .replace(
            "kind = \"harmonic\"\nfrequency_hz = 1.9492              # sqrt(k/m)/(2 pi)",
            "kind = \"record\"\npath = \"back.csv\"",
        );
    assert!(text.contains("back.csv"));
    let p = d.join("rec.toml");
    std::fs::write(&p, text).unwrap();
    let e = LoadedScene::load(&p, &[])
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("excitation.path") && e.contains("back.csv:4"),
        "{e}"
    );
}
