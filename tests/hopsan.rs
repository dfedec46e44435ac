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

/// Our `channel` at the times `t`, with the model's solver settings and the given
/// tolerances.
fn ours(t: &[f64], rtol: f64, atol: f64, channel: &str) -> Vec<f64> {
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
    tr.channel(channel).unwrap().to_vec()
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
    let e_default = nrmse(x5, &ours(t5, 1e-6, 1e-6, "x"));
    eprintln!(
        "NRMSE against Hopsan 1e-5 s (default tolerances): {:.3} %",
        100.0 * e_default
    );
    // Our converged answer (rtol 1e-9) against each Hopsan step size.
    let mut errors = Vec::new();
    for (ts, t, x) in &runs {
        let e = nrmse(&ours(t, 1e-9, 1e-9, "x"), x);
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

/// The relief valve's opening rests on its lower limit until the supply pressure reaches
/// the cracking pressure (at 1.09 s). The corners of its limited lag are located events,
/// so the supply pressure converges as the tolerance tightens: between atol 1e-8 and 1e-9 it moves by 1.5e-7 of its peak (measured), where
/// a solver stepping over the corners left 2.4e-6.
#[test]
fn supply_pressure_converges_through_the_relief_valves_corners() {
    let t: Vec<f64> = (0..=3000).map(|k| k as f64 * 1e-3).collect();
    let coarse = ours(&t, 1e-9, 1e-8, "p_s");
    let fine = ours(&t, 1e-9, 1e-9, "p_s");
    let peak = fine.iter().fold(0.0_f64, |m, p| m.max(p.abs()));
    let moved = coarse
        .iter()
        .zip(&fine)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        peak > 1.9e7,
        "the relief valve never opened: peak {peak:e} Pa"
    );
    assert!(
        moved < 5e-7 * peak,
        "p_s moved by {:.1e} of its peak",
        moved / peak
    );
}
