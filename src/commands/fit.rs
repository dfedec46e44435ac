//! `servoscope fit MODEL --data ... [--params beta,Cd] -o FITTED.ron`.

use super::common::{
    experiments, load_model, overrides, registry, require_data, settings, write_json, write_model,
};
use super::compare::print_comparison;
use crate::args::FitArgs;
use servoscope_analysis::experiment::data_key;
use servoscope_analysis::fit::{fit_global, noise_map, Misfit, Objective};
use servoscope_analysis::{uncertain_params, FitOptions};
use servoscope_engine::{Error, Result};

pub fn fit(a: &FitArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    if let Some(out) = &a.out {
        super::common::guard_output(&a.model, out)?;
    }
    let exps = experiments(&a.data)?;
    require_data(&exps, "fit")?;
    let names = (!a.params.is_empty()).then_some(a.params.as_slice());
    let params = uncertain_params(&model, names)?;
    if params.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no parameter has bounds; nothing to fit",
            a.model.display()
        )));
    }
    let base = overrides(&a.sim.set)?;
    let sim = settings(&model, &a.sim);
    let reg = registry();
    let scope = model.parameters(&base)?;
    let start: Vec<f64> = params.iter().map(|p| scope[&p.name]).collect();
    let channels = model.diagram.outport_names();
    let obj = Objective {
        model: &model,
        registry: &reg,
        base,
        exps: &exps,
        sim: &sim,
        noise: noise_map(&exps, &channels),
        misfit: Misfit::Time,
    };
    let before = obj.comparison(&params, &start)?;
    let bar = super::common::progress_bar("fitting");
    let progress = |it: usize, chi2: f64| {
        if let Some(b) = &bar {
            b.set_message(format!("fitting: iteration {it}, chi2 {chi2:.4e}"));
            b.tick();
        }
    };
    let result = fit_global(
        &obj,
        &params,
        &start,
        &FitOptions {
            phase_free: true,
            ..Default::default()
        },
        &progress,
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    println!(
        "{:<10} {:>14} {:>14} {:>12} {:>10}",
        "parameter", "initial", "fitted", "1-sigma", "change %"
    );
    for (i, p) in params.iter().enumerate() {
        println!(
            "{:<10} {:>14.6e} {:>14.6e} {:>12.3e} {:>10.3}",
            p.name,
            result.initial[i],
            result.values[i],
            result.std[i],
            100.0 * (result.values[i] / result.initial[i] - 1.0)
        );
    }
    let strong: Vec<String> = (0..params.len())
        .flat_map(|i| (i + 1..params.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| result.correlation[i][j].abs() > 0.9)
        .map(|(i, j)| {
            format!(
                "{}~{} ({:.2})",
                params[i].name, params[j].name, result.correlation[i][j]
            )
        })
        .collect();
    if !strong.is_empty() {
        println!(
            "strongly correlated (poorly identifiable apart): {}",
            strong.join(", ")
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
    print_comparison(&before);
    if let Some(after) = &result.after {
        println!("after:");
        print_comparison(after);
    }
    if let Some(out) = &a.out {
        let mut model = model.clone();
        if let Some(after) = &result.after {
            model.diagram.record_version(
                &data_key(&exps),
                ("baseline", 100.0 * before.error),
                ("calibrated", 100.0 * after.error),
            );
        }
        write_model(&model, &a.model, out, &result.scope())?;
        println!("wrote {}", out.display());
    }
    if let Some(p) = &a.json {
        write_json(p, &result)?;
    }
    Ok(())
}
