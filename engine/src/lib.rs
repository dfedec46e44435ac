//! # Servoscope engine
//!
//! Data flows one way: a [`diagram::Diagram`] (the model as written) is compiled into a
//! flat [`compiled::Compiled`] model, which the solvers drive to produce a
//! [`trace::Trace`]. Comparing traces with measurements is the `servoscope-analysis`
//! crate's job. The engine knows no block: the `blocks` crate fills a
//! [`registry::Registry`].

mod algebraic_loop;
pub mod atomic_file;
pub mod block;
pub mod codegen;
pub mod compile;
pub mod compiled;
pub mod cosim;
mod coupling;
pub mod diagram;
pub mod effect;
pub mod error;
mod evaluator;
pub mod expr;
pub mod kernel;
pub mod load;
pub mod model;
pub mod params;
pub mod registry;
pub mod simulate;
pub mod solver;
pub mod stability;
pub mod stop;
pub mod suggest;
pub mod trace;
pub mod units;

#[cfg(test)]
mod tests;

pub use block::{Block, BlockSpec, Built, Io, Port, SampleTime};
pub use compile::{compile, Source};
pub use compiled::Compiled;
pub use cosim::CoSimulation;
pub use diagram::{BlockDef, Diagram, ParamValue, Parameter, Wire};
pub use error::{Error, Result, SimError};
pub use model::Model;
pub use params::{ParamError, ParamResult, ParamUse, Params};
pub use registry::{BlockKind, Registry};
pub use simulate::{simulate, Inputs, RunSpec, Series};
pub use trace::Trace;
pub use units::Quantity;
