//! A calibration grid extended until the predictions it will serve lie inside it
//! (`pidlab calibrate --cover`, docs/calibration.md §1).
//!
//! Each served prediction (a stationary spectrum, or a ground record with its stroke's kind)
//! is made with the calibration; while some prediction has more than
//! [`crate::calibration::ABOVE_GRID_LIMIT`] of its weight outside the calibrated amplitudes
//! (below and above together), each end it passes by more than half the limit is extended, by
//! doubling (halving) the grid's outermost amplitude, past the amplitude that leaves half the
//! limit beyond it, and the grid is calibrated again (the whole grid: its points share
//! one settled bed and one time step, taken at the grid's most demanding point). The
//! predictions change with the calibration, so this is iterated.

use crate::calibration::{ABOVE_GRID_LIMIT, Calibration, Error, calibrate};
use crate::linearise::{Pid, Stroke, calibrated_history, pid_of, stochastic};
use pidlab_model::ground::Record;
use pidlab_model::history::GroundSpectrum;
use pidlab_validate::report::Grid;
use serde::Serialize;

/// Step at which a record is sampled for a prediction made before any DEM run (the cover's,
/// the check's pre-flight): the record as the DEM will read it (linear between its samples),
/// at 1 ms, enough for the stroke's RMS to a fraction of a per cent at these frequencies
/// (≤ 5 Hz: ≥ 200 samples a cycle). s.
pub const SAMPLE_DT_S: f64 = 1e-3;

/// `record` at [`SAMPLE_DT_S`] over its first `duration_s`. m/s².
pub fn sampled(record: &Record, duration_s: f64) -> Vec<f64> {
    let n = (duration_s / SAMPLE_DT_S).round() as usize;
    (0..n).map(|k| record.at(k as f64 * SAMPLE_DT_S)).collect()
}

/// A prediction the calibration will serve.
#[derive(Debug, Clone, PartialEq)]
pub enum Served {
    /// The stationary response to a spectrum (`model rms`, `design`).
    Stationary {
        /// What it is, for the report.
        label: String,
        /// The ground spectrum.
        spectrum: GroundSpectrum,
    },
    /// The response to a ground record (`compare --calibration`).
    Record {
        /// What it is, for the report.
        label: String,
        /// How the stroke is distributed (a harmonic motion's is a sinusoid).
        stroke: Stroke,
        /// Sample spacing. s.
        dt_s: f64,
        /// The ground acceleration. m/s².
        ag_m_per_s2: Vec<f64>,
    },
}

impl Served {
    /// The first `count` records of the index at `index`, each scaled to every peak of
    /// `peaks_m_per_s2` (a random stroke on each).
    pub fn from_records(
        index: &std::path::Path,
        count: usize,
        peaks_m_per_s2: &[f64],
    ) -> Result<Vec<Served>, Error> {
        if let Some(bad) = peaks_m_per_s2.iter().find(|x| x.is_nan() || **x <= 0.0) {
            return Err(Error::OutOfRange {
                key: "peaks_m_per_s2",
                value: bad.to_string(),
                allowed: "> 0 (m/s²)".into(),
            });
        }
        let mut out = Vec::new();
        for (id, _, rec) in crate::records::read_records(index, count)? {
            for &peak in peaks_m_per_s2 {
                let r = rec.clone().scaled_to_peak(peak)?;
                out.push(Served::Record {
                    label: format!("{id} × {peak} m/s²"),
                    stroke: Stroke::Gaussian,
                    dt_s: SAMPLE_DT_S,
                    ag_m_per_s2: sampled(&r, r.duration_s()),
                });
            }
        }
        Ok(out)
    }

    /// What a coupled scene asks of the calibration: the stationary response to its white
    /// noise or Kanai–Tajimi spectrum, else the response to its record over its duration (a
    /// sinusoidal stroke for a harmonic motion). `label` names it.
    pub fn from_scene(
        label: String,
        loaded: &pidlab_scene::LoadedScene,
        valid: &pidlab_scene::ValidScene,
    ) -> Result<Served, Error> {
        if let Some(spectrum) = pidlab_scene::stationary_spectrum(loaded, valid) {
            return Ok(Served::Stationary { label, spectrum });
        }
        let Some(rec) = &valid.record else {
            return Err(Error::NoMotion {
                file: loaded.file.clone(),
            });
        };
        let harmonic = loaded
            .scene
            .excitation
            .as_ref()
            .is_some_and(|e| e.kind == pidlab_scene::ExcitationKind::Harmonic);
        Ok(Served::Record {
            label,
            stroke: if harmonic {
                Stroke::Harmonic
            } else {
                Stroke::Gaussian
            },
            dt_s: SAMPLE_DT_S,
            ag_m_per_s2: sampled(rec, valid.duration_s),
        })
    }
}

impl Served {
    /// [`Served::from_scene`] of a scene that must describe the device, particles, material,
    /// cavity and structure of the calibration `meta` is of ([`Error::OtherDevice`] when not).
    pub fn from_scene_of(
        meta: &crate::calibration::Meta,
        loaded: &pidlab_scene::LoadedScene,
        valid: &pidlab_scene::ValidScene,
    ) -> Result<Served, Error> {
        use crate::compatible::{Aspects, differences_from};
        let differences = differences_from(meta, loaded, valid, Aspects::ALL);
        if !differences.is_empty() {
            return Err(Error::OtherDevice {
                made_on: meta.scene_file.clone(),
                scene: loaded.file.clone(),
                differences,
            });
        }
        Self::from_scene(loaded.file.clone(), loaded, valid)
    }

    fn label(&self) -> &str {
        match self {
            Served::Stationary { label, .. } | Served::Record { label, .. } => label,
        }
    }
}

/// Where one served prediction lies against the final grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coverage {
    /// The prediction.
    pub label: String,
    /// Its stroke RMS. m.
    pub sigma_xd_m: f64,
    /// Its weight below the calibrated amplitudes.
    pub weight_below_grid: f64,
    /// Its weight above them.
    pub weight_above_grid: f64,
}

/// The extended calibration and how it got there.
#[derive(Debug, Clone, PartialEq)]
pub struct Covered {
    /// The calibration on the final grid.
    pub calibration: Calibration,
    /// The amplitudes of every grid tried, the first the one asked for. m.
    pub grids_m: Vec<Vec<f64>>,
    /// Each served prediction against the final grid.
    pub coverage: Vec<Coverage>,
}

/// Most grids tried before giving up (each is a whole calibration).
pub const MAX_ROUNDS: usize = 6;

/// How far beyond the reach an extended end is put: 10 %.
pub const REACH_MARGIN: f64 = 1.1;

/// One served prediction with a calibration: (σ_xd, below, above, the amplitudes below and
/// above which it leaves half the limit: the grid's needed ends).
fn predict(pid: &Pid, cal: &Calibration, s: &Served) -> Result<(f64, f64, f64, f64, f64), Error> {
    let half = 0.5 * ABOVE_GRID_LIMIT;
    match s {
        Served::Stationary { spectrum, .. } => {
            let r = stochastic(pid, cal, spectrum)?;
            let c = r.coefficients;
            Ok((
                r.sigma_xd_m,
                c.weight_below_grid,
                c.weight_above_grid,
                crate::rayleigh::reach_below_m(r.sigma_xd_m, half),
                crate::rayleigh::reach_above_m(r.sigma_xd_m, half),
            ))
        }
        Served::Record {
            stroke,
            dt_s,
            ag_m_per_s2,
            ..
        } => {
            let h = calibrated_history(pid, cal, *stroke, *dt_s, ag_m_per_s2)?;
            let c = h.coefficients;
            Ok((
                h.sigma_xd_m,
                c.weight_below_grid,
                c.weight_above_grid,
                h.reach_below_m(half),
                h.reach_above_m(half),
            ))
        }
    }
}

/// Rounds up (`up`) or down to two significant digits, as the default grid's amplitudes are.
fn round2(v: f64, up: bool) -> f64 {
    let e = 10f64.powf(v.abs().log10().floor() - 1.0);
    if up {
        (v / e).ceil() * e
    } else {
        (v / e).floor() * e
    }
}

/// Calibrates `grid` and extends its amplitudes until every `served` prediction has at least
/// 1 − [`ABOVE_GRID_LIMIT`] of its weight inside them. An end is extended by doubling (or
/// halving) from the grid's last amplitude, the default grid's spacing, until it passes the
/// reach. `grid_started` is called with each grid before it runs, `progress` per point run.
pub fn cover(
    loaded: &pidlab_scene::LoadedScene,
    valid: &pidlab_scene::ValidScene,
    grid: &Grid,
    seeds: &[u64],
    served: &[Served],
    grid_started: &dyn Fn(&Grid),
    progress: &dyn pidlab_validate::Watch,
) -> Result<Covered, Error> {
    let mut amps = grid.amplitudes_m.clone();
    let mut grids_m = Vec::new();
    for _ in 0..MAX_ROUNDS {
        grids_m.push(amps.clone());
        let g = Grid::new(grid.frequencies_hz.clone(), amps.clone(), grid.cycles)?;
        grid_started(&g);
        let cal = calibrate(loaded, valid, &g, seeds, progress)?;
        let pid = pid_of(&cal)?;
        let mut coverage = Vec::with_capacity(served.len());
        // The amplitudes the grid must reach: (lowest, highest).
        let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
        for s in served {
            let (sigma, below, above, reach_lo, reach_hi) = predict(&pid, &cal, s)?;
            coverage.push(Coverage {
                label: s.label().to_string(),
                sigma_xd_m: sigma,
                weight_below_grid: below,
                weight_above_grid: above,
            });
            if below + above > ABOVE_GRID_LIMIT {
                // Half the limit beyond each end the prediction reaches past.
                if below > 0.5 * ABOVE_GRID_LIMIT {
                    lo = lo.min(reach_lo);
                }
                if above > 0.5 * ABOVE_GRID_LIMIT {
                    hi = hi.max(reach_hi);
                }
            }
        }
        // A tenth beyond the reach: the predictions move a little with the grid that serves
        // them, and without a margin each round would add a point a few per cent further.
        let (lo, hi) = (lo / REACH_MARGIN, hi * REACH_MARGIN);
        let mut next = amps.clone();
        while next[next.len() - 1] < hi {
            let top = next[next.len() - 1];
            // Doubling, unless that would overshoot the reach by half again: then the reach
            // itself (a stroke far past what is served costs DEM runs and can stop on the
            // overlap guard).
            next.push(if 2.0 * top > 1.5 * hi {
                round2(hi, true)
            } else {
                round2(2.0 * top, true)
            });
        }
        while next[0] > lo {
            let bottom = next[0];
            next.insert(
                0,
                if 0.5 * bottom < lo / 1.5 {
                    round2(lo, false)
                } else {
                    round2(0.5 * bottom, false)
                },
            );
        }
        if next == amps {
            return Ok(Covered {
                calibration: cal,
                grids_m,
                coverage,
            });
        }
        amps = next;
    }
    Err(Error::NotCovered {
        rounds: MAX_ROUNDS,
        tried_m: grids_m,
        predictions: served.iter().map(|s| s.label().to_string()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_end_is_rounded_outward_to_two_digits() {
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
        assert!(close(round2(5.289e-3, true), 5.3e-3));
        assert!(close(round2(3.31e-4, false), 3.3e-4));
    }
}
