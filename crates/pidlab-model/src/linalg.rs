//! Small dense linear algebra the model needs beyond nalgebra: the continuous Lyapunov
//! equation and a Routh–Hurwitz stability test.

use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// Solves A Σ + Σ Aᵀ + Q = 0 for symmetric Σ (Q symmetric), by the Kronecker form restricted to
/// the n(n+1)/2 independent entries of Σ. Exact up to the LU's round-off; A must be Hurwitz
/// (check with [`is_hurwitz`]) for Σ to be the stationary covariance.
pub(crate) fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let m = n * (n + 1) / 2;
    // Index of the unknown Σ[i][j], i <= j, in row-major upper-triangular order.
    let idx = |i: usize, j: usize| {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * n - i * (i + 1) / 2 + j
    };
    let mut k = DMatrix::<f64>::zeros(m, m);
    let mut rhs = DVector::<f64>::zeros(m);
    for i in 0..n {
        for j in i..n {
            let row = idx(i, j);
            rhs[row] = -q[(i, j)];
            for l in 0..n {
                // (A Σ)_ij = Σ_l A_il Σ_lj ;  (Σ Aᵀ)_ij = Σ_l Σ_il A_jl
                k[(row, idx(l, j))] += a[(i, l)];
                k[(row, idx(i, l))] += a[(j, l)];
            }
        }
    }
    let x = k
        .lu()
        .solve(&rhs)
        .ok_or_else(|| Error::Numerical("Lyapunov equation (singular Kronecker system)".into()))?;
    let mut s = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            s[(i, j)] = x[idx(i, j)];
        }
    }
    Ok(s)
}

/// Characteristic polynomial det(sI − A) by Faddeev–LeVerrier, highest power first
/// (c[0] = 1). Adequate for the well-scaled matrices (n <= 8) used here.
pub(crate) fn char_poly(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut c = vec![0.0; n + 1];
    c[0] = 1.0;
    let id = DMatrix::<f64>::identity(n, n);
    let mut m = DMatrix::<f64>::zeros(n, n);
    for k in 1..=n {
        m = a * &m + &id * c[k - 1];
        let am = a * &m;
        c[k] = -am.trace() / k as f64;
    }
    c
}

/// Routh–Hurwitz: are all roots of the polynomial (highest power first, positive leading
/// coefficient) strictly in the left half plane? Returns the failing Routh-array entry otherwise.
pub(crate) fn routh_hurwitz(poly: &[f64]) -> std::result::Result<(), String> {
    let n = poly.len();
    if n < 2 {
        return Ok(());
    }
    let scale = poly.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let tol = 1e-13 * scale.max(f64::MIN_POSITIVE);
    if poly.iter().any(|c| !c.is_finite() || *c <= tol) {
        return Err(format!(
            "characteristic coefficients not all positive: {poly:?}"
        ));
    }
    let mut r0: Vec<f64> = poly.iter().step_by(2).copied().collect();
    let mut r1: Vec<f64> = poly.iter().skip(1).step_by(2).copied().collect();
    for row in 2..n {
        let w = r0.len().max(r1.len());
        r1.resize(w, 0.0);
        r0.resize(w, 0.0);
        let mut next = vec![0.0; w.saturating_sub(1).max(1)];
        for (j, nj) in next.iter_mut().enumerate() {
            let a = r0.get(j + 1).copied().unwrap_or(0.0);
            let b = r1.get(j + 1).copied().unwrap_or(0.0);
            *nj = (r1[0] * a - r0[0] * b) / r1[0];
        }
        if next[0].is_nan() || next[0] <= 0.0 || !next[0].is_finite() {
            return Err(format!("Routh array row {row} starts with {}", next[0]));
        }
        r0 = r1;
        r1 = next;
    }
    Ok(())
}

/// Is A Hurwitz (all eigenvalues with negative real part)? Routh–Hurwitz on the
/// characteristic polynomial up to 8 states; above, where Faddeev–LeVerrier's coefficients lose
/// their accuracy (a building's), the eigenvalues of A (Schur form).
pub(crate) fn is_hurwitz(a: &DMatrix<f64>) -> std::result::Result<(), String> {
    if a.nrows() <= 8 {
        return routh_hurwitz(&char_poly(a));
    }
    let eig = a.complex_eigenvalues();
    let scale = eig.iter().fold(0.0_f64, |m, l| m.max(l.norm()));
    match eig.iter().find(|l| l.re.is_nan() || l.re >= -1e-13 * scale) {
        Some(l) => Err(format!("eigenvalue {} + {}i", l.re, l.im)),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_of_sdof_matches_closed_form() {
        // x'' + 2ζx' + x = w: Σ_xx = q/(4ζ) for Q = diag(0, q).
        let z = 0.05;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, -2.0 * z]);
        let q = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let s = lyapunov(&a, &q).unwrap();
        assert!((s[(0, 0)] - 1.0 / (4.0 * z)).abs() < 1e-12);
        assert!((s[(1, 1)] - 1.0 / (4.0 * z)).abs() < 1e-12);
        assert!(s[(0, 1)].abs() < 1e-12);
    }

    #[test]
    fn routh_hurwitz_separates_stable_and_unstable() {
        // (s+1)(s+2)(s+3) = s³ + 6s² + 11s + 6
        assert!(routh_hurwitz(&[1.0, 6.0, 11.0, 6.0]).is_ok());
        // s³ + s² + s + 6 has roots with positive real part (1·1 < 6).
        assert!(routh_hurwitz(&[1.0, 1.0, 1.0, 6.0]).is_err());
        // (s²+1)(s+1): marginal, must be rejected.
        assert!(routh_hurwitz(&[1.0, 1.0, 1.0, 1.0]).is_err());
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, -0.1]);
        assert_eq!(char_poly(&a), vec![1.0, 0.1, 4.0]);
    }
}
