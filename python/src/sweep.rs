//! `pidlab.sweep`: a sweep file planned, run locally (resumable, sharded) and collected, as
//! `pidlab sweep plan/run/collect` (docs/sweeps.md).

use crate::{err, to_py};
use pidlab::sweep::plan::Plan;
use pidlab::sweep::run::{RunOptions, Selection};
use pidlab::sweep::spec::Spec;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn plan_of(path: &std::path::Path) -> PyResult<Plan> {
    let spec = Spec::load(path).map_err(err)?;
    Plan::new(&spec).map_err(err)
}

/// The tasks of a sweep file, each validated (a dict: scene, axis_keys, tasks, …).
#[pyfunction]
fn plan<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &plan_of(&path)?)
}

/// Runs the sweep's selected tasks into `out` (tasks already complete are skipped), `jobs` at
/// once (0: one per core), with the GIL released; `shard` = (i, n) takes shard i of n.
/// Ctrl-C ends the running tasks as interrupted (a rerun runs them) and raises
/// KeyboardInterrupt. Returns what happened, as a dict.
#[pyfunction]
#[pyo3(signature = (path, out, jobs = 0, shard = None, task = None))]
fn run<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    jobs: usize,
    shard: Option<(usize, usize)>,
    task: Option<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let plan = plan_of(&path)?;
    let selection = match (shard, task) {
        (Some(_), Some(_)) => return Err(err("give shard or task, not both")),
        (Some((i, n)), None) => Selection::shard(&format!("{i}/{n}")).map_err(err)?,
        (None, Some(id)) => Selection::Task(id),
        (None, None) => Selection::All,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        jobs,
        stop: Some(stop.clone()),
    };
    let (r, signal) = crate::detached_with_signals(py, &stop, || {
        pidlab::sweep::run::run(&plan, &out, &selection, &opts, &|_| {})
    });
    let r = r.map_err(err)?;
    if let Some(e) = signal {
        if !e.is_instance_of::<PyKeyboardInterrupt>(py) {
            return Err(e);
        }
        return Err(PyKeyboardInterrupt::new_err(format!(
            "{}: interrupted ({} completed, {} interrupted: a rerun runs them)",
            path.display(),
            r.completed,
            r.interrupted
        )));
    }
    let d = pyo3::types::PyDict::new(py);
    d.set_item("selected", r.selected)?;
    d.set_item("skipped", r.skipped)?;
    d.set_item("completed", r.completed)?;
    d.set_item("failed", r.failed)?;
    d.set_item("interrupted", r.interrupted)?;
    d.set_item("beds_settled", r.beds_settled)?;
    Ok(d.into_any())
}

/// Merges the task summaries under `out` into results.csv, results.arrow, timing.csv and
/// plots; returns where they went and what is missing or failed.
#[pyfunction]
fn collect<'py>(py: Python<'py>, out: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let c = py
        .detach(|| pidlab::sweep::collect::collect(&out))
        .map_err(err)?;
    let d = pyo3::types::PyDict::new(py);
    d.set_item("tasks", c.tasks)?;
    d.set_item("completed", c.completed)?;
    d.set_item("missing", c.missing)?;
    d.set_item("failed", c.failed)?;
    d.set_item("results_csv", c.results_csv)?;
    d.set_item("results_arrow", c.results_arrow)?;
    d.set_item("timing_csv", c.timing_csv)?;
    d.set_item("plots", c.plots)?;
    Ok(d.into_any())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let sub = PyModule::new(py, "sweep")?;
    sub.add_function(wrap_pyfunction!(plan, &sub)?)?;
    sub.add_function(wrap_pyfunction!(run, &sub)?)?;
    sub.add_function(wrap_pyfunction!(collect, &sub)?)?;
    m.add_submodule(&sub)
}
