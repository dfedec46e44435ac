//! `servoscope sweep`: plan a grid or Monte Carlo study, run it (whole or one shard),
//! merge the shards.

use super::common::{guard_output, open_inputs, plan_inputs, progress_bar, registry, this_shard};
use crate::args::{NewSweepArgs, SweepAction, SweepArgs};
use servoscope_analysis::shard::Shard;
use servoscope_analysis::sweep::{grid, merge, samples, Plan, Study, Table};
use servoscope_engine::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

pub fn sweep(a: SweepArgs) -> Result<()> {
    match a.action {
        Some(SweepAction::Run {
            plan,
            shard,
            out,
            traces,
        }) => {
            let shard = this_shard(&shard)?;
            guard_output(&plan, &out)?;
            execute(&Plan::load(&plan)?, shard, &out, traces.as_deref())
        }
        Some(SweepAction::Merge { plan, parts, out }) => merge_parts(&plan, &parts, &out),
        None => new_sweep(a.new),
    }
}

fn new_sweep(a: NewSweepArgs) -> Result<()> {
    let model = a.model.clone().ok_or_else(|| {
        Error::Usage("sweep needs a model: servoscope sweep MODEL --grid ... -o table.csv".into())
    })?;
    let plan = plan(&model, &a)?;
    match (&a.plan, &a.out) {
        (Some(path), _) => {
            guard_output(&model, path)?;
            plan.save(path)?;
            println!("{}: {} runs planned", path.display(), plan.runs.len());
            Ok(())
        }
        (None, Some(out)) => {
            guard_output(&model, out)?;
            execute(&plan, Shard::WHOLE, out, a.traces.as_deref())
        }
        (None, None) => Err(Error::Usage(
            "sweep writes a table (-o table.csv) or a plan (--plan plan.json)".into(),
        )),
    }
}

/// The run list of the arguments.
fn plan(model: &Path, a: &NewSweepArgs) -> Result<Plan> {
    let (parameters, runs) = match (&a.grid, a.samples) {
        (Some(g), None) if a.dist.is_empty() => grid(g)?,
        (None, Some(n)) if !a.dist.is_empty() => (
            a.dist.iter().map(|(name, _)| name.clone()).collect(),
            samples(n, a.seed, &a.dist),
        ),
        _ => {
            return Err(Error::Usage(
                "sweep takes either --grid, or --samples N with --dist".into(),
            ))
        }
    };
    Ok(Plan {
        inputs: plan_inputs(model, &a.data, &a.sim, a.t_end)?,
        parameters,
        runs,
    })
}

/// Runs the shard's runs of `plan` and writes their table.
fn execute(plan: &Plan, shard: Shard, out: &Path, traces: Option<&Path>) -> Result<()> {
    let (model, exps, sim) = open_inputs(&plan.inputs)?;
    if let Some(dir) = traces {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::Usage(format!("{}: cannot create: {e}", dir.display())))?;
    }
    let n = shard.runs(plan.runs.len()).len();
    let bar = progress_bar("sweep");
    let finished = AtomicUsize::new(0);
    let done = || {
        let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(b) = &bar {
            b.set_position((1000 * k / n.max(1)) as u64);
        }
    };
    let registry = registry();
    let study = Study {
        plan,
        model: &model,
        registry: &registry,
        experiments: &exps,
        sim: &sim,
    };
    let table = study.run(shard, traces, &done)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    table.write(out)?;
    let failed = table
        .rows
        .iter()
        .filter(|r| r[plan.parameters.len() + 2] != "ok")
        .count();
    eprintln!(
        "{}: {n} runs{}",
        out.display(),
        if failed > 0 {
            format!(", {failed} rows failed (see status)")
        } else {
            String::new()
        }
    );
    Ok(())
}

fn merge_parts(plan: &Path, parts: &[PathBuf], out: &Path) -> Result<()> {
    for input in parts.iter().map(|p| p.as_path()).chain([plan]) {
        guard_output(input, out)?;
    }
    let plan = Plan::load(plan)?;
    let tables = parts
        .iter()
        .map(|p| Ok((p.display().to_string(), Table::read(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let merged = merge(&plan, &tables)?;
    merged.write(out)?;
    eprintln!(
        "{}: {} runs from {} parts",
        out.display(),
        plan.runs.len(),
        parts.len()
    );
    Ok(())
}
