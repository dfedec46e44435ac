//! `servoscope run MODEL [--data EXP.csv] ...`: simulate and write the outports.

use super::common::{experiments_for, load_model, overrides, progress_bar, registry, settings};
use crate::args::RunArgs;
use servoscope_analysis::experiment::run_model;
use servoscope_analysis::io::csv::write_table;
use servoscope_engine::{Error, Result, Trace};

pub fn run(a: &RunArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let exps = experiments_for(&model, &a.data)?;
    if exps.len() > 1 {
        return Err(Error::Usage(
            "run takes one data file; use compare for several".into(),
        ));
    }
    for w in model.compile(&registry(), &overrides(&a.sim))?.warnings() {
        eprintln!("servoscope: warning: {w}");
    }
    let sim = settings(&model, &a.sim);
    let bar = progress_bar("simulating");
    let mut progress = |f: f64| {
        if let Some(b) = &bar {
            b.set_position((f * 1000.0) as u64);
        }
        true
    };
    let trace = run_model(
        &model,
        &registry(),
        &overrides(&a.sim),
        exps.first(),
        &sim,
        a.sim.output_dt,
        a.t_end,
        &a.probe,
        &mut progress,
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if std::env::var_os("SERVOSCOPE_STATS").is_some() {
        let st = trace.stats;
        eprintln!(
            "steps {} rhs {} events {}",
            st.steps, st.rhs_evals, st.events
        );
    }
    write_trace(&trace, a.out.as_deref())
}

/// Writes a trace as CSV to a file (atomically) or to stdout.
pub fn write_trace(trace: &Trace, out: Option<&std::path::Path>) -> Result<()> {
    let names: Vec<&str> = trace.names.iter().map(|s| s.as_str()).collect();
    let cols: Vec<&[f64]> = trace.values.iter().map(|v| v.as_slice()).collect();
    match out {
        Some(p) => write_table(p, &names, &trace.time, &cols),
        None => {
            use std::io::Write;
            let mut s = std::io::stdout().lock();
            let _ = writeln!(s, "t,{}", names.join(","));
            for (i, t) in trace.time.iter().enumerate() {
                let row: Vec<String> = cols.iter().map(|c| format!("{:.9e}", c[i])).collect();
                let _ = writeln!(s, "{t},{}", row.join(","));
            }
            Ok(())
        }
    }
}
