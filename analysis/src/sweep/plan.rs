//! A sweep's plan: the model, the swept parameters and each run's values, the data and
//! the solver settings. Written once as JSON, then run whole or shard by shard.

use crate::inputs::Inputs;
use serde::{Deserialize, Serialize};
use servoscope_engine::atomic_file::atomic_write;
use servoscope_engine::error::{Error, Result};
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The model, its data and settings (the values of `set` every run shares).
    pub inputs: Inputs,
    /// The swept parameters, in the table's column order.
    pub parameters: Vec<String>,
    /// Each run's values, in the order of `parameters`.
    pub runs: Vec<Vec<f64>>,
}

impl Plan {
    pub fn load(path: &Path) -> Result<Plan> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Load(format!("{}: cannot read: {e}", path.display())))?;
        let plan: Plan = serde_json::from_str(&text)
            .map_err(|e| Error::Load(format!("{}: not a sweep plan: {e}", path.display())))?;
        if let Some(i) = plan
            .runs
            .iter()
            .position(|r| r.len() != plan.parameters.len())
        {
            return Err(Error::Load(format!(
                "{}: run {i} has {} values for {} parameters",
                path.display(),
                plan.runs[i].len(),
                plan.parameters.len()
            )));
        }
        Ok(plan)
    }

    /// Writes the plan as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Usage(format!("cannot write the plan: {e}")))?;
        atomic_write(path, text.as_bytes())
    }
}
