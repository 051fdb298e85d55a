//! The equivalent linear model of the particle-inertial damper (PID) of Xie et al.,
//! *Buildings* 2023, 13, 2264, rebuilt as in docs/model.md (its Decisions are
//! followed; equation numbers are the paper's).
//!
//! - [`device`]: flywheel, screw, rolling friction and contact coefficients (Eqs. 3–8, 14–27),
//!   with the paper's λ and the consistent λ side by side, and the exact linear-particle impedance.
//! - [`transfer`]: transfer functions as complex functions of the frequency ratio α
//!   (Eqs. 12–13, 31–38) and the TMD's.
//! - [`rms`]: stationary RMS responses and the ratios γ_U, γ_Fd (Eqs. 36–40), exactly by a
//!   Lyapunov equation and independently by adaptive quadrature.
//! - [`design`]: fixed point (Eq. 45), performance–cost (Eqs. 46–47) and Den Hartog TMD designs.
//! - [`table2`]: the paper's Table 2 recomputed beside the printed values.
//! - [`map`]: the γ_U parameter maps of Figs. 6–7.
//! - [`history`]: exact (first-order-hold) linear time histories of the SDOF, SDOF-PID, SDOF-TMD.
//! - [`building`]: linear shear buildings of any number of storeys with PIDs on any storeys:
//!   M, C, K, modes, and the state-space model whose stationary RMS and histories [`history`]
//!   computes.
//! - [`signal`]: RMS and peak of a sampled signal.
//! - [`ground`]: ground motions shared with the DEM: harmonic, band-limited white noise,
//!   Kanai–Tajimi (with an optional envelope), recorded motions from CSV and PEER `.AT2`.
//!
//! Everything is SI; non-dimensional ratios follow docs/model.md, notation (ξ2 is referred to m and ω).
#![warn(missing_docs)]

pub mod building;
mod check;
pub mod design;
pub mod device;
mod error;
pub mod ground;
pub mod history;
mod linalg;
pub mod map;
mod params;
mod quadrature;
pub mod rms;
pub mod signal;
mod spectrum;
pub mod table2;
pub mod transfer;

pub use error::{Error, Result};
/// nalgebra, whose matrices the API hands out (a building's M, C, K).
pub use nalgebra;
pub use params::{PidParams, TmdParams};
pub use quadrature::{GaussKronrod, integrate_adaptive};
pub use spectrum::Spectrum;
