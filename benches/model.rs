//! Speed of the equivalent linear model (issue targets: one exact γ evaluation in a few
//! microseconds, the whole of Table 2 in well under a second, a 10⁶-point map in seconds).

use criterion::{Criterion, criterion_group, criterion_main};
use pidlab_model::map::{MapSpec, ThirdAxis, gamma_u_map};
use pidlab_model::rms::{Method, pid_rms};
use pidlab_model::{PidParams, Spectrum};
use std::hint::black_box;
use std::time::Duration;

const P: PidParams = PidParams {
    mu: 0.048,
    xi1: 0.02,
    xi2: 0.015,
    delta1: 0.062,
    delta2: 0.01,
};

fn gamma(c: &mut Criterion) {
    c.bench_function("gamma_white_noise_lyapunov", |b| {
        b.iter(|| pid_rms(black_box(&P), &Spectrum::WhiteNoise, Method::Lyapunov).unwrap())
    });
    let kt = Spectrum::most_severe(0.45);
    c.bench_function("gamma_kanai_tajimi_lyapunov", |b| {
        b.iter(|| pid_rms(black_box(&P), &kt, Method::Lyapunov).unwrap())
    });
    c.bench_function("gamma_white_noise_quadrature", |b| {
        b.iter(|| pid_rms(black_box(&P), &Spectrum::WhiteNoise, Method::Quadrature).unwrap())
    });
}

fn table2(c: &mut Criterion) {
    let mut g = c.benchmark_group("table2");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("all_twelve_rows", |b| {
        b.iter(|| pidlab_model::table2::recompute(&Default::default()).unwrap())
    });
    g.finish();
}

fn map(c: &mut Criterion) {
    let mut g = c.benchmark_group("map");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let spec = MapSpec::paper(ThirdAxis::Delta1 { delta2: 0.01 }, 0.02, 100);
    g.bench_function("fig7_1e6_points", |b| {
        b.iter(|| gamma_u_map(black_box(&spec)).unwrap())
    });
    g.finish();
}

/// Issue 23's target: the stationary RMS of a 10-storey building with PIDs on 3 storeys (26
/// states) in under 1 ms, assembly included.
fn building(c: &mut Criterion) {
    use pidlab_model::building::{Damping, Order, Placement, ShearBuilding};
    use pidlab_model::history::PidDevice;
    let b = ShearBuilding {
        masses_kg: (0..10).map(|i| 4.0e5 - 1.0e4 * i as f64).collect(),
        stiffnesses_n_per_m: (0..10).map(|i| 6.0e8 - 3.0e7 * i as f64).collect(),
        damping: Damping::Rayleigh {
            modes: [1, 3],
            ratios: [0.02, 0.03],
        },
    };
    let device = PidDevice {
        count: 2,
        inertance_kg: 2.0e4,
        damping_n_s_per_m: 6.0e4,
        stiffness_n_per_m: 0.0,
        series_stiffness_n_per_m: 4.0e6,
    };
    let placements = [1, 4, 7].map(|storey| Placement {
        storey,
        device,
        order: Order::InerterBelow,
    });
    c.bench_function("building_10_storeys_3_placements_stationary_rms", |bench| {
        bench.iter(|| {
            let m = b
                .with_pids(black_box(&placements))
                .unwrap()
                .model()
                .unwrap();
            m.stationary_rms(1e-3).unwrap()
        })
    });
}

criterion_group!(benches, gamma, table2, map, building);
criterion_main!(benches);
