//! What the commands share: loading models and data, parsing `--set` and `--map`,
//! progress bars.

use crate::args::{DataArgs, SimArgs};
use servoscope_analysis::experiment::{load_suite, Experiment};
use servoscope_analysis::io::csv::ColumnMap;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use servoscope_engine::{Error, Registry, Result};
use std::io::IsTerminal;
use std::path::Path;

/// The block library and the `fmu` block (co-simulation FMUs as blocks).
pub fn registry() -> Registry {
    let mut r = servoscope_blocks::registry();
    servoscope_fmu::import::register(&mut r);
    r
}

pub fn load_model(path: &Path) -> Result<Model> {
    Model::load(path)
}

/// `--set NAME=VALUE` pairs (SI values, or expressions with a unit: `1000 psi`).
pub fn overrides(sets: &[String]) -> Result<Scope> {
    let mut scope = Scope::new();
    for s in sets {
        let Some((k, v)) = s.split_once('=') else {
            return Err(Error::Usage(format!("--set {s}: expected NAME=VALUE")));
        };
        let value = servoscope_engine::expr::eval(v, &Scope::new())
            .map_err(|e| Error::Usage(format!("--set {s}: {e}")))?;
        scope.insert(k.trim().to_string(), value);
    }
    Ok(scope)
}

/// The model's simulation settings with the command-line overrides.
pub fn settings(model: &Model, a: &SimArgs) -> Simulation {
    let mut sim = model.diagram.simulation.clone();
    if let Some(s) = &a.solver {
        sim.solver = s.clone();
    }
    if a.dt.is_some() {
        sim.dt = a.dt;
    }
    if let Some(r) = a.rtol {
        sim.rtol = r;
    }
    sim
}

/// Every experiment named by `--data` or `--suite`.
pub fn experiments(a: &DataArgs) -> Result<Vec<Experiment>> {
    let maps = a
        .map
        .iter()
        .map(|m| m.parse::<ColumnMap>())
        .collect::<Result<Vec<_>>>()?;
    let mut out = Vec::new();
    if let Some(s) = &a.suite {
        out.extend(load_suite(s)?);
    }
    for f in &a.data {
        out.push(Experiment::from_file(f, &maps)?);
    }
    select_runs(out, &a.runs)
}

/// The experiments matching any of `patterns` (all when there are none); a pattern that
/// matches nothing is an error listing the names there are.
fn select_runs(exps: Vec<Experiment>, patterns: &[String]) -> Result<Vec<Experiment>> {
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

/// A progress bar on a terminal, nothing otherwise.
pub fn progress_bar(label: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = indicatif::ProgressBar::new(1000);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb.set_message(label.to_string());
    Some(pb)
}

/// Commands that compare need at least one experiment.
pub fn require_data(exps: &[Experiment], command: &str) -> Result<()> {
    if exps.is_empty() {
        return Err(Error::Usage(format!(
            "{command} needs measurements: --data FILE.csv ... or --suite SUITE.ron"
        )));
    }
    Ok(())
}

/// Writes any serialisable value as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Usage(format!("cannot write JSON: {e}")))?;
    servoscope_analysis::io::atomic_write(path, text.as_bytes())
}

/// Saves `model` with `values` (SI) written into its parameters, to `out` (never over
/// the input file).
pub fn write_model(model: &Model, input: &Path, out: &Path, values: &Scope) -> Result<()> {
    if same_file(input, out) {
        return Err(Error::Usage(format!(
            "{}: refusing to overwrite the input model; choose another -o",
            out.display()
        )));
    }
    let mut d = model.diagram.clone();
    servoscope_engine::diagram::set_parameters_si(&mut d, values);
    servoscope_engine::load::save_diagram(&d, out)
}

/// Refuses an output path that is the input model (checked before any work).
pub fn guard_output(input: &Path, out: &Path) -> Result<()> {
    if same_file(input, out) {
        return Err(Error::Usage(format!(
            "{}: refusing to overwrite the input model; choose another -o",
            out.display()
        )));
    }
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::wildcard_match;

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
}
