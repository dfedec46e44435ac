//! `servoscope diagnose` (which effect is missing), `apply` (add it and fit it) and
//! `effects` (the catalog).

use super::common::{experiments, load_model, registry, require_data, settings, write_json};
use crate::args::{ApplyArgs, DiagnoseArgs};
use servoscope_analysis::diagnose::with_values;
use servoscope_analysis::experiment::data_key;
use servoscope_analysis::fit::{fit_model, noise_map, Objective};
use servoscope_analysis::{diagnose as run_diagnose, DiagnoseOptions, Diagnosis, FitOptions};
use servoscope_blocks::effects::{catalog, effect};
use servoscope_engine::Model;
use servoscope_engine::{Error, Result};
use std::sync::Mutex;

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
    let model = load_model(&a.model)?;
    let exps = experiments(&a.data)?;
    require_data(&exps, "diagnose")?;
    let sim = settings(&model, &a.sim);
    let opts = DiagnoseOptions {
        only: a.only.clone(),
        ..DiagnoseOptions::default()
    };
    let bar = super::common::progress_bar("diagnosing");
    let bar_lock = Mutex::new(bar);
    let started = std::time::Instant::now();
    let progress = |msg: &str| {
        if let Ok(b) = bar_lock.lock() {
            match b.as_ref() {
                Some(b) => b.set_message(msg.trim().to_string()),
                None => eprintln!("[{:6.1} s] {msg}", started.elapsed().as_secs_f64()),
            }
        }
    };
    let d = run_diagnose(
        &model,
        &registry(),
        &catalog(),
        &exps,
        &sim,
        &opts,
        &progress,
    )?;
    if let Ok(Some(b)) = bar_lock.lock().map(|b| b.clone()) {
        b.finish_and_clear();
    }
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
        let inports = model.diagram.inport_names();
        let regions = d
            .calibrated
            .comparison
            .as_ref()
            .map(|c| super::report::regions(c, &exps, &inports))
            .unwrap_or_default();
        let improved = d.best().and_then(|c| c.comparison.as_ref());
        super::report::diagnosis_report(
            dir,
            &format!("Diagnosis of {}", a.model.display()),
            &d,
            improved,
            regions,
            &history,
        )?;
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
        "calibrated": {
            "error": d.calibrated.error, "chi2": d.calibrated.chi2,
            "params": params(&d.calibrated.params), "uncertainty": sigma(&d.calibrated.params),
            "valleys": d.calibrated.valleys,
        },
        "noise_floor": d.floor,
        "noise": d.noise,
        "candidates": d.candidates.iter().map(|c| serde_json::json!({
            "effect": c.effect, "block": c.block, "error": c.error, "chi2": c.chi2,
            "params": params(&c.params), "uncertainty": sigma(&c.params),
            "bic_gain": c.bic_gain, "cv_gain": c.cv_gain, "tests": c.tests,
            "significant": c.significant, "evidence": c.evidence,
        })).collect::<Vec<_>>(),
        "verdict": d.verdict,
        "summary": d.summary,
        "confidence": d.confidence,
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
        "calibrated   error {:.4} %  chi2/N {:.3}  (noise floor up to {:.3})",
        100.0 * d.calibrated.error,
        d.calibrated.chi2 / n,
        d.floor.limit
    );
    for (k, (v, s)) in &d.calibrated.params {
        println!("    {k:<10} {v:.5e} +- {s:.2e}");
    }
    for v in &d.calibrated.valleys {
        println!("    {v}");
    }
    if !d.candidates.is_empty() {
        println!(
            "{:<4} {:<22} {:<12} {:>9} {:>9} {:>12} {:>12} significant",
            "rank", "effect", "block", "error %", "chi2/N", "BIC gain", "CV gain"
        );
    }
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
            println!("  {}", d.summary);
            println!("  {}", c.evidence);
            println!(
                "  next: servoscope apply MODEL --effect {} --block {} --data ... -o MODEL_{}.ron",
                c.effect, c.block, c.effect
            );
        }
        None => println!("verdict: none: {}", d.summary),
    }
}

pub fn apply(a: &ApplyArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    super::common::guard_output(&a.model, &a.out)?;
    let e = effect(&a.effect).ok_or_else(|| {
        let ids: Vec<&str> = catalog().iter().map(|e| e.id).collect();
        Error::Usage(format!(
            "unknown effect '{}'{} (effects: {})",
            a.effect,
            servoscope_engine::suggest::did_you_mean(&a.effect, ids.iter().copied()),
            ids.join(", ")
        ))
    })?;
    let targets = e.targets(&model.diagram);
    let block = match (&a.block, targets.as_slice()) {
        (Some(b), _) => b.clone(),
        (None, [one]) => one.clone(),
        (None, []) => {
            return Err(Error::Usage(format!(
                "effect '{}' attaches to {}; the model has no such block",
                e.id,
                e.attaches_to.join(", ")
            )))
        }
        (None, many) => {
            return Err(Error::Usage(format!(
                "effect '{}' could go on {}; choose one with --block",
                e.id,
                many.join(", ")
            )))
        }
    };
    let d = e.apply(&model.diagram, &block).map_err(Error::Usage)?;
    let exps = experiments(&a.data)?;
    require_data(&exps, "apply")?;
    let sim = settings(&model, &a.sim);
    let reg = registry();
    let channels = model.diagram.outport_names();
    let noise = noise_map(&exps, &channels);
    let before = servoscope_analysis::compare(&model, &reg, &Default::default(), &exps, &sim)?;
    let new_model = Model {
        diagram: d,
        source: model.source.clone(),
    };
    let starts = e.start_scopes(&block);
    let obj = Objective::new(&new_model, &reg, &exps, &sim, noise);
    let fit_opts = FitOptions {
        phase_free: true,
        ..Default::default()
    };
    let (res, params) = fit_model(&obj, &fit_opts, &starts, None)?;
    for (i, p) in params.iter().enumerate() {
        println!(
            "    {:<16} {:.5e} +- {:.2e}",
            p.name, res.values[i], res.std[i]
        );
    }
    let after = res.after.as_ref().map(|c| c.error).unwrap_or(f64::NAN);
    println!(
        "error {:.4} % -> {:.4} % with {} on {block}",
        100.0 * before.error,
        100.0 * after,
        e.id
    );
    let mut fitted = with_values(&new_model.diagram, &res);
    fitted.record_version(
        &data_key(&exps),
        ("baseline", 100.0 * before.error),
        (&format!("+{} on {block}", e.id), 100.0 * after),
    );
    super::common::write_model(
        &Model {
            diagram: fitted,
            source: model.source.clone(),
        },
        &a.model,
        &a.out,
        &Default::default(),
    )?;
    println!("wrote {}", a.out.display());
    Ok(())
}
