//! Pressure-controlled valves: check valve and relief valve.

use super::orifice::{edge_params, turbulent_flow, Law, OrificeLaw};
use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// C1 smooth step on [0, 1]: `3 s^2 - 2 s^3`, 0 below, 1 above.
#[inline]
fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Regularised check valve with cracking pressure (Hussain thesis "check valve";
/// Ivliev et al.'s loader check valve: crack 0.3 bar, full open 1.2 bar).
///
/// `dp = p1 - p2`; opening `s = smoothstep((dp - p_crack) / p_open)` (C1, 0 when closed,
/// 1 when fully open); `A = a_leak + (area - a_leak) s`; `q = orifice(A, dp)` with the
/// shared regularised orifice law. Reverse flow only through `a_leak`.
///
/// Ports: inputs `p1` (inlet), `p2` (outlet) [Pa] (direct); output `q` [m^3/s] from 1 to 2.
/// Parameters: `cd` 0.67, `rho` 850, `dp_tr` 1e3 Pa, `area` 1e-5 m^2 (fully open, > 0),
/// `p_crack` 0 Pa (>= 0), `p_open` 1e5 Pa (rise above cracking to full opening, > 0),
/// `a_leak` 0 m^2 (closed leakage area, < area).
pub struct CheckValve {
    law: OrificeLaw,
    area: f64,
    a_leak: f64,
    p_crack: f64,
    p_open: f64,
}

impl Block for CheckValve {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let dp = io.u[0] - io.u[1];
        let s = smoothstep((dp - self.p_crack) / self.p_open);
        let a = self.a_leak + (self.area - self.a_leak) * s;
        y[0] = if a > 0.0 { self.law.flow(a, dp) } else { 0.0 };
    }
}

fn build_check(p: &Params) -> ParamResult<Built> {
    let (cd, rho, dp_tr) = edge_params(p)?;
    let area = p.positive("area", 1e-5)?;
    let p_crack = p.non_negative("p_crack", 0.0)?;
    let p_open = p.positive("p_open", 1e5)?;
    let a_leak = p.number_in("a_leak", 0.0, 0.0, area)?;
    let spec = BlockSpec::new()
        .input("p1", Quantity::Pressure)
        .input("p2", Quantity::Pressure)
        .output("q", Quantity::Flow);
    Ok(Built::new(
        spec,
        CheckValve {
            law: OrificeLaw::new(cd, rho, dp_tr, Law::Turbulent),
            area,
            a_leak,
            p_crack,
            p_open,
        },
    ))
}

pub const CHECK_VALVE: BlockKind = BlockKind {
    name: "check_valve",
    category: "hydraulic",
    summary: "Check valve with cracking pressure, smooth opening to full area",
    build: build_check,
};

/// Dynamic pressure relief valve with first-order opening, after Hopsan's
/// `HydraulicPressureReliefValve` (docs/sources.md) written as a continuous ODE
/// (the TLM impedance terms vanish: `gamma = 1`, `b2 = 0`).
///
/// Flow coefficient `x0 = x0max xr`, `x0max = q_nom / sqrt(p_nom)`;
/// `Cs = sqrt(p_nom) / k_cs` (spring: pressure gain), `Cf = 1/(k_cf sqrt(p_nom))` (flow
/// forces); static opening `x_s = clamp((p1 - p_max) / (Cs + max(p1 - p2, 0) Cf), 0, x0max)`;
/// `tau dxr/dt = x_s/x0max - xr`; `q = x0 dp / (dp^2 + dp_tr^2)^(1/4)` (the shared
/// regularised orifice law with K = x0). In steady state `q ~ x0 sqrt(dp)` with
/// `x0 ~ (p1 - p_max)/(Cs + dp Cf)`: closed below the cracking pressure `p_max`.
///
/// Ports: inputs `p1` (high-pressure side), `p2` (low side) [Pa] (direct); outputs `q`
/// [m^3/s] from 1 to 2, `xv` [1] (opening fraction 0..1 = x0/x0max). State `xr`.
/// Parameters (Hopsan names): `p_max` 2e7 Pa (cracking pressure), `tau` 1e-3 s (> 0),
/// `k_cs` 1e-8, `k_cf` 1e-8 (m^3/s)/Pa, `q_nom` 0.01 m^3/s, `p_nom` 7e6 Pa, `dp_tr`
/// 1e3 Pa, `x0` 0 (initial opening fraction).
pub struct ReliefValve {
    p_max: f64,
    tau: f64,
    cs: f64,
    cf: f64,
    x0max: f64,
    dp_tr: f64,
    xr0: f64,
}

impl Block for ReliefValve {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.xr0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let xr = io.x[0].clamp(0.0, 1.0);
        y[0] = turbulent_flow(self.x0max * xr, io.u[0] - io.u[1], self.dp_tr);
        y[1] = xr;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (p1, p2) = (io.u[0], io.u[1]);
        let b1 = self.cs + (p1 - p2).max(0.0) * self.cf;
        let xs = ((p1 - self.p_max) / b1).clamp(0.0, self.x0max);
        dx[0] = (xs / self.x0max - io.x[0]) / self.tau;
    }
}

fn build_relief(p: &Params) -> ParamResult<Built> {
    let p_max = p.number("p_max", 2e7)?;
    let tau = p.positive("tau", 1e-3)?;
    let k_cs = p.positive("k_cs", 1e-8)?;
    let k_cf = p.positive("k_cf", 1e-8)?;
    let q_nom = p.positive("q_nom", 0.01)?;
    let p_nom = p.positive("p_nom", 7e6)?;
    let dp_tr = p.positive("dp_tr", 1e3)?;
    let xr0 = p.number_in("x0", 0.0, 0.0, 1.0)?;
    let sp = p_nom.sqrt();
    let spec = BlockSpec::new()
        .input("p1", Quantity::Pressure)
        .input("p2", Quantity::Pressure)
        .output("q", Quantity::Flow)
        .output("xv", Quantity::Signal)
        .state("xr", Quantity::Signal);
    Ok(Built::new(
        spec,
        ReliefValve {
            p_max,
            tau,
            cs: sp / k_cs,
            cf: 1.0 / (k_cf * sp),
            x0max: q_nom / sp,
            dp_tr,
            xr0,
        },
    ))
}

pub const RELIEF_VALVE: BlockKind = BlockKind {
    name: "relief_valve",
    category: "hydraulic",
    summary: "Pressure relief valve (Hopsan-style): cracking pressure, pressure gain, first-order opening",
    build: build_relief,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn check_valve_cracks() {
        let p = [("p_crack", 3e4.into()), ("p_open", 9e4.into())];
        let h = Harness::new(tk_build(&CHECK_VALVE, &p).unwrap());
        assert_eq!(h.outputs(&[2e4, 0.0])[0], 0.0);
        assert_eq!(h.outputs(&[0.0, 5e5])[0], 0.0);
        let partly = h.outputs(&[7.5e4, 0.0])[0];
        let full = h.outputs(&[5e5, 0.0])[0];
        let bern = 0.67 * 1e-5 * (2.0 * 5e5_f64 / 850.0).sqrt();
        assert!((full - bern).abs() < 1e-5 * bern);
        let bern_half = 0.5 * 0.67 * 1e-5 * (2.0 * 7.5e4_f64 / 850.0).sqrt();
        assert!(
            (partly - bern_half).abs() < 1e-3 * bern_half,
            "{partly} {bern_half}"
        );
        // Default: no cracking pressure, opens with any forward dp.
        let h = Harness::new(tk_build(&CHECK_VALVE, &[]).unwrap());
        assert!(h.outputs(&[1e3, 0.0])[0] > 0.0);
        assert_eq!(h.outputs(&[0.0, 1e3])[0], 0.0);
    }

    #[test]
    fn relief_valve_opens_at_cracking_pressure() {
        let run = |p1: f64| {
            let mut h = Harness::new(tk_build(&RELIEF_VALVE, &[]).unwrap());
            h.run(0.02, 1e-5, &move |_| vec![p1, 0.0]);
            h.outputs(&[p1, 0.0])
        };
        let below = run(1.99e7);
        assert_eq!(below[0], 0.0);
        assert_eq!(below[1], 0.0);
        let above = run(2.1e7);
        let sp = 7e6_f64.sqrt();
        let (cs, cf) = (sp / 1e-8, 1.0 / (1e-8 * sp));
        let x0 = 1e6 / (cs + 2.1e7 * cf);
        let want = x0 * 2.1e7_f64.sqrt();
        assert!(
            (above[0] - want).abs() < 1e-4 * want,
            "{} vs {want}",
            above[0]
        );
        // More pressure, more flow; fully open caps it at q_nom sqrt(dp/p_nom).
        let far = run(2e9);
        assert!(far[1] > 0.999 && far[1] <= 1.0);
    }

    #[test]
    fn relief_valve_first_order_opening() {
        let mut h = Harness::new(tk_build(&RELIEF_VALVE, &[]).unwrap());
        h.run(1e-3, 1e-6, &|_| vec![2.1e7, 0.0]);
        let frac = h.outputs(&[2.1e7, 0.0])[1];
        let sp = 7e6_f64.sqrt();
        let target = 1e6 / (sp / 1e-8 + 2.1e7 / (1e-8 * sp)) / (0.01 / sp);
        let want = target * (1.0 - (-1.0_f64).exp());
        assert!((frac - want).abs() < 1e-6 * want, "{frac} vs {want}");
    }
}
