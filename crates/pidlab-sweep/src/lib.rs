//! Sweeps and ensembles (docs/sweeps.md): a sweep file ([`spec`]) is expanded into tasks with
//! stable ids ([`plan`]), run resumably, a shard at a time or all at once, with each distinct
//! particle bed settled once ([`run`]), collected into one table with plots ([`collect`]), and
//! handed to a cluster's scheduler as a job array ([`scheduler`]); the validator's V3 grid runs
//! through the same store and shards ([`grid`]).
//!
//! The layout of an output folder `DIR`:
//! - `DIR/plan.json`: the tasks (id, overrides, axis values, cost), written by every run;
//! - `DIR/beds/FINGERPRINT.json`: the settled beds, one per distinct bed;
//! - `DIR/tasks/ID/task.json`, `summary.json` (and `run.mcap`, `series.csv` when asked): one
//!   task's outputs, each written under a temporary name and renamed when complete, so a task
//!   whose `summary.json` says `completed` is finished and is skipped by the next run;
//! - `DIR/results.csv`, `DIR/timing.csv`, `DIR/plots/*.svg`: written by collect.
#![warn(missing_docs)]

pub mod collect;
pub mod grid;
pub mod plan;
pub mod run;
pub mod scheduler;
pub mod spec;

pub use collect::{Collected, collect};
pub use plan::{Plan, Task};
pub use run::{Progress, RunOptions, RunReport, Selection, run};
pub use spec::{Axis, Combine, Records, Seeds, Spec};

/// What can go wrong with a sweep.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A problem in the sweep file, at a line of it.
    #[error("{file}:{line}:{col}: {key} = {value}: {allowed}")]
    Spec {
        /// The sweep file.
        file: String,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        col: usize,
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A task's scene does not validate (the axis value that caused it is named when known).
    #[error("{0}")]
    Task(String),
    /// A file operation failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// A shard that is not `i/n` with 0 ≤ i < n.
    #[error("shard = {text}: expected i/n with 0 <= i < n (for example 0/4)")]
    Shard {
        /// What was given.
        text: String,
    },
    /// A task id that names no task.
    #[error("task = {id}: {of} has no task of this id")]
    NoTask {
        /// The id given.
        id: String,
        /// What was searched (the sweep file, or "this grid").
        of: String,
    },
    /// The pool of `jobs` workers could not be made.
    #[error("jobs = {jobs}: {message}")]
    Jobs {
        /// Workers asked for.
        jobs: usize,
        /// Why not.
        message: String,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn io_err(path: &std::path::Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes `bytes` to `path` under a temporary name in the same folder, then renames it: a
/// reader sees the whole file or none.
pub(crate) fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    // Unique per process and thread: two shards or two tasks may write the same bed at once.
    let thread = format!("{:?}", std::thread::current().id());
    let thread: String = thread.chars().filter(char::is_ascii_digit).collect();
    let tmp = dir.join(format!(".{name}.{}-{thread}.tmp", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| io_err(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}
