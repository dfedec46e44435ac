//! Sweeps and Monte Carlo studies: a plan of runs (parameter values), a deterministic
//! slice of it per shard, one tidy row of metrics per run and experiment, and a merge of
//! the shards' tables that checks every run is there exactly once.
//!
//! Run `i` depends on its index only (its grid point, or its own random stream), so the
//! merged table of any sharding equals the single-machine table byte for byte.

mod outcome;
mod parquet;
mod plan;
mod space;
mod table;

pub use outcome::{step_metrics, StepMetrics};
pub use plan::Plan;
pub use space::{grid, samples, Dist};
pub use table::{merge, Study, Table};
