//! Experiments (measured CSV files and suites of them) played into models.

use crate::io::csv::{read_table, ColumnMap, ReadOptions, Table};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use servoscope_engine::compiled::Compiled;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;
use servoscope_engine::simulate::{simulate, Inputs, RunSpec, Series};
use servoscope_engine::trace::Trace;
use std::path::Path;

/// One measured run: the data, and parameter values that belong to it (e.g. the load
/// level of a bench run).
#[derive(Clone, Debug)]
pub struct Experiment {
    pub name: String,
    pub table: Table,
    pub overrides: Scope,
}

impl Experiment {
    pub fn from_file(path: &Path, maps: &[ColumnMap]) -> Result<Experiment> {
        let table = read_table(
            path,
            &ReadOptions {
                maps: maps.to_vec(),
                keep: None,
            },
        )?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        Ok(Experiment {
            name,
            table,
            overrides: Scope::new(),
        })
    }
}

/// Names a set of experiments (for a model's history): their names, comma separated.
pub fn data_key(exps: &[Experiment]) -> String {
    let names: Vec<&str> = exps.iter().map(|e| e.name.as_str()).collect();
    names.join(",")
}

/// A suite file (RON): experiments with their column maps and parameter values.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    pub experiments: Vec<SuiteEntry>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteEntry {
    #[serde(default)]
    pub name: String,
    /// CSV path, relative to the suite file.
    pub file: String,
    /// `NAME=COLUMN[:UNIT]` bindings.
    #[serde(default)]
    pub maps: Vec<String>,
    /// Model parameter values (SI) for this experiment.
    #[serde(default)]
    pub params: IndexMap<String, f64>,
}

/// Loads every experiment of a suite file.
pub fn load_suite(path: &Path) -> Result<Vec<Experiment>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Load(format!("{}: cannot read: {e}", path.display())))?;
    let suite: Suite = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(text.trim_start_matches("Suite"))
        .map_err(|e| {
            Error::Load(format!(
                "{}:{}:{}: {}",
                path.display(),
                e.span.start.line,
                e.span.start.col,
                e.code
            ))
        })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    suite
        .experiments
        .iter()
        .map(|e| {
            let maps = e
                .maps
                .iter()
                .map(|m| m.parse::<ColumnMap>())
                .collect::<Result<Vec<_>>>()?;
            let mut exp = Experiment::from_file(&dir.join(&e.file), &maps)?;
            if !e.name.is_empty() {
                exp.name = e.name.clone();
            }
            exp.overrides = e.params.iter().map(|(k, v)| (k.clone(), *v)).collect();
            Ok(exp)
        })
        .collect()
}

/// Which inports the table drives, as series; the others keep their defaults.
pub fn inputs_from_table(model: &Compiled, table: &Table) -> Inputs {
    Inputs {
        series: model
            .inputs()
            .iter()
            .map(|ip| {
                table
                    .column(&ip.name)
                    .map(|c| Series::new(table.time.clone(), c.to_vec()))
            })
            .collect(),
    }
}

/// Simulates `exp` on `model` (parameters: `overrides`, then the experiment's own),
/// with outputs at the data's time stamps.
pub fn run_experiment(
    model: &Model,
    registry: &Registry,
    overrides: &Scope,
    exp: &Experiment,
    sim: &Simulation,
) -> Result<Trace> {
    let mut scope = overrides.clone();
    for (k, v) in &exp.overrides {
        scope.insert(k.clone(), *v);
    }
    let mut compiled = model.compile(registry, &scope)?;
    run_compiled(&mut compiled, &exp.table, sim, &[], &mut |_| true)
}

/// Runs a compiled model over a table's time span and stamps.
pub fn run_compiled(
    compiled: &mut Compiled,
    table: &Table,
    sim: &Simulation,
    probes: &[String],
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<Trace> {
    let t = &table.time;
    if t.len() < 2 {
        return Err(Error::Data(format!(
            "{}: needs at least two rows of data",
            table.source
        )));
    }
    let mut inputs = inputs_from_table(compiled, table);
    let mut breakpoints: Vec<f64> = inputs
        .series
        .iter()
        .flatten()
        .flat_map(|s| s.kinks())
        .collect();
    breakpoints.sort_by(f64::total_cmp);
    breakpoints.dedup();
    let spec = RunSpec {
        t_start: t[0],
        t_end: t[t.len() - 1],
        output_times: Some(t.clone()),
        breakpoints,
        probes: probes.to_vec(),
    };
    simulate(compiled, sim, &mut inputs, &spec, progress)
}
