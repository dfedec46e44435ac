//! `servoscope audit MODEL --suite S.ron`: what in the data does not fit the model's
//! sensors and geometry, before any tuning.

use super::common::{
    experiments_for, load_model, overrides, registry, require_data, settings, write_json,
};
use crate::args::AuditArgs;
use servoscope_analysis::audit::{audit as audit_all, Audit, Check};
use servoscope_engine::Result;

pub fn audit(a: &AuditArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let exps = experiments_for(&model, &a.data)?;
    require_data(&exps, "audit")?;
    let found = audit_all(
        &model,
        &registry(),
        &overrides(&a.sim),
        &exps,
        &settings(&model, &a.sim),
    )?;
    print_audit(&found);
    if let Some(p) = &a.json {
        write_json(p, &found)?;
    }
    Ok(())
}

/// The findings, check by check; the inconsistent ones marked.
fn print_audit(found: &Audit) {
    for check in [Check::TimeBase, Check::Quantisation, Check::FlowBalance] {
        let of: Vec<_> = found.findings.iter().filter(|f| f.check == check).collect();
        println!("{}:", check.title());
        for f in of {
            let mark = if f.consistent { "ok " } else { "!! " };
            println!("  {mark}{}: {}", f.subject, f.text);
        }
    }
    let n = found.inconsistent().count();
    if n == 0 {
        println!("the data are consistent with the model's sensors and geometry");
    } else {
        println!("{n} finding(s) where the data do not fit the model's sensors or geometry (!!)");
    }
}
