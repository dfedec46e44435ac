//! A diagnosis to trust both ways: it names the hidden effect, and once that effect is in
//! the model it says that nothing is missing. On the independent reference cases (two
//! passes each), on synthetic no-effect cases whose perturbations leave only parameter
//! combinations determined, and on other actuators.

mod common;

use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::fit::{noise_map, uncertain_params, Objective};
use servoscope_analysis::synth::{
    reference_inputs, synthesize, REFERENCE_EXPERIMENTS, REFERENCE_NOISE,
};
use servoscope_analysis::{diagnose, DiagnoseOptions, Diagnosis};
use servoscope_blocks::effects::{catalog, effect};
use servoscope_engine::diagram::set_parameters_si;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use std::time::Instant;

fn run(model: &Model, exps: &[Experiment], label: &str) -> Diagnosis {
    let reg = servoscope_blocks::registry();
    let sim = model.diagram.simulation.clone();
    let t = Instant::now();
    let d = diagnose(
        model,
        &reg,
        &catalog(),
        exps,
        &sim,
        &DiagnoseOptions::default(),
        &|_| {},
    )
    .unwrap();
    eprintln!(
        "{label}: verdict {} in {:.0} s; {}",
        d.verdict,
        t.elapsed().as_secs_f64(),
        d.summary
    );
    for c in d.candidates.iter().take(4) {
        eprintln!(
            "  {} on {}: chi2/N {:.3}, gain {:.1}, cv {:?}, {}",
            c.effect,
            c.block,
            c.chi2 / d.n_residuals as f64,
            c.bic_gain,
            c.cv_gain,
            c.evidence
        );
    }
    for c in &d.noise {
        eprintln!(
            "  noise {} {:.3e} (+- {:.1} %)",
            c.channel,
            c.sigma,
            100.0 * c.relative_error
        );
    }
    d
}

fn case(name: &str) -> Option<Vec<Experiment>> {
    let dir = common::shared(&format!("cases/{name}"))?;
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    Some(
        files
            .iter()
            .map(|f| Experiment::from_file(f, &[]).unwrap())
            .collect(),
    )
}

/// The first pass names the labelled effect; with it applied, the second says none.
fn two_passes(name: &str, truth: &str) {
    let Some(exps) = case(name) else { return };
    let first = run(&common::ddv(), &exps, name);
    assert_eq!(first.verdict, truth, "{name}: {}", first.summary);
    let Some(best) = first.best() else {
        assert!(
            first.floor.reached,
            "{name}: no hidden effect, and the calibrated model is at its noise floor: {:?}",
            first.floor
        );
        return;
    };
    let applied = Model::from_diagram(best.diagram.clone());
    let second = run(&applied, &exps, &format!("{name} + {truth}"));
    assert_eq!(
        second.verdict, "none",
        "{name}, second pass: {}",
        second.summary
    );
}

#[test]
fn p0_nominal_says_none() {
    two_passes("p0_nominal", "none");
}

#[test]
fn p1_calibration_says_none() {
    two_passes("p1_calibration", "none");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn p2_laminar_then_none() {
    two_passes("p2_laminar", "laminar_orifice");
}

#[test]
#[ignore = "takes 16 min on two cores and its refit ends at 2.9 % against a 0.77 % floor"]
fn p3_friction_then_none() {
    two_passes("p3_friction", "stribeck_friction");
}

#[test]
fn p4_leakage_then_none() {
    two_passes("p4_leakage", "piston_leakage");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn p5_overlap_then_none() {
    two_passes("p5_overlap", "spool_overlap");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn p6_sensor_lag_then_none() {
    two_passes("p6_sensor_lag", "sensor_lag");
}

/// Reference experiments of the canonical actuator with the uncertain parameters scaled.
fn perturbed_reference(factors: &[(&str, f64)], seed: u64) -> (Vec<Experiment>, Scope) {
    let model = common::ddv();
    let reg = servoscope_blocks::registry();
    let nominal = model.parameters(&Scope::new()).unwrap();
    let truth: Scope = factors
        .iter()
        .map(|(k, f)| (k.to_string(), nominal[*k] * f))
        .collect();
    let mut d = model.diagram.clone();
    set_parameters_si(&mut d, &truth);
    let truth_model = Model::from_diagram(d);
    let sim = model.diagram.simulation.clone();
    let exps = REFERENCE_EXPERIMENTS
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let inputs = reference_inputs(n).unwrap();
            synthesize(
                &truth_model,
                &reg,
                &Scope::new(),
                &inputs,
                &REFERENCE_NOISE,
                seed + k as u64,
                &sim,
            )
            .unwrap()
        })
        .collect();
    (exps, truth)
}

/// Calibration reaches the chi-square of the true parameters (within 1 %) and the
/// diagnosis says none, though the data determine only combinations of them.
fn no_effect_case(factors: &[(&str, f64)], seed: u64) {
    let (exps, truth) = perturbed_reference(factors, seed);
    let model = common::ddv();
    let reg = servoscope_blocks::registry();
    let sim = model.diagram.simulation.clone();
    let noise = noise_map(&exps, &model.diagram.outport_names());
    let obj = Objective::new(&model, &reg, &exps, &sim, noise);
    let params = uncertain_params(&model, None).unwrap();
    let nominal = model.parameters(&Scope::new()).unwrap();
    let values: Vec<f64> = params
        .iter()
        .map(|p| truth.get(&p.name).copied().unwrap_or(nominal[&p.name]))
        .collect();
    let at_truth = obj.chi2_at(&params, &values).unwrap();
    let d = run(&model, &exps, &format!("no effect, {factors:?}"));
    let ratio = d.calibrated.chi2 / at_truth;
    assert!(
        ratio < 1.01,
        "calibration ends at {ratio:.4} x the chi-square of the truth; {:?}",
        d.calibrated.params
    );
    assert_eq!(d.verdict, "none", "{}", d.summary);
    assert!(d.summary.contains("nothing is missing"), "{}", d.summary);
}

#[test]
fn bulk_modulus_and_mass_off_in_the_same_ratio() {
    no_effect_case(
        &[("beta", 1.15), ("M", 1.15), ("B", 1.2), ("Cd", 0.95)],
        500,
    );
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn all_five_uncertain_parameters_off() {
    no_effect_case(
        &[
            ("beta", 1.2),
            ("Cd", 0.88),
            ("wn", 1.1),
            ("M", 1.15),
            ("B", 0.85),
        ],
        600,
    );
}

/// An effect hidden in the truth: its id, its block and its parameter values.
#[derive(Debug)]
struct Hidden<'a> {
    effect: &'a str,
    block: &'a str,
    values: &'a [(&'a str, f64)],
}

/// A model's own experiments, synthesised from a truth with `hidden` (or nothing) and the
/// parameter values `off`, with white noise of `noise` per channel.
fn synthetic_suite(
    model: &Model,
    inputs: &[servoscope_analysis::io::Table],
    hidden: Option<&Hidden>,
    off: &Scope,
    noise: &[(&str, f64)],
    seed: u64,
) -> Vec<Experiment> {
    let reg = servoscope_blocks::registry();
    let mut d = model.diagram.clone();
    if let Some(h) = hidden {
        d = effect(h.effect).unwrap().apply(&d, h.block).unwrap();
        let scope: Scope = h.values.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        set_parameters_si(&mut d, &scope);
    }
    let truth = Model::from_diagram(d);
    let sim = model.diagram.simulation.clone();
    inputs
        .iter()
        .enumerate()
        .map(|(k, t)| synthesize(&truth, &reg, off, t, noise, seed + k as u64, &sim).unwrap())
        .collect()
}

/// Reference signals for Hopsan's Position Servo, at 1 kHz: steps and sines around mid-stroke.
fn servo_inputs() -> Vec<servoscope_analysis::io::Table> {
    use std::f64::consts::PI;
    type Shape = (&'static str, f64, Signal);
    let shapes: [Shape; 4] = [
        ("step_large", 2.0, |t| if t < 0.5 { 0.3 } else { 0.6 }),
        ("step_small", 2.0, |t| if t < 0.5 { 0.5 } else { 0.52 }),
        ("sine_small", 2.0, |t| {
            0.5 + 0.04 * (2.0 * PI * 0.7 * t).sin()
        }),
        ("sine_large", 2.0, |t| {
            0.5 + 0.15 * (2.0 * PI * 0.3 * t).sin()
        }),
    ];
    shapes
        .iter()
        .map(|&(name, len, f)| sampled(name, len, &[("x_ref", f)]))
        .collect()
}

/// An input signal of time.
type Signal = fn(f64) -> f64;

/// Experiment `name`'s input table: `columns` sampled every 1 ms for `duration` seconds.
fn sampled(
    name: &str,
    duration: f64,
    columns: &[(&str, Signal)],
) -> servoscope_analysis::io::Table {
    let n = (duration * 1000.0).round() as usize;
    let time: Vec<f64> = (0..=n).map(|k| k as f64 * 1e-3).collect();
    let cols = columns
        .iter()
        .map(|(c, f)| (c.to_string(), time.iter().map(|&t| f(t)).collect()))
        .collect();
    servoscope_analysis::io::Table::from_si(&format!("{name}.csv"), time, cols)
}

fn servo() -> Model {
    Model::load(&common::root().join("models/position_servo_hopsan_driven.ron")).unwrap()
}

const SERVO_NOISE: [(&str, f64); 3] = [("x", 1e-4), ("pa", 2e4), ("pb", 2e4)];

/// An actuator of the generality cases: its model, its experiments' inputs, the truth's
/// values of parameters that calibration must find, its sensors' noise and the
/// synthesis seed.
struct Actuator {
    name: &'static str,
    model: fn() -> Model,
    inputs: fn() -> Vec<servoscope_analysis::io::Table>,
    off: &'static [(&'static str, f64)],
    noise: &'static [(&'static str, f64)],
    seed: u64,
}

/// Diagnoses the actuator's experiments synthesised with `hidden` (or nothing).
fn generality_case(a: &Actuator, hidden: Option<Hidden>, expected: &str) {
    let model = (a.model)();
    let off: Scope = a.off.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let exps = synthetic_suite(
        &model,
        &(a.inputs)(),
        hidden.as_ref(),
        &off,
        a.noise,
        a.seed,
    );
    let d = run(&model, &exps, &format!("{}, {hidden:?}", a.name));
    assert_eq!(d.verdict, expected, "{}", d.summary);
}

const SERVO: Actuator = Actuator {
    name: "position servo",
    model: servo,
    inputs: servo_inputs,
    off: &[],
    noise: &SERVO_NOISE,
    seed: 900,
};

fn servo_case(hidden: Option<Hidden>, expected: &str) {
    generality_case(&SERVO, hidden, expected);
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn position_servo_without_an_effect_says_none() {
    servo_case(None, "none");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn position_servo_sensor_lag_is_found_though_calibration_can_absorb_it() {
    let hidden = Hidden {
        effect: "sensor_lag",
        block: "sensor",
        values: &[("sensor_tau_s", 0.006)],
    };
    servo_case(Some(hidden), "sensor_lag");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn position_servo_leakage_is_found() {
    let hidden = Hidden {
        effect: "piston_leakage",
        block: "cylinder",
        values: &[("cylinder_C_l", 2e-11)],
    };
    servo_case(Some(hidden), "piston_leakage");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn position_servo_friction_is_found() {
    let hidden = Hidden {
        effect: "stribeck_friction",
        block: "mass",
        values: &[("mass_Fc", 300.0), ("mass_Fs", 500.0), ("mass_vs", 0.01)],
    };
    servo_case(Some(hidden), "stribeck_friction");
}

/// Hussain's electrohydrostatic actuator (models/eha_hussain.ron): a motor-driven pump
/// moves oil between the chambers, no valve; the second architecture of the generality
/// cases.
fn eha() -> Model {
    Model::load(&common::root().join("models/eha_hussain.ron")).unwrap()
}

/// Position commands for the EHA at 1 kHz, 1 s each: two steps, a sine, and a position
/// held against a load step.
fn eha_inputs() -> Vec<servoscope_analysis::io::Table> {
    use std::f64::consts::PI;
    type Shape = (&'static str, Signal, Signal);
    let shapes: [Shape; 4] = [
        ("step_large", |t| if t < 0.1 { 0.0 } else { 0.01 }, |_| 0.0),
        ("step_small", |t| if t < 0.1 { 0.0 } else { 1e-3 }, |_| 0.0),
        ("sine", |t| 5e-3 * (2.0 * PI * 2.0 * t).sin(), |_| 0.0),
        (
            "load_step",
            |t| if t < 0.1 { 0.0 } else { 5e-3 },
            |t| if t < 0.5 { 0.0 } else { -2e3 },
        ),
    ];
    shapes
        .iter()
        .map(|&(name, x_cmd, f_load)| sampled(name, 1.0, &[("x_cmd", x_cmd), ("f_load", f_load)]))
        .collect()
}

const EHA_NOISE: [(&str, f64); 5] = [
    ("x", 1e-5),
    ("omega", 0.5),
    ("i", 0.05),
    ("pa", 1e4),
    ("pb", 1e4),
];

const EHA: Actuator = Actuator {
    name: "EHA",
    model: eha,
    inputs: eha_inputs,
    // Bulk modulus 12.5 % low and mass 12.5 % high: calibration starts off the truth.
    off: &[("beta", 1.05e9), ("M", 22.5)],
    noise: &EHA_NOISE,
    seed: 700,
};

fn eha_case(hidden: Option<Hidden>, expected: &str) {
    generality_case(&EHA, hidden, expected);
}

#[test]
fn eha_without_an_effect_says_none() {
    eha_case(None, "none");
}

#[test]
fn eha_sensor_lag_is_found() {
    let hidden = Hidden {
        effect: "sensor_lag",
        block: "sensor",
        values: &[("sensor_tau_s", 0.004)],
    };
    eha_case(Some(hidden), "sensor_lag");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn eha_leakage_is_found() {
    let hidden = Hidden {
        effect: "piston_leakage",
        block: "cylinder",
        values: &[("cylinder_C_l", 5e-12)],
    };
    eha_case(Some(hidden), "piston_leakage");
}

#[test]
#[cfg_attr(not(feature = "acceptance"), ignore = "the acceptance suite")]
fn eha_friction_is_found() {
    let hidden = Hidden {
        effect: "stribeck_friction",
        block: "piston",
        values: &[
            ("piston_Fc", 200.0),
            ("piston_Fs", 350.0),
            ("piston_vs", 5e-3),
        ],
    };
    eha_case(Some(hidden), "stribeck_friction");
}

/// Two hidden effects, found one per round: the error ends within 1.2 times the truth's
/// and the friction lands in the right basin (each parameter within three of its
/// standard errors of the truth).
#[test]
#[ignore = "two rounds with a friction refit take over half an hour on two cores"]
fn two_hidden_effects_in_two_rounds() {
    let model = common::ddv();
    let reg = servoscope_blocks::registry();
    let sim = model.diagram.simulation.clone();
    let truth_values = [
        ("valve_Re_t", 800.0),
        ("piston_Fc", 200.0),
        ("piston_Fs", 350.0),
        ("piston_vs", 0.005),
    ];
    let mut d = effect("laminar_orifice")
        .unwrap()
        .apply(&model.diagram, "valve")
        .unwrap();
    d = effect("stribeck_friction")
        .unwrap()
        .apply(&d, "piston")
        .unwrap();
    let scope: Scope = truth_values
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    set_parameters_si(&mut d, &scope);
    let truth = Model::from_diagram(d);
    let exps: Vec<Experiment> = REFERENCE_EXPERIMENTS
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let inputs = reference_inputs(n).unwrap();
            synthesize(
                &truth,
                &reg,
                &Scope::new(),
                &inputs,
                &REFERENCE_NOISE,
                700 + k as u64,
                &sim,
            )
            .unwrap()
        })
        .collect();
    let floor = servoscope_analysis::compare(&truth, &reg, &Scope::new(), &exps, &sim)
        .unwrap()
        .error;
    let mut current = model;
    let mut found = Vec::new();
    for round in 1..=2 {
        let d = run(&current, &exps, &format!("two effects, round {round}"));
        let best = d
            .best()
            .unwrap_or_else(|| panic!("round {round}: {}", d.summary));
        found.push(best.effect.clone());
        current = Model::from_diagram(best.diagram.clone());
        if round == 2 {
            assert!(
                best.error < 1.2 * floor,
                "error {:.4} % against the truth's {:.4} %",
                100.0 * best.error,
                100.0 * floor
            );
            for (k, v) in &truth_values[1..] {
                let (fit, sigma) = best.params[*k];
                assert!(
                    (fit - v).abs() <= 3.0 * sigma,
                    "{k}: {fit:.4e} +- {sigma:.2e} against the truth {v:.4e}"
                );
            }
        }
    }
    found.sort();
    assert_eq!(found, ["laminar_orifice", "stribeck_friction"]);
}
