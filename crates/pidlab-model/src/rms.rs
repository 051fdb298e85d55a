//! Stationary RMS responses and the ratios γ_U, γ_Fd (Eqs. 36, 39, 40; docs/model.md §6).
//!
//! σ_Y² = ∫₀^∞ |H_Y(iα)|² S(α) dα at ω = 1 and S0 = 1 (the ratios do not depend on ω or S0).
//! Two independent evaluations:
//! - [`Method::Lyapunov`]: A Σ + Σ Aᵀ + π B Bᵀ = 0 for the state-space model (Kanai–Tajimi as an
//!   augmented filter state), σ² = cᵀ Σ c. Exact to round-off.
//! - [`Method::Quadrature`]: adaptive Gauss–Kronrod of the printed closed forms (Eqs. 37–38)
//!   over α ∈ [0, ∞), split at the damped natural frequencies, tail mapped by α = a/t.

use crate::linalg::{is_hurwitz, lyapunov};
use crate::quadrature::{GaussKronrod, integrate_adaptive};
use crate::transfer;
use crate::{Error, PidParams, Result, Spectrum, TmdParams, check};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How σ is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Continuous Lyapunov equation of the state-space model (exact; the default).
    #[default]
    Lyapunov,
    /// Adaptive quadrature of the closed-form |H|² (the independent cross-check).
    Quadrature,
}

/// RMS responses of a controlled SDOF and of its uncontrolled reference (same ξ1), for S0 = 1
/// and ω = 1, and their ratios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RmsResponse {
    /// γ_U = σ_U/σ_U0 (Eq. 39).
    pub gamma_u: f64,
    /// γ_Fd = σ_Fd/σ_Fd0 (Eq. 40), with F_d0 = c·u̇0 (docs/model.md Decision 2).
    pub gamma_fd: f64,
    /// σ_U of the controlled structure.
    pub sigma_u: f64,
    /// σ of the damper force per unit mass, F_d/m.
    pub sigma_fd: f64,
    /// σ_U0 of the uncontrolled structure.
    pub sigma_u0: f64,
    /// σ of the inherent damping force per unit mass of the uncontrolled structure, c·u̇0/m.
    pub sigma_fd0: f64,
}

/// The linear systems of the stationary analysis, non-dimensional with ω = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum System {
    /// Uncontrolled SDOF with damping ratio ξ1.
    Sdof {
        /// ξ1.
        xi1: f64,
    },
    /// SDOF-PID with collision (Eq. 30).
    Pid(PidParams),
    /// SDOF-TMD (docs/model.md §7).
    Tmd(TmdParams),
}

impl System {
    fn name(&self) -> &'static str {
        match self {
            Self::Sdof { .. } => "uncontrolled SDOF",
            Self::Pid(_) => "SDOF-PID",
            Self::Tmd(_) => "SDOF-TMD",
        }
    }

    fn validate(&self) -> Result<()> {
        match self {
            Self::Sdof { xi1 } => check::open_closed("xi1", *xi1, 0.0, 100.0).map(|_| ()),
            Self::Pid(p) => p.validate(),
            Self::Tmd(p) => p.validate(),
        }
    }

    /// (A, B, c_u, c_fd) at ω = 1 for input a_g.
    fn state_space(&self) -> (DMatrix<f64>, DVector<f64>, DVector<f64>, DVector<f64>) {
        match *self {
            Self::Sdof { xi1 } => (
                DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, -2.0 * xi1]),
                DVector::from_row_slice(&[0.0, -1.0]),
                DVector::from_row_slice(&[1.0, 0.0]),
                DVector::from_row_slice(&[0.0, 2.0 * xi1]),
            ),
            Self::Pid(p) => {
                let (mu, x1, x2, d1, d2) = (p.mu, p.xi1, p.xi2, p.delta1, p.delta2);
                #[rustfmt::skip]
                let a = DMatrix::from_row_slice(4, 4, &[
                    0.0, 1.0, 0.0, 0.0,
                    -1.0 - d1, -2.0 * x1, d1, 0.0,
                    0.0, 0.0, 0.0, 1.0,
                    d1 / mu, 0.0, -(d1 + d2) / mu, -2.0 * x2 / mu,
                ]);
                (
                    a,
                    DVector::from_row_slice(&[0.0, -1.0, 0.0, 0.0]),
                    DVector::from_row_slice(&[1.0, 0.0, 0.0, 0.0]),
                    DVector::from_row_slice(&[d1, 0.0, -d1, 0.0]),
                )
            }
            Self::Tmd(p) => {
                let (mu, x1, x2, d1) = (p.mu, p.xi1, p.xi2, p.delta1);
                #[rustfmt::skip]
                let a = DMatrix::from_row_slice(4, 4, &[
                    0.0, 1.0, 0.0, 0.0,
                    -1.0 - d1, -2.0 * (x1 + x2), d1, 2.0 * x2,
                    0.0, 0.0, 0.0, 1.0,
                    d1 / mu, 2.0 * x2 / mu, -d1 / mu, -2.0 * x2 / mu,
                ]);
                (
                    a,
                    DVector::from_row_slice(&[0.0, -1.0, 0.0, 0.0]),
                    DVector::from_row_slice(&[1.0, 0.0, 0.0, 0.0]),
                    DVector::from_row_slice(&[-d1, -2.0 * x2, d1, 2.0 * x2]),
                )
            }
        }
    }

    /// |H_U(iα)|² and |H_Fd(iα)|² from the closed forms.
    fn h_sq(&self, alpha: f64) -> (f64, f64) {
        match self {
            Self::Sdof { xi1 } => {
                let s = transfer::s_of(alpha, 1.0);
                (
                    transfer::h_u0(*xi1, s, 1.0).norm_sqr(),
                    transfer::h_fd0(*xi1, s, 1.0).norm_sqr(),
                )
            }
            Self::Pid(p) => (
                transfer::h_u_sq_closed(p, alpha),
                transfer::h_fd_sq_closed(p, alpha),
            ),
            Self::Tmd(p) => {
                let (u, f) = transfer::tmd(p, transfer::s_of(alpha, 1.0), 1.0);
                (u.norm_sqr(), f.norm_sqr())
            }
        }
    }
}

/// State-space model driven by unit white noise w, with the Kanai–Tajimi filter appended when
/// the spectrum asks for it (docs/model.md §6 (b)).
fn augmented(sys: &System, spectrum: &Spectrum) -> (DMatrix<f64>, DVector<f64>, [DVector<f64>; 2]) {
    let (a, b, cu, cf) = sys.state_space();
    match *spectrum {
        Spectrum::WhiteNoise => (a, b, [cu, cf]),
        Spectrum::KanaiTajimi {
            ground_damping: xg,
            frequency_ratio: wg,
        } => {
            let n = a.nrows();
            let (aa, bb) = crate::spectrum::kanai_tajimi_augmented(&a, &b, wg, xg);
            let pad = |c: DVector<f64>| c.resize_vertically(n + 2, 0.0);
            (aa, bb, [pad(cu), pad(cf)])
        }
    }
}

/// (σ_U, σ_Fd) of one system under one spectrum.
pub fn sigmas(sys: &System, spectrum: &Spectrum, method: Method) -> Result<(f64, f64)> {
    sys.validate()?;
    spectrum.validate()?;
    let (a, b, [cu, cf]) = augmented(sys, spectrum);
    is_hurwitz(&a).map_err(|detail| Error::Unstable {
        system: sys.name(),
        detail,
    })?;
    let (vu, vf) = match method {
        Method::Lyapunov => {
            // Exact closed forms for the white-noise SDOF: ∫₀^∞ |H_U0|² dα = π/(4ξ1),
            // ∫₀^∞ |H_Fd0|² dα = 4ξ1² π/(4ξ1) = π ξ1.
            if let (System::Sdof { xi1 }, Spectrum::WhiteNoise) = (sys, spectrum) {
                (PI / (4.0 * xi1), PI * xi1)
            } else {
                let q = &b * b.transpose() * PI;
                let s = lyapunov(&a, &q)?;
                (
                    (cu.transpose() * &s * &cu)[0],
                    (cf.transpose() * &s * &cf)[0],
                )
            }
        }
        Method::Quadrature => quadrature_sigmas(sys, spectrum, &a)?,
    };
    if !(vu.is_finite() && vf.is_finite() && vu > 0.0 && vf >= 0.0) {
        return Err(Error::Numerical(format!(
            "{} variances not positive and finite ({vu}, {vf})",
            sys.name()
        )));
    }
    Ok((vu.sqrt(), vf.sqrt()))
}

fn quadrature_sigmas(sys: &System, spectrum: &Spectrum, a: &DMatrix<f64>) -> Result<(f64, f64)> {
    // Breakpoints around every resonance: the damped frequency and a few half-widths either side.
    let eig = a.complex_eigenvalues();
    let mut breaks = Vec::new();
    let mut top = 1.0_f64;
    for l in eig.iter() {
        let (wd, hw) = (l.im.abs(), l.re.abs());
        top = top.max(l.norm());
        for k in [0.0, 1.0, 3.0, 10.0, 30.0] {
            breaks.push(wd - k * hw);
            breaks.push(wd + k * hw);
        }
    }
    let amax = 10.0 * top;
    let opts = GaussKronrod {
        rel_tol: 1e-12,
        ..Default::default()
    };
    let one = |which: usize| -> Result<f64> {
        let f = |al: f64| {
            let h = sys.h_sq(al);
            (if which == 0 { h.0 } else { h.1 }) * spectrum.density(al)
        };
        let (body, _) = integrate_adaptive(f, 0.0, amax, &breaks, opts)?;
        // ∫_amax^∞ f(α) dα = ∫_0^1 f(amax/t) amax/t² dt.
        let g = |t: f64| {
            if t <= 0.0 {
                0.0
            } else {
                f(amax / t) * amax / (t * t)
            }
        };
        let (tail, _) = integrate_adaptive(g, 0.0, 1.0, &[], opts)?;
        Ok(body + tail)
    };
    Ok((one(0)?, one(1)?))
}

/// γ_U, γ_Fd and the σ of the SDOF-PID against the uncontrolled SDOF with the same ξ1.
pub fn pid_rms(p: &PidParams, spectrum: &Spectrum, method: Method) -> Result<RmsResponse> {
    ratios(&System::Pid(*p), p.xi1, spectrum, method)
}

/// γ_U, γ_Fd and the σ of the SDOF-TMD against the uncontrolled SDOF with the same ξ1.
pub fn tmd_rms(p: &TmdParams, spectrum: &Spectrum, method: Method) -> Result<RmsResponse> {
    ratios(&System::Tmd(*p), p.xi1, spectrum, method)
}

fn ratios(sys: &System, xi1: f64, spectrum: &Spectrum, method: Method) -> Result<RmsResponse> {
    let (sigma_u, sigma_fd) = sigmas(sys, spectrum, method)?;
    let (sigma_u0, sigma_fd0) = sigmas(&System::Sdof { xi1 }, spectrum, method)?;
    Ok(RmsResponse {
        gamma_u: sigma_u / sigma_u0,
        gamma_fd: sigma_fd / sigma_fd0,
        sigma_u,
        sigma_fd,
        sigma_u0,
        sigma_fd0,
    })
}

/// Which σ the performance–cost index ψ (Eq. 47) is built from (docs/model.md Decision 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PsiReading {
    /// Mean-square values, Eq. 36 taken literally (reproduces Table 2; the default).
    #[default]
    MeanSquare,
    /// RMS values.
    Rms,
}

impl PsiReading {
    fn power(self) -> i32 {
        match self {
            Self::MeanSquare => 2,
            Self::Rms => 1,
        }
    }
}

/// σ_U0(ξ1+ξ2)/σ_U0(ξ1): the reference structure with c_d attached directly (Eq. 47).
pub fn direct_damping_ratio(xi1: f64, xi2: f64, spectrum: &Spectrum) -> Result<f64> {
    check::non_negative("xi2", xi2)?;
    match spectrum {
        Spectrum::WhiteNoise => Ok((xi1 / (xi1 + xi2)).sqrt()),
        _ => {
            let (s1, _) = sigmas(&System::Sdof { xi1: xi1 + xi2 }, spectrum, Method::Lyapunov)?;
            let (s0, _) = sigmas(&System::Sdof { xi1 }, spectrum, Method::Lyapunov)?;
            Ok(s1 / s0)
        }
    }
}

/// ψ of Eq. 47 for a design with displacement ratio γ_U and damping ratio ξ2:
/// ψ = (1 − γ_U^p)/(1 − ρ^p), ρ = σ_U0(ξ1+ξ2)/σ_U0(ξ1), p = 2 (mean square) or 1 (RMS).
pub fn psi(
    gamma_u: f64,
    xi1: f64,
    xi2: f64,
    spectrum: &Spectrum,
    reading: PsiReading,
) -> Result<f64> {
    let p = reading.power();
    let rho = direct_damping_ratio(xi1, xi2, spectrum)?;
    let den = 1.0 - rho.powi(p);
    if den <= 0.0 {
        return Err(Error::OutOfRange {
            name: "xi2",
            value: xi2,
            allowed: "> 0 for the index psi (Eq. 47)".into(),
        });
    }
    Ok((1.0 - gamma_u.powi(p)) / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sdof_white_noise_variance_is_pi_over_four_xi() {
        // Reference case "SDOF white-noise variance": ∫₀^∞ dα/((1−α²)² + 4ξ²α²) = π/(4ξ).
        for xi in [0.01, 0.02, 0.05, 0.3] {
            let (a, b, [cu, _]) = augmented(&System::Sdof { xi1: xi }, &Spectrum::WhiteNoise);
            let s = lyapunov(&a, &(&b * b.transpose() * PI)).unwrap();
            let v = (cu.transpose() * &s * &cu)[0];
            assert!((v / (PI / (4.0 * xi)) - 1.0).abs() < 1e-12);
            let (su, sf) = sigmas(
                &System::Sdof { xi1: xi },
                &Spectrum::WhiteNoise,
                Method::Quadrature,
            )
            .unwrap();
            assert!((su * su / (PI / (4.0 * xi)) - 1.0).abs() < 1e-9);
            assert!((sf * sf / (PI * xi) - 1.0).abs() < 1e-9);
        }
    }
}
