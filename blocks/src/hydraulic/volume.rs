//! Fixed hydraulic capacitance.

use super::beta_eff;
use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Hydraulic capacitance (fixed volume, massless node with compressibility; Hussain
/// thesis "hydraulic capacitance"; docs/effects.md `air_entrainment` for `eps`):
///
/// `dp/dt = beta_eff(p) / V * (q1 + ... + qN)`
///
/// Cavitation: the output is floored at `p_min`; below it the state integrates on and
/// stands for the vapour volume `V (p_min - p) / beta` that must refill first, as in the
/// cylinder.
pub struct Volume {
    v: f64,
    beta: f64,
    p0: f64,
    eps: f64,
    p_min: f64,
}

impl Block for Volume {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.p0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0].max(self.p_min);
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let q: f64 = io.u.iter().sum();
        let p = io.x[0].max(self.p_min);
        dx[0] = beta_eff(self.beta, self.eps, p) / self.v * q;
    }
}

const INPUT_NAMES: [&str; 8] = ["q1", "q2", "q3", "q4", "q5", "q6", "q7", "q8"];

fn build(p: &Params) -> ParamResult<Built> {
    let n = p.count("inputs", 2, 1, "number of flows into the node")?;
    let v = p.positive("volume", 1e-4, "m^3", "node volume")?;
    let beta = p.positive("beta", 1.2e9, "Pa", "oil bulk modulus")?;
    let p0 = p.number("p0", 0.0, "Pa", "initial pressure")?;
    let eps = p.number_in(
        "eps",
        0.0,
        (0.0, 1.0),
        "1",
        "volume fraction of entrained air",
    )?;
    let p_min = p.number(
        "p_min",
        -1e30,
        "Pa",
        "cavitation floor of the pressure (<= -1e30: none)",
    )?;
    let mut spec = BlockSpec::new();
    for k in 0..n {
        spec = match INPUT_NAMES.get(k) {
            Some(name) => spec.input_lagged(*name, Quantity::Flow, "flow into the node"),
            None => spec.input_lagged(format!("q{}", k + 1), Quantity::Flow, "flow into the node"),
        };
    }
    let spec = spec
        .output("p", Quantity::Pressure, "node pressure")
        .state("p", Quantity::Pressure);
    Ok(Built::new(
        spec,
        Volume {
            v,
            beta,
            p0,
            eps,
            p_min,
        },
    ))
}

pub const VOLUME: BlockKind = BlockKind {
    name: "volume",
    category: "hydraulic",
    summary: "Hydraulic capacitance: dp/dt = beta/V * sum of inflows",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn pressure_rise_for_constant_inflow() {
        let b = tk_build(&VOLUME, &[("inputs", 3.0.into()), ("p0", 1e5.into())]).unwrap();
        assert_eq!(b.spec.inputs.len(), 3);
        assert_eq!(b.spec.inputs[2].name, "q3");
        assert!(b.spec.inputs.iter().all(|p| !p.direct));
        let mut h = Harness::new(b);
        assert_eq!(h.outputs(&[0.0; 3])[0], 1e5);
        h.run(0.01, 1e-4, &|_| vec![2e-6, -0.5e-6, 0.5e-6]);
        let p = h.outputs(&[0.0; 3])[0];
        let want = 1e5 + 1.2e9 * 2e-6 / 1e-4 * 0.01;
        assert!((p - want).abs() < 1e-6 * want, "{p} vs {want}");
    }

    #[test]
    fn air_softens_low_pressure() {
        let mut stiff = Harness::new(tk_build(&VOLUME, &[("inputs", 1.0.into())]).unwrap());
        let mut soft = Harness::new(
            tk_build(&VOLUME, &[("inputs", 1.0.into()), ("eps", 0.02.into())]).unwrap(),
        );
        stiff.run(1e-3, 1e-5, &|_| vec![1e-6]);
        soft.run(1e-3, 1e-5, &|_| vec![1e-6]);
        assert!(soft.outputs(&[0.0])[0] < 0.5 * stiff.outputs(&[0.0])[0]);
    }

    #[test]
    fn cavitation_floor() {
        let p = [("inputs", 1.0.into()), ("p_min", 0.0.into())];
        let mut h = Harness::new(tk_build(&VOLUME, &p).unwrap());
        // 1 ms of outflow: the output stays at the floor, the vapour volume grows.
        h.run(1e-3, 1e-5, &|_| vec![-1e-6]);
        assert_eq!(h.outputs(&[0.0])[0], 0.0);
        // The same inflow for 1 ms only refills it; 1 ms more raises the pressure.
        h.run(2e-3, 1e-5, &|_| vec![1e-6]);
        assert!(h.outputs(&[0.0])[0].abs() < 1.0);
        h.run(3e-3, 1e-5, &|_| vec![1e-6]);
        let want = 1.2e9 * 1e-6 / 1e-4 * 1e-3;
        assert!((h.outputs(&[0.0])[0] - want).abs() < 1e-6 * want);
    }

    #[test]
    fn validation() {
        assert!(tk_build(&VOLUME, &[("volume", (-1e-4).into())]).is_err());
        assert!(tk_build(&VOLUME, &[("inputs", 0.0.into())]).is_err());
    }
}
