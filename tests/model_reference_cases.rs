//! Named reference cases of the equivalent linear model (docs/model.md), each against a closed form
//! or an independent computation, with its tolerance justified.

use pidlab_model::design::{self, DesignTarget};
use pidlab_model::history::{Control, LinearModel, PidDevice, Structure};
use pidlab_model::rms::{self, Method};
use pidlab_model::transfer;
use pidlab_model::{PidParams, Spectrum, TmdParams};
use proptest::prelude::*;

fn brent(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    // Plain bisection is enough for these monotone brackets and keeps the test independent
    // of the library's root finder.
    let (mut a, mut b) = (a, b);
    let fa = f(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) > 0.0) == (fa > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// d|H|²/dα at α by a central difference (step 1e-6: truncation ~1e-12, round-off ~1e-10 of
/// the slope scale, far below the 1e-4 tolerances that use it).
fn slope(h: impl Fn(f64) -> f64, alpha: f64) -> f64 {
    let e = 1e-6;
    (h(alpha + e) - h(alpha - e)) / (2.0 * e)
}

#[test]
fn den_hartog_optimum_matches_closed_form() {
    // Undamped structure (ξ1 = 0) with a TMD tuned to f = 1/(1+μ), δ1 = μ/(1+μ)²: the invariant
    // points lie at α² = (1 ± √(μ/(2+μ)))/(1+μ) with equal heights √(1 + 2/μ) (Den Hartog).
    for mu in [0.01_f64, 0.05, 0.2] {
        let d1 = mu / (1.0 + mu).powi(2);
        let h = |xi2: f64, a: f64| {
            let p = TmdParams {
                mu,
                xi1: 0.0,
                xi2,
                delta1: d1,
            };
            transfer::tmd(&p, transfer::s_of(a, 1.0), 1.0).0.norm()
        };
        let r = (mu / (2.0 + mu)).sqrt();
        let height = (1.0 + 2.0 / mu).sqrt();
        let pts = [
            ((1.0 - r) / (1.0 + mu)).sqrt(),
            ((1.0 + r) / (1.0 + mu)).sqrt(),
        ];
        for a in pts {
            for xi2 in [1e-4, 1e-3, 1e-2, 1e-1, 1.0] {
                // Exact algebra evaluated in f64: 1e-9 covers the round-off of |H| near 1/δ-sized
                // denominators.
                assert!(
                    (h(xi2, a) / height - 1.0).abs() < 1e-9,
                    "mu {mu}, xi2 {xi2}, alpha {a}"
                );
            }
        }
        // Den Hartog's damping: ζ² = 3μ/(8(1+μ)³) is the mean of the damping that makes the
        // curve stationary at P and at Q. Solve those two numerically and compare.
        let stationary_xi2 = |a: f64| {
            let g = |xi2: f64| slope(|al| h(xi2, al).powi(2), a);
            // The slope at P is > 0 for small damping and < 0 for large (and vice versa at Q).
            brent(1e-4 * mu, mu, |x| g(x) * g(1e-4 * mu).signum())
        };
        let mean_sq = 0.5 * (stationary_xi2(pts[0]).powi(2) + stationary_xi2(pts[1]).powi(2));
        let dh = TmdParams::den_hartog(mu, 0.0);
        assert!((mean_sq.sqrt() / dh.xi2 - 1.0).abs() < 1e-4, "mu {mu}");
        assert!((dh.delta1 - d1).abs() < 1e-15);
    }
}

#[test]
fn fixed_point_invariants_are_independent_of_xi2_with_equal_heights() {
    // PID with ξ1 = 0 at δ1* = (μ − δ2)/(1 − μ) (Eq. 45): P and Q at
    // x = (1−δ2)/(1−μ) ∓ (μ−δ2)/(√(2μ)(1−μ)), |H_U| there independent of ξ2, equal heights,
    // and ξ2*² of Eq. 45 is the mean of the stationarity values at P and Q.
    for (mu, d2) in [(0.05, 0.01), (0.1, 0.0), (0.3, 0.1)] {
        let (d1, xi2_star) = design::fixed_point_parameters(mu, d2).unwrap();
        let h = |xi2: f64, a: f64| {
            let p = PidParams {
                mu,
                xi1: 0.0,
                xi2,
                delta1: d1,
                delta2: d2,
            };
            transfer::h_u(&p, transfer::s_of(a, 1.0), 1.0).norm()
        };
        let c = (mu - d2) / ((2.0 * mu).sqrt() * (1.0 - mu));
        let x0 = (1.0 - d2) / (1.0 - mu);
        let pts = [(x0 - c).sqrt(), (x0 + c).sqrt()];
        let hp = h(0.01, pts[0]);
        let hq = h(0.01, pts[1]);
        assert!(
            (hp / hq - 1.0).abs() < 1e-9,
            "equal heights, mu {mu} delta2 {d2}"
        );
        for a in pts {
            for xi2 in [1e-4, 1e-3, 1e-1, 1.0, 10.0] {
                assert!(
                    (h(xi2, a) / hp - 1.0).abs() < 1e-9,
                    "invariant, mu {mu}, xi2 {xi2}"
                );
            }
        }
        let stationary_xi2 = |a: f64| {
            let g = |xi2: f64| slope(|al| h(xi2, al).powi(2), a);
            brent(1e-5, 1.0, |x| g(x) * g(1e-5).signum())
        };
        let mean_sq = 0.5 * (stationary_xi2(pts[0]).powi(2) + stationary_xi2(pts[1]).powi(2));
        assert!(
            (mean_sq.sqrt() / xi2_star - 1.0).abs() < 1e-4,
            "Eq. 45, mu {mu} delta2 {d2}"
        );
    }
}

/// A point of the paper's ranges (0.01 ≤ μ, ξ2, δ1, δ2 ≤ 1, ξ1 in 0.01–0.05), log-uniform.
fn paper_point() -> impl Strategy<Value = PidParams> {
    let l = |lo: f64, hi: f64| (lo.ln()..hi.ln()).prop_map(f64::exp);
    (
        l(0.01, 1.0),
        l(0.01, 0.05),
        l(0.01, 1.0),
        l(0.01, 1.0),
        l(0.01, 1.0),
    )
        .prop_map(|(mu, xi1, xi2, delta1, delta2)| PidParams {
            mu,
            xi1,
            xi2,
            delta1,
            delta2,
        })
}

fn spectrum() -> impl Strategy<Value = Spectrum> {
    prop_oneof![
        Just(Spectrum::WhiteNoise),
        (0.2..0.8f64, 0.5..2.0f64).prop_map(|(g, r)| Spectrum::KanaiTajimi {
            ground_damping: g,
            frequency_ratio: r
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Decision 1: Lyapunov and adaptive quadrature of the printed closed forms agree to 1e-6
    /// relative (measured agreement is ~1e-12; the quadrature is asked for 1e-12).
    #[test]
    fn quadrature_agrees_with_lyapunov(p in paper_point(), s in spectrum()) {
        let a = rms::pid_rms(&p, &s, Method::Lyapunov).unwrap();
        let b = rms::pid_rms(&p, &s, Method::Quadrature).unwrap();
        for (x, y) in [(a.sigma_u, b.sigma_u), (a.sigma_fd, b.sigma_fd), (a.sigma_u0, b.sigma_u0),
                       (a.sigma_fd0, b.sigma_fd0), (a.gamma_u, b.gamma_u), (a.gamma_fd, b.gamma_fd)] {
            prop_assert!((x / y - 1.0).abs() < 1e-6, "{x} vs {y} at {p:?} {s:?}");
        }
    }

    #[test]
    fn tmd_quadrature_agrees_with_lyapunov(mu in 0.005..0.5f64, xi2 in 0.001..0.2f64,
                                           d1 in 0.005..0.5f64, s in spectrum()) {
        let p = TmdParams { mu, xi1: 0.02, xi2, delta1: d1 };
        let a = rms::tmd_rms(&p, &s, Method::Lyapunov).unwrap();
        let b = rms::tmd_rms(&p, &s, Method::Quadrature).unwrap();
        prop_assert!((a.gamma_u / b.gamma_u - 1.0).abs() < 1e-6);
        prop_assert!((a.gamma_fd / b.gamma_fd - 1.0).abs() < 1e-6);
    }
}

fn sec33_pid(p: &PidParams) -> (Structure, PidDevice) {
    let s = Structure::PAPER_SEC33;
    (s, PidDevice::from_ratios(&s, p, 5))
}

#[test]
fn physical_model_ratio_equals_non_dimensional_gamma() {
    // The physical SDOF-PID of Section 3.3 (5 PIDs) and the non-dimensional Eq. 30 model are the
    // same system: their stationary RMS ratio must agree to round-off (1e-9).
    let d = design::fixed_point(&DesignTarget::new(0.6, Spectrum::WhiteNoise)).unwrap();
    let p = d.pid_params(0.02);
    let (s, dev) = sec33_pid(&p);
    let c = LinearModel::new(&s, &Control::Pid(dev))
        .unwrap()
        .stationary_rms(1.0)
        .unwrap();
    let u = LinearModel::new(&s, &Control::None)
        .unwrap()
        .stationary_rms(1.0)
        .unwrap();
    assert!((c[0] / u[0] / d.gamma_u - 1.0).abs() < 1e-9);
    // Force: γ_Fd uses n·k_s(u − x_d) against c·u̇0 (Decision 2).
    assert!((c[6] / u[3] / d.gamma_fd - 1.0).abs() < 1e-9);
}

#[test]
fn time_history_is_exact_for_piecewise_linear_input() {
    // SDOF under a_g = a1·t up to t1, then held at a1·t1: superposition of two ramps. Closed
    // form of u'' + 2ζωu' + ω²u = −a1 t from rest:
    // u = −a1 [t/ω² − 2ζ/ω³ + e^{−ζωt}(2ζ/ω³ cos ω_d t + (2ζ² − 1)/(ω² ω_d) sin ω_d t)].
    let s = Structure::PAPER_SEC33;
    let (w, z) = (s.omega_rad_per_s(), s.damping_ratio);
    let wd = w * (1.0 - z * z).sqrt();
    let ramp = |t: f64| {
        if t <= 0.0 {
            return 0.0;
        }
        -(t / (w * w) - 2.0 * z / w.powi(3)
            + (-z * w * t).exp()
                * (2.0 * z / w.powi(3) * (wd * t).cos()
                    + (2.0 * z * z - 1.0) / (w * w * wd) * (wd * t).sin()))
    };
    let (a1, t1, dt) = (0.8, 1.3, 0.01);
    let n = 500;
    let ag: Vec<f64> = (0..n).map(|k| a1 * (k as f64 * dt).min(t1)).collect();
    let h = LinearModel::new(&s, &Control::None)
        .unwrap()
        .simulate(dt, &ag)
        .unwrap();
    let u = h.u_m();
    let peak = h.peak(pidlab_model::history::Output::U).unwrap();
    for (k, uk) in u.iter().enumerate() {
        let t = k as f64 * dt;
        let exact = a1 * (ramp(t) - ramp(t - t1));
        // First-order hold is exact for this input; 1e-10 of the peak leaves room for the
        // round-off of 500 steps of a 4×4 recursion (observed ~1e-13).
        assert!(
            (uk - exact).abs() < 1e-10 * peak,
            "t = {t}: {uk} vs {exact}"
        );
    }
}

#[test]
fn time_history_approaches_the_exact_stationary_variance() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    // Section 3.3 structure with the M2 IWN-1 design, under seeded discrete white noise of
    // standard deviation σ_a at spacing Δ (one-sided S0 = σ_a²Δ/π in the convention of Eq. 36).
    // Linear interpolation attenuates the spectrum by (2 + cos ωΔ)/3 ≈ 1 − 6e-4 at ω.
    let d = design::fixed_point(&DesignTarget::new(0.6, Spectrum::WhiteNoise)).unwrap();
    let p = d.pid_params(0.02);
    let (s, dev) = sec33_pid(&p);
    let model = LinearModel::new(&s, &Control::Pid(dev)).unwrap();
    let (sigma_a, dt, n) = (1.0, 0.005, 2_000_000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20231); // fixed seed: deterministic test
    let ag: Vec<f64> = (0..n)
        .map(|_| {
            let x: f64 = StandardNormal.sample(&mut rng);
            sigma_a * x
        })
        .collect();
    let h = model.simulate(dt, &ag).unwrap();
    let exact = model
        .stationary_rms(sigma_a * sigma_a * dt / std::f64::consts::PI)
        .unwrap();
    // Skip 100 s of start-up (≫ the 1/(ξω) ≈ 4 s decay). Over the remaining 9900 s the
    // sampling error of an RMS is ≈ ½√(2τ/T) ≈ 1 % with τ ≈ 4 s, so 4 % is a 4σ bound.
    let skip = (100.0 / dt) as usize;
    for (i, output) in model.outputs().into_iter().enumerate() {
        let got = h.rms(output, skip).unwrap();
        assert!(
            (got / exact[i] - 1.0).abs() < 0.04,
            "{}: {got} vs {}",
            output.name(),
            exact[i]
        );
    }
}

#[test]
fn table2_reproduces_within_printed_precision() {
    // Each recomputed value must be within one unit of the printed last digit, or within 1.5 %
    // (the spread docs/model.md reports for Decisions 1–5). One cell is a known misprint.
    let rows = pidlab_model::table2::recompute(&Default::default()).unwrap();
    assert_eq!(rows.len(), 12);
    let unit = |v: f64| {
        // 0.048 → 0.001, 1.17 → 0.01, 0.00002 → 0.00001
        let s = format!("{v}");
        let dec = s.split('.').nth(1).map_or(0, str::len);
        10f64.powi(-(dec as i32))
    };
    let close = |got: f64, printed: f64| {
        (got - printed).abs() <= unit(printed) + 1e-12 || (got / printed - 1.0).abs() <= 0.015
    };
    for r in &rows {
        let pairs = [
            ("mu", r.mu, r.paper.mu),
            ("xi2", r.xi2, r.paper.xi2),
            ("delta1", r.delta1, r.paper.delta1),
            ("gamma_u", r.gamma_u, r.paper.gamma_u),
            ("gamma_fd", r.gamma_fd, r.paper.gamma_fd),
        ];
        for (name, got, printed) in pairs {
            if r.condition == "ISS-1" && r.method.label() == "M2" && name == "gamma_fd" {
                // Known misprint (docs/model.md): printed 1.48; ≈ 1.39 follows from the model.
                assert!((got - 1.39).abs() < 0.01, "M2 ISS-1 gamma_fd = {got}");
                assert!(!r.note.is_empty());
                continue;
            }
            assert!(
                close(got, printed),
                "{} {} {name}: {got} vs printed {printed}",
                r.method.label(),
                r.condition
            );
        }
        // μ0 is printed with one significant digit.
        assert!(
            (r.mu0 / r.paper.mu0 - 1.0).abs() < 0.5,
            "{} {} mu0",
            r.method.label(),
            r.condition
        );
    }
}

#[test]
fn performance_cost_psi_readings_match_the_spec() {
    // docs/model.md §7: the paper's M1 IWN-1 design has ψ = 1.49 in the mean-square reading
    // (active) and the RMS-reading optimum moves to ξ2 ≈ 0.0172, δ1 ≈ 0.069.
    let p = PidParams {
        mu: 0.048,
        xi1: 0.02,
        xi2: 0.015,
        delta1: 0.062,
        delta2: 0.01,
    };
    let r = rms::pid_rms(&p, &Spectrum::WhiteNoise, Method::Lyapunov).unwrap();
    let psi = rms::psi(
        r.gamma_u,
        0.02,
        0.015,
        &Spectrum::WhiteNoise,
        rms::PsiReading::MeanSquare,
    )
    .unwrap();
    assert!((psi - 1.49).abs() < 0.005);
    let t = DesignTarget {
        psi_reading: rms::PsiReading::Rms,
        ..DesignTarget::new(0.6, Spectrum::WhiteNoise)
    };
    let d = design::performance_cost(&t).unwrap();
    assert!((d.design.xi2 - 0.0172).abs() < 0.0001);
    assert!((d.design.delta1 - 0.069).abs() < 0.001);
    // The reduced 1-D solve and the general COBYLA search agree (docs/model.md: SLSQP agreed to 1e-5).
    let (a, b) = (d.reduced.unwrap(), d.general.unwrap());
    assert!((a.gamma_fd / b.gamma_fd - 1.0).abs() < 1e-5);
    assert!((a.mu / b.mu - 1.0).abs() < 1e-3);
}

#[test]
fn white_noise_record_drives_the_exact_stationary_variance() {
    // The spectral-representation record's one-sided density G0 = rms²/ω_max (Eq. 36
    // convention) must give the linear model's stationary RMS: a heavily damped SDOF
    // (ξ = 0.2, 2 Hz, correlation time 0.4 s) over 5 seeded records of 200 s, averaged: the
    // sampling error of the mean RMS is ≈ 1.5 %, so 6 % is a 4σ bound.
    use pidlab_model::ground;
    let s = Structure {
        mass_kg: 1.0,
        stiffness_n_per_m: (2.0 * std::f64::consts::PI * 2.0).powi(2),
        damping_ratio: 0.2,
    };
    let model = LinearModel::new(&s, &Control::None).unwrap();
    let (rms, cutoff) = (1.0, 10.0);
    let g0 = rms * rms / (2.0 * std::f64::consts::PI * cutoff);
    let exact = model.stationary_rms(g0).unwrap()[0];
    let mut mean = 0.0;
    for seed in 0..5 {
        let r = ground::white_noise(rms, cutoff, 0.01, 200.0, seed).unwrap();
        let h = model.simulate(r.dt_s, &r.values_m_per_s2).unwrap();
        mean += h.rms(pidlab_model::history::Output::U, 500).unwrap() / 5.0;
    }
    assert!((mean / exact - 1.0).abs() < 0.06, "{mean} vs {exact}");
}
