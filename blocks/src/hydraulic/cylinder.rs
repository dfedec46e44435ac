//! Double-acting cylinder with its two chambers.

use super::beta_eff;
use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Double-acting cylinder: two compressible chambers and the piston's hydraulic force
/// (docs/reference_actuator.md; Hussain thesis ch. 3; Hopsan HydraulicCylinderC).
///
/// `dpa/dt = beta_eff(pa) / max(v0a + ap x, v_min) (qa - Q_l - ap v)`
/// `dpb/dt = beta_eff(pb) / max(v0b - ab x, v_min) (qb + Q_l + ab v)`
/// `Q_l = c_l (pa - pb)` (docs/effects.md `piston_leakage`), `beta_eff` from its
/// `air_entrainment` (equal to `beta` when `eps = 0`), `f = ap pa - ab pb`.
///
/// Cavitation: the pressures the chambers show (outputs, force, leakage) are floored at
/// `p_min`; below it the state keeps integrating the net outflow and stands for the
/// vapour volume `V (p_min - p) / beta` that must refill before the pressure rises
/// again. This reproduces Hopsan's cylinder, whose ports never go below 0 absolute.
pub struct Cylinder {
    ap: f64,
    ab: f64,
    v0a: f64,
    v0b: f64,
    beta: f64,
    p0a: f64,
    p0b: f64,
    c_l: f64,
    eps: f64,
    v_min: f64,
    p_min: f64,
}

impl Block for Cylinder {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.p0a;
        x[1] = self.p0b;
    }

    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (pa, pb) = (io.x[0].max(self.p_min), io.x[1].max(self.p_min));
        y[0] = pa;
        y[1] = pb;
        y[2] = self.ap * pa - self.ab * pb;
    }

    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (qa, qb, v, x) = (io.u[0], io.u[1], io.u[2], io.u[3]);
        let (pa, pb) = (io.x[0].max(self.p_min), io.x[1].max(self.p_min));
        let q_l = self.c_l * (pa - pb);
        let va = (self.v0a + self.ap * x).max(self.v_min);
        let vb = (self.v0b - self.ab * x).max(self.v_min);
        dx[0] = beta_eff(self.beta, self.eps, pa) / va * (qa - q_l - self.ap * v);
        dx[1] = beta_eff(self.beta, self.eps, pb) / vb * (qb + q_l + self.ab * v);
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let ap = p.positive("ap", 1.3e-3, "m^2", "piston area, side A")?;
    let ab = p.positive("ab", ap, "m^2", "piston area, side B (default: ap)")?;
    let v0a = p.positive(
        "v0a",
        8e-5,
        "m^3",
        "chamber A volume at x = 0, dead volume included",
    )?;
    let v0b = p.positive(
        "v0b",
        8e-5,
        "m^3",
        "chamber B volume at x = 0, dead volume included",
    )?;
    let beta = p.positive("beta", 1.2e9, "Pa", "oil bulk modulus")?;
    let p0a = p.number("p0a", 0.0, "Pa", "initial pressure in chamber A")?;
    let p0b = p.number("p0b", 0.0, "Pa", "initial pressure in chamber B")?;
    let c_l = p.non_negative("c_l", 0.0, "m^3/(s Pa)", "leakage across the piston")?;
    let eps = p.number_in(
        "eps",
        0.0,
        (0.0, 1.0),
        "1",
        "volume fraction of entrained air",
    )?;
    let v_min = p.positive("v_min", 1e-7, "m^3", "floor of a chamber volume")?;
    let p_min = p.number(
        "p_min",
        -1e30,
        "Pa",
        "cavitation floor of the chamber pressures (<= -1e30: none)",
    )?;
    let spec = BlockSpec::new()
        .input_lagged("qa", Quantity::Flow, "flow into chamber A")
        .input_lagged("qb", Quantity::Flow, "flow into chamber B")
        .input_lagged(
            "v",
            Quantity::Velocity,
            "rod velocity, positive extending A",
        )
        .input_lagged(
            "x",
            Quantity::Position,
            "rod position, positive extending A",
        )
        .output("pa", Quantity::Pressure, "pressure in chamber A")
        .output("pb", Quantity::Pressure, "pressure in chamber B")
        .output(
            "f",
            Quantity::Force,
            "hydraulic force on the piston, ap pa - ab pb",
        )
        .state("pa", Quantity::Pressure)
        .state("pb", Quantity::Pressure);
    Ok(Built::new(
        spec,
        Cylinder {
            ap,
            ab,
            v0a,
            v0b,
            beta,
            p0a,
            p0b,
            c_l,
            eps,
            v_min,
            p_min,
        },
    ))
}

pub const CYLINDER: BlockKind = BlockKind {
    name: "cylinder",
    category: "hydraulic",
    summary:
        "Double-acting cylinder: two compressible chambers, leakage, air; outputs pa, pb, force",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};
    use servoscope_engine::Io;

    fn deriv(h: &Harness, u: &[f64], x: &[f64]) -> Vec<f64> {
        let mut dx = vec![0.0; 2];
        h.built.block.derivatives(
            &Io {
                t: 0.0,
                u,
                x,
                d: &[],
            },
            &mut dx,
        );
        dx
    }

    #[test]
    fn chamber_rates_and_force() {
        let h =
            Harness::new(tk_build(&CYLINDER, &[("p0a", 3e6.into()), ("p0b", 1e6.into())]).unwrap());
        let y = h.outputs(&[0.0; 4]);
        assert_eq!(y, vec![3e6, 1e6, 1.3e-3 * 2e6]);
        // Blocked piston, constant inflow: dp/dt = beta q / V.
        let d = deriv(&h, &[1e-5, -2e-5, 0.0, 0.0], &[3e6, 1e6]);
        assert!((d[0] - 1.2e9 * 1e-5 / 8e-5).abs() < 1e-6);
        assert!((d[1] + 1.2e9 * 2e-5 / 8e-5).abs() < 1e-6);
        // Stroke-dependent volume.
        let d = deriv(&h, &[1e-5, 1e-5, 0.0, 0.01], &[3e6, 1e6]);
        assert!((d[0] - 1.2e9 * 1e-5 / (8e-5 + 1.3e-5)).abs() < 1e-6);
        assert!((d[1] - 1.2e9 * 1e-5 / (8e-5 - 1.3e-5)).abs() < 1e-6);
        // v = q / A holds both pressures.
        let q = 1e-4;
        let d = deriv(&h, &[q, -q, q / 1.3e-3, 0.0], &[3e6, 1e6]);
        assert!(d[0].abs() < 1e-6 && d[1].abs() < 1e-6, "{d:?}");
    }

    #[test]
    fn pressure_rise_at_constant_flow() {
        let mut h = Harness::new(tk_build(&CYLINDER, &[]).unwrap());
        h.run(1e-3, 1e-5, &|_| vec![1e-6, 0.0, 0.0, 0.0]);
        let pa = h.outputs(&[0.0; 4])[0];
        let want = 1.2e9 * 1e-6 * 1e-3 / 8e-5;
        assert!((pa - want).abs() < 1e-6 * want);
    }

    #[test]
    fn leakage_and_air() {
        let h = Harness::new(tk_build(&CYLINDER, &[("c_l", 1e-12.into())]).unwrap());
        let d = deriv(&h, &[0.0; 4], &[5e6, 1e6]);
        let ql = 1e-12 * 4e6;
        assert!((d[0] + 1.2e9 * ql / 8e-5).abs() < 1e-6);
        assert!((d[1] - 1.2e9 * ql / 8e-5).abs() < 1e-6);
        let h = Harness::new(tk_build(&CYLINDER, &[("eps", 0.01.into())]).unwrap());
        let d = deriv(&h, &[1e-6, 0.0, 0.0, 0.0], &[0.0, 0.0]);
        let be = 1.2e9 / (1.0 + 0.01 * 1.2e9 / (1.4 * 101325.0));
        assert!((d[0] - be * 1e-6 / 8e-5).abs() < 1e-9 * d[0]);
    }

    #[test]
    fn volume_floor_keeps_it_finite() {
        let h = Harness::new(tk_build(&CYLINDER, &[]).unwrap());
        let d = deriv(&h, &[1e-5, 1e-5, 0.0, 0.2], &[0.0, 0.0]);
        assert!(d.iter().all(|v| v.is_finite()));
        assert!((d[1] - 1.2e9 * 1e-5 / 1e-7).abs() < 1e-3 * d[1]);
    }

    #[test]
    fn cavitation_floor_keeps_the_vapour_volume() {
        let mut h = Harness::new(tk_build(&CYLINDER, &[("p_min", 0.0.into())]).unwrap());
        // Below the floor the chamber shows p_min (outputs and force) ...
        h.x = vec![-2e5, 1e6];
        assert_eq!(h.outputs(&[0.0; 4]), vec![0.0, 1e6, -1.3e-3 * 1e6]);
        // ... while the state keeps the vapour volume: outflow deepens it at the rate of
        // the floored pressure's bulk modulus, and inflow must refill it first.
        let d = deriv(&h, &[-1e-5, 0.0, 0.0, 0.0], &[-2e5, 1e6]);
        assert!((d[0] + 1.2e9 * 1e-5 / 8e-5).abs() < 1e-6);
        h.x = vec![-2e4, 1e6];
        h.run(1e-3, 1e-5, &|_| vec![1e-5, 0.0, 0.0, 0.0]);
        let refill = 2e4 * 8e-5 / 1.2e9; // m^3 of vapour
        let want = 1.2e9 * (1e-5 * 1e-3 - refill) / 8e-5;
        let pa = h.outputs(&[0.0; 4])[0];
        assert!((pa - want).abs() < 1e-6 * want, "{pa} vs {want}");
        // Without p_min nothing changes.
        let mut free = Harness::new(tk_build(&CYLINDER, &[]).unwrap());
        free.x = vec![-2e5, 0.0];
        assert_eq!(free.outputs(&[0.0; 4])[0], -2e5);
    }

    #[test]
    fn validation() {
        assert!(tk_build(&CYLINDER, &[("ap", 0.0.into())]).is_err());
        assert!(tk_build(&CYLINDER, &[("v0a", (-1e-5).into())]).is_err());
        assert!(tk_build(&CYLINDER, &[("c_l", (-1.0).into())]).is_err());
    }
}
