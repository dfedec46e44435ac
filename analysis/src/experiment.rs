//! Experiments (measured CSV files and suites of them) played into models.

use crate::io::csv::{read_table, ColumnMap, ReadOptions, Table};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use servoscope_engine::compiled::Compiled;
use servoscope_engine::diagram::{Diagram, Simulation};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;
use servoscope_engine::simulate::{simulate, Inputs, RunSpec, Series};
use servoscope_engine::trace::Trace;
use servoscope_engine::Params;
use std::fmt;
use std::path::Path;

/// One measured run: the data, and parameter values that belong to it (e.g. the load
/// level of a bench run).
#[derive(Clone, Debug)]
pub struct Experiment {
    pub name: String,
    pub table: Table,
    pub overrides: Scope,
    /// Output interval of a plain run of this experiment (s); `None` records at the
    /// data's time stamps. Comparisons always use the stamps.
    pub output_dt: Option<f64>,
}

impl Experiment {
    /// An experiment of `table` with no parameters of its own.
    pub fn new(name: impl Into<String>, table: Table) -> Experiment {
        Experiment {
            name: name.into(),
            table,
            overrides: Scope::new(),
            output_dt: None,
        }
    }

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
        Ok(Experiment::new(name, table))
    }
}

/// Names a set of experiments (for a model's history): their names, comma separated.
pub fn data_key(exps: &[Experiment]) -> String {
    let names: Vec<&str> = exps.iter().map(|e| e.name.as_str()).collect();
    names.join(",")
}

/// The experiments whose names match any of `patterns` (`*` matches any run of
/// characters), in their order; all of them when there are no patterns. A pattern that
/// matches nothing is an error listing the names there are.
pub fn select_runs(exps: Vec<Experiment>, patterns: &[String]) -> Result<Vec<Experiment>> {
    if patterns.is_empty() {
        return Ok(exps);
    }
    if let Some(p) = patterns
        .iter()
        .find(|p| !exps.iter().any(|e| wildcard_match(p, &e.name)))
    {
        let names: Vec<&str> = exps.iter().map(|e| e.name.as_str()).collect();
        return Err(Error::Usage(format!(
            "--runs '{p}' matches no experiment (there are: {})",
            names.join(", ")
        )));
    }
    Ok(exps
        .into_iter()
        .filter(|e| patterns.iter().any(|p| wildcard_match(p, &e.name)))
        .collect())
}

/// `*` matches any run of characters; everything else matches itself.
fn wildcard_match(pattern: &str, name: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == name,
        Some((head, rest)) => {
            name.starts_with(head)
                && (0..=name.len() - head.len()).any(|i| {
                    name.is_char_boundary(head.len() + i)
                        && wildcard_match(rest, &name[head.len() + i..])
                })
        }
    }
}

/// Inports of a model that an experiment's data leave at their default values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Undriven {
    /// The data file, as messages name it.
    pub source: String,
    /// `(inport, default value in SI, " " and its SI unit or nothing for a signal)`.
    pub inports: Vec<(String, f64, String)>,
}

impl fmt::Display for Undriven {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list: Vec<String> = self
            .inports
            .iter()
            .map(|(name, default, unit)| format!("{name} = {default}{unit}"))
            .collect();
        write!(
            f,
            "{}: no column drives {}, kept at the default: {}; bind a column with --map NAME=COLUMN",
            self.source,
            if self.inports.len() == 1 { "this inport" } else { "these inports" },
            list.join(", ")
        )
    }
}

/// Checks that the experiments drive `model`: data that drive none of its inports would
/// play the defaults and compare nothing the bench did, so they are an error naming the
/// inports, the file's columns and how to bind them. The inports that some data leave
/// undriven come back, one entry per experiment, for the caller to warn about.
pub fn check_inputs(model: &Model, exps: &[Experiment]) -> Result<Vec<Undriven>> {
    let inports = &model.diagram.inports;
    let mut undriven = Vec::new();
    if inports.is_empty() {
        return Ok(undriven);
    }
    for e in exps {
        let missing: Vec<_> = inports
            .iter()
            .filter(|i| e.table.column(&i.name).is_none())
            .collect();
        if missing.len() == inports.len() {
            let names: Vec<&str> = inports.iter().map(|i| i.name.as_str()).collect();
            return Err(Error::Data(format!(
                "{}: no column drives an inport of the model (inports: {}; columns: {}); \
                 name a column after an inport or bind one with --map {}=COLUMN",
                e.table.source,
                names.join(", "),
                e.table.header.join(", "),
                names[0]
            )));
        }
        if !missing.is_empty() {
            undriven.push(Undriven {
                source: e.table.source.clone(),
                inports: missing
                    .iter()
                    .map(|i| {
                        let unit = match i.quantity.si_unit() {
                            "1" => String::new(),
                            u => format!(" {u}"),
                        };
                        (i.name.clone(), i.default, unit)
                    })
                    .collect(),
            });
        }
    }
    Ok(undriven)
}

/// The first of `inports` that the experiment drives with a varying signal, and its
/// values: the input that frequency responses and cross-correlations are taken from.
pub fn first_varying_input<'a>(
    exp: &'a Experiment,
    inports: &[String],
) -> Option<(&'a str, &'a [f64])> {
    inports.iter().find_map(|n| {
        let (name, c) = exp.table.columns.get_key_value(n)?;
        c.iter()
            .any(|v| *v != c[0])
            .then_some((name.as_str(), c.as_slice()))
    })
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
    /// Output interval of a plain run (s); default: the data's time stamps.
    #[serde(default)]
    pub output_dt: Option<f64>,
}

/// Loads every experiment of a suite file.
pub fn load_suite(path: &Path) -> Result<Vec<Experiment>> {
    load_suite_with(path, &[])
}

/// Loads every experiment of a suite file, each with `extra` column bindings on top of
/// its own (one of `extra` replaces the suite's binding of the same name).
pub fn load_suite_with(path: &Path, extra: &[ColumnMap]) -> Result<Vec<Experiment>> {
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
            let mut maps = e
                .maps
                .iter()
                .map(|m| m.parse::<ColumnMap>())
                .collect::<Result<Vec<_>>>()?;
            maps.retain(|m| !extra.iter().any(|x| x.name == m.name));
            maps.extend_from_slice(extra);
            let mut exp = Experiment::from_file(&dir.join(&e.file), &maps)?;
            if !e.name.is_empty() {
                exp.name = e.name.clone();
            }
            exp.overrides = e.params.iter().map(|(k, v)| (k.clone(), *v)).collect();
            if let Some(h) = e.output_dt.filter(|h| !(h.is_finite() && *h > 0.0)) {
                return Err(Error::Load(format!(
                    "{}: experiment '{}': output_dt must be a positive time in seconds, got {h}",
                    path.display(),
                    exp.name
                )));
            }
            exp.output_dt = e.output_dt;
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
/// with outputs at the data's time stamps, for comparison with its data: a rounding
/// sensor's outport gives the reading before rounding ([`readings_before_rounding`]).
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
    let mut compiled = match readings_before_rounding(model, &scope)? {
        Some(unrounded) => unrounded.compile(registry, &scope)?,
        None => model.compile(registry, &scope)?,
    };
    run_compiled(&mut compiled, &exp.table, sim, &[], &mut |_| true)
}

/// The resolution of the sensor the outport `channel` reads (0: none), when it comes
/// straight from a `sensor` block; `scope` holds the model's parameters in SI.
pub fn sensor_quantum(d: &Diagram, scope: &Scope, channel: &str) -> Option<f64> {
    let out = d.outports.iter().find(|o| o.name == channel)?;
    let (block, _) = Diagram::split_port(&out.from);
    let def = d.blocks.get(block)?;
    if def.kind != "sensor" {
        return None;
    }
    Params::new(&def.params, scope)
        .number("quantum", 0.0, "", "")
        .ok()
}

/// `model` with every outport that reads a rounding sensor moved to the sensor's
/// reading before rounding (None when no outport does). Data are compared with that
/// reading: their own rounding is noise of quantum/sqrt(12), which is `noise_level`'s
/// floor, and rounding the model's too would make the misfit a step function of the
/// parameters, its finite-difference curvature a count of flipped samples.
fn readings_before_rounding(model: &Model, overrides: &Scope) -> Result<Option<Model>> {
    let scope = model.parameters(overrides)?;
    let d = &model.diagram;
    let mut unrounded: Option<Diagram> = None;
    for (k, out) in d.outports.iter().enumerate() {
        let (block, port) = Diagram::split_port(&out.from);
        let rounds = sensor_quantum(d, &scope, &out.name).is_some_and(|q| q > 0.0);
        if rounds && port == Some("y") {
            let copy = unrounded.get_or_insert_with(|| d.clone());
            copy.outports[k].from = format!("{block}.reading");
        }
    }
    Ok(unrounded.map(|diagram| Model {
        diagram,
        source: model.source.clone(),
    }))
}

/// Simulates `model` with `overrides` (SI) as `servoscope run` does: over `exp`'s data
/// when given (with the experiment's own parameter values where `overrides` has none),
/// outputs at its time stamps unless an output interval is given (`output_dt`, else the
/// experiment's own); else from 0 to `t_end` (the model's end time when `None`) every
/// `output_dt` (else the model's), with every inport at its default. `progress` gets the
/// fraction done and may cancel.
#[allow(clippy::too_many_arguments)]
pub fn run_model(
    model: &Model,
    registry: &Registry,
    overrides: &Scope,
    exp: Option<&Experiment>,
    sim: &Simulation,
    output_dt: Option<f64>,
    t_end: Option<f64>,
    probes: &[String],
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<Trace> {
    let mut sets = overrides.clone();
    if let Some(e) = exp {
        for (k, v) in &e.overrides {
            sets.entry(k.clone()).or_insert(*v);
        }
    }
    let mut compiled = model.compile(registry, &sets)?;
    let mut sim = sim.clone();
    let interval = output_dt.or(exp.and_then(|e| e.output_dt));
    if let Some(h) = interval {
        sim.output_dt = h;
    }
    let sim = &sim;
    match exp {
        Some(e) => {
            let stamps = match interval {
                Some(_) => Stamps::Interval,
                None => Stamps::Data,
            };
            run_table(&mut compiled, &e.table, sim, probes, stamps, progress)
        }
        None => {
            let spec = RunSpec {
                t_start: 0.0,
                t_end: t_end.unwrap_or(sim.t_end),
                probes: probes.to_vec(),
                ..RunSpec::default()
            };
            let mut inputs = Inputs::none(&compiled);
            simulate(&mut compiled, sim, &mut inputs, &spec, progress)
        }
    }
}

/// Runs a compiled model over a table's time span and stamps.
pub fn run_compiled(
    compiled: &mut Compiled,
    table: &Table,
    sim: &Simulation,
    probes: &[String],
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<Trace> {
    run_table(compiled, table, sim, probes, Stamps::Data, progress)
}

/// Where a run over a table records its outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stamps {
    /// At the table's time stamps.
    Data,
    /// Every `sim.output_dt` from the table's first time stamp.
    Interval,
}

/// Runs a compiled model over a table's time span, recording at `stamps`.
pub fn run_table(
    compiled: &mut Compiled,
    table: &Table,
    sim: &Simulation,
    probes: &[String],
    stamps: Stamps,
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
        output_times: (stamps == Stamps::Data).then(|| t.clone()),
        breakpoints,
        probes: probes.to_vec(),
    };
    simulate(compiled, sim, &mut inputs, &spec, progress)
}

/// A 0.25 m encoder reading the inport `u` (tests of the comparison before rounding).
#[cfg(test)]
pub(crate) fn encoder() -> Model {
    Model::from_text(
        r#"Model(
            parameters: {"q": (value: 0.25, unit: "m", doc: "count")},
            inports: [(name: "u", quantity: position)],
            outports: [(name: "y", from: "enc.y")],
            blocks: {"enc": (kind: "sensor", params: {"quantity": "position", "quantum": "q"})},
            wires: [(from: "u", to: ["enc.x"])],
        )"#,
        "encoder.ron",
    )
    .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Table;

    /// A model with a signal inport `u` and a force inport `f` (default 5 N).
    fn two_inports() -> Model {
        Model::from_text(
            r#"Model(
                inports: [(name: "u", quantity: signal), (name: "f", quantity: force, default: 5.0)],
                outports: [(name: "y", from: "g.y")],
                blocks: {"g": (kind: "gain", params: {"k": 1.0})},
                wires: [(from: "u", to: ["g.u"])],
            )"#,
            "two.ron",
        )
        .unwrap()
    }

    fn experiment(name: &str, columns: &[&str]) -> Experiment {
        let time = vec![0.0, 0.1, 0.2];
        let columns = columns
            .iter()
            .map(|c| (c.to_string(), vec![0.0, 1.0, 1.0]))
            .collect();
        Experiment::new(name, Table::from_si(&format!("{name}.csv"), time, columns))
    }

    #[test]
    fn data_must_drive_an_inport_and_the_undriven_ones_are_named() {
        let model = two_inports();
        let full = experiment("full", &["u", "f", "y"]);
        let partial = experiment("partial", &["u", "y"]);
        let undriven = check_inputs(&model, &[full, partial]).unwrap();
        assert_eq!(
            undriven,
            [Undriven {
                source: "partial.csv".into(),
                inports: vec![("f".into(), 5.0, " N".into())],
            }]
        );
        assert!(
            undriven[0].to_string().contains("f = 5 N"),
            "{}",
            undriven[0]
        );
        let none = experiment("none", &["command", "y"]);
        let e = check_inputs(&model, &[none]).unwrap_err().to_string();
        assert!(
            e.contains("none.csv: no column drives an inport of the model (inports: u, f; columns: t, command, y)")
                && e.contains("--map u=COLUMN"),
            "{e}"
        );
    }

    #[test]
    fn wildcards_match_runs_of_characters() {
        assert!(wildcard_match("L1_*", "L1_P3"));
        assert!(wildcard_match("*_P3", "L4_P3"));
        assert!(wildcard_match("L*P*", "L2_P1"));
        assert!(wildcard_match("sweep_small", "sweep_small"));
        assert!(!wildcard_match("L1_*", "L4_P1"));
        assert!(!wildcard_match("L1", "L1_P1"));
        assert!(wildcard_match("*", ""));
    }

    /// An encoder with a 0.25 m count: the record holds counts, the comparison the
    /// reading before rounding.
    #[test]
    fn data_are_compared_with_a_rounding_sensors_reading_before_rounding() {
        let model = encoder();
        let reg = servoscope_blocks::registry();
        let sim = model.diagram.simulation.clone();
        let u = vec![0.0, 0.1, 0.3, 0.6];
        let time = vec![0.0, 0.1, 0.2, 0.3];
        let table = Table::from_si("u.csv", time, [("u".to_string(), u.clone())].into());
        let record =
            crate::synth::synthesize(&model, &reg, &Scope::new(), &table, &[("y", 0.0)], 1, &sim)
                .unwrap();
        assert_eq!(record.table.column("y").unwrap(), [0.0, 0.0, 0.25, 0.5]);
        let tr = run_experiment(&model, &reg, &Scope::new(), &record, &sim).unwrap();
        assert_eq!(tr.channel("y").unwrap(), u);
        let unquantised: Scope = [("q".to_string(), 0.0)].into_iter().collect();
        assert!(readings_before_rounding(&model, &unquantised)
            .unwrap()
            .is_none());
    }
}
