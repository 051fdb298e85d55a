//! # pidlab
//!
//! A particle-inertial damper (PID) is a flywheel driven by a ball screw (angle = 2π x_d / P)
//! with a cavity of particles: the screw turns a few kilograms of flywheel into tonnes of
//! inertance, and the particles dissipate energy by impacts and friction. pidlab simulates it
//! with the discrete-element method (DEM), couples it to a structure, calibrates an equivalent
//! linear model on the DEM, and designs with that model.
//!
//! This crate is the library's one entry point: it re-exports the crates by stage, and
//! [`prelude`] holds what a program needs. A program runs a scene like this:
//!
//! ```
//! use pidlab::prelude::*;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/impact.toml");
//! // Loaded and validated once: every problem of the file at once, with its position.
//! let scene = Scene::load(path)?;
//! // Variants are typed, and validated again: here, a shorter run.
//! let short = scene.with_duration_s(0.002)?;
//! let mut samples = Recorder::default();
//! let outcome = Runner::of(&short)?.run(&mut [&mut samples]);
//! assert_eq!(outcome.summary.status, Status::Completed);
//! assert!(!samples.samples.is_empty());
//! // The summary names the scene it ran, by the hash of its text.
//! assert_eq!(outcome.summary.scene_hash, short.hash());
//! # Ok(()) }
//! ```
//!
//! and reads a calibration of the equivalent model (docs/calibration.md) like this:
//!
//! ```
//! use pidlab::prelude::*;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let path = concat!(
//! #     env!("CARGO_MANIFEST_DIR"),
//! #     "/../../docs/results/sec33-band/calibration-e2e11.json"
//! # );
//! let cal = Calibration::read(std::path::Path::new(path))?;
//! // m_eq and c_eq of the particles at a stroke of 0.1 m and 1.7 Hz, inside the grid.
//! let c = cal.at(0.1, 1.7);
//! assert!(c.m_eq_kg > 0.0 && c.c_eq_n_s_per_m > 0.0 && !c.clamped);
//! # Ok(()) }
//! ```
//!
//! and the whole study, calibration to confirmed design (examples/calibrate_and_design.rs; on
//! the Section 3.3 scene this runs for more than an hour, so it is compiled here, not run;
//! tests/library.rs runs it on a small bed):
//!
//! ```no_run
//! use pidlab::calibrate::design::{Confirmation, Design};
//! use pidlab::prelude::*;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = Scene::load("scenes/paper-sec33-white-noise.toml")?;
//! let cal = Calibration::of(&scene).seeds(2).run()?;
//! let d = Design::for_target(0.95).species(&[cal]).search(&scene)?;
//! if let Confirmation::Confirmed(c) = d.confirm(&scene).seeds(3).run()? {
//!     println!("γ_U on the coupled DEM: {:.3} ± {:.3}", c.gamma_u_dem.value, c.gamma_u_dem.ci95);
//! }
//! # Ok(()) }
//! ```
//!
//! The crates, by stage (dependencies run one way, down this list):
//!
//! | module | crate | what it holds |
//! |---|---|---|
//! | [`model`] | `pidlab-model` | the equivalent model: device formulas, transfer functions, stationary RMS, time histories, ground motions |
//! | [`dem`] | `pidlab-dem` | the DEM: particles, contacts, cavity, energy balance |
//! | [`log`] | `pidlab-log` | the MCAP log with Foxglove's schemas, and its checker |
//! | [`scene`] | `pidlab-scene` | scene files, validated once into a [`Scene`](scene::Scene), and their typed variants |
//! | [`run`] | `pidlab-run` | the run loop and its observers |
//! | [`validate`] | `pidlab-validate` | the validator: reference cases, the coupled comparison, the error budget |
//! | [`calibrate`] | `pidlab-calibrate` | the calibrated model, its check against the DEM, design |
//! | [`sweep`] | `pidlab-sweep` | parameter sweeps, locally or on a scheduler, and stored tasks |
#![warn(missing_docs)]

pub use pidlab_calibrate as calibrate;
pub use pidlab_dem as dem;
pub use pidlab_log as log;
pub use pidlab_model as model;
pub use pidlab_run as run;
pub use pidlab_scene as scene;
pub use pidlab_sweep as sweep;
pub use pidlab_validate as validate;

/// What a program needs, in one `use pidlab::prelude::*;`.
pub mod prelude {
    pub use pidlab_calibrate::calibration::Particles as _;
    pub use pidlab_calibrate::{Calibration, Coefficients};
    pub use pidlab_run::{
        CsvSeries, McapLog, Observer, Outcome, Progress, Recorder, Runner, Status, Summary,
    };
    pub use pidlab_scene::{Change, Motion, Scene, SceneError, SceneFile, Species};
    pub use pidlab_validate::{Observed, Validation, Watch};
}

/// docs/running.md's program, compiled as a doctest so that the page cannot drift from the
/// library.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/running.md")]
pub struct RunningMd;

/// docs/library.md's program, compiled likewise.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/library.md")]
pub struct LibraryMd;

/// The README's program, compiled likewise.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeMd;
