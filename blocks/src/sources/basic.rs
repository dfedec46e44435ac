//! Elementary time sources.

use crate::signal::common::quantity;
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};
use std::f64::consts::TAU;

/// `y = value`. Output `y` [`quantity`]. Params: `value` = 0, `quantity` = "signal".
pub struct Constant {
    value: f64,
}

impl Block for Constant {
    fn outputs(&self, _io: &Io, y: &mut [f64]) {
        y[0] = self.value;
    }
}

pub fn build_constant(p: &Params) -> ParamResult<Built> {
    let value = p.number("value", 0.0)?;
    let q = quantity(p, "quantity", "signal")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q).constant(),
        Constant { value },
    ))
}

/// Step: `y = before` for `t < t0`, `y = after` for `t >= t0`.
/// Output `y` [`quantity`]. Params: `t0` = 0 s, `before` = 0, `after` = 1,
/// `quantity` = "signal". One event function `g = t - t0` lets the solver stop at the edge.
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
    let t0 = p.number("t0", 0.0)?;
    let before = p.number("before", 0.0)?;
    let after = p.number("after", 1.0)?;
    let q = quantity(p, "quantity", "signal")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q).zero_crossings(1),
        Step { t0, before, after },
    ))
}

/// Ramp: `y = offset + slope * max(t - t0, 0)`. Output `y` [`quantity`].
/// Params: `t0` = 0 s, `slope` = 1 (per s), `offset` = 0, `quantity` = "signal".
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
    let t0 = p.number("t0", 0.0)?;
    let slope = p.number("slope", 1.0)?;
    let offset = p.number("offset", 0.0)?;
    let q = quantity(p, "quantity", "signal")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q),
        Ramp { t0, slope, offset },
    ))
}

/// Sine: `y = offset + amplitude * sin(2 pi freq t + phase)`. Output `y` [`quantity`].
/// Params: `amplitude` = 1, `freq` = 1 Hz (>= 0), `phase` = 0 rad, `offset` = 0,
/// `quantity` = "signal".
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
    let amplitude = p.number("amplitude", 1.0)?;
    let freq = p.non_negative("freq", 1.0)?;
    let phase = p.number("phase", 0.0)?;
    let offset = p.number("offset", 0.0)?;
    let q = quantity(p, "quantity", "signal")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q),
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
/// Output `y` [`quantity`]. Params: `amplitude` = 1, `freq` = 1 Hz (> 0),
/// `duty` = 0.5 (in (0, 1)), `offset` = 0, `t0` = 0 s, `quantity` = "signal".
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
}

pub fn build_square(p: &Params) -> ParamResult<Built> {
    let amplitude = p.number("amplitude", 1.0)?;
    let freq = p.positive("freq", 1.0)?;
    let duty = p.number("duty", 0.5)?;
    if duty <= 0.0 || duty >= 1.0 {
        return Err(ParamError::new(
            "duty",
            format!("must be in (0, 1), got {duty}"),
        ));
    }
    let offset = p.number("offset", 0.0)?;
    let t0 = p.number("t0", 0.0)?;
    let q = quantity(p, "quantity", "signal")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q),
        Square {
            amplitude,
            freq,
            duty,
            offset,
            t0,
        },
    ))
}
