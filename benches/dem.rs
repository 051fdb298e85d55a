//! DEM speed, criterion's time of one step (particle-steps/s = N / time), for both hosts of the
//! particles (`solver.particles`: pidlab's arrays, the default, and one rapier body each):
//! - the annulus benchmark scene (θ = 0.5 sin(2π·2t)): the tall-cavity series (200, 1000, 4000
//!   particles of 4 mm) and the size axis (the 20 mm cavity at 16 % filling: 2 and 1 mm spheres,
//!   1600 / 12 800 particles), on one thread and on two;
//! - the coupled Section 3.3 scene (`scenes/paper-sec33-white-noise.toml`: white noise on the
//!   structure, 200 particles at E = 1e9 Pa, dt = 9.2 µs), settled, then 2 s of its record
//!   stepped before timing, so that the bed is in motion as over the record;
//! - the contact law alone (`contact::evaluate`), per contact, on 400 independent contacts of
//!   the Section 3.3 spheres (E = 1e9 Pa, R = 4 mm, e = 0.5): normal only, with the Mindlin
//!   spring sticking, sliding, and sliding with the CDT rolling couple (the scene's law).
//!
//! Side by side with LIGGGHTS, and the table with both: `benches/liggghts/results.sh`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pidlab_dem::contact::{self, ContactLaw, History, Kinematics, PairProps};
use pidlab_dem::{DVec3, ParticleHost, SimConfig, Simulation, Threads, bench_scene};
use std::path::PathBuf;
use std::time::Duration;

const HOSTS: [(ParticleHost, &str); 2] = [
    (ParticleHost::Arrays, "arrays"),
    (ParticleHost::Rapier, "rapier"),
];

fn with_host(mut cfg: SimConfig, host: ParticleHost) -> SimConfig {
    cfg.solver.particles = host;
    cfg
}

fn riggle(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_annulus_riggle_step");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    for n in [200u32, 1000, 4000] {
        for threads in [1, 2] {
            for (host, name) in HOSTS {
                let cfg = bench_scene::annulus_riggle(n, Threads::Fixed(threads));
                let mut sim = Simulation::new(with_host(cfg, host)).expect("scene");
                sim.settle(0.05).expect("settle");
                let id = format!("{n}_{threads}t_{name}");
                g.bench_function(id, |b| b.iter(|| sim.step().expect("step")));
            }
        }
    }
    g.finish();
    let mut g = c.benchmark_group("dem_annulus_riggle_step_by_radius");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for r in [0.002, 0.001] {
        for threads in [1, 2] {
            for (host, name) in HOSTS {
                let cfg = bench_scene::annulus_riggle_at_radius(r, Threads::Fixed(threads));
                let mut sim = Simulation::new(with_host(cfg, host)).expect("scene");
                sim.settle(0.02).expect("settle");
                let id = format!(
                    "r{}mm_{}_{threads}t_{name}",
                    r * 1e3,
                    bench_scene::count_at_radius(r)
                );
                g.bench_function(id, |b| b.iter(|| sim.step().expect("step")));
            }
        }
    }
    g.finish();
}

fn section_3_3(c: &mut Criterion) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-sec33-white-noise.toml");
    let loaded = pidlab_scene::LoadedScene::load(&path, &[]).expect("shipped scene");
    let valid = loaded.validate().expect("shipped scene is valid");
    let mut g = c.benchmark_group("dem_sec33_white_noise_step");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    for threads in [1, 2] {
        for (host, name) in HOSTS {
            let mut cfg = with_host(valid.sim.clone(), host);
            cfg.solver.threads = Threads::Fixed(threads);
            let mut sim = Simulation::new(cfg).expect("scene");
            sim.settle(valid.settle_s).expect("settle");
            while sim.time_s() < 2.0 {
                sim.step().expect("step");
            }
            let id = format!("200_{threads}t_{name}");
            g.bench_function(id, |b| b.iter(|| sim.step().expect("step")));
        }
    }
    g.finish();
}

/// The contact law alone: time per contact over 400 independent contacts (overlaps 1–2 µm,
/// normals spread over a cone, relative speeds of cm/s and spins of 0.1 rad/s), each with its
/// own history, the step of the Section 3.3 scene.
fn contact_law(c: &mut Criterion) {
    let (e, g) = PairProps::moduli(1e9, 0.3, 1e9, 0.3);
    // Two 4 mm steel spheres: R* = 2 mm, m* = half of 2.09 g, I* = half of 0.4 m R².
    let m = 7800.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.004f64.powi(3);
    let p = PairProps::new(
        e,
        g,
        0.002,
        0.5 * m,
        0.5 * 0.4 * m * 0.004f64.powi(2),
        contact::beta_of_restitution(0.5),
    );
    let n = 400;
    // Sticking: tangential speeds of µm/s keep |F_t| under μ_s F_n; sliding: cm/s exceed it.
    let kinematics = |tangential_m_per_s: f64| -> Vec<Kinematics> {
        (0..n)
            .map(|i| {
                let a = i as f64 * 0.37;
                Kinematics {
                    overlap_m: 1e-6 * (1.0 + a.sin().abs()),
                    normal: DVec3::new(0.1 * a.cos(), 0.1 * a.sin(), 1.0).normalize(),
                    v_rel: DVec3::new(
                        tangential_m_per_s * a.cos(),
                        tangential_m_per_s * a.sin(),
                        -0.01,
                    ),
                    w_rel: DVec3::new(0.3 * a.sin(), 0.1, 0.2 * a.cos()),
                }
            })
            .collect()
    };
    let law = |sliding_friction: f64, rolling_friction: f64| ContactLaw {
        normal: contact::NormalLaw::Hertz,
        damping: contact::DampingLaw::Restitution {
            variant: contact::RestitutionVariant::Liggghts,
        },
        rolling: contact::RollingLaw::Cdt,
        restitution: 0.5,
        sliding_friction,
        rolling_friction,
    };
    let mut g = c.benchmark_group("dem_contact_law_per_contact");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(n as u64));
    for (name, law, v_t) in [
        ("normal", law(0.0, 0.0), 0.02),
        ("sticking", law(0.3, 0.0), 1e-6),
        ("sliding", law(0.3, 0.0), 0.02),
        ("sliding_cdt", law(0.3, 0.01), 0.02),
    ] {
        let ks = kinematics(v_t);
        let mut hs = vec![History::default(); n];
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = DVec3::ZERO;
                for (k, h) in ks.iter().zip(hs.iter_mut()) {
                    let f = contact::evaluate(&law, &p, k, 9.17e-6, h);
                    acc += f.force_on_i + f.couple_on_i;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group!(benches, riggle, section_3_3, contact_law);
criterion_main!(benches);
