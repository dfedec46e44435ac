//! `servoscope check MODEL`: validate and summarise.

use super::common::{load_model, registry};
use servoscope_engine::expr::Scope;
use servoscope_engine::stability::{describe, Modes};
use servoscope_engine::{solver, Compiled, Error, Result, SampleTime};
use servoscope_fmu::archive::read_fmu;
use servoscope_fmu::import::{block_ports, Port};
use servoscope_fmu::FmiVersion;
use std::path::Path;

pub fn check(path: &Path) -> Result<()> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("fmu"))
    {
        return check_fmu(path);
    }
    let model = load_model(path)?;
    let mut compiled = model.compile(&registry(), &Scope::new())?;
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
    print_step_limits(&mut compiled)?;
    for w in compiled.warnings() {
        println!("  warning     {w}");
    }
    Ok(())
}

/// The fastest mode where a run starts, and the largest stable Euler and RK4 steps.
fn print_step_limits(compiled: &mut Compiled) -> Result<()> {
    let x0 = compiled.initial_state();
    let modes = Modes::at(compiled, 0.0, &x0)?;
    let Some(fastest) = modes.fastest() else {
        println!("  fastest     no decaying mode at the start");
        return Ok(());
    };
    println!("  fastest     {} at the start", describe(fastest));
    let steps: Vec<String> = ["euler", "rk4"]
        .into_iter()
        .filter_map(|name| {
            let poly = solver::explicit_tableau(name)?.stability_polynomial();
            let limit = modes.stable_step(&poly)?;
            Some(format!("{name} {:.3e} s", limit.h))
        })
        .collect();
    println!("  stable step {} (fixed-step solvers)", steps.join(", "));
    Ok(())
}

/// `servoscope check FILE.fmu`: the FMU's variables and whether it runs as an `fmu` block.
fn check_fmu(path: &Path) -> Result<()> {
    let fmu = read_fmu(path)?;
    let d = &fmu.description;
    let (inputs, outputs) =
        block_ports(d).map_err(|e| Error::Load(format!("{}: {e}", path.display())))?;
    println!("{}: ok", path.display());
    println!(
        "  FMU         FMI {} co-simulation, model '{}'{}",
        d.version.number(),
        d.model_name,
        if d.generation_tool.is_empty() {
            String::new()
        } else {
            format!(" ({})", d.generation_tool)
        }
    );
    println!("  token       {}", d.token);
    println!("  binary      {}", d.binary_path());
    let ports = |ps: &[Port]| -> String {
        if ps.is_empty() {
            return "-".into();
        }
        ps.iter()
            .map(|p| format!("{} [{}]", p.name, p.quantity.si_unit()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!("  inputs      {}", ports(&inputs));
    println!("  outputs     {}", ports(&outputs));
    let params: Vec<String> = d
        .with_causality("parameter")
        .map(|v| match (&v.unit, v.start) {
            (Some(u), Some(s)) => format!("{} = {s} {u}", v.name),
            (None, Some(s)) => format!("{} = {s}", v.name),
            _ => v.name.clone(),
        })
        .collect();
    println!(
        "  parameters  {}",
        if params.is_empty() {
            "-".into()
        } else {
            params.join(", ")
        }
    );
    match d.step_size {
        Some(h) => println!("  step        {h} s (default communication step)"),
        None => println!("  step        none declared: give the block a `step`"),
    }
    let block = if d.version == FmiVersion::V3 {
        "runs as an `fmu` block (kind: \"fmu\", params: {\"file\": ...})"
    } else {
        "FMI 2.0: checked, but only FMI 3.0 FMUs run as `fmu` blocks"
    };
    println!("  as a block  {block}");
    Ok(())
}
