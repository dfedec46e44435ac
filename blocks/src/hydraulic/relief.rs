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
/// Ivliev et al.'s loader check valve: crack 0.3 bar, full open 1.2 bar; Hopsan
/// HydraulicCheckValve for the flow-coefficient form).
///
/// `dp = p1 - p2`; opening `s = smoothstep((dp - p_crack) / p_open)` (C1, 0 when closed,
/// 1 when fully open); flow coefficient `K = K_leak + (K_s - K_leak) s`;
/// `q = K dp / (dp^2 + dp_tr^2)^(1/4)` (the shared regularised orifice law, `K sqrt(dp)`
/// well above `dp_tr`). Reverse flow only through the leakage.
///
/// The valve is given either by its flow coefficient `k_s` (q = K_s sqrt(dp) fully open,
/// as catalogues and Hopsan give it) or by an area: `K_s = cd area sqrt(2/rho)`. The
/// spring sets `p_crack` (preload over seat area) and `p_open` (spring rate times the
/// full stroke over the seat area).
pub struct CheckValve {
    k_s: f64,
    k_leak: f64,
    p_crack: f64,
    p_open: f64,
    dp_tr: f64,
}

impl Block for CheckValve {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (p1, p2) = (io.u[0], io.u[1]);
        let dp = p1 - p2;
        let s = smoothstep((dp - self.p_crack) / self.p_open);
        let k = self.k_leak + (self.k_s - self.k_leak) * s;
        y[0] = if k > 0.0 {
            turbulent_flow(k, dp, self.dp_tr)
        } else {
            0.0
        };
    }
}

fn build_check(p: &Params) -> ParamResult<Built> {
    let (cd, rho, dp_tr) = edge_params(p)?;
    let law = OrificeLaw::new(cd, rho, dp_tr, Law::Turbulent);
    let area = p.positive("area", 1e-5, "m^2", "area fully open (unless k_s is given)")?;
    let k_s = p.positive(
        "k_s",
        law.k(area),
        "m^3/(s Pa^0.5)",
        "flow coefficient fully open, q = k_s sqrt(dp) (default: from area)",
    )?;
    let p_crack = p.non_negative("p_crack", 0.0, "Pa", "cracking pressure")?;
    let p_open = p.positive(
        "p_open",
        1e5,
        "Pa",
        "pressure rise above cracking to full opening (spring rate x stroke / seat area)",
    )?;
    let a_leak = p.number_in(
        "a_leak",
        0.0,
        (0.0, area),
        "m^2",
        "leakage area when closed",
    )?;
    let k_leak = p.number_in(
        "k_leak",
        law.k(a_leak) * k_s / law.k(area),
        (0.0, k_s),
        "m^3/(s Pa^0.5)",
        "leakage flow coefficient when closed (default: from a_leak)",
    )?;
    let spec = BlockSpec::new()
        .input("p1", Quantity::Pressure, "inlet pressure")
        .input("p2", Quantity::Pressure, "outlet pressure")
        .output("q", Quantity::Flow, "flow from inlet to outlet");
    Ok(Built::new(
        spec,
        CheckValve {
            k_s,
            k_leak,
            p_crack,
            p_open,
            dp_tr,
        },
    ))
}

pub const CHECK_VALVE: BlockKind = BlockKind {
    name: "check_valve",
    category: "hydraulic",
    summary: "Check valve (area or flow coefficient K_s) with cracking pressure and spring",
    build: build_check,
};

/// Dynamic pressure relief valve with first-order opening, after Hopsan's
/// `HydraulicPressureReliefValve` (docs/sources.md) written as a continuous ODE
/// (the TLM impedance terms vanish: `gamma = 1`, `b2 = 0`).
///
/// Flow coefficient `x0 = x0max xr`, `x0max = q_nom / sqrt(p_nom)`;
/// `Cs = sqrt(p_nom) / k_cs` (spring: pressure gain), `Cf = 1/(k_cf sqrt(p_nom))` (flow
/// forces); static opening `x_s = (p1 - p_max) / (Cs + max(p1 - p2, 0) Cf)`;
/// `tau dxr/dt = x_s/x0max - xr` with the lag's *output* limited to `0 <= xr <= 1` (a
/// limited integrator: it stops at a limit while the drive pushes outwards, and leaves
/// it as soon as the drive turns). Both corners are located events: per limit, the
/// event function is the distance to it while the opening is inside, and the drive
/// while the opening rests on it; arriving clamps the state onto the limit. So every
/// solver, and every sequence of communication points, meets the corners at the same
/// instants. The static opening itself is not clamped, so a large
/// overshoot opens the valve fast: from closed, full opening takes
/// `tau ln(a / (a - 1))` with `a = x_s/x0max > 1`.
/// `q = x0 dp / (dp^2 + dp_tr^2)^(1/4)` (the shared regularised orifice law with
/// K = x0). In steady state `q ~ x0 sqrt(dp)` with `x0 ~ (p1 - p_max)/(Cs + dp Cf)`:
/// closed below the cracking pressure `p_max`.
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
        let (p1, p2) = (io.u[0], io.u[1]);
        let xr = io.x[0].clamp(0.0, 1.0);
        y[0] = turbulent_flow(self.x0max * xr, p1 - p2, self.dp_tr);
        y[1] = xr;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let xr = io.x[0];
        let rate = self.drive(io.u, xr);
        let held = (xr >= 1.0 && rate > 0.0) || (xr <= 0.0 && rate < 0.0);
        dx[0] = if held { 0.0 } else { rate };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        let xr = io.x[0];
        let rate = self.drive(io.u, xr);
        g[SHUT] = if xr <= 0.0 { rate } else { xr };
        g[FULL] = if xr >= 1.0 { -rate } else { 1.0 - xr };
    }
    fn on_zero_crossing(&mut self, _k: usize, _t: f64, _u: &[f64], x: &mut [f64], _d: &mut [f64]) {
        x[0] = x[0].clamp(0.0, 1.0);
    }
}

/// Event functions of the opening's two limits.
const SHUT: usize = 0;
const FULL: usize = 1;

impl ReliefValve {
    /// `dxr/dt` of the unlimited lag.
    #[inline]
    fn drive(&self, u: &[f64], xr: f64) -> f64 {
        let (p1, p2) = (u[0], u[1]);
        let b1 = self.cs + (p1 - p2).max(0.0) * self.cf;
        let xs = (p1 - self.p_max) / b1;
        (xs / self.x0max - xr) / self.tau
    }
}

fn build_relief(p: &Params) -> ParamResult<Built> {
    let p_max = p.number("p_max", 2e7, "Pa", "cracking pressure")?;
    let tau = p.positive("tau", 1e-3, "s", "opening time constant")?;
    let k_cs = p.positive(
        "k_cs",
        1e-8,
        "m^3/(s Pa)",
        "spring characteristic (Hopsan k_cs)",
    )?;
    let k_cf = p.positive(
        "k_cf",
        1e-8,
        "m^3/(s Pa)",
        "flow-force characteristic (Hopsan k_cf)",
    )?;
    let q_nom = p.positive("q_nom", 0.01, "m^3/s", "nominal flow at p_nom, fully open")?;
    let p_nom = p.positive("p_nom", 7e6, "Pa", "nominal pressure drop")?;
    let dp_tr = p.positive(
        "dp_tr",
        1e3,
        "Pa",
        "pressure drop where the law turns from laminar to turbulent",
    )?;
    let xr0 = p.number_in("x0", 0.0, (0.0, 1.0), "1", "initial opening fraction")?;
    let sp = p_nom.sqrt();
    let spec = BlockSpec::new()
        .input(
            "p1",
            Quantity::Pressure,
            "pressure on the protected (high) side",
        )
        .input("p2", Quantity::Pressure, "pressure on the low side")
        .output("q", Quantity::Flow, "flow from the high to the low side")
        .output("xv", Quantity::Signal, "opening fraction 0..1")
        .state("xr", Quantity::Signal)
        .zero_crossings(2);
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
    fn check_valve_flow_coefficient_form() {
        let k_s = 2.5e-5;
        let p = [
            ("k_s", k_s.into()),
            ("p_crack", 1e5.into()),
            ("p_open", 2e5.into()),
        ];
        let h = Harness::new(tk_build(&CHECK_VALVE, &p).unwrap());
        // Fully open: q = K_s sqrt(dp) (the regularisation is 1e-6 relative at 5e5 Pa).
        let q = h.outputs(&[5e5, 0.0])[0];
        let want = k_s * 5e5_f64.sqrt();
        assert!((q - want).abs() < 1e-5 * want, "{q} vs {want}");
        // Half way up the spring: half the coefficient; below cracking: shut.
        let q = h.outputs(&[2e5, 0.0])[0];
        let want = 0.5 * k_s * 2e5_f64.sqrt();
        assert!((q - want).abs() < 1e-4 * want, "{q} vs {want}");
        assert_eq!(h.outputs(&[0.9e5, 0.0])[0], 0.0);
        // A leakage coefficient flows both ways when closed.
        let leaky = [("k_s", k_s.into()), ("k_leak", 1e-9.into())];
        let h = Harness::new(tk_build(&CHECK_VALVE, &leaky).unwrap());
        let q = h.outputs(&[0.0, 4e6])[0];
        assert!((q + 1e-9 * 2e3).abs() < 1e-6 * 2e-6, "{q}");
    }

    /// From closed with `a = x_s/x0max > 1`, the opening is `a (1 - exp(-t/tau))` until
    /// it reaches 1 at `t1 = tau ln(a/(a-1))`, and stays there (Hopsan limits the lag's
    /// output, not its input).
    #[test]
    fn relief_valve_limits_the_lag_output() {
        let (p1, tau) = (4e7, 1e-3);
        let sp = 7e6_f64.sqrt();
        let (cs, cf, x0max) = (sp / 1e-8, 1.0 / (1e-8 * sp), 0.01 / sp);
        let a = (p1 - 2e7) / (cs + p1 * cf) / x0max;
        assert!(a > 1.5, "{a}");
        let t1 = tau * (a / (a - 1.0)).ln();
        for t in [0.5 * t1, 0.9 * t1] {
            let mut h = Harness::new(tk_build(&RELIEF_VALVE, &[]).unwrap());
            h.run(t, 1e-7, &move |_| vec![p1, 0.0]);
            let frac = h.outputs(&[p1, 0.0])[1];
            let want = a * (1.0 - (-h.t / tau).exp());
            assert!((frac - want).abs() < 1e-5 * want, "{t}: {frac} vs {want}");
        }
        let mut h = Harness::new(tk_build(&RELIEF_VALVE, &[]).unwrap());
        h.run(1.2 * t1, 1e-7, &move |_| vec![p1, 0.0]);
        let y = h.outputs(&[p1, 0.0]);
        assert_eq!(y[1], 1.0);
        let q_full = x0max * p1.sqrt();
        assert!((y[0] - q_full).abs() < 1e-6 * q_full);
        // Clamping before the lag would still be at 1 - exp(-1.2 t1/tau) here.
        assert!(1.0 - (-1.2 * t1 / tau).exp() < 0.9);
        // When the pressure falls the valve closes at once from the limit.
        h.run(h.t + 1e-4, 1e-7, &|_| vec![1e7, 0.0]);
        assert!(h.outputs(&[1e7, 0.0])[1] < 0.95);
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
