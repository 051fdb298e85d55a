//! The validator (docs/validation.md): how far the equivalent coefficients of the paper are
//! from what the particles do.
//!
//! - [`identify`]: equivalent coefficients from a driven force signal (least squares, first
//!   harmonic, energy per cycle) with cycle-to-cycle intervals, and the m/k split across
//!   frequencies;
//! - [`runs`]: the driven DEM runs of V1 (empty cavity), V2 (rolling), V3 (the grid) and the
//!   coupled run of V4;
//! - [`references`]: the analytical forms (rigid lock, exact linear particle, paper, consistent)
//!   and the verdicts;
//! - [`coupled`]: V4, the coupled DEM against the linear SDOF-PID, and the stepped sine;
//! - [`report`]: all of it for one scene, as `report.json`, with the ensemble over seeds and the
//!   systematic-error budget;
//! - [`render`]: the report as a reader gets it: report.md, figures, runs.mcap, report.html;
//! - [`options`]: [`Validation::of`]`(&scene)`, the whole validation with its options' defaults
//!   in one place.
#![warn(missing_docs)]

pub mod coupled;
pub mod identify;
pub mod options;
pub mod references;
pub mod render;
pub mod report;
pub mod runs;
pub mod watch;

pub use options::{PlannedRuns, Validation, ValidationOptions};
pub use watch::{Observed, Observers, Stoppable, Watch};
