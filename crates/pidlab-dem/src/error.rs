//! The one error type of the DEM crate.

/// Result with the DEM [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What can stop a DEM set-up or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of range or inconsistent.
    #[error("{key} = {value} is out of range: allowed {allowed}")]
    Config {
        /// Dotted key path of the value (`particles.radius_m`).
        key: String,
        /// The value given, as text.
        value: String,
        /// The allowed range or condition.
        allowed: String,
    },
    /// The particles could not be placed.
    #[error("cannot place the particles: {0}")]
    Packing(String),
    /// An overlap exceeded the configured limit: the time step is too large or E too soft.
    #[error(
        "overlap guard at t = {time_s:.6} s: overlap/R = {ratio:.4} exceeds {limit} ({what}); \
         reduce solver.dt_s / solver.safety or stiffen the material"
    )]
    Overlap {
        /// Simulated time. s.
        time_s: f64,
        /// Overlap over radius reached.
        ratio: f64,
        /// The configured limit.
        limit: f64,
        /// Which contact.
        what: String,
    },
    /// A state became NaN or infinite.
    #[error("non-finite state at t = {time_s:.6} s: {what}")]
    NonFinite {
        /// Simulated time. s.
        time_s: f64,
        /// Which quantity.
        what: String,
    },
    /// A numerical procedure failed.
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl Error {
    /// What happened, without the remedy the message suggests (for a check that itself varies
    /// the material or the step, where "stiffen the material" would be no advice).
    pub fn what_happened(&self) -> String {
        match self {
            Error::Overlap {
                time_s,
                ratio,
                limit,
                what,
            } => format!(
                "overlap guard at t = {time_s:.6} s: overlap/R = {ratio:.4} exceeds {limit} ({what})"
            ),
            other => other.to_string(),
        }
    }

    pub(crate) fn config(
        key: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Config {
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
