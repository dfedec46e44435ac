//! Hydraulic line: lumped laminar resistance followed by a capacitance.

use super::beta_eff;
use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Lumped hydraulic line (one R-C segment; Hagen-Poiseuille resistance, Hussain thesis
/// "hoses"; a causal counterpart of Hopsan's line volumes):
///
/// `q1 = (p1 - p2) / R`,  `R = 128 mu L / (pi d^4)` (laminar pipe flow)
/// `dp2/dt = beta_eff(p2) / V (q1 - q2)`, `V = pi d^2 L / 4`
pub struct Line {
    r: f64,
    v: f64,
    beta: f64,
    eps: f64,
    p0: f64,
}

impl Block for Line {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.p0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (p1, p2) = (io.u[0], io.x[0]);
        y[0] = (p1 - p2) / self.r;
        y[1] = p2;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (p1, q2, p2) = (io.u[0], io.u[1], io.x[0]);
        let q1 = (p1 - p2) / self.r;
        dx[0] = beta_eff(self.beta, self.eps, p2) / self.v * (q1 - q2);
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let length = p.positive("length", 1.0, "m", "line length")?;
    let d = p.positive("d", 0.01, "m", "inner diameter")?;
    let mu = p.positive("mu", 0.0128, "Pa s", "dynamic viscosity")?;
    let beta = p.positive("beta", 1.2e9, "Pa", "oil bulk modulus")?;
    let eps = p.number_in(
        "eps",
        0.0,
        (0.0, 1.0),
        "1",
        "volume fraction of entrained air",
    )?;
    let p0 = p.number("p0", 0.0, "Pa", "initial outlet pressure")?;
    let pi = std::f64::consts::PI;
    let r = 128.0 * mu * length / (pi * d.powi(4));
    let v = pi * d * d / 4.0 * length;
    let spec = BlockSpec::new()
        .input("p1", Quantity::Pressure, "inlet pressure")
        .input_lagged("q2", Quantity::Flow, "flow drawn at the outlet")
        .output("q1", Quantity::Flow, "flow entering at the inlet")
        .output("p2", Quantity::Pressure, "outlet pressure")
        .state("p2", Quantity::Pressure);
    Ok(Built::new(
        spec,
        Line {
            r,
            v,
            beta,
            eps,
            p0,
        },
    ))
}

pub const LINE: BlockKind = BlockKind {
    name: "line",
    category: "hydraulic",
    summary: "Hydraulic line: lumped laminar resistance and capacitance (p1, q2 -> q1, p2)",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn steady_drop_is_hagen_poiseuille() {
        let mut h = Harness::new(tk_build(&LINE, &[("p0", 1e6.into())]).unwrap());
        let q = 1e-4;
        // RC time constant: R V / beta; run long enough.
        let u = move |_t: f64| vec![1e6, q];
        h.run(2e-4, 1e-7, &u);
        let y = h.outputs(&u(0.0));
        let r = 128.0 * 0.0128 * 1.0 / (std::f64::consts::PI * 1e-8);
        assert!((y[0] - q).abs() < 1e-6 * q, "{}", y[0]);
        assert!((1e6 - y[1] - r * q).abs() < 1e-3 * r * q);
    }
}
