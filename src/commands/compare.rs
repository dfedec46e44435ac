//! `servoscope compare MODEL --data A.csv [B.csv ...]`: how far the model is from the data.

use super::common::{
    experiments, load_model, overrides, registry, require_data, settings, write_json,
};
use crate::args::CompareArgs;
use servoscope_engine::analysis::{compare as compare_all, Comparison};
use servoscope_engine::Result;

pub fn compare(a: &CompareArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let exps = experiments(&a.data)?;
    require_data(&exps, "compare")?;
    let sets = overrides(&a.sim.set)?;
    let cmp = compare_all(&model, &registry(), &sets, &exps, &settings(&model, &a.sim))?;
    print_comparison(&cmp);
    let inports: Vec<String> = model.diagram.inports.iter().map(|i| i.name.clone()).collect();
    let regions = super::report::regions(&cmp, &exps, &inports);
    super::report::print_regions(&regions);
    if let Some(p) = &a.json {
        write_json(p, &cmp)?;
    }
    if let Some(dir) = &a.report {
        super::report::comparison_report(dir, &format!("{}: model against measurements", a.model.display()), &cmp, regions)?;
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
