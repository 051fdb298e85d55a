//! Small dense linear algebra the model needs beyond nalgebra: the continuous Lyapunov
//! equation and a Routh–Hurwitz stability test.

use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// Solves A Σ + Σ Aᵀ + Q = 0 for symmetric Σ (Q symmetric). A must be Hurwitz (check with
/// [`is_hurwitz`]) for Σ to be the stationary covariance. Up to 8 states by the Kronecker form
/// ([`lyapunov_kronecker`]); above, by Bartels–Stewart on the real Schur form
/// ([`lyapunov_schur`]), O(n³) where the Kronecker form's LU is O(n⁶).
pub(crate) fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    if a.nrows() <= 8 {
        lyapunov_kronecker(a, q)
    } else {
        lyapunov_schur(a, q)
    }
}

/// The stationary covariance Σ of ẋ = A x + w with E[w wᵀ] = Q δ: A Σ + Σ Aᵀ + Q = 0, A
/// checked to be Hurwitz first (`Err` with the failing test otherwise, for the caller's
/// `Error::Unstable`). Above 8 states the one Schur form serves both: its eigenvalues are the
/// stability test, and Bartels–Stewart solves on it.
pub(crate) fn stationary_covariance(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> std::result::Result<Result<DMatrix<f64>>, String> {
    if a.nrows() <= 8 {
        routh_hurwitz(&char_poly(a))?;
        return Ok(lyapunov_kronecker(a, q));
    }
    let schur = SchurForm::of(a);
    schur.hurwitz()?;
    Ok(schur.lyapunov(q))
}

/// A = U T Uᵀ, T quasi-upper-triangular (the real Schur form), with T's 1×1 and 2×2 blocks.
struct SchurForm {
    u: DMatrix<f64>,
    t: DMatrix<f64>,
    /// (start, size) of each diagonal block.
    blocks: Vec<(usize, usize)>,
}

impl SchurForm {
    fn of(a: &DMatrix<f64>) -> Self {
        let n = a.nrows();
        let (u, t) = a.clone().schur().unpack();
        let mut blocks = Vec::new();
        let mut k = 0;
        while k < n {
            let two = k + 1 < n && t[(k + 1, k)] != 0.0;
            blocks.push((k, if two { 2 } else { 1 }));
            k += if two { 2 } else { 1 };
        }
        Self { u, t, blocks }
    }

    /// Every eigenvalue's real part (a block's diagonal, or half a 2×2 block's trace) below
    /// −1e-13 of the largest |T_ii|.
    fn hurwitz(&self) -> std::result::Result<(), String> {
        let t = &self.t;
        let scale = (0..t.nrows()).fold(0.0_f64, |m, i| m.max(t[(i, i)].abs()));
        for &(k, size) in &self.blocks {
            let re = if size == 1 {
                t[(k, k)]
            } else {
                0.5 * (t[(k, k)] + t[(k + 1, k + 1)])
            };
            if re.is_nan() || re >= -1e-13 * scale {
                return Err(format!("an eigenvalue with real part {re}"));
            }
        }
        Ok(())
    }

    /// Bartels–Stewart on this form ([`lyapunov_schur`]).
    fn lyapunov(&self, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        let (u, t, blocks) = (&self.u, &self.t, &self.blocks);
        let n = t.nrows();
        let f = -(u.transpose() * q * u);
        let mut x = DMatrix::<f64>::zeros(n, n);
        for bi in (0..blocks.len()).rev() {
            let (ri, a_) = blocks[bi];
            for bj in (0..=bi).rev() {
                let (cj, b_) = blocks[bj];
                let (ei, ej) = (ri + a_, cj + b_);
                // R = F_ij − T_i,(>i) X_(>i),j − X_i,(>j) T_j,(>j)ᵀ.
                let mut r = f.view((ri, cj), (a_, b_)).into_owned();
                if ei < n {
                    r -= t.view((ri, ei), (a_, n - ei)) * x.view((ei, cj), (n - ei, b_));
                }
                if ej < n {
                    r -=
                        x.view((ri, ej), (a_, n - ej)) * t.view((cj, ej), (b_, n - ej)).transpose();
                }
                // (I_b ⊗ T_ii + T_jj ⊗ I_a) vec(X_ij) = vec(R), vec by columns.
                let m = a_ * b_;
                let mut kron = DMatrix::<f64>::zeros(m, m);
                for c in 0..b_ {
                    for p in 0..a_ {
                        for pp in 0..a_ {
                            kron[(c * a_ + p, c * a_ + pp)] += t[(ri + p, ri + pp)];
                        }
                        for cc in 0..b_ {
                            kron[(c * a_ + p, cc * a_ + p)] += t[(cj + c, cj + cc)];
                        }
                    }
                }
                let rhs = DVector::from_iterator(m, (0..m).map(|i| r[(i % a_, i / a_)]));
                let sol = kron.lu().solve(&rhs).ok_or_else(|| {
                    Error::Numerical("Lyapunov equation (a singular Sylvester block)".into())
                })?;
                for i in 0..m {
                    let (p, c) = (ri + i % a_, cj + i / a_);
                    x[(p, c)] = sol[i];
                    x[(c, p)] = sol[i];
                }
            }
        }
        let s = u * x * u.transpose();
        Ok((&s + s.transpose()) * 0.5)
    }
}

/// Bartels–Stewart: A = U T Uᵀ with T quasi-upper-triangular (real Schur form, 1×1 and 2×2
/// blocks), then T X + X Tᵀ = −Uᵀ Q U block by block from the last, each block a Sylvester
/// equation of at most 4 unknowns; Σ = U X Uᵀ.
pub(crate) fn lyapunov_schur(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    SchurForm::of(a).lyapunov(q)
}

/// Solves A Σ + Σ Aᵀ + Q = 0 for symmetric Σ by the Kronecker form restricted to the n(n+1)/2
/// independent entries of Σ: exact up to the LU's round-off, O(n⁶).
pub(crate) fn lyapunov_kronecker(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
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

    /// Bartels–Stewart equals the Kronecker form on stable matrices of 2 to 14 states with
    /// complex pairs (1e-10 of Σ's largest entry), and its Σ solves the equation (residual).
    #[test]
    fn bartels_stewart_equals_the_kronecker_form() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [2, 3, 5, 8, 11, 14] {
            // A stable matrix: a random one shifted left past its spectral abscissa.
            let r = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let shift = r
                .complex_eigenvalues()
                .iter()
                .fold(f64::NEG_INFINITY, |m, l| m.max(l.re));
            let a = &r - DMatrix::identity(n, n) * (shift + 0.3);
            let b = DMatrix::from_fn(n, 2, |_, _| rng.random_range(-1.0..1.0));
            let q = &b * b.transpose();
            let (k, s) = (
                lyapunov_kronecker(&a, &q).unwrap(),
                lyapunov_schur(&a, &q).unwrap(),
            );
            let scale = k.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let diff = (&k - &s).iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            assert!(diff < 1e-10 * scale, "n = {n}: {diff:e} of {scale:e}");
            let res = &a * &s + &s * a.transpose() + &q;
            assert!(res.iter().all(|v| v.abs() < 1e-10 * scale), "n = {n}");
        }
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
