//! Collecting a sweep: the summaries of its tasks merged into one table (CSV, the axes as
//! columns, in plan order, every number as the summary wrote it so that two collections of the
//! same results are equal byte for byte), the wall times in a second table, missing and failed
//! tasks reported, and each response plotted against each axis (SVG; mean and ±1σ over seeds).

use crate::plan::Plan;
use crate::run::task_dir;
use crate::{Result, io_err, write_atomic};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The responses of the results table, from each task's summary.
pub const RESPONSES: [&str; 15] = [
    "u_rms_m",
    "u_peak_m",
    "force_rms_n",
    "force_peak_n",
    "torque_rms_n_m",
    "energy_input_j",
    "dissipated_structure_j",
    "dissipated_normal_j",
    "dissipated_tangential_j",
    "dissipated_rolling_j",
    "energy_closure_error",
    "duration_s",
    "steps",
    "dt_s",
    "particles",
];

/// The responses that are plotted.
pub const PLOTTED: [&str; 4] = [
    "u_rms_m",
    "force_rms_n",
    "u_peak_m",
    "dissipated_tangential_j",
];

/// What collect found and wrote.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Collected {
    /// Tasks of the plan.
    pub tasks: usize,
    /// Completed.
    pub completed: usize,
    /// Ids with no summary yet.
    pub missing: Vec<String>,
    /// (id, error) of failed tasks.
    pub failed: Vec<(String, String)>,
    /// The results table.
    pub results_csv: PathBuf,
    /// The wall-time table.
    pub timing_csv: PathBuf,
    /// The results table as an Arrow IPC file (typed columns).
    pub results_arrow: PathBuf,
    /// The plots written.
    pub plots: Vec<PathBuf>,
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A JSON value as table text: numbers exactly as serde_json writes them (shortest text that
/// reads back as the same f64), strings bare, null empty.
fn cell(v: Option<&serde_json::Value>) -> String {
    match v {
        None | Some(serde_json::Value::Null) => String::new(),
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
    }
}

/// Merges the summaries under `out` (as `plan.json` lists the tasks) into `results.csv` and
/// `timing.csv`, and plots into `plots/`.
pub fn collect(out: &Path) -> Result<Collected> {
    let plan_path = out.join("plan.json");
    let bytes = std::fs::read(&plan_path).map_err(|e| {
        io_err(
            &plan_path,
            format!("{e} (no sweep has run into this folder)"),
        )
    })?;
    let plan: Plan = serde_json::from_slice(&bytes).map_err(|e| io_err(&plan_path, e))?;
    let mut c = Collected {
        tasks: plan.tasks.len(),
        results_csv: out.join("results.csv"),
        timing_csv: out.join("timing.csv"),
        results_arrow: out.join("results.arrow"),
        ..Default::default()
    };
    let mut header = vec!["task".to_string(), "index".to_string()];
    header.extend(plan.axis_keys.iter().cloned());
    header.extend(["seed", "record", "intensity_m_per_s2", "status"].map(String::from));
    header.extend(RESPONSES.map(String::from));
    header.push("error".to_string());
    let mut results = header
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    let mut timing = "task,wall_time_s,settle_wall_time_s,particle_steps_per_s,bed\n".to_string();
    let mut rows: Vec<(usize, serde_json::Value)> = Vec::new();
    let mut table: Vec<Vec<String>> = Vec::new();
    for t in &plan.tasks {
        let p = task_dir(out, &t.id).join("summary.json");
        let s: Option<serde_json::Value> = std::fs::read(&p)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let Some(s) = s else {
            c.missing.push(t.id.clone());
            continue;
        };
        let status = cell(s.get("status"));
        match status.as_str() {
            "completed" => c.completed += 1,
            _ => c.failed.push((t.id.clone(), cell(s.get("error")))),
        }
        let mut row = vec![t.id.clone(), t.index.to_string()];
        row.extend(t.axes.iter().map(|(_, v)| v.trim_matches('"').to_string()));
        row.push(t.seed.to_string());
        row.push(t.record.clone().unwrap_or_default());
        row.push(
            t.intensity_m_per_s2
                .map(|a| format!("{a:?}"))
                .unwrap_or_default(),
        );
        row.push(status);
        row.extend(RESPONSES.iter().map(|k| cell(s.get(*k))));
        row.push(cell(s.get("error")));
        results += &(row
            .iter()
            .map(|x| csv_field(x))
            .collect::<Vec<_>>()
            .join(",")
            + "\n");
        table.push(row);
        timing += &format!(
            "{},{},{},{},{}\n",
            t.id,
            cell(s.get("wall_time_s")),
            cell(s.get("settle_wall_time_s")),
            cell(s.get("particle_steps_per_s")),
            cell(s.get("bed"))
        );
        if s.get("status").and_then(|v| v.as_str()) == Some("completed") {
            rows.push((t.index, s));
        }
    }
    write_atomic(&c.results_csv, results.as_bytes())?;
    write_atomic(&c.timing_csv, timing.as_bytes())?;
    write_atomic(
        &c.results_arrow,
        &arrow_table(&header, &table).map_err(|e| io_err(&c.results_arrow, e))?,
    )?;
    c.plots = plots(out, &plan, &rows)?;
    Ok(c)
}

/// The results table as an Arrow IPC file: a column is Int64 if every cell is an integer,
/// Float64 if every cell is a number, otherwise Utf8; empty cells are nulls.
fn arrow_table(header: &[String], rows: &[Vec<String>]) -> Result<Vec<u8>, String> {
    use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray};
    use arrow_schema::{DataType, Field, Schema};
    use std::sync::Arc;
    let mut fields = Vec::new();
    let mut columns: Vec<ArrayRef> = Vec::new();
    for (k, name) in header.iter().enumerate() {
        let cells: Vec<Option<&str>> = rows
            .iter()
            .map(|r| r.get(k).map(String::as_str).filter(|c| !c.is_empty()))
            .collect();
        let present = || cells.iter().flatten();
        let (ty, col): (DataType, ArrayRef) =
            if present().count() > 0 && present().all(|c| c.parse::<i64>().is_ok()) {
                let v: Int64Array = cells
                    .iter()
                    .map(|c| c.and_then(|c| c.parse().ok()))
                    .collect();
                (DataType::Int64, Arc::new(v))
            } else if present().count() > 0 && present().all(|c| c.parse::<f64>().is_ok()) {
                let v: Float64Array = cells
                    .iter()
                    .map(|c| c.and_then(|c| c.parse().ok()))
                    .collect();
                (DataType::Float64, Arc::new(v))
            } else {
                let v: StringArray = cells.iter().copied().collect();
                (DataType::Utf8, Arc::new(v))
            };
        fields.push(Field::new(name, ty, true));
        columns.push(col);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), columns).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    {
        let mut w = arrow_ipc::writer::FileWriter::try_new(&mut bytes, &schema)
            .map_err(|e| e.to_string())?;
        w.write(&batch).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(bytes)
}

/// For each numeric axis and each plotted response: one series per combination of the other
/// axes (and record, intensity), each point the mean over seeds, with ±1σ when there are seeds.
fn plots(out: &Path, plan: &Plan, rows: &[(usize, serde_json::Value)]) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let dir = out.join("plots");
    for (ai, axis) in plan.axis_keys.iter().enumerate() {
        let numeric = plan
            .tasks
            .iter()
            .all(|t| t.axes[ai].1.parse::<f64>().is_ok());
        let distinct: std::collections::BTreeSet<&str> =
            plan.tasks.iter().map(|t| t.axes[ai].1.as_str()).collect();
        if !numeric || distinct.len() < 2 {
            continue;
        }
        for resp in PLOTTED {
            // series label -> x -> values over seeds
            let mut groups: BTreeMap<String, BTreeMap<u64, (f64, Vec<f64>)>> = BTreeMap::new();
            for (index, s) in rows {
                let t = &plan.tasks[*index];
                let Some(y) = s.get(resp).and_then(serde_json::Value::as_f64) else {
                    continue;
                };
                let x: f64 = t.axes[ai].1.parse().unwrap_or(f64::NAN);
                let mut label: Vec<String> = t
                    .axes
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != ai)
                    .map(|(_, (k, v))| format!("{k} = {v}"))
                    .collect();
                if let (Some(r), Some(a)) = (&t.record, t.intensity_m_per_s2) {
                    label.push(format!("{r} at {a} m/s²"));
                }
                let label = if label.is_empty() {
                    resp.to_string()
                } else {
                    label.join(", ")
                };
                groups
                    .entry(label)
                    .or_default()
                    .entry(x.to_bits())
                    .or_insert((x, Vec::new()))
                    .1
                    .push(y);
            }
            if groups.is_empty() {
                continue;
            }
            let mut series = Vec::new();
            for (label, pts) in &groups {
                let mut mean = Vec::new();
                let (mut lo, mut hi) = (Vec::new(), Vec::new());
                let mut pts: Vec<_> = pts.values().collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                for (x, ys) in pts {
                    let n = ys.len() as f64;
                    let m = ys.iter().sum::<f64>() / n;
                    mean.push((*x, m));
                    if ys.len() > 1 {
                        let sd =
                            (ys.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                        lo.push((*x, m - sd));
                        hi.push((*x, m + sd));
                    }
                }
                let seeds = plan.seeds && !lo.is_empty();
                series.push(pidlab_plot::Series {
                    label: if seeds {
                        format!("{label} (mean over seeds)")
                    } else {
                        label.clone()
                    },
                    points: mean,
                });
                if seeds {
                    series.push(pidlab_plot::Series {
                        label: format!("{label} − 1σ"),
                        points: lo,
                    });
                    series.push(pidlab_plot::Series {
                        label: format!("{label} + 1σ"),
                        points: hi,
                    });
                }
            }
            let name = format!("{resp}-vs-{}.svg", axis.replace(['.', '/', ' '], "_"));
            let path = dir.join(name);
            std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
            let axes = pidlab_plot::Axes {
                title: format!("{resp} against {axis}"),
                x_label: axis.clone(),
                y_label: resp.to_string(),
                log_x: false,
                log_y: false,
            };
            pidlab_plot::lines(&path, &axes, &series).map_err(|e| io_err(&path, e))?;
            written.push(path);
        }
    }
    Ok(written)
}
