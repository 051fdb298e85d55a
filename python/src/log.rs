//! `read_log`: an MCAP log read back by `pidlab_log::read`.

use crate::{LogError, to_py};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;

/// Reads a log: (contents as a dict, {topic: {field: array}}) of its JSON time series.
#[pyfunction]
fn read_log<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyTuple>> {
    let c = py
        .detach(|| pidlab_log::read::read(&path))
        .map_err(|e| LogError::new_err(e.to_string()))?;
    let topics = PyDict::new(py);
    for (topic, fields) in c.series.iter() {
        let d = PyDict::new(py);
        for (f, v) in fields {
            d.set_item(f, PyArray1::from_slice(py, v))?;
        }
        topics.set_item(topic, d)?;
    }
    PyTuple::new(py, [to_py(py, &c)?, topics.into_any()])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_log, m)?)
}
