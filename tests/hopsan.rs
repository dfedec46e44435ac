//! Hopsan's Position Servo (models/position_servo_hopsan.ron) against Hopsan's own results
//! at three fixed time steps (../shared/anchors/hopsan, skipped when absent).

mod common;

use common::{nrmse, root, shared};
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use servoscope_engine::{simulate, Inputs, RunSpec};
use std::path::Path;

/// Time and piston extension (`Mass#P2#Position`) of one Hopsan result file: row 1 the
/// names, rows 2-3 aliases and units, then the samples; the last column is `Time`.
fn hopsan_position(path: &Path) -> (Vec<f64>, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let ix = names.iter().position(|n| *n == "Mass#P2#Position").unwrap();
    let it = names.len() - 1;
    assert_eq!(names[it], "Time");
    let (mut t, mut x) = (Vec::new(), Vec::new());
    for line in lines.skip(2) {
        let v: Vec<&str> = line.split(',').collect();
        if v.len() != names.len() {
            continue;
        }
        t.push(v[it].trim().parse::<f64>().unwrap());
        x.push(v[ix].trim().parse::<f64>().unwrap());
    }
    (t, x)
}

/// Our position at the times `t`, with the model's solver settings and the given
/// tolerances.
fn ours(t: &[f64], rtol: f64, atol: f64) -> Vec<f64> {
    let model = Model::load(&root().join("models/position_servo_hopsan.ron")).unwrap();
    let mut c = model
        .compile(&servoscope_blocks::registry(), &Scope::new())
        .unwrap();
    let mut sim = model.diagram.simulation.clone();
    sim.rtol = rtol;
    sim.atol = atol;
    let spec = RunSpec {
        t_start: 0.0,
        t_end: *t.last().unwrap(),
        output_times: Some(t.to_vec()),
        ..RunSpec::default()
    };
    let mut inputs = Inputs::none(&c);
    let tr = simulate(&mut c, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
    tr.channel("x").unwrap().to_vec()
}

#[test]
fn position_matches_hopsan_and_hopsan_converges_towards_us() {
    let Some(dir) = shared("anchors/hopsan") else {
        return;
    };
    let runs: Vec<(&str, Vec<f64>, Vec<f64>)> = ["1e-3", "1e-4", "1e-5"]
        .iter()
        .map(|ts| {
            let (t, x) = hopsan_position(&dir.join(format!("position_servo_hopsan_ts{ts}.csv")));
            (*ts, t, x)
        })
        .collect();
    // Default settings against Hopsan's finest step.
    let (_, t5, x5) = &runs[2];
    let e_default = nrmse(x5, &ours(t5, 1e-6, 1e-6));
    eprintln!(
        "NRMSE against Hopsan 1e-5 s (default tolerances): {:.3} %",
        100.0 * e_default
    );
    // Our converged answer (rtol 1e-9) against each Hopsan step size.
    let mut errors = Vec::new();
    for (ts, t, x) in &runs {
        let e = nrmse(&ours(t, 1e-9, 1e-9), x);
        eprintln!(
            "Hopsan Ts {ts}: NRMSE against our converged run {:.3} %",
            100.0 * e
        );
        errors.push(e);
    }
    // Measured: 0.056 % (target below 1 %).
    assert!(e_default < 0.002, "NRMSE {:.3} %", 100.0 * e_default);
    // Hopsan moves towards our converged answer as its step shrinks (measured 2.85 %,
    // 0.72 %, 0.056 % for 1e-3, 1e-4, 1e-5 s): its 1e-5 run is the closest by far.
    assert!(errors[2] < errors[1] && errors[1] < errors[0], "{errors:?}");
    assert!(
        errors[2] < 0.002 && errors[1] > 0.004 && errors[0] > 0.015,
        "{errors:?}"
    );
}
