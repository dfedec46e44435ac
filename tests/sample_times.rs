//! A discrete block's output recorded at its own sample time is the one after its update,
//! and a step source's output at its step time is its new value, whichever solver runs
//! the model (a variable-step solver records the other output times by interpolation and
//! locates the step by bisection, a fixed-step one stops there).

use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, Inputs, Model, RunSpec};

/// A unit ramp, held every 0.1 s and smoothed by a lag (a continuous state for the
/// solver to step), and unit steps at 0.1, 0.15, 0.3 and 0.45 s; outputs every 0.05 s.
const HELD_RAMP: &str = r#"Model(
    outports: [(name: "held", from: "hold.y"), (name: "lag", from: "lag.y"), (name: "e1", from: "e1.y"), (name: "e2", from: "e2.y"), (name: "e3", from: "e3.y"), (name: "e4", from: "e4.y")],
    blocks: {
        "ramp": (kind: "ramp", params: {"slope": 1.0}),
        "hold": (kind: "zoh", params: {"sample_time": 0.1}),
        "lag": (kind: "first_order_lag", params: {"tau": 0.05}),
        "e1": (kind: "step", params: {"t0": 0.1}),
        "e2": (kind: "step", params: {"t0": 0.15}),
        "e3": (kind: "step", params: {"t0": 0.3}),
        "e4": (kind: "step", params: {"t0": 0.45}),
    },
    wires: [(from: "ramp.y", to: ["hold.u", "lag.u"])],
    simulation: (solver: "rk4", dt: 0.01, t_end: 0.5, output_dt: 0.05),
)"#;

#[test]
fn held_outputs_and_steps_at_their_own_times_read_their_new_values_for_every_solver() {
    let model = Model::from_text(HELD_RAMP, "held_ramp.ron").unwrap();
    let registry = servoscope_blocks::registry();
    for solver in ["rk4", "stiff"] {
        let mut sim = model.diagram.simulation.clone();
        sim.solver = solver.to_string();
        let mut compiled = model.compile(&registry, &Scope::new()).unwrap();
        let mut inputs = Inputs::none(&compiled);
        let spec = RunSpec {
            t_start: 0.0,
            t_end: 0.5,
            ..RunSpec::default()
        };
        let trace = simulate(&mut compiled, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
        assert_eq!(trace.time.len(), 11, "{solver}");
        for (k, (t, held)) in trace.time.iter().zip(&trace.values[0]).enumerate() {
            // The ramp's value at the last sample time at or before t.
            let sampled = (t / 0.1 + 1e-9).floor() * 0.1;
            assert!(
                (held - sampled).abs() < 1e-12,
                "{solver}: held {held} at t = {t}, sampled {sampled}"
            );
            // The steps start at samples 2, 3, 6 and 9.
            for (e, k0) in [2, 3, 6, 9].into_iter().enumerate() {
                let edge = trace.values[2 + e][k];
                let expected = if k >= k0 { 1.0 } else { 0.0 };
                assert_eq!(edge, expected, "{solver}: step {e} at t = {t}");
            }
        }
    }
}

#[test]
fn the_servo_reference_reads_its_new_value_at_the_step_time() {
    // The Hopsan position servo's reference steps from 0.2 m to 0.7 m at 1 s, an output
    // time: the stiff solver locates the step by bisection, which at these tolerances
    // (those of the FMU comparison) ends a hair before it.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/position_servo_hopsan.ron");
    let model = Model::load(&path).unwrap();
    let registry = servoscope_blocks::registry();
    let mut sim = model.diagram.simulation.clone();
    sim.rtol = 1e-9;
    sim.atol = 1e-8;
    let mut compiled = model.compile(&registry, &Scope::new()).unwrap();
    let mut inputs = Inputs::none(&compiled);
    let spec = RunSpec {
        t_start: 0.0,
        t_end: 1.5,
        ..RunSpec::default()
    };
    let trace = simulate(&mut compiled, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
    let x_ref = trace.names.iter().position(|n| n == "x_ref").unwrap();
    let at = |t: f64| {
        let k = trace
            .time
            .iter()
            .position(|s| (s - t).abs() < 1e-9)
            .unwrap();
        trace.values[x_ref][k]
    };
    assert_eq!((at(0.999), at(1.0)), (0.2, 0.7));
}
