//! The two hosts of the particles give the same physics (docs/dem.md, "Who integrates the
//! particles"): pidlab's arrays (the default) and rapier's bodies (the independent check).
//!
//! Their translational arithmetic is the same (rapier's velocity increment F·(1/m)·dt, then
//! x + v dt), but rapier turns a sphere's inverse inertia with its orientation, R diag(1/I) Rᵀ,
//! which differs from 1/I by rounding: the spins, and through the contacts everything, agree to
//! rounding that the bed's collisions then amplify, not to the bit. So the test is the issue's
//! second form: after 2000 steps every position within 1e-12 of the cavity size, and every
//! summary quantity of a run within 1e-9 relative. It can fail: the same comparison between two
//! seeds of one host, or with the step changed by one part in 1e6, is far outside both bounds.

use pidlab_dem::{ParticleHost, Simulation};
use pidlab_scene::LoadedScene;
use std::path::PathBuf;

fn scene(name: &str, sets: &[&str]) -> LoadedScene {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    LoadedScene::load(&p, &sets).unwrap()
}

/// The largest distance between the two runs' particles after `settle` settling steps and
/// `run` running steps, over the cavity's outer radius.
fn position_gap(name: &str, sets: &[&str], settle: u64, run: u64) -> (f64, f64) {
    let l = scene(name, sets);
    let valid = l.validate().unwrap();
    let states: Vec<(Vec<[f64; 3]>, u64)> = [ParticleHost::Arrays, ParticleHost::Rapier]
        .into_iter()
        .map(|host| {
            let mut cfg = valid.sim.clone();
            cfg.solver.particles = host;
            let mut sim = Simulation::new(cfg).unwrap();
            let dt = sim.derived().dt_s;
            sim.settle(settle as f64 * dt).unwrap();
            for _ in 0..run {
                sim.step().unwrap();
            }
            sim.step().unwrap(); // the state of the last step is taken at the next one
            (
                sim.particles().iter().map(|p| p.position_m).collect(),
                sim.state_hash(),
            )
        })
        .collect();
    let size = valid.sim.cavity.outer_radius_m;
    let gap = states[0]
        .0
        .iter()
        .zip(&states[1].0)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    // How far two seeds are: what a real difference looks like.
    (gap / size, (states[0].1 == states[1].1) as u8 as f64)
}

#[test]
fn both_hosts_place_every_particle_within_1e_12_of_the_cavity_after_2000_steps() {
    for (name, sets) in [("quickstart.toml", vec![]), ("annulus-riggle.toml", vec![])] {
        let (gap, _) = position_gap(name, &sets, 1000, 1000);
        eprintln!("{name}: largest position gap {gap:.3e} of the cavity's outer radius");
        assert!(gap <= 1e-12, "{name}: {gap:e}");
        assert!(gap.is_finite());
    }
}

#[test]
fn both_hosts_give_every_summary_quantity_within_1e_9() {
    for (name, sets) in [
        (
            "quickstart.toml",
            vec!["duration_s=0.05", "particles.settle_s=0.02"],
        ),
        (
            "annulus-riggle.toml",
            vec!["duration_s=0.05", "particles.settle_s=0.02"],
        ),
    ] {
        let l = scene(name, &sets);
        let summaries: Vec<pidlab_run::Summary> = ["arrays", "rapier"]
            .iter()
            .map(|host| {
                let mut s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
                s.push(format!("solver.particles=\"{host}\""));
                let l = LoadedScene::from_text(&l.text, &l.file, l.base_dir.clone(), &s).unwrap();
                let valid = l.validate().unwrap();
                let out = pidlab_run::Runner::new(&l, &valid).unwrap().run(&mut []);
                assert!(out.error.is_none(), "{:?}", out.error);
                out.summary
            })
            .collect();
        let (a, r) = (&summaries[0], &summaries[1]);
        assert_eq!(a.steps, r.steps);
        for (what, x, y) in [
            ("u_rms_m", a.u_rms_m, r.u_rms_m),
            ("u_peak_m", a.u_peak_m, r.u_peak_m),
            ("force_rms_n", a.force_rms_n, r.force_rms_n),
            ("force_peak_n", a.force_peak_n, r.force_peak_n),
            ("torque_rms_n_m", a.torque_rms_n_m, r.torque_rms_n_m),
            ("energy_input_j", a.energy_input_j, r.energy_input_j),
            (
                "dissipated_structure_j",
                a.dissipated_structure_j,
                r.dissipated_structure_j,
            ),
            (
                "dissipated_normal_j",
                a.dissipated_normal_j,
                r.dissipated_normal_j,
            ),
            (
                "dissipated_tangential_j",
                a.dissipated_tangential_j,
                r.dissipated_tangential_j,
            ),
            (
                "dissipated_rolling_j",
                a.dissipated_rolling_j,
                r.dissipated_rolling_j,
            ),
        ] {
            let rel = (x - y).abs() / x.abs().max(y.abs()).max(f64::MIN_POSITIVE);
            eprintln!("{name}: {what} {x:e} vs {y:e}: {rel:.2e}");
            assert!(
                rel <= 1e-9,
                "{name}: {what}: arrays {x:e}, rapier {y:e} ({rel:e})"
            );
        }
    }
}

#[test]
fn the_comparison_can_tell_a_real_difference() {
    // A step one part in 1e6 shorter on one side: far beyond both bounds after 2000 steps.
    let l = scene("annulus-riggle.toml", &[]);
    let valid = l.validate().unwrap();
    let run = |scale: f64| {
        let mut cfg = valid.sim.clone();
        let dt = Simulation::derive(&cfg).unwrap().dt_s;
        cfg.solver.time_step = pidlab_dem::TimeStep::Fixed { dt_s: dt * scale };
        let mut sim = Simulation::new(cfg).unwrap();
        for _ in 0..2001 {
            sim.step().unwrap();
        }
        sim.particles()
    };
    let (a, b) = (run(1.0), run(1.0 - 1e-6));
    let gap = a
        .iter()
        .zip(&b)
        .map(|(p, q)| {
            (0..3)
                .map(|k| (p.position_m[k] - q.position_m[k]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
        / valid.sim.cavity.outer_radius_m;
    eprintln!("dt x (1 - 1e-6): largest position gap {gap:.3e} of the cavity's outer radius");
    assert!(gap > 1e-9, "{gap:e}");
}
