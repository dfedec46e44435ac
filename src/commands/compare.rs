//! `servoscope compare MODEL --data A.csv [B.csv ...]`: how far the model is from the data.

use super::common::{
    experiments, load_model, overrides, registry, require_data, settings, write_json,
};
use crate::args::CompareArgs;
use servoscope_analysis::{compare as compare_all, Comparison};
use servoscope_engine::Result;

pub fn compare(a: &CompareArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let exps = experiments(&a.data)?;
    require_data(&exps, "compare")?;
    let sets = overrides(&a.sim.set)?;
    let cmp = compare_all(&model, &registry(), &sets, &exps, &settings(&model, &a.sim))?;
    print_comparison(&cmp);
    let inports = model.diagram.inport_names();
    print_residual_tests(&cmp, &exps, &inports);
    let regions = super::report::regions(&cmp, &exps, &inports);
    super::report::print_regions(&regions);
    if let Some(p) = &a.json {
        write_json(p, &cmp)?;
    }
    if let Some(dir) = &a.report {
        super::report::comparison_report(
            dir,
            &format!("{}: model against measurements", a.model.display()),
            &cmp,
            regions,
            super::report::bode_plots(&cmp, &exps, &inports),
        )?;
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
fn print_residual_tests(
    cmp: &Comparison,
    exps: &[servoscope_analysis::experiment::Experiment],
    inports: &[String],
) {
    use servoscope_analysis::whiteness::{independence, whiteness};
    println!("residual tests (99 %): whiteness (Ljung-Box, 25 lags); independence of the first driven input");
    for e in &cmp.experiments {
        let input = exps.iter().find(|x| x.name == e.name).and_then(|x| {
            inports.iter().find_map(|n| {
                x.table
                    .column(n)
                    .filter(|c| c.iter().any(|v| *v != c[0]))
                    .map(|c| (n, c.to_vec()))
            })
        });
        for (c, ch) in e.channels.iter().enumerate() {
            let r = e.residual(c);
            let w = whiteness(&r, 25)
                .map(|w| {
                    if w.white {
                        "white".to_string()
                    } else {
                        format!("coloured (Q {:.0})", w.q)
                    }
                })
                .unwrap_or_else(|| "-".into());
            let i = input
                .as_ref()
                .and_then(|(n, u)| {
                    independence(u, &r, 25).map(|t| {
                        if t.independent {
                            format!("independent of {n}")
                        } else {
                            format!(
                                "correlated with {n} (peak {:.2} at lag {})",
                                t.peak.0, t.peak.1
                            )
                        }
                    })
                })
                .unwrap_or_else(|| "-".into());
            println!("  {:<16} {:<6} {w}; {i}", e.name, ch.channel);
        }
    }
}
