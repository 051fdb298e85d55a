//! The library used from Rust as a program would (issue 22): through the `pidlab` facade, with
//! typed scenes, and with the checks the CLI makes now made by the library itself.

use pidlab::calibrate::{Error, design};
use pidlab::prelude::*;

fn root(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A design searched from Rust cannot mix one device's particles with another scene: the
/// library refuses a calibration made on other particles' material before it searches, naming
/// the difference; the scene it was made on gets past the check.
#[test]
fn a_design_refuses_a_calibration_of_another_device() {
    let cal = Calibration::read(&root("docs/results/sec33-band/calibration-e2e11.json")).unwrap();
    let shipped = Scene::load(root("scenes/paper-sec33-white-noise.toml")).unwrap();
    let spectrum = shipped.stationary_spectrum().expect("a white noise");
    let space = design::Space::default();
    let search = |scene: &Scene| {
        design::search(
            scene,
            std::slice::from_ref(&cal),
            &spectrum,
            0.99,
            &space,
            pidlab::calibrate::calibration::GridPolicy::Extrapolate,
        )
    };
    // The shipped scene's particles are at 1e9 Pa; the calibration was made at 2e11 Pa.
    match search(&shipped) {
        Err(Error::OtherDevice { differences, .. }) => {
            assert!(
                differences.iter().any(|d| d.what.contains("Young")),
                "{differences:?}"
            );
            assert_eq!(
                differences.len(),
                1,
                "only the modulus differs: {differences:?}"
            );
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    // The calibration's own scene (the same file at 2e11 Pa) is served.
    let own = shipped.with(&[Change::YoungsModulusPa(2e11)]).unwrap();
    let d = search(&own).unwrap();
    assert!(d.evaluated > 0);
}

/// The calibrated model's check against the DEM is gated the same way: `preflight`, the only
/// way to the runs, refuses a calibration of other particles unless the caller allows it.
#[test]
fn a_check_refuses_a_calibration_of_another_device_unless_allowed() {
    use pidlab::calibrate::calibration::GridPolicy;
    use pidlab::calibrate::check::{Case, preflight};
    use pidlab::calibrate::compatible::Trust;
    let cal = Calibration::read(&root("docs/results/sec33-band/calibration-e2e11.json")).unwrap();
    let shipped = Scene::load(root("scenes/paper-sec33-white-noise.toml")).unwrap();
    let cases = [Case::harmonic(1.0, 1.7)];
    let seeds = [shipped.file().seed];
    let go = |scene: &Scene, trust| {
        preflight(scene, &cal, &cases, &seeds, GridPolicy::Extrapolate, trust).map(|c| c.runs())
    };
    assert!(matches!(
        go(&shipped, Trust::SameDevice),
        Err(Error::OtherDevice { .. })
    ));
    assert_eq!(go(&shipped, Trust::AllowOtherDevice).unwrap(), 1);
    let own = shipped.with(&[Change::YoungsModulusPa(2e11)]).unwrap();
    assert_eq!(go(&own, Trust::SameDevice).unwrap(), 1);
}

/// The program (`Scene::load` → `Calibration::of` → `Design::for_target` → `confirm`)
/// on the small quickstart bed: the calibration from Rust equals the CLI's file to the bit,
/// and the design's scene carries the design's hardware.
#[test]
fn calibrate_design_and_confirm_from_rust_as_the_cli_does() {
    use pidlab::calibrate::design::{Confirmation, Design};
    let sets = [
        "particles.count=30".to_string(),
        "particles.settle_s=0.05".into(),
    ];
    let path = root("scenes/quickstart.toml");
    let scene = Scene::load_with(&path, &sets).unwrap();
    let cal = Calibration::of(&scene)
        .grid(vec![1.5, 2.5], vec![0.0002, 0.0005])
        .cycles(2)
        .run()
        .unwrap();
    let dir = std::env::temp_dir().join(format!("pidlab-library-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cal.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pidlab"))
        .arg("calibrate")
        .arg(&path)
        .args(["--set", &sets[0], "--set", &sets[1]])
        .args([
            "--frequencies-hz",
            "1.5,2.5",
            "--amplitudes-m",
            "0.0002,0.0005",
        ])
        .args(["--cycles", "2", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // As JSON (a missing interval is NaN, which no PartialEq calls equal; null in the file).
    let json = |c: &Calibration| serde_json::to_value(c).unwrap();
    assert_eq!(json(&Calibration::read(&file).unwrap()), json(&cal));

    let d = Design::for_target(0.99)
        .species(std::slice::from_ref(&cal))
        .spectrum(pidlab::model::history::GroundSpectrum::WhiteNoise { s0: 1e-4 })
        .extrapolate()
        .search(&scene)
        .unwrap();
    let carried = d.scene_of(&scene).unwrap();
    assert_eq!(
        carried.file().damper.flywheel_mass_kg,
        d.chosen.hardware.flywheel_mass_kg
    );
    // With its stop flag already raised the confirmation makes no run and returns the
    // interruption (the unraised one below confirms, so the refusal is the flag's doing).
    let raised = std::sync::atomic::AtomicBool::new(true);
    let ticks = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        ticks.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    };
    let r = d
        .confirm(&scene)
        .seeds(2)
        .on_progress(&tick)
        .stop_flag(&raised)
        .run();
    assert!(
        matches!(
            r,
            Err(Error::Runs(pidlab::validate::runs::Error::Interrupted))
        ),
        "{r:?}"
    );
    match d.confirm(&scene).seeds(1).run().unwrap() {
        Confirmation::Confirmed(c) => {
            assert_eq!(c.seeds.len(), 1);
            assert!(c.gamma_u_dem.value > 0.0 && c.gamma_u_dem.value.is_finite());
        }
        Confirmation::BeyondTheDem { reason } => assert!(reason.contains("seed"), "{reason}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A coupled DEM run (what `compare` and a design's confirmation make) stops between steps when
/// its watch says so: asked at the third look (step 2 × CHECK_EVERY_STEPS), it ends with the
/// interruption; never asked, the same run goes to the end of its record, which is longer.
#[test]
fn a_coupled_run_stops_when_its_watch_says_so() {
    use pidlab::validate::coupled::{Identified, compare_watched};
    use pidlab::validate::{Watch, runs, watch::CHECK_EVERY_STEPS};
    use std::sync::atomic::{AtomicUsize, Ordering};
    struct StopAtThirdLook(AtomicUsize);
    impl Watch for StopAtThirdLook {
        fn tick(&self) {}
        fn stopped(&self) -> bool {
            self.0.fetch_add(1, Ordering::SeqCst) >= 2
        }
    }
    let scene = Scene::load_with(
        root("scenes/quickstart.toml"),
        &[
            "particles.count=20".to_string(),
            "particles.settle_s=0.02".into(),
            "duration_s=0.2".into(),
        ],
    )
    .unwrap();
    let w = StopAtThirdLook(AtomicUsize::new(0));
    let r = compare_watched(scene.loaded(), scene.valid(), Identified::No, &w);
    assert!(matches!(r, Err(runs::Error::Interrupted)), "{:?}", r.err());
    assert_eq!(w.0.load(Ordering::SeqCst), 3);
    let (row, _) = compare_watched(
        scene.loaded(),
        scene.valid(),
        Identified::No,
        pidlab::validate::watch::none(),
    )
    .unwrap();
    let steps = (row.duration_s / row.dt_s).round() as u64;
    assert!(steps > 2 * CHECK_EVERY_STEPS, "{steps} steps");
}
