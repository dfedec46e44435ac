//! Direct-drive-valve spool dynamics.

use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// DDV spool: linear force motor with a first-order lag driving a second-order spool
/// (Hussain thesis eq. 2.2; docs/reference_actuator.md):
///
/// `xv(s)/u(s) = Kfs wn^2 / ((tau_p s + 1)(s^2 + 2 zeta wn s + wn^2))`
///
/// State-space form (states `f` [m] force-motor output in spool metres, `xv` [m], `vs`
/// [m/s] spool velocity):
///
/// `tau_p df/dt = Kfs u - f`, `dxv/dt = vs`, `dvs/dt = wn^2 (f - xv) - 2 zeta wn vs`.
///
/// With `tau_p = 0` the lag is dropped (`f = Kfs u`, two states). With `v_max > 0` the
/// spool rate is limited (docs/effects.md `spool_rate_limit`): `vs` becomes a limited integrator,
/// `dxv/dt = clamp(vs, -v_max, v_max)` and `dvs/dt = 0` while `|vs| >= v_max` and the
/// acceleration pushes further out (anti-windup).
pub struct DdvSpool {
    kfs: f64,
    wn: f64,
    zeta: f64,
    tau_p: f64,
    v_max: f64,
}

impl DdvSpool {
    /// Index of `xv` in the state vector.
    #[inline]
    fn ix(&self) -> usize {
        if self.tau_p > 0.0 {
            1
        } else {
            0
        }
    }
}

impl Block for DdvSpool {
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[self.ix()];
    }

    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let u = io.u[0];
        let target = self.kfs * u;
        let i = self.ix();
        let f = if i == 1 {
            dx[0] = (target - io.x[0]) / self.tau_p;
            io.x[0]
        } else {
            target
        };
        let xv = io.x[i];
        let vs = io.x[i + 1];
        let acc = self.wn * self.wn * (f - xv) - 2.0 * self.zeta * self.wn * vs;
        if self.v_max > 0.0 {
            dx[i] = vs.clamp(-self.v_max, self.v_max);
            let wound_up = (vs >= self.v_max && acc > 0.0) || (vs <= -self.v_max && acc < 0.0);
            dx[i + 1] = if wound_up { 0.0 } else { acc };
        } else {
            dx[i] = vs;
            dx[i + 1] = acc;
        }
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let two_pi = 2.0 * std::f64::consts::PI;
    let kfs = p.number(
        "kfs",
        5e-5,
        "m/V",
        "static gain from drive voltage to spool position",
    )?;
    let wn = p.positive("wn", two_pi * 25.0, "rad/s", "spool natural frequency")?;
    let zeta = p.non_negative("zeta", 0.7, "1", "spool damping ratio")?;
    let tau_p = p.non_negative(
        "tau_p",
        1.0 / (two_pi * 40.0),
        "s",
        "force-motor time constant (0 = no lag)",
    )?;
    let v_max = p.non_negative("v_max", 0.0, "m/s", "spool rate limit (0 = none)")?;
    let mut spec = BlockSpec::new()
        .input_lagged("u", Quantity::Voltage, "force-motor drive voltage")
        .output("xv", Quantity::Position, "spool position");
    if tau_p > 0.0 {
        spec = spec.state("f", Quantity::Position);
    }
    spec = spec
        .state("xv", Quantity::Position)
        .state("vs", Quantity::Velocity);
    Ok(Built::new(
        spec,
        DdvSpool {
            kfs,
            wn,
            zeta,
            tau_p,
            v_max,
        },
    ))
}

pub const DDV_SPOOL: BlockKind = BlockKind {
    name: "ddv_spool",
    category: "hydraulic",
    summary: "DDV spool: force-motor lag and 2nd-order spool, xv/u = Kfs wn^2/((tau_p s+1)(s^2+2 zeta wn s+wn^2))",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    const WN: f64 = 2.0 * std::f64::consts::PI * 25.0;
    const ZETA: f64 = 0.7;

    /// Analytic unit-step response of wn^2/(s^2 + 2 zeta wn s + wn^2), zeta < 1.
    fn step2(t: f64) -> f64 {
        let wd = WN * (1.0 - ZETA * ZETA).sqrt();
        1.0 - (-ZETA * WN * t).exp()
            * ((wd * t).cos() + ZETA / (1.0 - ZETA * ZETA).sqrt() * (wd * t).sin())
    }

    #[test]
    fn dc_gain() {
        let mut h = Harness::new(tk_build(&DDV_SPOOL, &[]).unwrap());
        assert_eq!(h.built.spec.states.len(), 3);
        assert!(!h.built.spec.inputs[0].direct);
        h.run(0.5, 1e-4, &|_| vec![10.0]);
        let xv = h.outputs(&[10.0])[0];
        assert!((xv - 5e-4).abs() < 1e-9, "{xv}");
    }

    #[test]
    fn second_order_step_is_analytic() {
        let b = tk_build(&DDV_SPOOL, &[("tau_p", 0.0.into())]).unwrap();
        assert_eq!(b.spec.states.len(), 2);
        let mut h = Harness::new(b);
        let out = h.run(0.1, 1e-5, &|_| vec![2.0]);
        let mut worst: f64 = 0.0;
        for (t, y) in &out {
            worst = worst.max((y[0] - 1e-4 * step2(*t)).abs());
        }
        assert!(worst < 1e-10, "max error {worst}");
        // It does overshoot (zeta = 0.7: 4.6 %).
        let peak = out.iter().map(|(_, y)| y[0]).fold(0.0, f64::max);
        assert!(
            (peak / 1e-4 - 1.0 - (-ZETA * std::f64::consts::PI / (1.0 - ZETA * ZETA).sqrt()).exp())
                .abs()
                < 1e-4
        );
    }

    #[test]
    fn third_order_step_is_lagged_second_order() {
        // y3 = first-order lag applied to the analytic y2: y3(t) = int_0^t e^{-(t-s)/tau}/tau y2(s) ds,
        // evaluated by Simpson's rule, independently of the block's state space.
        let tau = 1.0 / (2.0 * std::f64::consts::PI * 40.0);
        let y3 = |t: f64| {
            let n = 2000;
            let h = t / n as f64;
            let f = |s: f64| (-(t - s) / tau).exp() / tau * step2(s);
            let mut acc = f(0.0) + f(t);
            for k in 1..n {
                acc += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
            }
            acc * h / 3.0
        };
        let mut h = Harness::new(tk_build(&DDV_SPOOL, &[]).unwrap());
        let out = h.run(0.08, 1e-5, &|_| vec![1.0]);
        for (t, y) in out.iter().step_by(500) {
            let want = 5e-5 * y3(*t);
            assert!((y[0] - want).abs() < 1e-10, "t {t}: {} vs {want}", y[0]);
        }
    }

    #[test]
    fn rate_limit() {
        let v_max = 0.02;
        let mut h = Harness::new(tk_build(&DDV_SPOOL, &[("v_max", v_max.into())]).unwrap());
        let dt = 1e-5;
        let out = h.run(0.3, dt, &|_| vec![10.0]);
        let mut prev = 0.0;
        let mut vmax_seen: f64 = 0.0;
        for (_, y) in &out {
            vmax_seen = vmax_seen.max((y[0] - prev).abs() / dt);
            prev = y[0];
        }
        assert!(vmax_seen <= v_max * (1.0 + 1e-9), "{vmax_seen}");
        assert!(vmax_seen > 0.99 * v_max);
        // Unlimited it would have been faster; limited it still settles at the DC gain.
        assert!((out.last().unwrap().1[0] - 5e-4).abs() < 1e-7);
    }

    #[test]
    fn rejects_negative_damping() {
        assert!(tk_build(&DDV_SPOOL, &[("zeta", (-0.1).into())]).is_err());
        assert!(tk_build(&DDV_SPOOL, &[("wn", 0.0.into())]).is_err());
    }
}
