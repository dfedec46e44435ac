//! Delays and sampling: transport delay, zero-order hold, unit delay, memory.

use super::common::quantity;
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// Transport (pure time) delay, `y(t) = u(t - delay)`: the `control_delay` effect of
/// docs/effects.md (valve command reaching the valve T_d later).
///
/// With `delay` = 0 it is a passthrough (direct feedthrough, no history). With
/// `delay` > 0 it runs `EveryStep`: `update` appends `(t, u)` to a ring buffer of
/// `max_samples` entries, preallocated at build time (the oldest samples are overwritten
/// when it is full), and `outputs` interpolates `u(t - delay)` linearly in that history.
/// Before the first recorded time plus `delay` the output holds the first recorded
/// value; before anything is recorded it is `initial`. The input is then lagged (it does
/// not enter the outputs at the same instant). A repeated time replaces the last sample;
/// a time going backwards (a restarted run) clears the history.
pub struct TransportDelay {
    delay: f64,
    initial: f64,
    buf: Vec<(f64, f64)>,
    head: usize,
    len: usize,
}

impl TransportDelay {
    #[inline]
    fn at(&self, i: usize) -> (f64, f64) {
        self.buf[(self.head + i) % self.buf.len()]
    }

    fn delayed(&self, tq: f64) -> f64 {
        if self.len == 0 {
            return self.initial;
        }
        let (t_first, u_first) = self.at(0);
        if tq <= t_first {
            return u_first;
        }
        let (t_last, u_last) = self.at(self.len - 1);
        if tq >= t_last {
            return u_last;
        }
        // first logical index with time > tq (exists, and is >= 1)
        let (mut lo, mut hi) = (0usize, self.len - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.at(mid).0 > tq {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        let (t1, u1) = self.at(lo);
        let (t0, u0) = self.at(lo - 1);
        if t1 > t0 {
            u0 + (tq - t0) / (t1 - t0) * (u1 - u0)
        } else {
            u1
        }
    }
}

impl Block for TransportDelay {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = if self.delay == 0.0 {
            io.u[0]
        } else {
            self.delayed(io.t - self.delay)
        };
    }

    fn update(&mut self, t: f64, u: &[f64], _x: &mut [f64], _d: &mut [f64]) {
        if self.delay == 0.0 || self.buf.is_empty() {
            return;
        }
        let cap = self.buf.len();
        if self.len > 0 {
            let last = (self.head + self.len - 1) % cap;
            let t_last = self.buf[last].0;
            if t == t_last {
                self.buf[last].1 = u[0];
                return;
            }
            if t < t_last {
                self.head = 0;
                self.len = 0;
            }
        }
        if self.len < cap {
            let i = (self.head + self.len) % cap;
            self.buf[i] = (t, u[0]);
            self.len += 1;
        } else {
            self.buf[self.head] = (t, u[0]);
            self.head = (self.head + 1) % cap;
        }
    }
}

pub fn build_transport_delay(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let delay = p.non_negative("delay", 0.0, "s", "time delay")?;
    let max_samples = p.count("max_samples", 100_000, 2, "samples of history kept")?;
    let initial = p.number(
        "initial",
        0.0,
        q.si_unit(),
        "output before anything is recorded",
    )?;
    let (spec, cap) = if delay == 0.0 {
        (BlockSpec::new().input("u", q, "input"), 0)
    } else {
        (
            BlockSpec::new().input_lagged("u", q, "input").every_step(),
            max_samples,
        )
    };
    Ok(Built::new(
        spec.output("y", q, "the input delay seconds ago"),
        TransportDelay {
            delay,
            initial,
            buf: vec![(0.0, 0.0); cap],
            head: 0,
            len: 0,
        },
    ))
}

/// Zero-order hold: samples `u` at t = 0, T, 2T, ... and holds it, `y = u(kT)` for
/// `kT <= t < (k+1)T`. The output at a hit is the input at that hit (direct input).
/// Held value in `d[0]`.
pub struct Zoh;

impl Block for Zoh {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = u[0];
    }
}

pub fn build_zoh(p: &Params) -> ParamResult<Built> {
    let ts = p.positive("sample_time", 1e-3, "s", "sample time")?;
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", q, "the input at the last sample hit")
            .discrete_states(1)
            .sampled(ts),
        Zoh,
    ))
}

/// Unit delay `y(k) = u(k-1)` at sample time T (`z^-1`), `y(0) = x0`. Discrete states
/// `[y, u(k-1)]`; the input only enters the update (lagged).
pub struct UnitDelay {
    x0: f64,
}

impl Block for UnitDelay {
    fn init(&self, _x: &mut [f64], d: &mut [f64]) {
        d[0] = self.x0;
        d[1] = self.x0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = d[1];
        d[1] = u[0];
    }
}

pub fn build_unit_delay(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let ts = p.positive("sample_time", 1e-3, "s", "sample time")?;
    let x0 = p.number("x0", 0.0, q.si_unit(), "output before the first hit")?;
    Ok(Built::new(
        BlockSpec::new()
            .input_lagged("u", q, "input")
            .output("y", q, "the input one sample earlier")
            .discrete_states(2)
            .sampled(ts),
        UnitDelay { x0 },
    ))
}

/// Memory: `y` = the input at the last accepted solver step (`x0` before the first);
/// breaks algebraic loops like Simulink's Memory block. Runs `EveryStep`, input lagged.
pub struct Memory {
    x0: f64,
}

impl Block for Memory {
    fn init(&self, _x: &mut [f64], d: &mut [f64]) {
        d[0] = self.x0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = u[0];
    }
}

pub fn build_memory(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let x0 = p.number("x0", 0.0, q.si_unit(), "output before the first step")?;
    if !x0.is_finite() {
        return Err(ParamError::new("x0", "must be finite"));
    }
    Ok(Built::new(
        BlockSpec::new()
            .input_lagged("u", q, "input")
            .output("y", q, "the input at the last accepted step")
            .discrete_states(1)
            .every_step(),
        Memory { x0 },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};
    use std::f64::consts::TAU;

    fn kind(build: servoscope_engine::registry::BuildFn) -> BlockKind {
        BlockKind {
            name: "t",
            category: "signal",
            summary: "",
            build,
        }
    }

    #[test]
    fn transport_delay_reproduces_a_delayed_sine() {
        let td = 0.0123;
        let b = testkit::build(
            &kind(build_transport_delay),
            &[("delay", ParamValue::Number(td))],
        )
        .unwrap();
        assert!(!b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        let f = 5.0;
        let u = move |t: f64| vec![(TAU * f * t).sin()];
        let out = h.run(1.0, 1e-4, &u);
        let mut worst: f64 = 0.0;
        for (t, y) in &out {
            let expect = if *t < td {
                0.0
            } else {
                (TAU * f * (t - td)).sin()
            };
            worst = worst.max((y[0] - expect).abs());
        }
        // linear interpolation error ~ (omega h)^2 / 8 plus the first-sample hold
        assert!(worst < 5e-3, "worst {worst}");
        // at t well past the delay the match is much tighter
        let (t, y) = &out[out.len() - 1];
        assert!((y[0] - (TAU * f * (t - td)).sin()).abs() < 1e-5);
    }

    #[test]
    fn transport_delay_zero_is_a_direct_passthrough_and_buffer_wraps() {
        let b = testkit::build(&kind(build_transport_delay), &[]).unwrap();
        assert!(b.spec.inputs[0].direct);
        assert_eq!(Harness::new(b).outputs(&[3.5]), vec![3.5]);
        // a small ring buffer keeps working once it wraps
        let b = testkit::build(
            &kind(build_transport_delay),
            &[
                ("delay", ParamValue::Number(0.01)),
                ("max_samples", ParamValue::Number(50.0)),
            ],
        )
        .unwrap();
        let mut h = Harness::new(b);
        let out = h.run(1.0, 1e-3, &|t| vec![t]);
        let (t, y) = out.last().unwrap();
        assert!((y[0] - (t - 0.01)).abs() < 1e-9);
    }

    #[test]
    fn zoh_and_unit_delay() {
        let b = testkit::build(
            &kind(build_zoh),
            &[("sample_time", ParamValue::Number(0.1))],
        )
        .unwrap();
        let mut h = Harness::new(b);
        let out = h.run(0.35, 1e-2, &|t| vec![t]);
        for (t, y) in &out {
            let r = t / 0.1;
            if (r - r.round()).abs() < 1e-6 {
                continue; // exactly on a hit: the harness updates at the start of the next step
            }
            assert!((y[0] - r.floor() * 0.1).abs() < 1e-9, "t={t} y={}", y[0]);
        }
        let b = testkit::build(
            &kind(build_unit_delay),
            &[("sample_time", ParamValue::Number(0.1))],
        )
        .unwrap();
        assert!(!b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        let out = h.run(0.35, 1e-2, &|t| vec![1.0 + t]);
        // after the hits at 0, 0.1, 0.2, 0.3: y = u(0.2) = 1.2 between 0.3 and 0.4
        let (_, y) = out.last().unwrap();
        assert!((y[0] - 1.2).abs() < 1e-9, "{}", y[0]);
    }
}
