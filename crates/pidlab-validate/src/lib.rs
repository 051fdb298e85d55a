//! The validator (`shared/spec/VALIDATION.md`): how far the equivalent coefficients of the
//! paper are from what the particles do. This crate starts with the identification of
//! equivalent coefficients from a driven force signal ([`identify`]); the V1–V4 runs and the
//! report build on it.
#![warn(missing_docs)]

pub mod identify;
