//! Design methods of the paper (Section 3.2): the fixed point (M2, Eq. 45), the
//! performance–cost principle (M1, Eqs. 46–47) and the Den Hartog TMD baseline.

use crate::rms::{self, Method, PsiReading};
use crate::{Error, PidParams, Result, Spectrum, TmdParams, check};
use roots::{SimpleConvergency, find_root_brent};
use serde::{Deserialize, Serialize};

/// Lower and upper bounds of μ, ξ2 and δ1 in the performance–cost problem (docs/model.md Decision 11).
pub const BOUNDS: (f64, f64) = (0.01, 1.0);

/// What a design must achieve and under which conditions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DesignTarget {
    /// Required displacement ratio γ_U (Eq. 39), in (0, 1).
    pub target_gamma_u: f64,
    /// Inherent damping ratio of the structure ξ1 (kept in γ_U for every method).
    pub xi1: f64,
    /// Nominal stiffness ratio of the PID δ2 (ignored by the TMD).
    pub delta2: f64,
    /// Ground-motion spectrum.
    pub spectrum: Spectrum,
    /// Lower bound ψ0 of the performance–cost index (Eq. 47); the paper uses 1.5.
    pub psi0: f64,
    /// Mean-square (paper, default) or RMS reading of ψ.
    pub psi_reading: PsiReading,
}

impl DesignTarget {
    /// Defaults of the paper's Table 1: ξ1 = 0.02, δ2 = 0.01, ψ0 = 1.5, mean-square ψ.
    pub fn new(target_gamma_u: f64, spectrum: Spectrum) -> Self {
        Self {
            target_gamma_u,
            xi1: 0.02,
            delta2: 0.01,
            spectrum,
            psi0: 1.5,
            psi_reading: PsiReading::MeanSquare,
        }
    }

    /// Checks every input and names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check::open("target_gamma_u", self.target_gamma_u, 0.0, 1.0)?;
        check::open_closed("xi1", self.xi1, 0.0, 1.0)?;
        check::closed("delta2", self.delta2, 0.0, 1.0)?;
        check::open_closed("psi0", self.psi0, 0.0, 100.0)?;
        self.spectrum.validate()
    }
}

/// Which method produced a design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DesignMethod {
    /// Performance–cost principle (Eqs. 46–47).
    M1,
    /// Fixed-point theory (Eq. 45).
    M2,
    /// Den Hartog TMD.
    #[serde(rename = "TMD")]
    Tmd,
}

impl DesignMethod {
    /// `M1`, `M2`, `TMD`.
    pub fn label(self) -> &'static str {
        match self {
            Self::M1 => "M1",
            Self::M2 => "M2",
            Self::Tmd => "TMD",
        }
    }
}

/// A design and how it performs. For the TMD, `mu`, `xi2`, `delta1` are m_t/m, c_t/(2mω),
/// k_t/k and `delta2` is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Method used.
    pub method: DesignMethod,
    /// Inertance (TMD: mass) ratio μ.
    pub mu: f64,
    /// Nominal damping ratio ξ2.
    pub xi2: f64,
    /// Series (TMD: tuning) stiffness ratio δ1.
    pub delta1: f64,
    /// Nominal stiffness ratio δ2.
    pub delta2: f64,
    /// Achieved displacement ratio γ_U.
    pub gamma_u: f64,
    /// Achieved damping-force ratio γ_Fd (control cost).
    pub gamma_fd: f64,
    /// Performance–cost index ψ (Eq. 47) in the target's reading.
    pub psi: f64,
}

impl Design {
    /// The design as SDOF-PID parameters (Eq. 30) for a structure with damping ratio ξ1, e.g. to
    /// simulate it with [`crate::history::PidDevice::from_ratios`].
    pub fn pid_params(&self, xi1: f64) -> PidParams {
        PidParams {
            mu: self.mu,
            xi1,
            xi2: self.xi2,
            delta1: self.delta1,
            delta2: self.delta2,
        }
    }
}

fn pid(t: &DesignTarget, mu: f64, xi2: f64, delta1: f64) -> PidParams {
    PidParams {
        mu,
        xi1: t.xi1,
        xi2,
        delta1,
        delta2: t.delta2,
    }
}

fn finish(t: &DesignTarget, method: DesignMethod, p: PidParams) -> Result<Design> {
    let r = rms::pid_rms(&p, &t.spectrum, Method::Lyapunov)?;
    Ok(Design {
        method,
        mu: p.mu,
        xi2: p.xi2,
        delta1: p.delta1,
        delta2: p.delta2,
        gamma_u: r.gamma_u,
        gamma_fd: r.gamma_fd,
        psi: rms::psi(r.gamma_u, t.xi1, p.xi2, &t.spectrum, t.psi_reading)?,
    })
}

fn brent(a: f64, b: f64, f: impl FnMut(f64) -> f64, what: &str) -> Result<f64> {
    let mut conv = SimpleConvergency {
        eps: 1e-14,
        max_iter: 200,
    };
    find_root_brent(a, b, f, &mut conv)
        .map_err(|e| Error::Numerical(format!("root of {what}: {e:?}")))
}

/// Finds the smallest x on (lo, hi) where g(x) changes sign from positive to non-positive,
/// scanning `n` log-spaced points then refining by Brent. `None` if g never reaches 0.
fn first_crossing(
    lo: f64,
    hi: f64,
    n: usize,
    mut g: impl FnMut(f64) -> Result<f64>,
    what: &str,
) -> Result<Option<f64>> {
    let xs: Vec<f64> = (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect();
    let mut prev = (xs[0], g(xs[0])?);
    for &x in &xs[1..] {
        let gx = g(x)?;
        if prev.1 > 0.0 && gx <= 0.0 {
            let mut err = None;
            let root = brent(
                prev.0,
                x,
                |y| {
                    g(y).unwrap_or_else(|e| {
                        err = Some(e);
                        f64::NAN
                    })
                },
                what,
            )?;
            if let Some(e) = err {
                return Err(e);
            }
            return Ok(Some(root));
        }
        prev = (x, gx);
    }
    Ok(None)
}

/// Fixed-point design parameters (Eq. 45) for given μ and δ2, valid for δ2 < μ < 1:
/// δ1* = (μ − δ2)/(1 − μ),
/// ξ2*² = 3μ²(μ − δ2)²(1 − δ2) / [4(1 − μ)(2μ + 2μδ2² − 2μδ2 − μ² − δ2²)].
pub fn fixed_point_parameters(mu: f64, delta2: f64) -> Result<(f64, f64)> {
    check::closed("delta2", delta2, 0.0, 1.0)?;
    if !(mu.is_finite() && mu > delta2 && mu < 1.0) {
        return Err(Error::OutOfRange {
            name: "mu",
            value: mu,
            allowed: format!("({delta2}, 1) for the fixed point (delta2 < mu < 1)"),
        });
    }
    let delta1 = (mu - delta2) / (1.0 - mu);
    let den = 4.0
        * (1.0 - mu)
        * (2.0 * mu + 2.0 * mu * delta2 * delta2 - 2.0 * mu * delta2 - mu * mu - delta2 * delta2);
    let xi2 = (3.0 * mu * mu * (mu - delta2).powi(2) * (1.0 - delta2) / den).sqrt();
    Ok((delta1, xi2))
}

/// M2 (docs/model.md Decision 12): δ1*, ξ2* from Eq. 45, with μ solved so that γ_U (with ξ1 kept)
/// equals the target. The smallest such μ is returned.
pub fn fixed_point(t: &DesignTarget) -> Result<Design> {
    t.validate()?;
    let lo = t.delta2 + 1e-9_f64.max(t.delta2 * 1e-9);
    let hi = 1.0 - 1e-6;
    // Near μ → 1 the fixed-point ξ2*, δ1* leave the admissible parameter range; such μ do not
    // count as reaching the target.
    let gamma = |mu: f64| -> Result<f64> {
        let (d1, x2) = fixed_point_parameters(mu, t.delta2)?;
        match rms::pid_rms(&pid(t, mu, x2, d1), &t.spectrum, Method::Lyapunov) {
            Ok(r) => Ok(r.gamma_u),
            Err(Error::OutOfRange { .. }) => Ok(f64::INFINITY),
            Err(e) => Err(e),
        }
    };
    let mu = first_crossing(
        lo,
        hi,
        200,
        |mu| Ok(gamma(mu)? - t.target_gamma_u),
        "gamma_u(mu)",
    )?
    .ok_or_else(|| Error::Unreachable {
        method: "fixed-point",
        name: "target_gamma_u",
        target: t.target_gamma_u,
        detail: format!(
            "the lowest gamma_u for delta2 < mu < 1 is {:.4}",
            lowest(lo, hi, |mu| gamma(mu).unwrap_or(f64::INFINITY))
        ),
    })?;
    let (d1, x2) = fixed_point_parameters(mu, t.delta2)?;
    finish(t, DesignMethod::M2, pid(t, mu, x2, d1))
}

/// The lowest value of f on a log grid of (lo, hi), for error messages.
fn lowest(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    (0..200)
        .map(|i| f(lo * (hi / lo).powf(f64::from(i) / 199.0)))
        .fold(f64::INFINITY, f64::min)
}

/// Den Hartog TMD (docs/model.md Decision 5) with μ solved so that γ_U equals the target.
pub fn tmd(t: &DesignTarget) -> Result<Design> {
    t.validate()?;
    let gamma = |mu: f64| -> Result<f64> {
        Ok(rms::tmd_rms(
            &TmdParams::den_hartog(mu, t.xi1),
            &t.spectrum,
            Method::Lyapunov,
        )?
        .gamma_u)
    };
    let mu = first_crossing(
        1e-5,
        1.0,
        200,
        |mu| Ok(gamma(mu)? - t.target_gamma_u),
        "gamma_u(mu)",
    )?
    .ok_or_else(|| Error::Unreachable {
        method: "tmd",
        name: "target_gamma_u",
        target: t.target_gamma_u,
        detail: format!(
            "a Den Hartog TMD with mu <= 1 reaches gamma_u = {:.4} at best",
            lowest(1e-5, 1.0, |mu| gamma(mu).unwrap_or(f64::INFINITY))
        ),
    })?;
    let p = TmdParams::den_hartog(mu, t.xi1);
    let r = rms::tmd_rms(&p, &t.spectrum, Method::Lyapunov)?;
    Ok(Design {
        method: DesignMethod::Tmd,
        mu,
        xi2: p.xi2,
        delta1: p.delta1,
        delta2: 0.0,
        gamma_u: r.gamma_u,
        gamma_fd: r.gamma_fd,
        psi: rms::psi(r.gamma_u, t.xi1, p.xi2, &t.spectrum, t.psi_reading)?,
    })
}

/// Details of a performance–cost solve: the reduced (active-constraint) optimum and the general
/// constrained optimiser's, so that their agreement can be reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerformanceCost {
    /// The returned design (the better feasible of the two solves).
    pub design: Design,
    /// Optimum of the 1-D reduction with both constraints active, if it exists in the bounds.
    pub reduced: Option<Design>,
    /// Optimum of the general 3-D constrained search (COBYLA, multi-start).
    pub general: Option<Design>,
}

/// Constraint tolerance accepted from the general optimiser (γ_U and ψ are O(1)).
const FEASIBILITY_TOL: f64 = 1e-7;

/// M1 (Eqs. 46–47, docs/model.md Decision 11): minimise σ_Fd over (μ, ξ2, δ1) ∈ [0.01, 1]³ subject to
/// γ_U ≤ target and ψ ≥ ψ0. Solved twice: a 1-D search over μ with both constraints active (ξ2
/// from ψ = ψ0, δ1 the root of γ_U = target with the lower σ_Fd), and a general multi-start
/// COBYLA over the three variables; the better feasible design is returned.
pub fn performance_cost(t: &DesignTarget) -> Result<PerformanceCost> {
    t.validate()?;
    let reduced = performance_cost_reduced(t)?;
    let general = performance_cost_general(t, reduced.as_ref())?;
    let best = match (reduced, general) {
        (Some(r), Some(g)) => {
            if g.gamma_fd < r.gamma_fd {
                g
            } else {
                r
            }
        }
        (Some(r), None) => r,
        (None, Some(g)) => g,
        (None, None) => {
            return Err(Error::Unreachable {
                method: "performance-cost",
                name: "target_gamma_u",
                target: t.target_gamma_u,
                detail: format!(
                    "no (mu, xi2, delta1) in [0.01, 1]^3 meets gamma_u <= target with psi >= {}",
                    t.psi0
                ),
            });
        }
    };
    Ok(PerformanceCost {
        design: best,
        reduced,
        general,
    })
}

/// ξ2 at which ψ = ψ0 when γ_U = target (ψ decreases with ξ2, so ξ2 ≤ this is feasible).
fn xi2_at_psi0(t: &DesignTarget) -> Result<Option<f64>> {
    let (lo, hi) = BOUNDS;
    let g = |x2: f64| -> Result<f64> {
        Ok(rms::psi(t.target_gamma_u, t.xi1, x2, &t.spectrum, t.psi_reading)? - t.psi0)
    };
    if g(hi)? > 0.0 {
        return Ok(Some(hi));
    }
    first_crossing(lo * 1e-3, hi, 60, g, "psi(xi2) = psi0")
}

fn performance_cost_reduced(t: &DesignTarget) -> Result<Option<Design>> {
    let (lo, hi) = BOUNDS;
    let Some(xi2) = xi2_at_psi0(t)? else {
        return Ok(None);
    };
    if !(lo..=hi).contains(&xi2) {
        return Ok(None);
    }
    // For a given μ: all roots δ1 of γ_U = target in the bounds, keep the lowest γ_Fd.
    let best_at = |mu: f64| -> Result<Option<(f64, f64)>> {
        let n = 80;
        let g = |d1: f64| -> Result<f64> {
            Ok(
                rms::pid_rms(&pid(t, mu, xi2, d1), &t.spectrum, Method::Lyapunov)?.gamma_u
                    - t.target_gamma_u,
            )
        };
        let xs: Vec<f64> = (0..n)
            .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
            .collect();
        let mut best: Option<(f64, f64)> = None;
        let mut prev = (xs[0], g(xs[0])?);
        for &x in &xs[1..] {
            let gx = g(x)?;
            if prev.1.signum() != gx.signum() {
                let d1 = brent(prev.0, x, |y| g(y).unwrap_or(f64::NAN), "gamma_u(delta1)")?;
                let r = rms::pid_rms(&pid(t, mu, xi2, d1), &t.spectrum, Method::Lyapunov)?;
                if best.is_none_or(|b| r.gamma_fd < b.1) {
                    best = Some((d1, r.gamma_fd));
                }
            }
            prev = (x, gx);
        }
        Ok(best)
    };
    // Coarse scan of μ, then golden-section refinement in log μ around the best point.
    let n = 60;
    let mus: Vec<f64> = (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect();
    let mut best: Option<(usize, f64)> = None;
    for (i, &mu) in mus.iter().enumerate() {
        if let Some((_, f)) = best_at(mu)?
            && best.is_none_or(|b| f < b.1)
        {
            best = Some((i, f));
        }
    }
    let Some((i, _)) = best else {
        return Ok(None);
    };
    let cost = |lmu: f64| -> f64 {
        match best_at(lmu.exp()) {
            Ok(Some((_, f))) => f,
            _ => f64::INFINITY,
        }
    };
    let (mut a, mut b) = (mus[i.saturating_sub(1)].ln(), mus[(i + 1).min(n - 1)].ln());
    let phi = 0.5 * (5.0_f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut fc, mut fd) = (cost(c), cost(d));
    while (b - a).abs() > 1e-10 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = cost(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = cost(d);
        }
    }
    let mu = (0.5 * (a + b)).exp();
    match best_at(mu)? {
        Some((d1, _)) => Ok(Some(finish(t, DesignMethod::M1, pid(t, mu, xi2, d1))?)),
        None => Ok(None),
    }
}

fn performance_cost_general(t: &DesignTarget, start: Option<&Design>) -> Result<Option<Design>> {
    use cobyla::{Func, RhoBeg, StopTols, minimize};
    let (lo, hi) = BOUNDS;
    let eval = |x: &[f64]| rms::pid_rms(&pid(t, x[0], x[1], x[2]), &t.spectrum, Method::Lyapunov);
    // A failed evaluation (cannot happen for positive parameters, which are always stable) is
    // made infeasible rather than panicking.
    let obj = |x: &[f64], _: &mut ()| eval(x).map(|r| r.gamma_fd).unwrap_or(1e6);
    let c_gamma = |x: &[f64], _: &mut ()| {
        eval(x)
            .map(|r| t.target_gamma_u - r.gamma_u)
            .unwrap_or(-1.0)
    };
    let c_psi = |x: &[f64], _: &mut ()| {
        eval(x)
            .and_then(|r| rms::psi(r.gamma_u, t.xi1, x[1], &t.spectrum, t.psi_reading))
            .map(|p| p - t.psi0)
            .unwrap_or(-1.0)
    };
    let cons: Vec<&dyn Func<()>> = vec![&c_gamma, &c_psi];
    let mut starts: Vec<([f64; 3], f64)> = vec![
        ([0.05, 0.02, 0.06], 0.02),
        ([0.2, 0.05, 0.2], 0.05),
        ([0.5, 0.1, 0.5], 0.1),
    ];
    if let Some(d) = start {
        starts.insert(0, ([d.mu, d.xi2, d.delta1], 1e-3));
    }
    let mut best: Option<Design> = None;
    for (x0, rho) in starts {
        let stop = StopTols {
            ftol_rel: 1e-12,
            xtol_rel: 1e-10,
            ..Default::default()
        };
        let res = minimize(
            obj,
            &x0,
            &[(lo, hi), (lo, hi), (lo, hi)],
            &cons,
            (),
            4000,
            RhoBeg::All(rho),
            Some(stop),
        );
        let x = match res {
            Ok((_, x, _)) => x,
            Err((_, x, _)) => x,
        };
        let d = finish(t, DesignMethod::M1, pid(t, x[0], x[1], x[2]))?;
        let feasible = d.gamma_u <= t.target_gamma_u + FEASIBILITY_TOL
            && d.psi >= t.psi0 - FEASIBILITY_TOL
            && x.iter().all(|v| (lo - 1e-12..=hi + 1e-12).contains(v));
        if feasible && best.is_none_or(|b| d.gamma_fd < b.gamma_fd) {
            best = Some(d);
        }
    }
    Ok(best)
}
