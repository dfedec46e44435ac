//! Running a plan's runs into a tidy table, and merging the tables of its shards.

use super::outcome::step_metrics;
use super::plan::Plan;
use crate::experiment::{run_experiment, Experiment};
use crate::io::csv::write_table;
use crate::metrics::compare_trace;
use crate::shard::Shard;
use rayon::prelude::*;
use servoscope_engine::atomic_file::atomic_write;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;
use servoscope_engine::simulate::{simulate, Inputs, RunSpec};
use servoscope_engine::trace::Trace;
use std::path::Path;

/// One row per run and experiment: run, the swept values, experiment, status, then per
/// outport its final value, max, RMS, overshoot (%), settling time (s) and, with data,
/// its NRMSE against the data. Cells are text, numbers in their shortest exact form.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

const FIGURES: [&str; 5] = ["final", "max", "rms", "overshoot_pct", "settling_s"];

/// A plan with what it runs on: the model, the block library, the experiments that
/// drive it (none: the inports' defaults) and the solver settings.
pub struct Study<'a> {
    pub plan: &'a Plan,
    pub model: &'a Model,
    pub registry: &'a Registry,
    pub experiments: &'a [Experiment],
    pub sim: &'a Simulation,
}

impl Study<'_> {
    /// Runs the shard's runs on the local cores. A run that fails is a row with its
    /// error as status; a parameter name the model does not have fails the whole sweep.
    /// `traces`: a folder for each run's trace CSV. `done` hears of each finished run.
    pub fn run(
        &self,
        shard: Shard,
        traces: Option<&Path>,
        done: &(dyn Fn() + Sync),
    ) -> Result<Table> {
        let outports = self.model.diagram.outport_names();
        let header = header(self.plan, &outports, !self.experiments.is_empty());
        if let Some(first) = self.plan.runs.first() {
            self.model.parameters(&scope(self.plan, first))?;
        }
        let rows: Vec<Vec<Vec<String>>> = shard
            .runs(self.plan.runs.len())
            .into_par_iter()
            .map(|i| {
                let rows = self.run_one(i, traces, &outports);
                done();
                rows
            })
            .collect::<Result<_>>()?;
        Ok(Table {
            header,
            rows: rows.into_iter().flatten().collect(),
        })
    }

    /// Run `i`'s rows, one per experiment.
    fn run_one(
        &self,
        i: usize,
        traces: Option<&Path>,
        outports: &[String],
    ) -> Result<Vec<Vec<String>>> {
        let values = &self.plan.runs[i];
        let cases: Vec<Option<&Experiment>> = if self.experiments.is_empty() {
            vec![None]
        } else {
            self.experiments.iter().map(Some).collect()
        };
        let mut rows = Vec::new();
        for exp in cases {
            let mut row = vec![i.to_string()];
            row.extend(values.iter().map(|v| cell(Some(*v))));
            row.push(exp.map(|e| e.name.clone()).unwrap_or_default());
            match self.simulate(values, exp) {
                Ok(trace) => {
                    if let Some(dir) = traces {
                        write_trace(dir, i, exp, &trace)?;
                    }
                    row.push("ok".into());
                    row.extend(figures(&trace, exp, outports));
                }
                Err(e) => {
                    row.push(format!("error: {e}"));
                    let per_outport = FIGURES.len() + usize::from(exp.is_some());
                    row.extend(std::iter::repeat_n(
                        String::new(),
                        per_outport * outports.len(),
                    ));
                }
            }
            rows.push(row);
        }
        Ok(rows)
    }

    /// One run on one experiment (or on the inports' defaults). On an experiment the run
    /// is the comparison fit and diagnose make: a rounding sensor's outport reads its
    /// value before rounding ([`run_experiment`]).
    fn simulate(&self, values: &[f64], exp: Option<&Experiment>) -> Result<Trace> {
        let set = scope(self.plan, values);
        match exp {
            Some(e) => run_experiment(self.model, self.registry, &set, e, self.sim),
            None => {
                let mut c = self.model.compile(self.registry, &set)?;
                let spec = RunSpec {
                    t_start: 0.0,
                    t_end: self.plan.inputs.t_end.unwrap_or(self.sim.t_end),
                    ..RunSpec::default()
                };
                let mut inputs = Inputs::none(&c);
                simulate(&mut c, self.sim, &mut inputs, &spec, &mut |_| true)
            }
        }
    }
}

fn header(plan: &Plan, outports: &[String], with_data: bool) -> Vec<String> {
    let mut h = vec!["run".to_string()];
    h.extend(plan.parameters.iter().cloned());
    h.extend(["experiment".to_string(), "status".to_string()]);
    for o in outports {
        h.extend(FIGURES.iter().map(|f| format!("{o}_{f}")));
        if with_data {
            h.push(format!("{o}_nrmse"));
        }
    }
    h
}

/// The shared values, then the run's (an experiment's own go over them).
fn scope(plan: &Plan, values: &[f64]) -> Scope {
    let mut s: Scope = plan
        .inputs
        .set
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    s.extend(plan.parameters.iter().cloned().zip(values.iter().copied()));
    s
}

fn figures(trace: &Trace, exp: Option<&Experiment>, outports: &[String]) -> Vec<String> {
    let fit = exp.map(|e| compare_trace(e, trace, None));
    let mut cells = Vec::new();
    for (c, name) in outports.iter().enumerate() {
        let m = step_metrics(&trace.time, &trace.values[c]);
        cells.push(cell(m.map(|m| m.final_value)));
        cells.push(cell(m.map(|m| m.max)));
        cells.push(cell(m.map(|m| m.rms)));
        cells.push(cell(m.and_then(|m| m.overshoot)));
        cells.push(cell(m.and_then(|m| m.settling_time)));
        if let Some(fit) = &fit {
            let nrmse = fit.channels.iter().find(|ch| &ch.channel == name);
            cells.push(cell(nrmse.map(|ch| ch.nrmse)));
        }
    }
    cells
}

/// A number in its shortest exact form, plain between 1e-4 and 1e15, else in exponent
/// form; empty for none.
pub(super) fn cell(v: Option<f64>) -> String {
    match v {
        Some(v) if v == 0.0 || (1e-4..1e15).contains(&v.abs()) => format!("{v}"),
        Some(v) if v.is_finite() => format!("{v:e}"),
        Some(v) => format!("{v}").to_lowercase(),
        None => String::new(),
    }
}

fn write_trace(dir: &Path, run: usize, exp: Option<&Experiment>, trace: &Trace) -> Result<()> {
    let name = match exp {
        Some(e) => format!("run_{run:06}_{}.csv", e.name),
        None => format!("run_{run:06}.csv"),
    };
    let names: Vec<&str> = trace.names.iter().map(|s| s.as_str()).collect();
    let cols: Vec<&[f64]> = trace.values.iter().map(|v| v.as_slice()).collect();
    write_table(&dir.join(name), &names, &trace.time, &cols)
}

impl Table {
    /// Writes the table, atomically: Parquet for a `.parquet` path, else CSV.
    pub fn write(&self, path: &Path) -> Result<()> {
        if is_parquet(path) {
            return super::parquet::write(self, path);
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        let err = |e: csv::Error| Error::Usage(format!("{}: {e}", path.display()));
        w.write_record(&self.header).map_err(err)?;
        for row in &self.rows {
            w.write_record(row).map_err(err)?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| Error::Usage(format!("{}: {e}", path.display())))?;
        atomic_write(path, &bytes)
    }

    /// Reads a table that [`Table::write`] wrote.
    pub fn read(path: &Path) -> Result<Table> {
        if is_parquet(path) {
            return super::parquet::read(path);
        }
        let err = |e: csv::Error| Error::Data(format!("{}: {e}", path.display()));
        let mut r = csv::Reader::from_path(path).map_err(err)?;
        let header = r.headers().map_err(err)?.iter().map(String::from).collect();
        let rows = r
            .records()
            .map(|rec| rec.map(|r| r.iter().map(String::from).collect()))
            .collect::<std::result::Result<_, _>>()
            .map_err(err)?;
        Ok(Table { header, rows })
    }
}

fn is_parquet(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"))
}

/// The shards' tables as one, in run order. Every run of the plan must be in exactly
/// one part, and every part must have the same columns.
pub fn merge(plan: &Plan, parts: &[(String, Table)]) -> Result<Table> {
    let Some((first_name, first)) = parts.first() else {
        return Err(Error::Usage("merge needs at least one part".into()));
    };
    let n = plan.runs.len();
    // The part each run's rows came from.
    let mut owner: Vec<Option<usize>> = vec![None; n];
    let mut rows: Vec<(usize, &Vec<String>)> = Vec::new();
    for (p, (name, part)) in parts.iter().enumerate() {
        if part.header != first.header {
            return Err(Error::Data(format!(
                "{name}: its columns differ from those of {first_name}"
            )));
        }
        for (k, row) in part.rows.iter().enumerate() {
            let run = row
                .first()
                .and_then(|r| r.parse::<usize>().ok())
                .filter(|r| *r < n)
                .ok_or_else(|| {
                    Error::Data(format!(
                        "{name}: row {} names no run of the plan (0..{n})",
                        k + 2
                    ))
                })?;
            match owner[run] {
                Some(q) if q != p => {
                    return Err(Error::Data(format!(
                        "run {run} is in both {} and {name}: a shard was given twice",
                        parts[q].0
                    )))
                }
                _ => owner[run] = Some(p),
            }
            rows.push((run, row));
        }
    }
    let missing: Vec<String> = (0..n)
        .filter(|r| owner[*r].is_none())
        .map(|r| r.to_string())
        .collect();
    if !missing.is_empty() {
        let shown = missing
            .iter()
            .take(10)
            .cloned()
            .collect::<Vec<_>>()
            .join(", ");
        return Err(Error::Data(format!(
            "{} of {n} runs are in no part (runs {shown}{}): a shard is missing or failed",
            missing.len(),
            if missing.len() > 10 { ", ..." } else { "" }
        )));
    }
    rows.sort_by_key(|(run, _)| *run);
    Ok(Table {
        header: first.header.clone(),
        rows: rows.into_iter().map(|(_, r)| r.clone()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Table as Csv;
    use crate::shard::Shard;

    /// A run on data is the comparison fit makes: the encoder's outport holds its
    /// reading before rounding (0.6), not the count (0.5).
    #[test]
    fn a_run_on_data_reads_a_rounding_sensor_before_rounding() {
        let model = crate::experiment::encoder();
        let registry = servoscope_blocks::registry();
        let sim = model.diagram.simulation.clone();
        let u = vec![0.0, 0.1, 0.3, 0.6];
        let table = Csv::from_si("u.csv", vec![0.0, 0.1, 0.2, 0.3], [("u".into(), u)].into());
        let none = Scope::new();
        let record =
            crate::synth::synthesize(&model, &registry, &none, &table, &[("y", 0.0)], 1, &sim)
                .unwrap();
        let plan = Plan {
            inputs: Default::default(),
            parameters: vec!["q".into()],
            runs: vec![vec![0.25]],
        };
        let study = Study {
            plan: &plan,
            model: &model,
            registry: &registry,
            experiments: std::slice::from_ref(&record),
            sim: &sim,
        };
        let out = study.run(Shard::new(0, 1).unwrap(), None, &|| {}).unwrap();
        let final_y = out.header.iter().position(|h| h == "y_final").unwrap();
        assert_eq!(out.rows[0][final_y], "0.6");
    }
}
