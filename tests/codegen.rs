//! Generated kernels: the committed kernels (the reference actuator, the Di Rito tandem
//! Model 5) are what `codegen` writes today, they reproduce the interpreted engine bit
//! for bit (fixed step and stiff, end-stop events and a transport delay included), and a
//! kernel is refused by a model of another structure.

use servoscope_analysis::experiment::run_compiled;
use servoscope_analysis::io::Table;
use servoscope_analysis::synth::reference_inputs;
use servoscope_engine::codegen::kernel_source;
use servoscope_engine::expr::Scope;
use servoscope_engine::Compiled;
use servoscope_engine::Model;

mod common;
use common::{ddv, root};

#[rustfmt::skip]
#[path = "../benches/kernels/ddv_actuator.rs"]
mod ddv_kernel;
#[rustfmt::skip]
#[path = "../benches/kernels/fbw_tandem_dirito_m5.rs"]
mod tandem_kernel;

const MODEL: &str = "models/ddv_actuator.ron";
const KERNELS: [(&str, &str); 2] = [
    ("ddv_actuator", "benches/kernels/ddv_actuator.rs"),
    (
        "fbw_tandem_dirito_m5",
        "benches/kernels/fbw_tandem_dirito_m5.rs",
    ),
];

fn compiled(model: &Model) -> Compiled {
    model
        .compile(&servoscope_blocks::registry(), &Scope::new())
        .unwrap()
}

#[test]
fn committed_kernels_are_current() {
    for (name, kernel) in KERNELS {
        let model = format!("models/{name}.ron");
        let m = Model::load(&root().join(&model)).unwrap();
        let source = kernel_source(&compiled(&m), name, &model).unwrap();
        let committed = std::fs::read_to_string(root().join(kernel)).unwrap();
        assert!(
            source == committed,
            "{kernel} is stale: regenerate it with `servoscope codegen {model} -o {kernel}`"
        );
    }
}

/// A command beyond the end stop at +-0.05 m: the piston hits it, stays and leaves.
fn into_the_stop() -> Table {
    let time: Vec<f64> = (0..=1400).map(|k| k as f64 * 1e-3).collect();
    let x_cmd = time
        .iter()
        .map(|&t| if t < 1.0 { 0.08 } else { -0.01 })
        .collect();
    let f_load = vec![0.0; time.len()];
    Table::from_si(
        "stop.csv",
        time,
        [("x_cmd".to_string(), x_cmd), ("f_load".to_string(), f_load)]
            .into_iter()
            .collect(),
    )
}

#[test]
fn kernel_reproduces_the_interpreted_engine() {
    let model = ddv();
    let runs = [
        ("rk4", reference_inputs("sweep_small").unwrap()),
        ("rk4", into_the_stop()),
        ("stiff", reference_inputs("step_large").unwrap()),
        ("stiff", into_the_stop()),
    ];
    for (solver, table) in runs {
        let mut sim = model.diagram.simulation.clone();
        sim.solver = solver.into();
        sim.dt = (solver == "rk4").then_some(1.0 / 12000.0);
        let interpreted =
            run_compiled(&mut compiled(&model), &table, &sim, &[], &mut |_| true).unwrap();
        let mut c = compiled(&model);
        c.attach_kernel(Box::new(ddv_kernel::DdvActuator)).unwrap();
        assert!(c.has_kernel());
        let generated = run_compiled(&mut c, &table, &sim, &[], &mut |_| true).unwrap();
        let what = format!("{solver} on {}", table.source);
        assert_eq!(interpreted.time, generated.time, "{what}");
        assert_eq!(interpreted.values, generated.values, "{what}");
        assert_eq!(interpreted.stats.events, generated.stats.events, "{what}");
        if table.source == "stop.csv" {
            let x = generated.channel("x").unwrap();
            let top = x.iter().fold(f64::MIN, |m, &v| m.max(v));
            assert!((top - 0.05).abs() < 1e-6, "{what}: stops at {top}");
            assert!(generated.stats.events >= 1, "{what}: no event");
        }
    }
}

#[test]
fn tandem_kernel_reproduces_the_interpreted_engine() {
    let model = Model::load(&root().join("models/fbw_tandem_dirito_m5.ron")).unwrap();
    let time: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-3).collect();
    let x_cmd = time
        .iter()
        .map(|t| 1e-3 * (std::f64::consts::TAU * 2.0 * t).sin())
        .collect();
    let table = Table::from_si(
        "sine.csv",
        time,
        [("x_cmd".to_string(), x_cmd)].into_iter().collect(),
    );
    let mut sim = model.diagram.simulation.clone();
    sim.solver = "rk4".into();
    sim.dt = Some(1.0 / 12000.0);
    let interpreted =
        run_compiled(&mut compiled(&model), &table, &sim, &[], &mut |_| true).unwrap();
    let mut c = compiled(&model);
    c.attach_kernel(Box::new(tandem_kernel::FbwTandemDiritoM5))
        .unwrap();
    let generated = run_compiled(&mut c, &table, &sim, &[], &mut |_| true).unwrap();
    assert_eq!(interpreted.values, generated.values);
    let x = generated.channel("x").unwrap();
    assert!(x.iter().any(|v| v.abs() > 5e-4), "the ram moves");
}

#[test]
fn kernel_of_another_structure_is_refused() {
    // A sensor lag adds a state: every buffer after it moves.
    let text = std::fs::read_to_string(root().join(MODEL)).unwrap();
    let lagged = text.replace(
        r#""sensor": (kind: "sensor", params: {"quantity": "position"})"#,
        r#""sensor": (kind: "sensor", params: {"quantity": "position", "tau": 0.01})"#,
    );
    assert_ne!(lagged, text, "the sensor line of {MODEL} changed");
    let mut c = compiled(&Model::from_text(&lagged, "lagged.ron").unwrap());
    let err = c
        .attach_kernel(Box::new(ddv_kernel::DdvActuator))
        .unwrap_err()
        .to_string();
    assert!(err.contains("another structure"), "{err}");
    assert!(err.contains("servoscope codegen"), "{err}");
    assert!(!c.has_kernel());
    // Parameter values are not structure: another mass and gain keep the kernel, which
    // reads them from the blocks (the answer is the interpreted one, not the nominal).
    let heavier = text
        .replace(r#""M": (value: 20.0"#, r#""M": (value: 24.0"#)
        .replace(r#""Kp": (value: 4000.0"#, r#""Kp": (value: 3000.0"#);
    assert_ne!(heavier, text);
    let heavier = Model::from_text(&heavier, "heavier.ron").unwrap();
    let (table, sim) = (into_the_stop(), &heavier.diagram.simulation);
    let mut c = compiled(&heavier);
    c.attach_kernel(Box::new(ddv_kernel::DdvActuator)).unwrap();
    let generated = run_compiled(&mut c, &table, sim, &[], &mut |_| true).unwrap();
    let interpreted =
        run_compiled(&mut compiled(&heavier), &table, sim, &[], &mut |_| true).unwrap();
    let nominal = run_compiled(&mut compiled(&ddv()), &table, sim, &[], &mut |_| true).unwrap();
    assert_eq!(generated.values, interpreted.values);
    assert_ne!(generated.values, nominal.values);
}
