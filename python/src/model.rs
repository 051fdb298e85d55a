//! `pidlab.model`: the equivalent model (docs/model.md): the device's coefficients of a scene,
//! the stationary RMS responses and the transfer functions of the non-dimensional SDOF-PID and
//! SDOF-TMD.

use crate::{err, to_py};
use pidlab::model::{PidParams, Spectrum, TmdParams, device, rms as rms_, transfer as transfer_};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The device's coefficients (Eqs. 3–8, 14–27) of a scene's damper at `frequency_hz`, Hertz
/// linearised at `linearisation_overlap_m` (None: the static overlap of a particle resting on
/// the floor).
#[pyfunction]
#[pyo3(signature = (scene, frequency_hz = 2.0, linearisation_overlap_m = None))]
fn coefficients<'py>(
    py: Python<'py>,
    scene: &crate::scene::PyScene,
    frequency_hz: f64,
    linearisation_overlap_m: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(PyValueError::new_err(format!(
            "frequency_hz = {frequency_hz} is out of range: allowed a finite number > 0"
        )));
    }
    let input = scene.inner.file().device_input(
        frequency_hz,
        linearisation_overlap_m.map_or(
            pidlab::scene::Linearisation::StaticOverlap,
            pidlab::scene::Linearisation::Overlap,
        ),
    );
    let c = device::coefficients(&input).map_err(err)?;
    let d = to_py(py, &c)?;
    d.set_item("particle_mass_kg", input.particle_mass_kg)?;
    d.set_item("contact_damping_ratio", input.contact_damping_ratio)?;
    d.set_item("linearisation_overlap_m", input.linearisation_overlap_m)?;
    Ok(d)
}

/// The ground spectrum: white noise, or Kanai–Tajimi with ξ_g and α_g = ω_g/ω.
fn spectrum(kind: &str, ground_damping: f64, ground_frequency_ratio: f64) -> PyResult<Spectrum> {
    match kind {
        "white-noise" => Ok(Spectrum::WhiteNoise),
        "kanai-tajimi" => Ok(Spectrum::KanaiTajimi {
            ground_damping,
            frequency_ratio: ground_frequency_ratio,
        }),
        other => Err(PyValueError::new_err(format!(
            "spectrum = {other:?}: allowed \"white-noise\" or \"kanai-tajimi\""
        ))),
    }
}

enum Sys {
    Pid(PidParams),
    Tmd(TmdParams),
}

fn system(system: &str, mu: f64, xi1: f64, xi2: f64, delta1: f64, delta2: f64) -> PyResult<Sys> {
    match system {
        "pid" => Ok(Sys::Pid(PidParams {
            mu,
            xi1,
            xi2,
            delta1,
            delta2,
        })),
        "tmd" => Ok(Sys::Tmd(TmdParams {
            mu,
            xi1,
            xi2,
            delta1,
        })),
        other => Err(PyValueError::new_err(format!(
            "system = {other:?}: allowed \"pid\" or \"tmd\""
        ))),
    }
}

/// Stationary RMS responses and γ_U, γ_Fd (Eqs. 36–40), S0 = 1, ω = 1.
#[pyfunction]
#[pyo3(signature = (mu, xi1, xi2, delta1, delta2 = 0.0, system = "pid", spectrum = "white-noise",
    ground_damping = 0.45, ground_frequency_ratio = 1.0, method = "lyapunov"))]
#[allow(clippy::too_many_arguments)]
fn rms<'py>(
    py: Python<'py>,
    mu: f64,
    xi1: f64,
    xi2: f64,
    delta1: f64,
    delta2: f64,
    system: &str,
    spectrum: &str,
    ground_damping: f64,
    ground_frequency_ratio: f64,
    method: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let s = self::spectrum(spectrum, ground_damping, ground_frequency_ratio)?;
    let m = match method {
        "lyapunov" => rms_::Method::Lyapunov,
        "quadrature" => rms_::Method::Quadrature,
        other => {
            return Err(PyValueError::new_err(format!(
                "method = {other:?}: allowed \"lyapunov\" or \"quadrature\""
            )));
        }
    };
    let r = match self::system(system, mu, xi1, xi2, delta1, delta2)? {
        Sys::Pid(p) => rms_::pid_rms(&p, &s, m),
        Sys::Tmd(p) => rms_::tmd_rms(&p, &s, m),
    }
    .map_err(err)?;
    to_py(py, &r)
}

/// |H_U|, |H_Fd| and the references over α = ω0/ω (Eqs. 13, 37–38), ω = 1.
#[pyfunction]
#[pyo3(signature = (mu, xi1, xi2, delta1, delta2 = 0.0, system = "pid", alpha_min = 0.1,
    alpha_max = 3.0, points = 31))]
#[allow(clippy::too_many_arguments)]
fn transfer<'py>(
    py: Python<'py>,
    mu: f64,
    xi1: f64,
    xi2: f64,
    delta1: f64,
    delta2: f64,
    system: &str,
    alpha_min: f64,
    alpha_max: f64,
    points: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let sys = match self::system(system, mu, xi1, xi2, delta1, delta2)? {
        Sys::Pid(p) => transfer_::System::Pid(p),
        Sys::Tmd(p) => transfer_::System::Tmd(p),
    };
    let alpha = transfer_::log_spaced(alpha_min, alpha_max, points).map_err(err)?;
    let c = transfer_::sweep(&sys, &alpha).map_err(err)?;
    let d = PyDict::new(py);
    let arr = |v: Vec<f64>| numpy::PyArray1::from_vec(py, v);
    d.set_item("alpha", arr(c.alpha))?;
    d.set_item("h_u", arr(c.h_u))?;
    d.set_item("h_fd", arr(c.h_fd))?;
    d.set_item("h_u0", arr(c.h_u0))?;
    d.set_item("h_fd0", arr(c.h_fd0))?;
    if let Some(h1) = c.h_u1 {
        d.set_item("h_u1", arr(h1))?;
    }
    Ok(d)
}

/// A Python value read as a Rust one through JSON, `what` naming it in the error.
fn from_py<T: serde::de::DeserializeOwned>(
    py: Python<'_>,
    v: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<T> {
    let text: String = py.import("json")?.call_method1("dumps", (v,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// The building and its placements from Python's lists and dicts.
fn read_building(
    py: Python<'_>,
    masses_kg: Vec<f64>,
    stiffnesses_n_per_m: Vec<f64>,
    damping: &Bound<'_, PyAny>,
    placements: Option<&Bound<'_, PyAny>>,
) -> PyResult<(
    pidlab::model::building::ShearBuilding,
    Vec<pidlab::model::building::Placement>,
)> {
    use pidlab::model::building::ShearBuilding;
    let b = ShearBuilding {
        masses_kg,
        stiffnesses_n_per_m,
        damping: from_py(py, damping, "damping")?,
    };
    let placements = match placements {
        Some(p) => from_py(py, p, "placements")?,
        None => Vec::new(),
    };
    Ok((b, placements))
}

fn value(e: pidlab::model::Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The building with its PIDs as an OpenSeesPy script (Rayleigh damping; docs/model.md §9):
/// `python model.py matrices OUT.json` writes M, C, K and the frequencies OpenSees assembles,
/// `python model.py history RECORD.json N OUT.json` runs a record by Newmark.
#[pyfunction]
#[pyo3(signature = (masses_kg, stiffnesses_n_per_m, damping, placements = None))]
fn opensees_script(
    py: Python<'_>,
    masses_kg: Vec<f64>,
    stiffnesses_n_per_m: Vec<f64>,
    damping: Bound<'_, PyAny>,
    placements: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let (b, placements) = read_building(
        py,
        masses_kg,
        stiffnesses_n_per_m,
        &damping,
        placements.as_ref(),
    )?;
    pidlab::model::building::opensees_script(&b, &placements).map_err(value)
}

/// A shear building with PIDs on any storeys (docs/model.md §9): the bare building's periods,
/// the damped modes with the PIDs, M, C and K (floors, then one internal node per placement)
/// and, with `s0`, the stationary RMS of every output (`u_1`, `drift_2`, `a_abs_3`, `xd_1`,
/// `force_1`, …) under white noise of one-sided density `s0` (m²/s³, Eq. 36 convention), or
/// with `spectrum` (`{"kind": "kanai-tajimi", "s0", "ground_frequency_rad_per_s",
/// "ground_damping"}` or `{"kind": "white-noise", "s0"}`) under that.
#[pyfunction]
#[pyo3(signature = (masses_kg, stiffnesses_n_per_m, damping, placements = None, s0 = None,
    spectrum = None))]
fn building<'py>(
    py: Python<'py>,
    masses_kg: Vec<f64>,
    stiffnesses_n_per_m: Vec<f64>,
    damping: Bound<'py, PyAny>,
    placements: Option<Bound<'py, PyAny>>,
    s0: Option<f64>,
    spectrum: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use pidlab::model::history::GroundSpectrum;
    let spectrum: Option<GroundSpectrum> = match (s0, &spectrum) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err("give s0 or spectrum, not both"));
        }
        (Some(s0), None) => Some(GroundSpectrum::WhiteNoise { s0 }),
        (None, Some(g)) => Some(from_py(py, g, "spectrum")?),
        (None, None) => None,
    };
    let (b, placements) = read_building(
        py,
        masses_kg,
        stiffnesses_n_per_m,
        &damping,
        placements.as_ref(),
    )?;
    let modes = b.modes().map_err(value)?;
    let asm = b.with_pids(&placements).map_err(value)?;
    let d = PyDict::new(py);
    d.set_item("periods_s", numpy::PyArray1::from_vec(py, modes.periods_s))?;
    d.set_item(
        "damped_modes",
        to_py(py, &asm.damped_modes().map_err(value)?)?,
    )?;
    for (name, mat) in [("m", &asm.m), ("c", &asm.c), ("k", &asm.k)] {
        let rows: Vec<Vec<f64>> = mat
            .row_iter()
            .map(|r| r.iter().copied().collect())
            .collect();
        d.set_item(name, numpy::PyArray2::from_vec2(py, &rows).map_err(err)?)?;
    }
    if let Some(g) = spectrum {
        use pidlab::model::history::OutputKind as _;
        let model = asm.model().map_err(value)?;
        let r = model.stationary_rms_under(&g).map_err(value)?;
        let rms = PyDict::new(py);
        for (o, v) in model.outputs().iter().zip(r) {
            rms.set_item(o.label(), v)?;
        }
        d.set_item("rms", rms)?;
    }
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let sub = PyModule::new(py, "model")?;
    sub.add_function(wrap_pyfunction!(coefficients, &sub)?)?;
    sub.add_function(wrap_pyfunction!(rms, &sub)?)?;
    sub.add_function(wrap_pyfunction!(transfer, &sub)?)?;
    sub.add_function(wrap_pyfunction!(building, &sub)?)?;
    sub.add_function(wrap_pyfunction!(opensees_script, &sub)?)?;
    m.add_submodule(&sub)
}
