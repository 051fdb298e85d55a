//! Running a sweep, all of it or a shard: distinct beds settled once, tasks on local cores,
//! each task's outputs written under temporary names and renamed when complete, so that a task
//! whose summary says `completed` is skipped by the next run (resume after a kill), and a failed
//! task records its error without stopping the others.

use crate::plan::{Plan, Task};
use crate::{Error, Result, io_err, write_atomic};
use pidlab_run::{CsvSeries, McapLog, Runner, Status};
use pidlab_scene::LoadedScene;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which tasks a run takes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selection {
    /// Every task.
    All,
    /// Shard `index` of `count` (0-based), balanced by cost ([`Plan::shard`]).
    Shard {
        /// 0-based shard.
        index: usize,
        /// Number of shards.
        count: usize,
    },
    /// One task, by id.
    Task(String),
}

impl Selection {
    /// Parses `i/n` (0-based shard i of n).
    pub fn shard(text: &str) -> Result<Self> {
        let bad = || Error::Shard {
            text: text.to_string(),
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (i, n): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || i >= n {
            return Err(bad());
        }
        Ok(Selection::Shard { index: i, count: n })
    }
}

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Tasks at once (0: one per core).
    pub jobs: usize,
    /// Stops cleanly when it turns true (Ctrl-C): running tasks end as interrupted, no new one
    /// starts, nothing finished is lost.
    pub stop: Option<Arc<AtomicBool>>,
}

/// Where a run is.
#[derive(Debug, Clone, Default)]
pub struct Progress {
    /// Tasks selected.
    pub selected: usize,
    /// Already complete before this run.
    pub skipped: usize,
    /// Finished by this run (completed or failed).
    pub finished: usize,
    /// Failed so far.
    pub failed: usize,
    /// The task that just finished.
    pub last: Option<String>,
}

/// The result of a run.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    /// Tasks selected.
    pub selected: usize,
    /// Complete before this run (skipped).
    pub skipped: usize,
    /// Completed by this run.
    pub completed: usize,
    /// Failed (id, error).
    pub failed: Vec<(String, String)>,
    /// Interrupted (not finished; a rerun runs them).
    pub interrupted: usize,
    /// Beds settled by this run.
    pub beds_settled: usize,
}

/// The folder of a task's outputs.
pub fn task_dir(out: &Path, id: &str) -> PathBuf {
    out.join("tasks").join(id)
}

/// Whether a task's outputs are complete (its summary says completed).
pub fn is_complete(out: &Path, id: &str) -> bool {
    read_status(out, id).as_deref() == Some("completed")
}

/// The status word of a task's summary, if it has one.
pub fn read_status(out: &Path, id: &str) -> Option<String> {
    let text = std::fs::read(task_dir(out, id).join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_slice(&text).ok()?;
    v.get("status")?.as_str().map(str::to_string)
}

/// Runs the selected tasks of `plan` into `out` and reports what happened; `progress` is called
/// after each task.
pub fn run(
    plan: &Plan,
    out: &Path,
    selection: &Selection,
    opts: &RunOptions,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<RunReport> {
    let selected: Vec<&Task> = match selection {
        Selection::All => plan.tasks.iter().collect(),
        Selection::Shard { index, count } => plan.shard(*index, *count),
        Selection::Task(id) => vec![plan.find(id).ok_or_else(|| Error::NoTask {
            id: id.clone(),
            of: plan.sweep.display().to_string(),
        })?],
    };
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    write_atomic(
        &out.join("plan.json"),
        &serde_json::to_vec_pretty(plan).map_err(|e| io_err(out, e))?,
    )?;
    let pending: Vec<&Task> = selected
        .iter()
        .copied()
        .filter(|t| !is_complete(out, &t.id))
        .collect();
    let mut report = RunReport {
        selected: selected.len(),
        skipped: selected.len() - pending.len(),
        ..Default::default()
    };
    let jobs = if opts.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.jobs
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Jobs {
            jobs,
            message: e.to_string(),
        })?;
    let stopped = || opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));

    // Each distinct bed once (its first pending task's scene settles it).
    let mut beds: BTreeMap<&str, &Task> = BTreeMap::new();
    for t in &pending {
        if !t.bed.starts_with("given-") {
            beds.entry(t.bed.as_str()).or_insert(t);
        }
    }
    let bed_errors: Mutex<BTreeMap<String, String>> = Mutex::new(BTreeMap::new());
    let settled = std::sync::atomic::AtomicUsize::new(0);
    pool.install(|| {
        beds.par_iter().for_each(|(key, t)| {
            let path = out.join("beds").join(format!("{key}.json"));
            if path.exists() || stopped() {
                return;
            }
            match settle(plan, t).and_then(|bed| {
                let bytes = serde_json::to_vec(&bed).map_err(|e| io_err(&path, e))?;
                write_atomic(&path, &bytes)
            }) {
                Ok(()) => {
                    settled.fetch_add(1, Ordering::SeqCst);
                }
                Err(e) => {
                    bed_errors
                        .lock()
                        .expect("bed errors")
                        .insert(key.to_string(), format!("settling the bed: {e}"));
                }
            }
        });
    });
    report.beds_settled = settled.load(Ordering::SeqCst);
    let bed_errors = bed_errors.into_inner().expect("bed errors");

    let state = Mutex::new((
        Progress {
            selected: report.selected,
            skipped: report.skipped,
            ..Default::default()
        },
        report,
    ));
    pool.install(|| {
        pending.par_iter().for_each(|t| {
            if stopped() {
                let mut g = state.lock().expect("progress");
                g.1.interrupted += 1;
                return;
            }
            let result = match bed_errors.get(&t.bed) {
                Some(e) => fail(out, t, e),
                None => run_task(plan, out, t, opts.stop.clone()),
            };
            let mut g = state.lock().expect("progress");
            match result {
                Ok(Ended::Completed) => g.1.completed += 1,
                Ok(Ended::Interrupted) => g.1.interrupted += 1,
                Ok(Ended::Failed(err)) => {
                    g.1.failed.push((t.id.clone(), err));
                    g.0.failed += 1;
                }
                Err(e) => {
                    let _ = fail(out, t, &e.to_string());
                    g.1.failed.push((t.id.clone(), e.to_string()));
                    g.0.failed += 1;
                }
            }
            g.0.finished += 1;
            g.0.last = Some(t.id.clone());
            progress(&g.0);
        });
    });
    let (_, mut report) = state.into_inner().expect("progress");
    report.failed.sort();
    Ok(report)
}

fn load(plan: &Plan, t: &Task) -> Result<(LoadedScene, pidlab_scene::ValidScene)> {
    let loaded = LoadedScene::load(&plan.scene, &t.sets).map_err(|e| Error::Task(e.to_string()))?;
    let valid = loaded.validate().map_err(|e| Error::Task(e.to_string()))?;
    Ok((loaded, valid))
}

fn settle(plan: &Plan, t: &Task) -> Result<pidlab_dem::Bed> {
    let (loaded, valid) = load(plan, t)?;
    let mut runner = Runner::new(&loaded, &valid).map_err(|e| Error::Task(e.to_string()))?;
    runner.settle_bed().map_err(|e| Error::Task(e.to_string()))
}

/// How one task ended (a failure with the error its summary records).
enum Ended {
    Completed,
    Interrupted,
    Failed(String),
}

/// Records a task that could not run as failed, with its error.
fn fail(out: &Path, t: &Task, error: &str) -> Result<Ended> {
    let v = serde_json::json!({ "status": "failed", "error": error, "task": t.id });
    write_atomic(
        &task_dir(out, &t.id).join("summary.json"),
        &serde_json::to_vec_pretty(&v).unwrap_or_default(),
    )?;
    Ok(Ended::Failed(error.to_string()))
}

fn run_task(plan: &Plan, out: &Path, t: &Task, stop: Option<Arc<AtomicBool>>) -> Result<Ended> {
    let dir = task_dir(out, &t.id);
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    // A summary of an earlier failed attempt is not kept (the task runs again).
    let _ = std::fs::remove_file(dir.join("summary.json"));
    write_atomic(
        &dir.join("task.json"),
        &serde_json::to_vec_pretty(t).map_err(|e| io_err(&dir, e))?,
    )?;
    let (loaded, valid) = load(plan, t)?;
    let bed = if t.bed.starts_with("given-") {
        None
    } else {
        let path = out.join("beds").join(format!("{}.json", t.bed));
        let bytes = std::fs::read(&path).map_err(|e| io_err(&path, e))?;
        Some(serde_json::from_slice::<pidlab_dem::Bed>(&bytes).map_err(|e| io_err(&path, e))?)
    };
    let mut runner =
        Runner::with_bed(&loaded, &valid, bed.as_ref()).map_err(|e| Error::Task(e.to_string()))?;
    if let Some(s) = stop {
        runner = runner.stop_flag(s);
    }
    let mut mcap = plan.mcap.then(|| McapLog::new(&dir.join("run.mcap")));
    let mut csv = if plan.csv {
        Some(CsvSeries::create(&dir.join("series.csv")).map_err(|e| Error::Task(e.to_string()))?)
    } else {
        None
    };
    let outcome = runner.run(&mut pidlab_run::observers(&mut mcap, &mut csv));
    let mut summary = outcome.summary;
    if let Some(e) = outcome.observer_errors.first()
        && summary.status == Status::Completed
    {
        summary.status = Status::Failed;
        summary.error = Some(format!("writing outputs: {e}"));
    }
    if summary.status == Status::Interrupted {
        // Not complete: nothing is written, the next run does it again.
        return Ok(Ended::Interrupted);
    }
    let mut v = serde_json::to_value(&summary).map_err(|e| io_err(&dir, e))?;
    v["task"] = serde_json::Value::from(t.id.clone());
    write_atomic(
        &dir.join("summary.json"),
        &serde_json::to_vec_pretty(&v).map_err(|e| io_err(&dir, e))?,
    )?;
    Ok(match summary.status {
        Status::Completed => Ended::Completed,
        Status::Interrupted => Ended::Interrupted,
        Status::Failed => Ended::Failed(summary.error.unwrap_or_default()),
    })
}
