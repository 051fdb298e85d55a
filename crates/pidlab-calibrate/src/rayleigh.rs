//! The Rayleigh weight of a narrow-band Gaussian stroke (docs/calibration.md §2): the
//! statistical equivalent linearisation weights a stroke amplitude X by X³ e^(−X²/2σ²)/(2σ⁴),
//! which integrates to one; in s = X/σ its tail beyond a is (1 + a²/2) e^(−a²/2), written here
//! once with its inverses.

/// The share of the weight above s = a: (1 + a²/2) e^(−a²/2) (0 at a = ∞, 1 at a = 0).
pub fn tail(a: f64) -> f64 {
    if a.is_finite() {
        (1.0 + 0.5 * a * a) * (-0.5 * a * a).exp()
    } else {
        0.0
    }
}

/// The a at which [`tail`] equals `share` (0 < share < 1), by bisection on [0, 40] to round-off
/// (the tail falls monotonically from 1 to e^(−800)).
fn tail_inverse(share: f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, 40.0_f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) > share {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The amplitude above which a stroke of RMS `sigma_m` leaves `share` of its weight. m.
pub fn reach_above_m(sigma_m: f64, share: f64) -> f64 {
    tail_inverse(share) * sigma_m
}

/// The amplitude below which it leaves `share` of its weight. m.
pub fn reach_below_m(sigma_m: f64, share: f64) -> f64 {
    tail_inverse(1.0 - share) * sigma_m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_and_its_inverses_agree_with_an_independent_bisection() {
        // (1 + a²/2) e^(−a²/2) = 0.05 at a = 3.080215745 (an independent bisection in Python).
        assert!((reach_above_m(1.0, 0.05) - 3.080_215_745).abs() < 1e-8);
        for (s, share) in [(1e-4, 0.05), (1.72e-3, 0.025), (0.3, 0.5)] {
            assert!((tail(reach_above_m(s, share) / s) - share).abs() < 1e-12);
            assert!((1.0 - tail(reach_below_m(s, share) / s) - share).abs() < 1e-12);
        }
        assert_eq!(tail(0.0), 1.0);
        assert_eq!(tail(f64::INFINITY), 0.0);
    }
}
