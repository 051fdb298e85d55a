//! The one error type of this crate.

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What can go wrong in the reduced-order model. Every variant names the parameter and value
/// involved so that a command line can turn it into a one-line message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is not finite or outside its allowed range.
    #[error("{name} = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Parameter name, as the `snake_case` key of the API (`mu`, `delta1`, …).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words (`(0, 100]`).
        allowed: String,
    },
    /// The system is not asymptotically stable, so no stationary response exists.
    #[error("the {system} is not asymptotically stable ({detail}); no stationary response exists")]
    Unstable {
        /// Which system.
        system: &'static str,
        /// Which test failed.
        detail: String,
    },
    /// A design target cannot be met by any design inside the bounds.
    #[error("no {method} design within the bounds reaches {name} = {target}: {detail}")]
    Unreachable {
        /// The design method.
        method: &'static str,
        /// The target's name (`target_gamma_u`).
        name: &'static str,
        /// The target value.
        target: f64,
        /// What was reachable instead.
        detail: String,
    },
    /// An output asked of a linear model whose control has none (x_d of a TMD).
    #[error("the linear model has no output {output}")]
    NoOutput {
        /// The output's name.
        output: String,
    },
    /// A numerical method failed (singular system, no convergence).
    #[error("numerical failure in {0}")]
    Numerical(String),
    /// A ground-motion record could not be read.
    #[error("{path}:{line}: {message}")]
    Record {
        /// The file.
        path: String,
        /// 1-based line (0 when the file as a whole is at fault).
        line: usize,
        /// What is wrong.
        message: String,
    },
}
