//! Linear time histories of the SDOF, SDOF-PID and SDOF-TMD in physical units, exact for a
//! piecewise-linear ground acceleration (first-order hold, docs/model.md §8): the state is advanced
//! by the exponential of an augmented matrix, so the only error is round-off.
//!
//! Equations (n identical PIDs in parallel, docs/dem.md §2 with the equivalent linear device):
//! m ü + c u̇ + k u + n k_s (u − x_d) = −m a_g,   m_in ẍ_d + c_d ẋ_d + k_d x_d = k_s (u − x_d).

use crate::linalg::stationary_covariance;
use crate::{Error, PidParams, Result, TmdParams, check};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A stationary ground-acceleration spectrum in physical units, one-sided in the convention of
/// Eq. 36 (σ² = ∫₀^∞ |H(iω)|² S(ω) dω, ω in rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum GroundSpectrum {
    /// White noise of density S0. m²/s³.
    WhiteNoise {
        /// S0. m²/s³.
        s0: f64,
    },
    /// Kanai–Tajimi: S0 (1 + 4ξ_g²r²)/[(1 − r²)² + 4ξ_g²r²], r = ω/ω_g.
    KanaiTajimi {
        /// S0 of the white noise under the filter. m²/s³.
        s0: f64,
        /// ω_g. rad/s.
        ground_frequency_rad_per_s: f64,
        /// ξ_g.
        ground_damping: f64,
    },
}

impl GroundSpectrum {
    /// The physical spectrum of density `s0` (m²/s³) with the non-dimensional `shape`, its
    /// ground frequency the ratio × the structure's `omega_rad_per_s`; `s0` must be finite
    /// and positive.
    pub fn of_shape(shape: &crate::Spectrum, s0: f64, omega_rad_per_s: f64) -> Result<Self> {
        check::positive("s0", s0)?;
        Ok(match *shape {
            crate::Spectrum::WhiteNoise => GroundSpectrum::WhiteNoise { s0 },
            crate::Spectrum::KanaiTajimi {
                ground_damping,
                frequency_ratio,
            } => GroundSpectrum::KanaiTajimi {
                s0,
                ground_frequency_rad_per_s: frequency_ratio * omega_rad_per_s,
                ground_damping,
            },
        })
    }

    /// The spectrum of the ground acceleration scaled by `factor` (its density by factor²).
    pub fn scaled(self, factor: f64) -> Self {
        let f2 = factor * factor;
        match self {
            GroundSpectrum::WhiteNoise { s0 } => GroundSpectrum::WhiteNoise { s0: s0 * f2 },
            GroundSpectrum::KanaiTajimi {
                s0,
                ground_frequency_rad_per_s,
                ground_damping,
            } => GroundSpectrum::KanaiTajimi {
                s0: s0 * f2,
                ground_frequency_rad_per_s,
                ground_damping,
            },
        }
    }
}

impl std::fmt::Display for GroundSpectrum {
    /// In words and units: `white noise, S0 = 4.97e-6 m^2/s^3`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GroundSpectrum::WhiteNoise { s0 } => write!(f, "white noise, S0 = {s0:.4e} m^2/s^3"),
            GroundSpectrum::KanaiTajimi {
                s0,
                ground_frequency_rad_per_s,
                ground_damping,
            } => write!(
                f,
                "Kanai-Tajimi, S0 = {s0:.4e} m^2/s^3, omega_g = {ground_frequency_rad_per_s:.4} \
                 rad/s, xi_g = {ground_damping}"
            ),
        }
    }
}

/// The controlled structure (SDOF).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Structure {
    /// Mass m. kg.
    pub mass_kg: f64,
    /// Stiffness k. N/m.
    pub stiffness_n_per_m: f64,
    /// Inherent damping ratio ξ1 = c/(2mω).
    pub damping_ratio: f64,
}

impl Structure {
    /// The paper's Section 3.3 structure: 1200 t, 180,000 kN/m, ξ1 = 0.02.
    pub const PAPER_SEC33: Self = Self {
        mass_kg: 1.2e6,
        stiffness_n_per_m: 1.8e8,
        damping_ratio: 0.02,
    };

    /// ω = √(k/m). rad/s.
    pub fn omega_rad_per_s(&self) -> f64 {
        (self.stiffness_n_per_m / self.mass_kg).sqrt()
    }

    /// c = 2ξ1 m ω. N s/m.
    pub fn damping_n_s_per_m(&self) -> f64 {
        2.0 * self.damping_ratio * self.mass_kg * self.omega_rad_per_s()
    }

    fn validate(&self) -> Result<()> {
        check::positive("mass_kg", self.mass_kg)?;
        check::positive("stiffness_n_per_m", self.stiffness_n_per_m)?;
        check::closed("damping_ratio", self.damping_ratio, 0.0, 10.0)?;
        Ok(())
    }
}

/// One equivalent linear PID (all values per device).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidDevice {
    /// Number n of identical PIDs in parallel.
    pub count: u32,
    /// Inertance m_in. kg.
    pub inertance_kg: f64,
    /// Equivalent damping c_d. N s/m.
    pub damping_n_s_per_m: f64,
    /// Equivalent stiffness k_d. N/m.
    pub stiffness_n_per_m: f64,
    /// Series (screw/connection) stiffness k_s. N/m.
    pub series_stiffness_n_per_m: f64,
}

impl PidDevice {
    /// Splits a non-dimensional design (totals, referred to m and ω) over `count` devices:
    /// m_in = μm/n, c_d = 2ξ2mω/n, k_d = δ2k/n, k_s = δ1k/n.
    pub fn from_ratios(s: &Structure, p: &PidParams, count: u32) -> Self {
        let n = f64::from(count.max(1));
        Self {
            count: count.max(1),
            inertance_kg: p.mu * s.mass_kg / n,
            damping_n_s_per_m: 2.0 * p.xi2 * s.mass_kg * s.omega_rad_per_s() / n,
            stiffness_n_per_m: p.delta2 * s.stiffness_n_per_m / n,
            series_stiffness_n_per_m: p.delta1 * s.stiffness_n_per_m / n,
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        check::open_closed("count", f64::from(self.count), 0.0, 1e6)?;
        check::positive("inertance_kg", self.inertance_kg)?;
        check::non_negative("damping_n_s_per_m", self.damping_n_s_per_m)?;
        check::non_negative("stiffness_n_per_m", self.stiffness_n_per_m)?;
        check::positive("series_stiffness_n_per_m", self.series_stiffness_n_per_m)?;
        Ok(())
    }
}

/// A tuned mass damper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TmdDevice {
    /// Mass m_t. kg.
    pub mass_kg: f64,
    /// Damping c_t. N s/m.
    pub damping_n_s_per_m: f64,
    /// Stiffness k_t. N/m.
    pub stiffness_n_per_m: f64,
}

impl TmdDevice {
    /// From non-dimensional ratios: m_t = μm, c_t = 2ξ2mω, k_t = δ1k.
    pub fn from_ratios(s: &Structure, p: &TmdParams) -> Self {
        Self {
            mass_kg: p.mu * s.mass_kg,
            damping_n_s_per_m: 2.0 * p.xi2 * s.mass_kg * s.omega_rad_per_s(),
            stiffness_n_per_m: p.delta1 * s.stiffness_n_per_m,
        }
    }

    fn validate(&self) -> Result<()> {
        check::positive("mass_kg", self.mass_kg)?;
        check::non_negative("damping_n_s_per_m", self.damping_n_s_per_m)?;
        check::positive("stiffness_n_per_m", self.stiffness_n_per_m)?;
        Ok(())
    }
}

/// What is attached to the structure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Control {
    /// Nothing: the uncontrolled SDOF.
    None,
    /// n equivalent linear PIDs.
    Pid(PidDevice),
    /// A TMD.
    Tmd(TmdDevice),
}

/// One output of a [`LinearModel`]: a column of its [`TimeHistory`] and an entry of its
/// stationary RMS. Which a model has depends on its [`Control`] ([`LinearModel::new`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Output {
    /// The structure's displacement relative to the ground, u. m.
    U,
    /// Its velocity u̇. m/s.
    V,
    /// Its absolute acceleration ü + a_g. m/s².
    AAbs,
    /// The structure's own damping force c u̇ (no control). N.
    ForceDamping,
    /// The screw's stroke x_d (PID). m.
    Xd,
    /// Its velocity ẋ_d (PID). m/s.
    Vd,
    /// One PID's force through its series spring, k_s (u − x_d). N.
    ForceIs,
    /// All the PIDs' force, n k_s (u − x_d). N.
    ForceTotal,
    /// The TMD mass's displacement relative to the ground, z. m.
    Z,
    /// The TMD's link force. N.
    ForceTmd,
}

impl Output {
    /// The output's column name (`u`, `xd`, `force_total`, …), as CSV headers carry it.
    pub fn name(self) -> &'static str {
        match self {
            Output::U => "u",
            Output::V => "v",
            Output::AAbs => "a_abs",
            Output::ForceDamping => "force_damping",
            Output::Xd => "xd",
            Output::Vd => "vd",
            Output::ForceIs => "force_is",
            Output::ForceTotal => "force_total",
            Output::Z => "z",
            Output::ForceTmd => "force_tmd",
        }
    }
}

/// What names an output of a [`LinearModel`]: [`Output`] for the SDOF and its controls,
/// `crate::building::BuildingOutput` for a building.
pub trait OutputKind: Copy + PartialEq + std::fmt::Debug {
    /// The output's column name (`u`, `drift_2`).
    fn label(&self) -> String;
}

impl OutputKind for Output {
    fn label(&self) -> String {
        self.name().to_string()
    }
}

/// A continuous linear model ẋ = A x + B a_g, y = C x + D a_g with named outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel<O = Output> {
    a: DMatrix<f64>,
    b: DVector<f64>,
    outputs: Vec<(O, DVector<f64>, f64)>,
}

impl LinearModel {
    /// Builds the model of a structure with its control. States: [u, u̇] then [x_d, ẋ_d] (PID)
    /// or [z, ż] (TMD, absolute-to-ground displacement of the TMD mass relative to ground).
    ///
    /// Outputs: `u`, `v`, `a_abs` (ü + a_g) for every model; `force_damping` (c u̇) for the SDOF;
    /// `xd`, `vd`, `force_is` (one PID, k_s (u − x_d)), `force_total` (n of them) for the PID;
    /// `z`, `force_tmd` for the TMD.
    pub fn new(s: &Structure, control: &Control) -> Result<Self> {
        s.validate()?;
        let (m, k, c) = (s.mass_kg, s.stiffness_n_per_m, s.damping_n_s_per_m());
        let unit = |n: usize, i: usize| {
            let mut v = DVector::zeros(n);
            v[i] = 1.0;
            v
        };
        match *control {
            Control::None => {
                let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k / m, -c / m]);
                let b = DVector::from_row_slice(&[0.0, -1.0]);
                Ok(Self {
                    outputs: vec![
                        (Output::U, unit(2, 0), 0.0),
                        (Output::V, unit(2, 1), 0.0),
                        (
                            Output::AAbs,
                            DVector::from_row_slice(&[-k / m, -c / m]),
                            0.0,
                        ),
                        (
                            Output::ForceDamping,
                            DVector::from_row_slice(&[0.0, c]),
                            0.0,
                        ),
                    ],
                    a,
                    b,
                })
            }
            Control::Pid(d) => {
                d.validate()?;
                let n = f64::from(d.count);
                let (mi, cd, kd, ks) = (
                    d.inertance_kg,
                    d.damping_n_s_per_m,
                    d.stiffness_n_per_m,
                    d.series_stiffness_n_per_m,
                );
                #[rustfmt::skip]
                let a = DMatrix::from_row_slice(4, 4, &[
                    0.0, 1.0, 0.0, 0.0,
                    -(k + n * ks) / m, -c / m, n * ks / m, 0.0,
                    0.0, 0.0, 0.0, 1.0,
                    ks / mi, 0.0, -(ks + kd) / mi, -cd / mi,
                ]);
                let b = DVector::from_row_slice(&[0.0, -1.0, 0.0, 0.0]);
                Ok(Self {
                    outputs: vec![
                        (Output::U, unit(4, 0), 0.0),
                        (Output::V, unit(4, 1), 0.0),
                        (
                            Output::AAbs,
                            DVector::from_row_slice(&[-(k + n * ks) / m, -c / m, n * ks / m, 0.0]),
                            0.0,
                        ),
                        (Output::Xd, unit(4, 2), 0.0),
                        (Output::Vd, unit(4, 3), 0.0),
                        (
                            Output::ForceIs,
                            DVector::from_row_slice(&[ks, 0.0, -ks, 0.0]),
                            0.0,
                        ),
                        (
                            Output::ForceTotal,
                            DVector::from_row_slice(&[n * ks, 0.0, -n * ks, 0.0]),
                            0.0,
                        ),
                    ],
                    a,
                    b,
                })
            }
            Control::Tmd(t) => {
                t.validate()?;
                let (mt, ct, kt) = (t.mass_kg, t.damping_n_s_per_m, t.stiffness_n_per_m);
                // The TMD mass is driven through its link only (a_g on the main mass alone,
                // docs/model.md §7), so z is measured like u and the link force is kt(z−u)+ct(ż−u̇).
                #[rustfmt::skip]
                let a = DMatrix::from_row_slice(4, 4, &[
                    0.0, 1.0, 0.0, 0.0,
                    -(k + kt) / m, -(c + ct) / m, kt / m, ct / m,
                    0.0, 0.0, 0.0, 1.0,
                    kt / mt, ct / mt, -kt / mt, -ct / mt,
                ]);
                let b = DVector::from_row_slice(&[0.0, -1.0, 0.0, 0.0]);
                Ok(Self {
                    outputs: vec![
                        (Output::U, unit(4, 0), 0.0),
                        (Output::V, unit(4, 1), 0.0),
                        (
                            Output::AAbs,
                            DVector::from_row_slice(&[
                                -(k + kt) / m,
                                -(c + ct) / m,
                                kt / m,
                                ct / m,
                            ]),
                            0.0,
                        ),
                        (Output::Z, unit(4, 2), 0.0),
                        (
                            Output::ForceTmd,
                            DVector::from_row_slice(&[-kt, -ct, kt, ct]),
                            0.0,
                        ),
                    ],
                    a,
                    b,
                })
            }
        }
    }

    /// Names of the outputs, in column order of [`TimeHistory`].
    pub fn output_names(&self) -> Vec<&'static str> {
        self.outputs.iter().map(|o| o.0.name()).collect()
    }
}

impl<O: OutputKind> LinearModel<O> {
    /// The model ẋ = A x + B a_g with outputs y_k = c_k·x + d_k a_g (`outputs`: (kind, c_k,
    /// d_k)); `a` square, `b` and every c_k as long as it.
    pub fn from_parts(
        a: DMatrix<f64>,
        b: DVector<f64>,
        outputs: Vec<(O, DVector<f64>, f64)>,
    ) -> Self {
        debug_assert!(a.is_square() && b.len() == a.nrows());
        debug_assert!(outputs.iter().all(|o| o.1.len() == a.nrows()));
        Self { a, b, outputs }
    }

    /// The state matrix A.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// Every output's complex response to a unit ground acceleration at ω:
    /// c (iωI − A)⁻¹ b + d (an independent path to the stationary RMS, σ² = ∫₀^∞ |H|² S dω).
    pub fn frequency_response(&self, omega_rad_per_s: f64) -> Result<Vec<nalgebra::Complex<f64>>> {
        use nalgebra::Complex;
        let n = self.states();
        let m = DMatrix::from_fn(n, n, |i, j| {
            let diag = if i == j {
                Complex::new(0.0, omega_rad_per_s)
            } else {
                Complex::default()
            };
            diag - Complex::from(self.a[(i, j)])
        });
        let b = self.b.map(Complex::from);
        let x = m.lu().solve(&b).ok_or_else(|| {
            Error::Numerical(format!("(iωI − A) is singular at ω = {omega_rad_per_s}"))
        })?;
        Ok(self
            .outputs
            .iter()
            .map(|(_, c, d)| c.map(Complex::from).dot(&x) + Complex::from(*d))
            .collect())
    }

    /// The outputs, in column order of [`TimeHistory`] and of the stationary RMS.
    pub fn outputs(&self) -> Vec<O> {
        self.outputs.iter().map(|o| o.0).collect()
    }

    /// Where `output` is among the outputs ([`Error::NoOutput`] if this control has none).
    pub fn index(&self, output: O) -> Result<usize> {
        self.outputs
            .iter()
            .position(|o| o.0 == output)
            .ok_or_else(|| Error::NoOutput {
                output: output.label(),
            })
    }

    /// Number of states.
    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// Exact stationary RMS of every output under white-noise ground acceleration with
    /// one-sided density S0 in the convention of Eq. 36 (σ² = ∫₀^∞ |H(iω)|² S0 dω, ω in rad/s;
    /// a discrete white sequence of variance σ_a² at spacing Δ has S0 = σ_a² Δ/π).
    pub fn stationary_rms(&self, s0: f64) -> Result<Vec<f64>> {
        check::positive("s0", s0)?;
        let q = &self.b * self.b.transpose() * (PI * s0);
        let sigma = stationary_covariance(&self.a, &q).map_err(|detail| Error::Unstable {
            system: "linear model",
            detail,
        })??;
        Ok(self
            .outputs
            .iter()
            .map(|(_, c, d)| {
                // A direct feed-through of white noise has infinite variance; all outputs here
                // have d = 0.
                debug_assert!(*d == 0.0);
                (c.transpose() * &sigma * c)[0].max(0.0).sqrt()
            })
            .collect())
    }

    /// Exact stationary RMS of every output under a ground spectrum in physical units
    /// ([`GroundSpectrum`]), by the Lyapunov equation of the model with the Kanai–Tajimi filter
    /// appended when asked for.
    pub fn stationary_rms_under(&self, g: &GroundSpectrum) -> Result<Vec<f64>> {
        let (s0, wg, xg) = match *g {
            GroundSpectrum::WhiteNoise { s0 } => return self.stationary_rms(s0),
            GroundSpectrum::KanaiTajimi {
                s0,
                ground_frequency_rad_per_s,
                ground_damping,
            } => (s0, ground_frequency_rad_per_s, ground_damping),
        };
        check::positive("s0", s0)?;
        check::positive("ground_frequency_rad_per_s", wg)?;
        check::open_closed("ground_damping", xg, 0.0, 10.0)?;
        let (a, b) = crate::spectrum::kanai_tajimi_augmented(&self.a, &self.b, wg, xg);
        let q = &b * b.transpose() * (PI * s0);
        let sigma = stationary_covariance(&a, &q).map_err(|detail| Error::Unstable {
            system: "linear model",
            detail,
        })??;
        let n = self.a.nrows();
        Ok(self
            .outputs
            .iter()
            .map(|(_, c, _)| {
                let c = c.clone().resize_vertically(n + 2, 0.0);
                (c.transpose() * &sigma * c)[0].max(0.0).sqrt()
            })
            .collect())
    }

    /// First-order-hold discretisation at step `dt_s`: x_{k+1} = Φ x_k + Γ1 a_k + Γ2 (a_{k+1} − a_k)/dt,
    /// from the exponential of [[A, B, 0], [0, 0, 1], [0, 0, 0]]·dt.
    pub fn discretise(&self, dt_s: f64) -> Result<Discrete> {
        check::positive("dt_s", dt_s)?;
        let n = self.states();
        let mut m = DMatrix::<f64>::zeros(n + 2, n + 2);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * dt_s));
        for i in 0..n {
            m[(i, n)] = self.b[i] * dt_s;
        }
        m[(n, n + 1)] = dt_s;
        let e = m.exp();
        let phi = e.view((0, 0), (n, n)).into_owned();
        let g1 = e.view((0, n), (n, 1)).column(0).into_owned();
        let g2 = e.view((0, n + 1), (n, 1)).column(0).into_owned();
        if phi
            .iter()
            .chain(g1.iter())
            .chain(g2.iter())
            .any(|v| !v.is_finite())
        {
            return Err(Error::Numerical(
                "matrix exponential of the discretisation".into(),
            ));
        }
        Ok(Discrete { dt_s, phi, g1, g2 })
    }

    /// Response from rest to the ground acceleration sampled every `dt_s` (linear between
    /// samples), exact up to round-off. Column k of the result is output k at every sample.
    pub fn simulate(
        &self,
        dt_s: f64,
        ground_acceleration_m_per_s2: &[f64],
    ) -> Result<TimeHistory<O>> {
        let x0 = DVector::<f64>::zeros(self.states());
        Ok(self
            .simulate_from(dt_s, ground_acceleration_m_per_s2, &x0)?
            .0)
    }

    /// [`LinearModel::simulate`] from the state `x0` at the first sample; also returns the state
    /// at the last sample, so that a record can be run in pieces (with other matrices each) and
    /// give the same history as in one: a piece ending at sample k and the next starting there
    /// share that sample.
    pub fn simulate_from(
        &self,
        dt_s: f64,
        ground_acceleration_m_per_s2: &[f64],
        x0: &DVector<f64>,
    ) -> Result<(TimeHistory<O>, DVector<f64>)> {
        let ag = ground_acceleration_m_per_s2;
        if x0.len() != self.states() {
            return Err(Error::OutOfRange {
                name: "x0",
                value: x0.len() as f64,
                allowed: format!("{} states", self.states()),
            });
        }
        if let Some((i, v)) = ag.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::OutOfRange {
                name: "ground_acceleration_m_per_s2",
                value: *v,
                allowed: format!("finite numbers (sample {i})"),
            });
        }
        let d = self.discretise(dt_s)?;
        let mut x = x0.clone();
        let mut columns = vec![Vec::with_capacity(ag.len()); self.outputs.len()];
        for k in 0..ag.len() {
            for (col, (_, c, dd)) in columns.iter_mut().zip(&self.outputs) {
                col.push(c.dot(&x) + dd * ag[k]);
            }
            if k + 1 < ag.len() {
                x = &d.phi * &x + &d.g1 * ag[k] + &d.g2 * ((ag[k + 1] - ag[k]) / dt_s);
            }
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical("time history became non-finite".into()));
        }
        Ok((
            TimeHistory {
                dt_s,
                outputs: self.outputs(),
                columns,
            },
            x,
        ))
    }
}

/// The discrete (first-order-hold) form of a [`LinearModel`].
#[derive(Debug, Clone, PartialEq)]
pub struct Discrete {
    /// Step. s.
    pub dt_s: f64,
    /// Φ = e^{A dt}.
    pub phi: DMatrix<f64>,
    /// Γ1 = ∫₀^dt e^{Aτ} dτ B.
    pub g1: DVector<f64>,
    /// Γ2 = ∫₀^dt e^{Aτ}(dt − τ) dτ B (coefficient of the input slope).
    pub g2: DVector<f64>,
}

/// Sampled outputs of a simulation.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(bound = "")]
pub struct TimeHistory<O: OutputKind = Output> {
    /// Sample spacing. s.
    pub dt_s: f64,
    /// The outputs, one per column (written as their names, `names` in JSON).
    #[serde(rename = "names", serialize_with = "output_names")]
    pub outputs: Vec<O>,
    /// Output samples, one column per name.
    pub columns: Vec<Vec<f64>>,
}

fn output_names<O: OutputKind, S: serde::Serializer>(
    outputs: &[O],
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.collect_seq(outputs.iter().map(|o| o.label()))
}

impl<O: OutputKind> TimeHistory<O> {
    /// Samples of `output` ([`Error::NoOutput`] if the model has none).
    pub fn output(&self, output: O) -> Result<&[f64]> {
        self.outputs
            .iter()
            .position(|o| *o == output)
            .map(|i| self.columns[i].as_slice())
            .ok_or_else(|| Error::NoOutput {
                output: output.label(),
            })
    }

    /// Samples of u, the structure's displacement (every model's first output). m.
    pub fn u_m(&self) -> &[f64] {
        &self.columns[0]
    }

    /// RMS of `output` over samples `from..` (0 when there are none).
    pub fn rms(&self, output: O, from: usize) -> Result<f64> {
        Ok(crate::signal::rms(
            self.output(output)?.get(from..).unwrap_or_default(),
        ))
    }

    /// Peak |value| of `output`.
    pub fn peak(&self, output: O) -> Result<f64> {
        Ok(crate::signal::peak(self.output(output)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rms::{Method, System, sigmas};
    use crate::spectrum::Spectrum;

    #[test]
    fn a_record_run_in_pieces_is_the_record_run_at_once() {
        // Two pieces that share their boundary sample, the state carried across: the same
        // history to round-off (both are the same products of Φ, Γ1 and Γ2).
        let s = Structure {
            mass_kg: 1.0e4,
            stiffness_n_per_m: 4.0e5,
            damping_ratio: 0.02,
        };
        let dev = PidDevice {
            count: 2,
            inertance_kg: 300.0,
            damping_n_s_per_m: 150.0,
            stiffness_n_per_m: 0.0,
            series_stiffness_n_per_m: 3.0e4,
        };
        let m = LinearModel::new(&s, &Control::Pid(dev)).unwrap();
        let ag: Vec<f64> = (0..3000)
            .map(|k| (0.013 * k as f64).sin() + 0.3 * (0.071 * k as f64).cos())
            .collect();
        let whole = m.simulate(0.002, &ag).unwrap();
        let x0 = DVector::zeros(4);
        let (a, x1) = m.simulate_from(0.002, &ag[..=1700], &x0).unwrap();
        let (b, _) = m.simulate_from(0.002, &ag[1700..], &x1).unwrap();
        let u = whole.u_m();
        let (ua, ub) = (a.u_m(), b.u_m());
        let scale = u.iter().fold(0.0_f64, |p, v| p.max(v.abs()));
        for k in 0..ag.len() {
            let piece = if k < 1700 { ua[k] } else { ub[k - 1700] };
            assert!((piece - u[k]).abs() <= 1e-12 * scale, "sample {k}");
        }
        assert!(m.simulate_from(0.002, &ag, &DVector::zeros(3)).is_err());
    }

    #[test]
    fn kanai_tajimi_in_physical_units_scales_the_non_dimensional_rms() {
        // σ_u² = ∫ |H|² S dω; with ω = ω_s α and H_phys = H_nd/ω_s², σ_u,phys² = S0/ω_s³ σ_nd²
        // (the non-dimensional σ at ω = 1, S0 = 1). White noise has its closed form π S0/(4ξω³).
        let s = Structure {
            mass_kg: 2.0e5,
            stiffness_n_per_m: 2.0e5 * (2.0 * PI * 0.7_f64).powi(2),
            damping_ratio: 0.05,
        };
        let w = s.omega_rad_per_s();
        let m = LinearModel::new(&s, &Control::None).unwrap();
        let s0 = 3e-3;
        let white = m
            .stationary_rms_under(&GroundSpectrum::WhiteNoise { s0 })
            .unwrap()[0];
        let exact = (PI * s0 / (4.0 * 0.05 * w.powi(3))).sqrt();
        assert!((white / exact - 1.0).abs() < 1e-10, "{white} {exact}");
        let kt = m
            .stationary_rms_under(&GroundSpectrum::KanaiTajimi {
                s0,
                ground_frequency_rad_per_s: 1.3 * w,
                ground_damping: 0.45,
            })
            .unwrap()[0];
        let (nd, _) = sigmas(
            &System::Sdof { xi1: 0.05 },
            &Spectrum::KanaiTajimi {
                ground_damping: 0.45,
                frequency_ratio: 1.3,
            },
            Method::Quadrature,
        )
        .unwrap();
        let expected = (s0 / w.powi(3)).sqrt() * nd;
        assert!((kt / expected - 1.0).abs() < 1e-8, "{kt} {expected}");
    }
}
