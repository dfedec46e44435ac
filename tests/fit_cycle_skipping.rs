//! Cycle skipping: a tone whose frequency starts 3 % off runs 14 cycles out of phase over
//! a 4 s record, and a sample-by-sample fit settles in a side valley. The phase-free
//! restart (short-time spectra first, then the time series) must find the frequency.
//! This is p3's stick-slip chatter at the hydraulic resonance, reduced to its core.

use servoscope_analysis::fit::{fit_global, noise_map, Misfit, Objective};
use servoscope_analysis::io::Table;
use servoscope_analysis::synth::synthesize;
use servoscope_analysis::{uncertain_params, FitOptions};
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;

const TONE: &str = r#"Model(
    name: "tone",
    parameters: {"f": (value: 116.4, unit: "Hz", bounds: (100.0, 140.0), doc: "tone frequency")},
    blocks: {"tone": (kind: "sine", params: {"amplitude": 1.0, "freq": "f"})},
    outports: [(name: "y", from: "tone.y")],
)"#;

fn fitted_frequency(phase_free: bool) -> f64 {
    let model = Model::from_text(TONE, "tone.ron").unwrap();
    let reg = servoscope_blocks::registry();
    let sim = model.diagram.simulation.clone();
    let time: Vec<f64> = (0..=4000).map(|k| k as f64 * 1e-3).collect();
    let inputs = Table::from_si("tone.csv", time, Default::default());
    let truth: Scope = [("f".to_string(), 120.0)].into_iter().collect();
    let exps = [synthesize(&model, &reg, &truth, &inputs, &[("y", 0.05)], 5, &sim).unwrap()];
    let params = uncertain_params(&model, None).unwrap();
    let obj = Objective {
        model: &model,
        registry: &reg,
        base: Scope::new(),
        exps: &exps,
        sim: &sim,
        noise: noise_map(&exps, &["y".to_string()]),
        misfit: Misfit::Time,
    };
    let opts = FitOptions {
        phase_free,
        ..FitOptions::default()
    };
    fit_global(&obj, &params, &[116.4], &opts, &|_, _| {})
        .unwrap()
        .values[0]
}

#[test]
fn a_tone_out_of_phase_is_found_only_with_the_phase_free_restart() {
    let time_only = fitted_frequency(false);
    assert!(
        (time_only - 120.0).abs() > 0.05,
        "the time series alone should miss: {time_only}"
    );
    let phase_free = fitted_frequency(true);
    assert!(
        (phase_free - 120.0).abs() < 1e-3,
        "the phase-free restart finds 120 Hz: {phase_free}"
    );
}
