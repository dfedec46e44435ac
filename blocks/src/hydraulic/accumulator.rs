//! Gas-charged (bladder/piston) accumulator.

use super::P_ATM;
use servoscope_engine::{
    Block, BlockKind, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity,
};

/// Gas-charged accumulator with a polytropic gas law (Hussain thesis ch. 6):
///
/// `(p + p_atm) V_gas^n = (p_pr + p_atm) V_g0^n`,  `V_gas = V_g0 - V_f`,  `dV_f/dt = q`
///
/// `p_pr` is the (gauge) precharge pressure at which the gas fills `V_g0`. Below the
/// precharge the accumulator is empty (`V_f < 0`): only the oil in the port remains,
/// `p = p_pr + beta V_f / v_port` (continuous at `V_f = 0`). The gas volume is floored at
/// `1e-6 V_g0` so the pressure stays finite.
pub struct Accumulator {
    v_g0: f64,
    p_pr: f64,
    n: f64,
    p_atm: f64,
    v_port: f64,
    beta: f64,
    vf0: f64,
}

impl Accumulator {
    /// Gauge pressure for the stored oil volume `vf`.
    #[inline]
    pub fn pressure(&self, vf: f64) -> f64 {
        if vf <= 0.0 {
            self.p_pr + self.beta * vf / self.v_port
        } else {
            let vg = (self.v_g0 - vf).max(1e-6 * self.v_g0);
            (self.p_pr + self.p_atm) * (self.v_g0 / vg).powf(self.n) - self.p_atm
        }
    }
}

impl Block for Accumulator {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.vf0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let v_f = io.x[0];
        y[0] = self.pressure(v_f);
        y[1] = v_f;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let q = io.u[0];
        dx[0] = q;
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let v_g0 = p.positive("v_gas", 1e-3, "m^3", "gas volume at the precharge pressure")?;
    let p_pr = p.non_negative("p_pr", 5e6, "Pa", "precharge pressure (gauge)")?;
    let n = p.number_in(
        "n",
        1.4,
        (1.0, 1.67),
        "1",
        "polytropic exponent (1 isothermal, 1.4 adiabatic)",
    )?;
    let p_atm = p.positive("p_atm", P_ATM, "Pa", "atmospheric pressure")?;
    let p0 = p.number("p0", p_pr, "Pa", "initial pressure (default: p_pr)")?;
    let v_port = p.positive("v_port", 1e-5, "m^3", "oil volume of the port")?;
    let beta = p.positive("beta", 1.2e9, "Pa", "oil bulk modulus")?;
    if p0 <= -p_atm {
        return Err(ParamError::new(
            "p0",
            format!("must be > -p_atm = {}, got {p0}", -p_atm),
        ));
    }
    let vf0 = if p0 >= p_pr {
        v_g0 * (1.0 - ((p_pr + p_atm) / (p0 + p_atm)).powf(1.0 / n))
    } else {
        (p0 - p_pr) * v_port / beta
    };
    let spec = BlockSpec::new()
        .input_lagged("q", Quantity::Flow, "flow into the accumulator")
        .output("p", Quantity::Pressure, "pressure (gauge)")
        .output("v_f", Quantity::Volume, "stored oil volume")
        .state("v_f", Quantity::Volume);
    Ok(Built::new(
        spec,
        Accumulator {
            v_g0,
            p_pr,
            n,
            p_atm,
            v_port,
            beta,
            vf0,
        },
    ))
}

pub const ACCUMULATOR: BlockKind = BlockKind {
    name: "accumulator",
    category: "hydraulic",
    summary: "Gas-charged accumulator, polytropic p V^n = const with precharge",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn follows_polytropic_law() {
        let mut h = Harness::new(tk_build(&ACCUMULATOR, &[]).unwrap());
        assert!((h.outputs(&[0.0])[0] - 5e6).abs() < 1e-6);
        let q = 1e-4;
        h.run(3.0, 1e-3, &move |_| vec![q]);
        let y = h.outputs(&[q]);
        let vf = q * 3.0;
        assert!((y[1] - vf).abs() < 1e-12);
        let want = (5e6 + P_ATM) * (1e-3 / (1e-3 - vf)).powf(1.4) - P_ATM;
        assert!((y[0] - want).abs() < 1e-9 * want, "{} vs {want}", y[0]);
        // p (V_gas)^n is conserved.
        let inv = |p: f64, vf: f64| (p + P_ATM) * (1e-3 - vf).powf(1.4);
        assert!((inv(y[0], vf) - inv(5e6, 0.0)).abs() < 1e-9 * inv(5e6, 0.0));
    }

    #[test]
    fn initial_pressure_and_isothermal() {
        let p = [("p0", 1e7.into()), ("n", 1.0.into()), ("p_pr", 4e6.into())];
        let h = Harness::new(tk_build(&ACCUMULATOR, &p).unwrap());
        let y = h.outputs(&[0.0]);
        assert!((y[0] - 1e7).abs() < 1e-3);
        // Boyle: (p+pa)(V0 - Vf) = (p_pr+pa) V0.
        assert!(((1e7 + P_ATM) * (1e-3 - y[1]) - (4e6 + P_ATM) * 1e-3).abs() < 1e-9);
        // Below precharge: empty, stiff oil only; continuous at zero.
        let h = Harness::new(tk_build(&ACCUMULATOR, &[("p0", 1e6.into())]).unwrap());
        let y = h.outputs(&[0.0]);
        assert!((y[0] - 1e6).abs() < 1e-3 && y[1] < 0.0);
        assert!(tk_build(&ACCUMULATOR, &[("v_gas", 0.0.into())]).is_err());
    }
}
