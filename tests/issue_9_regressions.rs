//! Regression tests of issue 9 (DEM speed): the thread setting of a scene and of the bench.

use pidlab_dem::Threads;
use pidlab_scene::LoadedScene;
use std::path::PathBuf;
use std::process::Command;

fn scene(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn threads_of(sets: &[&str]) -> Result<Threads, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let l = LoadedScene::load(&scene("annulus-riggle.toml"), &sets).map_err(|e| e.to_string())?;
    let v = l.validate().map_err(|e| e.to_string())?;
    Ok(v.sim.solver.threads)
}

#[test]
fn solver_threads_is_auto_by_default_and_takes_a_count() {
    assert_eq!(threads_of(&[]).unwrap(), Threads::Auto);
    assert_eq!(
        threads_of(&["solver.threads=3"]).unwrap(),
        Threads::Fixed(3)
    );
    assert_eq!(
        threads_of(&["solver.threads=\"auto\""]).unwrap(),
        Threads::Auto
    );
    // The older spelling still reads.
    assert_eq!(
        threads_of(&["solver.parallel=false"]).unwrap(),
        Threads::Fixed(1)
    );
    assert_eq!(
        threads_of(&["solver.parallel=true"]).unwrap(),
        Threads::Auto
    );
}

#[test]
fn a_bad_thread_setting_names_the_key_the_value_and_the_range() {
    for (set, value) in [
        ("solver.threads=0", "0"),
        ("solver.threads=5000", "5000"),
        ("solver.threads=\"many\"", "many"),
    ] {
        let e = threads_of(&[set]).unwrap_err();
        assert!(e.contains("solver.threads"), "{set}: {e}");
        assert!(e.contains(value), "{set}: {e}");
        assert!(e.contains("1..=1024"), "{set}: {e}");
    }
    let e = threads_of(&["solver.threads=2", "solver.parallel=true"]).unwrap_err();
    assert!(e.contains("solver.parallel"), "{e}");
}

#[test]
fn bench_dem_reports_stages_and_memory_per_particle() {
    let o = Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .args([
            "bench",
            "dem",
            "--particles",
            "50",
            "--steps",
            "40",
            "--settle-s",
            "0.001",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let st = &v["stages"];
    assert_eq!(st["steps"], 40);
    let total: f64 = [
        "read_state_s",
        "candidates_s",
        "contacts_s",
        "drive_audit_s",
        "integrate_s",
    ]
    .iter()
    .map(|k| st[k].as_f64().unwrap())
    .sum();
    // The stages are the step, less the two clock reads between them.
    let wall = v["wall_time_s"].as_f64().unwrap();
    assert!(
        total > 0.5 * wall && total <= wall * 1.001,
        "{total} of {wall}"
    );
    assert_eq!(v["threads"], 1, "50 particles run on one thread under auto");
    if cfg!(target_os = "linux") {
        assert!(v["bytes_per_particle"].as_f64().unwrap() > 0.0);
    }
    let o = Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .args(["bench", "dem", "--threads", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--threads") && e.contains("1..=1024"), "{e}");
}
