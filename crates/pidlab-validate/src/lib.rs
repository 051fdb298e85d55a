//! The validator (`shared/spec/VALIDATION.md`): how far the equivalent coefficients of the
//! paper are from what the particles do. This crate starts with the identification of
//! equivalent coefficients from a driven force signal ([`identify`]) and the driven DEM runs of
//! V1 and V3 ([`runs`]).
#![warn(missing_docs)]

pub mod identify;
pub mod runs;
