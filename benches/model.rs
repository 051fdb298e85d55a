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

criterion_group!(benches, gamma, table2, map);
criterion_main!(benches);
