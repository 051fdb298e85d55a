//! `Calibration` (the equivalent model's m_eq, c_eq, k_eq over (X, f), docs/calibration.md),
//! `calibrate` (on the DEM) and `Design` (the least added mass for a target γ_U, and its
//! confirmation on the coupled DEM).

use crate::scene::PyScene;
use crate::{CalibrationError, json_loads, to_py};
use pidlab::calibrate::CalibrationOptions;
use pidlab::calibrate::calibration::GridPolicy;
use pidlab::calibrate::compatible::{self, Aspects};
use pidlab::calibrate::design::{Confirmation, Design};
use pidlab::calibrate::linearise::{self, Prediction as _};
use pidlab::prelude::*;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

fn cal_err(e: impl std::fmt::Display) -> PyErr {
    CalibrationError::new_err(e.to_string())
}

fn policy(extrapolate: bool) -> GridPolicy {
    if extrapolate {
        GridPolicy::Extrapolate
    } else {
        GridPolicy::Refuse
    }
}

/// A calibration of the particles' equivalent coefficients.
#[pyclass(name = "Calibration", module = "pidlab._pidlab", frozen)]
pub struct PyCalibration {
    pub(crate) inner: Calibration,
}

#[pymethods]
impl PyCalibration {
    /// Reads and checks a calibration file (JSON).
    #[staticmethod]
    fn read(path: PathBuf) -> PyResult<Self> {
        Calibration::read(&path)
            .map(|inner| Self { inner })
            .map_err(cal_err)
    }

    /// The calibration as the JSON text `pidlab calibrate --out` writes.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.inner).map_err(cal_err)
    }

    /// Writes it (as `pidlab calibrate --out`).
    fn write(&self, path: PathBuf) -> PyResult<()> {
        self.inner.write(&path).map_err(cal_err)
    }

    /// m_eq, c_eq, k_eq at a stroke amplitude `x_m` (m) and frequency `f_hz` (Hz),
    /// interpolated; held at the grid's edge outside it (`clamped` says so).
    fn at<'py>(&self, py: Python<'py>, x_m: f64, f_hz: f64) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.at(x_m, f_hz))
    }

    /// The calibration's metadata (scene, device, grid, seeds), as a dict.
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.meta)
    }

    /// The calibrated model's stationary response (the Rayleigh-averaged equivalent
    /// linearisation) of `scene`'s structure under its white-noise or Kanai–Tajimi motion.
    /// The scene must have the calibrated device; a prediction with more than 5 % of its
    /// weight above the calibrated amplitudes is refused unless `extrapolate`.
    #[pyo3(signature = (scene, extrapolate = false))]
    fn stationary<'py>(
        &self,
        py: Python<'py>,
        scene: &PyScene,
        extrapolate: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let cal = &self.inner;
        compatible::require(cal, &scene.inner, Aspects::ALL).map_err(cal_err)?;
        let pid = linearise::pid_of(cal).map_err(cal_err)?;
        let spectrum = scene.inner.stationary_spectrum().ok_or_else(|| {
            cal_err(format!(
                "{}: excitation.kind is not \"white-noise\" or \"kanai-tajimi\" (a stationary \
                 analysis needs a spectrum)",
                scene.inner.path()
            ))
        })?;
        let r = linearise::stochastic(&pid, cal, &spectrum).map_err(cal_err)?;
        r.within_grid("the stationary prediction", cal, policy(extrapolate))
            .map_err(cal_err)?;
        let d = to_py(py, &r)?;
        d.set_item("extrapolated", r.coefficients.above_grid())?;
        d.set_item("spectrum", to_py(py, &spectrum)?)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let m = &self.inner.meta;
        format!("Calibration(scene {:?}, {})", m.scene, m.scene_hash)
    }
}

/// A Python callable as a tick per finished DEM run (its exceptions printed, not raised: a
/// progress bar's failure does not stop the runs).
fn ticker(progress: Option<&Py<PyAny>>) -> impl Fn() + Sync + '_ {
    move || {
        if let Some(cb) = progress {
            Python::attach(|py| {
                if let Err(e) = cb.call0(py) {
                    e.print(py);
                }
            });
        }
    }
}

/// The error a computation watched for Ctrl-C returns: KeyboardInterrupt if the signal came
/// (the computation's own "interrupted" is its answer to it), else its own.
fn outcome<T, E: std::fmt::Display>(
    py: Python<'_>,
    r: Result<T, E>,
    signal: Option<PyErr>,
    what: &str,
) -> PyResult<T> {
    match (r, signal) {
        (_, Some(e)) if e.is_instance_of::<PyKeyboardInterrupt>(py) => Err(
            PyKeyboardInterrupt::new_err(format!("{what} interrupted: its DEM runs stopped")),
        ),
        (_, Some(e)) => Err(e),
        (r, None) => r.map_err(cal_err),
    }
}

/// Calibrates `scene`'s particles on the DEM: stepped-sine runs over the grid (the scene's
/// default grid unless given), `seeds` packings. `progress`: a callable, called once per
/// finished DEM run.
#[pyfunction]
#[pyo3(signature = (scene, seeds = 1, frequencies_hz = None, amplitudes_m = None, cycles = 4,
    progress = None))]
fn calibrate(
    py: Python<'_>,
    scene: &PyScene,
    seeds: u64,
    frequencies_hz: Option<Vec<f64>>,
    amplitudes_m: Option<Vec<f64>>,
    cycles: usize,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyCalibration> {
    let options = CalibrationOptions {
        frequencies_hz,
        amplitudes_m,
        cycles,
        seeds,
    };
    let tick = ticker(progress.as_ref());
    let stop = AtomicBool::new(false);
    let (r, signal) = crate::detached_with_signals(py, &stop, || {
        Calibration::of(&scene.inner)
            .options(options)
            .on_progress(&tick)
            .stop_flag(&stop)
            .run()
    });
    outcome(py, r, signal, "the calibration").map(|inner| PyCalibration { inner })
}

/// A design: the least added mass that brings the stationary γ_U to a target.
#[pyclass(name = "Design", module = "pidlab._pidlab", frozen)]
pub struct PyDesign {
    inner: Design,
}

#[pymethods]
impl PyDesign {
    /// The search's result (target, chosen, reached, baseline, …) as a dict.
    #[getter]
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    /// `scene` carrying the chosen hardware.
    fn scene_of(&self, scene: &PyScene) -> PyResult<PyScene> {
        self.inner
            .scene_of(&scene.inner)
            .map(|inner| PyScene { inner })
            .map_err(cal_err)
    }

    /// Runs the design coupled in the DEM on `seeds` seeds (in parallel) and holds the
    /// calibrated model against it: {"confirmed": {...}} or {"beyond-the-dem": {"reason": ...}}.
    #[pyo3(signature = (scene, seeds = 3, progress = None))]
    fn confirm<'py>(
        &self,
        py: Python<'py>,
        scene: &PyScene,
        seeds: u64,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let tick = ticker(progress.as_ref());
        let stop = AtomicBool::new(false);
        let (r, signal) = crate::detached_with_signals(py, &stop, || {
            self.inner
                .confirm(&scene.inner)
                .seeds(seeds)
                .on_progress(&tick)
                .stop_flag(&stop)
                .run()
        });
        let c: Confirmation = outcome(py, r, signal, "the confirmation")?;
        to_py(py, &c)
    }
}

/// Searches the design space for the least added mass reaching `target_gamma_u` with the
/// shot sizes `species` (calibrations; the first is the scene's own particles), under the
/// scene's stationary spectrum.
#[pyfunction]
#[pyo3(signature = (scene, target_gamma_u, species, extrapolate = false, space = None))]
fn design(
    py: Python<'_>,
    scene: &PyScene,
    target_gamma_u: f64,
    species: Vec<PyRef<'_, PyCalibration>>,
    extrapolate: bool,
    space: Option<Bound<'_, PyAny>>,
) -> PyResult<PyDesign> {
    let cals: Vec<Calibration> = species.iter().map(|c| c.inner.clone()).collect();
    let mut s = Design::for_target(target_gamma_u).species(&cals);
    if extrapolate {
        s = s.extrapolate();
    }
    if let Some(sp) = space {
        let d = pidlab::calibrate::design::Space::default();
        let get = |k: &str, dflt: &Vec<f64>| -> PyResult<Vec<f64>> {
            match sp.get_item(k) {
                Ok(v) => v.extract(),
                Err(_) => Ok(dflt.clone()),
            }
        };
        s = s.space(pidlab::calibrate::design::Space {
            flywheel: get("flywheel", &d.flywheel)?,
            series_stiffness: get("series_stiffness", &d.series_stiffness)?,
            counts: get("counts", &d.counts)?,
        });
    }
    let r = py.detach(|| s.search(&scene.inner));
    r.map(|inner| PyDesign { inner }).map_err(cal_err)
}

/// A calibration from its JSON text.
#[pyfunction]
fn calibration_from_json(py: Python<'_>, text: &str) -> PyResult<PyCalibration> {
    // Checked as a file is (Calibration::check), through the same reader.
    let _ = json_loads(py, text)?;
    let c: Calibration = serde_json::from_str(text).map_err(cal_err)?;
    c.check("<json>").map_err(cal_err)?;
    Ok(PyCalibration { inner: c })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCalibration>()?;
    m.add_class::<PyDesign>()?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(calibration_from_json, m)?)
}
