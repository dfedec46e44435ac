//! The reference actuator linearised at rest reproduces the small-signal closed-loop
//! response that docs/reference_actuator.md states: about -0.35 dB / -60 deg at 6 Hz and
//! -1.7 dB / -104 deg at 10 Hz.

use servoscope_analysis::linearize::linearize;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use std::path::Path;

#[test]
fn ddv_closed_loop_at_rest_matches_the_reference() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/ddv_actuator.ron");
    let model = Model::load(&path).expect("model loads");
    let registry = servoscope_blocks::registry();
    let mut compiled = model
        .compile(&registry, &Scope::new())
        .expect("model compiles");
    let x0 = compiled.initial_state();
    let u0: Vec<f64> = compiled
        .inputs()
        .iter()
        .map(|i| if i.name == "x_cmd" { 0.0 } else { i.default })
        .collect();
    let lin = linearize(&mut compiled, 0.0, &x0, &u0).expect("linearises");
    let (i, o) = (
        lin.input_index("x_cmd").unwrap(),
        lin.output_index("x").unwrap(),
    );
    let r = lin.frf(i, o, &[0.01, 6.0, 10.0]);
    let db = r.mag_db();
    // unity feedback: unit static gain
    assert!(
        db[0].abs() < 0.01 && r.phase[0].abs() < 1.0,
        "static {} dB {} deg",
        db[0],
        r.phase[0]
    );
    assert!(
        (db[1] + 0.35).abs() < 0.3 && (r.phase[1] + 60.0).abs() < 5.0,
        "6 Hz: {} dB {} deg",
        db[1],
        r.phase[1]
    );
    assert!(
        (db[2] + 1.7).abs() < 0.3 && (r.phase[2] + 104.0).abs() < 5.0,
        "10 Hz: {} dB {} deg",
        db[2],
        r.phase[2]
    );
    // no unstable pole (the chamber pressure sum of a zero-lap valve at null is
    // marginal: a pole at 0), and the hydraulic resonance near 250 Hz
    let poles = lin.poles();
    assert!(poles.iter().all(|p| p.re < 1e-6), "{poles:?}");
    let fh = poles
        .iter()
        .map(|p| p.norm() / (2.0 * std::f64::consts::PI))
        .fold(0.0, f64::max);
    assert!(
        (fh - 250.0).abs() < 15.0,
        "hydraulic natural frequency {fh} Hz"
    );
}
