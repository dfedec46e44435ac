//! A discrete block's output recorded at its own sample time is the one after its update,
//! whichever solver runs the model (a variable-step solver records the other output times
//! by interpolation, a fixed-step one by stopping there).

use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, Inputs, Model, RunSpec};

/// A unit ramp, held every 0.1 s and smoothed by a lag (a continuous state for the
/// solver to step); outputs every 0.05 s.
const HELD_RAMP: &str = r#"Model(
    outports: [(name: "held", from: "hold.y"), (name: "lag", from: "lag.y")],
    blocks: {
        "ramp": (kind: "ramp", params: {"slope": 1.0}),
        "hold": (kind: "zoh", params: {"sample_time": 0.1}),
        "lag": (kind: "first_order_lag", params: {"tau": 0.05}),
    },
    wires: [(from: "ramp.y", to: ["hold.u", "lag.u"])],
    simulation: (solver: "rk4", dt: 0.01, t_end: 0.5, output_dt: 0.05),
)"#;

#[test]
fn a_held_output_at_its_sample_time_is_the_new_sample_for_every_solver() {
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
        for (t, held) in trace.time.iter().zip(&trace.values[0]) {
            // The ramp's value at the last sample time at or before t.
            let sampled = (t / 0.1 + 1e-9).floor() * 0.1;
            assert!(
                (held - sampled).abs() < 1e-12,
                "{solver}: held {held} at t = {t}, sampled {sampled}"
            );
        }
    }
}
