//! What a Foxglove user sees in a quickstart log: the cavity turns with the flywheel (no
//! particle centre inside a baffle as drawn), every advertised channel publishes, `/run/info`
//! has one shape, and the closure error means the same from the first sample.

use foxglove::Decode as _;
use std::path::PathBuf;
use std::process::Command;

fn scene(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn run(name: &str, sets: &[&str]) -> (PathBuf, Vec<u8>) {
    let d = std::env::temp_dir().join(format!("pidlab-i13-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let out = d.join("run.mcap");
    let mut c = Command::new(env!("CARGO_BIN_EXE_pidlab"));
    c.arg("run").arg(scene("quickstart.toml")).arg("--quiet");
    for s in sets {
        c.args(["--set", s]);
    }
    let o = c.arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&out).unwrap();
    (out, bytes)
}

#[test]
fn the_cavity_turns_with_the_flywheel_and_every_channel_publishes() {
    let (path, bytes) = run("spheres", &["duration_s=0.6"]);
    let report = pidlab_log::check::check_file(&path, &pidlab_log::check::Requirements::default());
    assert!(report.ok(), "{report}");
    // Every logged particle centre was checked against the cavity as drawn.
    assert!(report.particles_checked > 1000, "{report:?}");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    assert!(topics.contains(&"/particles") && !topics.contains(&"/particles/points"));
    let mut infos = Vec::new();
    let mut closure = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/damper/geometry" => {
                let u = foxglove::messages::SceneUpdate::decode(&m.data[..]).unwrap();
                for e in &u.entities {
                    assert_eq!(e.frame_id, "flywheel");
                    assert!(e.frame_locked, "entity {} must ride its frame", e.id);
                }
                // One stands for all: the scene has several PIDs and says so.
                assert!(
                    u.entities
                        .iter()
                        .flat_map(|e| &e.texts)
                        .any(|t| t.text.contains("identical PIDs"))
                );
            }
            "/run/info" => {
                infos.push(serde_json::from_slice::<serde_json::Value>(&m.data).unwrap())
            }
            "/energy" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                closure.push(v["closure_error"].as_f64().unwrap());
            }
            _ => {}
        }
    }
    // /run/info: the same keys in both messages, numbers as numbers.
    assert_eq!(infos.len(), 2);
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&infos[0]), keys(&infos[1]));
    assert_eq!(infos[0]["phase"], "start");
    assert_eq!(infos[0]["status"], "running");
    assert!(infos[0]["summary"].is_null());
    assert_eq!(infos[1]["phase"], "end");
    assert_eq!(infos[1]["status"], "completed");
    for k in ["dampers", "particles", "seed"] {
        assert!(infos[0][k].is_u64() && infos[1][k].is_u64(), "{k}");
    }
    assert!(infos[0]["dt_s"].is_f64());
    // The closure error is small from the first sample (it was 0.99 at t = 0, a ratio to a
    // near-zero turnover): below 1e-3 at t = 0 and 2e-3 throughout.
    assert!(closure[0] < 1e-3, "{:?}", &closure[..5]);
    let worst = closure.iter().copied().fold(0.0_f64, f64::max);
    assert!(worst < 2e-3, "{worst}");
}

#[test]
fn a_points_run_advertises_no_sphere_channel() {
    let (path, bytes) = run(
        "points",
        &["duration_s=0.1", "output.particles_as=\"points\""],
    );
    let report = pidlab_log::check::check_file(&path, &pidlab_log::check::Requirements::default());
    assert!(report.ok(), "{report}");
    assert!(report.particles_checked > 0);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    assert!(topics.contains(&"/particles/points") && !topics.contains(&"/particles"));
}

/// Every topic and message path a Foxglove layout names: `topicPath`, each plot path's
/// `value`, and the 3D panel's `topics` keys; each as (topic, optional field).
fn layout_paths(v: &serde_json::Value, out: &mut Vec<(String, Option<String>)>) {
    let split = |p: &str| -> (String, Option<String>) {
        // "/sdof/state.u": the topic is up to the first '.' after the last '/'.
        let slash = p.rfind('/').unwrap_or(0);
        match p[slash..].find('.') {
            Some(k) => (
                p[..slash + k].to_string(),
                Some(p[slash + k + 1..].to_string()),
            ),
            None => (p.to_string(), None),
        }
    };
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                match (k.as_str(), x) {
                    ("topicPath" | "value", serde_json::Value::String(s)) if s.starts_with('/') => {
                        out.push(split(s))
                    }
                    ("topics", serde_json::Value::Object(t)) => {
                        out.extend(t.keys().map(|k| (k.clone(), None)))
                    }
                    _ => layout_paths(x, out),
                }
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| layout_paths(x, out)),
        _ => {}
    }
}

#[test]
fn the_shipped_layout_names_only_topics_and_fields_that_the_logs_hold() {
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/foxglove/pidlab-layout.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let mut named = Vec::new();
    layout_paths(&layout, &mut named);
    assert!(named.len() >= 15, "{named:?}");
    // The 3D panel follows the flywheel, so the cavity and particles are seen in its frame.
    assert_eq!(layout["configById"]["3D!pidlab"]["followTf"], "flywheel");
    // A spheres log and a points log of the quickstart together hold every named topic; every
    // named field is a property of its topic's JSON schema.
    let mut topics: std::collections::BTreeMap<String, Option<serde_json::Value>> =
        Default::default();
    for (name, sets) in [
        ("layout-spheres", vec!["duration_s=0.05"]),
        (
            "layout-points",
            vec!["duration_s=0.05", "output.particles_as=\"points\""],
        ),
    ] {
        let (_, bytes) = run(name, &sets);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        for c in summary.channels.values() {
            let schema = c
                .schema
                .as_ref()
                .filter(|s| s.encoding == "jsonschema")
                .map(|s| serde_json::from_slice::<serde_json::Value>(&s.data).unwrap());
            topics.insert(c.topic.clone(), schema);
        }
    }
    for (topic, field) in &named {
        let Some(schema) = topics.get(topic) else {
            panic!(
                "the layout names {topic}, which no quickstart log has: {:?}",
                topics.keys()
            );
        };
        if let Some(f) = field {
            let schema = schema
                .as_ref()
                .unwrap_or_else(|| panic!("{topic}.{f}: {topic} is not a JSON topic"));
            assert!(
                schema["properties"].get(f).is_some(),
                "the layout plots {topic}.{f}, which {topic}'s schema does not have"
            );
        }
    }
}

#[test]
fn the_top_view_is_drawn_from_the_log_with_every_particle() {
    let (path, _) = run("top", &["duration_s=0.3"]);
    let svg = path.with_extension("svg");
    let o = Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .args(["plot", "top-view"])
        .arg(&path)
        .args(["--times-s", "0,0.3", "--out"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&svg).unwrap();
    // Two panels of 200 particles each, and the 8 baffles of each panel.
    assert_eq!(text.matches("<circle").count(), 400);
    assert!(text.matches("<polygon").count() >= 16);
    let views = pidlab_log::check::top_views(&path, &[0.3]).unwrap();
    // In the cavity's frame every particle lies in the annulus (walls at 30 and 80 mm).
    for p in &views[0].particles {
        let r = p[0].hypot(p[1]);
        assert!(r > 0.03 && r < 0.08, "{p:?}");
    }
    // It refuses to write over the log.
    let o = Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .args(["plot", "top-view"])
        .arg(&path)
        .arg("--out")
        .arg(&path)
        .output()
        .unwrap();
    assert!(!o.status.success());
}
