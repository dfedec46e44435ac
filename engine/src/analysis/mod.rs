//! Analysis: pure functions from (model, experiments) to numbers and series. They hold
//! no state and print nothing; the CLI and the editor present their results.

pub mod arx;
pub mod diagnose;
pub mod fit;
pub mod freq;
pub mod linearize;
pub mod metrics;
pub mod regions;
pub mod whiteness;

pub use diagnose::{diagnose, Candidate, DiagnoseOptions, Diagnosis};
pub use fit::{fit, uncertain_params, FitOptions, FitParam, FitResult, Objective};
pub use metrics::{compare, compare_trace, noise_level, ChannelFit, Comparison, ExperimentFit};
