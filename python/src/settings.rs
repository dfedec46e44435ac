//! What every call that simulates takes from Python: the solver settings and the
//! parameter overrides (`set`), as the CLI's `--solver`, `--dt`, `--rtol` and `--set`.

use crate::errors::UsageError;
use pyo3::prelude::*;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::expr::{eval, Scope};
use servoscope_engine::Model;
use std::collections::HashMap;

/// A parameter value from Python: a number (SI) or an expression with a unit (`"1000 psi"`).
#[derive(FromPyObject, Clone)]
pub enum ParamArg {
    Number(f64),
    Text(String),
}

/// Solver settings and overrides; `None` keeps the model's own.
#[derive(FromPyObject, Default)]
#[pyo3(from_item_all)]
pub struct SimOptions {
    pub solver: Option<String>,
    pub dt: Option<f64>,
    pub rtol: Option<f64>,
    pub set: Option<HashMap<String, ParamArg>>,
}

impl SimOptions {
    /// The model's simulation settings with these overrides.
    pub fn simulation(&self, model: &Model) -> Simulation {
        model
            .diagram
            .simulation
            .overridden(self.solver.as_deref(), self.dt, self.rtol)
    }

    /// The overrides in SI.
    pub fn overrides(&self) -> PyResult<Scope> {
        match &self.set {
            Some(set) => si_values(set),
            None => Ok(Scope::new()),
        }
    }
}

/// Values in SI: numbers as they are, expressions evaluated as `--set` does.
pub fn si_values(values: &HashMap<String, ParamArg>) -> PyResult<Scope> {
    values
        .iter()
        .map(|(name, v)| {
            let si = match v {
                ParamArg::Number(x) => *x,
                ParamArg::Text(t) => eval(t, &Scope::new())
                    .map_err(|e| UsageError::new_err(format!("{name}={t}: {e}")))?,
            };
            Ok((name.clone(), si))
        })
        .collect()
}
