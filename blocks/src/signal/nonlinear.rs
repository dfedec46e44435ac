//! Static and stateful nonlinearities.

use super::common::{in_out, limits, quantity, ratio_unit, unbounded};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity};

fn ordered(lo_name: &str, lo: f64, hi_name: &str, hi: f64) -> ParamResult<()> {
    if lo > hi {
        return Err(ParamError::new(
            lo_name,
            format!("must be <= {hi_name} ({hi}), got {lo}"),
        ));
    }
    Ok(())
}

/// Saturation: `y = clamp(u, lower, upper)`. A limit not given is no limit: the block
/// never clamps by a default.
pub struct Saturation {
    lower: f64,
    upper: f64,
}

impl Block for Saturation {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.u[0].clamp(self.lower, self.upper);
    }
}

pub fn build_saturation(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let (lower, upper) = limits(
        p,
        ("lower", "lower limit (default: none)"),
        ("upper", "upper limit (default: none)"),
        q.si_unit(),
    )?;
    let mut spec =
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", q, "u clamped to [lower, upper]");
    if lower == f64::NEG_INFINITY && upper == f64::INFINITY {
        spec = spec.warning("no limits given (lower, upper): it passes its input through");
    } else if q != Quantity::Signal {
        spec = spec.warning(format!(
            "clamps a {} to [{lower:e}, {upper:e}] {} (SI): check the limits' units",
            q.name(),
            q.si_unit()
        ));
    }
    Ok(Built::new(spec, Saturation { lower, upper }))
}

/// Dead zone: `y = u - upper` for `u > upper`, `y = u - lower` for `u < lower`, 0 in
/// between (spool overlap, x_db of the Hussain thesis).
pub struct DeadZone {
    lower: f64,
    upper: f64,
}

impl Block for DeadZone {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let u = io.u[0];
        y[0] = if u > self.upper {
            u - self.upper
        } else if u < self.lower {
            u - self.lower
        } else {
            0.0
        };
    }
}

pub fn build_dead_zone(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let lower = p.number("lower", 0.0, q.si_unit(), "lower edge of the dead band")?;
    let upper = p.number("upper", 0.0, q.si_unit(), "upper edge of the dead band")?;
    ordered("lower", lower, "upper", upper)?;
    let mut spec = BlockSpec::new()
        .input("u", q, "input")
        .output("y", q, "u less the dead band");
    if lower == upper {
        spec = spec.warning("no dead band given (lower = upper): it passes its input through");
    }
    Ok(Built::new(spec, DeadZone { lower, upper }))
}

/// Rate limiter (Simulink form): with `y_p` the output at the last accepted step `t_p`,
/// `y(t) = y_p + clamp(u - y_p, falling (t - t_p), rising (t - t_p))`. Before the first
/// step `y = u`. Runs `EveryStep`; discrete states `[y_p, t_p, started]`.
pub struct RateLimiter {
    rising: f64,
    falling: f64,
}

impl RateLimiter {
    fn value(&self, t: f64, u: f64, d: &[f64]) -> f64 {
        if d[2] == 0.0 {
            return u;
        }
        let dt = (t - d[1]).max(0.0);
        // An infinite rate is no limit, even over dt = 0 (where inf * 0 is NaN).
        let change = |rate: f64| if rate.is_infinite() { rate } else { rate * dt };
        d[0] + (u - d[0]).clamp(change(self.falling), change(self.rising))
    }
}

impl Block for RateLimiter {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.value(io.t, io.u[0], io.d);
    }
    fn update(&mut self, t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        let y = self.value(t, u[0], d);
        d[0] = y;
        d[1] = t;
        d[2] = 1.0;
    }
}

pub fn build_rate_limiter(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let rate = ratio_unit(q, Quantity::Time);
    let rising = unbounded(p.non_negative(
        "rising",
        f64::MAX,
        &rate,
        "largest rising slew rate (default: none)",
    )?);
    let falling = unbounded(p.number(
        "falling",
        -f64::MAX,
        &rate,
        "largest falling slew rate, <= 0 (default: none)",
    )?);
    if falling > 0.0 {
        return Err(ParamError::new(
            "falling",
            format!("must be <= 0 (a negative slew rate), got {falling}"),
        ));
    }
    let mut spec = BlockSpec::new()
        .input("u", q, "input")
        .output("y", q, "rate-limited input")
        .discrete_states(3)
        .every_step();
    if rising == f64::INFINITY && falling == f64::NEG_INFINITY {
        spec = spec.warning("no rates given (rising, falling): it passes its input through");
    }
    Ok(Built::new(spec, RateLimiter { rising, falling }))
}

/// Backlash (play): the output follows the input only when the input pushes it from one
/// side of the play, `y = clamp(y_p, u - width/2, u + width/2)` with `y_p` the output at
/// the last accepted step (initially `y0`). Runs `EveryStep`.
pub struct Backlash {
    half: f64,
    y0: f64,
}

impl Block for Backlash {
    fn init(&self, _x: &mut [f64], d: &mut [f64]) {
        d[0] = self.y0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let u = io.u[0];
        y[0] = io.d[0].clamp(u - self.half, u + self.half);
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = d[0].clamp(u[0] - self.half, u[0] + self.half);
    }
}

pub fn build_backlash(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let width = p.non_negative("width", 0.1, q.si_unit(), "total play")?;
    let y0 = p.number("y0", 0.0, q.si_unit(), "initial output")?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "driving input")
            .output("y", q, "driven output")
            .discrete_states(1)
            .every_step(),
        Backlash {
            half: 0.5 * width,
            y0,
        },
    ))
}

/// Relay with hysteresis (bang-bang): the output is `on` once `u >= on_at`, `off` once
/// `u <= off_at`, and keeps its last value in between (`off_at < on_at`). The Hussain
/// sump-pump controller (pump on when dP <= dP_low, off when dP >= dP_high) is this relay
/// with `on_at = dP_high`, `on = 0` and `off_at = dP_low`, `off = omega_on`.
///
/// Mode in `d[0]` (1 = on), switched at located zero crossings of `g0 = u - on_at` and
/// `g1 = u - off_at`: crossing `on_at` (either way) means the relay is on there,
/// crossing `off_at` means it is off.
pub struct Relay {
    on_at: f64,
    off_at: f64,
    on: f64,
    off: f64,
    initial: bool,
}

impl Block for Relay {
    fn init(&self, _x: &mut [f64], d: &mut [f64]) {
        d[0] = if self.initial { 1.0 } else { 0.0 };
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let u = io.u[0];
        let on = if u >= self.on_at {
            true
        } else if u <= self.off_at {
            false
        } else {
            io.d[0] != 0.0
        };
        y[0] = if on { self.on } else { self.off };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        g[0] = io.u[0] - self.on_at;
        g[1] = io.u[0] - self.off_at;
    }
    fn on_zero_crossing(&mut self, k: usize, _t: f64, _u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = if k == 0 { 1.0 } else { 0.0 };
    }
}

pub fn build_relay(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let on_at = p.number(
        "on_at",
        0.5,
        q.si_unit(),
        "input at which the relay turns on",
    )?;
    let off_at = p.number("off_at", -0.5, q.si_unit(), "input at which it turns off")?;
    if off_at >= on_at {
        return Err(ParamError::new(
            "off_at",
            format!("must be < on_at ({on_at}) to form a hysteresis band, got {off_at}"),
        ));
    }
    let on = p.number("on", 1.0, out.si_unit(), "output when on")?;
    let off = p.number("off", 0.0, out.si_unit(), "output when off")?;
    let initial = p.flag("initial", false, "starts on")?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", out, "on or off value")
            .discrete_states(1)
            .zero_crossings(2),
        Relay {
            on_at,
            off_at,
            on,
            off,
            initial,
        },
    ))
}

/// Quantizer: `y = quantum * round(u / quantum)` (round half away from zero), e.g. an
/// encoder of 2.5e-5 m per count.
pub struct Quantizer {
    quantum: f64,
}

impl Block for Quantizer {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.quantum * (io.u[0] / self.quantum).round();
    }
}

pub fn build_quantizer(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let quantum = p.positive("quantum", 1.0, q.si_unit(), "resolution")?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", q, "u rounded to the resolution"),
        Quantizer { quantum },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};

    #[test]
    fn a_saturation_warns_of_no_limits_and_of_clamping_a_physical_quantity() {
        let kind = *crate::registry().get("saturation").unwrap();
        let warnings =
            |params: &[(&str, ParamValue)]| testkit::build(&kind, params).unwrap().spec.warnings;
        assert!(warnings(&[])[0].contains("no limits given"));
        let pressure = warnings(&[
            ("quantity", ParamValue::Text("pressure".into())),
            ("upper", 1.0.into()),
        ]);
        assert!(
            pressure[0].contains("clamps a pressure to [-inf, 1e0] Pa (SI)"),
            "{pressure:?}"
        );
        assert!(warnings(&[("lower", (-1.0).into()), ("upper", 1.0.into())]).is_empty());
    }

    fn kind(build: servoscope_engine::registry::BuildFn) -> BlockKind {
        BlockKind {
            name: "t",
            category: "signal",
            summary: "",
            build,
        }
    }
    fn n(v: f64) -> ParamValue {
        ParamValue::Number(v)
    }

    #[test]
    fn relay_switches_at_thresholds_with_hysteresis() {
        let b = testkit::build(
            &kind(build_relay),
            &[
                ("on_at", n(0.5)),
                ("off_at", n(-0.5)),
                ("on", n(10.0)),
                ("off", n(-10.0)),
            ],
        )
        .unwrap();
        let mut h = Harness::new(b);
        // triangle 0 -> 1 -> -1 -> 1 over 4 s
        let tri = |t: f64| -> Vec<f64> {
            vec![if t < 1.0 {
                t
            } else if t < 3.0 {
                2.0 - t
            } else {
                t - 4.0
            }]
        };
        let out = h.run(4.0, 1e-3, &tri);
        let at = |t: f64| {
            out.iter()
                .find(|(tt, _)| (tt - t).abs() < 5e-4)
                .map(|(_, y)| y[0])
                .unwrap()
        };
        assert_eq!(at(0.2), -10.0); // below on_at, initially off
        assert_eq!(at(0.49), -10.0);
        assert_eq!(at(0.51), 10.0); // switched on at u = 0.5
        assert_eq!(at(1.4), 10.0); // u = 0.6 falling: still on
        assert_eq!(at(2.0), 10.0); // u = 0: inside the band, holds on
        assert_eq!(at(2.49), 10.0); // u = -0.49
        assert_eq!(at(2.51), -10.0); // switched off at u = -0.5
        assert_eq!(at(3.0), -10.0); // u = -1
        assert_eq!(at(3.5), -10.0); // u = -0.5 rising: held off inside the band
        assert_eq!(at(3.99), -10.0); // u = -0.01
                                     // the mode variable agrees with the output inside the band
        assert_eq!(h.d[0], 0.0);
        assert!(testkit::build(&kind(build_relay), &[("on_at", n(-1.0))]).is_err());
    }

    #[test]
    fn dead_zone_saturation_quantizer() {
        let band = [("lower", n(-0.5)), ("upper", n(0.5))];
        let h = Harness::new(testkit::build(&kind(build_dead_zone), &band).unwrap());
        assert_eq!(h.outputs(&[0.3]), vec![0.0]);
        assert_eq!(h.outputs(&[1.5]), vec![1.0]);
        assert_eq!(h.outputs(&[-0.75]), vec![-0.25]);
        // No limit unless one is given: a pressure difference passes untouched.
        let h = Harness::new(testkit::build(&kind(build_saturation), &[]).unwrap());
        assert_eq!(h.outputs(&[3e6]), vec![3e6]);
        assert_eq!(h.outputs(&[-3e6]), vec![-3e6]);
        let upper = [("upper", n(1.0))];
        let h = Harness::new(testkit::build(&kind(build_saturation), &upper).unwrap());
        assert_eq!(h.outputs(&[3.0]), vec![1.0]);
        assert_eq!(h.outputs(&[-3e6]), vec![-3e6]);
        let crossed = [("lower", n(2.0)), ("upper", n(1.0))];
        assert!(testkit::build(&kind(build_saturation), &crossed).is_err());
        let h = Harness::new(
            testkit::build(&kind(build_quantizer), &[("quantum", n(2.5e-5))]).unwrap(),
        );
        assert!((h.outputs(&[1.3e-4])[0] - 1.25e-4).abs() < 1e-18);
    }

    #[test]
    fn rate_limiter_and_backlash() {
        let b = testkit::build(
            &kind(build_rate_limiter),
            &[("rising", n(2.0)), ("falling", n(-1.0))],
        )
        .unwrap();
        let mut h = Harness::new(b);
        let out = h.run(1.0, 1e-3, &|t| vec![if t < 0.3 { 0.0 } else { 10.0 }]);
        let y = out.last().unwrap().1[0];
        assert!((y - 2.0 * 0.7).abs() < 3e-3, "{y}");
        let out = h.run(2.0, 1e-3, &|_| vec![0.0]);
        assert!((out.last().unwrap().1[0] - (1.4 - 1.0)).abs() < 3e-3);

        let b = testkit::build(&kind(build_backlash), &[("width", n(1.0))]).unwrap();
        let mut h = Harness::new(b);
        h.run(1.0, 1e-2, &|t| vec![2.0 * t]); // input to 2 => output 1.5
        assert!((h.outputs(&[2.0])[0] - 1.5).abs() < 1e-12);
        assert!((h.outputs(&[1.2])[0] - 1.5).abs() < 1e-12); // inside the play
        assert!((h.outputs(&[0.5])[0] - 1.0).abs() < 1e-12); // pushed from the other side
    }
}
