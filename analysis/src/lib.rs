//! # Servoscope analysis
//!
//! Pure functions from (model, experiments) to numbers and series: compare, fit,
//! diagnose, frequency responses, ARX, failure regions, and the report that shows them.
//! They hold no state and print nothing; the CLI, the editor and the bindings present
//! their results.

pub mod apply;
pub mod arx;
pub mod audit;
pub mod calibrate;
pub mod diagnose;
pub mod experiment;
pub mod fit;
pub mod freq;
pub mod inputs;
pub mod io;
pub mod linearize;
pub mod metrics;
pub mod regions;
pub mod report;
pub mod shard;
pub mod sweep;
pub mod synth;
pub mod whiteness;

pub use apply::{apply_effect, Applied, ApplyOptions};
pub use diagnose::{diagnose, Candidate, DiagnoseOptions, Diagnoser, Diagnosis};
pub use experiment::{Experiment, Suite};
pub use fit::{fit, uncertain_params, FitOptions, FitParam, FitResult, Objective};
pub use inputs::Inputs;
pub use metrics::{compare, compare_trace, noise_level, ChannelFit, Comparison, ExperimentFit};
