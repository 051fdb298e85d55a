//! Ground accelerations for the linear time histories and the DEM runs: harmonic, seeded
//! band-limited white noise, seeded stationary Kanai–Tajimi noise with an optional envelope,
//! and recorded motions (CSV `t,a` or PEER NGA `.AT2`), with scaling to a peak acceleration.
//!
//! Random motions use the spectral representation a(t) = Σ_k √(2 G(ω_k) Δω) cos(ω_k t + φ_k)
//! with seeded uniform phases: the one-sided density G (convention of Eq. 36,
//! σ² = ∫₀^∞ G dω) is reproduced exactly in expectation and the record is reproducible.

use crate::{Error, Result, check};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

/// Standard gravity used to convert records in g. m/s².
pub const G: f64 = 9.806_65;

/// A uniformly sampled ground acceleration (linear between samples).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Sample spacing. s.
    pub dt_s: f64,
    /// Accelerations from t = 0. m/s².
    pub values_m_per_s2: Vec<f64>,
}

impl Record {
    /// Duration covered. s.
    pub fn duration_s(&self) -> f64 {
        self.dt_s * self.values_m_per_s2.len().saturating_sub(1) as f64
    }

    /// Largest |a|. m/s².
    pub fn peak(&self) -> f64 {
        crate::signal::peak(&self.values_m_per_s2)
    }

    /// RMS. m/s².
    pub fn rms(&self) -> f64 {
        crate::signal::rms(&self.values_m_per_s2)
    }

    /// Scales the record so that its peak |a| equals `peak_m_per_s2`.
    pub fn scaled_to_peak(mut self, peak_m_per_s2: f64) -> Result<Self> {
        check::positive("peak_m_per_s2", peak_m_per_s2)?;
        let p = self.peak();
        if p == 0.0 {
            return Err(Error::OutOfRange {
                name: "peak_m_per_s2",
                value: peak_m_per_s2,
                allowed: "a record that is not all zeros".into(),
            });
        }
        let s = peak_m_per_s2 / p;
        self.values_m_per_s2.iter_mut().for_each(|v| *v *= s);
        Ok(self)
    }

    /// Multiplies every sample by `factor`.
    pub fn scaled(mut self, factor: f64) -> Result<Self> {
        if !factor.is_finite() {
            return Err(Error::OutOfRange {
                name: "scale",
                value: factor,
                allowed: "a finite number".into(),
            });
        }
        self.values_m_per_s2.iter_mut().for_each(|v| *v *= factor);
        Ok(self)
    }

    /// a(t), linear between samples, 0 outside the record. m/s².
    pub fn at(&self, t: f64) -> f64 {
        let v = &self.values_m_per_s2;
        if t < 0.0 || v.is_empty() {
            return 0.0;
        }
        let x = t / self.dt_s;
        let i = x.floor() as usize;
        if i + 1 >= v.len() {
            return if i + 1 == v.len() { v[i] } else { 0.0 };
        }
        v[i] + (x - i as f64) * (v[i + 1] - v[i])
    }
}

fn samples(dt_s: f64, duration_s: f64) -> Result<usize> {
    check::positive("dt_s", dt_s)?;
    check::positive("duration_s", duration_s)?;
    let n = (duration_s / dt_s).round() as usize + 1;
    if n > 50_000_000 {
        return Err(Error::OutOfRange {
            name: "duration_s",
            value: duration_s,
            allowed: format!("at most 5e7 samples of {dt_s} s"),
        });
    }
    Ok(n)
}

/// a(t) = A sin(2πft).
pub fn harmonic(
    amplitude_m_per_s2: f64,
    frequency_hz: f64,
    dt_s: f64,
    duration_s: f64,
) -> Result<Record> {
    check::positive("frequency_hz", frequency_hz)?;
    if !amplitude_m_per_s2.is_finite() {
        return Err(Error::OutOfRange {
            name: "amplitude_m_per_s2",
            value: amplitude_m_per_s2,
            allowed: "finite".into(),
        });
    }
    let n = samples(dt_s, duration_s)?;
    let w = 2.0 * PI * frequency_hz;
    Ok(Record {
        dt_s,
        values_m_per_s2: (0..n)
            .map(|k| amplitude_m_per_s2 * (w * k as f64 * dt_s).sin())
            .collect(),
    })
}

/// The noise must be representable at the sample spacing.
fn below_nyquist(cutoff_hz: f64, dt_s: f64) -> Result<()> {
    if cutoff_hz > 0.5 / dt_s {
        return Err(Error::OutOfRange {
            name: "cutoff_hz",
            value: cutoff_hz,
            allowed: format!("<= the Nyquist frequency {} Hz of dt_s", 0.5 / dt_s),
        });
    }
    Ok(())
}

/// Spectral representation of a one-sided density `g(ω)` (m²/s³ per rad/s) on (0, ω_max] with
/// `terms` frequencies, seeded.
fn spectral(
    g: impl Fn(f64) -> f64,
    omega_max: f64,
    terms: usize,
    dt_s: f64,
    n: usize,
    seed: u64,
) -> Vec<f64> {
    let dw = omega_max / terms as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Frequencies at the bin centres, each with a seeded phase.
    let comps: Vec<(f64, f64, f64)> = (0..terms)
        .map(|k| {
            let w = (k as f64 + 0.5) * dw;
            let phase = rng.random_range(0.0..2.0 * PI);
            ((2.0 * g(w) * dw).sqrt(), w, phase)
        })
        .collect();
    // Each term advanced by a unit rotation per sample (4 flops a sample instead of a cosine),
    // renormalised every 1024 samples against round-off drift.
    let mut out = vec![0.0; n];
    for &(a, w, p) in &comps {
        let (s1, c1) = (w * dt_s).sin_cos();
        let (mut y, mut x) = p.sin_cos();
        for (i, o) in out.iter_mut().enumerate() {
            *o += a * x;
            let xn = x * c1 - y * s1;
            y = x * s1 + y * c1;
            x = xn;
            if i % 1024 == 1023 {
                let r = (x * x + y * y).sqrt();
                x /= r;
                y /= r;
            }
        }
    }
    out
}

/// Number of spectral terms: fine enough that the record does not repeat within its duration
/// (period 2π/Δω ≥ 2·duration), at least 512.
fn terms_for(omega_max: f64, duration_s: f64) -> usize {
    ((omega_max * duration_s / PI).ceil() as usize).clamp(512, 20_000)
}

/// Band-limited white noise with a flat one-sided density up to `cutoff_hz`, scaled to the
/// given RMS (its density is then G = rms²/(2π·cutoff)). Seeded.
pub fn white_noise(
    rms_m_per_s2: f64,
    cutoff_hz: f64,
    dt_s: f64,
    duration_s: f64,
    seed: u64,
) -> Result<Record> {
    check::positive("rms_m_per_s2", rms_m_per_s2)?;
    check::positive("cutoff_hz", cutoff_hz)?;
    below_nyquist(cutoff_hz, dt_s)?;
    let n = samples(dt_s, duration_s)?;
    let wmax = 2.0 * PI * cutoff_hz;
    let g0 = rms_m_per_s2 * rms_m_per_s2 / wmax;
    Ok(Record {
        dt_s,
        values_m_per_s2: spectral(|_| g0, wmax, terms_for(wmax, duration_s), dt_s, n, seed),
    })
}

/// A non-stationary envelope e(t): (t/t1)² up to t1, 1 up to t2, e^{−c(t−t2)} after
/// (Amin–Ang / Jennings shape).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// End of the rise. s.
    pub rise_s: f64,
    /// End of the strong phase. s.
    pub plateau_end_s: f64,
    /// Decay rate c. 1/s.
    pub decay_per_s: f64,
}

impl Envelope {
    /// e(t).
    pub fn at(&self, t: f64) -> f64 {
        if t < self.rise_s {
            (t / self.rise_s).powi(2)
        } else if t <= self.plateau_end_s {
            1.0
        } else {
            (-self.decay_per_s * (t - self.plateau_end_s)).exp()
        }
    }

    fn validate(&self) -> Result<()> {
        check::positive("rise_s", self.rise_s)?;
        check::open_closed("plateau_end_s", self.plateau_end_s, self.rise_s, f64::MAX)?;
        check::positive("decay_per_s", self.decay_per_s)?;
        Ok(())
    }
}

/// The Kanai–Tajimi density over its white-noise level, (1 + 4ξ_g²r²)/[(1 − r²)² + 4ξ_g²r²] at
/// r = ω/ω_g (docs/model.md §6): the one place the shape is written.
pub fn kanai_tajimi_shape(r: f64, ground_damping: f64) -> f64 {
    let r2 = r.powi(2);
    let d = 4.0 * ground_damping * ground_damping * r2;
    (1.0 + d) / ((1.0 - r2).powi(2) + d)
}

/// ∫_0^ωc of [`kanai_tajimi_shape`] dω, by Simpson on 4000 intervals (the integrand is smooth;
/// its peak at ω_g is resolved by ~100 intervals for any ξ_g ≥ 0.05): the white-noise level
/// S0 of a stationary Kanai–Tajimi motion of variance σ² is σ²/area. rad/s.
pub fn kanai_tajimi_area_rad_per_s(
    ground_frequency_rad_per_s: f64,
    ground_damping: f64,
    cutoff_rad_per_s: f64,
) -> f64 {
    let shape = |w: f64| kanai_tajimi_shape(w / ground_frequency_rad_per_s, ground_damping);
    let (n, wc) = (4000, cutoff_rad_per_s);
    let h = wc / n as f64;
    let mut s = shape(0.0) + shape(wc);
    for k in 1..n {
        s += if k % 2 == 1 { 4.0 } else { 2.0 } * shape(k as f64 * h);
    }
    s * h / 3.0
}

/// Kanai–Tajimi filtered noise: one-sided density
/// G(ω) = G0 (1 + 4ξ_g²r²)/[(1 − r²)² + 4ξ_g²r²], r = ω/ω_g, up to `cutoff_hz`, scaled to the
/// given RMS of the stationary process, times an optional envelope. Seeded.
#[allow(clippy::too_many_arguments)]
pub fn kanai_tajimi(
    rms_m_per_s2: f64,
    ground_damping: f64,
    ground_frequency_hz: f64,
    cutoff_hz: f64,
    envelope: Option<Envelope>,
    dt_s: f64,
    duration_s: f64,
    seed: u64,
) -> Result<Record> {
    check::positive("rms_m_per_s2", rms_m_per_s2)?;
    check::open_closed("ground_damping", ground_damping, 0.0, 10.0)?;
    check::positive("ground_frequency_hz", ground_frequency_hz)?;
    check::positive("cutoff_hz", cutoff_hz)?;
    below_nyquist(cutoff_hz, dt_s)?;
    if let Some(e) = &envelope {
        e.validate()?;
    }
    let n = samples(dt_s, duration_s)?;
    let wg = 2.0 * PI * ground_frequency_hz;
    let wmax = 2.0 * PI * cutoff_hz;
    let shape = |w: f64| kanai_tajimi_shape(w / wg, ground_damping);
    // The variance of the discrete process itself (the midpoint sum over the frequencies it is
    // made of), not the continuous area: the record's RMS is then the one asked for.
    let terms = terms_for(wmax, duration_s);
    let dw = wmax / terms as f64;
    let var_unit: f64 = (0..terms).map(|k| shape((k as f64 + 0.5) * dw) * dw).sum();
    let g0 = rms_m_per_s2 * rms_m_per_s2 / var_unit;
    let mut v = spectral(|w| g0 * shape(w), wmax, terms, dt_s, n, seed);
    if let Some(e) = envelope {
        for (i, x) in v.iter_mut().enumerate() {
            *x *= e.at(i as f64 * dt_s);
        }
    }
    Ok(Record {
        dt_s,
        values_m_per_s2: v,
    })
}

fn rec_err(path: &Path, line: usize, message: impl Into<String>) -> Error {
    Error::Record {
        path: path.display().to_string(),
        line,
        message: message.into(),
    }
}

/// The acceleration units a record's header may name, each with its factor to m/s² (the
/// spellings of a unit are listed together; matched without regard to case).
pub const ACCELERATION_UNITS: [(&[&str], f64); 3] = [
    (&["m/s^2", "m/s2", "m/s²", "m_per_s2", "mps2"], 1.0),
    (&["g"], G),
    (&["cm/s^2", "cm/s2", "cm/s²", "cm_per_s2", "gal"], 0.01),
];

/// A column of a record's header: its name and the unit it names, if any (`accel_g`,
/// `a (m/s^2)`, `a [cm/s2]`, `t_s`, `time (s)`; a bare name names none).
#[derive(Debug, Clone, PartialEq)]
struct Column {
    name: String,
    unit: Option<String>,
}

/// Splits `NAME (UNIT)`, `NAME [UNIT]` and `NAME_UNIT` (UNIT one this reader knows, or `s`).
/// A bracketed unit is taken whatever it is, so that an unknown one is refused, not ignored.
fn column(field: &str) -> Column {
    let f = field.trim().trim_matches('"').trim();
    for (open, close) in [('(', ')'), ('[', ']')] {
        if let Some(i) = f.find(open)
            && f.ends_with(close)
        {
            return Column {
                name: f[..i].trim().to_string(),
                unit: Some(f[i + 1..f.len() - 1].trim().to_string()),
            };
        }
    }
    let known = |u: &str| {
        u.eq_ignore_ascii_case("s")
            || ACCELERATION_UNITS
                .iter()
                .any(|(names, _)| names.iter().any(|n| n.eq_ignore_ascii_case(u)))
    };
    // The longest known unit after an underscore: `a_m_per_s2`, `accel_g`, `time_s`.
    for (i, _) in f.match_indices('_') {
        let (name, unit) = (&f[..i], &f[i + 1..]);
        if !name.is_empty() && known(unit) {
            return Column {
                name: name.to_string(),
                unit: Some(unit.to_string()),
            };
        }
    }
    Column {
        name: f.to_string(),
        unit: None,
    }
}

/// The factor to m/s² of an acceleration unit this reader knows.
fn acceleration_factor(unit: &str) -> Option<f64> {
    ACCELERATION_UNITS
        .iter()
        .find(|(names, _)| names.iter().any(|n| n.eq_ignore_ascii_case(unit)))
        .map(|(_, f)| *f)
}

/// How the fields of a CSV line are separated: commas, else semicolons, else white space.
fn split_fields(line: &str) -> Vec<&str> {
    let parts: Vec<&str> = if line.contains(',') {
        line.split(',').collect()
    } else if line.contains(';') {
        line.split(';').collect()
    } else {
        line.split_whitespace().collect()
    };
    parts.into_iter().map(str::trim).collect()
}

/// Reads a CSV record (docs/scenes.md, "Record files"): rows of time (s) then acceleration,
/// separated by commas, semicolons or white space, `#` comments, an optional header line. The
/// header names the acceleration's unit where it gives one (`accel_g`, `a (m/s^2)`,
/// `a [cm/s2]`: g, m/s² or cm/s², see [`ACCELERATION_UNITS`]; none: m/s²) and the time's (s
/// only). A file of more than two columns needs `column` (a header name, or a 1-based number)
/// to say which holds the acceleration. The times must be uniformly spaced (to 1e-6 of the
/// step) and start anywhere; the record starts at the first.
pub fn read_csv(path: &Path, column_choice: Option<&str>) -> Result<Record> {
    let text =
        std::fs::read_to_string(path).map_err(|e| rec_err(path, 0, format!("cannot read: {e}")))?;
    let mut t = Vec::new();
    let mut a = Vec::new();
    // The 1-based line of each sample, so that every problem names its line.
    let mut lines = Vec::new();
    let mut header: Option<(usize, Vec<Column>)> = None;
    // (column index of the acceleration, factor to m/s²), fixed at the first data row.
    let mut layout: Option<(usize, f64)> = None;
    for (k, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let fields = split_fields(l);
        let numbers: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        if t.is_empty() && header.is_none() && numbers.iter().any(Option::is_none) {
            header = Some((k + 1, fields.iter().map(|f| column(f)).collect()));
            continue;
        }
        let (col, factor) = match layout {
            Some(x) => x,
            None => {
                let x = record_layout(path, k + 1, fields.len(), header.as_ref(), column_choice)?;
                layout = Some(x);
                x
            }
        };
        if fields.len() < 2 || fields.len() <= col {
            return Err(rec_err(
                path,
                k + 1,
                format!(
                    "expected {} columns, got {} in '{l}'",
                    (col + 1).max(2),
                    fields.len()
                ),
            ));
        }
        match (numbers[0], numbers[col]) {
            (Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
                t.push(x);
                a.push(y * factor);
                lines.push(k + 1);
            }
            _ => {
                return Err(rec_err(
                    path,
                    k + 1,
                    format!("not finite numbers (time, acceleration): '{l}'"),
                ));
            }
        }
    }
    if t.len() < 2 {
        return Err(rec_err(
            path,
            lines.first().copied().unwrap_or(0),
            format!("{} sample(s): at least two rows t,a are needed", t.len()),
        ));
    }
    let dt = t[1] - t[0];
    if dt.is_nan() || dt <= 0.0 {
        return Err(rec_err(
            path,
            lines[1],
            format!(
                "t = {} after t = {}: times must increase (time step {dt} is not positive)",
                t[1], t[0]
            ),
        ));
    }
    for (i, w) in t.windows(2).enumerate() {
        let step = w[1] - w[0];
        if step <= 0.0 {
            return Err(rec_err(
                path,
                lines[i + 1],
                format!("t = {} after t = {}: times must increase", w[1], w[0]),
            ));
        }
        if (step - dt).abs() > 1e-6 * dt {
            return Err(rec_err(
                path,
                lines[i + 1],
                format!("times are not uniformly spaced (step {step} here, {dt} at the start)"),
            ));
        }
    }
    Ok(Record {
        dt_s: dt,
        values_m_per_s2: a,
    })
}

/// Which column holds the acceleration and its factor to m/s², from the header (if any), the
/// number of columns of the first data row (at `line`) and the scene's `column` choice.
fn record_layout(
    path: &Path,
    line: usize,
    columns: usize,
    header: Option<&(usize, Vec<Column>)>,
    choice: Option<&str>,
) -> Result<(usize, f64)> {
    let units = || {
        ACCELERATION_UNITS
            .iter()
            .map(|(n, _)| n[0])
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some((hl, cols)) = header
        && cols.len() != columns
    {
        return Err(rec_err(
            path,
            *hl,
            format!(
                "the header names {} columns, the first row (line {line}) has {columns}",
                cols.len()
            ),
        ));
    }
    let names = || {
        header.map_or("none (no header)".to_string(), |(_, c)| {
            c.iter()
                .map(|c| format!("'{}'", c.name))
                .collect::<Vec<_>>()
                .join(", ")
        })
    };
    let col = match choice {
        None if columns == 2 => 1,
        None => {
            return Err(rec_err(
                path,
                header.map_or(line, |h| h.0),
                format!(
                    "{columns} columns (headers {}): excitation.column must say which holds the \
                     acceleration (a header name or a 1-based number); allowed without it: two \
                     columns, time then acceleration",
                    names()
                ),
            ));
        }
        Some(c) => {
            let by_name = header.and_then(|(_, cols)| {
                cols.iter().position(|x| {
                    x.name.eq_ignore_ascii_case(c)
                        || format!("{}_{}", x.name, x.unit.clone().unwrap_or_default())
                            .eq_ignore_ascii_case(c)
                })
            });
            match (by_name, c.parse::<usize>()) {
                (Some(i), _) => i,
                (None, Ok(n)) if n >= 2 && n <= columns => n - 1,
                _ => {
                    return Err(rec_err(
                        path,
                        header.map_or(line, |h| h.0),
                        format!(
                            "excitation.column = '{c}' names no acceleration column: allowed \
                             one of the headers {} or a number 2..={columns} (column 1 is time)",
                            names()
                        ),
                    ));
                }
            }
        }
    };
    let Some((hl, cols)) = header else {
        return Ok((col, 1.0));
    };
    if let Some(u) = &cols[0].unit
        && !u.eq_ignore_ascii_case("s")
    {
        return Err(rec_err(
            path,
            *hl,
            format!(
                "the time column '{}' is in '{u}': allowed s (seconds)",
                cols[0].name
            ),
        ));
    }
    let c = &cols[col];
    let factor = match &c.unit {
        None => 1.0,
        Some(u) => acceleration_factor(u).ok_or_else(|| {
            rec_err(
                path,
                *hl,
                format!(
                    "the acceleration column '{}' is in '{u}', a unit this reader does not know: \
                     allowed {} (or no unit: m/s^2)",
                    c.name,
                    units()
                ),
            )
        })?,
    };
    Ok((col, factor))
}

/// Reads a PEER NGA `.AT2` file: four header lines, the fourth holding `NPTS` and `DT`, then
/// the accelerations in g, several a line. Returned in m/s².
pub fn read_at2(path: &Path) -> Result<Record> {
    let text =
        std::fs::read_to_string(path).map_err(|e| rec_err(path, 0, format!("cannot read: {e}")))?;
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() < 5 {
        return Err(rec_err(
            path,
            0,
            "not a PEER .AT2 file (fewer than 5 lines)",
        ));
    }
    let header = lines[3].to_ascii_uppercase();
    let field = |key: &str| -> Option<f64> {
        let i = header.find(key)?;
        let rest =
            header[i + key.len()..].trim_start_matches(|c: char| c == '=' || c.is_whitespace());
        let num: String = rest
            .chars()
            .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'E'))
            .collect();
        num.parse().ok()
    };
    let (Some(npts), Some(dt)) = (field("NPTS"), field("DT")) else {
        return Err(rec_err(
            path,
            4,
            format!(
                "expected 'NPTS= …, DT= …' in the fourth line, got '{}'",
                lines[3].trim()
            ),
        ));
    };
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(rec_err(path, 4, format!("DT = {dt} is not positive")));
    }
    let mut v = Vec::with_capacity(npts as usize);
    for (k, line) in lines.iter().enumerate().skip(4) {
        for tok in line.split_whitespace() {
            let x: f64 = tok
                .parse()
                .map_err(|_| rec_err(path, k + 1, format!("'{tok}' is not a number")))?;
            if !x.is_finite() {
                return Err(rec_err(path, k + 1, format!("'{tok}' is not finite")));
            }
            v.push(x * G);
        }
    }
    if v.len() != npts as usize {
        return Err(rec_err(
            path,
            0,
            format!("NPTS = {npts} but {} values follow", v.len()),
        ));
    }
    Ok(Record {
        dt_s: dt,
        values_m_per_s2: v,
    })
}

/// Reads a record by extension: `.at2` (PEER) or anything else as CSV ([`read_csv`];
/// `column` picks the acceleration column of a CSV of more than two columns).
pub fn read_record(path: &Path, column: Option<&str>) -> Result<Record> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("at2") => read_at2(path),
        _ => read_csv(path, column),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Kanai–Tajimi area by Simpson against adaptive Gauss–Kronrod (an independent
    /// quadrature, with the peak at ω_g as a break point) to 1e-9, and the shape's exact
    /// limits: 1 at r = 0, (1 + 4ξ²)/(4ξ²) at r = 1.
    #[test]
    fn kanai_tajimi_area_against_adaptive_quadrature() {
        for (wg, xg, wc) in [(2.0 * PI * 1.7, 0.6, 2.0 * PI * 25.0), (15.0, 0.05, 60.0)] {
            let (exact, _) = crate::integrate_adaptive(
                |w| kanai_tajimi_shape(w / wg, xg),
                0.0,
                wc,
                &[wg],
                crate::GaussKronrod::default(),
            )
            .unwrap();
            let simpson = kanai_tajimi_area_rad_per_s(wg, xg, wc);
            assert!((simpson / exact - 1.0).abs() < 1e-9, "{simpson} vs {exact}");
        }
        assert_eq!(kanai_tajimi_shape(0.0, 0.3), 1.0);
        let xg: f64 = 0.3;
        let peak = (1.0 + 4.0 * xg * xg) / (4.0 * xg * xg);
        assert!((kanai_tajimi_shape(1.0, xg) / peak - 1.0).abs() < 1e-15);
    }

    #[test]
    fn white_noise_has_the_requested_rms_and_is_seeded() {
        let a = white_noise(0.8, 20.0, 0.005, 200.0, 1).unwrap();
        let b = white_noise(0.8, 20.0, 0.005, 200.0, 1).unwrap();
        let c = white_noise(0.8, 20.0, 0.005, 200.0, 2).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        // With random phases the sample variance equals Σ 2GΔω/2·… exactly in expectation; over
        // 200 s with ≥ 8000 terms it is within a few percent.
        assert!((a.rms() / 0.8 - 1.0).abs() < 0.05, "rms {}", a.rms());
    }

    #[test]
    fn kanai_tajimi_with_envelope_rises_and_decays() {
        let e = Envelope {
            rise_s: 2.0,
            plateau_end_s: 10.0,
            decay_per_s: 0.5,
        };
        let r = kanai_tajimi(1.0, 0.6, 2.0, 25.0, Some(e), 0.01, 30.0, 3).unwrap();
        let v = &r.values_m_per_s2;
        assert_eq!(v[0], 0.0);
        let rms = |a: usize, b: usize| {
            (v[a..b].iter().map(|x| x * x).sum::<f64>() / (b - a) as f64).sqrt()
        };
        assert!(rms(300, 1000) > 3.0 * rms(2500, 3000));
        assert!((r.scaled_to_peak(3.0).unwrap().peak() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn reads_csv_and_at2_and_names_the_line_on_error() {
        let dir = std::env::temp_dir().join(format!("pidlab-ground-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("a.csv");
        std::fs::write(&csv, "t,a\n0,0\n0.01,1.5\n0.02,-2\n").unwrap();
        let r = read_record(&csv, None).unwrap();
        assert_eq!(r.values_m_per_s2, vec![0.0, 1.5, -2.0]);
        assert!((r.dt_s - 0.01).abs() < 1e-15);
        let at2 = dir.join("b.AT2");
        std::fs::write(&at2, "PEER NGA STRONG MOTION DATABASE RECORD\nTEST 1999, STATION, 0\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=    5, DT=   .0050 SEC\n  .1000E+00  -.2000E+00   .0000E+00\n  .5000E-01  .1000E-01\n").unwrap();
        let r = read_record(&at2, None).unwrap();
        assert_eq!(r.values_m_per_s2.len(), 5);
        assert!((r.dt_s - 0.005).abs() < 1e-15);
        assert!((r.values_m_per_s2[1] + 0.2 * G).abs() < 1e-12);
        std::fs::write(&csv, "t,a\n0,0\n0.01,x\n").unwrap();
        let e = read_record(&csv, None).unwrap_err().to_string();
        assert!(e.contains("a.csv:3"), "{e}");
        std::fs::write(&at2, "a\nb\nc\nNO HEADER HERE\n1 2\n").unwrap();
        let e = read_record(&at2, None).unwrap_err().to_string();
        assert!(e.contains("b.AT2:4") && e.contains("NPTS"), "{e}");
        let e = read_record(&dir.join("missing.csv"), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("missing.csv") && e.contains("cannot read"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn times_that_go_backwards_name_their_line() {
        // Regression: a record whose times go backwards was reported at `file:0`.
        let dir = std::env::temp_dir().join(format!("pidlab-ground-back-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("back.csv");
        std::fs::write(&csv, "t,a\n# comment\n0,0\n0.01,1\n0.02,2\n0.015,3\n").unwrap();
        let e = read_record(&csv, None).unwrap_err().to_string();
        assert!(e.contains("back.csv:6") && e.contains("increase"), "{e}");
        std::fs::write(&csv, "t,a\n0.01,0\n0.0,1\n").unwrap();
        let e = read_record(&csv, None).unwrap_err().to_string();
        assert!(e.contains("back.csv:3") && e.contains("increase"), "{e}");
        std::fs::write(&csv, "t,a\n0,0\n0.01,1\n0.03,2\n").unwrap();
        let e = read_record(&csv, None).unwrap_err().to_string();
        assert!(e.contains("back.csv:4") && e.contains("uniformly"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_header_names_the_unit_and_extra_columns_need_a_choice() {
        let dir = std::env::temp_dir().join(format!("pidlab-ground-units-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("r.csv");
        let read = |text: &str, col: Option<&str>| {
            std::fs::write(&f, text).unwrap();
            read_record(&f, col)
        };
        // Semicolons and a header in g: read 9.81x what the numbers say (it read them as m/s2).
        let r = read("time_s;accel_g\n0;0.1\n0.01;-0.2\n", None).unwrap();
        assert_eq!(r.values_m_per_s2, vec![0.1 * G, -0.2 * G]);
        let r = read("t (s), a (cm/s^2)\n0, 100\n0.01, -50\n", None).unwrap();
        assert_eq!(r.values_m_per_s2, vec![1.0, -0.5]);
        let r = read("t,a_m_per_s2\n0,1\n0.01,2\n", None).unwrap();
        assert_eq!(r.values_m_per_s2, vec![1.0, 2.0]);
        // No unit, no header: m/s2 as before.
        assert_eq!(
            read("t,a\n0,1\n0.01,2\n", None).unwrap().values_m_per_s2,
            vec![1.0, 2.0]
        );
        assert_eq!(
            read("0 1\n0.01 2\n", None).unwrap().values_m_per_s2,
            vec![1.0, 2.0]
        );
        // A unit it does not know is refused, naming it and the line of the header.
        let e = read("t,a (ft/s^2)\n0,1\n0.01,2\n", None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.csv:1") && e.contains("ft/s^2") && e.contains("m/s^2, g, cm/s^2"),
            "{e}"
        );
        let e = read("t (ms),a\n0,1\n10,2\n", None).unwrap_err().to_string();
        assert!(e.contains("'ms'") && e.contains("allowed s"), "{e}");
        // Three columns: refused without a choice (it took the second silently), then chosen
        // by name (with or without its unit) or by number.
        let three = "t,v,a_g\n0,5,0.1\n0.01,6,0.2\n";
        let e = read(three, None).unwrap_err().to_string();
        assert!(
            e.contains("3 columns") && e.contains("excitation.column"),
            "{e}"
        );
        assert_eq!(
            read(three, Some("a")).unwrap().values_m_per_s2,
            vec![0.1 * G, 0.2 * G]
        );
        assert_eq!(
            read(three, Some("a_g")).unwrap().values_m_per_s2,
            vec![0.1 * G, 0.2 * G]
        );
        assert_eq!(
            read(three, Some("2")).unwrap().values_m_per_s2,
            vec![5.0, 6.0]
        );
        let e = read(three, Some("x")).unwrap_err().to_string();
        assert!(e.contains("'x'") && e.contains("'a'"), "{e}");
        // A header whose column count differs from the rows'.
        let e = read("t,a,b\n0,1\n0.01,2\n", None).unwrap_err().to_string();
        assert!(e.contains("header names 3 columns"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
