//! Errors of loading, compiling and simulating. Each renders as one line that says what
//! went wrong and where (file, line, block, port).

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// Reading or parsing a file.
    #[error("{0}")]
    Load(String),
    /// A structural or parameter problem in the diagram, with the block path.
    #[error("{0}")]
    Compile(String),
    /// The simulation stopped.
    #[error("{0}")]
    Sim(#[from] SimError),
    /// A data file problem (CSV), with the row.
    #[error("{0}")]
    Data(String),
    /// A bad argument or request.
    #[error("{0}")]
    Usage(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Why a simulation stopped.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    #[error("at t = {t:.6} s: {what} of block '{block}' is {value} (not finite)")]
    NonFinite {
        t: f64,
        block: String,
        what: String,
        value: f64,
    },
    #[error("at t = {t:.6} s: the solver's step fell to {h:.3e} s; fastest state: {state}. Try a looser rtol, a smaller dt for a fixed-step solver, or check the parameters of that block")]
    StepTooSmall { t: f64, h: f64, state: String },
    #[error("at t = {t:.6} s: the algebraic loop through {blocks} did not converge (scaled residual {residual:.3e}). Check the loop's parameters or add a capacitance to break it")]
    LoopFailed {
        t: f64,
        blocks: String,
        residual: f64,
    },
    #[error("at t = {t:.6} s: {message}")]
    Other { t: f64, message: String },
    /// A fixed-step explicit run whose step the model's fastest mode does not allow.
    #[error("at t = {t:.6} s: {message}")]
    Unstable { t: f64, message: String },
    #[error("stopped by the user at t = {t:.6} s")]
    Cancelled { t: f64 },
}
