//! The calibrated model held against the coupled DEM: for each excitation (the scene's own,
//! harmonic steps, white noise, Kanai–Tajimi, recorded motions at given intensities) and each
//! seed (packing, and the synthetic motions' realisation), the DEM-coupled run against the
//! linear SDOF-PID with the calibrated particles (time-domain equivalent linearisation on the
//! record that ran), with the paper's coefficients, and the uncontrolled structure.

use crate::calibration::{Calibration, Error};
use crate::linearise::{Stroke, calibrated_history, pid_of};
use pidlab_scene::LoadedScene;
use pidlab_validate::coupled::{self, Identified};
use pidlab_validate::identify::{Estimate, mean_ci95};
use rayon::prelude::*;
use serde::Serialize;

/// The calibrated model must match the DEM's u_rms within this (the design tolerance:
/// an engineer sizes a damper on it).
pub const TOLERANCE: f64 = 0.10;

/// One excitation to hold the model against: the scene keys that make it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// What it is, for the table (`harmonic α = 0.9`, `white-noise`, `01-a × 2 m/s²`).
    pub label: String,
    /// The kind of motion (`harmonic`, `white-noise`, `kanai-tajimi`, `record`).
    pub kind: String,
    /// Its peak ground acceleration. m/s².
    pub peak_m_per_s2: Option<f64>,
    /// The `--set` overrides that make the scene run it.
    pub sets: Vec<String>,
}

impl Case {
    /// A harmonic step at α × the structure frequency (the scene's peak).
    pub fn harmonic(alpha: f64, structure_hz: f64) -> Self {
        Self {
            label: format!("harmonic α = {alpha:.2}"),
            kind: "harmonic".into(),
            peak_m_per_s2: None,
            sets: vec![
                "excitation.kind=\"harmonic\"".into(),
                format!("excitation.frequency_hz={:e}", alpha * structure_hz),
            ],
        }
    }

    /// The scene's white noise or Kanai–Tajimi (its peak and cut-off).
    pub fn synthetic(kind: &str) -> Self {
        Self {
            label: kind.into(),
            kind: kind.into(),
            peak_m_per_s2: None,
            sets: vec![format!("excitation.kind=\"{kind}\"")],
        }
    }

    /// A recorded motion scaled to `peak_m_per_s2`.
    pub fn record(id: &str, path: &std::path::Path, peak_m_per_s2: f64) -> Self {
        Self {
            label: format!("{id} × {peak_m_per_s2} m/s²"),
            kind: "record".into(),
            peak_m_per_s2: Some(peak_m_per_s2),
            sets: vec![
                "excitation.kind=\"record\"".into(),
                // A TOML basic string (JSON's escapes are TOML's).
                format!(
                    "excitation.path={}",
                    serde_json::Value::String(path.display().to_string())
                ),
                format!("excitation.peak_m_per_s2={peak_m_per_s2:e}"),
            ],
        }
    }
}

/// One excitation's comparison: means over the seeds, the DEM's with its 95 % interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckRow {
    /// The excitation.
    pub case: Case,
    /// Seeds run.
    pub seeds: Vec<u64>,
    /// Simulated time. s.
    pub duration_s: f64,
    /// u_rms of the DEM over the seeds. m.
    pub u_rms_dem_m: Estimate,
    /// Peak |u| of the DEM over the seeds. m.
    pub u_peak_dem_m: Estimate,
    /// u_rms of the calibrated model (mean over the seeds' records). m.
    pub u_rms_calibrated_m: f64,
    /// Peak |u| of the calibrated model. m.
    pub u_peak_calibrated_m: f64,
    /// u_rms with the paper's coefficients. m.
    pub u_rms_paper_m: f64,
    /// Peak |u| with the paper's coefficients. m.
    pub u_peak_paper_m: f64,
    /// u_rms of the uncontrolled structure. m.
    pub u_rms_uncontrolled_m: f64,
    /// Peak |u| of the uncontrolled structure. m.
    pub u_peak_uncontrolled_m: f64,
    /// u_rms with the flywheel's inertance only (no particle coefficients): what the particles'
    /// coefficients change. m.
    pub u_rms_inertance_only_m: f64,
    /// Calibrated u_rms over the DEM's, per seed, mean and interval.
    pub calibrated_over_dem: Estimate,
    /// |calibrated/DEM − 1| ≤ [`TOLERANCE`].
    pub within_tolerance: bool,
    /// The calibrated c_eq the equivalent linearisation settled on (mean over seeds). N s/m.
    pub c_eq_n_s_per_m: f64,
    /// The stroke RMS it settled on. m.
    pub sigma_xd_m: f64,
    /// The stroke left the calibrated amplitudes (clamped) for some seed.
    pub clamped: bool,
    /// Why the DEM did not finish this excitation for some seed (the overlap guard, say): its
    /// numbers are then NaN (null) and the row says so, and the other rows stand.
    pub dem_error: Option<String>,
}

fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// One (case, seed) run: (DEM u_rms, peak; calibrated u_rms, peak; paper u_rms, peak;
/// uncontrolled u_rms, peak; inertance-only u_rms; c_eq, σ_xd, clamped, duration).
type SeedRun = ([f64; 9], f64, f64, bool, f64);

fn run_one(
    loaded: &LoadedScene,
    cal: &Calibration,
    case: &Case,
    seed: u64,
) -> Result<SeedRun, Error> {
    let mut sets = case.sets.clone();
    sets.push(format!("seed={seed}"));
    let variant =
        LoadedScene::from_text(&loaded.text, &loaded.file, loaded.base_dir.clone(), &sets)
            .map_err(|e| Error::Mismatch(e.to_string()))?;
    let valid = variant
        .validate()
        .map_err(|e| Error::Mismatch(e.to_string()))?;
    let (row, series) = coupled::compare(&variant, &valid, Identified::No)?;
    let pid = pid_of(cal)?;
    let kind = if case.kind == "harmonic" {
        Stroke::Harmonic
    } else {
        Stroke::Gaussian
    };
    let h = calibrated_history(&pid, cal, kind, series.dt_s, &series.ag_m_per_s2)?;
    let u_unc = &series.uncontrolled_m;
    Ok((
        [
            row.u_rms_dem_m,
            row.u_peak_dem_m,
            rms(&h.u_m),
            peak(&h.u_m),
            row.u_rms_linear_paper_m,
            row.u_peak_linear_paper_m,
            rms(u_unc),
            peak(u_unc),
            row.u_rms_linear_inertance_only_m,
        ],
        h.coefficients.c_eq_n_s_per_m,
        h.sigma_xd_m,
        h.coefficients.clamped,
        row.duration_s,
    ))
}

/// Every case × seed (in parallel), each case's row. `progress` is called per finished run.
pub fn check(
    loaded: &LoadedScene,
    cal: &Calibration,
    cases: &[Case],
    seeds: &[u64],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<CheckRow>, Error> {
    if loaded.scene.structure.is_none() {
        return Err(Error::Mismatch(format!(
            "{}: the check needs a coupled scene ([structure], drive.kind = \"coupled\")",
            loaded.file
        )));
    }
    let jobs: Vec<(usize, u64)> = (0..cases.len())
        .flat_map(|c| seeds.iter().map(move |&s| (c, s)))
        .collect();
    // Ok(Err(message)): the DEM stopped (its overlap guard, say) and marks its row; Err: a
    // calibration or model failure, an error of the whole check.
    let done: Vec<Result<SeedRun, String>> = jobs
        .par_iter()
        .map(|&(c, s)| {
            let r = match run_one(loaded, cal, &cases[c], s) {
                Ok(r) => Ok(Ok(r)),
                Err(Error::Runs(
                    e @ (pidlab_validate::runs::Error::Coupled { .. }
                    | pidlab_validate::runs::Error::Dem { .. }),
                )) => Ok(Err(format!("{} (seed {s}): {e}", cases[c].label))),
                Err(e) => Err(e),
            };
            progress();
            r
        })
        .collect::<Result<_, Error>>()?;
    let mut rows = Vec::with_capacity(cases.len());
    for (c, case) in cases.iter().enumerate() {
        let results = &done[c * seeds.len()..(c + 1) * seeds.len()];
        if let Some(e) = results.iter().find_map(|r| r.as_ref().err()) {
            let nan = Estimate {
                value: f64::NAN,
                ci95: f64::NAN,
            };
            rows.push(CheckRow {
                case: case.clone(),
                seeds: seeds.to_vec(),
                duration_s: f64::NAN,
                u_rms_dem_m: nan,
                u_peak_dem_m: nan,
                u_rms_calibrated_m: f64::NAN,
                u_peak_calibrated_m: f64::NAN,
                u_rms_paper_m: f64::NAN,
                u_peak_paper_m: f64::NAN,
                u_rms_uncontrolled_m: f64::NAN,
                u_peak_uncontrolled_m: f64::NAN,
                u_rms_inertance_only_m: f64::NAN,
                calibrated_over_dem: nan,
                within_tolerance: false,
                c_eq_n_s_per_m: f64::NAN,
                sigma_xd_m: f64::NAN,
                clamped: false,
                dem_error: Some(e.clone()),
            });
            continue;
        }
        let runs: Vec<&SeedRun> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
        let col = |k: usize| -> Vec<f64> { runs.iter().map(|r| r.0[k]).collect() };
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let ratio: Vec<f64> = runs.iter().map(|r| r.0[2] / r.0[0]).collect();
        let ratio = mean_ci95(&ratio);
        rows.push(CheckRow {
            case: case.clone(),
            seeds: seeds.to_vec(),
            duration_s: runs[0].4,
            u_rms_dem_m: mean_ci95(&col(0)),
            u_peak_dem_m: mean_ci95(&col(1)),
            u_rms_calibrated_m: mean(&col(2)),
            u_peak_calibrated_m: mean(&col(3)),
            u_rms_paper_m: mean(&col(4)),
            u_peak_paper_m: mean(&col(5)),
            u_rms_uncontrolled_m: mean(&col(6)),
            u_peak_uncontrolled_m: mean(&col(7)),
            u_rms_inertance_only_m: mean(&col(8)),
            within_tolerance: (ratio.value - 1.0).abs() <= TOLERANCE,
            calibrated_over_dem: ratio,
            c_eq_n_s_per_m: mean(&runs.iter().map(|r| r.1).collect::<Vec<_>>()),
            sigma_xd_m: mean(&runs.iter().map(|r| r.2).collect::<Vec<_>>()),
            clamped: runs.iter().any(|r| r.3),
            dem_error: None,
        });
    }
    Ok(rows)
}

/// The records of an index (docs/scenes.md, "Records index"; tools/fema-p695-records.py
/// writes one: id, file, pga columns), the first `count` of them: each file found relative to
/// the index's folder, read once here (so a bad one stops the command before any run, named by
/// the index's file and row), returned as an absolute path.
pub fn records(
    index: &std::path::Path,
    count: usize,
) -> Result<Vec<(String, std::path::PathBuf)>, Error> {
    let text = std::fs::read_to_string(index).map_err(|source| Error::Io {
        path: index.display().to_string(),
        source,
    })?;
    let mut lines = text.lines().enumerate();
    let header: Vec<String> = lines
        .next()
        .map(|(_, l)| {
            fields(l)
                .into_iter()
                .map(|h| h.trim().to_string())
                .collect()
        })
        .unwrap_or_default();
    let pos = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Range {
                path: format!("{}:1", index.display()),
                key: "header".into(),
                value: header.join(","),
                allowed: format!(
                    "a column named {name} (docs/scenes.md, \"Records index\"; \
                     tools/fema-p695-records.py writes it)"
                ),
            })
    };
    let (id, file) = (pos("id")?, pos("file")?);
    // Record files are found relative to the index (as a sweep's `[records] folder` is), and
    // returned absolute: a scene would otherwise resolve them against its own folder.
    let dir = index.parent().unwrap_or(std::path::Path::new("."));
    let mut out = Vec::new();
    for (k, l) in lines.filter(|(_, l)| !l.trim().is_empty()).take(count) {
        let f = fields(l);
        let row = format!("{}:{}", index.display(), k + 1);
        let (Some(i), Some(p)) = (f.get(id), f.get(file)) else {
            return Err(Error::Range {
                path: row,
                key: "row".into(),
                value: l.to_string(),
                allowed: format!("{} fields with id and file", header.len()),
            });
        };
        let path = dir.join(p.trim());
        let path = path.canonicalize().map_err(|e| Error::Range {
            path: row.clone(),
            key: "file".into(),
            value: format!("\"{}\"", p.trim()),
            allowed: format!(
                "a record file relative to the index's folder ({}: {e})",
                path.display()
            ),
        })?;
        // Read now, before any run: a bad record stops the command before the first DEM step.
        pidlab_model::ground::read_record(&path, None).map_err(|e| Error::Range {
            path: row.clone(),
            key: "file".into(),
            value: format!("\"{}\"", p.trim()),
            allowed: format!("a readable record ({e})"),
        })?;
        out.push((i.trim().to_string(), path));
    }
    if out.len() < count {
        return Err(Error::Range {
            path: index.display().to_string(),
            key: "rows".into(),
            value: out.len().to_string(),
            allowed: format!(">= {count} records"),
        });
    }
    Ok(out)
}

/// The fields of a CSV line, with "quoted, fields" as Python's csv module writes them.
pub fn fields(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}
