//! DEM speed on the annulus scene (200, 1000, 4000 particles, θ = 0.5 sin(2π·2t)),
//! serial and with rayon. Criterion reports the time of one step; particle-steps/s = N / time.
//! Side by side with LIGGGHTS: `benches/liggghts/compare.sh`.

use criterion::{Criterion, criterion_group, criterion_main};
use pidlab_dem::{Simulation, bench_scene};
use std::time::Duration;

fn dem(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_annulus_riggle_step");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    for n in [200u32, 1000, 4000] {
        for parallel in [false, true] {
            let mut sim = Simulation::new(bench_scene::annulus_riggle(n, parallel)).expect("scene");
            sim.settle(0.05).expect("settle");
            let name = format!("{n}_{}", if parallel { "rayon" } else { "serial" });
            g.bench_function(name, |b| b.iter(|| sim.step().expect("step")));
        }
    }
    g.finish();
}

criterion_group!(benches, dem);
criterion_main!(benches);
