//! Diagnosis on data the engine generates from a truth model whose form differs from
//! every candidate offered: the closest candidate must rank first and be significant.

mod common;

use servoscope_analysis::synth::{reference_inputs, synthesize, REFERENCE_NOISE};
use servoscope_analysis::{diagnose, DiagnoseOptions};
use servoscope_blocks::effects::effect;
use servoscope_engine::diagram::set_parameters_si;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;

fn rank_with_truth(
    truth_effect: &str,
    block: &str,
    values: &[(&str, f64)],
    offered: &[&str],
) -> Vec<String> {
    let model = common::ddv();
    let reg = servoscope_blocks::registry();
    let e = effect(truth_effect).unwrap();
    let mut d = e.apply(&model.diagram, block).unwrap();
    set_parameters_si(
        &mut d,
        &values.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
    );
    let truth = Model::from_diagram(d);
    let sim = model.diagram.simulation.clone();
    let exps: Vec<_> = ["step_small", "sine_low", "sweep_small"]
        .iter()
        .enumerate()
        .map(|(k, n)| {
            synthesize(
                &truth,
                &reg,
                &Scope::new(),
                &reference_inputs(n).unwrap(),
                &REFERENCE_NOISE,
                77 + k as u64,
                &sim,
            )
            .unwrap()
        })
        .collect();
    let catalog: Vec<_> = offered.iter().map(|id| effect(id).unwrap()).collect();
    let opts = DiagnoseOptions {
        refine: 1,
        cross_validate: 1,
        ..DiagnoseOptions::default()
    };
    let dg = diagnose(&model, &reg, &catalog, &exps, &sim, &opts, &|_| {}).unwrap();
    assert!(
        dg.candidates[0].significant,
        "{truth_effect}: the leading candidate is significant: {:?}",
        dg.candidates[0]
    );
    dg.candidates.iter().map(|c| c.effect.clone()).collect()
}

#[test]
fn lugre_truth_is_found_by_the_stribeck_candidate() {
    let truth = [
        ("piston_sigma0", 2e6),
        ("piston_Fc", 150.0),
        ("piston_Fs", 260.0),
        ("piston_vs", 0.004),
    ];
    let ranking = rank_with_truth(
        "lugre_friction",
        "piston",
        &truth,
        &["piston_leakage", "sensor_lag", "stribeck_friction"],
    );
    assert_eq!(ranking[0], "stribeck_friction", "{ranking:?}");
}

#[test]
fn delay_truth_is_found_by_the_lag_candidate() {
    let ranking = rank_with_truth(
        "control_delay",
        "controller",
        &[("controller_T_d", 0.004)],
        &["spool_overlap", "piston_leakage", "sensor_lag"],
    );
    assert_eq!(ranking[0], "sensor_lag", "{ranking:?}");
}
