//! Issue 18: what Foxglove draws is what the DEM computed. The particles are logged in the
//! housing's frame (the DEM's own), the cavity turns in it, and the housing is placed by what it
//! rides on; the checker places every sphere through `/tf` and fails a log where one reaches
//! through a drawn wall further than the DEM's own largest overlap; the particles sit on `/tf`
//! times and the drawing ends at the final time; every JSON field says its unit; no plot of the
//! shipped layout mixes scales; `pidlab inspect` prints the run's summary.

use foxglove::Decode as _;
use pidlab_log::check::{Requirements, check_file};
use pidlab_log::{Frames, Geometry, HousingFrame, ParticlesAs, RunLog, field};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pidlab-i18-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The quickstart run by the binary for `duration_s`, with extra `--set`s: its log.
fn run_quickstart(name: &str, sets: &[&str]) -> PathBuf {
    let out = dir(name).join("run.mcap");
    let mut c = Command::new(env!("CARGO_BIN_EXE_pidlab"));
    c.arg("run")
        .arg(root().join("scenes/quickstart.toml"))
        .arg("--quiet");
    for s in sets {
        c.args(["--set", s]);
    }
    let o = c.arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// One 1 s quickstart log on the ground housing, shared by the tests that only read it.
fn ground_log() -> &'static Path {
    static LOG: OnceLock<PathBuf> = OnceLock::new();
    LOG.get_or_init(|| run_quickstart("ground", &["duration_s=1.0"]))
}

/// (log time ns, message) of every message on `topic`.
fn messages(path: &Path, topic: &str) -> Vec<(u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.log_time, m.data.to_vec()))
        .collect()
}

/// (parent, child) of every transform on `/tf`.
fn edges(path: &Path) -> BTreeSet<(String, String)> {
    messages(path, "/tf")
        .iter()
        .flat_map(|(_, d)| {
            foxglove::messages::FrameTransforms::decode(&d[..])
                .unwrap()
                .transforms
        })
        .map(|t| (t.parent_frame_id, t.child_frame_id))
        .collect()
}

#[test]
fn every_sphere_is_drawn_inside_its_cavity_on_either_housing() {
    // The DEM's largest overlap bounds how far a drawn sphere may reach through a drawn wall;
    // before this issue a 2 s quickstart drew one 0.235 R through the wall (the cavity rode
    // the structure by u, the particles stayed in the ground's frame).
    let structure = run_quickstart(
        "structure",
        &["duration_s=0.6", "damper.housing=\"structure\""],
    );
    for (path, parent) in [
        (ground_log().to_path_buf(), "world"),
        (structure, "structure"),
    ] {
        let report = check_file(&path, &Requirements::default());
        assert!(report.ok(), "{report}");
        assert!(report.particles_checked > 1000, "{report:?}");
        assert!(
            report.dem_overlap_ratio > 0.0 && report.max_reach_ratio <= report.dem_overlap_ratio,
            "reach {} R, the DEM's own overlap {} R",
            report.max_reach_ratio,
            report.dem_overlap_ratio
        );
        let e = edges(&path);
        for (p, c) in [
            ("world", "structure"),
            (parent, "housing"),
            ("housing", "flywheel"),
        ] {
            assert!(
                e.contains(&(p.into(), c.into())),
                "{p} → {c} missing: {e:?}"
            );
        }
        assert_eq!(e.len(), 3, "{e:?}");
        for (_, d) in messages(&path, "/particles") {
            let u = foxglove::messages::SceneUpdate::decode(&d[..]).unwrap();
            assert!(u.entities.iter().all(|x| x.frame_id == "housing"));
        }
    }
}

#[test]
fn the_checker_fails_particles_drawn_offset_from_their_cavity() {
    // The same DEM states logged twice: as the DEM computed them (passes), and drawn the way
    // logs were drawn before this issue, the cavity riding the structure while the particles
    // stay where the ground is (fails, by about u/R).
    let scene = pidlab_scene::LoadedScene::load(
        &root().join("scenes/quickstart.toml"),
        &[
            "duration_s=0.6".into(),
            "output.particles_rate_hz=500".into(),
        ],
    )
    .unwrap();
    let valid = scene.validate().unwrap();
    let mut rec = pidlab_run::Recorder {
        keep_particles: true,
        ..Default::default()
    };
    let out = pidlab_run::Runner::new(&scene, &valid)
        .unwrap()
        .run(&mut [&mut rec]);
    assert!(out.error.is_none());
    let d = dir("offset");
    let write = |name: &str, frames: Frames, offset: bool| -> PathBuf {
        let path = d.join(name);
        let t = field("t", "time, s");
        let state = [t, field("max_overlap_ratio", "overlap, dimensionless")];
        let fields: [(&str, &[pidlab_log::Field]); 3] = [
            ("/sdof/state", &[t]),
            ("/damper/state", &state),
            ("/energy", &[t]),
        ];
        let mut log = RunLog::create(&path, ParticlesAs::Spheres, &fields, frames).unwrap();
        let c = valid.sim.cavity;
        log.geometry(
            0.0,
            &Geometry {
                inner_radius_m: c.inner_radius_m,
                outer_radius_m: c.outer_radius_m,
                height_m: c.height_m,
                baffles: c.baffles,
                baffle_thickness_m: c.baffle_thickness_m,
                flywheel_radius_m: 0.109,
                dampers: 5,
            },
        );
        let mut frames_at: BTreeMap<u64, &Vec<pidlab_dem::ParticleState>> = BTreeMap::new();
        for (t, ps) in &rec.particles {
            frames_at.insert((t * 1e9).round() as u64, ps);
        }
        for s in &rec.samples {
            log.transforms(s.t_s, s.u_m, s.theta_rad);
            let j = serde_json::json!({"t": s.t_s});
            log.json("/sdof/state", s.t_s, &j).unwrap();
            log.json("/energy", s.t_s, &j).unwrap();
            log.json(
                "/damper/state",
                s.t_s,
                &serde_json::json!({"t": s.t_s, "max_overlap_ratio": s.max_overlap_ratio}),
            )
            .unwrap();
            if let Some(ps) = frames_at.get(&((s.t_s * 1e9).round() as u64)) {
                let shift = if offset { s.u_m } else { 0.0 };
                let pos: Vec<[f64; 3]> = ps
                    .iter()
                    .map(|p| [p.position_m[0] - shift, p.position_m[1], p.position_m[2]])
                    .collect();
                let r: Vec<f64> = ps.iter().map(|p| p.radius_m).collect();
                log.particles(s.t_s, &pos, &r, None);
            }
        }
        log.finish().unwrap()
    };
    let good_log = write("as-computed.mcap", Frames::default(), false);
    let good = check_file(&good_log, &Requirements::default());
    assert!(good.ok(), "{good}");
    let on_structure = Frames {
        housing: HousingFrame::Structure,
        ..Frames::default()
    };
    let bad_log = write("offset.mcap", on_structure, true);
    let bad = check_file(&bad_log, &Requirements::default());
    // `.ci/run` sets this to hold both logs against the independent Python checker too
    // (tools/check-mcap.py must pass the first and fail the second).
    if let Some(keep) = std::env::var_os("PIDLAB_I18_LOGS") {
        for p in [&good_log, &bad_log] {
            std::fs::copy(p, Path::new(&keep).join(p.file_name().unwrap())).unwrap();
        }
    }
    assert!(!bad.ok());
    assert!(
        bad.errors
            .iter()
            .any(|e| e.contains("reach through a wall")),
        "{bad}"
    );
    let u_peak = rec.samples.iter().map(|s| s.u_m.abs()).fold(0.0, f64::max);
    assert!(
        bad.max_reach_ratio > 2.0 * bad.dem_overlap_ratio && u_peak / 0.004 > 0.05,
        "reach {} R, DEM overlap {} R, u peak {} R",
        bad.max_reach_ratio,
        bad.dem_overlap_ratio,
        u_peak / 0.004
    );
    eprintln!(
        "as computed: reach {:.4} R (DEM overlap {:.4} R); offset by u: {:.4} R (u peak {:.4} R)",
        good.max_reach_ratio,
        good.dem_overlap_ratio,
        bad.max_reach_ratio,
        u_peak / 0.004
    );
}

#[test]
fn particles_sit_on_tf_times_and_the_drawing_ends_at_the_final_time() {
    let path = ground_log();
    let tf: BTreeSet<u64> = messages(path, "/tf").iter().map(|m| m.0).collect();
    let particles = messages(path, "/particles");
    assert!(particles.len() > 20);
    for (ns, _) in &particles {
        assert!(tf.contains(ns), "particles at {ns} ns, no /tf then");
    }
    let end: serde_json::Value =
        serde_json::from_slice(&messages(path, "/run/info").last().unwrap().1).unwrap();
    let final_ns = (end["summary"]["duration_s"].as_f64().unwrap() * 1e9).round() as u64;
    let last_tf = *tf.iter().last().unwrap();
    assert_eq!(last_tf, final_ns, "the last /tf is at the final time");
    assert!(particles.last().unwrap().0 <= last_tf);
}

#[test]
fn every_json_field_says_what_it_is_and_its_unit() {
    let bytes = std::fs::read(ground_log()).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let units = [
        ", s",
        ", m",
        ", m/s",
        ", m/s^2",
        ", rad",
        ", rad/s",
        ", N",
        ", N m",
        ", J",
        ", count",
        ", dimensionless",
    ];
    let mut seen = 0;
    for c in summary.channels.values() {
        if !["/sdof/state", "/damper/state", "/energy"].contains(&c.topic.as_str()) {
            continue;
        }
        let schema: serde_json::Value =
            serde_json::from_slice(&c.schema.as_ref().unwrap().data).unwrap();
        for (k, p) in schema["properties"].as_object().unwrap() {
            let d = p["description"].as_str().unwrap_or_default();
            assert!(
                units.iter().any(|u| d.ends_with(u)),
                "{}.{k}: description {d:?} names no unit",
                c.topic
            );
            seen += 1;
        }
        if c.topic == "/damper/state" {
            let d = schema["properties"]["force_is"]["description"]
                .as_str()
                .unwrap();
            assert!(d.contains("ONE PID") && d.contains("dampers"), "{d}");
        }
    }
    assert_eq!(seen, 6 + 9 + 14);
}

#[test]
fn no_plot_of_the_shipped_layout_mixes_scales() {
    // One quantity per axis scale: within a plot, the series' ranges over the run differ by at
    // most 100x (x_d once shared an axis with theta, T_p with F_IS: each small one was a flat
    // line); the energy plot carries the structure's elastic energy, the largest stored term.
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/foxglove/pidlab-layout.json")).unwrap(),
    )
    .unwrap();
    let mut ranges: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for topic in ["/sdof/state", "/damper/state", "/energy"] {
        for (_, d) in messages(ground_log(), topic) {
            let v: serde_json::Value = serde_json::from_slice(&d).unwrap();
            for (k, x) in v.as_object().unwrap() {
                let x = x.as_f64().unwrap();
                let r = ranges
                    .entry(format!("{topic}.{k}"))
                    .or_insert((f64::INFINITY, f64::NEG_INFINITY));
                *r = (r.0.min(x), r.1.max(x));
            }
        }
    }
    let mut plotted = BTreeSet::new();
    let mut plots = 0;
    for (id, cfg) in layout["configById"].as_object().unwrap() {
        if !id.starts_with("Plot!") {
            continue;
        }
        plots += 1;
        let spans: Vec<(String, f64)> = cfg["paths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let v = p["value"].as_str().unwrap().to_string();
                let (lo, hi) = ranges[&v];
                plotted.insert(v.clone());
                (v, hi - lo)
            })
            .collect();
        let max = spans.iter().map(|s| s.1).fold(0.0, f64::max);
        let min = spans.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        assert!(
            min > 0.0 && max / min <= 100.0,
            "{id} mixes scales: {spans:?}"
        );
    }
    assert!(plots >= 6);
    for v in [
        "/energy.elastic_structure_j",
        "/damper/state.theta",
        "/damper/state.xd",
        "/damper/state.torque_particles",
        "/damper/state.force_is",
    ] {
        assert!(plotted.contains(v), "the layout does not plot {v}");
    }
}

#[test]
fn inspect_prints_the_runs_summary() {
    let o = Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .arg("inspect")
        .arg(ground_log())
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("summary:"))
        .unwrap_or_else(|| panic!("{text}"));
    // It read the summary under /run/info's `summary` (it printed `steps -, u_rms_m -`).
    assert!(!line.contains(" - "), "{line}");
    let steps: u64 = line
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(steps > 10_000, "{line}");
    assert!(line.contains("u_rms") && line.contains("F_rms"), "{line}");
}
