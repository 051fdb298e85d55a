//! Effective restitution of a single normal impact under the restitution-based damping, from
//! the non-dimensional impact ODE, and the β that makes it equal a requested e (docs/dem.md §3 (a):
//! clipping the force at zero with the closed-form β gives 0.718 for 0.7, so β must be
//! recalibrated for the clipped variant).
//!
//! With m* = 1, a unit impact speed and F = k δ^{3/2} + c(δ) δ̇, c = −2√(5/6) β √(S_n m*),
//! S_n = 1.5 k √δ, the restitution depends on β alone (the law is scale invariant), so one
//! integration at k = 1 answers for every material, mass and speed.

use crate::contact::beta_of_restitution;
use crate::{Error, Result};
use roots::{SimpleConvergency, find_root_brent};

/// Effective restitution of a Hertz impact with damping parameter β (≤ 0); `clipped` clips the
/// total normal force at zero. An error when the contact does not end (β ≤ −1 is over-damped:
/// the sphere never leaves the wall).
pub fn hertz_restitution(beta: f64, clipped: bool) -> Result<f64> {
    let f = 2.0 * (5.0f64 / 6.0).sqrt();
    let acc = |d: f64, v: f64| {
        let dp = d.max(0.0);
        let s = 1.5 * dp.sqrt();
        let force = dp * dp.sqrt() - f * beta * s.sqrt() * v;
        -(if clipped { force.max(0.0) } else { force })
    };
    integrate(acc)
}

/// Effective restitution of a linear spring–dashpot impact, c = −2β√(k m*) (an error when
/// the contact does not end).
pub fn linear_restitution(beta: f64, clipped: bool) -> Result<f64> {
    let acc = |d: f64, v: f64| {
        let force = d - 2.0 * beta * v;
        -(if clipped { force.max(0.0) } else { force })
    };
    integrate(acc)
}

/// RK4 of δ̈ = acc(δ, δ̇) from δ = 0, δ̇ = 1 until δ returns to 0; returns −δ̇ at that moment
/// (linearly interpolated to δ = 0). Contact lasts ≈ 3.2 time units; 1e-4 steps give e to ~1e-7.
/// A contact still open after 200 time units (60× the elastic contact) is an error, never a
/// restitution of 0.
fn integrate(acc: impl Fn(f64, f64) -> f64) -> Result<f64> {
    let h = 1e-4;
    let (mut d, mut v) = (0.0_f64, 1.0_f64);
    for _ in 0..2_000_000 {
        let (k1d, k1v) = (v, acc(d, v));
        let (k2d, k2v) = (v + 0.5 * h * k1v, acc(d + 0.5 * h * k1d, v + 0.5 * h * k1v));
        let (k3d, k3v) = (v + 0.5 * h * k2v, acc(d + 0.5 * h * k2d, v + 0.5 * h * k2v));
        let (k4d, k4v) = (v + h * k3v, acc(d + h * k3d, v + h * k3v));
        let dn = d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if dn <= 0.0 && d > 0.0 {
            let s = d / (d - dn);
            return Ok(-(v + s * (vn - v)));
        }
        d = dn;
        v = vn;
    }
    Err(Error::Numerical(format!(
        "the impact ODE did not separate within {} time units (over-damped: δ = {d:.3e}, \
         δ̇ = {v:.3e})",
        2_000_000.0 * h
    )))
}

/// β giving effective restitution `e` for the given law and variant: the closed form for the
/// unclipped laws (checked by [`hertz_restitution`] in the tests), a Brent solve for clipped ones.
pub fn beta_for(e: f64, hertz: bool, clipped: bool) -> Result<f64> {
    if !(e > 0.0 && e <= 1.0) {
        return Err(Error::Config {
            key: "restitution".into(),
            value: e.to_string(),
            allowed: "(0, 1]".into(),
        });
    }
    let closed = beta_of_restitution(e);
    if !clipped || e == 1.0 {
        return Ok(closed);
    }
    // The root finder takes a plain f64 function: the first integration error is kept and
    // returned instead of a restitution.
    let failed = std::cell::RefCell::new(None);
    let g = |b: f64| {
        let r = if hertz {
            hertz_restitution(b, true)
        } else {
            linear_restitution(b, true)
        };
        match r {
            Ok(v) => v - e,
            Err(err) => {
                failed.borrow_mut().get_or_insert(err);
                f64::NAN
            }
        }
    };
    let mut conv = SimpleConvergency {
        eps: 1e-10,
        max_iter: 100,
    };
    let root = find_root_brent(-0.9999, 0.0, g, &mut conv);
    if let Some(err) = failed.into_inner() {
        return Err(err);
    }
    root.map_err(|err| Error::Numerical(format!("restitution calibration for e = {e}: {err:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_beta_gives_requested_restitution_unclipped() {
        // docs/dem.md: LIGGGHTS' law (attractive end allowed) gives e exactly (0.7000 for 0.7); the
        // ODE agrees to 1e-6 (RK4 at 1e-4 of the contact time).
        for e in [0.3, 0.5, 0.7, 0.9] {
            let got = hertz_restitution(beta_of_restitution(e), false).unwrap();
            assert!((got / e - 1.0).abs() < 1e-5, "Hertz e {e}: {got}");
            let lin = linear_restitution(beta_of_restitution(e), false).unwrap();
            assert!((lin / e - 1.0).abs() < 1e-6, "linear e {e}: {lin}");
        }
    }

    #[test]
    fn clipping_raises_restitution_and_recalibration_restores_it() {
        // docs/dem.md: clipped with the closed-form β: 0.718 for 0.7, 0.550 for 0.5.
        let c7 = hertz_restitution(beta_of_restitution(0.7), true).unwrap();
        let c5 = hertz_restitution(beta_of_restitution(0.5), true).unwrap();
        assert!((c7 - 0.718).abs() < 0.002, "{c7}");
        assert!((c5 - 0.550).abs() < 0.002, "{c5}");
        for e in [0.5, 0.7, 0.9] {
            let b = beta_for(e, true, true).unwrap();
            assert!((hertz_restitution(b, true).unwrap() - e).abs() < 1e-8);
        }
    }

    #[test]
    fn a_contact_that_never_ends_is_an_error_not_zero_restitution() {
        // Regression: `integrate` returned 0.0 when the sphere never left the wall. A linear
        // dashpot with β = −1.5 (ζ = 1.5, over-damped) creeps back to δ = 0 without crossing.
        let e = linear_restitution(-1.5, false).unwrap_err();
        assert!(e.to_string().contains("did not separate"), "{e}");
    }
}
