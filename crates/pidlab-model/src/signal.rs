//! Statistics of a sampled signal, written once for the model, the DEM's comparisons and the
//! design (an empty signal gives 0, not NaN).

/// The mean of v² (0 for an empty signal).
pub fn mean_square(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64
}

/// The root mean square √(mean v²).
pub fn rms(v: &[f64]) -> f64 {
    mean_square(v).sqrt()
}

/// The largest |v| (0 for an empty signal).
pub fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms() {
        // A whole number of periods of a sine: RMS = A/√2 (to the sampling's rounding).
        let n = 4000;
        let v: Vec<f64> = (0..n)
            .map(|k| 3.0 * (2.0 * std::f64::consts::PI * 5.0 * k as f64 / n as f64).sin())
            .collect();
        assert!((rms(&v) - 3.0 / 2f64.sqrt()).abs() < 1e-12);
        assert!((peak(&v) - 3.0).abs() < 1e-6);
        assert_eq!(peak(&[-2.0, 1.0]), 2.0);
        assert_eq!((rms(&[]), peak(&[]), mean_square(&[])), (0.0, 0.0, 0.0));
    }
}
