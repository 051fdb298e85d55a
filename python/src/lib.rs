//! `pidlab._pidlab`: the native half of the Python package. The libraries decide, as for the
//! CLI; this module converts: Python values into typed Rust ones, results back as JSON (read
//! by Python's `json`, so every float is the one Rust computed) and NumPy arrays (the Rust
//! vectors handed over without a copy). `python/pidlab/__init__.py` is the Python face.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod calibrate;
mod log;
mod model;
mod scene;
mod sweep;

create_exception!(
    _pidlab,
    PidlabError,
    PyException,
    "Anything pidlab refuses or fails at; the message says which file, key and value."
);
create_exception!(
    _pidlab,
    SceneError,
    PidlabError,
    "A scene file (or an override) with problems: every one at once, each with its \
     file:line:column, key, value and allowed range (`.issues`)."
);
create_exception!(
    _pidlab,
    CalibrationError,
    PidlabError,
    "A calibration that cannot be read, run, or used for the prediction asked of it."
);
create_exception!(
    _pidlab,
    LogError,
    PidlabError,
    "An MCAP log that cannot be read."
);
create_exception!(
    _pidlab,
    RunError,
    PidlabError,
    "A run whose simulation failed (its log keeps the `.partial` name and is readable)."
);

/// A Rust value as a Python object, through JSON (`json.loads` reads back every f64 exactly).
pub(crate) fn to_py<'py>(
    py: Python<'py>,
    v: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| PidlabError::new_err(format!("serialising a result: {e}")))?;
    json_loads(py, &text)
}

/// `json.loads(text)`.
pub(crate) fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A scene error as `pidlab.SceneError`, its problems in `.issues` (dicts of key, value,
/// allowed, line, column, overridden_by).
pub(crate) fn scene_err(py: Python<'_>, e: &pidlab::scene::SceneError) -> PyErr {
    let err = SceneError::new_err(e.to_string());
    let issues: Vec<_> = e
        .issues
        .iter()
        .map(|i| {
            let d = PyDict::new(py);
            let _ = d.set_item("key", &i.key);
            let _ = d.set_item("value", &i.value);
            let _ = d.set_item("allowed", &i.allowed);
            let _ = d.set_item("line", i.at.map(|a| a.0));
            let _ = d.set_item("column", i.at.map(|a| a.1));
            let _ = d.set_item("overridden_by", &i.overridden_by);
            d
        })
        .collect();
    let v = err.value(py);
    let _ = v.setattr("issues", issues);
    let _ = v.setattr("file", &e.file);
    err
}

/// Runs `f` on a worker thread while this (Python's main) thread, the GIL released between
/// looks, checks every 50 ms for a signal (Python runs signal handlers on the main thread
/// only): on Ctrl-C it raises `stop`, which `f`'s computation watches, and waits for `f` to
/// end. Returns `f`'s result and the signal's error, if one came.
pub(crate) fn detached_with_signals<R: Send>(
    py: Python<'_>,
    stop: &std::sync::atomic::AtomicBool,
    f: impl FnOnce() -> R + Send,
) -> (R, Option<PyErr>) {
    use std::sync::atomic::Ordering;
    let mut signal = None;
    let r = std::thread::scope(|s| {
        let worker = s.spawn(f);
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
            if signal.is_none()
                && let Err(e) = py.check_signals()
            {
                signal = Some(e);
                stop.store(true, Ordering::SeqCst);
            }
        }
        worker.join()
    });
    match r {
        Ok(r) => (r, signal),
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// Any other pidlab error, with its message.
pub(crate) fn err(e: impl std::fmt::Display) -> PyErr {
    PidlabError::new_err(e.to_string())
}

#[pymodule]
fn _pidlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PidlabError", py.get_type::<PidlabError>())?;
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("CalibrationError", py.get_type::<CalibrationError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    scene::register(m)?;
    log::register(m)?;
    model::register(m)?;
    calibrate::register(m)?;
    sweep::register(m)?;
    Ok(())
}
