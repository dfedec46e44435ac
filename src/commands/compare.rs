//! `servoscope compare MODEL --data A.csv [B.csv ...]`: how far the model is from the data.

use super::common::{
    experiments_for, load_model, overrides, registry, require_data, settings, write_json,
};
use crate::args::CompareArgs;
use servoscope_analysis::freq::FrfSettings;
use servoscope_analysis::regions::{comparison_regions, RegionPolicy};
use servoscope_analysis::report::{bode_plots, comparison_report};
use servoscope_analysis::whiteness::{residual_tests, ResidualTests, RESIDUAL_LAGS};
use servoscope_analysis::{compare as compare_all, Comparison};
use servoscope_engine::Result;

pub fn compare(a: &CompareArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let exps = experiments_for(&model, &a.data)?;
    require_data(&exps, "compare")?;
    let sets = overrides(&a.sim);
    let cmp = compare_all(&model, &registry(), &sets, &exps, &settings(&model, &a.sim))?;
    print_comparison(&cmp);
    let inports = model.diagram.inport_names();
    print_residual_tests(&residual_tests(&cmp, &exps, &inports));
    let regions = comparison_regions(&cmp, &exps, &inports, &RegionPolicy::default());
    super::report::print_regions(&regions);
    if let Some(p) = &a.json {
        write_json(p, &cmp)?;
    }
    if let Some(dir) = &a.report {
        let frfs = bode_plots(&cmp, &exps, &inports, &FrfSettings::default());
        let report = comparison_report(
            &format!("{}: model against measurements", a.model.display()),
            &cmp,
            regions,
            frfs,
        );
        super::report::write(dir, &report)?;
    }
    Ok(())
}

/// The per-experiment, per-channel table.
pub fn print_comparison(cmp: &Comparison) {
    println!(
        "{:<16} {:<8} {:>10} {:>12} {:>8} {:>10}",
        "experiment", "channel", "NRMSE %", "max error", "corr", "chi2/N"
    );
    for e in &cmp.experiments {
        for c in &e.channels {
            println!(
                "{:<16} {:<8} {:>10.4} {:>12.4e} {:>8.4} {:>10.3}",
                e.name,
                c.channel,
                100.0 * c.nrmse,
                c.max_error,
                c.correlation,
                c.chi2 / c.n.max(1) as f64
            );
        }
    }
    println!(
        "overall error (mean NRMSE) {:.4} %   chi2/N {:.3}",
        100.0 * cmp.error,
        cmp.chi2 / cmp.n.max(1) as f64
    );
}

/// Residual whiteness and input cross-correlation per experiment and channel.
fn print_residual_tests(tests: &[ResidualTests]) {
    println!("residual tests (99 %): whiteness (Ljung-Box, {RESIDUAL_LAGS} lags); independence of the first driven input");
    for t in tests {
        let w = t
            .whiteness
            .as_ref()
            .map(|w| {
                if w.white {
                    "white".to_string()
                } else {
                    format!("coloured (Q {:.0})", w.q)
                }
            })
            .unwrap_or_else(|| "-".into());
        let i = t
            .independence
            .as_ref()
            .map(|(n, t)| {
                if t.independent {
                    format!("independent of {n}")
                } else {
                    format!(
                        "correlated with {n} (peak {:.2} at lag {})",
                        t.peak.0, t.peak.1
                    )
                }
            })
            .unwrap_or_else(|| "-".into());
        println!("  {:<16} {:<6} {w}; {i}", t.experiment, t.channel);
    }
}
