//! Sweeps (docs/sweeps.md): the file's errors with their lines, stable ids, shards that
//! partition the plan, beds settled once and reused bit for bit, and a sweep interrupted by
//! SIGINT and SIGKILL that resumes with nothing finished redone and the same table at the end.

use pidlab_sweep::{Plan, RunOptions, Selection, Spec};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pidlab-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small sweep of the quickstart device: 2 axes × 3 seeds, 12 short tasks.
fn small_sweep(dir: &Path, extra: &str) -> PathBuf {
    let scene = root().join("scenes/quickstart.toml");
    let text = format!(
        "scene = {scene:?}\nseeds = 3\n{extra}\n[set]\nduration_s = 0.04\n\"particles.settle_s\" = 0.01\n\
         \"output.rate_hz\" = 100\n\n[axes]\n\"excitation.peak_m_per_s2\" = [0.02, 0.08]\n\
         \"particles.count\" = [20, 40]\n",
        scene = scene.display().to_string()
    );
    let p = dir.join("small.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn spec_err(text: &str) -> String {
    let d = tmp("err");
    let p = d.join("bad.toml");
    let text = text.replace(
        "SCENE",
        &format!(
            "{:?}",
            root().join("scenes/quickstart.toml").display().to_string()
        ),
    );
    std::fs::write(&p, &text).unwrap();
    match Spec::load(&p).and_then(|s| Plan::new(&s)) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_sweep_files_are_refused_with_file_line_and_key() {
    let e = spec_err("scene = SCENE\nseedz = 3\n");
    assert!(e.contains("bad.toml:2:1") && e.contains("seedz"), "{e}");
    let e = spec_err("scene = SCENE\n\n[axes]\n\"particles.count\" = []\n");
    assert!(
        e.contains("bad.toml:4:") && e.contains("particles.count") && e.contains("empty"),
        "{e}"
    );
    // An axis value out of the scene's range: refused before any task runs, at the axis's line.
    let e = spec_err("scene = SCENE\n[axes]\n\"particles.restitution\" = [0.5, 1.5]\n");
    assert!(
        e.contains("bad.toml:3:") && e.contains("particles.restitution") && e.contains("1.5"),
        "{e}"
    );
    // An unknown scene key.
    let e = spec_err("scene = SCENE\n[axes]\n\"particles.colour\" = [1, 2]\n");
    assert!(e.contains("bad.toml:3:") && e.contains("colour"), "{e}");
    // A record that does not parse.
    let d = tmp("rec");
    std::fs::create_dir_all(d.join("records")).unwrap();
    std::fs::write(d.join("records/broken.AT2"), "not a record\n").unwrap();
    let p = d.join("s.toml");
    std::fs::write(
        &p,
        format!(
            "scene = {:?}\n\n[records]\nfolder = \"records\"\nintensities_m_per_s2 = [1.0]\n",
            root().join("scenes/quickstart.toml").display().to_string()
        ),
    )
    .unwrap();
    let e = Spec::load(&p).unwrap_err().to_string();
    assert!(e.contains("s.toml:3:") && e.contains("broken.AT2"), "{e}");
    // zip of unequal axes.
    let e = spec_err(
        "scene = SCENE\ncombine = \"zip\"\n[axes]\n\"particles.count\" = [20, 40]\n\"excitation.peak_m_per_s2\" = [0.02]\n",
    );
    assert!(e.contains("bad.toml:5:"), "{e}");
}

#[test]
fn ids_are_stable_distinct_and_shards_partition_the_plan() {
    let d = tmp("plan");
    let p = small_sweep(&d, "");
    let a = Plan::new(&Spec::load(&p).unwrap()).unwrap();
    let b = Plan::new(&Spec::load(&p).unwrap()).unwrap();
    assert_eq!(a.tasks.len(), 12);
    assert_eq!(a, b, "the same sweep plans the same tasks");
    let ids: std::collections::BTreeSet<_> = a.tasks.iter().map(|t| t.id.clone()).collect();
    assert_eq!(ids.len(), 12);
    for n in [1, 3, 5, 12, 20] {
        let mut all: Vec<usize> = (0..n)
            .flat_map(|i| a.shard(i, n))
            .map(|t| t.index)
            .collect();
        all.sort();
        assert_eq!(all, (0..12).collect::<Vec<_>>(), "{n} shards");
    }
    // Seeds × counts settle the beds; the excitation's peak does not enter a bed.
    let beds: std::collections::BTreeSet<_> = a.tasks.iter().map(|t| t.bed.clone()).collect();
    assert!(
        beds.len() <= 6,
        "{} beds for 3 seeds × 2 counts",
        beds.len()
    );
}

#[test]
fn a_run_from_a_shared_bed_equals_settling_inline() {
    // The sweep settles each bed once; a task from it must give the summary a plain run gives.
    let d = tmp("bed");
    let p = small_sweep(&d, "");
    let plan = Plan::new(&Spec::load(&p).unwrap()).unwrap();
    let t = &plan.tasks[5];
    let out = d.join("out");
    let r = pidlab_sweep::run(
        &plan,
        &out,
        &Selection::Task(t.id.clone()),
        &RunOptions::default(),
        &|_| {},
    )
    .unwrap();
    assert_eq!((r.completed, r.beds_settled), (1, 1));
    let swept: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("tasks").join(&t.id).join("summary.json")).unwrap(),
    )
    .unwrap();
    let loaded = pidlab_scene::LoadedScene::load(&plan.scene, &t.sets).unwrap();
    let valid = loaded.validate().unwrap();
    let inline = pidlab_run::Runner::new(&loaded, &valid)
        .unwrap()
        .run(&mut [])
        .summary;
    for k in [
        "u_rms_m",
        "force_rms_n",
        "energy_input_j",
        "dissipated_tangential_j",
        "steps",
    ] {
        let a = swept[k].as_f64().unwrap();
        let b = serde_json::to_value(&inline).unwrap()[k].as_f64().unwrap();
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "{k}: {a} from the bed, {b} settled inline"
        );
    }
}

fn pidlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pidlab"))
}

fn summaries(out: &Path) -> Vec<(PathBuf, std::time::SystemTime)> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(out.join("tasks")) {
        for e in rd.flatten() {
            let p = e.path().join("summary.json");
            if let Ok(m) = std::fs::metadata(&p) {
                v.push((p, m.modified().unwrap()));
            }
        }
    }
    v.sort();
    v
}

/// Starts `pidlab sweep run`, waits until `k` summaries exist, sends `signal`, waits for it.
fn interrupt(sweep: &Path, out: &Path, k: usize, signal: &str) -> std::process::ExitStatus {
    let mut child = pidlab()
        .args(["sweep", "run"])
        .arg(sweep)
        .arg("--out")
        .arg(out)
        .args(["--jobs", "1", "--quiet"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while summaries(out).len() < k && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
    child.wait().unwrap()
}

#[cfg(unix)]
#[test]
fn an_interrupted_sweep_resumes_with_nothing_redone_and_the_same_table() {
    let d = tmp("resume");
    let p = small_sweep(&d, "");
    // The reference: one uninterrupted run.
    let straight = d.join("straight");
    assert!(
        pidlab()
            .args(["sweep", "run"])
            .arg(&p)
            .arg("--out")
            .arg(&straight)
            .arg("--quiet")
            .status()
            .unwrap()
            .success()
    );
    assert!(
        pidlab()
            .args(["sweep", "collect"])
            .arg(&straight)
            .stdout(Stdio::null())
            .status()
            .unwrap()
            .success()
    );

    let out = d.join("out");
    let s = interrupt(&p, &out, 2, "-INT");
    assert!(!s.success(), "an interrupted sweep exits non-zero");
    let after_int = summaries(&out);
    assert!(
        after_int.len() >= 2 && after_int.len() < 12,
        "{} summaries after SIGINT",
        after_int.len()
    );
    let s = interrupt(&p, &out, after_int.len() + 2, "-KILL");
    assert!(!s.success());
    let after_kill = summaries(&out);
    assert!(after_kill.len() < 12, "the kill came too late");
    // What finished before is never redone: the same files, untouched.
    for (f, t) in &after_int {
        let now = after_kill
            .iter()
            .find(|(g, _)| g == f)
            .expect("a finished task was lost");
        assert_eq!(*t, now.1, "{} was rewritten", f.display());
    }
    let o = pidlab()
        .args(["sweep", "run"])
        .arg(&p)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        msg.contains(&format!("{} already complete", after_kill.len())),
        "{msg}"
    );
    let done = summaries(&out);
    assert_eq!(done.len(), 12);
    for (f, t) in &after_kill {
        assert_eq!(
            *t,
            done.iter().find(|(g, _)| g == f).unwrap().1,
            "{} was redone",
            f.display()
        );
    }
    assert!(
        pidlab()
            .args(["sweep", "collect"])
            .arg(&out)
            .stdout(Stdio::null())
            .status()
            .unwrap()
            .success()
    );
    let a = std::fs::read(straight.join("results.csv")).unwrap();
    let b = std::fs::read(out.join("results.csv")).unwrap();
    assert_eq!(
        String::from_utf8_lossy(&a),
        String::from_utf8_lossy(&b),
        "the resumed table differs"
    );
    // A plot per numeric axis and response, with the interval over seeds.
    let svg = std::fs::read_to_string(out.join("plots/u_rms_m-vs-particles_count.svg")).unwrap();
    assert!(svg.contains("mean over seeds") && svg.contains("1σ"));
}

#[test]
fn settle_writes_a_bed_that_a_scene_starts_from_and_a_foreign_one_is_refused() {
    let d = tmp("settle");
    let bed = d.join("bed.json");
    let sets = [
        "--set",
        "particles.count=30",
        "--set",
        "particles.settle_s=0.01",
    ];
    let o = pidlab()
        .arg("settle")
        .arg(root().join("scenes/quickstart.toml"))
        .args(sets)
        .arg("--out")
        .arg(&bed)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let from = format!("particles.from={:?}", bed.display().to_string());
    let scene = root().join("scenes/quickstart.toml");
    let l = pidlab_scene::LoadedScene::load(&scene, &["particles.count=30".into(), from.clone()])
        .unwrap();
    let v = l.validate().unwrap();
    assert!(v.bed.is_some() && v.settle_s == 0.0);
    // Another particle count: the bed is not this scene's.
    let l = pidlab_scene::LoadedScene::load(&scene, &["particles.count=31".into(), from]).unwrap();
    let e = l.validate().unwrap_err().to_string();
    assert!(
        e.contains("particles.from") && e.contains("fingerprint"),
        "{e}"
    );
}

#[test]
fn the_v3_grid_in_shards_equals_the_grid_in_one_go() {
    // Two shards into one folder, then the run that finds every point: the rows must be those
    // of runs::coefficients to the bit, and the bed is settled once.
    let scene = root().join("scenes/annulus-riggle.toml");
    let sets = ["particles.count=30".to_string()];
    let loaded = pidlab_scene::LoadedScene::load(&scene, &sets).unwrap();
    let valid = loaded.validate().unwrap();
    let grid = pidlab_validate::report::Grid::new(vec![1.0, 2.0], vec![0.0002, 0.0004], 3).unwrap();
    let d = tmp("v3");
    use pidlab_sweep::grid::{V3, v3};
    for i in 0..2 {
        let s = Selection::Shard { index: i, count: 3 };
        match v3(&d, &loaded, &valid, &grid, &s, 2, &|| {}).unwrap() {
            V3::Partial { done, total } => assert!(done < total),
            V3::Complete(..) => panic!("two of three shards cannot complete the grid"),
        }
    }
    let V3::Complete(rows, _) = v3(&d, &loaded, &valid, &grid, &Selection::All, 2, &|| {}).unwrap()
    else {
        panic!("the last run completes the grid");
    };
    assert_eq!(
        std::fs::read_dir(d.join("beds")).unwrap().count(),
        1,
        "one bed for the grid"
    );
    let (direct, _) = pidlab_validate::runs::coefficients(
        &valid.sim,
        valid.settle_s,
        &grid.frequencies_hz,
        &grid.amplitudes_m,
        grid.cycles,
        &|| {},
    )
    .unwrap();
    // Debug text compares NaN (no interval, two frequencies) as equal, bit for bit otherwise.
    assert_eq!(format!("{rows:?}"), format!("{direct:?}"));
}

#[test]
fn records_are_swept_at_every_intensity() {
    // Two PEER records at two intensities: four tasks, each a record run scaled to its peak.
    let d = tmp("records");
    std::fs::create_dir_all(d.join("records")).unwrap();
    for (name, k) in [("a.AT2", 1.0), ("b.AT2", -0.5)] {
        let mut text = String::from(
            "PEER NGA STRONG MOTION DATABASE RECORD\nTEST 1999, STATION, 0\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   40, DT=   .0050 SEC\n",
        );
        for i in 0..40 {
            text += &format!("  {:.4E}\n", k * 0.01 * (i as f64 * 0.7).sin());
        }
        std::fs::write(d.join("records").join(name), text).unwrap();
    }
    let p = d.join("s.toml");
    std::fs::write(
        &p,
        format!(
            "scene = {:?}\n[set]\nduration_s = 0.02\n\"particles.count\" = 20\n\"particles.settle_s\" = 0.005\n\n[records]\nfolder = \"records\"\nintensities_m_per_s2 = [0.5, 1.0]\n",
            root().join("scenes/quickstart.toml").display().to_string()
        ),
    )
    .unwrap();
    let plan = Plan::new(&Spec::load(&p).unwrap()).unwrap();
    assert_eq!(plan.tasks.len(), 4);
    let names: Vec<_> = plan
        .tasks
        .iter()
        .map(|t| (t.record.clone().unwrap(), t.intensity_m_per_s2.unwrap()))
        .collect();
    assert_eq!(names[0], ("a.AT2".to_string(), 0.5));
    assert_eq!(names[3], ("b.AT2".to_string(), 1.0));
    let out = d.join("out");
    let r = pidlab_sweep::run(
        &plan,
        &out,
        &Selection::All,
        &RunOptions::default(),
        &|_| {},
    )
    .unwrap();
    assert_eq!(r.completed, 4, "{:?}", r.failed);
    // All four share one bed: the excitation does not enter it.
    assert_eq!(r.beds_settled, 1);
    let c = pidlab_sweep::collect(&out).unwrap();
    let table = std::fs::read_to_string(c.results_csv).unwrap();
    assert!(
        table
            .lines()
            .nth(1)
            .unwrap()
            .contains("a.AT2,0.5,completed"),
        "{table}"
    );
}
