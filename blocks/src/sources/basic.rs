//! Elementary time sources.

use crate::signal::common::quantity;
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};
use std::f64::consts::TAU;

/// `y = value`.
pub struct Constant {
    value: f64,
}

impl Block for Constant {
    fn outputs(&self, _io: &Io, y: &mut [f64]) {
        y[0] = self.value;
    }
}

pub fn build_constant(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let value = p.number("value", 0.0, q.si_unit(), "the constant value")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q, "the value").constant(),
        Constant { value },
    ))
}

/// Step: `y = before` for `t < t0`, `y = after` for `t >= t0`. One event function
/// `g = t - t0` lets the solver stop at the edge.
pub struct Step {
    t0: f64,
    before: f64,
    after: f64,
}

impl Block for Step {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = if io.t < self.t0 {
            self.before
        } else {
            self.after
        };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        g[0] = io.t - self.t0;
    }
}

pub fn build_step(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let t0 = p.number("t0", 0.0, "s", "time of the step")?;
    let before = p.number("before", 0.0, q.si_unit(), "value before t0")?;
    let after = p.number("after", 1.0, q.si_unit(), "value from t0 on")?;
    Ok(Built::new(
        BlockSpec::new()
            .output("y", q, "the step")
            .zero_crossings(1),
        Step { t0, before, after },
    ))
}

/// Ramp: `y = offset + slope * max(t - t0, 0)`.
pub struct Ramp {
    t0: f64,
    slope: f64,
    offset: f64,
}

impl Block for Ramp {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.offset + self.slope * (io.t - self.t0).max(0.0);
    }
}

pub fn build_ramp(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let t0 = p.number("t0", 0.0, "s", "start of the ramp")?;
    let slope = p.number("slope", 1.0, "1/s", "rise per second, in the output's unit")?;
    let offset = p.number("offset", 0.0, q.si_unit(), "value before t0")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q, "the ramp"),
        Ramp { t0, slope, offset },
    ))
}

/// Sine: `y = offset + amplitude * sin(2 pi freq t + phase)`.
pub struct Sine {
    amplitude: f64,
    omega: f64,
    phase: f64,
    offset: f64,
}

impl Block for Sine {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.offset + self.amplitude * (self.omega * io.t + self.phase).sin();
    }
}

pub fn build_sine(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let amplitude = p.number("amplitude", 1.0, q.si_unit(), "amplitude")?;
    let freq = p.non_negative("freq", 1.0, "Hz", "frequency")?;
    let phase = p.number("phase", 0.0, "rad", "phase at t = 0")?;
    let offset = p.number("offset", 0.0, q.si_unit(), "mean value")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q, "the sine"),
        Sine {
            amplitude,
            omega: TAU * freq,
            phase,
            offset,
        },
    ))
}

/// Square wave: `y = offset + amplitude` during the first `duty` fraction of each period
/// (period 1/`freq`, starting at `t0`), `offset - amplitude` otherwise; `offset` before t0.
///
/// Two event functions let the solver stop at every edge: `t - t0` for the start and,
/// with `ph` the phase in the period (0..1), `ph (duty - ph)` while high and
/// `-(ph - duty)(1 - ph)` while low: continuous, zero at every rising and falling edge,
/// and of the output's sign in between.
pub struct Square {
    amplitude: f64,
    freq: f64,
    duty: f64,
    offset: f64,
    t0: f64,
}

impl Block for Square {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let tau = io.t - self.t0;
        y[0] = if tau < 0.0 {
            self.offset
        } else {
            let phase = (tau * self.freq).fract();
            if phase < self.duty {
                self.offset + self.amplitude
            } else {
                self.offset - self.amplitude
            }
        };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        let tau = io.t - self.t0;
        let ph = (tau * self.freq).fract();
        g[0] = tau;
        g[1] = if tau < 0.0 {
            -1.0
        } else if ph < self.duty {
            ph * (self.duty - ph)
        } else {
            -(ph - self.duty) * (1.0 - ph)
        };
    }
}

/// Step with an exponential approach: `y = before` for `t < t0`, then
/// `y = after + (before - after) exp(-(t - t0) / tau)` (Hopsan's
/// SignalStepExponentialDelay; a first-order lag's step response). One event function
/// `g = t - t0` stops the solver at the start.
pub struct StepExp {
    t0: f64,
    before: f64,
    after: f64,
    tau: f64,
}

impl Block for StepExp {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let s = io.t - self.t0;
        y[0] = if s < 0.0 {
            self.before
        } else {
            self.after + (self.before - self.after) * (-s / self.tau).exp()
        };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        g[0] = io.t - self.t0;
    }
}

pub fn build_step_exp(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let t0 = p.number("t0", 0.0, "s", "start of the step")?;
    let before = p.number("before", 0.0, q.si_unit(), "value before t0")?;
    let after = p.number("after", 1.0, q.si_unit(), "final value")?;
    let tau = p.positive("tau", 1.0, "s", "time constant of the approach")?;
    Ok(Built::new(
        BlockSpec::new()
            .output("y", q, "the step")
            .zero_crossings(1),
        StepExp {
            t0,
            before,
            after,
            tau,
        },
    ))
}

pub fn build_square(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let amplitude = p.number("amplitude", 1.0, q.si_unit(), "half the peak-to-peak swing")?;
    let freq = p.positive("freq", 1.0, "Hz", "frequency")?;
    let duty = p.number("duty", 0.5, "1", "high fraction of each period, in (0, 1)")?;
    if duty <= 0.0 || duty >= 1.0 {
        return Err(ParamError::new(
            "duty",
            format!("must be in (0, 1), got {duty}"),
        ));
    }
    let offset = p.number(
        "offset",
        0.0,
        q.si_unit(),
        "mean value, and the value before t0",
    )?;
    let t0 = p.number("t0", 0.0, "s", "start of the first period")?;
    Ok(Built::new(
        BlockSpec::new()
            .output("y", q, "the square wave")
            .zero_crossings(2),
        Square {
            amplitude,
            freq,
            duty,
            offset,
            t0,
        },
    ))
}

#[cfg(test)]
mod tests {
    use crate::testkit::{build, Harness};
    use servoscope_engine::{Io, ParamValue};

    fn kind(name: &str) -> servoscope_engine::BlockKind {
        *crate::registry().get(name).unwrap()
    }

    #[test]
    fn square_declares_an_event_at_every_edge() {
        let p: [(&str, ParamValue); 3] = [
            ("freq", 2.0.into()),
            ("duty", 0.3.into()),
            ("t0", 0.1.into()),
        ];
        let h = Harness::new(build(&kind("square"), &p).unwrap());
        let b = &h.built;
        assert_eq!(b.spec.zero_crossings, 2);
        let at = |t: f64| {
            let io = Io {
                t,
                u: &[],
                x: &[],
                d: &[],
            };
            let mut y = [0.0];
            b.block.outputs(&io, &mut y);
            let mut g = [0.0; 2];
            b.block.zero_crossings(&io, &mut g);
            (y[0], g)
        };
        // Every change of the output lies between two samples where some event function
        // changes sign, and every sign change is an edge (0.1 + k/2 and 0.25 + k/2 s).
        let dt = 1e-4;
        let (mut edges, mut events) = (0, 0);
        let (mut y0, mut g0) = at(0.0);
        for i in 1..=20_000 {
            let (y, g) = at(i as f64 * dt);
            let changed = (y != y0) as usize;
            let crossed = g.iter().zip(&g0).any(|(a, b)| a.signum() != b.signum()) as usize;
            assert_eq!(changed, crossed, "at t = {}", i as f64 * dt);
            edges += changed;
            events += crossed;
            (y0, g0) = (y, g);
        }
        // 4 periods of 0.5 s in 1.9 s after t0 = 0.1: 4 rises, 4 falls (the start is a rise).
        assert_eq!((edges, events), (8, 8));
    }

    #[test]
    fn exponential_step_is_a_first_order_step_response() {
        let p: [(&str, ParamValue); 4] = [
            ("t0", 1.0.into()),
            ("before", 2.0.into()),
            ("after", 5.0.into()),
            ("tau", 0.5.into()),
        ];
        let h = Harness::new(build(&kind("step_exp"), &p).unwrap());
        let y = |t: f64| {
            let mut y = [0.0];
            let io = Io {
                t,
                u: &[],
                x: &[],
                d: &[],
            };
            h.built.block.outputs(&io, &mut y);
            y[0]
        };
        assert_eq!(y(0.99), 2.0);
        assert_eq!(y(1.0), 2.0);
        let want = 5.0 - 3.0 * (-1.0_f64).exp();
        assert!((y(1.5) - want).abs() < 1e-12);
        assert!((y(20.0) - 5.0).abs() < 1e-12);
    }
}
