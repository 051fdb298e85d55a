//! Parameter maps of γ_U (Figs. 6–7): γ_U over a log-spaced grid of (μ, ξ2, δ) with δ = δ2 at a
//! fixed δ1 (Fig. 6) or δ = δ1 at a fixed δ2 (Fig. 7). Grid points are independent and are
//! evaluated in parallel with rayon; the output order is deterministic.

use crate::rms::{self, Method, System};
use crate::{PidParams, Result, Spectrum, check};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Which third axis the map spans, and the value of the parameter held fixed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThirdAxis {
    /// Fig. 6: the axis is δ2, with δ1 fixed at the given value (paper: 0.1).
    Delta2 {
        /// The fixed δ1.
        delta1: f64,
    },
    /// Fig. 7: the axis is δ1, with δ2 fixed at the given value (paper: 0.01).
    Delta1 {
        /// The fixed δ2.
        delta2: f64,
    },
}

impl ThirdAxis {
    /// Column name of the third axis.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Delta2 { .. } => "delta2",
            Self::Delta1 { .. } => "delta1",
        }
    }

    /// The parameter held fixed: its name and value.
    pub fn fixed(&self) -> (&'static str, f64) {
        match *self {
            Self::Delta2 { delta1 } => ("delta1", delta1),
            Self::Delta1 { delta2 } => ("delta2", delta2),
        }
    }

    /// The paper's figure this axis draws: 6 (δ2) or 7 (δ1).
    pub fn figure(&self) -> u8 {
        match self {
            Self::Delta2 { .. } => 6,
            Self::Delta1 { .. } => 7,
        }
    }
}

/// A map to compute.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MapSpec {
    /// The third axis and the fixed parameter.
    pub axis: ThirdAxis,
    /// Inherent damping ratio ξ1 (paper: 0.02, and 0.05 in Fig. 7b/d/f).
    pub xi1: f64,
    /// Points per axis (the grid has points³ entries).
    pub points: usize,
    /// Lower end of every axis (paper: 0.01).
    pub lo: f64,
    /// Upper end of every axis (paper: 1).
    pub hi: f64,
    /// Ground-motion spectrum (the paper's maps use white noise).
    pub spectrum: Spectrum,
}

impl MapSpec {
    /// The paper's ranges 0.01 ≤ μ, ξ2, δ ≤ 1 under white noise.
    pub fn paper(axis: ThirdAxis, xi1: f64, points: usize) -> Self {
        Self {
            axis,
            xi1,
            points,
            lo: 0.01,
            hi: 1.0,
            spectrum: Spectrum::WhiteNoise,
        }
    }

    /// The log-spaced values of each axis.
    pub fn axis_values(&self) -> Vec<f64> {
        let n = self.points;
        (0..n)
            .map(|i| {
                if n == 1 {
                    self.lo
                } else {
                    self.lo * (self.hi / self.lo).powf(i as f64 / (n - 1) as f64)
                }
            })
            .collect()
    }
}

/// One grid point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MapPoint {
    /// μ.
    pub mu: f64,
    /// ξ2.
    pub xi2: f64,
    /// δ2 (Fig. 6) or δ1 (Fig. 7).
    pub delta: f64,
    /// γ_U.
    pub gamma_u: f64,
}

/// Computes γ_U on the grid, ordered by (δ, ξ2, μ) with μ fastest.
pub fn gamma_u_map(spec: &MapSpec) -> Result<Vec<MapPoint>> {
    check::open_closed("points", spec.points as f64, 0.0, 1000.0)?;
    check::open_closed("lo", spec.lo, 0.0, 100.0)?;
    check::open_closed("hi", spec.hi, spec.lo, 100.0)?;
    check::open_closed("xi1", spec.xi1, 0.0, 1.0)?;
    let (fixed_name, fixed) = spec.axis.fixed();
    check::open_closed(fixed_name, fixed, 0.0, 100.0)?;
    let v = spec.axis_values();
    let n = v.len();
    let (sigma_u0, _) = rms::sigmas(
        &System::Sdof { xi1: spec.xi1 },
        &spec.spectrum,
        Method::Lyapunov,
    )?;
    (0..n * n * n)
        .into_par_iter()
        .map(|i| {
            let (mu, xi2, delta) = (v[i % n], v[(i / n) % n], v[i / (n * n)]);
            let (delta1, delta2) = match spec.axis {
                ThirdAxis::Delta2 { delta1 } => (delta1, delta),
                ThirdAxis::Delta1 { delta2 } => (delta, delta2),
            };
            let p = PidParams {
                mu,
                xi1: spec.xi1,
                xi2,
                delta1,
                delta2,
            };
            let (su, _) = rms::sigmas(&System::Pid(p), &spec.spectrum, Method::Lyapunov)?;
            Ok(MapPoint {
                mu,
                xi2,
                delta,
                gamma_u: su / sigma_u0,
            })
        })
        .collect()
}

/// The map as CSV with a header `mu,xi2,<delta1|delta2>,gamma_u`.
pub fn to_csv(spec: &MapSpec, points: &[MapPoint]) -> String {
    let mut s = format!("mu,xi2,{},gamma_u\n", spec.axis.name());
    for p in points {
        let _ = writeln!(
            s,
            "{:.6e},{:.6e},{:.6e},{:.9e}",
            p.mu, p.xi2, p.delta, p.gamma_u
        );
    }
    s
}

/// The lowest γ_U of a map (`None` when it is empty).
pub fn lowest(points: &[MapPoint]) -> Option<MapPoint> {
    points
        .iter()
        .min_by(|x, y| x.gamma_u.total_cmp(&y.gamma_u))
        .copied()
}

/// The files [`write`] made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapFiles {
    /// `fig<N>_gamma_u.csv`: every point ([`to_csv`]).
    pub csv: std::path::PathBuf,
    /// `fig<N>_gamma_u_by_<axis>.svg`: one figure per axis, five slices of it (the values
    /// nearest 0.01, 0.03, 0.1, 0.3 and 1) as heat maps of the other two, as in the paper.
    pub svg: Vec<std::path::PathBuf>,
}

/// Writes a map computed by [`gamma_u_map`] into `dir` (which must exist) as CSV and SVG.
pub fn write(
    dir: &std::path::Path,
    spec: &MapSpec,
    points: &[MapPoint],
) -> std::result::Result<MapFiles, pidlab_plot::Error> {
    let fig = spec.axis.figure();
    let csv = dir.join(format!("fig{fig}_gamma_u.csv"));
    std::fs::write(&csv, to_csv(spec, points)).map_err(|source| pidlab_plot::Error::Io {
        path: csv.display().to_string(),
        source,
    })?;
    let v = spec.axis_values();
    let n = v.len();
    let nearest = |target: f64| {
        (0..n)
            .min_by(|&i, &j| {
                (v[i].ln() - target.ln())
                    .abs()
                    .total_cmp(&(v[j].ln() - target.ln()).abs())
            })
            .unwrap_or(0)
    };
    let picks: Vec<usize> = [0.01, 0.03, 0.1, 0.3, 1.0].map(nearest).to_vec();
    let third = spec.axis.name();
    let (fixed_name, fixed) = spec.axis.fixed();
    let at = |imu: usize, ixi: usize, id: usize| points[id * n * n + ixi * n + imu].gamma_u;
    let mut svg = Vec::new();
    for (slice, (x_label, y_label)) in [
        ("mu", ("xi2", third)),
        ("xi2", ("mu", third)),
        (third, ("mu", "xi2")),
    ] {
        let panels: Vec<pidlab_plot::Panel> = picks
            .iter()
            .map(|&k| pidlab_plot::Panel {
                title: format!("{slice} = {:.3}", v[k]),
                xs: v.clone(),
                ys: v.clone(),
                values: (0..n * n)
                    .map(|c| {
                        let (i, j) = (c % n, c / n);
                        match slice {
                            "mu" => at(k, i, j),
                            "xi2" => at(i, k, j),
                            _ => at(i, j, k),
                        }
                    })
                    .collect(),
                labels: Vec::new(),
            })
            .collect();
        let path = dir.join(format!("fig{fig}_gamma_u_by_{slice}.svg"));
        pidlab_plot::heatmaps(
            &path,
            &pidlab_plot::Axes {
                title: format!(
                    "gamma_u, Fig. {fig} (xi1 = {}, {fixed_name} = {fixed})",
                    spec.xi1
                ),
                x_label: x_label.to_string(),
                y_label: y_label.to_string(),
                log_x: true,
                log_y: true,
            },
            "gamma_u",
            &panels,
        )?;
        svg.push(path);
    }
    Ok(MapFiles { csv, svg })
}
