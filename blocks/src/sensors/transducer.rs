//! Generic transducer.

use crate::signal::common::{gaussian_at, quantity, seed};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamResult, Params};

/// Sensor / transducer (LVDT, pressure transducer, encoder).
///
/// ```text
/// x_m = x                          (tau = 0: input direct, no state)
/// tau dx_m/dt = x - x_m,  x_m(0)=0 (tau > 0: docs/effects.md sensor_lag, lagged)
/// v   = gain x_m + offset + noise * n_k,   k = floor(t * noise_rate)
/// y   = quantum * round(v / quantum)      (quantum > 0; e.g. 2.5e-5 m per encoder count)
/// reading = v                             (quantum > 0 only: the value before rounding)
/// ```
///
/// `n_k` is a standard normal number that depends only on `seed` and the sample index
/// `k` (counter-based SplitMix64 + Box-Muller): white noise sampled and held at
/// `noise_rate`, deterministic for a seed, with no state to carry.
pub struct Sensor {
    gain: f64,
    offset: f64,
    lag: bool,
    tau: f64,
    noise: f64,
    rate: f64,
    seed: u64,
    quantum: f64,
}

impl Block for Sensor {
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let xm = if self.lag { io.x[0] } else { io.u[0] };
        let mut v = self.gain * xm + self.offset;
        if self.noise > 0.0 {
            let k = (io.t.max(0.0) * self.rate).floor() as u64;
            v += self.noise * gaussian_at(self.seed, k);
        }
        if self.quantum > 0.0 {
            y[1] = v;
            v = self.quantum * (v / self.quantum).round();
        }
        y[0] = v;
    }
    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        if self.lag {
            let (x, x_m) = (io.u[0], io.x[0]);
            dx[0] = (x - x_m) / self.tau;
        }
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "position", "quantity measured")?;
    let gain = p.number("gain", 1.0, "1", "gain")?;
    let offset = p.number("offset", 0.0, q.si_unit(), "offset")?;
    let tau = p.non_negative("tau", 0.0, "s", "first-order lag time constant (0 = none)")?;
    let noise = p.non_negative("noise", 0.0, q.si_unit(), "standard deviation of the noise")?;
    let rate = p.positive("noise_rate", 1000.0, "Hz", "rate of the held noise samples")?;
    let seed = seed(p, "seed", 1)?;
    let quantum = p.non_negative("quantum", 0.0, q.si_unit(), "resolution (0 = none)")?;
    let lag = tau > 0.0;
    let spec = if lag {
        BlockSpec::new()
            .input_lagged("x", q, "true value")
            .state("x_m", q)
    } else {
        BlockSpec::new().input("x", q, "true value")
    };
    let mut spec = spec.output("y", q, "measured value");
    if quantum > 0.0 {
        spec = spec.output("reading", q, "measured value before rounding");
    }
    Ok(Built::new(
        spec,
        Sensor {
            gain,
            offset,
            lag,
            tau,
            noise,
            rate,
            seed,
            quantum,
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
            name: "sensor",
            category: "sensors",
            summary: "",
            build,
        }
    }
    fn n(v: f64) -> ParamValue {
        ParamValue::Number(v)
    }

    #[test]
    fn ideal_sensor_is_direct_and_stateless() {
        let b = testkit::build(&kind(), &[("gain", n(2.0)), ("offset", n(0.1))]).unwrap();
        assert!(b.spec.inputs[0].direct);
        assert!(b.spec.states.is_empty());
        assert_eq!(Harness::new(b).outputs(&[1.0]), vec![2.1]);
    }

    #[test]
    fn sensor_lag_is_a_first_order_response() {
        let tau = 0.01;
        let b = testkit::build(&kind(), &[("tau", n(tau))]).unwrap();
        assert!(!b.spec.inputs[0].direct);
        assert_eq!(b.spec.states.len(), 1);
        let mut h = Harness::new(b);
        for (t, y) in h.run(0.05, 1e-5, &|_| vec![1e-3]) {
            let exact = 1e-3 * (1.0 - (-t / tau).exp());
            assert!((y[0] - exact).abs() < 1e-12, "t={t}");
        }
    }

    #[test]
    fn encoder_quantisation_and_seeded_noise() {
        let b = testkit::build(&kind(), &[("quantum", n(2.5e-5))]).unwrap();
        let h = Harness::new(b);
        assert_eq!(h.outputs(&[1.0e-4 + 1.2e-5])[1], 1.0e-4 + 1.2e-5);
        assert!((h.outputs(&[1.0e-4 + 1.2e-5])[0] - 1.0e-4).abs() < 1e-15);
        assert!((h.outputs(&[1.0e-4 + 1.3e-5])[0] - 1.25e-4).abs() < 1e-15);
        assert!((h.outputs(&[-3.8e-5])[0] + 5.0e-5).abs() < 1e-15);

        let sample = |seed: f64| -> Vec<f64> {
            let b = testkit::build(&kind(), &[("noise", n(2e-6)), ("seed", n(seed))]).unwrap();
            (0..4000)
                .map(|k| {
                    let mut y = [0.0];
                    let t = k as f64 * 2.5e-4 + 1e-5; // 4 evaluations per noise sample
                    b.block.outputs(
                        &Io {
                            t,
                            u: &[0.0],
                            x: &[],
                            d: &[],
                        },
                        &mut y,
                    );
                    y[0]
                })
                .collect()
        };
        let a = sample(3.0);
        assert_eq!(a, sample(3.0));
        assert_ne!(a, sample(4.0));
        // held for 1 ms, then a new sample
        assert_eq!(a[0], a[3]);
        assert_ne!(a[3], a[4]);
        let held: Vec<f64> = a.iter().step_by(4).copied().collect();
        let sd = (held.iter().map(|v| v * v).sum::<f64>() / held.len() as f64).sqrt();
        assert!((sd - 2e-6).abs() < 0.15 * 2e-6, "sd {sd}");
    }
}
