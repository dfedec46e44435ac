//! Co-simulation steps (the engine's `CoSimulation`, behind FMU export) give the run
//! that `simulate` gives for the same held inputs: continuous states with events (the
//! DDV actuator's end stops) and discrete controllers at their sample times (the EHA).

use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, CoSimulation, Inputs, Model, RunSpec, Series};
use std::path::PathBuf;

fn model(name: &str) -> Model {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    Model::load(&root.join("models").join(name)).unwrap()
}

/// Runs `model` with `params` (SI) both ways with inport 0 stepped to `value` at t = 0
/// (other inports at their defaults), sampling every `step` until `t_end`; returns the
/// largest difference of each outport relative to its peak.
fn both_ways(
    model: &Model,
    params: &Scope,
    value: f64,
    step: f64,
    t_end: f64,
) -> Vec<(String, f64)> {
    let registry = servoscope_blocks::registry();
    let mut sim = model.diagram.simulation.clone();
    // Tolerances far below the match asked, so that the two step sequences (one
    // stopping at every communication point) agree to it.
    sim.rtol = 1e-9;
    sim.atol = 1e-9;
    sim.output_dt = step;

    let mut whole = model.compile(&registry, params).unwrap();
    let mut inputs = Inputs::none(&whole);
    inputs.series[0] = Some(Series::new(vec![0.0, t_end], vec![value, value]));
    let spec = RunSpec {
        t_start: 0.0,
        t_end,
        ..RunSpec::default()
    };
    let trace = simulate(&mut whole, &sim, &mut inputs, &spec, &mut |_| true).unwrap();

    let compiled = model.compile(&registry, params).unwrap();
    let mut co = CoSimulation::new(compiled, &sim, 0.0).unwrap();
    co.set_input(0, value);
    co.start().unwrap();
    let n_out = co.model().outputs().len();
    let mut stepped = vec![Vec::new(); n_out];
    for k in 0..trace.time.len() {
        if k > 0 {
            co.advance(trace.time[k]).unwrap();
        }
        for (o, column) in stepped.iter_mut().enumerate() {
            column.push(co.output(o).unwrap());
        }
    }
    assert!(co.stats().steps > 0);
    (0..n_out)
        .map(|o| {
            let reference = &trace.values[o];
            let peak = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let err = reference
                .iter()
                .zip(&stepped[o])
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            (
                trace.names[o].clone(),
                if peak > 0.0 { err / peak } else { err },
            )
        })
        .collect()
}

#[test]
fn stepping_the_ddv_actuator_matches_one_run() {
    // A 60 mm command drives the piston into its 50 mm end stop: events inside steps.
    let errors = both_ways(&model("ddv_actuator.ron"), &Scope::new(), 0.06, 1e-3, 0.4);
    for (name, err) in errors {
        assert!(err < 1e-6, "{name}: {err:.2e}");
    }
}

#[test]
fn stepping_keeps_the_sample_times_of_discrete_controllers() {
    let model = model("eha_pump.ron");
    // Communication points (0.25 ms) fall between and on the 1 ms control samples; the
    // controller's output at a sample time is the one after its update, both ways.
    let errors = both_ways(&model, &Scope::new(), 0.01, 2.5e-4, 0.3);
    assert!(errors.iter().all(|(_, err)| *err < 1e-6), "{errors:?}");
}

#[test]
fn steps_cannot_go_back_in_time() {
    let model = model("ddv_actuator.ron");
    let compiled = model
        .compile(&servoscope_blocks::registry(), &Scope::new())
        .unwrap();
    let mut co = CoSimulation::new(compiled, &model.diagram.simulation, 0.0).unwrap();
    co.start().unwrap();
    co.advance(0.01).unwrap();
    let e = co.advance(0.005).unwrap_err().to_string();
    assert!(e.contains("back to t = 0.005"), "{e}");
}
