//! Identification of F(t) ≈ m_eq ẍ + c_eq ẋ + k_eq x (+ offset) from sampled signals
//! (docs/validation.md V3), three independent ways, each with a confidence interval from the
//! cycle-to-cycle scatter:
//! - least squares over each cycle (for a pure sine ẍ = −ω²x, so only the dynamic stiffness
//!   k_eq − m_eq ω² is identifiable at one frequency; [`identify_harmonic`] reports it and
//!   resolves m_eq and k_eq only when the signal is rich enough, see [`Fit::separable`]);
//! - the first Fourier harmonic: in-phase part → k_eq − m_eq ω², quadrature → c_eq ω;
//! - the energy dissipated per cycle E = ∮F dx = π c_eq ω X².
//!
//! Across a frequency grid, [`split_mass_stiffness`] separates m_eq and k_eq from the dynamic
//! stiffnesses by a straight-line fit in ω².

use nalgebra::{Matrix4, Vector4};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// An estimate with the half-width of its 95 % confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Mean over the cycles.
    pub value: f64,
    /// Half-width of the 95 % interval of the mean (Student t over the cycles); NaN (no
    /// interval, null in JSON) for one cycle.
    #[serde(default = "nan", deserialize_with = "nullable")]
    pub ci95: f64,
}

/// Two-sided 95 % Student t quantile for `dof` degrees of freedom.
pub fn t95(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        d if d <= 30 => T[d - 1],
        d if d <= 60 => 2.000 + (2.042 - 2.000) * (60 - d) as f64 / 30.0,
        _ => 1.96,
    }
}

fn estimate(xs: &[f64]) -> Estimate {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n.max(1) as f64;
    if n < 2 {
        // One value has no interval: NaN (null in JSON), never a zero width.
        return Estimate {
            value: mean,
            ci95: f64::NAN,
        };
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    Estimate {
        value: mean,
        ci95: t95(n - 1) * (var / n as f64).sqrt(),
    }
}

/// A least-squares fit of F = m a + c v + k x + f0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// m_eq. kg.
    pub mass_kg: f64,
    /// c_eq. N s/m.
    pub damping_n_s_per_m: f64,
    /// k_eq. N/m.
    pub stiffness_n_per_m: f64,
    /// Offset f0. N.
    pub offset_n: f64,
    /// RMS of the residual over RMS of the fitted force: how non-linear the force is.
    pub residual_ratio: f64,
    /// Whether m and k were separable (the regressors a and x not collinear).
    pub separable: bool,
}

/// Least squares of F = m a + c v + k x + f0 over the samples. When a and x are collinear
/// (a pure sine), m is set to 0 and k is the dynamic stiffness k − m ω².
pub fn least_squares(x: &[f64], v: &[f64], a: &[f64], f: &[f64]) -> Fit {
    let n = x.len().min(v.len()).min(a.len()).min(f.len());
    // Scale the regressors to unit RMS so that the collinearity test is dimensionless.
    let rms = |s: &[f64]| {
        (s[..n].iter().map(|y| y * y).sum::<f64>() / n.max(1) as f64)
            .sqrt()
            .max(f64::MIN_POSITIVE)
    };
    let (sa, sv, sx) = (rms(a), rms(v), rms(x));
    let mut m = Matrix4::<f64>::zeros();
    let mut r = Vector4::<f64>::zeros();
    for i in 0..n {
        let row = Vector4::new(a[i] / sa, v[i] / sv, x[i] / sx, 1.0);
        m += row * row.transpose();
        r += row * f[i];
    }
    // Collinearity of (a, x): |corr| → 1 for a pure sine.
    let (mut saa, mut sxx, mut sax) = (0.0, 0.0, 0.0);
    for i in 0..n {
        saa += (a[i] / sa).powi(2);
        sxx += (x[i] / sx).powi(2);
        sax += a[i] / sa * x[i] / sx;
    }
    let corr = sax / (saa * sxx).sqrt().max(f64::MIN_POSITIVE);
    let separable = corr.abs() < 1.0 - 1e-6;
    let coef = if separable {
        m.lu().solve(&r).unwrap_or_else(Vector4::zeros)
    } else {
        // Drop the mass column: solve for (c, k, f0).
        let sub = m.fixed_view::<3, 3>(1, 1).into_owned();
        let rs = r.fixed_rows::<3>(1).into_owned();
        let s = sub.lu().solve(&rs).unwrap_or_else(nalgebra::Vector3::zeros);
        Vector4::new(0.0, s[0], s[1], s[2])
    };
    let (mk, ck, kk, f0) = (coef[0] / sa, coef[1] / sv, coef[2] / sx, coef[3]);
    let (mut res, mut fit) = (0.0, 0.0);
    for i in 0..n {
        let g = mk * a[i] + ck * v[i] + kk * x[i] + f0;
        res += (f[i] - g).powi(2);
        fit += g * g;
    }
    Fit {
        mass_kg: mk,
        damping_n_s_per_m: ck,
        stiffness_n_per_m: kk,
        offset_n: f0,
        residual_ratio: (res / fit.max(f64::MIN_POSITIVE)).sqrt(),
        separable,
    }
}

fn nan() -> f64 {
    f64::NAN
}

/// Reads a number that JSON wrote as `null` for NaN (serde_json writes NaN as null) back as NaN.
pub fn nullable<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The identification at one drive point (ω, X).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HarmonicIdentification {
    /// Drive frequency. rad/s.
    pub omega_rad_per_s: f64,
    /// Drive amplitude X. m.
    pub amplitude_m: f64,
    /// Cycles used.
    pub cycles: usize,
    /// Least squares: dynamic stiffness k − m ω² per cycle. N/m.
    pub ls_dynamic_stiffness_n_per_m: Estimate,
    /// Least squares: c_eq per cycle. N s/m.
    pub ls_damping_n_s_per_m: Estimate,
    /// First harmonic: k − m ω² from the in-phase part. N/m.
    pub fh_dynamic_stiffness_n_per_m: Estimate,
    /// First harmonic: c_eq from the quadrature part. N s/m.
    pub fh_damping_n_s_per_m: Estimate,
    /// Energy dissipated per cycle ∮F dx. J.
    pub energy_per_cycle_j: Estimate,
    /// c_eq = E/(π ω X²). N s/m.
    pub energy_damping_n_s_per_m: Estimate,
    /// Stationarity: c_eq of the second half of the steady cycles less that of the first half,
    /// over their mean (an odd count splits at the middle cycle, which goes to neither); NaN
    /// with fewer than two cycles.
    #[serde(default = "nan", deserialize_with = "nullable")]
    pub c_eq_drift: f64,
    /// Non-linearity: amplitude of the force's third harmonic over its first, over the steady
    /// cycles (0 for a linear force; the Coulomb square wave gives 1/3).
    #[serde(default = "nan", deserialize_with = "nullable")]
    pub third_harmonic_ratio: f64,
    /// Residual ratio of the least-squares fit over all cycles used.
    #[serde(default = "nan", deserialize_with = "nullable")]
    pub residual_ratio: f64,
    /// The shape of the mean steady loop: E / (4 X F_d,max), with F_d the force less its
    /// in-phase (stiffness and mass) part: π/4 = 0.785 for a viscous ellipse, 1 for a Coulomb
    /// rectangle, below π/4 for a loop pinched at the ends (impacts). See [`loop_fill`].
    #[serde(default = "nan", deserialize_with = "nullable")]
    pub loop_fill: f64,
}

/// The mean of `xs` with its 95 % Student-t half-width (NaN for fewer than two values).
pub fn mean_ci95(xs: &[f64]) -> Estimate {
    estimate(xs)
}

/// Fewest steady cycles an identification accepts: one cycle has no interval.
pub const MIN_CYCLES: usize = 2;

/// Whole cycles of period `per` samples in `n` samples from t = 0: cycle c spans sample
/// indices round(c·per) ..= round((c + 1)·per), so it is whole when its last index exists.
pub fn whole_cycles(n: usize, per: f64) -> usize {
    if n < 2 || per <= 0.0 {
        return 0;
    }
    let mut c = ((n - 1) as f64 / per).floor() as usize;
    // Guard the rounding at the boundary both ways.
    while c > 0 && ((c as f64 * per).round() as usize) > n - 1 {
        c -= 1;
    }
    while (((c + 1) as f64 * per).round() as usize) < n {
        c += 1;
    }
    c
}

/// Identifies F from a harmonic drive x = X sin(ωt) sampled every `dt_s` from t = 0, over the
/// whole cycles after `skip_cycles` (transients, the start-up jump): every whole cycle counts and
/// no partial one does; fewer than [`MIN_CYCLES`] gives `None`. `v` and `a` are the drive's
/// velocity and acceleration.
#[allow(clippy::too_many_arguments)]
pub fn identify_harmonic(
    omega_rad_per_s: f64,
    amplitude_m: f64,
    dt_s: f64,
    x: &[f64],
    v: &[f64],
    a: &[f64],
    f: &[f64],
    skip_cycles: usize,
) -> Option<HarmonicIdentification> {
    let w = omega_rad_per_s;
    let per = 2.0 * PI / w / dt_s; // samples per cycle (not necessarily whole)
    let n = x.len().min(v.len()).min(a.len()).min(f.len());
    let total = whole_cycles(n, per);
    if total < skip_cycles + MIN_CYCLES {
        return None;
    }
    let (mut ls_k, mut ls_c, mut fh_k, mut fh_c, mut en, mut en_c) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for cyc in skip_cycles..total {
        let i0 = (cyc as f64 * per).round() as usize;
        let i1 = ((cyc + 1) as f64 * per).round() as usize;
        if i1 <= i0 + 4 {
            continue;
        }
        let fit = least_squares(&x[i0..i1], &v[i0..i1], &a[i0..i1], &f[i0..i1]);
        ls_k.push(fit.stiffness_n_per_m - fit.mass_kg * w * w);
        ls_c.push(fit.damping_n_s_per_m);
        // First harmonic over the cycle (trapezoid on the sample grid):
        // F ≈ F_s sin ωt + F_c cos ωt; with x = X sin ωt: F_s = (k − m ω²) X, F_c = c ω X.
        let (mut fs, mut fc, mut e) = (0.0, 0.0, 0.0);
        for i in i0..i1 {
            let (t0, t1) = (i as f64 * dt_s, (i + 1) as f64 * dt_s);
            let g = |j: usize, t: f64| (f[j] * (w * t).sin(), f[j] * (w * t).cos());
            let (s0, c0) = g(i, t0);
            let (s1, c1) = g(i + 1, t1);
            fs += 0.5 * (s0 + s1) * dt_s;
            fc += 0.5 * (c0 + c1) * dt_s;
            e += 0.5 * (f[i] + f[i + 1]) * (x[i + 1] - x[i]);
        }
        let span = (i1 - i0) as f64 * dt_s;
        fh_k.push(2.0 * fs / span / amplitude_m);
        fh_c.push(2.0 * fc / span / (w * amplitude_m));
        en.push(e);
        en_c.push(e / (PI * w * amplitude_m * amplitude_m));
    }
    let used = ls_k.len();
    if used < MIN_CYCLES {
        return None;
    }
    let i0 = (skip_cycles as f64 * per).round() as usize;
    let i1 = ((total as f64 * per).round() as usize + 1).min(n);
    let whole = least_squares(&x[i0..i1], &v[i0..i1], &a[i0..i1], &f[i0..i1]);
    // Stationarity: the halves of the steady cycles.
    let half = used / 2;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (first, second) = (&ls_c[..half], &ls_c[used - half..]);
    let c_eq_drift = if half >= 1 {
        (mean(second) - mean(first)) / mean(&ls_c).abs().max(f64::MIN_POSITIVE)
    } else {
        f64::NAN
    };
    // Harmonics 1 and 3 of the force over the steady cycles (trapezoid on the sample grid).
    let harmonic = |k: f64| {
        let (mut s1, mut c1) = (0.0, 0.0);
        for i in i0..i1.saturating_sub(1) {
            let (t0, t1) = (i as f64 * dt_s, (i + 1) as f64 * dt_s);
            s1 += 0.5 * (f[i] * (k * w * t0).sin() + f[i + 1] * (k * w * t1).sin()) * dt_s;
            c1 += 0.5 * (f[i] * (k * w * t0).cos() + f[i + 1] * (k * w * t1).cos()) * dt_s;
        }
        s1.hypot(c1)
    };
    let third_harmonic_ratio = harmonic(3.0) / harmonic(1.0).max(f64::MIN_POSITIVE);
    let mean = mean_cycle(dt_s, w, &x[i0..i1], &f[i0..i1], i0, MEAN_CYCLE_BINS);
    let loop_fill = loop_fill(
        &mean,
        whole.stiffness_n_per_m - whole.mass_kg * w * w,
        whole.offset_n,
        amplitude_m,
    );
    Some(HarmonicIdentification {
        omega_rad_per_s: w,
        amplitude_m,
        cycles: used,
        ls_dynamic_stiffness_n_per_m: estimate(&ls_k),
        ls_damping_n_s_per_m: estimate(&ls_c),
        fh_dynamic_stiffness_n_per_m: estimate(&fh_k),
        fh_damping_n_s_per_m: estimate(&fh_c),
        energy_per_cycle_j: estimate(&en),
        energy_damping_n_s_per_m: estimate(&en_c),
        c_eq_drift,
        third_harmonic_ratio,
        residual_ratio: whole.residual_ratio,
        loop_fill,
    })
}

/// Phase bins of the mean steady cycle ([`mean_cycle`]).
pub const MEAN_CYCLE_BINS: usize = 100;

/// The mean cycle of a harmonic drive x = X sin(ωt): the samples `x`, `f` (the first at step
/// `first_step`, one every `dt_s` from t = 0) averaged by phase into `bins` equal bins, in phase
/// order from 0 to 2π. Bins that no sample falls in are left out. Returns (x̄, f̄) per bin.
pub fn mean_cycle(
    dt_s: f64,
    omega_rad_per_s: f64,
    x: &[f64],
    f: &[f64],
    first_step: usize,
    bins: usize,
) -> Vec<(f64, f64)> {
    let bins = bins.max(1);
    let mut sum = vec![(0.0, 0.0, 0usize); bins];
    for (k, (xi, fi)) in x.iter().zip(f).enumerate() {
        let phase = ((first_step + k) as f64 * dt_s * omega_rad_per_s).rem_euclid(2.0 * PI);
        let b = ((phase / (2.0 * PI) * bins as f64) as usize).min(bins - 1);
        sum[b].0 += xi;
        sum[b].1 += fi;
        sum[b].2 += 1;
    }
    sum.into_iter()
        .filter(|s| s.2 > 0)
        .map(|(sx, sf, n)| (sx / n as f64, sf / n as f64))
        .collect()
}

/// The shape of a loop (the mean cycle, [`mean_cycle`]): E / (4 X F_d,max), where E = ∮F dx is
/// the loop's area and F_d = F − K x − f0 the force less its in-phase part (dynamic stiffness
/// K, offset f0). An ellipse (viscous) gives π/4 and a rectangle (Coulomb) 1, whatever the
/// coefficients: unlike the three c_eq estimates, which are one projection of the force on ẋ
/// over whole cycles and agree for any periodic force, this tells the shape. NaN when the loop
/// is degenerate.
pub fn loop_fill(
    mean: &[(f64, f64)],
    dynamic_stiffness: f64,
    offset: f64,
    amplitude_m: f64,
) -> f64 {
    let n = mean.len();
    if n < 3 || amplitude_m <= 0.0 {
        return f64::NAN;
    }
    // The area by the shoelace over the closed polygon, counted positive for a dissipative
    // loop (F dx > 0 going round).
    let mut area = 0.0;
    for k in 0..n {
        let (x0, f0) = mean[k];
        let (x1, f1) = mean[(k + 1) % n];
        area += 0.5 * (f0 + f1) * (x1 - x0);
    }
    let fd_max = mean
        .iter()
        .map(|(x, f)| (f - dynamic_stiffness * x - offset).abs())
        .fold(0.0, f64::max);
    if fd_max <= 0.0 {
        return f64::NAN;
    }
    area / (4.0 * amplitude_m * fd_max)
}

/// m_eq and k_eq from dynamic stiffnesses K_i = k − m ω_i² at several frequencies (a straight
/// line in ω²): returns (m, k) with their 95 % intervals from the fit residual.
pub fn split_mass_stiffness(points: &[(f64, f64)]) -> Option<(Estimate, Estimate)> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let xs: Vec<f64> = points.iter().map(|p| p.0 * p.0).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
    let mx = xs.iter().sum::<f64>() / n as f64;
    let my = ys.iter().sum::<f64>() / n as f64;
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let slope = sxy / sxx;
    let icpt = my - slope * mx;
    let (se_slope, se_icpt) = if n > 2 {
        let s2 = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (y - icpt - slope * x).powi(2))
            .sum::<f64>()
            / (n - 2) as f64;
        (
            (s2 / sxx).sqrt(),
            (s2 * (1.0 / n as f64 + mx * mx / sxx)).sqrt(),
        )
    } else {
        // Two frequencies fix the line exactly: no interval (NaN, null in JSON).
        (f64::NAN, f64::NAN)
    };
    let t = if n > 2 { t95(n - 2) } else { f64::NAN };
    Some((
        Estimate {
            value: -slope,
            ci95: t * se_slope,
        },
        Estimate {
            value: icpt,
            ci95: t * se_icpt,
        },
    ))
}

/// Steps of a driven run with `cycles` steady cycles: a ramp cycle, a discarded one, then the
/// steady ones, the samples (one per step, from t = 0) reaching the end of the last one, so the
/// identification sees exactly `cycles` whole steady cycles ([`whole_cycles`]).
pub fn steps_for(cycles: usize, frequency_hz: f64, dt_s: f64) -> usize {
    let per = 1.0 / frequency_hz / dt_s;
    // Sample index (cycles + 2)·per must exist: one more sample than the span.
    ((cycles as f64 + 2.0) * per).ceil() as usize + 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A synthetic drive: F = m a + c v + k x + noise, x = X sin ωt.
    fn synthetic(
        m: f64,
        c: f64,
        k: f64,
        w: f64,
        amp: f64,
        noise: f64,
        seed: u64,
    ) -> (f64, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let dt = 2.0 * PI / w / 400.0;
        let n = 400 * 40 + 1;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let nd = Normal::new(0.0, noise).unwrap();
        let (mut x, mut v, mut a, mut f) = (vec![], vec![], vec![], vec![]);
        for i in 0..n {
            let t = i as f64 * dt;
            let (s, co) = (w * t).sin_cos();
            x.push(amp * s);
            v.push(amp * w * co);
            a.push(-amp * w * w * s);
            f.push(m * a[i] + c * v[i] + k * x[i] + nd.sample(&mut rng));
        }
        (dt, x, v, a, f)
    }

    #[test]
    fn identification_recovers_known_coefficients_within_its_interval() {
        // m = 2.5 kg, c = 40 N s/m, k = 3000 N/m at ω = 12 rad/s, X = 5 mm, with force noise of
        // 5 % of the force amplitude. Over 20 seeds the true values fall inside the claimed 95 %
        // interval for (nearly) all of them — a miss rate well under 25 % is asserted, and the
        // three damping estimates agree.
        let (m, c, k, w, amp): (f64, f64, f64, f64, f64) = (2.5, 40.0, 3000.0, 12.0, 0.005);
        let f_amp = ((k - m * w * w).powi(2) + (c * w).powi(2)).sqrt() * amp;
        let mut misses = 0;
        for seed in 0..20 {
            let (dt, x, v, a, f) = synthetic(m, c, k, w, amp, 0.05 * f_amp, seed);
            let id = identify_harmonic(w, amp, dt, &x, &v, &a, &f, 2).unwrap();
            let truth_k = k - m * w * w;
            for (e, truth) in [
                (id.ls_dynamic_stiffness_n_per_m, truth_k),
                (id.fh_dynamic_stiffness_n_per_m, truth_k),
                (id.ls_damping_n_s_per_m, c),
                (id.fh_damping_n_s_per_m, c),
                (id.energy_damping_n_s_per_m, c),
            ] {
                if (e.value - truth).abs() > e.ci95 {
                    misses += 1;
                }
                assert!(
                    (e.value - truth).abs() < 6.0 * e.ci95.max(1e-12),
                    "{e:?} vs {truth}"
                );
            }
        }
        eprintln!("identification: {misses} of 100 95 % intervals missed the truth");
        assert!(misses < 25, "{misses} of 100 intervals missed the truth");
    }

    #[test]
    fn noiseless_signals_are_recovered_exactly_and_mass_splits_across_frequencies() {
        let (m, c, k, amp) = (11_500.0, 3.0, 0.0, 0.003);
        let mut pts = Vec::new();
        for w in [6.0, 12.0, 18.0] {
            let (dt, x, v, a, f) = synthetic(m, c, k, w, amp, 0.0, 1);
            let id = identify_harmonic(w, amp, dt, &x, &v, &a, &f, 1).unwrap();
            let kd = id.ls_dynamic_stiffness_n_per_m.value;
            assert!((kd / (k - m * w * w) - 1.0).abs() < 1e-9, "{kd}");
            assert!((id.ls_damping_n_s_per_m.value - c).abs() < 1e-6 * m * w);
            // The trapezoid first harmonic over a 400-sample cycle is exact to ~1e-5.
            assert!((id.fh_dynamic_stiffness_n_per_m.value / kd - 1.0).abs() < 1e-4);
            assert!(id.residual_ratio < 1e-9);
            pts.push((w, kd));
        }
        let (me, ke) = split_mass_stiffness(&pts).unwrap();
        assert!((me.value / m - 1.0).abs() < 1e-9);
        assert!(ke.value.abs() < 1e-6 * m);
        // With a rich signal (two frequencies superposed) m, c, k separate in one fit.
        let n = 20000;
        let dt = 1e-3;
        let (mut x, mut v, mut a, mut f) = (vec![], vec![], vec![], vec![]);
        for i in 0..n {
            let t = i as f64 * dt;
            let (xx, vv, aa) = (
                0.01 * (3.0 * t).sin() + 0.004 * (17.0 * t).sin(),
                0.03 * (3.0 * t).cos() + 0.068 * (17.0 * t).cos(),
                -0.09 * (3.0 * t).sin() - 1.156 * (17.0 * t).sin(),
            );
            x.push(xx);
            v.push(vv);
            a.push(aa);
            f.push(2.0 * aa + 5.0 * vv + 700.0 * xx + 0.3);
        }
        let fit = least_squares(&x, &v, &a, &f);
        assert!(fit.separable);
        assert!((fit.mass_kg - 2.0).abs() < 1e-9 && (fit.damping_n_s_per_m - 5.0).abs() < 1e-9);
        assert!((fit.stiffness_n_per_m - 700.0).abs() < 1e-7 && (fit.offset_n - 0.3).abs() < 1e-9);
    }
}

#[cfg(test)]
mod cycle_count {
    use super::*;

    /// x = X sin ωt with its velocity and acceleration at n samples from t = 0: (ω, t, x, v, a).
    #[allow(clippy::type_complexity)]
    fn drive(f: f64, dt: f64, n: usize, amp: f64) -> (f64, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let w = 2.0 * PI * f;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let x: Vec<f64> = t.iter().map(|t| amp * (w * t).sin()).collect();
        let v: Vec<f64> = t.iter().map(|t| amp * w * (w * t).cos()).collect();
        let a: Vec<f64> = x.iter().map(|x| -w * w * x).collect();
        (w, t, x, v, a)
    }

    #[test]
    fn every_requested_steady_cycle_is_identified_whatever_the_duration() {
        // Over a grid of frequencies and steps (periods of 73.3 to 2000 samples, whole and not),
        // a run of steps_for(cycles) samples gives exactly `cycles` steady cycles after the
        // ramp and the discarded one.
        for f in [0.7, 1.0, 1.3, 2.0, 3.7, 4.0, 9.1] {
            for dt in [1e-4, 2.9e-4, 5e-4, 1.3e-3] {
                for cycles in 2..7 {
                    let n = steps_for(cycles, f, dt);
                    let (w, _, x, v, a) = drive(f, dt, n, 1e-3);
                    let force: Vec<f64> = (0..n)
                        .map(|i| 3.0 * a[i] + 50.0 * v[i] + 900.0 * x[i])
                        .collect();
                    let id = identify_harmonic(w, 1e-3, dt, &x, &v, &a, &force, 2)
                        .unwrap_or_else(|| panic!("f {f}, dt {dt}, {cycles} cycles: none"));
                    assert_eq!(id.cycles, cycles, "f {f} Hz, dt {dt} s");
                    // Fewer samples than that: one cycle short, never a partial one.
                    let short = identify_harmonic(
                        w,
                        1e-3,
                        dt,
                        &x[..n - 2],
                        &v[..n - 2],
                        &a[..n - 2],
                        &force[..n - 2],
                        2,
                    );
                    assert_eq!(
                        short.map_or(cycles - 1, |s| s.cycles),
                        cycles - 1,
                        "f {f}, dt {dt}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_linear_force_has_no_third_harmonic_and_coulomb_friction_has_a_third() {
        let (f, dt, cycles) = (2.0, 1e-4, 4);
        let n = steps_for(cycles, f, dt);
        let (w, t, x, v, a) = drive(f, dt, n, 1e-3);
        let linear: Vec<f64> = (0..n)
            .map(|i| 2.0 * a[i] + 40.0 * v[i] + 500.0 * x[i])
            .collect();
        let id = identify_harmonic(w, 1e-3, dt, &x, &v, &a, &linear, 2).unwrap();
        assert!(
            id.third_harmonic_ratio < 1e-3,
            "{}",
            id.third_harmonic_ratio
        );
        assert!(id.c_eq_drift.abs() < 1e-9, "{}", id.c_eq_drift);
        // F = F_r sign(ẋ): a square wave, whose third harmonic is 1/3 of the first.
        let coulomb: Vec<f64> = v.iter().map(|v| 3.0 * v.signum()).collect();
        let id = identify_harmonic(w, 1e-3, dt, &x, &v, &a, &coulomb, 2).unwrap();
        assert!(
            (id.third_harmonic_ratio - 1.0 / 3.0).abs() < 0.01,
            "{}",
            id.third_harmonic_ratio
        );
        // A damping that grows over the run shows as a positive drift.
        let growing: Vec<f64> = (0..n).map(|i| 40.0 * (1.0 + t[i]) * v[i]).collect();
        let id = identify_harmonic(w, 1e-3, dt, &x, &v, &a, &growing, 2).unwrap();
        assert!(id.c_eq_drift > 0.1, "{}", id.c_eq_drift);
    }

    #[test]
    fn the_loop_fill_tells_an_ellipse_from_a_rectangle_whatever_the_stiffness() {
        // Viscous (an ellipse, with mass and stiffness in phase): E/(4 X F_d,max) = π/4 exactly
        // in the limit; 100 phase bins leave a bin-width error under 1e-3. Coulomb (a
        // rectangle): 1, less the two bins in which the force switches (≤ 2/100).
        let (f, dt, cycles) = (2.0, 1e-4, 4);
        let n = steps_for(cycles, f, dt);
        let (w, _, x, v, a) = drive(f, dt, n, 1e-3);
        let viscous: Vec<f64> = (0..n)
            .map(|i| 2.0 * a[i] + 40.0 * v[i] + 500.0 * x[i] + 0.3)
            .collect();
        let id = identify_harmonic(w, 1e-3, dt, &x, &v, &a, &viscous, 2).unwrap();
        assert!((id.loop_fill - PI / 4.0).abs() < 1e-3, "{}", id.loop_fill);
        let coulomb: Vec<f64> = (0..n).map(|i| 3.0 * v[i].signum() + 800.0 * x[i]).collect();
        let id = identify_harmonic(w, 1e-3, dt, &x, &v, &a, &coulomb, 2).unwrap();
        assert!(
            id.loop_fill > 0.98 && id.loop_fill <= 1.0 + 1e-9,
            "{}",
            id.loop_fill
        );
        // The three c_eq estimates agree for both (one projection on ẋ): agreement says
        // nothing of linearity; the fill does.
        let (ls, fh) = (id.ls_damping_n_s_per_m.value, id.fh_damping_n_s_per_m.value);
        assert!((ls / fh - 1.0).abs() < 0.01, "{ls} {fh}");
    }

    #[test]
    fn one_cycle_is_refused_and_no_interval_is_zero_wide() {
        let (f, dt) = (2.0, 1e-3);
        let n = steps_for(1, f, dt);
        let (w, _, x, v, a) = drive(f, dt, n, 1.0);
        assert!(identify_harmonic(w, 1.0, dt, &x, &v, &a, &x, 2).is_none());
        assert!(estimate(&[1.0]).ci95.is_nan());
        // Two frequencies determine m and k exactly: no interval rather than ±0.
        let (m, k) = split_mass_stiffness(&[(1.0, 5.0), (2.0, 2.0)]).unwrap();
        assert!(m.ci95.is_nan() && k.ci95.is_nan());
        let (m, _) = split_mass_stiffness(&[(1.0, 5.0), (2.0, 2.0), (3.0, -3.2)]).unwrap();
        assert!(m.ci95.is_finite() && m.ci95 > 0.0);
    }
}
