//! Diagnosis on the pump-driven EHA (models/eha_pump.ron): records made with an effect
//! of the catalog the model lacks, at no load and full load. The effect must lead, be
//! significant and be sized; the model's own records must give "none".

mod common;

use common::pump;
use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::{diagnose, DiagnoseOptions, Diagnosis};
use servoscope_blocks::effects::effect;
use servoscope_engine::Model;
use std::f64::consts::PI;

/// The candidates offered: the pump-side effects.
const OFFERED: [&str; 6] = [
    "hose_compliance",
    "rod_diameter",
    "speed_sensor_scale",
    "pump_leakage",
    "valve_restriction",
    "motor_current_limit",
];

/// The loads of the records (N).
const LOADS: [f64; 2] = [0.0, 8000.0];

/// The model calibrated on what these records (x, omega, pa, pb) determine: the motor's
/// resistance, torque constant and friction torque show only in its current, unrecorded.
fn model() -> Model {
    let mut m = pump::model();
    for name in ["R_a", "K_m", "k_TP"] {
        m.diagram.parameters[name].bounds = None;
    }
    m
}

fn diagnosed(exps: &[Experiment]) -> Diagnosis {
    diagnosed_with(model(), exps)
}

fn diagnosed_with(m: Model, exps: &[Experiment]) -> Diagnosis {
    diagnosed_offering(m, exps, &OFFERED, 1)
}

/// Diagnosed with `offered`, refining the `refine` leading candidates (the CLI refines 4).
fn diagnosed_offering(m: Model, exps: &[Experiment], offered: &[&str], refine: usize) -> Diagnosis {
    let catalog: Vec<_> = offered.iter().map(|id| effect(id).unwrap()).collect();
    let opts = DiagnoseOptions {
        refine,
        cross_validate: 1,
        ..DiagnoseOptions::default()
    };
    let sim = m.diagram.simulation.clone();
    let reg = servoscope_blocks::registry();
    let d = diagnose(&m, &reg, &catalog, exps, &sim, &opts, &|_| {}).unwrap();
    eprintln!("verdict {}: {}", d.verdict, d.summary);
    for c in d.candidates.iter().take(4) {
        eprintln!(
            "  {} on {}: chi2 {:.4e}, gain {:.1}",
            c.effect, c.block, c.chi2, c.bic_gain
        );
    }
    d
}

/// Short records at no load and full load of the model with `id` on `block` at `value`.
fn with_effect(id: &str, block: &str, value: f64) -> Vec<Experiment> {
    let e = effect(id).unwrap();
    let truth = Model::from_diagram(e.apply(&model().diagram, block).unwrap());
    let name = &e.param_names(block)[0];
    pump::loaded(&truth, &pump::short_cycle(), &[(name, value)], &LOADS)
}

/// The verdict is `id`, significant, and its parameter `param` is within `tolerance`
/// of `truth`; returns the fitted value.
fn assert_found(d: &Diagnosis, id: &str, param: &str, truth: f64, tolerance: f64) -> f64 {
    let best = &d.candidates[0];
    assert_eq!(best.effect, id, "{}", d.summary);
    assert!(best.significant, "{}: {}", best.effect, best.evidence);
    assert_eq!(d.verdict, id, "{}", d.summary);
    let (value, sigma) = best.params[param];
    eprintln!("{param} = {value:.4e} +- {sigma:.2e}, truth {truth:.4e}");
    assert!(
        (value - truth).abs() < tolerance,
        "{param} = {value} +- {sigma}, truth {truth}: {}",
        d.summary
    );
    value
}

/// The rod diameter (m) of the model's 50 mm bore with `k_ab` times its annulus.
fn rod(k_ab: f64) -> f64 {
    let (a_a, a_b) = (0.001963495, 0.001649336);
    (4.0 * (a_a - k_ab * a_b) / PI).sqrt()
}

#[test]
fn a_thicker_rod_is_found_and_sized() {
    // A 26 mm rod where the model has 20 mm: the annulus is 0.869 of the model's.
    let a_b = 0.001649336;
    let k_ab = (PI / 4.0 * (0.05f64.powi(2) - 0.026f64.powi(2))) / a_b;
    let d = diagnosed(&with_effect("rod_diameter", "cylinder", k_ab));
    // Sized to a tenth of a millimetre of rod (a 0.4 % area).
    let found = assert_found(&d, "rod_diameter", "cylinder_k_ab", k_ab, 0.004);
    assert!((rod(found) - 0.026).abs() < 1e-4, "{} mm", 1e3 * rod(found));
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_speed_sensor_reading_high_is_found_where_the_displacement_is_known() {
    // The firmware's 16.65 against 14.65 rpm per count and ms, on a pump whose
    // displacement is known: otherwise only their product sets the flow.
    let k_s = 16.65 / 14.65;
    let exps = with_effect("speed_sensor_scale", "speed_sensor", k_s);
    let mut known = model();
    known.diagram.parameters["D_p"].bounds = None;
    let d = diagnosed_with(known, &exps);
    assert_found(
        &d,
        "speed_sensor_scale",
        "speed_sensor_k_s",
        k_s,
        0.005 * k_s,
    );
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_make_up_valve_narrower_than_drawn_is_found_on_its_own_line() {
    // V3 feeds line B from the accumulator while the rod extends: 0.2 mm^2 open, where
    // the model draws an ideal 100 mm^2 switch shared with V2.
    let k_a = 2e-3;
    let d = diagnosed(&with_effect("valve_restriction", "v3", k_a));
    assert_eq!(d.candidates[0].block, "v3", "{}", d.summary);
    // Within 5 % of the area (the orifice law carries it as k_A squared in the drop).
    assert_found(&d, "valve_restriction", "v3_k_A", k_a, 0.05 * k_a);
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_drive_current_limit_is_found_under_load() {
    // The model draws 43 A at 8000 N; a drive that allows 30 A slows the rod under load.
    let i_max = 30.0;
    let d = diagnosed(&with_effect("motor_current_limit", "motor", i_max));
    assert_found(
        &d,
        "motor_current_limit",
        "motor_i_max",
        i_max,
        0.05 * i_max,
    );
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_soft_hose_on_line_a_is_found_on_its_own_node() {
    // Line A's 39 mL softened to 0.17 GPa by a 0.2 GPa wall: the load pressure builds
    // some 30 ms later at full load.
    let beta_h = 2e8;
    let d = diagnosed(&with_effect("hose_compliance", "node_a", beta_h));
    assert_eq!(d.candidates[0].block, "node_a", "{}", d.summary);
    assert_found(&d, "hose_compliance", "node_a_beta_h", beta_h, 0.1 * beta_h);
}

/// Refined four times, as the CLI does. Screened on the calibration, the leakage came
/// third while x was compared rounded, and one refinement named a narrow V2 (margin
/// 1917); compared before rounding, it screens first.
#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_worn_pump_leaking_beyond_its_datasheet_is_found() {
    // The model takes the datasheet's leakage (eta_v 0.92 at 250 bar) as known; the worn
    // pump leaks four times as much, 5e-13 m^3/(s Pa): 0.75 L/min at 250 bar.
    let k_l = 5e-13;
    let exps = with_effect("pump_leakage", "pump", k_l);
    let mut datasheet = model();
    datasheet.diagram.parameters["K_L"].bounds = None;
    let d = diagnosed_offering(datasheet, &exps, &OFFERED, 4);
    assert_found(&d, "pump_leakage", "pump_K_L", k_l, 0.1 * k_l);
}

/// The delay's chi-square ripples at the controller's 1 ms steps: the refit from the
/// catalogued 20 ms start stopped at 20.5 ms, and the delay's profile finds a point
/// near 40 ms (37.5 ms, docs/diagnosis.md).
#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_late_make_up_valve_is_told_from_a_narrow_one() {
    // V3 opens 40 ms after its command: line B waits for make-up flow at every start of
    // extension, as a narrow V3 would make it wait all through. Both are offered.
    let t_sw = 0.04;
    let exps = with_effect("valve_switching_delay", "v3", t_sw);
    let mut offered = OFFERED.to_vec();
    offered.push("valve_switching_delay");
    let d = diagnosed_offering(model(), &exps, &offered, 1);
    assert_eq!(d.candidates[0].block, "v3", "{}", d.summary);
    assert_found(&d, "valve_switching_delay", "v3_T_sw", t_sw, 0.1 * t_sw);
}

/// Where the displacement is calibrated too, only its product with the speed reading
/// sets the flow, and the calibration absorbs the scale into the displacement. Screened
/// on the calibration, the scale then gains nothing; screened on the nominal model it
/// does, so refinement fits it. Either "none" or the scale itself (in a valley with the
/// displacement) is right; another effect is not.
#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn a_speed_sensor_scale_with_the_displacement_calibrated_names_no_other_effect() {
    let k_s = 16.65 / 14.65;
    let d = diagnosed(&with_effect("speed_sensor_scale", "speed_sensor", k_s));
    assert!(
        ["none", "speed_sensor_scale"].contains(&d.verdict.as_str()),
        "{}",
        d.summary
    );
}

#[test]
fn the_models_own_records_miss_nothing() {
    let exps = pump::loaded(&model(), &pump::short_cycle(), &[], &LOADS);
    let d = diagnosed(&exps);
    assert_eq!(d.verdict, "none", "{}", d.summary);
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
}
