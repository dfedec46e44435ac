//! Motor drives: BLDC with cascaded PI loops, averaged H-bridge.

use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity};
use std::f64::consts::PI;

/// BLDC drive after Hussain ch. 5 (§2.10 of the seed): the equivalent DC motor with a
/// PI speed loop feeding a current command, limited to `+-i_max`, and a PI current loop
/// feeding the winding voltage, limited to the bus `+-v_max`:
///
/// ```text
/// i_cmd = clamp(kp_w (omega_ref - omega) + I_w, -i_max, i_max)
/// v_a   = clamp(kp_i (i_cmd - i) + I_i, -v_max, v_max)
/// L di/dt = v_a - R i - ke omega
/// J domega/dt = kt i - b omega - t_load,      torque = kt i
/// dI_w/dt = ki_w (omega_ref - omega),   dI_i/dt = ki_i (i_cmd - i)
/// ```
///
/// Both integrators stop while their loop is saturated and the error pushes further
/// (clamping anti-windup). States `i`, `omega`, `I_w` [current], `I_i` [voltage].
/// The defaults give a ~1 kHz current loop (kp_i = L wc, ki_i = R wc: pole-zero
/// cancellation) and a ~50 Hz speed loop (kp_w = J ws / kt, ki_w = kp_w ws / 5). Both
/// inputs are lagged: every output is a state.
pub struct Bldc {
    r: f64,
    l: f64,
    ke: f64,
    kt: f64,
    j: f64,
    b: f64,
    kp_w: f64,
    ki_w: f64,
    kp_i: f64,
    ki_i: f64,
    i_max: f64,
    v_max: f64,
}

impl Block for Bldc {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[1];
        y[1] = io.x[0];
        y[2] = self.kt * io.x[0];
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (i, w, iw, ii) = (io.x[0], io.x[1], io.x[2], io.x[3]);
        let e_w = io.u[0] - w;
        let ic_raw = self.kp_w * e_w + iw;
        let i_cmd = ic_raw.clamp(-self.i_max, self.i_max);
        let e_i = i_cmd - i;
        let v_raw = self.kp_i * e_i + ii;
        let v = v_raw.clamp(-self.v_max, self.v_max);
        dx[0] = (v - self.r * i - self.ke * w) / self.l;
        dx[1] = (self.kt * i - self.b * w - io.u[1]) / self.j;
        let wind = |raw: f64, lim: f64, e: f64| (raw > lim && e > 0.0) || (raw < -lim && e < 0.0);
        dx[2] = if wind(ic_raw, self.i_max, self.ki_w * e_w) {
            0.0
        } else {
            self.ki_w * e_w
        };
        dx[3] = if wind(v_raw, self.v_max, self.ki_i * e_i) {
            0.0
        } else {
            self.ki_i * e_i
        };
    }
}

pub fn build_bldc(p: &Params) -> ParamResult<Built> {
    let b = Bldc {
        r: p.positive("r", 0.5, "Ohm", "winding resistance")?,
        l: p.positive("l", 1e-3, "H", "winding inductance")?,
        ke: p.positive("ke", 0.05, "V s/rad", "back-EMF constant")?,
        kt: p.positive("kt", 0.05, "N m/A", "torque constant")?,
        j: p.positive("j", 1e-4, "kg m^2", "rotor inertia")?,
        b: p.non_negative("b", 1e-5, "N m s/rad", "viscous friction")?,
        kp_w: p.non_negative("kp_w", 0.2 * PI, "A s/rad", "speed loop proportional gain")?,
        ki_w: p.non_negative("ki_w", 4.0 * PI * PI, "A/rad", "speed loop integral gain")?,
        kp_i: p.non_negative("kp_i", 2.0 * PI, "V/A", "current loop proportional gain")?,
        ki_i: p.non_negative("ki_i", 1000.0 * PI, "V/(A s)", "current loop integral gain")?,
        i_max: p.positive("i_max", 10.0, "A", "current limit")?,
        v_max: p.positive("v_max", 24.0, "V", "voltage limit")?,
    };
    Ok(Built::new(
        BlockSpec::new()
            .input_lagged("omega_ref", Quantity::AngularSpeed, "speed command")
            .input_lagged("t_load", Quantity::Torque, "load torque")
            .output("omega", Quantity::AngularSpeed, "rotor speed")
            .output("i", Quantity::Current, "winding current")
            .output("torque", Quantity::Torque, "electromagnetic torque")
            .state("i", Quantity::Current)
            .state("omega", Quantity::AngularSpeed)
            .state("speed_integral", Quantity::Current)
            .state("current_integral", Quantity::Voltage),
        b,
    ))
}

/// Averaged PWM H-bridge (Ivliev et al.: 24 V supply, antiphase legs, duty limit
/// 5398/5400): `v = v_supply * clamp(d, -duty_max, duty_max)` with `d = 0` inside the
/// dead band `|duty| <= dead_band`, so `|v| <= v_supply` (supply saturation).
pub struct HBridge {
    v_supply: f64,
    duty_max: f64,
    dead_band: f64,
}

impl Block for HBridge {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let duty = io.u[0];
        let d = if duty.abs() <= self.dead_band {
            0.0
        } else {
            duty
        };
        y[0] = self.v_supply * d.clamp(-self.duty_max, self.duty_max);
    }
}

pub fn build_h_bridge(p: &Params) -> ParamResult<Built> {
    let v_supply = p.positive("v_supply", 24.0, "V", "supply voltage")?;
    let duty_max = p.number("duty_max", 1.0, "1", "largest duty cycle, in (0, 1]")?;
    if duty_max <= 0.0 || duty_max > 1.0 {
        return Err(ParamError::new(
            "duty_max",
            format!("must be in (0, 1], got {duty_max}"),
        ));
    }
    let dead_band = p.non_negative("dead_band", 0.0, "1", "duty band with no output")?;
    if dead_band >= duty_max {
        return Err(ParamError::new(
            "dead_band",
            format!("must be < duty_max ({duty_max}), got {dead_band}"),
        ));
    }
    Ok(Built::new(
        BlockSpec::new()
            .input("duty", Quantity::Signal, "duty command, -1..1")
            .output("v", Quantity::Voltage, "bridge output voltage"),
        HBridge {
            v_supply,
            duty_max,
            dead_band,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};

    #[test]
    fn bldc_speed_loop_reaches_reference_within_current_limit() {
        let kind = BlockKind {
            name: "bldc",
            category: "electrical",
            summary: "",
            build: build_bldc,
        };
        let built = testkit::build(&kind, &[("i_max", ParamValue::Number(10.0))]).unwrap();
        assert!(built.spec.inputs.iter().all(|p| !p.direct));
        let mut h = Harness::new(built);
        let out = h.run(0.3, 1e-5, &|_| vec![200.0, 0.0]);
        let i_peak = out.iter().map(|(_, y)| y[1].abs()).fold(0.0, f64::max);
        assert!(i_peak <= 10.0 * 1.02, "current limit exceeded: {i_peak}");
        // accelerating at the limit: i ~ i_max early on, speed ~ kt i_max t / J
        let (_, y) = out.iter().find(|(t, _)| *t >= 0.02).unwrap();
        assert!((y[1] - 10.0).abs() < 0.2, "i during acceleration {}", y[1]);
        assert!(
            (y[0] - 0.05 * 10.0 * 0.02 / 1e-4).abs() < 5.0,
            "omega {}",
            y[0]
        );
        let (_, y) = out.last().unwrap();
        assert!((y[0] - 200.0).abs() < 0.5, "final omega {}", y[0]);
        // at steady state the current covers only the viscous torque
        assert!(
            (y[1] - 1e-5 * 200.0 / 0.05).abs() < 0.05,
            "final i {}",
            y[1]
        );
        // a load torque is rejected by the integral action
        let out = h.run(0.6, 1e-5, &|_| vec![200.0, 0.2]);
        let (_, y) = out.last().unwrap();
        assert!((y[0] - 200.0).abs() < 0.5, "omega under load {}", y[0]);
        assert!(
            (y[2] - (0.2 + 1e-5 * 200.0)).abs() < 5e-3,
            "torque {}",
            y[2]
        );
    }

    #[test]
    fn h_bridge_saturates_at_the_supply() {
        let kind = BlockKind {
            name: "h_bridge",
            category: "electrical",
            summary: "",
            build: build_h_bridge,
        };
        let h = Harness::new(
            testkit::build(
                &kind,
                &[
                    ("duty_max", ParamValue::Number(5398.0 / 5400.0)),
                    ("dead_band", ParamValue::Number(0.02)),
                ],
            )
            .unwrap(),
        );
        assert!((h.outputs(&[0.5])[0] - 12.0).abs() < 1e-12);
        assert!((h.outputs(&[-3.0])[0] + 24.0 * 5398.0 / 5400.0).abs() < 1e-12);
        assert_eq!(h.outputs(&[0.01]), vec![0.0]);
    }
}
