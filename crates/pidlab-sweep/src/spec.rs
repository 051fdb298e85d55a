//! The sweep file (docs/sweeps.md): a base scene, axes over scene keys, seeds, ground-motion
//! records and intensities. Parsed once into a [`Spec`]; every problem names the file, the line,
//! the key, the value and what is allowed.

use crate::{Error, Result};
use std::path::{Path, PathBuf};
use toml_edit::{Document, Item, Value};

/// How the axes combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination of the axes' values (the default).
    Product,
    /// The i-th value of every axis together (the axes must be equally long).
    Zip,
}

/// One axis: a scene key and its values (TOML literals, as `--set` takes them).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Axis {
    /// Dotted scene key (`particles.count`).
    pub key: String,
    /// The values, as TOML text (`100`, `0.5`, `"hertz"`).
    pub values: Vec<String>,
    /// Where the key is in the sweep file (line, column).
    #[serde(skip)]
    pub at: (usize, usize),
}

/// Ground-motion records, each scaled to each intensity.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Records {
    /// The record files (`.AT2` or CSV), sorted by name.
    pub files: Vec<PathBuf>,
    /// Peak ground accelerations each record is scaled to. m/s².
    pub intensities_m_per_s2: Vec<f64>,
    /// Where `[records]` is in the sweep file.
    #[serde(skip)]
    pub at: (usize, usize),
}

/// The seeds of an ensemble.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Seeds {
    /// `seeds = N`: the scene's seed plus 0, 1, …, N − 1.
    Count(u64),
    /// `seeds = [a, b, …]`: these seeds.
    List(Vec<u64>),
}

impl Seeds {
    /// The seeds, given the scene's own.
    pub fn resolve(&self, scene_seed: u64) -> Vec<u64> {
        match self {
            Seeds::Count(n) => pidlab_scene::ensemble_seeds(scene_seed, *n),
            Seeds::List(v) => v.clone(),
        }
    }

    fn len(&self) -> usize {
        match self {
            Seeds::Count(n) => *n as usize,
            Seeds::List(v) => v.len(),
        }
    }
}

/// A parsed sweep file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Spec {
    /// The sweep file.
    pub file: PathBuf,
    /// The base scene (resolved against the sweep file's folder).
    pub scene: PathBuf,
    /// How the axes combine.
    pub combine: Combine,
    /// Fixed overrides of every task (`[set]`), as one-value axes.
    pub fixed: Vec<Axis>,
    /// The axes, in file order.
    pub axes: Vec<Axis>,
    /// Seeds of the ensemble (`None`: the scene's own seed only).
    pub seeds: Option<Seeds>,
    /// Records and intensities.
    pub records: Option<Records>,
    /// Also write each task's MCAP log.
    pub mcap: bool,
    /// Also write each task's CSV time series.
    pub csv: bool,
    /// The sweep file's text.
    #[serde(skip)]
    pub text: String,
}

/// Line and column (1-based) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Positions in the sweep text, and problems at them.
struct At<'a> {
    text: &'a str,
    file: &'a Path,
}

impl At<'_> {
    fn item(&self, item: &Item) -> (usize, usize) {
        item.span().map_or((1, 1), |s| line_col(self.text, s.start))
    }

    fn value(&self, v: &Value) -> (usize, usize) {
        v.span().map_or((1, 1), |s| line_col(self.text, s.start))
    }

    fn key(&self, table: &toml_edit::Table, key: &str) -> (usize, usize) {
        table
            .key(key)
            .and_then(|k| k.span())
            .map_or((1, 1), |s| line_col(self.text, s.start))
    }

    fn err(
        &self,
        at: (usize, usize),
        key: &str,
        value: &dyn std::fmt::Display,
        allowed: &str,
    ) -> Error {
        spec_error(self.file, at, key, value, allowed)
    }

    /// The entries of table `[name]` (`[set]`, `[axes]`) as axes: `entry` checks one and gives
    /// its values (it is told the key, its position and the `name."key"` it is reported as).
    fn keyed(
        &self,
        root: &toml_edit::Table,
        name: &str,
        shape: &str,
        entry: impl Fn(&str, (usize, usize), &str, &Item) -> Result<Vec<String>>,
    ) -> Result<Vec<Axis>> {
        let Some(item) = root.get(name) else {
            return Ok(Vec::new());
        };
        let Some(t) = item.as_table_like() else {
            return Err(self.err(self.item(item), name, &"(not a table)", shape));
        };
        let table = item.as_table();
        let mut out = Vec::new();
        for (key, v) in t.iter() {
            let at = table.map_or((1, 1), |t| self.key(t, key));
            let values = entry(key, at, &format!("{name}.\"{key}\""), v)?;
            out.push(Axis {
                key: key.to_string(),
                values,
                at,
            });
        }
        Ok(out)
    }
}

/// Largest number of tasks a sweep may expand to (a typo such as `steps = 1e6` is refused,
/// not expanded).
pub const MAX_TASKS: usize = 100_000;

impl Spec {
    /// Reads and parses a sweep file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::io_err(path, e))?;
        Self::parse(&text, path)
    }

    /// A problem at `at` in this file.
    pub(crate) fn error(
        &self,
        at: (usize, usize),
        key: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Error {
        spec_error(&self.file, at, key, value, allowed)
    }

    /// Parses sweep text (`path` names it in messages and anchors relative paths).
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let file = path.to_path_buf();
        let c = At { text, file: &file };
        let doc = Document::parse(text.to_string()).map_err(|e| {
            let at = e.span().map_or((1, 1), |s| line_col(text, s.start));
            spec_error(
                &file,
                at,
                "<file>",
                "",
                format!("valid TOML: {}", e.message()),
            )
        })?;
        let root = doc.as_table();
        for (k, _) in root.iter() {
            if ![
                "scene", "combine", "seeds", "outputs", "set", "axes", "records",
            ]
            .contains(&k)
            {
                return Err(c.err(
                    c.key(root, k),
                    k,
                    &"(unknown key)",
                    "one of scene, combine, seeds, outputs, [set], [axes], [records]",
                ));
            }
        }
        let base = path.parent().unwrap_or(Path::new(""));
        let scene = match root.get("scene") {
            Some(Item::Value(Value::String(s))) => base.join(s.value()),
            Some(other) => {
                return Err(c.err(
                    c.item(other),
                    "scene",
                    &other,
                    "the base scene file (a string)",
                ));
            }
            None => return Err(c.err((1, 1), "scene", &"missing", "the base scene file")),
        };
        let combine = match root.get("combine") {
            None => Combine::Product,
            Some(Item::Value(Value::String(s))) if s.value() == "product" => Combine::Product,
            Some(Item::Value(Value::String(s))) if s.value() == "zip" => Combine::Zip,
            Some(other) => {
                return Err(c.err(c.item(other), "combine", &other, "\"product\" or \"zip\""));
            }
        };
        let seeds = match root.get("seeds") {
            None => None,
            Some(item @ Item::Value(Value::Integer(n))) => {
                let n = *n.value();
                if !(1..=10_000).contains(&n) {
                    return Err(c.err(
                        c.item(item),
                        "seeds",
                        &n,
                        "a count 1..=10000 or a list of seeds",
                    ));
                }
                Some(Seeds::Count(n as u64))
            }
            Some(item @ Item::Value(Value::Array(a))) => {
                let mut v = Vec::new();
                for x in a.iter() {
                    match x.as_integer() {
                        Some(s) if s >= 0 => v.push(s as u64),
                        _ => {
                            return Err(c.err(
                                c.item(item),
                                "seeds",
                                &x,
                                "seeds are integers >= 0",
                            ));
                        }
                    }
                }
                if v.is_empty() {
                    return Err(c.err(c.item(item), "seeds", &"[]", "at least one seed"));
                }
                Some(Seeds::List(v))
            }
            Some(other) => {
                return Err(c.err(
                    c.item(other),
                    "seeds",
                    &other,
                    "a count 1..=10000 or a list of seeds",
                ));
            }
        };
        Self::finish(text, file, scene, combine, doc.as_table(), seeds)
    }

    fn finish(
        text: &str,
        file: PathBuf,
        scene: PathBuf,
        combine: Combine,
        root: &toml_edit::Table,
        seeds: Option<Seeds>,
    ) -> Result<Self> {
        let c = At { text, file: &file };
        let (mut mcap, mut csv) = (false, false);
        if let Some(item) = root.get("outputs") {
            let Some(a) = item.as_array() else {
                return Err(c.err(c.item(item), "outputs", item, "a list of \"mcap\", \"csv\""));
            };
            for v in a.iter() {
                match v.as_str() {
                    Some("mcap") => mcap = true,
                    Some("csv") => csv = true,
                    Some("summary") => {}
                    _ => {
                        return Err(c.err(
                            c.value(v),
                            "outputs",
                            v,
                            "\"summary\" (always written), \"mcap\", \"csv\"",
                        ));
                    }
                }
            }
        }
        let fixed = c.keyed(root, "set", "[set] with key = value", |key, at, name, v| {
            let Some(value) = v.as_value() else {
                return Err(c.err(at, name, v, "a value (number, string, bool, array)"));
            };
            if key.split('.').any(str::is_empty) {
                return Err(c.err(at, name, &key, "a dotted scene key such as duration_s"));
            }
            Ok(vec![value.to_string().trim().to_string()])
        })?;
        let axes = c.keyed(
            root,
            "axes",
            "[axes] with key = values",
            |key, at, name, v| {
                if key.split('.').any(str::is_empty) || key == "seed" {
                    return Err(c.err(
                        at,
                        name,
                        &key,
                        "a dotted scene key such as particles.count (seeds go in `seeds`)",
                    ));
                }
                axis_values(v).map_err(|allowed| c.err(at, name, v, &allowed))
            },
        )?;
        if combine == Combine::Zip
            && let Some(a) = axes.iter().find(|a| a.values.len() != axes[0].values.len())
        {
            return Err(c.err(
                a.at,
                &format!("axes.\"{}\"", a.key),
                &format!("{} values", a.values.len()),
                &format!(
                    "as many values as axes.\"{}\" ({}) under combine = \"zip\"",
                    axes[0].key,
                    axes[0].values.len()
                ),
            ));
        }
        let records = match root.get("records") {
            None => None,
            Some(item) => Some(records(text, &file, item)?),
        };
        let spec = Spec {
            file: file.clone(),
            scene,
            combine,
            fixed,
            axes,
            seeds,
            records,
            mcap,
            csv,
            text: text.to_string(),
        };
        let n = spec.task_count();
        if n > MAX_TASKS {
            return Err(c.err(
                (1, 1),
                "<sweep>",
                &format!("{n} tasks"),
                &format!("at most {MAX_TASKS}"),
            ));
        }
        Ok(spec)
    }

    /// Number of tasks the sweep expands to.
    pub fn task_count(&self) -> usize {
        let axes = match self.combine {
            Combine::Product => self.axes.iter().map(|a| a.values.len()).product(),
            Combine::Zip => self.axes.first().map_or(1, |a| a.values.len()),
        };
        let seeds = self.seeds.as_ref().map_or(1, Seeds::len);
        let records = self
            .records
            .as_ref()
            .map_or(1, |r| r.files.len() * r.intensities_m_per_s2.len());
        axes * seeds * records
    }
}

pub(crate) fn spec_error(
    file: &Path,
    at: (usize, usize),
    key: &str,
    value: impl std::fmt::Display,
    allowed: impl Into<String>,
) -> Error {
    Error::Spec {
        file: file.display().to_string(),
        line: at.0,
        col: at.1,
        key: key.to_string(),
        value: value.to_string().trim().to_string(),
        allowed: allowed.into(),
    }
}

/// The values of one axis: a non-empty list, or `{ from, to, steps [, spacing] }`.
fn axis_values(item: &Item) -> std::result::Result<Vec<String>, String> {
    const ALLOWED: &str = "a non-empty list of values, or { from = A, to = B, steps = N (>= 2), \
                           spacing = \"linear\" | \"log\" }";
    if let Some(a) = item.as_array() {
        if a.is_empty() {
            return Err(format!("{ALLOWED} (the list is empty)"));
        }
        return Ok(a.iter().map(|v| v.to_string().trim().to_string()).collect());
    }
    let Some(t) = item.as_table_like() else {
        return Err(ALLOWED.into());
    };
    for (k, _) in t.iter() {
        if !["from", "to", "steps", "spacing"].contains(&k) {
            return Err(format!("{ALLOWED} (unknown key {k})"));
        }
    }
    let num = |k: &str| {
        t.get(k)
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
    };
    let (Some(from), Some(to)) = (num("from"), num("to")) else {
        return Err(format!("{ALLOWED} (from and to are numbers)"));
    };
    let steps = match t.get("steps").and_then(Item::as_integer) {
        Some(n) if (2..=crate::spec::MAX_TASKS as i64).contains(&n) => n as usize,
        Some(n) => return Err(format!("{ALLOWED} (steps = {n})")),
        None => return Err(format!("{ALLOWED} (steps is missing)")),
    };
    let log = match t.get("spacing").and_then(Item::as_str) {
        None | Some("linear") => false,
        Some("log") if from > 0.0 && to > 0.0 => true,
        Some("log") => return Err(format!("{ALLOWED} (log spacing needs from, to > 0)")),
        Some(other) => return Err(format!("{ALLOWED} (spacing = {other:?})")),
    };
    if !(from.is_finite() && to.is_finite()) {
        return Err(format!("{ALLOWED} (from and to are finite)"));
    }
    Ok((0..steps)
        .map(|i| {
            let f = i as f64 / (steps - 1) as f64;
            let x = if log {
                (from.ln() + f * (to.ln() - from.ln())).exp()
            } else {
                from + f * (to - from)
            };
            // Shortest text that reads back as the same f64, always with a decimal point.
            let s = format!("{x:?}");
            if s.contains(['.', 'e', 'E']) {
                s
            } else {
                format!("{s}.0")
            }
        })
        .collect())
}

fn records(text: &str, file: &Path, item: &Item) -> Result<Records> {
    let at = item.span().map_or((1, 1), |s| line_col(text, s.start));
    let err = |key: &str, value: &dyn std::fmt::Display, allowed: &str| {
        spec_error(file, at, key, value, allowed)
    };
    let Some(t) = item.as_table_like() else {
        return Err(err(
            "records",
            &"(not a table)",
            "[records] with folder and intensities_m_per_s2",
        ));
    };
    for (k, _) in t.iter() {
        if !["folder", "intensities_m_per_s2"].contains(&k) {
            return Err(err(
                &format!("records.{k}"),
                &"(unknown key)",
                "folder, intensities_m_per_s2",
            ));
        }
    }
    let base = file.parent().unwrap_or(Path::new(""));
    let Some(folder) = t.get("folder").and_then(Item::as_str) else {
        return Err(err(
            "records.folder",
            &"missing",
            "a folder of .AT2 or .csv records",
        ));
    };
    let dir = base.join(folder);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| {
            err(
                "records.folder",
                &dir.display(),
                &format!("a readable folder: {e}"),
            )
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| x.eq_ignore_ascii_case("at2") || x.eq_ignore_ascii_case("csv"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(err(
            "records.folder",
            &dir.display(),
            "a folder holding .AT2 or .csv records",
        ));
    }
    // Every record must parse before any task runs.
    for f in &files {
        if let Err(e) = pidlab_model_record(f) {
            return Err(err(
                "records.folder",
                &f.display(),
                &format!("records that parse: {e}"),
            ));
        }
    }
    let ints = t.get("intensities_m_per_s2").and_then(Item::as_array);
    let Some(ints) = ints else {
        return Err(err(
            "records.intensities_m_per_s2",
            &"missing",
            "a non-empty list of peak ground accelerations > 0, m/s²",
        ));
    };
    let mut v = Vec::new();
    for x in ints.iter() {
        match x.as_float().or_else(|| x.as_integer().map(|i| i as f64)) {
            Some(a) if a > 0.0 && a.is_finite() => v.push(a),
            _ => {
                return Err(err(
                    "records.intensities_m_per_s2",
                    x,
                    "peak ground accelerations > 0, m/s²",
                ));
            }
        }
    }
    if v.is_empty() {
        return Err(err(
            "records.intensities_m_per_s2",
            &"[]",
            "at least one intensity",
        ));
    }
    Ok(Records {
        files,
        intensities_m_per_s2: v,
        at,
    })
}

fn pidlab_model_record(path: &Path) -> std::result::Result<(), String> {
    pidlab_model::ground::read_record(path, None)
        .map(|_| ())
        .map_err(|e| e.to_string())
}
