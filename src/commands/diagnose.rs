//! `servoscope diagnose` (which effect is missing), `apply` (add it and fit it) and
//! `effects` (the catalog).

use super::common::{
    experiments, experiments_for, guard_output, load_model, overrides, registry, require_data,
    settings, warn_undriven, write_json, Status,
};
use crate::args::{ApplyArgs, DiagnoseArgs};
use servoscope_analysis::experiment::data_key;
use servoscope_analysis::regions::RegionPolicy;
use servoscope_analysis::report::diagnosis_report;
use servoscope_analysis::{apply_effect, ApplyOptions};
use servoscope_analysis::{diagnose as run_diagnose, DiagnoseOptions, Diagnosis};
use servoscope_blocks::effects::catalog;
use servoscope_engine::Result;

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
    let model = load_model(&a.model)?.with_overrides(&overrides(&a.sim))?;
    let exps = experiments_for(&model, &a.data)?;
    require_data(&exps, "diagnose")?;
    let sim = settings(&model, &a.sim);
    let opts = DiagnoseOptions {
        only: a.only.iter().map(|e| e.id.to_string()).collect(),
        ..DiagnoseOptions::default()
    };
    let status = Status::new("diagnosing");
    let d = run_diagnose(
        &model,
        &registry(),
        &catalog(),
        &exps,
        &sim,
        &opts,
        &|m: &str| status.line(m),
    )?;
    status.finish();
    print_diagnosis(&d);
    let history = model.diagram.ladder(&data_key(&exps));
    if !history.is_empty() {
        let steps: Vec<String> = history
            .iter()
            .map(|(label, e)| format!("{label} {e:.4} %"))
            .collect();
        println!("history on these experiments: {}", steps.join(" -> "));
    }
    if let Some(p) = &a.json {
        write_json(p, &diagnosis_json(&d))?;
    }
    if let Some(dir) = &a.report {
        let report = diagnosis_report(
            &format!("Diagnosis of {}", a.model.display()),
            &d,
            &exps,
            &model.diagram.inport_names(),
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
        None => {
            println!("verdict: none (no candidate is significant: calibration explains the data)")
        }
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
        &ApplyOptions::default(),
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
