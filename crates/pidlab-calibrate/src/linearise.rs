//! Equivalent linearisation of the SDOF-PID with the particles' calibrated coefficients.
//!
//! **Harmonic input** a_g = A sin ωt (the describing-function, or Krylov–Bogoliubov, equivalent
//! linearisation: Caughey, J. Appl. Mech. 27, 1960): the particles' coefficients at the stroke
//! amplitude X, the exact steady response of the linear SDOF-PID with them gives a new X, and
//! the two are iterated until they agree ([`harmonic`]).
//!
//! **Stationary random input** (Gaussian statistical linearisation: Caughey, JASA 35, 1963;
//! Roberts & Spanos, *Random Vibration and Statistical Linearization*, 2003, ch. 5): the
//! equivalent coefficient minimises the mean-square error for a Gaussian stroke, c = E[ẋ F]/σ_ẋ²
//! (and likewise for the in-phase terms). A narrow-band Gaussian stroke is x = X sin φ with X
//! Rayleigh-distributed and φ uniform, and averaging over φ gives the harmonic coefficient, so
//! c_stat(σ) = E[c_h(X) X²]/E[X²] over X ~ Rayleigh(σ): the calibrated harmonic coefficients
//! averaged with weight X³ e^(−X²/2σ²) ([`gaussian_equivalent`]), at the stroke's mean
//! frequency σ_ẋ/(2π σ_x). For a Coulomb damper this gives Caughey's √(2/π) F/σ_ẋ exactly (a
//! test), where taking the harmonic coefficient at the RMS stroke (X = √2 σ) would be 13 % high.
//! σ comes from the exact stationary solution (Lyapunov) of `pidlab-model`, and the fixed point
//! is iterated ([`stochastic`]).

use crate::calibration::{Coefficients, Error, GridPolicy, Particles, rayleigh_top_m};
use nalgebra::Complex;
use pidlab_model::history::{Control, GroundSpectrum, LinearModel, Output, PidDevice, Structure};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The structure and its PIDs, less the particles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pid {
    /// The structure.
    pub structure: Structure,
    /// PIDs in parallel.
    pub count: u32,
    /// The flywheel's inertance of one PID. kg.
    pub inertance_kg: f64,
    /// Series stiffness of one PID. N/m.
    pub series_stiffness_n_per_m: f64,
}

impl Pid {
    /// The linear device with the particles' coefficients added. A negative identified c_eq or
    /// k_eq (within its interval of zero) is taken as zero; the caller reports it.
    pub fn device(&self, c: &Coefficients) -> PidDevice {
        device_with(
            self.count,
            self.inertance_kg,
            self.series_stiffness_n_per_m,
            c,
        )
    }

    /// Steady complex amplitudes (U, X_d) under a_g = A e^(iωt) of the linear SDOF-PID with the
    /// device `d`:
    /// [k + n k_s − ω² m + iωc] U − n k_s X_d = −m A,
    /// −k_s U + [k_s + k_d − ω² m_in + iωc_d] X_d = 0.
    pub fn steady(&self, d: &PidDevice, omega: f64, a: f64) -> (Complex<f64>, Complex<f64>) {
        let s = &self.structure;
        let n = f64::from(d.count);
        let ks = d.series_stiffness_n_per_m;
        let i = Complex::new(0.0, 1.0);
        let d11 = Complex::new(
            s.stiffness_n_per_m + n * ks - omega * omega * s.mass_kg,
            0.0,
        ) + i * omega * s.damping_n_s_per_m();
        let d22 = Complex::new(
            ks + d.stiffness_n_per_m - omega * omega * d.inertance_kg,
            0.0,
        ) + i * omega * d.damping_n_s_per_m;
        let u = Complex::new(-s.mass_kg * a, 0.0) / (d11 - n * ks * ks / d22);
        (u, u * ks / d22)
    }
}

/// `count` PIDs of a flywheel's inertance and series stiffness with the particles'
/// coefficients `c` added: m_eq to the inertance, c_eq and k_eq across the inerter, a negative
/// identified value (within its interval of zero) taken as zero.
pub fn device_with(
    count: u32,
    inertance_kg: f64,
    series_stiffness_n_per_m: f64,
    c: &Coefficients,
) -> PidDevice {
    PidDevice {
        count,
        inertance_kg: inertance_kg + c.m_eq_kg.max(0.0),
        damping_n_s_per_m: c.c_eq_n_s_per_m.max(0.0),
        stiffness_n_per_m: c.k_eq_n_per_m.max(0.0),
        series_stiffness_n_per_m,
    }
}

/// Iterates X ← g(X) in ln X with under-relaxation (halved whenever the change grows) until the
/// relative change is below 1e-10. Returns (X, iterations).
pub fn fixed_point(
    what: &'static str,
    x0: f64,
    g: &mut dyn FnMut(f64) -> Result<f64, Error>,
) -> Result<(f64, usize), Error> {
    let mut x = x0;
    let mut beta: f64 = 1.0;
    let mut last = f64::INFINITY;
    for it in 1..=2000 {
        let y = g(x)?;
        if !(y.is_finite() && y > 0.0) {
            return Err(Error::NotFinite {
                what: format!("{what}: the response"),
                value: y,
            });
        }
        let change = (y / x).ln().abs();
        if change < 1e-10 {
            return Ok((y, it));
        }
        if change >= last {
            beta = (beta * 0.5).max(1e-3);
        }
        last = change;
        x = (x.ln() + beta * (y / x).ln()).exp();
    }
    Err(Error::NoConvergence {
        what,
        iterations: 2000,
        last_change: last,
    })
}

/// Strokes as (σ_x, σ_ẋ) pairs (m, m/s), one per window or placement.
pub(crate) type Strokes = Vec<(f64, f64)>;

/// The map a fixed point of strokes iterates: the strokes the coefficients of `strokes` give.
pub(crate) type StrokeMap<'a> = dyn FnMut(&[(f64, f64)]) -> Result<Strokes, Error> + 'a;

/// Iterates strokes (σ_x, σ_ẋ) ← g(strokes) together in ln σ, under-relaxed (the step halved
/// whenever the largest change grows, as [`fixed_point`]), until every σ_x changes by less than
/// 1e-10; an entry whose σ_x or its successor is not positive (a window at rest) is taken as
/// given. `item` names an entry in the errors (`window`, `placement`). Returns the fixed point
/// and the iterations.
pub(crate) fn fixed_point_pairs(
    what: &'static str,
    item: &str,
    start: Strokes,
    g: &mut StrokeMap<'_>,
) -> Result<(Strokes, usize), Error> {
    let mut sig = start;
    let (mut beta, mut last, mut iterations) = (1.0_f64, f64::INFINITY, 0);
    loop {
        iterations += 1;
        let new = g(&sig)?;
        let change = sig
            .iter()
            .zip(&new)
            .filter(|(a, b)| a.0 > 0.0 && b.0 > 0.0)
            .map(|(a, b)| (b.0 / a.0).ln().abs())
            .fold(0.0, f64::max);
        if let Some((k, bad)) = new.iter().enumerate().find(|(_, n)| !n.0.is_finite()) {
            return Err(Error::NotFinite {
                what: format!("{what}: {item} {}'s stroke", k + 1),
                value: bad.0,
            });
        }
        if change < 1e-10 {
            return Ok((new, iterations));
        }
        if iterations >= 2000 {
            return Err(Error::NoConvergence {
                what,
                iterations,
                last_change: change,
            });
        }
        if change >= last {
            beta = (beta * 0.5).max(1e-3);
        }
        last = change;
        let step = |a: f64, b: f64| {
            if a > 0.0 && b > 0.0 {
                (a.ln() + beta * (b / a).ln()).exp()
            } else {
                b
            }
        };
        sig = sig
            .iter()
            .zip(&new)
            .map(|(a, b)| (step(a.0, b.0), step(a.1, b.1)))
            .collect();
    }
}

/// The harmonic equivalent linearisation at one excitation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HarmonicSolution {
    /// Ground frequency. Hz.
    pub frequency_hz: f64,
    /// Ground amplitude A. m/s².
    pub ground_amplitude_m_per_s2: f64,
    /// Steady stroke amplitude |X_d|. m.
    pub stroke_amplitude_m: f64,
    /// Steady structure amplitude |U|. m.
    pub u_amplitude_m: f64,
    /// The particles' coefficients at the stroke amplitude.
    pub coefficients: Coefficients,
    /// Iterations to the fixed point.
    pub iterations: usize,
}

/// One point of the calibrated transfer function: the steady response to a_g = A sin(α ω t)
/// normalised as |U| ω²/A (the uncontrolled structure's is 1/|1 − α² + 2iξα|).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransferPoint {
    /// α, the forcing frequency over the structure's.
    pub alpha: f64,
    /// |U| ω²/A with the calibrated particles.
    pub h_u: f64,
    /// |U| ω²/A with the flywheel's inertance only.
    pub h_u_inertance_only: f64,
    /// |U| ω²/A of the uncontrolled structure.
    pub h_u0: f64,
    /// The equivalent linearisation at this α.
    #[serde(flatten)]
    pub solution: HarmonicSolution,
}

/// The calibrated SDOF-PID's transfer function at ground amplitude `amplitude_m_per_s2` (the
/// response depends on it): [`harmonic`] at each α, beside the inertance-only device and the
/// uncontrolled structure (`pidlab_model::transfer::h_u0`).
pub fn calibrated_transfer(
    pid: &Pid,
    particles: &dyn Particles,
    amplitude_m_per_s2: f64,
    alphas: &[f64],
) -> Result<Vec<TransferPoint>, Error> {
    let w = pid.structure.omega_rad_per_s();
    let none = Coefficients::none();
    let a = amplitude_m_per_s2;
    alphas
        .iter()
        .map(|&alpha| {
            let solution = harmonic(pid, particles, a, alpha * w / (2.0 * PI))?;
            let (u0, _) = pid.steady(&pid.device(&none), alpha * w, a);
            let s = pidlab_model::transfer::s_of(alpha, w);
            let h0 = pidlab_model::transfer::h_u0(pid.structure.damping_ratio, s, w);
            Ok(TransferPoint {
                alpha,
                h_u: solution.u_amplitude_m * w * w / a,
                h_u_inertance_only: u0.norm() * w * w / a,
                h_u0: h0.norm() * w * w,
                solution,
            })
        })
        .collect()
}

/// `Ok` when no point of a calibrated transfer function leans above the grid, or `policy`
/// takes them; otherwise [`Error::AboveGrid`] naming every such α together (at the largest
/// stroke among them), before anything is written.
pub fn transfer_within_grid(
    points: &[TransferPoint],
    particles: &dyn Particles,
    policy: GridPolicy,
) -> Result<(), Error> {
    let above: Vec<&TransferPoint> = points
        .iter()
        .filter(|r| r.solution.coefficients.above_grid())
        .collect();
    let Some(worst) = above.iter().max_by(|x, y| {
        x.solution
            .stroke_amplitude_m
            .total_cmp(&y.solution.stroke_amplitude_m)
    }) else {
        return Ok(());
    };
    let alphas: Vec<String> = above.iter().map(|r| format!("{:.3}", r.alpha)).collect();
    let what = format!(
        "{} of {} points (α = {})",
        above.len(),
        points.len(),
        alphas.join(", ")
    );
    worst.solution.within_grid(&what, particles, policy)
}

/// A calibrated transfer function as CSV, one row per α with its coefficients.
pub fn transfer_csv(points: &[TransferPoint]) -> String {
    use std::fmt::Write as _;
    let mut out = String::from(
        "alpha,h_u,h_u_inertance_only,h_u0,stroke_amplitude_m,u_amplitude_m,m_eq_kg,\
         c_eq_n_s_per_m,k_eq_n_per_m,clamped\n",
    );
    for r in points {
        let c = &r.solution.coefficients;
        let _ = writeln!(
            out,
            "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{}",
            r.alpha,
            r.h_u,
            r.h_u_inertance_only,
            r.h_u0,
            r.solution.stroke_amplitude_m,
            r.solution.u_amplitude_m,
            c.m_eq_kg,
            c.c_eq_n_s_per_m,
            c.k_eq_n_per_m,
            c.clamped
        );
    }
    out
}

/// A calibrated transfer function as SVG: the calibrated particles, the inertance only and
/// the uncontrolled structure on log axes.
pub fn transfer_figure(
    path: &std::path::Path,
    title: &str,
    points: &[TransferPoint],
) -> Result<(), Error> {
    let series = |label: &str, g: &dyn Fn(&TransferPoint) -> f64| pidlab_plot::Series {
        label: label.to_string(),
        points: points.iter().map(|r| (r.alpha, g(r))).collect(),
    };
    pidlab_plot::lines(
        path,
        &pidlab_plot::Axes {
            title: title.to_string(),
            x_label: "alpha = w0/w".into(),
            y_label: "|U| w^2 / A".into(),
            log_x: true,
            log_y: true,
        },
        &[
            series("calibrated particles", &|r| r.h_u),
            series("inertance only", &|r| r.h_u_inertance_only),
            series("uncontrolled", &|r| r.h_u0),
        ],
    )?;
    Ok(())
}

/// Harmonic equivalent linearisation of the SDOF-PID under a_g = A sin(2πft): starts from the
/// stroke of the inertance-only device and iterates X_d to the fixed point. With several fixed
/// points (a jump) this finds the one reached from that start.
pub fn harmonic(
    pid: &Pid,
    particles: &dyn Particles,
    ground_amplitude_m_per_s2: f64,
    frequency_hz: f64,
) -> Result<HarmonicSolution, Error> {
    let w = 2.0 * PI * frequency_hz;
    let a = ground_amplitude_m_per_s2;
    let bare = Coefficients::none();
    let (_, xd0) = pid.steady(&pid.device(&bare), w, a);
    let (x, iterations) = fixed_point("harmonic equivalent linearisation", xd0.norm(), &mut |x| {
        let c = particles.at(x, frequency_hz);
        Ok(pid.steady(&pid.device(&c), w, a).1.norm())
    })?;
    let c = particles.at(x, frequency_hz);
    let (u, xd) = pid.steady(&pid.device(&c), w, a);
    Ok(HarmonicSolution {
        frequency_hz,
        ground_amplitude_m_per_s2: a,
        stroke_amplitude_m: xd.norm(),
        u_amplitude_m: u.norm(),
        coefficients: c,
        iterations,
    })
}

/// The Gaussian (statistical) equivalent of the harmonic coefficients for a stroke of RMS
/// `sigma_m` at `frequency_hz`: each coefficient averaged over X ~ Rayleigh(σ) with weight X²
/// (Simpson over X/σ ∈ [0, 8], 800 intervals; the weight beyond 8σ is e^(−32)). The
/// coefficients carry the shares of the weight below and above the calibrated amplitudes, and
/// are [`Coefficients::clamped`] when more than [`crate::calibration::ABOVE_GRID_LIMIT`] lies
/// above (or the frequency is outside the grid).
pub fn gaussian_equivalent(
    particles: &dyn Particles,
    sigma_m: f64,
    frequency_hz: f64,
) -> Coefficients {
    let n = 800;
    let top = 8.0;
    let h = top / n as f64;
    let (x0, x1) = particles.amplitude_range_m();
    // Every node's coefficients at once (one interpolation along the frequency).
    let nodes: Vec<f64> = (1..=n).map(|k| k as f64 * h * sigma_m).collect();
    let along = particles.along(frequency_hz, &nodes);
    let (mut sm, mut sc, mut sk, mut w_all) = (0.0, 0.0, 0.0, 0.0);
    let (mut cc, mut cm) = (0.0, 0.0);
    let mut off_frequency = false;
    for k in 1..=n {
        let s = k as f64 * h;
        let simpson = if k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        // E[X²] = 2σ²: the normalised weight s³ e^(−s²/2) / 2 integrates to 1.
        let w = simpson * h / 3.0 * s * s * s * (-0.5 * s * s).exp() / 2.0;
        let x = s * sigma_m;
        let c = along[k - 1];
        sm += w * c.m_eq_kg;
        sc += w * c.c_eq_n_s_per_m;
        sk += w * c.k_eq_n_per_m;
        if c.c_eq_ci95_n_s_per_m.is_finite() {
            cc += w * c.c_eq_ci95_n_s_per_m;
        }
        if c.m_eq_ci95_kg.is_finite() {
            cm += w * c.m_eq_ci95_kg;
        }
        w_all += w;
        if (x0..=x1).contains(&x) {
            // Inside the amplitudes a clamp can only be the frequency's.
            off_frequency |= c.clamped;
        }
    }
    // The shares outside the grid in closed form (the quadrature's nodes would resolve the
    // grid's edges only to a step).
    let tail = crate::rayleigh::tail;
    let (w_below, w_above) = (1.0 - tail(x0 / sigma_m), tail(x1 / sigma_m));
    Coefficients {
        m_eq_kg: sm / w_all,
        c_eq_n_s_per_m: sc / w_all,
        k_eq_n_per_m: sk / w_all,
        c_eq_ci95_n_s_per_m: cc / w_all,
        m_eq_ci95_kg: cm / w_all,
        clamped: off_frequency || w_above > crate::calibration::ABOVE_GRID_LIMIT,
        weight_below_grid: w_below,
        weight_above_grid: w_above,
    }
}

/// The stochastic equivalent linearisation at one spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StochasticSolution {
    /// σ of the structure displacement u. m.
    pub sigma_u_m: f64,
    /// σ of the stroke x_d. m.
    pub sigma_xd_m: f64,
    /// σ of the stroke velocity. m/s.
    pub sigma_vd_m_per_s: f64,
    /// The stroke's mean frequency σ_ẋ/(2π σ_x). Hz.
    pub stroke_frequency_hz: f64,
    /// The Gaussian equivalent coefficients.
    pub coefficients: Coefficients,
    /// Share of the Rayleigh weight outside the calibrated amplitudes (below and above; each is
    /// in the coefficients).
    pub weight_outside_calibration: f64,
    /// σ_u of the uncontrolled structure. m.
    pub sigma_u_uncontrolled_m: f64,
    /// γ_U = σ_u / σ_u,uncontrolled.
    pub gamma_u: f64,
    /// Iterations to the fixed point.
    pub iterations: usize,
}

/// Statistical equivalent linearisation of the SDOF-PID under a stationary ground spectrum:
/// σ_xd iterated to the fixed point of σ_xd = σ(coefficients(σ_xd)), σ from the exact
/// stationary solution.
pub fn stochastic(
    pid: &Pid,
    particles: &dyn Particles,
    spectrum: &GroundSpectrum,
) -> Result<StochasticSolution, Error> {
    let rms = |c: &Coefficients| -> Result<(f64, f64, f64), Error> {
        let m = LinearModel::new(&pid.structure, &Control::Pid(pid.device(c)))?;
        let r = m.stationary_rms_under(spectrum)?;
        let col = |o: Output| m.index(o).map(|i| r[i]);
        Ok((col(Output::U)?, col(Output::Xd)?, col(Output::Vd)?))
    };
    let bare = Coefficients::none();
    // Start from the inertance-only device with a small damping (a bare inerter on an undamped
    // branch is still stable through the structure's own damping).
    let (_, sx0, sv0) = rms(&bare)?;
    let mut freq = sv0 / (2.0 * PI * sx0);
    let (sigma, iterations) = fixed_point("statistical equivalent linearisation", sx0, &mut |s| {
        let c = gaussian_equivalent(particles, s, freq);
        let (_, sx, sv) = rms(&c)?;
        freq = sv / (2.0 * PI * sx);
        Ok(sx)
    })?;
    let c = gaussian_equivalent(particles, sigma, freq);
    let outside = c.weight_below_grid + c.weight_above_grid;
    let (su, sx, sv) = rms(&c)?;
    let unc = LinearModel::new(&pid.structure, &Control::None)?.stationary_rms_under(spectrum)?;
    Ok(StochasticSolution {
        sigma_u_m: su,
        sigma_xd_m: sx,
        sigma_vd_m_per_s: sv,
        stroke_frequency_hz: sv / (2.0 * PI * sx),
        coefficients: c,
        weight_outside_calibration: outside,
        sigma_u_uncontrolled_m: unc[0],
        gamma_u: su / unc[0],
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Coulomb damper F_f sign(ẋ) with mass m0 and stiffness k0 in phase: the harmonic
    /// coefficients c_h = 4F_f/(πωX) (the describing function), m0, k0.
    struct Coulomb {
        force_n: f64,
        m0: f64,
        k0: f64,
    }

    impl Particles for Coulomb {
        fn at(&self, x: f64, f: f64) -> Coefficients {
            Coefficients {
                m_eq_kg: self.m0,
                c_eq_n_s_per_m: 4.0 * self.force_n / (PI * 2.0 * PI * f * x),
                k_eq_n_per_m: self.k0,
                c_eq_ci95_n_s_per_m: f64::NAN,
                m_eq_ci95_kg: f64::NAN,
                clamped: false,
                weight_below_grid: 0.0,
                weight_above_grid: 0.0,
            }
        }
        fn amplitude_range_m(&self) -> (f64, f64) {
            (0.0, f64::INFINITY)
        }
    }

    #[test]
    fn harmonic_fixed_point_reproduces_den_hartogs_equivalent_coulomb_sdof() {
        // m ẍ + k x + F_f sign(ẋ) = F0 sin ωt, linearised with c = 4F_f/(πωX): the closed form
        // X = √(F0² − (4F_f/π)²) / |k − mω²| (Den Hartog, Trans. ASME 53, 1931, the equivalent
        // viscous solution). The fixed point must give it to 1e-9.
        let (m, k, ff, f0) = (2.0, 800.0, 3.0, 10.0);
        let cd = Coulomb {
            force_n: ff,
            m0: 0.0,
            k0: 0.0,
        };
        for f in [1.5, 2.9, 4.4] {
            let w: f64 = 2.0 * PI * f;
            let exact = (f0 * f0 - (4.0 * ff / PI).powi(2)).sqrt() / (k - m * w * w).abs();
            let (x, it) = fixed_point("coulomb", 1e-3, &mut |x| {
                let c = cd.at(x, f).c_eq_n_s_per_m;
                Ok(f0 / ((k - m * w * w).powi(2) + (c * w).powi(2)).sqrt())
            })
            .unwrap();
            assert!(
                (x / exact - 1.0).abs() < 1e-9,
                "f {f}: {x} vs {exact} ({it} iterations)"
            );
        }
    }

    #[test]
    fn gaussian_equivalent_of_coulomb_is_caughey_and_the_white_noise_sdof_closes() {
        // Caughey (1963): for F_f sign(ẋ) under a Gaussian velocity, c = √(2/π) F_f/σ_ẋ. The
        // Rayleigh average of the describing function gives it to the quadrature's accuracy.
        let cd = Coulomb {
            force_n: 3.0,
            m0: 0.0,
            k0: 0.0,
        };
        let (sigma, f) = (2e-3, 1.7);
        let sv = 2.0 * PI * f * sigma;
        let c = gaussian_equivalent(&cd, sigma, f);
        let out = c.weight_below_grid + c.weight_above_grid;
        let caughey = (2.0 / PI).sqrt() * 3.0 / sv;
        assert!(
            (c.c_eq_n_s_per_m / caughey - 1.0).abs() < 1e-6,
            "{c:?} vs {caughey}"
        );
        assert_eq!(out, 0.0);
        // At the RMS stroke instead (X = √2 σ) the harmonic coefficient is 4/(π√2)/√(2/π) =
        // 2/√π ≈ 1.128 times Caughey's: the 13 % the Rayleigh average removes.
        let at_rms = cd.at(2f64.sqrt() * sigma, f).c_eq_n_s_per_m;
        assert!((at_rms / caughey - 2.0 / PI.sqrt()).abs() < 1e-12);
        // SDOF m ẍ + c0 ẋ + k x + F_f sign(ẋ) = −m a_g, a_g white (one-sided S0): with the
        // linear σ_ẋ² = π S0 m / (2 (c0 + c)) and c = √(2/π) F_f/σ_ẋ the fixed point solves
        // c0 σ² + √(2/π) F_f σ − π S0 m/2 = 0.
        let (m, k, c0, ff, s0): (f64, f64, f64, f64, f64) = (50.0, 2.0e4, 20.0, 3.0, 2e-3);
        let wn = (k / m).sqrt();
        let a = c0;
        let b = (2.0 / PI).sqrt() * ff;
        let cc = -PI * s0 * m / 2.0;
        let exact_sv = (-b + (b * b - 4.0 * a * cc).sqrt()) / (2.0 * a);
        let cd = Coulomb {
            force_n: ff,
            m0: 0.0,
            k0: 0.0,
        };
        // The SDOF's displacement and velocity RMS are σ_ẋ/ω_n and σ_ẋ: the mean frequency of x
        // is ω_n/2π.
        let (sx, _) = fixed_point("coulomb white noise", 1e-3, &mut |sx| {
            let c = gaussian_equivalent(&cd, sx, wn / (2.0 * PI));
            let sv = (PI * s0 * m / (2.0 * (c0 + c.c_eq_n_s_per_m))).sqrt();
            Ok(sv / wn)
        })
        .unwrap();
        assert!(
            (sx * wn / exact_sv - 1.0).abs() < 1e-6,
            "{} vs {exact_sv}",
            sx * wn
        );
    }

    /// A 10 t, 1 Hz structure with 20 % damping and two PIDs of 200 kg inertance.
    fn test_pid() -> Pid {
        Pid {
            structure: Structure {
                mass_kg: 1.0e4,
                stiffness_n_per_m: 1.0e4 * (2.0 * PI).powi(2),
                damping_ratio: 0.2,
            },
            count: 2,
            inertance_kg: 200.0,
            series_stiffness_n_per_m: 2.0e4,
        }
    }

    /// The calibrated transfer function's exact limits: the uncontrolled column is the SDOF's
    /// closed form 1/√((1 − α²)² + (2ξα)²) (1/(2ξ) at resonance), and with particles of no
    /// mass, damping or stiffness the calibrated column is the inertance-only one; with c_eq the
    /// resonant response falls below it.
    #[test]
    fn calibrated_transfer_limits() {
        struct Zero;
        impl Particles for Zero {
            fn at(&self, _: f64, _: f64) -> Coefficients {
                Coefficients::none()
            }
            fn amplitude_range_m(&self) -> (f64, f64) {
                (1e-9, 1e9)
            }
        }
        let pid = test_pid();
        let alphas = [0.5, 1.0, 1.5];
        let t = calibrated_transfer(&pid, &Zero, 0.3, &alphas).unwrap();
        for p in &t {
            let a = p.alpha;
            let closed = 1.0 / ((1.0 - a * a).powi(2) + (0.4 * a).powi(2)).sqrt();
            assert!(
                (p.h_u0 / closed - 1.0).abs() < 1e-12,
                "{a}: {} vs {closed}",
                p.h_u0
            );
            assert!((p.h_u / p.h_u_inertance_only - 1.0).abs() < 1e-9, "{a}");
        }
        assert!((t[1].h_u0 - 1.0 / 0.4).abs() < 1e-12);
        let damped = calibrated_transfer(&pid, &Banded { x0: 0.0, x1: 1e9 }, 0.3, &[1.0]).unwrap();
        assert!(
            damped[0].h_u < t[1].h_u,
            "{} vs {}",
            damped[0].h_u,
            t[1].h_u
        );
    }

    /// Constant coefficients over the amplitudes [x0, x1] only.
    struct Banded {
        x0: f64,
        x1: f64,
    }

    impl Particles for Banded {
        fn at(&self, x: f64, _f: f64) -> Coefficients {
            Coefficients {
                m_eq_kg: 1.0,
                c_eq_n_s_per_m: 10.0,
                k_eq_n_per_m: 0.0,
                c_eq_ci95_n_s_per_m: f64::NAN,
                m_eq_ci95_kg: f64::NAN,
                clamped: x > self.x1,
                weight_below_grid: 0.0,
                weight_above_grid: 0.0,
            }
        }
        fn amplitude_range_m(&self) -> (f64, f64) {
            (self.x0, self.x1)
        }
    }

    #[test]
    fn the_rayleigh_weight_below_and_above_the_grid_is_the_closed_form() {
        // The shares of the normalised weight s³ e^(−s²/2)/2 (s = X/σ) below x0/σ and above
        // x1/σ, against an independent trapezoid of 2e5 intervals over [0, 12] (its error is
        // below 1e-9 here), to 1e-8.
        let p = Banded { x0: 1e-3, x1: 4e-3 };
        let trapezoid = |lo: f64, hi: f64| {
            let n = 200_000;
            let h = (hi - lo) / n as f64;
            let g = |s: f64| 0.5 * s * s * s * (-0.5 * s * s).exp();
            (0..=n)
                .map(|k| {
                    let w = if k == 0 || k == n { 0.5 } else { 1.0 };
                    w * g(lo + k as f64 * h)
                })
                .sum::<f64>()
                * h
        };
        for sigma in [2.5e-4, 1e-3, 2e-3, 4e-3] {
            let c = gaussian_equivalent(&p, sigma, 1.0);
            let below = trapezoid(0.0, p.x0 / sigma);
            let above = trapezoid(p.x1 / sigma, 12.0_f64.max(p.x1 / sigma));
            assert!(
                (c.weight_below_grid - below).abs() < 1e-8,
                "{sigma}: {c:?} {below}"
            );
            assert!(
                (c.weight_above_grid - above).abs() < 1e-8,
                "{sigma}: {c:?} {above}"
            );
            // Flagged exactly when more than 5 % lies above.
            assert_eq!(c.clamped, above > crate::calibration::ABOVE_GRID_LIMIT);
        }
        // σ = x1/4: 0.3 % above, not flagged; σ = x1/2: 41 % above, flagged.
        assert!(!gaussian_equivalent(&p, 1e-3, 1.0).clamped);
        assert!(gaussian_equivalent(&p, 2e-3, 1.0).clamped);
    }

    #[test]
    fn the_models_particle_dissipation_is_pi_c_omega_x_squared_a_cycle() {
        // Steady harmonic stroke X_d sin ωt: the equivalent damper takes π c ω |X_d|² a cycle
        // from each PID. Over 11 whole cycles (10 s at 1.1 Hz) after the transient has died
        // (20 % structure damping, 50 s) the rectangle rule on 1 ms samples gives it to 1e-4.
        let pid = test_pid();
        let c = Coefficients {
            c_eq_n_s_per_m: 900.0,
            m_eq_kg: 30.0,
            ..Coefficients::none()
        };
        let (f, a, dt) = (1.1, 0.3, 1e-3);
        let w = 2.0 * PI * f;
        let (_, xd) = pid.steady(&pid.device(&c), w, a);
        let ag: Vec<f64> = (0..60_000).map(|k| a * (w * k as f64 * dt).sin()).collect();
        let mut h = model_history(&pid, &c, dt, &ag).unwrap();
        h.vd_m_per_s.drain(..50_000);
        let e = h.particle_dissipation_j(pid.count, c.c_eq_n_s_per_m, dt);
        let exact = 2.0 * 11.0 * PI * c.c_eq_n_s_per_m * w * xd.norm_sqr();
        assert!((e / exact - 1.0).abs() < 1e-4, "{e} vs {exact}");
        // It scales with c_eq at a given stroke, and is zero without it.
        assert_eq!(h.particle_dissipation_j(pid.count, 0.0, dt), 0.0);
        let e2 = h.particle_dissipation_j(pid.count, 2.0 * c.c_eq_n_s_per_m, dt);
        assert!((e2 / e - 2.0).abs() < 1e-12);
    }

    #[test]
    fn windows_follow_a_non_stationary_record_where_one_sigma_over_states_friction() {
        // A Coulomb force F sign(ẋ_d) on the inerter of one PID, under a random ground motion
        // strong for 6 s and at half strength for the 18 s after. The reference is the
        // non-linear system integrated directly (RK4 at 0.1 ms, sign regularised as
        // tanh(ẋ/1e-4 m/s)): its dissipation F ∫|ẋ_d| dt. The windowed linearisation
        // (Caughey's equivalent per window of 4 periods) gives it within 10 % (the equivalent
        // linearisation's own error for a stroke that sticks at times); one σ over the whole
        // record over-states it by more, as √(2/π) σ_ẋ / mean|ẋ_d| predicts.
        let pid = Pid {
            structure: Structure {
                mass_kg: 1.0e4,
                stiffness_n_per_m: 1.0e4 * (2.0 * PI).powi(2),
                damping_ratio: 0.02,
            },
            count: 1,
            inertance_kg: 500.0,
            series_stiffness_n_per_m: 2.0e5,
        };
        let f_n = 15.0;
        let cd = Coulomb {
            force_n: f_n,
            m0: 0.0,
            k0: 0.0,
        };
        // The ground: 40 sines of 0.4–3 Hz with fixed pseudo-random phases, modulated.
        let dt = 1e-3;
        let n = 24_000;
        let ag_at = |t: f64| -> f64 {
            let mut a = 0.0;
            for k in 0..40 {
                let f = 0.4 + 2.6 * k as f64 / 39.0;
                let phase = (k as f64 * 2.399_963).rem_euclid(2.0 * PI);
                a += (2.0 * PI * f * t + phase).sin();
            }
            0.02 * a * if t < 6.0 { 1.0 } else { 0.5 }
        };
        let ag: Vec<f64> = (0..n).map(|k| ag_at(k as f64 * dt)).collect();
        // The reference, RK4 on [u, v, x, w], a_g linear between the samples.
        let (m, k, c) = (
            pid.structure.mass_kg,
            pid.structure.stiffness_n_per_m,
            pid.structure.damping_n_s_per_m(),
        );
        let (mi, ks) = (pid.inertance_kg, pid.series_stiffness_n_per_m);
        let rhs = |s: [f64; 4], a: f64| -> [f64; 4] {
            let fs = ks * (s[0] - s[2]);
            [
                s[1],
                (-k * s[0] - c * s[1] - fs) / m - a,
                s[3],
                (fs - f_n * (s[3] / 1e-4).tanh()) / mi,
            ]
        };
        let h = 1e-4;
        let (mut st, mut diss) = ([0.0; 4], 0.0);
        for j in 0..(n - 1) * 10 {
            let t = j as f64 * h;
            let a0 = ag_at(t);
            let a1 = ag_at(t + 0.5 * h);
            let a2 = ag_at(t + h);
            let k1 = rhs(st, a0);
            let s2: Vec<f64> = (0..4).map(|i| st[i] + 0.5 * h * k1[i]).collect();
            let k2 = rhs([s2[0], s2[1], s2[2], s2[3]], a1);
            let s3: Vec<f64> = (0..4).map(|i| st[i] + 0.5 * h * k2[i]).collect();
            let k3 = rhs([s3[0], s3[1], s3[2], s3[3]], a1);
            let s4: Vec<f64> = (0..4).map(|i| st[i] + h * k3[i]).collect();
            let k4 = rhs([s4[0], s4[1], s4[2], s4[3]], a2);
            for i in 0..4 {
                st[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            diss += f_n * st[3] * (st[3] / 1e-4).tanh() * h;
        }
        let windowed = calibrated_history(&pid, &cd, Stroke::Gaussian, dt, &ag).unwrap();
        let whole = windowed_history(&pid, &cd, Stroke::Gaussian, 1e9, dt, &ag).unwrap();
        assert!(windowed.pieces.coefficients.len() >= 5);
        assert_eq!(whole.pieces.coefficients.len(), 1);
        let (rw, r1) = (windowed.dissipation_j / diss, whole.dissipation_j / diss);
        let v = &whole.history.vd_m_per_s;
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let mean = v.iter().map(|x| x.abs()).sum::<f64>() / v.len() as f64;
        let jensen = (2.0 / PI).sqrt() * rms / mean;
        eprintln!("windowed {rw:.3}, whole {r1:.3}, J {jensen:.3}");
        assert!((rw - 1.0).abs() < 0.10, "windowed {rw}");
        assert!(r1 - 1.0 > 0.2 && r1 > rw, "whole {r1}, windowed {rw}");
    }

    #[test]
    fn the_pid_steady_amplitude_is_the_linear_models_steady_state() {
        // Constant coefficients: the complex solve against the time history of pidlab-model's
        // exact integrator after the transient has died out (20 % structure damping, 60 s).
        let pid = test_pid();
        let c = Coefficients {
            m_eq_kg: 30.0,
            c_eq_n_s_per_m: 900.0,
            k_eq_n_per_m: 1500.0,
            c_eq_ci95_n_s_per_m: f64::NAN,
            m_eq_ci95_kg: f64::NAN,
            clamped: false,
            weight_below_grid: 0.0,
            weight_above_grid: 0.0,
        };
        let (f, a) = (1.1, 0.3);
        let w = 2.0 * PI * f;
        let (u, xd) = pid.steady(&pid.device(&c), w, a);
        let dt = 1e-3;
        let ag: Vec<f64> = (0..60_000).map(|k| a * (w * k as f64 * dt).sin()).collect();
        let h = LinearModel::new(&pid.structure, &Control::Pid(pid.device(&c)))
            .unwrap()
            .simulate(dt, &ag)
            .unwrap();
        let tail = |output| pidlab_model::signal::peak(&h.output(output).unwrap()[50_000..]);
        assert!(
            (tail(Output::U) / u.norm() - 1.0).abs() < 1e-4,
            "{} {}",
            tail(Output::U),
            u.norm()
        );
        assert!((tail(Output::Xd) / xd.norm() - 1.0).abs() < 1e-4);
    }
}

/// A prediction made with a calibration: its coefficients and how far a grid must reach to
/// hold it.
pub trait Prediction {
    /// The coefficients it settled on (with their shares below and above the grid).
    fn coefficients(&self) -> &Coefficients;
    /// The largest amplitude a grid needs for it (harmonic: the stroke amplitude; random:
    /// [`rayleigh_top_m`] of its σ). m.
    fn needed_top_m(&self) -> f64;
    /// `Ok` when no more than [`crate::calibration::ABOVE_GRID_LIMIT`] of its weight lies above
    /// the calibrated amplitudes, or `policy` takes it anyway; [`Error::AboveGrid`] otherwise,
    /// naming `what` and the reach.
    fn within_grid(
        &self,
        what: &str,
        particles: &dyn Particles,
        policy: GridPolicy,
    ) -> Result<(), Error> {
        self.coefficients().within_grid(
            what,
            policy,
            particles.amplitude_range_m().1,
            self.needed_top_m(),
        )
    }
}

impl Prediction for HarmonicSolution {
    fn coefficients(&self) -> &Coefficients {
        &self.coefficients
    }
    fn needed_top_m(&self) -> f64 {
        self.stroke_amplitude_m
    }
}

impl Prediction for StochasticSolution {
    fn coefficients(&self) -> &Coefficients {
        &self.coefficients
    }
    fn needed_top_m(&self) -> f64 {
        rayleigh_top_m(self.sigma_xd_m)
    }
}

impl CalibratedHistory {
    /// The windows that carry at least 1 % of the dissipation: their stroke RMS.
    fn carrying(&self) -> impl Iterator<Item = f64> + '_ {
        self.window_sigma_m
            .iter()
            .zip(&self.window_weight)
            .filter(|(_, w)| **w > 0.01)
            .map(|(s, _)| *s)
    }

    /// The amplitude above which the prediction leaves no more than `share` of any carrying
    /// window's weight (harmonic: the window's amplitude). m.
    pub fn reach_above_m(&self, share: f64) -> f64 {
        let kind = self.stroke;
        self.carrying()
            .map(|s| match kind {
                Stroke::Harmonic => 2f64.sqrt() * s,
                Stroke::Gaussian => crate::rayleigh::reach_above_m(s, share),
            })
            .fold(0.0, f64::max)
    }

    /// The amplitude below which it leaves no more than `share` of any carrying window's
    /// weight. m.
    pub fn reach_below_m(&self, share: f64) -> f64 {
        let kind = self.stroke;
        self.carrying()
            .map(|s| match kind {
                Stroke::Harmonic => 2f64.sqrt() * s,
                Stroke::Gaussian => crate::rayleigh::reach_below_m(s, share),
            })
            .fold(f64::INFINITY, f64::min)
    }
}

impl Prediction for CalibratedHistory {
    fn coefficients(&self) -> &Coefficients {
        &self.coefficients
    }
    fn needed_top_m(&self) -> f64 {
        self.needed_top_m
    }
}

/// The structure and PIDs a calibration describes (its scene must be coupled).
pub fn pid_of(cal: &crate::Calibration) -> Result<Pid, Error> {
    let (Some(structure), Some(ks)) =
        (cal.meta.structure, cal.meta.device.series_stiffness_n_per_m)
    else {
        return Err(Error::Uncoupled {
            scene: cal.meta.scene.clone(),
            file: cal.meta.scene_file.clone(),
        });
    };
    Ok(Pid {
        structure,
        count: cal.meta.device.count,
        inertance_kg: cal.meta.device.inertance_kg,
        series_stiffness_n_per_m: ks,
    })
}

/// How the stroke of a time history is taken to be distributed when its RMS sets the
/// coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stroke {
    /// A sinusoid (harmonic ground motion): the harmonic coefficients at X = √2 σ.
    Harmonic,
    /// Gaussian (random ground motion): the Rayleigh-averaged coefficients at σ
    /// ([`gaussian_equivalent`]).
    Gaussian,
}

/// The time history of the linear SDOF-PID with fixed particle coefficients: what the
/// calibrated history is at its converged coefficients, and what the sensitivity columns of
/// the check are at c_eq scaled.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelHistory {
    /// u. m.
    pub u_m: Vec<f64>,
    /// u̇. m/s.
    pub v_m_per_s: Vec<f64>,
    /// Stroke x_d of one PID. m.
    pub xd_m: Vec<f64>,
    /// ẋ_d. m/s.
    pub vd_m_per_s: Vec<f64>,
    /// Total damper force. N.
    pub force_n: Vec<f64>,
}

impl ModelHistory {
    /// The energy the particles' damping takes out over the record, n c_eq ∫ ẋ_d² dt (the
    /// equivalent damper's power c ẋ_d², summed over the PIDs; the rectangle rule on the
    /// samples, as the DEM's audit books each step): what the DEM's contact dissipation over
    /// the same record must match if c_eq is right. J.
    pub fn particle_dissipation_j(&self, count: u32, c_eq_n_s_per_m: f64, dt_s: f64) -> f64 {
        damper_dissipation_j(count, c_eq_n_s_per_m, &self.vd_m_per_s, dt_s)
    }

    /// The energy the structure's own damping takes out over the record, c ∫ u̇² dt (the
    /// rectangle rule, as [`ModelHistory::particle_dissipation_j`]). J.
    pub fn structure_dissipation_j(&self, structure: &Structure, dt_s: f64) -> f64 {
        damper_dissipation_j(1, structure.damping_n_s_per_m(), &self.v_m_per_s, dt_s)
    }
}

/// n c ∫ ẋ_d² dt of a viscous damper c on each of `count` PIDs over the samples `vd` (the
/// rectangle rule, as the DEM's audit books each step). J.
fn damper_dissipation_j(count: u32, c_n_s_per_m: f64, vd: &[f64], dt_s: f64) -> f64 {
    f64::from(count) * c_n_s_per_m.max(0.0) * vd.iter().map(|v| v * v).sum::<f64>() * dt_s
}

/// [`ModelHistory`] of `pid` with the particle coefficients `c` under `ag` (m/s², every `dt_s`).
pub fn model_history(
    pid: &Pid,
    c: &Coefficients,
    dt_s: f64,
    ag: &[f64],
) -> Result<ModelHistory, Error> {
    let h = LinearModel::new(&pid.structure, &Control::Pid(pid.device(c)))?.simulate(dt_s, ag)?;
    let col = |o: Output| h.output(o).map(<[f64]>::to_vec);
    Ok(ModelHistory {
        u_m: col(Output::U)?,
        v_m_per_s: col(Output::V)?,
        xd_m: col(Output::Xd)?,
        vd_m_per_s: col(Output::Vd)?,
        force_n: col(Output::ForceTotal)?,
    })
}

/// A time history of the calibrated linear model under any ground record: the coefficients are
/// those of the stroke's RMS over the record ([`Stroke`]: the describing function for a
/// sinusoid, the Gaussian equivalent for a random stroke), iterated until they reproduce the
/// RMS they came from (time-domain equivalent linearisation).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedHistory {
    /// The history at the converged coefficients.
    pub history: ModelHistory,
    /// The coefficients used: the pieces' own, weighted by each piece's ∫ ẋ_d² dt (the share
    /// of the particles' dissipation it carries), with the weight shares below and above the
    /// grid weighted alike.
    pub coefficients: Coefficients,
    /// The record's pieces and each one's coefficients.
    pub pieces: Pieces,
    /// The particles' dissipation over the record, n Σ_pieces c_eq ∫ ẋ_d² dt. J.
    pub dissipation_j: f64,
    /// σ of x_d over the record. m.
    pub sigma_xd_m: f64,
    /// The largest amplitude a grid needs for this prediction (harmonic: the stroke amplitude
    /// √2 σ; random: [`rayleigh_top_m`]; the furthest of the windows that carry 1 % of the
    /// dissipation). m.
    pub needed_top_m: f64,
    /// Each window's stroke RMS. m.
    pub window_sigma_m: Vec<f64>,
    /// Each window's share of ∫ ẋ_d² dt.
    pub window_weight: Vec<f64>,
    /// How the stroke was taken to be distributed.
    pub stroke: Stroke,
    /// Iterations.
    pub iterations: usize,
}

/// The record is linearised in windows of this many periods of the structure: long enough
/// for a window's RMS to be an RMS (four cycles), short enough to follow a record's strong
/// phase (docs/calibration.md §2, "Any record").
pub const WINDOW_PERIODS: f64 = 4.0;

/// A record in pieces (windows of samples), each with its own coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct Pieces {
    /// The first sample of each piece, then the record's length.
    pub bounds: Vec<usize>,
    /// Each piece's coefficients.
    pub coefficients: Vec<Coefficients>,
}

impl Pieces {
    /// Windows of `per` samples over `len`, the last one merged into the one before when
    /// shorter than half a window; one piece when the record is shorter than two windows.
    pub fn windows(len: usize, per: usize) -> Vec<usize> {
        let per = per.max(2);
        if len < 2 * per {
            return vec![0, len];
        }
        let mut b: Vec<usize> = (0..len).step_by(per).collect();
        if len - b[b.len() - 1] < per / 2 {
            b.pop();
        }
        b.push(len);
        b
    }

    /// The same pieces with every c_eq replaced by `c_eq(piece's coefficients)` (the check's
    /// sensitivity columns and interval), never below zero.
    pub fn with_c(&self, c_eq: &dyn Fn(&Coefficients) -> f64) -> Self {
        Self {
            bounds: self.bounds.clone(),
            coefficients: self
                .coefficients
                .iter()
                .map(|c| Coefficients {
                    c_eq_n_s_per_m: c_eq(c).max(0.0),
                    ..*c
                })
                .collect(),
        }
    }
}

/// The linear SDOF-PID run over `ag` piece by piece, each piece with its own coefficients, the
/// state carried across (exact: a piece ends on the sample the next starts from).
pub fn piecewise_history(
    pid: &Pid,
    pieces: &Pieces,
    dt_s: f64,
    ag: &[f64],
) -> Result<ModelHistory, Error> {
    let n = ag.len();
    let mut out = ModelHistory {
        u_m: Vec::with_capacity(n),
        v_m_per_s: Vec::with_capacity(n),
        xd_m: Vec::with_capacity(n),
        vd_m_per_s: Vec::with_capacity(n),
        force_n: Vec::with_capacity(n),
    };
    let mut x = nalgebra::DVector::<f64>::zeros(4);
    for (w, c) in pieces.coefficients.iter().enumerate() {
        let (a, b) = (pieces.bounds[w], pieces.bounds[w + 1]);
        let end = if b < n { b } else { n - 1 };
        let m = LinearModel::new(&pid.structure, &Control::Pid(pid.device(c)))?;
        let (h, xe) = m.simulate_from(dt_s, &ag[a..=end], &x)?;
        let take = b - a;
        out.u_m.extend_from_slice(&h.output(Output::U)?[..take]);
        out.v_m_per_s
            .extend_from_slice(&h.output(Output::V)?[..take]);
        out.xd_m.extend_from_slice(&h.output(Output::Xd)?[..take]);
        out.vd_m_per_s
            .extend_from_slice(&h.output(Output::Vd)?[..take]);
        out.force_n
            .extend_from_slice(&h.output(Output::ForceTotal)?[..take]);
        x = xe;
    }
    Ok(out)
}

/// n Σ_pieces c_eq ∫ ẋ_d² dt of `history` run with `pieces` (each piece's c_eq on its own
/// samples). J.
pub fn piecewise_dissipation_j(
    count: u32,
    pieces: &Pieces,
    history: &ModelHistory,
    dt_s: f64,
) -> f64 {
    pieces
        .coefficients
        .iter()
        .enumerate()
        .map(|(w, c)| {
            let v = &history.vd_m_per_s[pieces.bounds[w]..pieces.bounds[w + 1]];
            damper_dissipation_j(count, c.c_eq_n_s_per_m, v, dt_s)
        })
        .sum()
}

/// [`CalibratedHistory`] of `pid` under the samples `ag` (m/s², every `dt_s`): the record in
/// windows of [`WINDOW_PERIODS`] periods of the structure, each window's coefficients those of
/// its own stroke RMS and mean frequency (the describing function at √2 σ for a sinusoid, the
/// Gaussian equivalent for a random stroke), iterated until every window reproduces the RMS its
/// coefficients came from. A record shorter than two windows is one window: the whole-record
/// linearisation. Why windows: with one σ over a non-stationary record a friction-like
/// force's dissipation is over-stated by √(2/π) σ_ẋ / mean|ẋ_d| (up to 1.6 on the FEMA records
/// of docs/results/sec33-held).
pub fn calibrated_history(
    pid: &Pid,
    particles: &dyn Particles,
    stroke_kind: Stroke,
    dt_s: f64,
    ag: &[f64],
) -> Result<CalibratedHistory, Error> {
    let period = 2.0 * PI / pid.structure.omega_rad_per_s();
    windowed_history(
        pid,
        particles,
        stroke_kind,
        WINDOW_PERIODS * period,
        dt_s,
        ag,
    )
}

/// [`calibrated_history`] with windows of `window_s` (a window as long as the record: one σ
/// over the whole record).
pub fn windowed_history(
    pid: &Pid,
    particles: &dyn Particles,
    stroke_kind: Stroke,
    window_s: f64,
    dt_s: f64,
    ag: &[f64],
) -> Result<CalibratedHistory, Error> {
    let bounds = Pieces::windows(ag.len(), (window_s / dt_s).round() as usize);
    let nw = bounds.len() - 1;
    let equivalent = |s: f64, f: f64| {
        if !(s > 0.0 && f.is_finite()) {
            return Coefficients::none();
        }
        match stroke_kind {
            Stroke::Harmonic => particles.at(2f64.sqrt() * s, f),
            Stroke::Gaussian => gaussian_equivalent(particles, s, f),
        }
    };
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    // Each window's (σ_x, σ_ẋ) of a history.
    let stats = |h: &ModelHistory| -> Vec<(f64, f64)> {
        (0..nw)
            .map(|w| {
                let r = bounds[w]..bounds[w + 1];
                (rms(&h.xd_m[r.clone()]), rms(&h.vd_m_per_s[r]))
            })
            .collect()
    };
    let pieces_of = |sig: &[(f64, f64)]| Pieces {
        bounds: bounds.clone(),
        coefficients: sig
            .iter()
            .map(|&(sx, sv)| equivalent(sx, sv / (2.0 * PI * sx)))
            .collect(),
    };
    let bare = Pieces {
        bounds: bounds.clone(),
        coefficients: vec![Coefficients::none(); nw],
    };
    let start = stats(&piecewise_history(pid, &bare, dt_s, ag)?);
    let (sig, iterations) = fixed_point_pairs(
        "time-domain equivalent linearisation",
        "window",
        start,
        &mut |sig| Ok(stats(&piecewise_history(pid, &pieces_of(sig), dt_s, ag)?)),
    )?;
    let pieces = pieces_of(&sig);
    let history = piecewise_history(pid, &pieces, dt_s, ag)?;
    // Each window weighted by its share of ∫ ẋ_d² dt, the particles' dissipation it carries.
    let weights: Vec<f64> = (0..nw)
        .map(|w| {
            history.vd_m_per_s[bounds[w]..bounds[w + 1]]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
        })
        .collect();
    let total = weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let mean = |g: &dyn Fn(&Coefficients) -> f64| {
        pieces
            .coefficients
            .iter()
            .zip(&weights)
            .map(|(c, w)| {
                let v = g(c);
                if v.is_finite() { v * w } else { 0.0 }
            })
            .sum::<f64>()
            / total
    };
    let above = mean(&|c| c.weight_above_grid);
    let coefficients = Coefficients {
        m_eq_kg: mean(&|c| c.m_eq_kg),
        c_eq_n_s_per_m: mean(&|c| c.c_eq_n_s_per_m),
        k_eq_n_per_m: mean(&|c| c.k_eq_n_per_m),
        c_eq_ci95_n_s_per_m: mean(&|c| c.c_eq_ci95_n_s_per_m),
        m_eq_ci95_kg: mean(&|c| c.m_eq_ci95_kg),
        clamped: above > crate::calibration::ABOVE_GRID_LIMIT
            || pieces
                .coefficients
                .iter()
                .zip(&weights)
                .any(|(c, w)| c.clamped && c.weight_above_grid == 0.0 && *w > 0.01 * total),
        weight_below_grid: mean(&|c| c.weight_below_grid),
        weight_above_grid: above,
    };
    let dissipation_j = piecewise_dissipation_j(pid.count, &pieces, &history, dt_s);
    let mut h = CalibratedHistory {
        sigma_xd_m: rms(&history.xd_m),
        history,
        coefficients,
        pieces,
        dissipation_j,
        needed_top_m: 0.0,
        window_sigma_m: sig.iter().map(|s| s.0).collect(),
        window_weight: weights.iter().map(|w| w / total).collect(),
        stroke: stroke_kind,
        iterations,
    };
    // The reach the grid needs: the furthest any window carrying 1 % of the dissipation asks.
    h.needed_top_m = h.reach_above_m(crate::calibration::ABOVE_GRID_LIMIT);
    Ok(h)
}
