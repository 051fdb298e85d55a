//! `pidlab scene check`'s cost estimate against a measured run (issue 20: it read −25 % and
//! −39 % of the wall time, having timed a bed at rest). The estimate and the run are timed in
//! the same build on the same machine, so their ratio does not depend on the build's speed:
//! it must lie within ±30 %. Timing on a shared machine varies by up to 1.5× between minutes
//! (measured here), so each scene gets three tries and passes if one lands within the band;
//! the ratios of every try are printed.
//!
//! A ratio of timings is only meaningful in the mix of stages users run: the test profile
//! builds pidlab-dem at opt-level 3 (Cargo.toml) for this; at opt-level 1 the contact loop's
//! per-particle part weighed more against its per-contact part and the riggle read 1.24-1.68.
//!
//! The runs are driven long enough for the bed to pile against the baffles, the state the
//! estimate prices a driven run in: the riggle as shipped (2 s), the quickstart's first 3 s.

use pidlab_scene::LoadedScene;
use std::path::PathBuf;
use std::time::Duration;

fn ratio(name: &str, sets: &[&str]) -> f64 {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let l = LoadedScene::load(&p, &sets).unwrap();
    let valid = l.validate().unwrap();
    let cost = pidlab_run::estimate(&valid, Duration::from_millis(300)).unwrap();
    let out = pidlab_run::Runner::new(&l, &valid).unwrap().run(&mut []);
    assert!(out.error.is_none(), "{:?}", out.error);
    let measured = out.summary.wall_time_s + out.summary.settle_wall_time_s;
    cost.wall_s / measured
}

#[test]
fn the_cost_estimate_lies_within_30_percent_of_a_measured_run() {
    for (name, sets) in [
        ("annulus-riggle.toml", vec![]),
        ("quickstart.toml", vec!["duration_s=3"]),
    ] {
        let mut tries = Vec::new();
        for _ in 0..3 {
            let r = ratio(name, &sets);
            tries.push(r);
            if (r - 1.0).abs() <= 0.3 {
                break;
            }
        }
        eprintln!("{name} {sets:?}: estimate / measured {tries:.2?}");
        assert!(
            tries.iter().any(|r| (r - 1.0).abs() <= 0.3),
            "{name}: estimate / measured {tries:?}, allowed 0.7..=1.3"
        );
    }
}
