//! `servoscope fit MODEL --data ... [--params beta,Cd] -o FITTED.ron`.

use super::common::{
    experiments_for, guard_output, load_model, overrides, progress_bar, registry, require_data,
    settings, write_json,
};
use super::compare::print_comparison;
use crate::args::FitArgs;
use servoscope_analysis::calibrate::{calibrate, CalibrateOptions};
use servoscope_engine::Result;

pub fn fit(a: &FitArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    if let Some(out) = &a.out {
        guard_output(&a.model, out)?;
    }
    let exps = experiments_for(&model, &a.data)?;
    require_data(&exps, "fit")?;
    let bar = progress_bar("fitting");
    let progress = |it: usize, chi2: f64| {
        if let Some(b) = &bar {
            b.set_message(format!("fitting: iteration {it}, chi2 {chi2:.4e}"));
            b.tick();
        }
    };
    let options = CalibrateOptions {
        params: a.params.clone(),
        ..CalibrateOptions::default()
    };
    let cal = calibrate(
        &model,
        &registry(),
        &exps,
        &settings(&model, &a.sim),
        &overrides(&a.sim),
        &options,
        &progress,
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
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
    if let Some(out) = &a.out {
        servoscope_engine::load::save_diagram(&cal.diagram, out)?;
        println!("wrote {}", out.display());
    }
    if let Some(p) = &a.json {
        write_json(p, result)?;
    }
    Ok(())
}
