//! Globally adaptive Gauss–Kronrod (7–15) quadrature, as QUADPACK's QAG: the interval with the
//! largest error estimate is bisected until the total estimate meets the tolerance. Used as the
//! independent cross-check of the Lyapunov RMS values (docs/model.md Decision 1).

use crate::{Error, Result};

/// Kronrod abscissae on [−1, 1] (non-negative half, descending) for the 15-point rule.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights.
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// Gauss weights of the embedded 7-point rule (at XGK[1], XGK[3], XGK[5], XGK[7]).
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Tolerances and limits of [`integrate_adaptive`].
#[derive(Debug, Clone, Copy)]
pub struct GaussKronrod {
    /// Requested relative accuracy of the integral.
    pub rel_tol: f64,
    /// Requested absolute accuracy of the integral.
    pub abs_tol: f64,
    /// Maximum number of subintervals before giving up.
    pub max_intervals: usize,
}

impl Default for GaussKronrod {
    fn default() -> Self {
        Self {
            rel_tol: 1e-11,
            abs_tol: 0.0,
            max_intervals: 20_000,
        }
    }
}

fn gk15(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for i in 0..7 {
        let dx = h * XGK[i];
        let s = f(c - dx) + f(c + dx);
        k += WGK[i] * s;
        if i % 2 == 1 {
            g += WG[i / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// ∫_a^b f over the finite interval [a, b], split first at the given interior `breaks` (sorted
/// or not; points outside (a, b) are ignored). Returns (integral, error estimate).
pub fn integrate_adaptive(
    mut f: impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    breaks: &[f64],
    opts: GaussKronrod,
) -> Result<(f64, f64)> {
    let mut pts: Vec<f64> = std::iter::once(a)
        .chain(breaks.iter().copied().filter(|x| *x > a && *x < b))
        .chain(std::iter::once(b))
        .collect();
    pts.sort_by(f64::total_cmp);
    pts.dedup();
    // (a, b, value, error)
    let mut ivs: Vec<(f64, f64, f64, f64)> = pts
        .windows(2)
        .map(|w| {
            let (v, e) = gk15(&mut f, w[0], w[1]);
            (w[0], w[1], v, e)
        })
        .collect();
    loop {
        let total: f64 = ivs.iter().map(|iv| iv.2).sum();
        let err: f64 = ivs.iter().map(|iv| iv.3).sum();
        if !total.is_finite() || !err.is_finite() {
            return Err(Error::Numerical("quadrature: non-finite integrand".into()));
        }
        if err <= opts.abs_tol.max(opts.rel_tol * total.abs()) {
            return Ok((total, err));
        }
        if ivs.len() >= opts.max_intervals {
            return Err(Error::Numerical(format!(
                "quadrature: no convergence after {} intervals (estimate {total:e} ± {err:e})",
                ivs.len()
            )));
        }
        let worst = ivs
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.3.total_cmp(&y.1.3))
            .map(|(i, _)| i)
            .unwrap_or(0);
        let (l, r, _, _) = ivs.swap_remove(worst);
        let m = 0.5 * (l + r);
        let (v1, e1) = gk15(&mut f, l, m);
        let (v2, e2) = gk15(&mut f, m, r);
        ivs.push((l, m, v1, e1));
        ivs.push((m, r, v2, e2));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_known_integrals() {
        let (v, _) = integrate_adaptive(
            |x| x.sin(),
            0.0,
            std::f64::consts::PI,
            &[],
            Default::default(),
        )
        .unwrap();
        assert!((v - 2.0).abs() < 1e-13);
        // Sharp resonance peak: ∫_0^∞ dx/((1−x²)² + 4ζ²x²) = π/(4ζ); here up to 50 with the tail
        // added in closed form to leading order.
        let z = 0.001;
        let (v, _) = integrate_adaptive(
            |x| 1.0 / ((1.0 - x * x).powi(2) + 4.0 * z * z * x * x),
            0.0,
            1e3,
            &[1.0 - 10.0 * z, 1.0, 1.0 + 10.0 * z],
            Default::default(),
        )
        .unwrap();
        let tail = 1.0 / (3.0 * 1e9);
        assert!(((v + tail) / (std::f64::consts::PI / (4.0 * z)) - 1.0).abs() < 1e-9);
    }
}
