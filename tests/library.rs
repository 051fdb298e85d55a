//! The library used from Rust as a program would (issue 22): through the `pidlab` facade, with
//! typed scenes, and with the checks the CLI makes now made by the library itself.

use pidlab::calibrate::{Error, design, linearise};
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
    let spectrum =
        linearise::scene_spectrum(shipped.loaded(), shipped.valid()).expect("a white noise");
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
