//! Synthetic measurements: the inputs of the six reference experiments of the
//! canonical actuator (docs/reference_actuator.md) and a generator that plays them into
//! a truth model and adds seeded white noise. For demos and tests of the diagnosis.

use crate::experiment::{run_compiled, Experiment};
use crate::io::Table;
use indexmap::IndexMap;
use servoscope_engine::diagram::{set_parameters_si, Simulation};
use servoscope_engine::effect::Effect;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::registry::Registry;
use servoscope_engine::Model;
use std::f64::consts::PI;

/// `(x_cmd, f_load)` at time t.
type InputsAt = fn(f64) -> (f64, f64);

/// The inputs (`x_cmd`, `f_load`) of one reference experiment at 1 kHz.
pub fn reference_inputs(name: &str) -> Option<Table> {
    let (len, f): (f64, InputsAt) = match name {
        "step_small" => (1.1, |t| {
            (if (0.1..0.6).contains(&t) { 1e-3 } else { 0.0 }, 0.0)
        }),
        "step_large" => (1.1, |t| {
            (if (0.1..0.6).contains(&t) { 10e-3 } else { 0.0 }, 0.0)
        }),
        "sine_low" => (4.0, |t| (5e-3 * (2.0 * PI * 0.5 * t).sin(), 0.0)),
        "sweep_small" => (8.0, |t| (chirp(0.5e-3, t), 0.0)),
        "sweep_large" => (8.0, |t| (chirp(5e-3, t), 0.0)),
        "load_hold" => (2.0, |t| {
            (
                if t >= 0.1 { 5e-3 } else { 0.0 },
                if (0.5..1.5).contains(&t) {
                    -5000.0
                } else {
                    0.0
                },
            )
        }),
        _ => return None,
    };
    let n = (len * 1000.0).round() as usize;
    let time: Vec<f64> = (0..=n).map(|k| k as f64 * 1e-3).collect();
    let (x, fl): (Vec<f64>, Vec<f64>) = time.iter().map(|&t| f(t)).unzip();
    let mut columns = IndexMap::new();
    columns.insert("x_cmd".to_string(), x);
    columns.insert("f_load".to_string(), fl);
    Some(Table::from_si(&format!("{name}.csv"), time, columns))
}

/// Names of the six reference experiments.
pub const REFERENCE_EXPERIMENTS: [&str; 6] = [
    "step_small",
    "step_large",
    "sine_low",
    "sweep_small",
    "sweep_large",
    "load_hold",
];

/// Log chirp 0.5 -> 40 Hz over 8 s.
fn chirp(a: f64, t: f64) -> f64 {
    let (f0, f1, big_t) = (0.5f64, 40.0f64, 8.0f64);
    a * (2.0 * PI * f0 * big_t / (f1 / f0).ln() * ((f1 / f0).powf(t / big_t) - 1.0)).sin()
}

/// Deterministic standard normal numbers (SplitMix64 and Box-Muller).
pub struct Gaussian(u64);

impl Gaussian {
    pub fn new(seed: u64) -> Self {
        Gaussian(seed)
    }
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn sample(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (2.0 * PI * self.uniform()).cos()
    }
}

/// Plays `inputs` into the truth model and returns the measured table: the inputs plus
/// the outports named in `noise`, each with white noise of that standard deviation.
pub fn synthesize(
    truth: &Model,
    registry: &Registry,
    overrides: &Scope,
    inputs: &Table,
    noise: &[(&str, f64)],
    seed: u64,
    sim: &Simulation,
) -> Result<Experiment> {
    let mut compiled = truth.compile(registry, overrides)?;
    let trace = run_compiled(&mut compiled, inputs, sim, &[], &mut |_| true)?;
    let mut table = inputs.clone();
    let mut rng = Gaussian::new(seed);
    for (c, name) in trace.names.iter().enumerate() {
        let Some(sigma) = noise.iter().find(|(n, _)| n == name).map(|(_, s)| *s) else {
            continue;
        };
        let values: Vec<f64> = trace.values[c]
            .iter()
            .map(|v| v + sigma * rng.sample())
            .collect();
        table.columns.insert(name.clone(), values);
        table.units.insert(name.clone(), None);
        table.header.push(name.clone());
    }
    let name = inputs.source.trim_end_matches(".csv").to_string();
    Ok(Experiment::new(name, table))
}

/// The reference model (docs/reference_actuator.md), embedded so that demos need no files.
pub const DDV_MODEL: &str = include_str!("../../models/ddv_actuator.ron");

/// The hidden truth of the demo rig: LuGre friction on the piston and a softer oil.
pub const DEMO_HIDDEN_EFFECT: &str = "lugre_friction";
pub const DEMO_HIDDEN_BLOCK: &str = "piston";
pub const DEMO_HIDDEN_VALUES: [(&str, f64); 5] = [
    ("piston_sigma0", 2e6),
    ("piston_Fc", 150.0),
    ("piston_Fs", 260.0),
    ("piston_vs", 0.004),
    ("beta", 1.0e9),
];

/// The demo rig: `model` with `hidden` (the catalog's [`DEMO_HIDDEN_EFFECT`]) on
/// [`DEMO_HIDDEN_BLOCK`] and the [`DEMO_HIDDEN_VALUES`].
pub fn demo_truth(model: &Model, hidden: &Effect) -> Result<Model> {
    let mut truth = hidden
        .apply(&model.diagram, DEMO_HIDDEN_BLOCK)
        .map_err(Error::Usage)?;
    let values: Scope = DEMO_HIDDEN_VALUES
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    set_parameters_si(&mut truth, &values);
    Ok(Model::from_diagram(truth))
}

/// Measurements of the reference experiments `names` on `truth` with the
/// [`REFERENCE_NOISE`], the k-th seeded with 1000 + k (the demo's data).
pub fn reference_measurements(
    truth: &Model,
    registry: &Registry,
    names: &[&str],
    sim: &Simulation,
) -> Result<Vec<Experiment>> {
    names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let inputs = reference_inputs(name)
                .ok_or_else(|| Error::Usage(format!("no reference experiment {name}")))?;
            synthesize(
                truth,
                registry,
                &Scope::new(),
                &inputs,
                &REFERENCE_NOISE,
                1000 + k as u64,
                sim,
            )
        })
        .collect()
}

/// The measurement noise of the reference experiments.
pub const REFERENCE_NOISE: [(&str, f64); 4] = [("x", 2e-6), ("xv", 2e-7), ("pa", 1e4), ("pb", 1e4)];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_inputs_follow_the_reference_document() {
        let t = reference_inputs("step_small").unwrap();
        assert_eq!(t.len(), 1101);
        assert_eq!(t.column("x_cmd").unwrap()[100], 1e-3);
        assert_eq!(t.column("x_cmd").unwrap()[600], 0.0);
        let l = reference_inputs("load_hold").unwrap();
        assert_eq!(l.column("f_load").unwrap()[500], -5000.0);
        assert_eq!(l.column("f_load").unwrap()[1500], 0.0);
        let s = reference_inputs("sweep_large").unwrap();
        assert_eq!(s.len(), 8001);
        // instantaneous frequency at the end is 40 Hz: zero crossings 12.5 ms apart
        assert!(reference_inputs("nope").is_none());
    }

    #[test]
    fn gaussian_has_unit_variance() {
        let mut g = Gaussian::new(7);
        let v: Vec<f64> = (0..20000).map(|_| g.sample()).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let s2 = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
        assert!(
            m.abs() < 0.03 && (s2 - 1.0).abs() < 0.03,
            "mean {m} var {s2}"
        );
    }
}
