//! `servoscope demo`: the whole promise on a built-in example. The reference actuator
//! model meets measurements of a rig that has a hidden effect; the comparison shows the
//! failure, the diagnosis names the missing effect, it is added and fitted, and the
//! error falls. Everything is written to one folder with a report.

use super::common::{registry, write_json};
use super::compare::print_comparison;
use super::diagnose::{diagnosis_json, print_diagnosis};
use servoscope_analysis::apply::candidate_version;
use servoscope_analysis::experiment::data_key;
use servoscope_analysis::io::write_table;
use servoscope_analysis::regions::{comparison_regions, RegionPolicy};
use servoscope_analysis::report::diagnosis_report;
use servoscope_analysis::synth::{
    demo_truth, reference_measurements, DDV_MODEL, DEMO_HIDDEN_EFFECT, DEMO_HIDDEN_VALUES,
    REFERENCE_EXPERIMENTS,
};
use servoscope_analysis::{compare, diagnose, DiagnoseOptions};
use servoscope_blocks::effects::{catalog, effect};
use servoscope_engine::effect::version_label;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use servoscope_engine::{Error, Result};
use std::path::Path;

pub fn demo(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out.join("data"))
        .map_err(|e| Error::Load(format!("{}: cannot create: {e}", out.display())))?;
    let reg = registry();
    let model = Model::from_text(DDV_MODEL, "ddv_actuator.ron")?;
    let sim = model.diagram.simulation.clone();

    println!("1. The rig: the reference DDV actuator with a hidden effect the model lacks.");
    let hidden = effect(DEMO_HIDDEN_EFFECT)
        .ok_or_else(|| Error::Usage("catalog lacks the demo effect".into()))?;
    let truth = demo_truth(&model, &hidden)?;
    let exps = reference_measurements(&truth, &reg, &REFERENCE_EXPERIMENTS, &sim)?;
    for e in &exps {
        let names: Vec<&str> = e.table.columns.keys().map(|s| s.as_str()).collect();
        let cols: Vec<&[f64]> = e.table.columns.values().map(|v| v.as_slice()).collect();
        write_table(
            &out.join("data").join(&e.table.source),
            &names,
            &e.table.time,
            &cols,
        )?;
    }
    println!(
        "   measured six experiments -> {}",
        out.join("data").display()
    );

    println!("\n2. Compare the model with the measurements:");
    let before = compare(&model, &reg, &Scope::new(), &exps, &sim)?;
    print_comparison(&before);
    let inports = model.diagram.inport_names();
    let policy = RegionPolicy::default();
    super::report::print_regions(&comparison_regions(&before, &exps, &inports, &policy));

    println!("\n3. Diagnose: calibrate, then try every effect of the catalog:");
    let progress = |m: &str| eprintln!("   {m}");
    let d = diagnose(
        &model,
        &reg,
        &catalog(),
        &exps,
        &sim,
        &DiagnoseOptions::default(),
        &progress,
    )?;
    print_diagnosis(&d);
    write_json(&out.join("diagnosis.json"), &diagnosis_json(&d))?;

    println!("\n4. Add the named effect and watch the error fall:");
    let Some(best) = d.best() else {
        println!("   no significant effect found");
        return Ok(());
    };
    let improved = Model::from_diagram(candidate_version(&d, best, &data_key(&exps)));
    servoscope_engine::load::save_diagram(
        &improved.diagram,
        &out.join("ddv_actuator_improved.ron"),
    )?;
    let after = compare(&improved, &reg, &Scope::new(), &exps, &sim)?;
    println!("   error ladder (mean NRMSE over experiments and channels):");
    for (label, e) in [
        ("baseline", before.error),
        ("calibrated", d.calibrated.error),
        (&*version_label(&best.effect, &best.block), after.error),
    ] {
        println!("     {label:<30} {:8.4} %", 100.0 * e);
    }
    println!(
        "   hidden truth: {DEMO_HIDDEN_EFFECT} with {}",
        DEMO_HIDDEN_VALUES
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "   improved model -> {}",
        out.join("ddv_actuator_improved.ron").display()
    );
    let report = diagnosis_report(
        "Servoscope demo: finding the missing physics",
        &d,
        &exps,
        &inports,
        &[],
        &policy,
    );
    super::report::write(&out.join("report"), &report)
}
