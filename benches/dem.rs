//! DEM speed on the annulus benchmark scene (θ = 0.5 sin(2π·2t)): the tall-cavity series (200,
//! 1000, 4000 particles of 4 mm), on one thread and on two, and the size axis (the 20 mm cavity at
//! 16 % filling: 4, 2, 1 mm spheres, 200 / 1600 / 12 800 particles). Criterion reports the time
//! of one step; particle-steps/s = N / time. Side by side with LIGGGHTS:
//! `benches/liggghts/compare.sh`.

use criterion::{Criterion, criterion_group, criterion_main};
use pidlab_dem::{Simulation, Threads, bench_scene};
use std::time::Duration;

fn dem(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_annulus_riggle_step");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    for n in [200u32, 1000, 4000] {
        for threads in [1, 2] {
            let cfg = bench_scene::annulus_riggle(n, Threads::Fixed(threads));
            let mut sim = Simulation::new(cfg).expect("scene");
            sim.settle(0.05).expect("settle");
            let name = format!("{n}_{threads}t");
            g.bench_function(name, |b| b.iter(|| sim.step().expect("step")));
        }
    }
    g.finish();
    let mut g = c.benchmark_group("dem_annulus_riggle_step_by_radius");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for r in [0.004, 0.002, 0.001] {
        for threads in [1, 2] {
            let cfg = bench_scene::annulus_riggle_at_radius(r, Threads::Fixed(threads));
            let mut sim = Simulation::new(cfg).expect("scene");
            sim.settle(0.02).expect("settle");
            let name = format!(
                "r{}mm_{}_{threads}t",
                r * 1e3,
                bench_scene::count_at_radius(r)
            );
            g.bench_function(name, |b| b.iter(|| sim.step().expect("step")));
        }
    }
    g.finish();
}

criterion_group!(benches, dem);
criterion_main!(benches);
