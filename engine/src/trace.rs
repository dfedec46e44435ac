//! Time series of the outports and probed signals: the input of every analysis.

use crate::units::Quantity;

/// Simulated (or measured) channels on one time base, SI.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    pub time: Vec<f64>,
    pub names: Vec<String>,
    pub quantities: Vec<Quantity>,
    /// One vector per channel, aligned with `time`.
    pub values: Vec<Vec<f64>>,
    /// What the run cost.
    pub stats: RunStats,
    /// The continuous state at the end of the run (operating points, warm starts).
    pub final_state: Vec<f64>,
}

/// Work done by one simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Accepted solver steps.
    pub steps: usize,
    /// Evaluations of the derivatives (including Jacobian columns).
    pub rhs_evals: usize,
    /// Located zero-crossing events.
    pub events: usize,
}

impl Trace {
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.values[i].as_slice())
    }
    pub fn len(&self) -> usize {
        self.time.len()
    }
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}
