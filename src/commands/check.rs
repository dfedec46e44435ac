//! `servoscope check MODEL`: validate and summarise.

use super::common::{load_model, registry};
use servoscope_engine::expr::Scope;
use servoscope_engine::{Result, SampleTime};
use std::path::Path;

pub fn check(path: &Path) -> Result<()> {
    let model = load_model(path)?;
    let compiled = model.compile(&registry(), &Scope::new())?;
    let d = &model.diagram;
    println!("{}: ok", path.display());
    println!(
        "  model       {}",
        if d.name.is_empty() {
            "(unnamed)"
        } else {
            &d.name
        }
    );
    println!(
        "  blocks      {} (after flattening subsystems)",
        compiled.blocks().len()
    );
    println!("  states      {}", compiled.n_states());
    let ins: Vec<String> = compiled
        .inputs()
        .iter()
        .map(|i| format!("{} [{}]", i.name, i.quantity.si_unit()))
        .collect();
    let outs: Vec<String> = compiled
        .outputs()
        .iter()
        .map(|o| format!("{} [{}]", o.name, o.quantity.si_unit()))
        .collect();
    println!(
        "  inports     {}",
        if ins.is_empty() {
            "-".into()
        } else {
            ins.join(", ")
        }
    );
    println!(
        "  outports    {}",
        if outs.is_empty() {
            "-".into()
        } else {
            outs.join(", ")
        }
    );
    let loops = compiled.loop_descriptions();
    println!("  loops       {}", loops.len());
    for l in &loops {
        println!("    {l}");
    }
    let rates: Vec<String> = compiled
        .sample_periods()
        .iter()
        .map(|p| format!("{:.6} s ({:.1} Hz)", p, 1.0 / p))
        .collect();
    println!(
        "  rates       {}",
        if rates.is_empty() {
            "continuous".into()
        } else {
            rates.join(", ")
        }
    );
    println!(
        "  events      {} zero-crossing function(s)",
        compiled.n_crossings()
    );
    let uncertain: Vec<&str> = d
        .parameters
        .iter()
        .filter(|(_, p)| p.bounds.is_some())
        .map(|(k, _)| k.as_str())
        .collect();
    println!(
        "  uncertain   {}",
        if uncertain.is_empty() {
            "-".into()
        } else {
            uncertain.join(", ")
        }
    );
    let every = compiled
        .blocks()
        .iter()
        .filter(|b| b.sample_time == SampleTime::EveryStep)
        .count();
    if every > 0 {
        println!("  history     {every} block(s) keep a history (delays)");
    }
    println!("  solver      {}", d.simulation.solver);
    Ok(())
}
