//! Swept sine.

use crate::signal::common::quantity;
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamResult, Params, Quantity};
use std::f64::consts::TAU;

/// Swept sine (chirp), `y = offset + A sin(phi(t))`, with the instantaneous frequency
/// `f_inst = phi'(t) / (2 pi)` as a second output.
///
/// Logarithmic sweep (`sweep` = "log", the default; exactly as in the reference
/// actuator, docs/reference_actuator.md, and the swept sine of the Hussain thesis):
///
/// ```text
/// phi(t)  = 2 pi f0 T / ln(f1/f0) * ((f1/f0)^(t/T) - 1)
/// f(t)    = f0 (f1/f0)^(t/T)
/// ```
///
/// (`phi = 2 pi f0 t` when f1 = f0). Linear sweep (`sweep` = "linear"):
/// `phi = 2 pi (f0 t + (f1 - f0) t^2 / (2 T))`, `f = f0 + (f1 - f0) t / T`.
/// The law is continued past `t = T`.
pub struct Chirp {
    amplitude: f64,
    f0: f64,
    f1: f64,
    duration: f64,
    log: bool,
    offset: f64,
}

impl Chirp {
    /// Phase phi(t) (rad).
    pub fn phase(&self, t: f64) -> f64 {
        let (f0, f1, tt) = (self.f0, self.f1, self.duration);
        if self.log {
            let k = f1 / f0;
            let lk = k.ln();
            if lk.abs() < 1e-12 {
                TAU * f0 * t
            } else {
                TAU * f0 * tt / lk * (k.powf(t / tt) - 1.0)
            }
        } else {
            TAU * (f0 * t + (f1 - f0) * t * t / (2.0 * tt))
        }
    }
    /// Instantaneous frequency f(t) (Hz).
    pub fn frequency(&self, t: f64) -> f64 {
        if self.log {
            self.f0 * (self.f1 / self.f0).powf(t / self.duration)
        } else {
            self.f0 + (self.f1 - self.f0) * t / self.duration
        }
    }
}

impl Block for Chirp {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.offset + self.amplitude * self.phase(io.t).sin();
        y[1] = self.frequency(io.t);
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let amplitude = p.number("amplitude", 1.0, q.si_unit(), "amplitude")?;
    let f0 = p.positive("f0", 0.5, "Hz", "start frequency")?;
    let f1 = p.positive("f1", 40.0, "Hz", "frequency at t = duration")?;
    let duration = p.positive("duration", 8.0, "s", "sweep time from f0 to f1")?;
    let sweep = p.choice(
        "sweep",
        "log",
        &["log", "linear"],
        "sweep law: log or linear",
    )?;
    let offset = p.number("offset", 0.0, q.si_unit(), "mean value")?;
    Ok(Built::new(
        BlockSpec::new().output("y", q, "the swept sine").output(
            "f_inst",
            Quantity::Frequency,
            "instantaneous frequency",
        ),
        Chirp {
            amplitude,
            f0,
            f1,
            duration,
            log: sweep == "log",
            offset,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit;
    use servoscope_engine::ParamValue;

    #[test]
    fn log_chirp_phase_derivative_is_the_instantaneous_frequency() {
        let kind = servoscope_engine::BlockKind {
            name: "chirp",
            category: "sources",
            summary: "",
            build,
        };
        let b = testkit::build(
            &kind,
            &[
                ("amplitude", ParamValue::Number(5e-4)),
                ("f0", ParamValue::Number(0.5)),
                ("f1", ParamValue::Number(40.0)),
                ("duration", ParamValue::Number(8.0)),
            ],
        )
        .unwrap();
        let c = Chirp {
            amplitude: 5e-4,
            f0: 0.5,
            f1: 40.0,
            duration: 8.0,
            log: true,
            offset: 0.0,
        };
        let h = 1e-6;
        for &t in &[0.0, 0.5, 2.0, 4.0, 7.9] {
            let dphi = (c.phase(t + h) - c.phase(t - h)) / (2.0 * h);
            let f = 0.5 * 80f64.powf(t / 8.0);
            assert!(
                (dphi - TAU * f).abs() < 1e-5 * TAU * f,
                "t={t}: {dphi} vs {}",
                TAU * f
            );
            // the built block reports the same y and f_inst
            let mut y = [0.0; 2];
            b.block.outputs(
                &Io {
                    t,
                    u: &[],
                    x: &[],
                    d: &[],
                },
                &mut y,
            );
            assert!((y[0] - 5e-4 * c.phase(t).sin()).abs() < 1e-15);
            assert!((y[1] - f).abs() < 1e-9 * f);
        }
        // end frequency reached at t = T, phase starts at 0
        assert!((c.frequency(8.0) - 40.0).abs() < 1e-9);
        assert_eq!(c.phase(0.0), 0.0);
    }

    #[test]
    fn linear_chirp_frequency() {
        let c = Chirp {
            amplitude: 1.0,
            f0: 1.0,
            f1: 11.0,
            duration: 10.0,
            log: false,
            offset: 0.0,
        };
        let h = 1e-6;
        let t = 5.0;
        let dphi = (c.phase(t + h) - c.phase(t - h)) / (2.0 * h);
        assert!((dphi - TAU * 6.0).abs() < 1e-5);
    }
}
