//! `servoscope diagnose` (which effect is missing), `apply` (add it and fit it) and
//! `effects` (the catalog).

use super::common::{
    experiments, guard_output, load_model, open_inputs, overrides, plan_inputs, registry,
    require_data, settings, this_shard, warn_undriven, write_json, Status,
};
use crate::args::{ApplyArgs, DiagnoseAction, DiagnoseArgs, DiagnosisOutputs, NewDiagnoseArgs};
use servoscope_analysis::diagnose::{gather, DiagnosisPlan, Part};
use servoscope_analysis::experiment::data_key;
use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::inputs::Inputs;
use servoscope_analysis::regions::RegionPolicy;
use servoscope_analysis::report::diagnosis_report;
use servoscope_analysis::shard::Shard;
use servoscope_analysis::{apply_effect, ApplyOptions};
use servoscope_analysis::{DiagnoseOptions, Diagnoser, Diagnosis};
use servoscope_blocks::effects::catalog;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::{Error, Model, Registry, Result};
use std::path::{Path, PathBuf};

pub fn list_effects() -> Result<()> {
    for e in catalog() {
        let params: Vec<String> = e
            .params
            .iter()
            .map(|p| format!("{} ({} .. {} {})", p.name, p.lo, p.hi, p.unit))
            .collect();
        println!(
            "{:<22} on {:<28} {}",
            e.id,
            e.attaches_to.join(", "),
            params.join(", ")
        );
        println!("{:<22}    symptom: {}", "", e.symptom);
    }
    Ok(())
}

pub fn diagnose(a: &DiagnoseArgs) -> Result<()> {
    match &a.action {
        Some(DiagnoseAction::Run { plan, shard, out }) => {
            guard_output(plan, out)?;
            screen_shard(plan, this_shard(shard)?, out)
        }
        Some(DiagnoseAction::Merge { plan, parts, out }) => merge_parts(plan, parts, out),
        None => diagnose_model(&a.new),
    }
}

fn diagnose_model(a: &NewDiagnoseArgs) -> Result<()> {
    let path = a.model.as_deref().ok_or_else(|| {
        Error::Usage("diagnose needs a model: servoscope diagnose MODEL --data FILE.csv".into())
    })?;
    for out in [&a.plan, &a.out.json].into_iter().flatten() {
        guard_output(path, out)?;
    }
    let inputs = plan_inputs(path, &a.data, &a.sim, None)?;
    let only: Vec<String> = a.only.iter().map(|e| e.id.to_string()).collect();
    let job = Job::open(&inputs, &only)?;
    let status = Status::new("diagnosing");
    let line = |m: &str| status.line(m);
    let run = job.diagnoser(&line)?;
    let prepared = run.prepare()?;
    if let Some(plan) = &a.plan {
        status.finish();
        let n = prepared.jobs.len();
        DiagnosisPlan {
            inputs,
            only,
            prepared,
        }
        .save(plan)?;
        println!("{}: {n} candidates to screen", plan.display());
        return Ok(());
    }
    let screened = run.screen(&prepared, 0..prepared.jobs.len())?;
    let d = run.conclude(&prepared, screened)?;
    status.finish();
    present(&d, &job, path, &a.out)
}

/// Screens the shard's candidates of a plan into a part.
fn screen_shard(plan_path: &Path, shard: Shard, out: &Path) -> Result<()> {
    let plan = DiagnosisPlan::load(plan_path)?;
    let job = Job::open(&plan.inputs, &plan.only)?;
    let status = Status::new("screening");
    let line = |m: &str| status.line(m);
    let jobs = shard.runs(plan.prepared.jobs.len());
    let n = jobs.len();
    let screened = job.diagnoser(&line)?.screen(&plan.prepared, jobs)?;
    status.finish();
    Part {
        calibrated_chi2: plan.prepared.calibrated.chi2,
        screened,
    }
    .save(out)?;
    eprintln!("{}: {n} candidates screened", out.display());
    Ok(())
}

/// Gathers the parts of a plan and concludes its diagnosis.
fn merge_parts(plan_path: &Path, parts: &[PathBuf], out: &DiagnosisOutputs) -> Result<()> {
    if let Some(json) = &out.json {
        for input in parts.iter().map(|p| p.as_path()).chain([plan_path]) {
            guard_output(input, json)?;
        }
    }
    let plan = DiagnosisPlan::load(plan_path)?;
    let parts = parts
        .iter()
        .map(|p| Ok((p.display().to_string(), Part::load(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let screened = gather(&plan.prepared, parts)?;
    let job = Job::open(&plan.inputs, &plan.only)?;
    let status = Status::new("concluding");
    let line = |m: &str| status.line(m);
    let d = job.diagnoser(&line)?.conclude(&plan.prepared, screened)?;
    status.finish();
    present(&d, &job, &plan.inputs.model, out)
}

/// What a diagnosis reads: the model with the plan's values set, its measurements, its
/// settings and the options.
struct Job {
    model: Model,
    exps: Vec<Experiment>,
    sim: Simulation,
    registry: Registry,
    catalog: Vec<servoscope_engine::effect::Effect>,
    opts: DiagnoseOptions,
}

impl Job {
    fn open(inputs: &Inputs, only: &[String]) -> Result<Job> {
        let (model, exps, sim) = open_inputs(inputs)?;
        require_data(&exps, "diagnose")?;
        Ok(Job {
            model: model.with_overrides(&inputs.overrides())?,
            exps,
            sim,
            registry: registry(),
            catalog: catalog(),
            opts: DiagnoseOptions {
                only: only.to_vec(),
                ..DiagnoseOptions::default()
            },
        })
    }

    fn diagnoser<'a>(&'a self, progress: &'a (dyn Fn(&str) + Sync)) -> Result<Diagnoser<'a>> {
        Diagnoser::new(
            &self.model,
            &self.registry,
            &self.catalog,
            &self.exps,
            &self.sim,
            &self.opts,
            progress,
        )
    }
}

/// Prints a diagnosis and writes its JSON and report.
fn present(d: &Diagnosis, job: &Job, model_path: &Path, out: &DiagnosisOutputs) -> Result<()> {
    print_diagnosis(d);
    let history = job.model.diagram.ladder(&data_key(&job.exps));
    if !history.is_empty() {
        let steps: Vec<String> = history
            .iter()
            .map(|(label, e)| format!("{label} {e:.4} %"))
            .collect();
        println!("history on these experiments: {}", steps.join(" -> "));
    }
    if let Some(p) = &out.json {
        write_json(p, &diagnosis_json(d))?;
    }
    if let Some(dir) = &out.report {
        let report = diagnosis_report(
            &format!("Diagnosis of {}", model_path.display()),
            d,
            &job.exps,
            &job.model.diagram.inport_names(),
            &history,
            &RegionPolicy::default(),
        );
        super::report::write(dir, &report)?;
    }
    Ok(())
}

/// The JSON of `diagnose --json`.
pub fn diagnosis_json(d: &Diagnosis) -> serde_json::Value {
    let params = |p: &indexmap::IndexMap<String, (f64, f64)>| -> serde_json::Value {
        p.iter()
            .map(|(k, v)| (k.clone(), serde_json::json!(v.0)))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    let sigma = |p: &indexmap::IndexMap<String, (f64, f64)>| -> serde_json::Value {
        p.iter()
            .map(|(k, v)| (k.clone(), serde_json::json!(v.1)))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    serde_json::json!({
        "baseline": {"error": d.baseline.error, "chi2": d.baseline.chi2},
        "calibrated": {"error": d.calibrated.error, "chi2": d.calibrated.chi2, "params": params(&d.calibrated.params), "uncertainty": sigma(&d.calibrated.params)},
        "candidates": d.candidates.iter().map(|c| serde_json::json!({
            "effect": c.effect, "block": c.block, "error": c.error, "chi2": c.chi2,
            "params": params(&c.params), "uncertainty": sigma(&c.params),
            "bic_gain": c.bic_gain, "cv_gain": c.cv_gain, "significant": c.significant, "evidence": c.evidence,
        })).collect::<Vec<_>>(),
        "verdict": d.verdict,
        "unexplained": d.unexplained,
        "n_residuals": d.n_residuals,
    })
}

pub fn print_diagnosis(d: &Diagnosis) {
    let n = d.n_residuals.max(1) as f64;
    println!(
        "baseline     error {:.4} %  chi2/N {:.3}",
        100.0 * d.baseline.error,
        d.baseline.chi2 / n
    );
    println!(
        "calibrated   error {:.4} %  chi2/N {:.3}",
        100.0 * d.calibrated.error,
        d.calibrated.chi2 / n
    );
    for (k, (v, s)) in &d.calibrated.params {
        println!("    {k:<10} {v:.5e} +- {s:.2e}");
    }
    println!(
        "{:<4} {:<22} {:<12} {:>9} {:>9} {:>12} {:>12} significant",
        "rank", "effect", "block", "error %", "chi2/N", "BIC gain", "CV gain"
    );
    for (i, c) in d.candidates.iter().enumerate() {
        let cv = c
            .cv_gain
            .map(|g| format!("{g:.1}"))
            .unwrap_or_else(|| "-".into());
        println!(
            "{:<4} {:<22} {:<12} {:>9.4} {:>9.3} {:>12.1} {:>12} {}",
            i + 1,
            c.effect,
            c.block,
            100.0 * c.error,
            c.chi2 / n,
            c.bic_gain,
            cv,
            if c.significant { "yes" } else { "no" }
        );
    }
    match d.best() {
        Some(c) => {
            println!("verdict: {} on {}", c.effect, c.block);
            println!("  {}", c.evidence);
            println!(
                "  next: servoscope apply MODEL --effect {} --block {} --data ... -o MODEL_{}.ron",
                c.effect, c.block, c.effect
            );
        }
        None => println!("verdict: none ({})", d.summary),
    }
    print_unexplained(d);
}

/// The channels the final model still misses clearly, and where.
fn print_unexplained(d: &Diagnosis) {
    if d.unexplained.is_empty() {
        return;
    }
    let by = match d.best() {
        Some(c) => format!("with {} on {}", c.effect, c.block),
        None => "calibrated".to_string(),
    };
    println!("still unexplained ({by}; no effect of the catalog repairs it):");
    for u in &d.unexplained {
        println!("  - {}", u.words());
    }
}

pub fn apply(a: &ApplyArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    guard_output(&a.model, &a.out)?;
    let exps = experiments(&a.data)?;
    require_data(&exps, "apply")?;
    let status = Status::new("applying");
    let applied = apply_effect(
        &model,
        &registry(),
        &a.effect,
        a.block.as_deref(),
        &exps,
        &settings(&model, &a.sim),
        &overrides(&a.sim),
        &ApplyOptions {
            hold: a.hold.clone(),
            ..ApplyOptions::default()
        },
        &|m: &str| status.line(m),
    )?;
    status.finish();
    warn_undriven(&applied.undriven);
    let fit = &applied.fit;
    for (i, p) in fit.params.iter().enumerate() {
        println!(
            "    {:<16} {:.5e} +- {:.2e}",
            p.name, fit.values[i], fit.std[i]
        );
    }
    println!(
        "error {:.4} % -> {:.4} % with {} on {}",
        100.0 * applied.error_before,
        100.0 * applied.error_after,
        a.effect.id,
        applied.block
    );
    servoscope_engine::load::save_diagram(&applied.diagram, &a.out)?;
    println!("wrote {}", a.out.display());
    Ok(())
}
