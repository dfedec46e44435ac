//! Seeded random pulse train (Brito: identification excitation).

use crate::signal::common::{quantity, seed, SplitMix64};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// Random pulse train: a piecewise-constant signal whose level and hold time both change
/// randomly from pulse to pulse (Brito; docs/sources.md).
///
/// Each hold time is drawn uniformly from [`w_min`, `w_max`] (paper: 0.01 ... 0.06 s) and
/// rounded to a multiple of `sample_period` (1 ms at 1 kHz; 0 = no rounding), staying
/// inside the bounds; each level is drawn uniformly from [`lower`, `upper`]. The schedule
/// is generated once, at build time, from a SplitMix64 generator seeded with `seed`:
/// the same seed gives the same record bit for bit, a longer `duration` only appends
/// pulses. Past `duration` the record repeats.
pub struct PulseTrain {
    /// End time of each pulse (strictly increasing, from t = 0).
    ends: Vec<f64>,
    levels: Vec<f64>,
}

impl PulseTrain {
    /// The pulse end times and levels, for tests and export.
    pub fn schedule(&self) -> (&[f64], &[f64]) {
        (&self.ends, &self.levels)
    }
    /// The pulse at `t`: its index in the record, and the records repeated before it.
    fn pulse(&self, t: f64) -> (usize, f64) {
        let total = self.ends[self.ends.len() - 1];
        let t = t.max(0.0);
        let i = self.ends.partition_point(|&e| e <= t % total);
        (i.min(self.levels.len() - 1), (t / total).floor())
    }
}

impl Block for PulseTrain {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.levels[self.pulse(io.t).0];
    }
    /// `±min(t - start, end - t)` of the pulse at `t`, the sign alternating from pulse
    /// to pulse (across repeats too): continuous, zero at every edge, and of another
    /// sign on either side of it.
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        let (i, repeats) = self.pulse(io.t);
        let total = self.ends[self.ends.len() - 1];
        let tm = io.t.max(0.0) - repeats * total;
        let start = if i == 0 { 0.0 } else { self.ends[i - 1] };
        let distance = (tm - start).min(self.ends[i] - tm);
        let odd = (i + (repeats as usize % 2) * self.ends.len()) % 2 == 1;
        g[0] = if odd { -distance } else { distance };
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let lower = p.number("lower", -1.0, q.si_unit(), "lowest level")?;
    let upper = p.number("upper", 1.0, q.si_unit(), "highest level")?;
    if lower > upper {
        return Err(ParamError::new(
            "lower",
            format!("must be <= upper ({upper}), got {lower}"),
        ));
    }
    let w_min = p.positive("w_min", 0.01, "s", "shortest hold time")?;
    let w_max = p.positive("w_max", 0.06, "s", "longest hold time")?;
    if w_min > w_max {
        return Err(ParamError::new(
            "w_min",
            format!("must be <= w_max ({w_max}), got {w_min}"),
        ));
    }
    let dt = p.non_negative(
        "sample_period",
        1e-3,
        "s",
        "hold times are multiples of this (0 = any)",
    )?;
    let duration = p.positive(
        "duration",
        10.0,
        "s",
        "length of the record, then it repeats",
    )?;
    let seed = seed(p, "seed", 1)?;

    // Quantised width bounds that stay inside [w_min, w_max].
    let (qmin, qmax) = if dt > 0.0 {
        // At least one sample per pulse (a zero-sample pulse would never end the record).
        let lo = (w_min / dt - 1e-9).ceil().max(1.0);
        let hi = (w_max / dt + 1e-9).floor();
        if lo > hi {
            return Err(ParamError::new(
                "sample_period",
                format!("no multiple of {dt} s lies in [w_min, w_max] = [{w_min}, {w_max}]"),
            ));
        }
        (lo, hi)
    } else {
        (0.0, 0.0)
    };
    let n_max = (duration / w_min).ceil() as usize + 1;
    if n_max > 10_000_000 {
        return Err(ParamError::new(
            "duration",
            format!("too many pulses ({n_max}); shorten duration or raise w_min"),
        ));
    }
    let mut rng = SplitMix64(seed);
    let mut ends = Vec::with_capacity(n_max);
    let mut levels = Vec::with_capacity(n_max);
    let mut k_end: u64 = 0; // end time in samples (exact), when quantised
    let mut t_end = 0.0;
    while t_end < duration {
        let uw = rng.next_f64();
        let ul = rng.next_f64();
        if dt > 0.0 {
            let n = (qmin + (uw * (qmax - qmin + 1.0)).floor()).min(qmax) as u64;
            k_end += n;
            t_end = k_end as f64 * dt;
        } else {
            t_end += w_min + uw * (w_max - w_min);
        }
        ends.push(t_end);
        levels.push(lower + ul * (upper - lower));
    }
    Ok(Built::new(
        BlockSpec::new()
            .output("y", q, "the pulse train")
            .zero_crossings(1),
        PulseTrain { ends, levels },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit;
    use servoscope_engine::{BlockKind, ParamValue};

    fn kind() -> BlockKind {
        BlockKind {
            name: "pulse_train",
            category: "sources",
            summary: "",
            build,
        }
    }

    fn sample(seed: f64) -> Vec<f64> {
        let b = testkit::build(
            &kind(),
            &[
                ("seed", ParamValue::Number(seed)),
                ("lower", ParamValue::Number(-2.0)),
                ("upper", ParamValue::Number(3.0)),
                ("duration", ParamValue::Number(5.0)),
            ],
        )
        .unwrap();
        (0..5000)
            .map(|k| {
                let mut y = [0.0];
                let t = k as f64 * 1e-3 + 5e-4;
                b.block.outputs(
                    &Io {
                        t,
                        u: &[],
                        x: &[],
                        d: &[],
                    },
                    &mut y,
                );
                y[0]
            })
            .collect()
    }

    #[test]
    fn every_edge_is_an_event_also_where_the_record_repeats() {
        for duration in [0.3, 0.35] {
            let b = testkit::build(&kind(), &[("duration", ParamValue::Number(duration))]).unwrap();
            assert_eq!(b.spec.zero_crossings, 1);
            let at = |t: f64| {
                let io = Io {
                    t,
                    u: &[],
                    x: &[],
                    d: &[],
                };
                let (mut y, mut g) = ([0.0], [0.0]);
                b.block.outputs(&io, &mut y);
                b.block.zero_crossings(&io, &mut g);
                (y[0], g[0])
            };
            // Samples between the millisecond edges; three repeats of the record.
            let (mut y0, mut g0) = at(5e-5);
            let mut edges = 0;
            for k in 1..12_000 {
                let (y, g) = at(5e-5 + k as f64 * 1e-4);
                let changed = y != y0;
                assert_eq!(changed, g.signum() != g0.signum(), "at sample {k}");
                edges += changed as usize;
                (y0, g0) = (y, g);
            }
            assert!(edges > 3 * 5, "{edges} edges");
        }
    }

    #[test]
    fn same_seed_same_record_different_seed_different_record() {
        let a = sample(42.0);
        let b = sample(42.0);
        let c = sample(43.0);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|&v| (-2.0..=3.0).contains(&v)));
        // levels are spread over the range, not constant
        let mx = a.iter().cloned().fold(f64::MIN, f64::max);
        let mn = a.iter().cloned().fold(f64::MAX, f64::min);
        assert!(mx - mn > 3.0);
    }

    #[test]
    fn a_sample_period_longer_than_every_width_is_refused() {
        let err = testkit::build(&kind(), &[("sample_period", ParamValue::Number(1.0))])
            .err()
            .unwrap();
        assert!(err.contains("no multiple of 1 s lies in"), "{err}");
    }

    #[test]
    fn hold_times_are_quantised_and_within_bounds() {
        let b = testkit::build(&kind(), &[("seed", ParamValue::Number(7.0))]).unwrap();
        // downcast is not available through Box<dyn Block>: rebuild the schedule by probing
        let mut edges = vec![0.0];
        let mut prev = f64::NAN;
        let h = 1e-4;
        for k in 0..100_000 {
            let t = k as f64 * h + h / 2.0;
            let mut y = [0.0];
            b.block.outputs(
                &Io {
                    t,
                    u: &[],
                    x: &[],
                    d: &[],
                },
                &mut y,
            );
            if k > 0 && y[0] != prev {
                edges.push(t - h / 2.0);
            }
            prev = y[0];
        }
        assert!(edges.len() > 100);
        for w in edges.windows(2) {
            let width = w[1] - w[0];
            assert!(
                (0.01 - 1e-9..=0.06 + 1e-9).contains(&width),
                "width {width}"
            );
            let ms = width / 1e-3;
            assert!(
                (ms - ms.round()).abs() < 1e-6,
                "not a whole number of ms: {width}"
            );
        }
    }
}
