//! DEM speed, criterion's time of one step (particle-steps/s = N / time), for both hosts of the
//! particles (`solver.particles`: pidlab's arrays, the default, and one rapier body each):
//! - the annulus benchmark scene (θ = 0.5 sin(2π·2t)): the tall-cavity series (200, 1000, 4000
//!   particles of 4 mm) and the size axis (the 20 mm cavity at 16 % filling: 2 and 1 mm spheres,
//!   1600 / 12 800 particles), on one thread and on two;
//! - the coupled Section 3.3 scene (`scenes/paper-sec33-white-noise.toml`: white noise on the
//!   structure, 200 particles at E = 1e9 Pa, dt = 9.2 µs), settled, then 2 s of its record
//!   stepped before timing, so that the bed is in motion as over the record.
//!
//! Side by side with LIGGGHTS, and the table with both: `benches/liggghts/results.sh`.

use criterion::{Criterion, criterion_group, criterion_main};
use pidlab_dem::{ParticleHost, SimConfig, Simulation, Threads, bench_scene};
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

criterion_group!(benches, riggle, section_3_3);
criterion_main!(benches);
