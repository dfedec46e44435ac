//! 2/2 on/off (solenoid) valve with switching delay and travel time.

use super::orifice::{edge_params, Law, OrificeLaw};
use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Pending delayed switchings kept at once (more are merged into the last one).
const QUEUE: usize = 8;
// Discrete-state layout.
const D_CMD: usize = 0; // delayed command in effect (0/1)
const D_SEEN: usize = 1; // last command received (0/1)
const D_LEN: usize = 2; // number of pending switchings
const D_Q: usize = 3; // pending switchings: (due time, value) pairs

/// 2/2 on/off valve (Ivliev et al.'s solenoid valves; docs/effects.md `valve_switching_delay`):
/// the command `s` (on when `s > 0.5`) takes effect `t_sw` later (pure delay, located by
/// zero crossings and kept in a small queue of pending switchings); the opening `x`
/// then follows with a first-order travel, `tau dx/dt = cmd(t - t_sw) - x`;
/// `A = a_leak + (area - a_leak) x`, `q = orifice(A, p1 - p2)` (shared orifice law).
///
/// Two zero crossings (command edge, end of delay); updated after every step to catch a
/// command present at t = 0.
pub struct OnOffValve {
    law: OrificeLaw,
    area: f64,
    a_leak: f64,
    tau: f64,
    t_sw: f64,
    s0: f64,
}

impl OnOffValve {
    /// Records a command edge seen at time `t`.
    fn receive(&self, t: f64, on: bool, d: &mut [f64]) {
        let v = if on { 1.0 } else { 0.0 };
        d[D_SEEN] = v;
        if self.t_sw <= 0.0 {
            d[D_CMD] = v;
            return;
        }
        let n = d[D_LEN] as usize;
        if n < QUEUE {
            d[D_Q + 2 * n] = t + self.t_sw;
            d[D_Q + 2 * n + 1] = v;
            d[D_LEN] = (n + 1) as f64;
        } else {
            // Queue full: the newest edge replaces the last pending one.
            d[D_Q + 2 * (QUEUE - 1)] = t + self.t_sw;
            d[D_Q + 2 * (QUEUE - 1) + 1] = v;
        }
    }

    /// Applies every pending switching due at or before `t`.
    fn mature(&self, t: f64, d: &mut [f64]) {
        let n = d[D_LEN] as usize;
        let mut k = 0;
        while k < n && d[D_Q + 2 * k] <= t + 1e-12 {
            d[D_CMD] = d[D_Q + 2 * k + 1];
            k += 1;
        }
        if k > 0 {
            for j in k..n {
                d[D_Q + 2 * (j - k)] = d[D_Q + 2 * j];
                d[D_Q + 2 * (j - k) + 1] = d[D_Q + 2 * j + 1];
            }
            d[D_LEN] = (n - k) as f64;
        }
    }
}

impl Block for OnOffValve {
    fn init(&self, x: &mut [f64], d: &mut [f64]) {
        x[0] = self.s0;
        d[D_CMD] = self.s0;
        d[D_SEEN] = self.s0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (p1, p2) = (io.u[1], io.u[2]);
        let x = io.x[0].clamp(0.0, 1.0);
        let a = self.a_leak + (self.area - self.a_leak) * x;
        y[0] = if a > 0.0 {
            self.law.flow(a, p1 - p2)
        } else {
            0.0
        };
        y[1] = x;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        dx[0] = (io.d[D_CMD] - io.x[0]) / self.tau;
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        // Positive while the command agrees with the last one received.
        g[0] = if io.d[D_SEEN] > 0.5 {
            io.u[0] - 0.5
        } else {
            0.5 - io.u[0]
        };
        // Negative until the oldest pending switching is due.
        g[1] = if io.d[D_LEN] >= 1.0 {
            io.t - io.d[D_Q]
        } else {
            -1.0
        };
    }
    fn on_zero_crossing(&mut self, k: usize, t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        match k {
            0 => {
                let on = u[0] > 0.5;
                if on != (d[D_SEEN] > 0.5) {
                    self.receive(t, on, d);
                }
            }
            _ => self.mature(t, d),
        }
    }
    fn update(&mut self, t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        let on = u[0] > 0.5;
        if on != (d[D_SEEN] > 0.5) {
            self.receive(t, on, d);
        }
        self.mature(t, d);
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let (cd, rho, dp_tr) = edge_params(p)?;
    let area = p.positive("area", 1e-5, "m^2", "area when open")?;
    let a_leak = p.number_in(
        "a_leak",
        0.0,
        (0.0, area),
        "m^2",
        "leakage area when closed",
    )?;
    let tau = p.positive("tau", 5e-3, "s", "travel time constant")?;
    let t_sw = p.non_negative("t_sw", 0.0, "s", "switching delay")?;
    let s0 = if p.flag("s0", false, "initially commanded open")? {
        1.0
    } else {
        0.0
    };
    let spec = BlockSpec::new()
        .input_lagged("s", Quantity::Signal, "command, open when > 0.5")
        .input("p1", Quantity::Pressure, "inlet pressure")
        .input("p2", Quantity::Pressure, "outlet pressure")
        .output("q", Quantity::Flow, "flow from inlet to outlet")
        .output("x", Quantity::Signal, "opening 0..1")
        .state("x", Quantity::Signal)
        .discrete_states(D_Q + 2 * QUEUE)
        .zero_crossings(2)
        .every_step();
    Ok(Built::new(
        spec,
        OnOffValve {
            law: OrificeLaw::new(cd, rho, dp_tr, Law::Turbulent),
            area,
            a_leak,
            tau,
            t_sw,
            s0,
        },
    ))
}

pub const ONOFF_VALVE: BlockKind = BlockKind {
    name: "onoff_valve",
    category: "hydraulic",
    summary: "2/2 on/off valve with switching delay t_sw and first-order travel",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn delayed_opening_and_closing() {
        let p = [("t_sw", 0.05.into()), ("tau", 5e-3.into())];
        let mut h = Harness::new(tk_build(&ONOFF_VALVE, &p).unwrap());
        let u = |t: f64| vec![if (0.1..0.3).contains(&t) { 1.0 } else { 0.0 }, 1e6, 0.0];
        let out = h.run(0.5, 1e-4, &u);
        let at = |t: f64| {
            out.iter()
                .find(|(ti, _)| *ti >= t - 1e-9)
                .unwrap()
                .1
                .clone()
        };
        assert_eq!(at(0.149)[1], 0.0);
        assert_eq!(at(0.149)[0], 0.0);
        let x = at(0.155)[1];
        let want = 1.0 - (-1.0_f64).exp();
        assert!((x - want).abs() < 0.02, "{x}");
        // Open: Bernoulli flow through the full area.
        let y = at(0.3);
        let bern = 0.67 * 1e-5 * (2.0 * 1e6_f64 / 850.0).sqrt();
        assert!((y[0] - bern).abs() < 1e-3 * bern);
        // Closing is delayed too.
        assert!(at(0.349)[1] > 0.999);
        assert!(at(0.4)[1] < 1e-3);
    }

    #[test]
    fn command_present_at_start_and_no_delay() {
        let mut h = Harness::new(tk_build(&ONOFF_VALVE, &[]).unwrap());
        h.run(0.05, 1e-4, &|_| vec![1.0, 1e6, 0.0]);
        assert!(h.outputs(&[1.0, 1e6, 0.0])[1] > 0.99);
        let h = Harness::new(tk_build(&ONOFF_VALVE, &[("s0", 1.0.into())]).unwrap());
        assert_eq!(h.outputs(&[1.0, 1e6, 0.0])[1], 1.0);
    }
}
