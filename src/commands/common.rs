//! What the commands share: loading models and data, simulation settings, progress
//! bars, writing results.

use crate::args::{DataArgs, ShardArgs, SimArgs};
use servoscope_analysis::experiment::{check_inputs, Experiment, Undriven};
use servoscope_analysis::inputs::{gather, Inputs};
use servoscope_analysis::shard::Shard;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use servoscope_engine::{Error, Registry, Result};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// The block library and the `fmu` block (co-simulation FMUs as blocks).
pub fn registry() -> Registry {
    servoscope_fmu::import::full_registry()
}

pub fn load_model(path: &Path) -> Result<Model> {
    Model::load(path)
}

/// The `--set` overrides (SI).
pub fn overrides(a: &SimArgs) -> Scope {
    crate::values::scope(&a.set)
}

/// The model's simulation settings with the command-line overrides.
pub fn settings(model: &Model, a: &SimArgs) -> Simulation {
    servoscope_analysis::inputs::settings(model, a.solver.as_deref(), a.dt, a.rtol, a.output_dt)
}

/// Every experiment named by `--data` or `--suite`, those of `--runs` when given.
pub fn experiments(a: &DataArgs) -> Result<Vec<Experiment>> {
    gather(a.suite.as_deref(), &a.data, &a.map, &a.runs)
}

/// The experiments to play into `model`: an error when some drive none of its inports,
/// a warning for each that leaves some of them at their defaults.
pub fn experiments_for(model: &Model, a: &DataArgs) -> Result<Vec<Experiment>> {
    let exps = experiments(a)?;
    warn_undriven(&check_inputs(model, &exps)?);
    Ok(exps)
}

/// The plan's inputs of a job, with the paths made absolute so that a cluster task
/// anywhere reads the same files.
pub fn plan_inputs(
    model: &Path,
    data: &DataArgs,
    sim: &SimArgs,
    t_end: Option<f64>,
) -> Result<Inputs> {
    let absolute = |p: &Path| -> Result<PathBuf> {
        std::path::absolute(p).map_err(|e| Error::Usage(format!("{}: {e}", p.display())))
    };
    Ok(Inputs {
        model: absolute(model)?,
        set: sim.set.iter().map(|s| (s.name.clone(), s.value)).collect(),
        data: data
            .data
            .iter()
            .map(|p| absolute(p))
            .collect::<Result<_>>()?,
        suite: data.suite.as_deref().map(absolute).transpose()?,
        maps: data.map.iter().map(|m| m.to_string()).collect(),
        select: data.runs.clone(),
        t_end,
        solver: sim.solver.clone(),
        dt: sim.dt,
        rtol: sim.rtol,
        output_dt: sim.output_dt,
    })
}

/// What a plan's job reads: the model as its file holds it, the experiments (with a
/// warning for each that leaves inports undriven) and the settings.
pub fn open_inputs(inputs: &Inputs) -> Result<(Model, Vec<Experiment>, Simulation)> {
    let model = inputs.model()?;
    let exps = inputs.experiments()?;
    warn_undriven(&check_inputs(&model, &exps)?);
    let sim = inputs.settings(&model);
    Ok((model, exps, sim))
}

pub fn warn_undriven(undriven: &[Undriven]) {
    for u in undriven {
        eprintln!("servoscope: warning: {u}");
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

/// Status lines of a long library call: the message of a progress bar on a terminal,
/// timed lines on stderr otherwise.
pub struct Status {
    bar: Mutex<Option<indicatif::ProgressBar>>,
    started: Instant,
}

impl Status {
    pub fn new(label: &str) -> Status {
        Status {
            bar: Mutex::new(progress_bar(label)),
            started: Instant::now(),
        }
    }

    pub fn line(&self, msg: &str) {
        if let Ok(b) = self.bar.lock() {
            match b.as_ref() {
                Some(b) => b.set_message(msg.trim().to_string()),
                None => eprintln!("[{:6.1} s] {msg}", self.started.elapsed().as_secs_f64()),
            }
        }
    }

    pub fn finish(self) {
        if let Ok(Some(b)) = self.bar.into_inner() {
            b.finish_and_clear();
        }
    }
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
    servoscope_analysis::io::write_json(path, value)
}

/// Refuses an output path that is the input model (checked before any work).
pub fn guard_output(input: &Path, out: &Path) -> Result<()> {
    if servoscope_engine::atomic_file::same_file(input, out) {
        return Err(Error::Usage(format!(
            "{}: refusing to overwrite the input model; choose another -o",
            out.display()
        )));
    }
    Ok(())
}

/// The shard this process runs: `--shard`, else the scheduler's array task, else all.
pub fn this_shard(a: &ShardArgs) -> Result<Shard> {
    match a.shard {
        Some(s) => Ok(s),
        None => Ok(Shard::from_env(|k| std::env::var(k).ok(), a.shards)?.unwrap_or(Shard::WHOLE)),
    }
}
