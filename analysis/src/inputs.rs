//! What a planned job reads: the model, the measurements and the solver settings, written
//! into its plan so that every shard of the job, on any node, reads the same files.

use crate::experiment::{load_suite_with, select_runs, Experiment};
use crate::io::ColumnMap;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use servoscope_engine::diagram::Simulation;
use servoscope_engine::error::Result;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use std::path::PathBuf;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inputs {
    /// The model file (absolute).
    pub model: PathBuf,
    /// Parameter values set on the model (SI).
    #[serde(default)]
    pub set: IndexMap<String, f64>,
    /// Measured CSV files (absolute).
    #[serde(default)]
    pub data: Vec<PathBuf>,
    /// A suite of experiments (absolute).
    #[serde(default)]
    pub suite: Option<PathBuf>,
    /// `NAME=COLUMN[:UNIT]` bindings of the data's columns.
    #[serde(default)]
    pub maps: Vec<String>,
    /// Experiment name patterns to keep.
    #[serde(default)]
    pub select: Vec<String>,
    /// End time without data (default: the model's).
    #[serde(default)]
    pub t_end: Option<f64>,
    #[serde(default)]
    pub solver: Option<String>,
    #[serde(default)]
    pub dt: Option<f64>,
    #[serde(default)]
    pub rtol: Option<f64>,
    #[serde(default)]
    pub output_dt: Option<f64>,
}

impl Inputs {
    /// The model as its file holds it (`set` is applied by the job).
    pub fn model(&self) -> Result<Model> {
        Model::load(&self.model)
    }

    /// The values of `set`, as overrides.
    pub fn overrides(&self) -> Scope {
        self.set.iter().map(|(k, v)| (k.clone(), *v)).collect()
    }

    /// The suite's experiments, then the files', those of `select` when given.
    pub fn experiments(&self) -> Result<Vec<Experiment>> {
        let maps: Vec<ColumnMap> = self.maps.iter().map(|m| m.parse()).collect::<Result<_>>()?;
        gather(self.suite.as_deref(), &self.data, &maps, &self.select)
    }

    /// The model's simulation settings with the plan's overrides.
    pub fn settings(&self, model: &Model) -> Simulation {
        settings(
            model,
            self.solver.as_deref(),
            self.dt,
            self.rtol,
            self.output_dt,
        )
    }
}

/// The model's simulation settings with the given overrides.
pub fn settings(
    model: &Model,
    solver: Option<&str>,
    dt: Option<f64>,
    rtol: Option<f64>,
    output_dt: Option<f64>,
) -> Simulation {
    let mut sim = model.diagram.simulation.overridden(solver, dt, rtol);
    if let Some(h) = output_dt {
        sim.output_dt = h;
    }
    sim
}

/// The experiments of a suite and of CSV files, those whose names match `select` when
/// given. `maps` binds columns of every file, the suite's included.
pub fn gather(
    suite: Option<&std::path::Path>,
    files: &[PathBuf],
    maps: &[ColumnMap],
    select: &[String],
) -> Result<Vec<Experiment>> {
    let mut out = Vec::new();
    if let Some(s) = suite {
        out.extend(load_suite_with(s, maps)?);
    }
    for f in files {
        out.push(Experiment::from_file(f, maps)?);
    }
    select_runs(out, select)
}
