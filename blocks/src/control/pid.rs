//! PID controller.

use crate::signal::common::{limits, quantity, ratio_unit};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// PID controller on the error `e = r - y`, continuous or discrete.
///
/// ```text
/// e   = r - y, set to 0 when |e| <= dead_band
/// P   = kp e  (e >= 0),   kp_neg e  (e < 0)          direction-dependent gain (Ivliev et al.)
/// I   = ki * integral(e), clamped to [i_min, i_max]  (integrator clamp, Ivliev et al.)
/// D   = filtered de/dt = s / (tf s + 1) e
/// u   = clamp(P + I + kd D, u_min, u_max)
/// ```
///
/// Anti-windup by clamping (conditional integration): the integral stops while the
/// unclamped output is beyond a limit and `ki e` pushes it further, and while it sits at
/// its own clamp and `ki e` pushes outwards.
///
/// * `sample_time` = 0: continuous. States: the integral term `I` (in output units, only
///   when ki != 0) and the derivative filter state (only when kd != 0). With ki = kd = 0
///   the block has no state at all and `u = clamp(kp_dir (r - y), u_min, u_max)`: the
///   proportional controller of docs/reference_actuator.md.
/// * `sample_time` = T > 0: discrete, evaluated at t = 0, T, 2T, ... and held between
///   hits; backward-Euler integrator `I_k = I_{k-1} + ki T e_k`, filtered derivative
///   `D_k = (tf D_{k-1} + e_k - e_{k-1}) / (tf + T)` (tf = 0 gives the plain difference).
///   Discrete states `[u, I, D, e_prev]`.
///
/// Both filter states start at zero (an initial error gives a derivative kick). The
/// inputs are direct whenever the output depends on them at the same instant.
pub struct Pid {
    kp: f64,
    kp_neg: f64,
    ki: f64,
    kd: f64,
    tf: f64,
    u_min: f64,
    u_max: f64,
    i_min: f64,
    i_max: f64,
    dead_band: f64,
    ts: f64,
    /// Continuous state indices.
    xi: Option<usize>,
    xd: Option<usize>,
}

impl Pid {
    #[inline]
    fn error(&self, u: &[f64]) -> f64 {
        let e = u[0] - u[1];
        if e.abs() <= self.dead_band {
            0.0
        } else {
            e
        }
    }
    #[inline]
    fn prop(&self, e: f64) -> f64 {
        if e < 0.0 {
            self.kp_neg * e
        } else {
            self.kp * e
        }
    }
    /// Whether integrating `ki e` now would wind up, given the unclamped output `v` and
    /// the integral term `i`.
    #[inline]
    fn winding(&self, v: f64, i: f64, e: f64) -> bool {
        let push = self.ki * e;
        (push > 0.0 && (v > self.u_max || i >= self.i_max))
            || (push < 0.0 && (v < self.u_min || i <= self.i_min))
    }
    #[inline(always)]
    fn continuous_parts(&self, io: &Io) -> (f64, f64, f64) {
        let e = self.error(io.u);
        let i = self
            .xi
            .map_or(0.0, |k| io.x[k].clamp(self.i_min, self.i_max));
        let d = self.xd.map_or(0.0, |k| (e - io.x[k]) / self.tf);
        (e, i, self.prop(e) + i + self.kd * d)
    }
}

impl Block for Pid {
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = if self.ts > 0.0 {
            io.d[0]
        } else {
            let (_, _, v) = self.continuous_parts(io);
            v.clamp(self.u_min, self.u_max)
        };
    }

    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        if self.ts > 0.0 {
            return;
        }
        let (e, i, v) = self.continuous_parts(io);
        if let Some(k) = self.xi {
            dx[k] = if self.winding(v, i, e) {
                0.0
            } else {
                self.ki * e
            };
        }
        if let Some(k) = self.xd {
            dx[k] = (e - io.x[k]) / self.tf;
        }
    }

    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        if self.ts <= 0.0 {
            return;
        }
        let e = self.error(u);
        let p = self.prop(e);
        let i_prev = d[1];
        let dk = if self.kd != 0.0 {
            (self.tf * d[2] + e - d[3]) / (self.tf + self.ts)
        } else {
            0.0
        };
        let mut i = (i_prev + self.ki * self.ts * e).clamp(self.i_min, self.i_max);
        let mut v = p + i + self.kd * dk;
        if self.winding(v, i_prev, e) {
            i = i_prev;
            v = p + i + self.kd * dk;
        }
        d[0] = v.clamp(self.u_min, self.u_max);
        d[1] = i;
        d[2] = dk;
        d[3] = e;
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "position",
        "quantity of the reference and the measurement",
    )?;
    let out = quantity(p, "out", "voltage", "quantity of the command")?;
    let gain = ratio_unit(out, q);
    let kp = p.number("kp", 1.0, &gain, "proportional gain")?;
    let kp_neg = p.number(
        "kp_neg",
        kp,
        &gain,
        "proportional gain for e < 0 (default: kp)",
    )?;
    let ki = p.number("ki", 0.0, &format!("{gain}/s"), "integral gain")?;
    let kd = p.number("kd", 0.0, &format!("{gain} s"), "derivative gain")?;
    let tf = p.non_negative("tf", 1e-3, "s", "derivative filter time constant")?;
    let (u_min, u_max) = limits(
        p,
        ("u_min", "lower limit of the command (default: none)"),
        ("u_max", "upper limit of the command (default: none)"),
        out.si_unit(),
    )?;
    let (i_min, i_max) = limits(
        p,
        ("i_min", "lower limit of the integral term (default: none)"),
        ("i_max", "upper limit of the integral term (default: none)"),
        out.si_unit(),
    )?;
    let dead_band = p.non_negative("dead_band", 0.0, q.si_unit(), "error band with no action")?;
    let ts = p.non_negative("sample_time", 0.0, "s", "sample time (0 = continuous)")?;
    if ts == 0.0 && kd != 0.0 && tf == 0.0 {
        return Err(ParamError::new(
            "tf",
            "must be > 0 for a continuous derivative term (kd != 0)",
        ));
    }

    let mut spec = BlockSpec::new();
    let direct = if ts > 0.0 {
        kp != 0.0 || kp_neg != 0.0 || ki != 0.0 || kd != 0.0
    } else {
        kp != 0.0 || kp_neg != 0.0 || kd != 0.0
    };
    spec = if direct {
        spec.input("r", q, "reference").input("y", q, "measurement")
    } else {
        spec.input_lagged("r", q, "reference")
            .input_lagged("y", q, "measurement")
    };
    spec = spec.output("u", out, "command");
    let (mut xi, mut xd) = (None, None);
    if ts > 0.0 {
        spec = spec.discrete_states(4).sampled(ts);
    } else {
        let mut n = 0;
        if ki != 0.0 {
            spec = spec.state("integral", out);
            xi = Some(n);
            n += 1;
        }
        if kd != 0.0 {
            spec = spec.state("derivative_filter", q);
            xd = Some(n);
        }
    }
    Ok(Built::new(
        spec,
        Pid {
            kp,
            kp_neg,
            ki,
            kd,
            tf,
            u_min,
            u_max,
            i_min,
            i_max,
            dead_band,
            ts,
            xi,
            xd,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};

    fn kind() -> BlockKind {
        BlockKind {
            name: "pid",
            category: "control",
            summary: "",
            build,
        }
    }
    fn n(v: f64) -> ParamValue {
        ParamValue::Number(v)
    }

    #[test]
    fn proportional_controller_has_no_state_and_direct_inputs() {
        let b = testkit::build(
            &kind(),
            &[("kp", n(4000.0)), ("u_min", n(-10.0)), ("u_max", n(10.0))],
        )
        .unwrap();
        assert!(b.spec.states.is_empty());
        assert_eq!(b.spec.discrete_states, 0);
        assert!(b.spec.inputs.iter().all(|p| p.direct));
        assert_eq!(b.spec.inputs[0].name, "r");
        assert_eq!(b.spec.inputs[1].name, "y");
        assert_eq!(b.spec.outputs[0].name, "u");
        assert_eq!(
            b.spec.inputs[0].quantity,
            servoscope_engine::Quantity::Position
        );
        assert_eq!(
            b.spec.outputs[0].quantity,
            servoscope_engine::Quantity::Voltage
        );
        let h = Harness::new(b);
        assert!((h.outputs(&[1e-3, 0.0])[0] - 4.0).abs() < 1e-12);
        assert!((h.outputs(&[0.0, 5e-4])[0] + 2.0).abs() < 1e-12);
        assert_eq!(h.outputs(&[1.0, 0.0]), vec![10.0]);
        assert_eq!(h.outputs(&[-1.0, 0.0]), vec![-10.0]);
        // a step of the reference gives u = kp e at once
        let b = testkit::build(&kind(), &[("kp", n(3.0))]).unwrap();
        let mut h = Harness::new(b);
        let out = h.run(0.1, 1e-3, &|t| vec![if t >= 0.05 { 2.0 } else { 0.0 }, 0.5]);
        assert!((out[10].1[0] - 3.0 * -0.5).abs() < 1e-12);
        assert!((out.last().unwrap().1[0] - 3.0 * 1.5).abs() < 1e-12);
    }

    #[test]
    fn direction_dependent_gain_and_dead_band() {
        let b = testkit::build(
            &kind(),
            &[("kp", n(10.0)), ("kp_neg", n(7.0)), ("dead_band", n(0.1))],
        )
        .unwrap();
        let h = Harness::new(b);
        assert_eq!(h.outputs(&[1.0, 0.0]), vec![10.0]);
        assert_eq!(h.outputs(&[0.0, 1.0]), vec![-7.0]);
        assert_eq!(h.outputs(&[0.05, 0.0]), vec![0.0]);
    }

    #[test]
    fn pi_output_is_the_exact_ramp_for_constant_error() {
        let (kp, ki, e) = (2.0, 5.0, 0.3);
        let b = testkit::build(&kind(), &[("kp", n(kp)), ("ki", n(ki))]).unwrap();
        assert_eq!(b.spec.states.len(), 1);
        let mut h = Harness::new(b);
        for (t, y) in h.run(1.0, 1e-3, &|_| vec![e, 0.0]) {
            assert!((y[0] - (kp * e + ki * e * t)).abs() < 1e-9, "t={t}");
        }
    }

    #[test]
    fn pi_closed_loop_on_an_integrator_plant() {
        // plant dy/dt = u; PI u = kp e + ki int e; closed loop for a unit step reference:
        // y'' + kp y' + ki y = kp r' + ki r; with kp = 3, ki = 2: poles -1, -2, zero at -2/3
        // y(t) = 1 + e^{-t} - 2 e^{-2t}... solve: y = 1 + A e^{-t} + B e^{-2t},
        // y(0) = 0, y'(0+) = u(0+) = kp = 3 => A + B = -1, -A - 2B = 3 => B = -2, A = 1.
        let b = testkit::build(&kind(), &[("kp", n(3.0)), ("ki", n(2.0))]).unwrap();
        let pid = b.block;
        let mut x = [0.0f64; 2]; // [integral, plant y]
        let h = 1e-4;
        let f = |x: &[f64; 2]| -> [f64; 2] {
            let io = Io {
                t: 0.0,
                u: &[1.0, x[1]],
                x: &x[..1],
                d: &[],
            };
            let mut u = [0.0];
            pid.outputs(&io, &mut u);
            let mut dx = [0.0];
            pid.derivatives(&io, &mut dx);
            [dx[0], u[0]]
        };
        let mut t = 0.0;
        while t < 3.0 - 1e-12 {
            let k1 = f(&x);
            let k2 = f(&[x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
            let k3 = f(&[x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
            let k4 = f(&[x[0] + h * k3[0], x[1] + h * k3[1]]);
            for i in 0..2 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += h;
            let exact = 1.0 + (-t).exp() - 2.0 * (-2.0 * t).exp();
            assert!(
                (x[1] - exact).abs() < 1e-8,
                "t={t} y={} exact={exact}",
                x[1]
            );
        }
    }

    #[test]
    fn clamping_stops_the_integrator_while_saturated() {
        let b = testkit::build(
            &kind(),
            &[
                ("kp", n(1.0)),
                ("ki", n(10.0)),
                ("u_max", n(2.0)),
                ("u_min", n(-2.0)),
            ],
        )
        .unwrap();
        let mut h = Harness::new(b);
        // e = 1 for 1 s: unclamped u would reach 1 + 10 = 11; the integral stops at 1
        let out = h.run(1.0, 1e-3, &|_| vec![1.0, 0.0]);
        assert_eq!(out.last().unwrap().1[0], 2.0);
        assert!(
            (h.x[0] - 1.0).abs() < 2e-2,
            "integral wound up to {}",
            h.x[0]
        );
        // reversing the error leaves saturation at once (no wind-up to unwind)
        let y = h.outputs(&[0.0, 0.5]);
        assert!((y[0] - (1.0 * -0.5 + h.x[0])).abs() < 1e-12);
        assert!(y[0] < 2.0);
        // without clamping in the block the integral would have reached 10
    }

    #[test]
    fn discrete_pid_holds_between_hits() {
        let b = testkit::build(
            &kind(),
            &[("kp", n(2.0)), ("ki", n(10.0)), ("sample_time", n(0.01))],
        )
        .unwrap();
        assert!(b.spec.states.is_empty());
        let mut h = Harness::new(b);
        let out = h.run(0.05, 1e-3, &|t| vec![1.0 + t, 0.0]);
        // between hits at 0.01 and 0.02 the output is constant
        let seg: Vec<f64> = out
            .iter()
            .filter(|(t, _)| *t > 0.0105 && *t < 0.0195)
            .map(|(_, y)| y[0])
            .collect();
        assert!(seg.len() >= 8);
        assert!(seg.iter().all(|&v| v == seg[0]));
        // value from the hit at 0.01: e0 = 1, e1 = 1.01; I = 10 * 0.01 * (1 + 1.01)
        let expect = 2.0 * 1.01 + 10.0 * 0.01 * (1.0 + 1.01);
        assert!((seg[0] - expect).abs() < 1e-9, "{} vs {expect}", seg[0]);
    }

    #[test]
    fn rejects_bad_limits() {
        let e = testkit::build(&kind(), &[("u_min", n(1.0)), ("u_max", n(0.0))])
            .err()
            .unwrap();
        assert!(e.contains("u_min"), "{e}");
        assert!(testkit::build(&kind(), &[("kd", n(1.0)), ("tf", n(0.0))]).is_err());
    }
}
