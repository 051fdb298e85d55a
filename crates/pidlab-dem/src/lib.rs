//! Discrete-element simulation of the particle-inertial damper (docs/dem.md).
//!
//! rapier3d-f64 hosts the bodies, the integration (symplectic Euler) and the broad phase; this
//! crate owns the contact law and its history ([`contact`]), the analytic cavity walls
//! ([`cavity`]), the torque on the flywheel and the structure/screw equations ([`Simulation`]).
//! SI units throughout; world frame z up, the flywheel turns about z.
#![warn(missing_docs)]

pub mod bench_scene;
pub mod calibrate;
pub mod cavity;
pub mod config;
pub mod contact;
pub mod energy;
mod error;
pub mod liggghts;
mod packing;
mod sim;
pub mod timestep;

pub use config::{
    CavityConfig, Drive, GroundAcceleration, Housing, HousingMount, InitialParticle, Material,
    Placement, SimConfig, SolverConfig, Species, Threads, TimeStep,
};
pub use energy::EnergyTerms;
pub use error::{Error, Result};
pub use sim::{Bed, BedParticle, Derived, ParticleState, Sample, Simulation, StageTimes};
