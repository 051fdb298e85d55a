//! The driven DEM runs of the validator: V1 (inertance with an empty cavity) and V3
//! (equivalent coefficients over an amplitude × frequency grid, runs in parallel).

use crate::identify::{self, Estimate, HarmonicIdentification};
use pidlab_dem::{Drive, EnergyTerms, SimConfig, Simulation};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Errors of a validation run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The DEM stopped.
    #[error("DEM run at f = {frequency_hz} Hz, X = {amplitude_m} m: {error}")]
    Dem {
        /// Drive frequency. Hz.
        frequency_hz: f64,
        /// Drive amplitude. m.
        amplitude_m: f64,
        /// The DEM's error.
        error: pidlab_dem::Error,
    },
    /// The coupled DEM stopped.
    #[error("coupled DEM run: {error}")]
    Coupled {
        /// The DEM's error.
        error: pidlab_dem::Error,
    },
    /// Too few steady cycles for an interval.
    #[error(
        "fewer than {} whole steady cycles to identify at f = {frequency_hz} Hz (raise cycles)",
        crate::identify::MIN_CYCLES
    )]
    NoCycles {
        /// Drive frequency. Hz.
        frequency_hz: f64,
    },
    /// V4 needs a coupled scene.
    #[error("the scene's drive is not \"coupled\": V4 compares a structure under a ground motion")]
    NotCoupled,
    /// A grid needs two frequencies to separate mass and stiffness.
    #[error("the grid needs at least two frequencies to separate m_eq and k_eq")]
    Grid,
    /// The configuration cannot be used for this run.
    #[error("{0}")]
    Config(String),
    /// A scene (or a variant of it) does not validate.
    #[error(transparent)]
    Scene(#[from] pidlab_scene::SceneError),
    /// Stopped by its watch ([`crate::Watch::stopped`]: Ctrl-C); nothing of the unfinished runs
    /// is kept.
    #[error("interrupted")]
    Interrupted,
    /// A part of a validation failed (the ensemble over seeds, the error budget): which, and
    /// why. An interruption is never wrapped, so it stays [`Error::Interrupted`].
    #[error("{part}: {error}")]
    In {
        /// The part (`the error budget (…)`).
        part: &'static str,
        /// What went wrong in it.
        error: Box<Error>,
    },
    /// A setting of a run is out of range (the caller maps `key` to its own name for it: the
    /// CLI's flag).
    #[error("{key} = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// The setting (`frequencies_hz`, `amplitudes_m`, `cycles`).
        key: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A least-squares fit had no unique solution.
    #[error(
        "the {what} fit is singular (determinant {determinant:e}): the signals do not separate its terms"
    )]
    Singular {
        /// Which fit.
        what: &'static str,
        /// The normal equations' determinant.
        determinant: f64,
    },
}

/// Sampled signals of one harmonic screw drive (after settling), at every step.
#[derive(Debug, Clone)]
pub struct DriveRun {
    /// Drive frequency. Hz.
    pub frequency_hz: f64,
    /// Drive amplitude. m.
    pub amplitude_m: f64,
    /// Step. s.
    pub dt_s: f64,
    /// x_d, ẋ_d, ẍ_d.
    pub x: Vec<f64>,
    /// ẋ_d.
    pub v: Vec<f64>,
    /// ẍ_d.
    pub a: Vec<f64>,
    /// Screw force of one PID F_IS = m_in ẍ_d − (2π/P) T_p. N.
    pub force_is: Vec<f64>,
    /// The particles' share −(2π/P) T_p. N.
    pub force_particles: Vec<f64>,
}

/// Runs `base` (its particles and cavity) under x_d = X sin(2πft) with a one-cycle ramp, a
/// discarded cycle and `cycles` steady cycles, after `settle_s` of settling.
pub fn drive(
    base: &SimConfig,
    settle_s: f64,
    frequency_hz: f64,
    amplitude_m: f64,
    cycles: usize,
) -> Result<DriveRun, Error> {
    drive_from(
        base,
        Start::Settle(settle_s),
        frequency_hz,
        amplitude_m,
        cycles,
    )
}

/// How a driven run starts.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// Place the particles and settle them for this long. s.
    Settle(f64),
    /// From a bed settled for the configuration (every point of a grid shares one).
    Bed(&'a pidlab_dem::Bed),
}

/// The configuration of one driven run: `base` under x_d = X sin(2πft), one-cycle ramp.
pub fn driven(base: &SimConfig, frequency_hz: f64, amplitude_m: f64) -> SimConfig {
    let mut cfg = base.clone();
    cfg.drive = Drive::ScrewDisplacement {
        amplitude_m,
        frequency_hz,
        ramp_cycles: 1.0,
    };
    cfg
}

/// [`drive`] from a settled bed or a fresh placement.
pub fn drive_from(
    base: &SimConfig,
    start: Start<'_>,
    frequency_hz: f64,
    amplitude_m: f64,
    cycles: usize,
) -> Result<DriveRun, Error> {
    drive_watched(
        base,
        start,
        frequency_hz,
        amplitude_m,
        cycles,
        crate::watch::none(),
    )
}

/// [`drive_from`], stopping with [`Error::Interrupted`] when `watch` says so.
fn drive_watched(
    base: &SimConfig,
    start: Start<'_>,
    frequency_hz: f64,
    amplitude_m: f64,
    cycles: usize,
    watch: &dyn crate::Watch,
) -> Result<DriveRun, Error> {
    let err = |error| Error::Dem {
        frequency_hz,
        amplitude_m,
        error,
    };
    let cfg = driven(base, frequency_hz, amplitude_m);
    let k2 = pidlab_model::device::screw_ratio_rad_per_m(cfg.screw_lead_m);
    let mut sim = match start {
        Start::Settle(settle_s) => {
            let mut sim = Simulation::new(cfg).map_err(err)?;
            sim.settle(settle_s).map_err(err)?;
            sim
        }
        Start::Bed(bed) => Simulation::from_bed(cfg, bed).map_err(err)?,
    };
    let dt = sim.derived().dt_s;
    let steps = identify::steps_for(cycles, frequency_hz, dt);
    let mut r = DriveRun {
        frequency_hz,
        amplitude_m,
        dt_s: dt,
        x: Vec::with_capacity(steps),
        v: Vec::with_capacity(steps),
        a: Vec::with_capacity(steps),
        force_is: Vec::with_capacity(steps),
        force_particles: Vec::with_capacity(steps),
    };
    record_steps(&mut sim, steps, watch, err, |s| {
        r.x.push(s.xd_m);
        r.v.push(s.vd_m_per_s);
        r.a.push(s.ad_m_per_s2);
        r.force_is.push(s.force_is_n);
        r.force_particles.push(-k2 * s.torque_particles_n_m);
    })?;
    Ok(r)
}

/// The one stepping loop of the validator's runs: `steps` steps of `sim`, each step's sample
/// handed to `record`, `watch` asked every [`crate::watch::CHECK_EVERY_STEPS`] steps whether
/// to stop ([`Error::Interrupted`]). Scenes with outputs run in `pidlab_run::Runner`; these
/// runs keep every step of a few channels in memory instead.
fn record_steps(
    sim: &mut Simulation,
    steps: usize,
    watch: &dyn crate::Watch,
    err: impl Fn(pidlab_dem::Error) -> Error,
    mut record: impl FnMut(&pidlab_dem::Sample),
) -> Result<(), Error> {
    for k in 0..steps as u64 {
        if k % crate::watch::CHECK_EVERY_STEPS == 0 && watch.stopped() {
            return Err(Error::Interrupted);
        }
        sim.step().map_err(&err)?;
        record(sim.sample());
    }
    Ok(())
}

/// V1: inertance of the empty cavity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Inertance {
    /// Identified m_eq (split over two frequencies). kg.
    pub identified_kg: f64,
    /// (2π/P)² J_s. kg.
    pub expected_kg: f64,
    /// |identified/expected − 1|.
    pub relative_error: f64,
    /// Identified stiffness (should be ~0). N/m.
    pub stiffness_n_per_m: f64,
    /// Identified damping at the first frequency (should be ~0). N s/m.
    pub damping_n_s_per_m: f64,
}

/// V1: the scene's damper with no particles, driven at 1 and 2 Hz with amplitude X.
pub fn inertance(base: &SimConfig, amplitude_m: f64) -> Result<Inertance, Error> {
    let mut cfg = base.clone();
    for s in &mut cfg.species {
        s.count = 0;
    }
    cfg.placement = pidlab_dem::Placement::Random;
    let mut pts = Vec::new();
    let mut c = 0.0;
    for f in [1.0, 2.0] {
        let r = drive(&cfg, 0.0, f, amplitude_m, 3)?;
        let id = identify_run(&r, &r.force_is, 1)?;
        if pts.is_empty() {
            c = id.ls_damping_n_s_per_m.value;
        }
        pts.push((2.0 * PI * f, id.ls_dynamic_stiffness_n_per_m.value));
    }
    let (m, k) = identify::split_mass_stiffness(&pts).ok_or(Error::Grid)?;
    let expected = cfg.inertance_kg();
    Ok(Inertance {
        identified_kg: m.value,
        expected_kg: expected,
        relative_error: (m.value / expected - 1.0).abs(),
        stiffness_n_per_m: k.value,
        damping_n_s_per_m: c,
    })
}

/// V1 coupled: the empty cavity's PID between a structure and the ground under a harmonic
/// ground motion, integrated by the DEM (force-driven: the screw follows the series spring, so
/// the flywheel and screw integration are tested, not only the identification), against the
/// exact linear solution of the same SDOF with an inerter of (2π/P)² J_s in series with the
/// spring (pidlab-model's matrix-exponential history).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoupledInertance {
    /// Structure mass. kg.
    pub structure_mass_kg: f64,
    /// Structure frequency. Hz.
    pub structure_frequency_hz: f64,
    /// Structure damping ratio.
    pub structure_damping_ratio: f64,
    /// PIDs in parallel.
    pub count: u32,
    /// Series stiffness of one PID. N/m.
    pub series_stiffness_n_per_m: f64,
    /// Ground motion a_g = A sin(2π f t): f. Hz.
    pub ground_frequency_hz: f64,
    /// A. m/s².
    pub ground_amplitude_m_per_s2: f64,
    /// Simulated time. s.
    pub duration_s: f64,
    /// Time step. s.
    pub dt_s: f64,
    /// Peak |u| of the exact solution. m.
    pub u_peak_m: f64,
    /// Peak |x_d| of the exact solution. m.
    pub xd_peak_m: f64,
    /// max |u_DEM − u_exact| / peak |u_exact|.
    pub u_error: f64,
    /// max |x_d,DEM − x_d,exact| / peak |x_d,exact|.
    pub xd_error: f64,
    /// m_in identified from the DEM's F_IS against ẍ_d over the run (broadband: transient and
    /// forced response together, so mass and stiffness separate in one fit). kg.
    pub identified_kg: f64,
    /// (2π/P)² J_s. kg.
    pub expected_kg: f64,
    /// |identified/expected − 1|.
    pub relative_error: f64,
}

/// The tolerance of V1 coupled on u and x_d against the exact solution: the DEM's coupled
/// integration is a one-step scheme whose phase error grows with ω dt; on the annulus scene's
/// empty cavity (dt = 2.5e-4 s, ω dt = 3e-3, four periods) it is 3.2e-4 of the peak. 1e-3 keeps
/// a factor 3 over that and stays far below the effect the particles have on the response
/// (4e-2 in the quickstart).
pub const COUPLED_TOLERANCE: f64 = 1e-3;

/// V1 coupled ([`CoupledInertance`]): on the scene's structure and series stiffness when it is
/// coupled; otherwise on a structure of 20 m_in at 2 Hz, ξ = 0.02, with the series spring
/// tuned to 1.5 × that frequency. Ground motion at 0.9 f_s with a static response of 1 mm, for
/// four structure periods from rest.
pub fn inertance_coupled(base: &SimConfig) -> Result<CoupledInertance, Error> {
    use pidlab_model::history::{Control, LinearModel, Output, PidDevice};
    let mut cfg = base.clone();
    for s in &mut cfg.species {
        s.count = 0;
    }
    cfg.placement = pidlab_dem::Placement::Random;
    let m_in = cfg.inertance_kg();
    let (structure, count, ks, housing) = match &base.drive {
        Drive::Coupled {
            structure,
            count,
            series_stiffness_n_per_m,
            housing,
            ..
        } => (*structure, *count, *series_stiffness_n_per_m, *housing),
        _ => {
            let w = 2.0 * PI * 2.0;
            let m = 20.0 * m_in;
            (
                pidlab_model::history::Structure {
                    mass_kg: m,
                    stiffness_n_per_m: m * w * w,
                    damping_ratio: 0.02,
                },
                1,
                m_in * (1.5 * w).powi(2),
                pidlab_dem::Housing::default(),
            )
        }
    };
    let ws = structure.omega_rad_per_s();
    let wg = 0.9 * ws;
    let amp = 1e-3 * ws * ws;
    cfg.drive = Drive::Coupled {
        structure,
        count,
        series_stiffness_n_per_m: ks,
        ground: pidlab_dem::GroundAcceleration::Function(std::sync::Arc::new(move |t| {
            amp * (wg * t).sin()
        })),
        housing,
    };
    let err = |error| Error::Dem {
        frequency_hz: wg / (2.0 * PI),
        amplitude_m: 0.0,
        error,
    };
    let mut sim = Simulation::new(cfg).map_err(err)?;
    let dt = sim.derived().dt_s;
    let duration = 4.0 * 2.0 * PI / ws;
    let steps = (duration / dt).round() as usize;
    let (mut u, mut xd, mut vd, mut ad, mut fis, mut ag) = (
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
    );
    record_steps(&mut sim, steps, crate::watch::none(), err, |s| {
        u.push(s.u_m);
        xd.push(s.xd_m);
        vd.push(s.vd_m_per_s);
        ad.push(s.ad_m_per_s2);
        fis.push(s.force_is_n);
        ag.push(s.ag_m_per_s2);
    })?;
    let model_err = |e: pidlab_model::Error| Error::Config(format!("linear model: {e}"));
    let dev = PidDevice {
        count,
        inertance_kg: m_in,
        damping_n_s_per_m: 0.0,
        stiffness_n_per_m: 0.0,
        series_stiffness_n_per_m: ks,
    };
    let h = LinearModel::new(&structure, &Control::Pid(dev))
        .map_err(model_err)?
        .simulate(dt, &ag)
        .map_err(model_err)?;
    let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let rel = |dem: &[f64], exact: &[f64]| {
        dem.iter()
            .zip(exact)
            .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()))
            / peak(exact).max(f64::MIN_POSITIVE)
    };
    let (u_x, xd_x) = (h.u_m(), h.output(Output::Xd).map_err(model_err)?);
    let fit = identify::least_squares(&xd, &vd, &ad, &fis);
    if !fit.separable {
        return Err(Error::Config(
            "V1 coupled: x_d and its acceleration stayed collinear; mass and stiffness do not \
             separate"
                .into(),
        ));
    }
    Ok(CoupledInertance {
        structure_mass_kg: structure.mass_kg,
        structure_frequency_hz: ws / (2.0 * PI),
        structure_damping_ratio: structure.damping_ratio,
        count,
        series_stiffness_n_per_m: ks,
        ground_frequency_hz: wg / (2.0 * PI),
        ground_amplitude_m_per_s2: amp,
        duration_s: steps as f64 * dt,
        dt_s: dt,
        u_peak_m: peak(u_x),
        xd_peak_m: peak(xd_x),
        u_error: rel(&u, u_x),
        xd_error: rel(&xd, xd_x),
        identified_kg: fit.mass_kg,
        expected_kg: m_in,
        relative_error: (fit.mass_kg / m_in - 1.0).abs(),
    })
}

fn identify_run(
    r: &DriveRun,
    force: &[f64],
    skip_after_ramp: usize,
) -> Result<HarmonicIdentification, Error> {
    identify::identify_harmonic(
        2.0 * PI * r.frequency_hz,
        r.amplitude_m,
        r.dt_s,
        &r.x,
        &r.v,
        &r.a,
        force,
        1 + skip_after_ramp,
    )
    .ok_or(Error::NoCycles {
        frequency_hz: r.frequency_hz,
    })
}

/// One row of V3: the particles' equivalent coefficients at (f, X).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoefficientRow {
    /// Drive frequency. Hz.
    pub frequency_hz: f64,
    /// Drive amplitude. m.
    pub amplitude_m: f64,
    /// Added mass of the particles m_eq (from the frequency split at this amplitude). kg.
    pub m_eq_kg: f64,
    /// Its 95 % half-width. kg.
    pub m_eq_ci95_kg: f64,
    /// c_eq (least squares over cycles). N s/m.
    pub c_eq_n_s_per_m: f64,
    /// Its 95 % half-width. N s/m.
    pub c_eq_ci95_n_s_per_m: f64,
    /// c_eq from the first harmonic. N s/m.
    pub c_eq_first_harmonic_n_s_per_m: f64,
    /// c_eq from the energy per cycle. N s/m.
    pub c_eq_energy_n_s_per_m: f64,
    /// k_eq (from the frequency split at this amplitude). N/m.
    pub k_eq_n_per_m: f64,
    /// Its 95 % half-width. N/m.
    pub k_eq_ci95_n_per_m: f64,
    /// Dynamic stiffness k_eq − m_eq ω² at this point. N/m.
    pub dynamic_stiffness_n_per_m: Estimate,
    /// Energy dissipated per cycle by the particles. J.
    pub energy_per_cycle_j: f64,
    /// Its 95 % half-width. J.
    pub energy_per_cycle_ci95_j: f64,
    /// Residual RMS / fitted RMS of the least squares (non-linearity).
    pub residual_ratio: f64,
    /// Third harmonic of the force over its first (non-linearity; 1/3 for Coulomb friction).
    pub third_harmonic_ratio: f64,
    /// c_eq of the second half of the steady cycles less the first's, over the mean
    /// (stationarity; NaN, null in JSON, with fewer than two cycles).
    pub c_eq_drift: f64,
    /// The mean loop's shape E / (4 X F_d,max): π/4 viscous, 1 Coulomb
    /// ([`identify::loop_fill`]).
    pub loop_fill: f64,
}

/// The steady cycles of one V3 run: the force–displacement loop of the particles, raw and as
/// the mean cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForceLoop {
    /// Drive frequency. Hz.
    pub frequency_hz: f64,
    /// Drive amplitude. m.
    pub amplitude_m: f64,
    /// Time from the start of the steady cycles (at most 400 samples a cycle). s.
    pub t_s: Vec<f64>,
    /// x_d. m.
    pub x_m: Vec<f64>,
    /// The particles' force −(2π/P) T_p. N.
    pub force_n: Vec<f64>,
    /// The mean steady cycle by phase ([`identify::mean_cycle`], closed: the first point
    /// repeated at the end): x_d. m.
    pub mean_x_m: Vec<f64>,
    /// The mean steady cycle: the particles' force. N.
    pub mean_force_n: Vec<f64>,
}

/// The steady cycles of a run (the ramp and the discarded cycle left out, as the
/// identification does).
fn steady_loop(r: &DriveRun) -> ForceLoop {
    let per = 1.0 / r.frequency_hz / r.dt_s;
    let whole = identify::whole_cycles(r.x.len(), per);
    let start = ((2.0 * per).round() as usize).min(r.x.len());
    let end = (((whole as f64) * per).round() as usize + 1).min(r.x.len());
    let stride = ((per / 400.0) as usize).max(1);
    let idx: Vec<usize> = (start..end).step_by(stride).collect();
    let w = 2.0 * PI * r.frequency_hz;
    let mut mean = identify::mean_cycle(
        r.dt_s,
        w,
        &r.x[start..end],
        &r.force_particles[start..end],
        start,
        identify::MEAN_CYCLE_BINS,
    );
    if let Some(&first) = mean.first() {
        mean.push(first);
    }
    ForceLoop {
        frequency_hz: r.frequency_hz,
        amplitude_m: r.amplitude_m,
        t_s: idx.iter().map(|&i| (i - start) as f64 * r.dt_s).collect(),
        x_m: idx.iter().map(|&i| r.x[i]).collect(),
        force_n: idx.iter().map(|&i| r.force_particles[i]).collect(),
        mean_x_m: mean.iter().map(|p| p.0).collect(),
        mean_force_n: mean.iter().map(|p| p.1).collect(),
    }
}

/// The grid's points, amplitude-major, frequency-minor: (f, X).
pub fn grid_points(frequencies_hz: &[f64], amplitudes_m: &[f64]) -> Vec<(f64, f64)> {
    amplitudes_m
        .iter()
        .flat_map(|&x| frequencies_hz.iter().map(move |&f| (f, x)))
        .collect()
}

/// What one V3 run yields: the identification at (f, X) and its steady cycles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// The harmonic identification of the particles' force.
    pub identification: HarmonicIdentification,
    /// The steady cycles, raw and mean.
    pub cycle: ForceLoop,
}

/// One V3 run at (f, X) from the grid's shared bed ([`shared_bed`]).
pub fn run_point(
    grid: &SimConfig,
    bed: &pidlab_dem::Bed,
    frequency_hz: f64,
    amplitude_m: f64,
    cycles: usize,
) -> Result<PointResult, Error> {
    run_point_watched(
        grid,
        bed,
        frequency_hz,
        amplitude_m,
        cycles,
        crate::watch::none(),
    )
}

/// [`run_point`] under a watch.
fn run_point_watched(
    grid: &SimConfig,
    bed: &pidlab_dem::Bed,
    frequency_hz: f64,
    amplitude_m: f64,
    cycles: usize,
    watch: &dyn crate::Watch,
) -> Result<PointResult, Error> {
    let r = drive_watched(
        grid,
        Start::Bed(bed),
        frequency_hz,
        amplitude_m,
        cycles,
        watch,
    )?;
    let identification = identify_run(&r, &r.force_particles, 1)?;
    Ok(PointResult {
        identification,
        cycle: steady_loop(&r),
    })
}

/// V3 over the grid (runs in parallel from one settled bed; `watch` is ticked once per
/// finished run, and stops them when it says so). Returns the rows and the force–displacement
/// loop of each run.
pub fn coefficients(
    base: &SimConfig,
    settle_s: f64,
    frequencies_hz: &[f64],
    amplitudes_m: &[f64],
    cycles: usize,
    watch: &dyn crate::Watch,
) -> Result<(Vec<CoefficientRow>, Vec<ForceLoop>), Error> {
    if frequencies_hz.len() < 2 {
        return Err(Error::Grid);
    }
    let points = grid_points(frequencies_hz, amplitudes_m);
    let (grid, bed) = shared_bed(base, settle_s, &points)?;
    let done: Vec<PointResult> = points
        .par_iter()
        .map(|&(f, x)| {
            if watch.stopped() {
                return Err(Error::Interrupted);
            }
            let r = run_point_watched(&grid, &bed, f, x, cycles, watch)?;
            watch.tick();
            Ok(r)
        })
        .collect::<Result<_, Error>>()?;
    assemble(frequencies_hz, amplitudes_m, done)
}

/// The V3 rows from the runs of every grid point (in [`grid_points`] order): m_eq and k_eq
/// from the frequency split at each amplitude, c_eq and the energy per point.
pub fn assemble(
    frequencies_hz: &[f64],
    amplitudes_m: &[f64],
    done: Vec<PointResult>,
) -> Result<(Vec<CoefficientRow>, Vec<ForceLoop>), Error> {
    if frequencies_hz.len() < 2 {
        return Err(Error::Grid);
    }
    if done.len() != frequencies_hz.len() * amplitudes_m.len() {
        return Err(Error::Config(format!(
            "{} V3 runs for a grid of {} points",
            done.len(),
            frequencies_hz.len() * amplitudes_m.len()
        )));
    }
    let (ids, loops): (Vec<HarmonicIdentification>, Vec<ForceLoop>) = done
        .into_iter()
        .map(|p| (p.identification, p.cycle))
        .unzip();
    let mut rows = Vec::with_capacity(ids.len());
    for (j, &x) in amplitudes_m.iter().enumerate() {
        let at: Vec<&HarmonicIdentification> = ids
            [j * frequencies_hz.len()..(j + 1) * frequencies_hz.len()]
            .iter()
            .collect();
        let pts: Vec<(f64, f64)> = at
            .iter()
            .map(|id| (id.omega_rad_per_s, id.ls_dynamic_stiffness_n_per_m.value))
            .collect();
        let (m, k) = identify::split_mass_stiffness(&pts).ok_or(Error::Grid)?;
        for (i, id) in at.iter().enumerate() {
            rows.push(CoefficientRow {
                frequency_hz: frequencies_hz[i],
                amplitude_m: x,
                m_eq_kg: m.value,
                m_eq_ci95_kg: m.ci95,
                c_eq_n_s_per_m: id.ls_damping_n_s_per_m.value,
                c_eq_ci95_n_s_per_m: id.ls_damping_n_s_per_m.ci95,
                c_eq_first_harmonic_n_s_per_m: id.fh_damping_n_s_per_m.value,
                c_eq_energy_n_s_per_m: id.energy_damping_n_s_per_m.value,
                k_eq_n_per_m: k.value,
                k_eq_ci95_n_per_m: k.ci95,
                dynamic_stiffness_n_per_m: id.ls_dynamic_stiffness_n_per_m,
                energy_per_cycle_j: id.energy_per_cycle_j.value,
                energy_per_cycle_ci95_j: id.energy_per_cycle_j.ci95,
                residual_ratio: id.residual_ratio,
                third_harmonic_ratio: id.third_harmonic_ratio,
                c_eq_drift: id.c_eq_drift,
                loop_fill: id.loop_fill,
            });
        }
    }
    Ok((rows, loops))
}

/// The grid's configuration: the automatic step taken at its most demanding point (the
/// smallest of the points' automatic steps) and fixed for all, so that every point starts from
/// the same bed.
pub fn grid_config(base: &SimConfig, points: &[(f64, f64)]) -> Result<SimConfig, Error> {
    let mut grid = base.clone();
    if let pidlab_dem::TimeStep::Auto { .. } = base.solver.time_step {
        let mut dt = f64::INFINITY;
        for &(f, x) in points {
            let d = Simulation::derive(&driven(base, f, x)).map_err(|error| Error::Dem {
                frequency_hz: f,
                amplitude_m: x,
                error,
            })?;
            dt = dt.min(d.dt_s);
        }
        grid.solver.time_step = pidlab_dem::TimeStep::Fixed { dt_s: dt };
    }
    Ok(grid)
}

/// One settled bed for every point of a grid: the automatic step is taken at the grid's most
/// demanding point (the smallest of the points' automatic steps) for all of them, so that the
/// bed, which depends on the step, is the same; it is settled once. Returns the grid's
/// configuration (that step fixed) and the bed.
pub fn shared_bed(
    base: &SimConfig,
    settle_s: f64,
    points: &[(f64, f64)],
) -> Result<(SimConfig, pidlab_dem::Bed), Error> {
    let (f, x) = points.first().copied().unwrap_or((1.0, 0.0));
    let err = |error| Error::Dem {
        frequency_hz: f,
        amplitude_m: x,
        error,
    };
    let grid = grid_config(base, points)?;
    let mut sim = Simulation::new(driven(&grid, f, x)).map_err(err)?;
    sim.settle(settle_s).map_err(err)?;
    Ok((grid, sim.bed()))
}

/// Time series of a coupled DEM run (V4), one sample per step, and its energy books.
#[derive(Debug, Clone)]
pub struct CoupledRun {
    /// Step. s.
    pub dt_s: f64,
    /// Structure displacement u. m.
    pub u_m: Vec<f64>,
    /// Screw displacement x_d of one PID. m.
    pub xd_m: Vec<f64>,
    /// Total damper force n k_s (u − x_d). N.
    pub force_n: Vec<f64>,
    /// Ground acceleration at each step. m/s².
    pub ag_m_per_s2: Vec<f64>,
    /// The energy audit's terms at the end of the run less those at its start (after
    /// settling), over all the PIDs: what the ground put in and what the structure and the
    /// particles' contacts dissipated over the record. J.
    pub energy: EnergyTerms,
}

impl CoupledRun {
    /// The particles' dissipation over the record, over all the PIDs: normal damping,
    /// tangential friction and damping, rolling resistance. J.
    pub fn particle_dissipation_j(&self) -> f64 {
        self.energy.diss_normal_j + self.energy.diss_tangential_j + self.energy.diss_rolling_j
    }
}

/// Runs the coupled configuration `base` (drive must be coupled) for `duration_s` after
/// `settle_s`.
pub fn coupled(base: &SimConfig, settle_s: f64, duration_s: f64) -> Result<CoupledRun, Error> {
    coupled_watched(base, settle_s, duration_s, crate::watch::none())
}

/// [`coupled`], stopping with [`Error::Interrupted`] when `watch` says so (it is looked at
/// every [`crate::watch::CHECK_EVERY_STEPS`] steps of the record; not ticked: the caller ticks
/// per finished run).
pub fn coupled_watched(
    base: &SimConfig,
    settle_s: f64,
    duration_s: f64,
    watch: &dyn crate::Watch,
) -> Result<CoupledRun, Error> {
    let Drive::Coupled { count, .. } = base.drive else {
        return Err(Error::NotCoupled);
    };
    let err = |error| Error::Coupled { error };
    let mut sim = Simulation::new(base.clone()).map_err(err)?;
    sim.settle(settle_s).map_err(err)?;
    let dt = sim.derived().dt_s;
    let steps = (duration_s / dt).round() as usize;
    let start = sim.sample().energy;
    let mut r = CoupledRun {
        dt_s: dt,
        u_m: Vec::with_capacity(steps),
        xd_m: Vec::with_capacity(steps),
        force_n: Vec::with_capacity(steps),
        ag_m_per_s2: Vec::with_capacity(steps),
        energy: EnergyTerms::default(),
    };
    let mut end = start;
    record_steps(&mut sim, steps, watch, err, |s| {
        r.u_m.push(s.u_m);
        r.xd_m.push(s.xd_m);
        r.force_n.push(f64::from(count) * s.force_is_n);
        r.ag_m_per_s2.push(s.ag_m_per_s2);
        end = s.energy;
    })?;
    r.energy = end.since(&start);
    Ok(r)
}

/// V2: rolling friction without collisions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RollingFriction {
    /// Particles rolling on the floor (one per sector, mid radius, clear of every wall).
    pub particles: usize,
    /// Identified friction force amplitude F_r of F_p ≈ m_add ẍ_d + F_r sign(ẋ_d). N.
    pub identified_offset_n: f64,
    /// The paper's m_i0 g (Eq. 7) summed over the particles. N.
    pub paper_offset_n: f64,
    /// identified / paper.
    pub ratio: f64,
    /// Identified added inertance m_add. kg.
    pub added_inertance_kg: f64,
    /// A sphere rolling without slip on the floor: (2/7) Σ m ρ² (2π/P)². kg.
    pub rolling_inertance_kg: f64,
}

/// V2: one particle per sector resting at mid radius, the floor moved by x_d = X sin(2πft)
/// (X small enough that no particle reaches a wall), sliding prevented (μ_s = 1) so that the
/// particles roll. The floor acceleration must be well above μ_r g, or the rolling resistance
/// holds the spheres to the floor for part of each cycle.
pub fn rolling_friction(
    base: &SimConfig,
    amplitude_m: f64,
    frequency_hz: f64,
) -> Result<RollingFriction, Error> {
    cfg_check(base)?;
    let mut cfg = base.clone();
    let c = cfg.cavity;
    let sectors = c.baffles.max(4) as usize;
    let Some(&s0) = cfg.species.first() else {
        return Err(Error::Config(
            "V2 needs a particle species (the scene has none)".into(),
        ));
    };
    let r = s0.radius_m;
    let rho = 0.5 * (c.inner_radius_m + c.outer_radius_m);
    cfg.species = vec![pidlab_dem::Species {
        count: sectors as u32,
        ..s0
    }];
    cfg.placement = pidlab_dem::Placement::Explicit {
        particles: (0..sectors)
            .map(|k| {
                let a = (k as f64 + 0.5) * 2.0 * PI / sectors as f64;
                pidlab_dem::InitialParticle {
                    species: 0,
                    position_m: [rho * a.cos(), rho * a.sin(), r],
                    velocity_m_per_s: [0.0; 3],
                    angular_velocity_rad_per_s: [0.0; 3],
                }
            })
            .collect(),
    };
    cfg.contact.sliding_friction = 1.0;
    let run = drive(&cfg, 0.05, frequency_hz, amplitude_m, 4)?;
    // Least squares of F_p = m ẍ + F_r sign(ẋ) over the steady cycles (after ramp + one).
    let per = (1.0 / frequency_hz / run.dt_s).round() as usize;
    let (mut saa, mut sas, mut sss, mut sfa, mut sfs) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 2 * per..run.x.len() {
        let (a, s, f) = (run.a[i], run.v[i].signum(), run.force_particles[i]);
        saa += a * a;
        sas += a * s;
        sss += s * s;
        sfa += f * a;
        sfs += f * s;
    }
    let det = saa * sss - sas * sas;
    // Relative to the scale of the terms: a determinant this small is a rank-deficient fit.
    if det.is_nan() || det <= 1e-12 * saa * sss {
        return Err(Error::Singular {
            what: "rolling-friction (m_add, F_r)",
            determinant: det,
        });
    }
    let (m_add, f_r) = ((sfa * sss - sfs * sas) / det, (saa * sfs - sas * sfa) / det);
    let k2 = pidlab_model::device::screw_ratio_rad_per_m(cfg.screw_lead_m);
    let m = s0.mass_kg();
    let g = -cfg.gravity_m_per_s2[2];
    // Eq. 7: m_i0 g = 2π R_i μ_f m_i g/(r_i P), μ_f = μ_r r_i.
    let paper = sectors as f64 * k2 * rho * cfg.contact.rolling_friction * m * g;
    Ok(RollingFriction {
        particles: sectors,
        identified_offset_n: f_r,
        paper_offset_n: paper,
        ratio: f_r / paper,
        added_inertance_kg: m_add,
        rolling_inertance_kg: 2.0 / 7.0 * sectors as f64 * m * rho * rho * k2 * k2,
    })
}

/// The configuration is usable by a validation run (validated by the DEM's own checks).
fn cfg_check(base: &SimConfig) -> Result<(), Error> {
    base.validate().map_err(|error| Error::Dem {
        frequency_hz: 0.0,
        amplitude_m: 0.0,
        error,
    })
}
