//! `servoscope fit MODEL --data ... [--params beta,Cd] [--starts K] -o FITTED.ron`, and
//! its plan, shards and merge.

use super::common::{
    guard_output, open_inputs, plan_inputs, progress_bar, registry, require_data, this_shard,
    write_json,
};
use super::compare::print_comparison;
use crate::args::{FitAction, FitArgs, FitOutputs, NewFitArgs};
use servoscope_analysis::calibrate::{
    calibrate, CalibrateOptions, Calibration, CalibrationPlan, Calibrator, StartsPart,
};
use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::inputs::Inputs;
use servoscope_analysis::io::Real;
use servoscope_analysis::regions::{comparison_regions, RegionPolicy};
use servoscope_analysis::report::comparison_report;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::expr::Scope;
use servoscope_engine::{Error, Model, Registry, Result};
use std::path::{Path, PathBuf};

pub fn fit(a: &FitArgs) -> Result<()> {
    match &a.action {
        Some(FitAction::Run { plan, shard, out }) => {
            guard_output(plan, out)?;
            let plan = CalibrationPlan::load(plan)?;
            let job = Job::open(&plan.inputs, options(&plan))?;
            let starts = this_shard(shard)?.runs(plan.starts);
            let n = starts.len();
            let c = job.calibrator()?;
            let fits = c
                .fit_starts(starts, &|_, _| {})
                .into_iter()
                .map(|(k, f)| (k, f.map(|f| Real(f.chi2_after))))
                .collect();
            StartsPart {
                starts: plan.starts,
                seed: plan.seed,
                fits,
            }
            .save(out)?;
            eprintln!("{}: {n} starts fitted", out.display());
            Ok(())
        }
        Some(FitAction::Merge { plan, parts, out }) => merge_parts(plan, parts, out),
        None => fit_model(&a.new),
    }
}

fn fit_model(a: &NewFitArgs) -> Result<()> {
    let path = a.model.as_deref().ok_or_else(|| {
        Error::Usage("fit needs a model: servoscope fit MODEL --data FILE.csv".into())
    })?;
    for out in [&a.out.out, &a.plan].into_iter().flatten() {
        guard_output(path, out)?;
    }
    let plan = CalibrationPlan {
        inputs: plan_inputs(path, &a.data, &a.sim, None)?,
        params: a.params.clone(),
        starts: a.starts as usize,
        seed: a.seed,
    };
    let job = Job::open(&plan.inputs, options(&plan))?;
    if let Some(p) = &a.plan {
        // Refuses a model with nothing to fit before anything is written.
        job.calibrator()?;
        plan.save(p)?;
        println!("{}: {} starts to fit", p.display(), plan.starts);
        return Ok(());
    }
    let bar = progress_bar("fitting");
    let progress = |it: usize, chi2: f64| {
        if let Some(b) = &bar {
            b.set_message(format!("fitting: iteration {it}, chi2 {chi2:.4e}"));
            b.tick();
        }
    };
    let cal = calibrate(
        &job.model,
        &job.registry,
        &job.exps,
        &job.sim,
        &job.overrides,
        &job.options,
        &progress,
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    present(&cal, &job, path, &a.out)
}

/// Gathers the parts of a plan and finishes the fit from the best start.
fn merge_parts(plan_path: &Path, parts: &[PathBuf], out: &FitOutputs) -> Result<()> {
    for written in [&out.out, &out.json].into_iter().flatten() {
        for input in parts.iter().map(|p| p.as_path()).chain([plan_path]) {
            guard_output(input, written)?;
        }
    }
    let plan = CalibrationPlan::load(plan_path)?;
    let parts = parts
        .iter()
        .map(|p| Ok((p.display().to_string(), StartsPart::load(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let best = plan.best(parts)?;
    let job = Job::open(&plan.inputs, options(&plan))?;
    if let Some(out) = &out.out {
        guard_output(&plan.inputs.model, out)?;
    }
    let c = job.calibrator()?;
    // With no start fitted, the model's own start reports why.
    let start = best.unwrap_or(0);
    let fit = c.fit_start(start, &|_, _| {})?;
    present(&c.finish(start, fit)?, &job, &plan.inputs.model, out)
}

fn options(plan: &CalibrationPlan) -> CalibrateOptions {
    CalibrateOptions {
        params: plan.params.clone(),
        starts: plan.starts,
        seed: plan.seed,
        ..CalibrateOptions::default()
    }
}

/// What a calibration reads.
struct Job {
    model: Model,
    exps: Vec<Experiment>,
    sim: Simulation,
    registry: Registry,
    overrides: Scope,
    options: CalibrateOptions,
}

impl Job {
    fn open(inputs: &Inputs, options: CalibrateOptions) -> Result<Job> {
        let (model, exps, sim) = open_inputs(inputs)?;
        require_data(&exps, "fit")?;
        Ok(Job {
            model,
            exps,
            sim,
            registry: registry(),
            overrides: inputs.overrides(),
            options,
        })
    }

    fn calibrator(&self) -> Result<Calibrator<'_>> {
        Calibrator::new(
            &self.model,
            &self.registry,
            &self.exps,
            &self.sim,
            &self.overrides,
            &self.options,
        )
    }
}

/// Prints a calibration and writes the fitted model, its JSON and its report.
fn present(cal: &Calibration, job: &Job, model_path: &Path, out: &FitOutputs) -> Result<()> {
    let result = &cal.fit;
    println!(
        "{:<10} {:>14} {:>14} {:>12} {:>10}",
        "parameter", "initial", "fitted", "1-sigma", "change %"
    );
    for (i, p) in result.params.iter().enumerate() {
        println!(
            "{:<10} {:>14.6e} {:>14.6e} {:>12.3e} {:>10.3}",
            p.name,
            result.initial[i],
            result.values[i],
            result.std[i],
            100.0 * (result.values[i] / result.initial[i] - 1.0)
        );
    }
    let strong: Vec<String> = cal
        .correlated()
        .iter()
        .map(|(p, q, r)| format!("{p}~{q} ({r:.2})"))
        .collect();
    if !strong.is_empty() {
        println!(
            "strongly correlated (poorly identifiable apart): {}",
            strong.join(", ")
        );
    }
    if job.options.starts > 1 {
        println!(
            "best of {} starts: {}",
            job.options.starts,
            match cal.start {
                0 => "the model's values".to_string(),
                k => format!("start {k}, drawn over the bounds"),
            }
        );
    }
    println!(
        "chi2/N {:.3} -> {:.3} in {} iterations, {} simulations",
        result.chi2_before / result.n_residuals as f64,
        result.chi2_after / result.n_residuals as f64,
        result.iterations,
        result.simulations
    );
    println!("before:");
    print_comparison(&cal.before);
    if let Some(after) = &result.after {
        println!("after:");
        print_comparison(after);
    }
    if let Some(p) = &out.out {
        servoscope_engine::load::save_diagram(&cal.diagram, p)?;
        println!("wrote {}", p.display());
    }
    if let Some(p) = &out.json {
        write_json(p, result)?;
    }
    if let Some(dir) = &out.report {
        let after = result.after.as_ref().ok_or_else(|| {
            Error::Usage(format!(
                "{}: no report: the fitted model did not simulate on the data",
                dir.display()
            ))
        })?;
        let inports = job.model.diagram.inport_names();
        let regions = comparison_regions(after, &job.exps, &inports, &RegionPolicy::default());
        let report = comparison_report(
            &format!(
                "{}: fitted model against measurements",
                model_path.display()
            ),
            after,
            regions,
            Vec::new(),
        );
        super::report::write(dir, &report)?;
    }
    Ok(())
}
