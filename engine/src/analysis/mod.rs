//! Analysis: pure functions from (model, experiments) to numbers and series. They hold
//! no state and print nothing; the CLI and the editor present their results.

pub mod arx;
pub mod freq;
pub mod linearize;
pub mod metrics;
pub mod regions;
pub mod whiteness;

pub use metrics::{compare, compare_trace, noise_level, ChannelFit, Comparison, ExperimentFit};
