//! The MCAP log is read back and checked in Rust (`pidlab_log::check`); `.ci/run` also checks
//! the release binary's logs with the official Python reader (`tools/check-mcap.py`).

use pidlab_log::{Field, Frames, Geometry, ParticlesAs, RunLog, field};
mod common;

use common::mcap_check;
use std::path::Path;

fn write(path: &Path, as_: ParticlesAs) -> RunLog {
    let t = field("t", "time, s");
    let fields: [(&str, &[Field]); 3] = [
        (
            "/sdof/state",
            &[t, field("u", "u, m"), field("v", "v, m/s")],
        ),
        ("/damper/state", &[t, field("theta", "theta, rad")]),
        ("/energy", &[t, field("input_j", "input, J")]),
    ];
    let mut log = RunLog::create(path, as_, &fields, Frames::default()).unwrap();
    log.metadata("run", [("seed".to_string(), "7".to_string())].into())
        .unwrap();
    log.attach("scene.toml", "application/toml", b"name = \"t\"\n")
        .unwrap();
    log.run_info(0.0, &info("start", "running")).unwrap();
    log.geometry(
        0.0,
        &Geometry {
            inner_radius_m: 0.03,
            outer_radius_m: 0.08,
            height_m: 0.02,
            baffles: 8,
            baffle_thickness_m: 0.002,
            flywheel_radius_m: 0.109,
            dampers: 5,
        },
    );
    for k in 0..50 {
        let t = k as f64 * 0.01;
        log.transforms(t, 0.001 * t.sin(), 0.5 * t);
        log.json(
            "/sdof/state",
            t,
            &serde_json::json!({"t": t, "u": t.sin(), "v": t.cos()}),
        )
        .unwrap();
        log.json(
            "/damper/state",
            t,
            &serde_json::json!({"t": t, "theta": 0.5 * t}),
        )
        .unwrap();
        log.json("/energy", t, &serde_json::json!({"t": t, "input_j": t}))
            .unwrap();
        if k % 5 == 0 {
            // Between baffles in the flywheel frame (at 22.5° and 67.5° from baffle 0), turning
            // with it.
            let th = 0.5 * t;
            let at = |a: f64, r: f64, z: f64| [r * (a + th).cos(), r * (a + th).sin(), z];
            let pos = [
                at(std::f64::consts::FRAC_PI_8, 0.05, 0.004 + 0.001 * t),
                at(3.0 * std::f64::consts::FRAC_PI_8, 0.06, 0.004),
            ];
            log.particles(t, &pos, &[0.004, 0.004], Some((&[0.1, 0.2], 0.5)));
        }
    }
    log.run_info(0.49, &info("end", "completed")).unwrap();
    log
}

fn info(phase: &str, status: &str) -> pidlab_log::RunInfo {
    pidlab_log::RunInfo {
        phase: phase.into(),
        status: status.into(),
        scene: "t".into(),
        scene_file: "t.toml".into(),
        scene_hash: "0".into(),
        seed: 7,
        dt_s: 1e-5,
        particles: 2,
        dampers: 5,
        inertance_kg: 1.0,
        youngs_modulus_pa: 1e8,
        contact_law: serde_json::json!({"normal": {"kind": "hertz"}}),
        pidlab_version: "0".into(),
        summary: (phase == "end").then(|| serde_json::json!({"steps": 50})),
    }
}

#[test]
fn run_log_passes_the_official_reader_with_spheres_and_points() {
    let dir = std::env::temp_dir().join(format!("pidlab-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (as_, schema) in [
        (ParticlesAs::Spheres, "foxglove.SceneUpdate"),
        (ParticlesAs::Points, "foxglove.PointCloud"),
    ] {
        let path = dir.join("run.mcap");
        let _ = std::fs::remove_file(&path);
        let log = write(&path, as_);
        assert!(!path.exists(), "the final name appears only at finish");
        let done = log.finish().unwrap();
        assert_eq!(done, path);
        let (ok, text) = mcap_check(
            &path,
            &[
                "--strict",
                "--require-topic",
                "/tf",
                "--require-topic",
                "/sdof/state",
                "--require-topic",
                "/run/info",
                "--require-schema",
                "foxglove.FrameTransforms",
                "--require-schema",
                schema,
                "--min-messages",
                "/sdof/state=50",
            ],
        );
        assert!(ok, "{text}");
    }
    // A log dropped without finish (a failed run) is still closed and readable as .partial.
    let path = dir.join("failed.mcap");
    drop(write(&path, ParticlesAs::Points));
    let partial = dir.join("failed.mcap.partial");
    assert!(partial.exists() && !path.exists());
    let (ok, text) = mcap_check(&partial, &[]);
    assert!(ok, "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_checker_refuses_a_truncated_log_and_a_message_off_its_schema() {
    let dir = std::env::temp_dir().join(format!("pidlab-mcap-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A message whose field is a string where the channel's schema says number.
    let path = dir.join("off-schema.mcap");
    let mut log = write(&path, ParticlesAs::Points);
    log.json(
        "/energy",
        0.6,
        &serde_json::json!({"t": 0.6, "input_j": "lots"}),
    )
    .unwrap();
    log.finish().unwrap();
    let (ok, text) = mcap_check(&path, &[]);
    assert!(!ok, "{text}");
    assert!(
        text.contains("does not match the channel's schema"),
        "{text}"
    );
    // A field the schema does not list.
    let path = dir.join("extra-field.mcap");
    let mut log = write(&path, ParticlesAs::Points);
    log.json(
        "/energy",
        0.6,
        &serde_json::json!({"t": 0.6, "input_j": 1.0, "surprise": 2.0}),
    )
    .unwrap();
    log.finish().unwrap();
    assert!(!mcap_check(&path, &[]).0);
    // The good log cut short: no footer, no summary.
    let path = dir.join("good.mcap");
    write(&path, ParticlesAs::Spheres).finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let (ok, text) = mcap_check(&cut, &[]);
    assert!(!ok, "{text}");
    assert!(text.contains("not closed"), "{text}");
    // A required topic that is missing.
    let (ok, text) = mcap_check(&path, &["--require-topic", "/nowhere"]);
    assert!(!ok && text.contains("/nowhere"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_particle_inside_a_baffle_as_drawn_is_found() {
    // The cavity is frame-locked to the turning flywheel: a particle that sits inside baffle 0
    // in the flywheel frame (at its angle θ in the world) is inside it as drawn, and the checker
    // says so; the same particle between baffles passes (the write() log above).
    let dir = std::env::temp_dir().join(format!("pidlab-mcap-baffle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("inside.mcap");
    let mut log = write(&path, ParticlesAs::Spheres);
    let t = 0.5;
    log.transforms(t, 0.0, 0.5 * t);
    let th = 0.5 * t;
    log.particles(
        t,
        &[[0.055 * th.cos(), 0.055 * th.sin(), 0.01]],
        &[0.004],
        None,
    );
    log.finish().unwrap();
    let (ok, text) = mcap_check(&path, &[]);
    assert!(!ok);
    assert!(
        text.contains("1 sphere placements reach through a wall") && text.contains("a baffle"),
        "{text}"
    );
    assert!(!text.contains("decrease"), "only the baffle: {text}");
    std::fs::remove_dir_all(&dir).unwrap();
}
