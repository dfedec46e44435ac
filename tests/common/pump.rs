//! Records of the pump-driven EHA (models/eha_pump.ron): out, the firmware's hold, and
//! back at its 12.5 mm/s, with the bench's sensor noise.

use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::io::Table;
use servoscope_analysis::synth::synthesize;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;

pub fn model() -> Model {
    Model::load(&super::root().join("models/eha_pump.ron")).expect("models/eha_pump.ron loads")
}

/// A position command and the model's schedule settings that go with it.
pub struct Cycle {
    pub command: Table,
    pub settings: Vec<(&'static str, f64)>,
}

/// A ramp out from `t_r` for `t_a` seconds at 12.5 mm/s, a hold until `t_back`, the
/// ramp back, and rest until `t_end`.
fn trapezoid(t_r: f64, t_a: f64, t_back: f64, t_end: f64) -> Table {
    let v = 12.5e-3;
    let n = (t_end / 1e-3).round() as usize;
    let time: Vec<f64> = (0..=n).map(|k| k as f64 * 1e-3).collect();
    let x_ref = time
        .iter()
        .map(|&t| v * (t - t_r).clamp(0.0, t_a) - v * (t - t_back).clamp(0.0, t_a))
        .collect();
    Table::from_si("cycle.csv", time, [("x_ref".to_string(), x_ref)].into())
}

/// Out by 25 mm from 1 s, the firmware's 4 s hold, back, and rest to 10 s: the model's
/// load schedule with t_r = 1 s and T_A = 2 s.
pub fn cycle() -> Cycle {
    Cycle {
        command: trapezoid(1.0, 2.0, 7.0, 10.0),
        settings: vec![("t_r", 1.0), ("T_A", 2.0)],
    }
}

/// Out by 12.5 mm from 0.5 s, a 1 s hold under load, back, and rest to 4 s: the load
/// released as retraction starts (t_off1 = 2.5 s).
pub fn short_cycle() -> Cycle {
    Cycle {
        command: trapezoid(0.5, 1.0, 2.5, 4.0),
        settings: vec![("t_r", 0.5), ("T_A", 1.0), ("t_off1", 2.5)],
    }
}

/// The record of `model` on `cycle` with `truth` set on it (SI). The experiment keeps
/// the per-run settings (schedule and load) as its overrides, as a suite file would.
pub fn record(model: &Model, cycle: &Cycle, truth: &[(&str, f64)]) -> Experiment {
    let mut set: Scope = cycle
        .settings
        .iter()
        .chain(truth)
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    let noise = [("x", 0.0), ("omega", 1.0), ("pa", 1e4), ("pb", 1e4)];
    let sim = model.diagram.simulation.clone();
    let registry = servoscope_blocks::registry();
    let e = synthesize(model, &registry, &set, &cycle.command, &noise, 7, &sim).unwrap();
    set.retain(|k, _| k == "F_load" || cycle.settings.iter().any(|(s, _)| s == k));
    Experiment {
        overrides: set,
        ..e
    }
}

/// Records at each load of `loads` (N), each named by its load.
pub fn loaded(
    model: &Model,
    cycle: &Cycle,
    truth: &[(&str, f64)],
    loads: &[f64],
) -> Vec<Experiment> {
    loads
        .iter()
        .map(|&f| {
            let mut t = truth.to_vec();
            t.push(("F_load", f));
            Experiment {
                name: format!("{f} N"),
                ..record(model, cycle, &t)
            }
        })
        .collect()
}
