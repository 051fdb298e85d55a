//! Critical times of the contact problem (docs/dem.md §4).

/// Rayleigh time π R √(ρ/G)/(0.1631ν + 0.8766), G = E/(2(1+ν)). s.
pub fn rayleigh_time_s(radius_m: f64, density: f64, youngs_modulus_pa: f64, poisson: f64) -> f64 {
    let g = youngs_modulus_pa / (2.0 * (1.0 + poisson));
    std::f64::consts::PI * radius_m * (density / g).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Hertz contact duration of an elastic impact at speed v:
/// 2.87 (m*² / (R* E*² v))^{1/5} (the constant is 2.868…). s.
pub fn hertz_time_s(m_star: f64, r_star: f64, e_star: f64, speed_m_per_s: f64) -> f64 {
    HERTZ_CONSTANT * (m_star * m_star / (r_star * e_star * e_star * speed_m_per_s)).powf(0.2)
}

/// The exact constant of the Hertz contact time: 2·(15/16)^{2/5}·√π·Γ(2/5)/Γ(9/10) ≈ 2.8683.
pub const HERTZ_CONSTANT: f64 = 2.868_265_699_5;

/// Default fraction of the critical time taken as the automatic step (`solver.safety`).
pub const DEFAULT_SAFETY: f64 = 0.15;

/// Without particles there is no contact time: the critical time is this fraction of the
/// shortest period of the drive or the structure, so that the default safety gives 2000 steps a
/// period (ω dt ≈ 3e-3 for symplectic Euler, whose phase error is then ~1e-6 a period).
pub const NO_PARTICLE_PERIOD_DIVISOR: f64 = 2000.0 * DEFAULT_SAFETY;

/// A user's `solver.dt_s` below this fraction of the automatic step is refused unless forced:
/// it costs a hundred times the particle-steps for no accuracy the contact law can use.
pub const SMALLEST_DT_FRACTION: f64 = 0.01;
