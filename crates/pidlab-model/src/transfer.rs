//! Transfer functions of the SDOF, SDOF-PID and SDOF-TMD as complex functions of s = iαω
//! (docs/model.md §2, §5, §9). Displacements are per unit ground acceleration; forces are per unit
//! m·a_g (dimensionless).

use crate::{PidParams, TmdParams};
use nalgebra::Complex;

/// Complex frequency s = iαω.
pub fn s_of(alpha: f64, omega: f64) -> Complex<f64> {
    Complex::new(0.0, alpha * omega)
}

/// M(s) of Eq. 12 (no collision): μs⁴ + 2ξ1μωs³ + (δ1+μ+δ1μ)ω²s² + 2δ1ξ1ω³s + δ1ω⁴.
fn m_no_collision(p: &PidParams, s: Complex<f64>, w: f64) -> Complex<f64> {
    let (mu, x1, d1) = (p.mu, p.xi1, p.delta1);
    let s2 = s * s;
    mu * s2 * s2
        + 2.0 * x1 * mu * w * s2 * s
        + (d1 + mu + d1 * mu) * w * w * s2
        + 2.0 * d1 * x1 * w.powi(3) * s
        + d1 * w.powi(4)
}

/// H_U1 = U/A_g without collision, first term of Eq. 12: −(μs² + δ1ω²)/M(s). ξ2 and δ2 of `p`
/// are ignored.
pub fn h_u1(p: &PidParams, s: Complex<f64>, omega: f64) -> Complex<f64> {
    -(p.mu * s * s + p.delta1 * omega * omega) / m_no_collision(p, s, omega)
}

/// H_U2: response to the rolling-friction step per unit g, second term of Eq. 12 with the sign
/// of the friction torque positive: −μ3 δ1 ω²/(s M(s)), μ3 = m_i0/m (docs/model.md Decision 8).
pub fn h_u2(p: &PidParams, mu3: f64, s: Complex<f64>, omega: f64) -> Complex<f64> {
    -(mu3 * p.delta1 * omega * omega) / (s * m_no_collision(p, s, omega))
}

/// D(s) of Eqs. 31–34.
pub fn d_collision(p: &PidParams, s: Complex<f64>, w: f64) -> Complex<f64> {
    let PidParams {
        mu,
        xi1: x1,
        xi2: x2,
        delta1: d1,
        delta2: d2,
    } = *p;
    let s2 = s * s;
    mu * s2 * s2
        + 2.0 * (x1 * mu + x2) * w * s2 * s
        + (d1 + d2 + mu + d1 * mu + 4.0 * x1 * x2) * w * w * s2
        + 2.0 * ((d1 + d2) * x1 + x2 + x2 * d1) * w.powi(3) * s
        + (d1 + d2 + d1 * d2) * w.powi(4)
}

/// H_U = U/A_g with collision (Eqs. 31, 33): −(μs² + 2ξ2ωs + (δ1+δ2)ω²)/D(s).
pub fn h_u(p: &PidParams, s: Complex<f64>, omega: f64) -> Complex<f64> {
    -(p.mu * s * s + 2.0 * p.xi2 * omega * s + (p.delta1 + p.delta2) * omega * omega)
        / d_collision(p, s, omega)
}

/// H_Xd = X_d/A_g (Eqs. 32, 34): −δ1ω²/D(s).
pub fn h_xd(p: &PidParams, s: Complex<f64>, omega: f64) -> Complex<f64> {
    -(p.delta1 * omega * omega) / d_collision(p, s, omega)
}

/// H_Fd = F_d/(m A_g) (Eq. 35): δ1ω²(H_U − H_Xd).
pub fn h_fd(p: &PidParams, s: Complex<f64>, omega: f64) -> Complex<f64> {
    p.delta1 * omega * omega * (h_u(p, s, omega) - h_xd(p, s, omega))
}

/// Uncontrolled SDOF: H_U0 = −1/(s² + 2ξ1ωs + ω²).
pub fn h_u0(xi1: f64, s: Complex<f64>, omega: f64) -> Complex<f64> {
    -1.0 / (s * s + 2.0 * xi1 * omega * s + omega * omega)
}

/// Reference damper force of the uncontrolled SDOF, F_d0 = c u̇0 per unit m·a_g
/// (docs/model.md Decision 2): 2ξ1ω s H_U0.
pub fn h_fd0(xi1: f64, s: Complex<f64>, omega: f64) -> Complex<f64> {
    2.0 * xi1 * omega * s * h_u0(xi1, s, omega)
}

/// SDOF-TMD (docs/model.md §7): (U/A_g, F_d/(m A_g)), with a_g on the main mass only and
/// F_d = c_t(ż − u̇) + k_t(z − u) the force the TMD puts on the structure.
pub fn tmd(p: &TmdParams, s: Complex<f64>, w: f64) -> (Complex<f64>, Complex<f64>) {
    let link = 2.0 * p.xi2 * w * s + p.delta1 * w * w; // per unit m
    let a11 = s * s + 2.0 * p.xi1 * w * s + w * w + link;
    let a22 = p.mu * s * s + link;
    // [a11 −link; −link a22] [U; Z] = [−A_g; 0]
    let det = a11 * a22 - link * link;
    let u = -a22 / det;
    let z = -link / det;
    (u, link * (z - u))
}

/// Printed closed form of |H_U(iαω)|² (Eq. 37), at ω = 1.
pub fn h_u_sq_closed(p: &PidParams, alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    let num = (p.mu * a2 - p.delta1 - p.delta2).powi(2) + 4.0 * p.xi2 * p.xi2 * a2;
    num / d_alpha(p, alpha)
}

/// Printed closed form of |H_Fd(iαω)|² (Eq. 38).
pub fn h_fd_sq_closed(p: &PidParams, alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    let num = p.delta1.powi(2) * ((p.mu * a2 - p.delta2).powi(2) + 4.0 * p.xi2 * p.xi2 * a2);
    num / d_alpha(p, alpha)
}

/// D(α) of Eqs. 37–38: |D(iα)|² at ω = 1.
fn d_alpha(p: &PidParams, alpha: f64) -> f64 {
    let PidParams {
        mu,
        xi1: x1,
        xi2: x2,
        delta1: d1,
        delta2: d2,
    } = *p;
    let a2 = alpha * alpha;
    let re = mu * a2 * a2 - (d1 + d2 + mu + d1 * mu + 4.0 * x1 * x2) * a2 + (d1 + d2 + d1 * d2);
    let im = (d1 * x1 + d2 * x1 + x2 + d1 * x2) * alpha - (x1 * mu + x2) * a2 * alpha;
    re * re + 4.0 * im * im
}

/// Printed |H_U1| of Eq. 13 (no collision), at structure frequency ω.
pub fn h_u1_abs_closed(p: &PidParams, alpha: f64, omega: f64) -> f64 {
    let (mu, x1, d1) = (p.mu, p.xi1, p.delta1);
    let a2 = alpha * alpha;
    let re = mu * a2 * a2 - (d1 + mu + d1 * mu) * a2 + d1;
    let im = x1 * d1 * alpha - x1 * mu * a2 * alpha;
    (mu * a2 - d1).abs() / (omega * omega * (re * re + 4.0 * im * im).sqrt())
}

/// Printed |H_U2| of Eq. 13, per unit g and μ3.
pub fn h_u2_abs_closed(p: &PidParams, mu3: f64, alpha: f64, omega: f64) -> f64 {
    let (mu, x1, d1) = (p.mu, p.xi1, p.delta1);
    let a2 = alpha * alpha;
    let re = mu * a2 * a2 * alpha - (d1 + mu + d1 * mu) * a2 * alpha + d1 * alpha;
    let im = x1 * mu * a2 * a2 - x1 * d1 * a2;
    mu3 * d1 / (omega.powi(3) * (re * re + 4.0 * im * im).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> PidParams {
        PidParams {
            mu: 0.05,
            xi1: 0.02,
            xi2: 0.01,
            delta1: 0.06,
            delta2: 0.01,
        }
    }

    #[test]
    fn printed_closed_forms_match_complex_transfer_functions() {
        for &a in &[0.1, 0.7, 0.95, 1.0, 1.03, 2.0, 10.0] {
            let s = s_of(a, 1.0);
            let hu = h_u(&p(), s, 1.0).norm_sqr();
            let hf = h_fd(&p(), s, 1.0).norm_sqr();
            assert!(
                (h_u_sq_closed(&p(), a) / hu - 1.0).abs() < 1e-12,
                "alpha {a}"
            );
            assert!(
                (h_fd_sq_closed(&p(), a) / hf - 1.0).abs() < 1e-12,
                "alpha {a}"
            );
            let w = 3.0;
            let s = s_of(a, w);
            let h1 = h_u1(&p(), s, w).norm();
            assert!((h_u1_abs_closed(&p(), a, w) / h1 - 1.0).abs() < 1e-12);
            let h2 = h_u2(&p(), 1e-3, s, w).norm();
            assert!((h_u2_abs_closed(&p(), 1e-3, a, w) / h2 - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn no_collision_limit_of_general_transfer_function() {
        // H_U1 (Eq. 12) is H_U (Eq. 31) at ξ2 = δ2 = 0.
        let q = PidParams {
            xi2: 0.0,
            delta2: 0.0,
            ..p()
        };
        for &a in &[0.2, 0.9, 1.0, 1.1, 5.0] {
            let s = s_of(a, 2.0);
            let d = h_u(&q, s, 2.0) - h_u1(&q, s, 2.0);
            assert!(d.norm() < 1e-14 * h_u1(&q, s, 2.0).norm());
        }
    }
}

/// Transfer-function moduli over a log-spaced α grid, as `pidlab model transfer` tabulates
/// them (ω = 1: displacements are |H|·ω², forces per unit m·a_g).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sweep {
    /// Frequency ratios α = ω0/ω.
    pub alpha: Vec<f64>,
    /// |H_U|·ω² (controlled).
    pub h_u: Vec<f64>,
    /// |H_Fd| (controlled, per unit m a_g).
    pub h_fd: Vec<f64>,
    /// |H_U0|·ω² (uncontrolled, same ξ1).
    pub h_u0: Vec<f64>,
    /// |H_Fd0| = |2ξ1 s H_U0|.
    pub h_fd0: Vec<f64>,
    /// |H_U1|·ω², the PID without collision (Eq. 13); absent for the TMD.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_u1: Option<Vec<f64>>,
}

impl Sweep {
    /// The curves as CSV: `alpha,h_u,h_fd,h_u0,h_fd0` and, for the PID, `h_u1`.
    pub fn to_csv(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::from("alpha,h_u,h_fd,h_u0,h_fd0");
        out.push_str(if self.h_u1.is_some() { ",h_u1\n" } else { "\n" });
        for i in 0..self.alpha.len() {
            let _ = write!(
                out,
                "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
                self.alpha[i], self.h_u[i], self.h_fd[i], self.h_u0[i], self.h_fd0[i]
            );
            if let Some(h1) = &self.h_u1 {
                let _ = write!(out, ",{:.9e}", h1[i]);
            }
            out.push('\n');
        }
        out
    }

    /// |H_U| controlled, uncontrolled and (PID) without collision, on log axes, as SVG.
    pub fn figure(&self, path: &std::path::Path) -> Result<(), pidlab_plot::Error> {
        let series = |label: &str, y: &[f64]| pidlab_plot::Series {
            label: label.to_string(),
            points: self.alpha.iter().copied().zip(y.iter().copied()).collect(),
        };
        let mut curves = vec![
            series("|H_U| controlled", &self.h_u),
            series("|H_U0| uncontrolled", &self.h_u0),
        ];
        if let Some(h1) = &self.h_u1 {
            curves.push(series("|H_U1| no collision", h1));
        }
        pidlab_plot::lines(
            path,
            &pidlab_plot::Axes {
                title: "Displacement transfer function".into(),
                x_label: "alpha = w0/w".into(),
                y_label: "|H_U| w^2".into(),
                log_x: true,
                log_y: true,
            },
            &curves,
        )
    }
}

/// The system a [`sweep`] tabulates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum System {
    /// SDOF-PID (Eqs. 31–35, and Eq. 13 without collision).
    Pid(PidParams),
    /// SDOF-TMD (docs/model.md §7).
    Tmd(TmdParams),
}

/// `points` log-spaced frequency ratios from `alpha_min` to `alpha_max` (both included).
pub fn log_spaced(alpha_min: f64, alpha_max: f64, points: usize) -> crate::Result<Vec<f64>> {
    crate::check::positive("alpha_min", alpha_min)?;
    if !(alpha_max.is_finite() && alpha_max > alpha_min) {
        return Err(crate::Error::OutOfRange {
            name: "alpha_max",
            value: alpha_max,
            allowed: format!("> alpha_min = {alpha_min}"),
        });
    }
    if !(2..=100_000).contains(&points) {
        return Err(crate::Error::OutOfRange {
            name: "points",
            value: points as f64,
            allowed: "2..=100000".into(),
        });
    }
    Ok((0..points)
        .map(|i| alpha_min * (alpha_max / alpha_min).powf(i as f64 / (points - 1) as f64))
        .collect())
}

/// Tabulates the transfer functions of `system` at the ratios `alpha` (parameters validated).
pub fn sweep(system: &System, alpha: &[f64]) -> crate::Result<Sweep> {
    let s = |al: f64| s_of(al, 1.0);
    let xi1 = match system {
        System::Pid(p) => {
            p.validate()?;
            p.xi1
        }
        System::Tmd(p) => {
            p.validate()?;
            p.xi1
        }
    };
    let (h_u, h_fd, h_u1) = match system {
        System::Pid(p) => (
            alpha.iter().map(|&al| h_u(p, s(al), 1.0).norm()).collect(),
            alpha.iter().map(|&al| h_fd(p, s(al), 1.0).norm()).collect(),
            Some(alpha.iter().map(|&al| h_u1(p, s(al), 1.0).norm()).collect()),
        ),
        System::Tmd(p) => {
            let v: Vec<_> = alpha.iter().map(|&al| tmd(p, s(al), 1.0)).collect();
            (
                v.iter().map(|x| x.0.norm()).collect(),
                v.iter().map(|x| x.1.norm()).collect(),
                None,
            )
        }
    };
    Ok(Sweep {
        alpha: alpha.to_vec(),
        h_u,
        h_fd,
        h_u0: alpha
            .iter()
            .map(|&al| h_u0(xi1, s(al), 1.0).norm())
            .collect(),
        h_fd0: alpha
            .iter()
            .map(|&al| h_fd0(xi1, s(al), 1.0).norm())
            .collect(),
        h_u1,
    })
}
