//! Playback of a piecewise-linear time profile.

use crate::signal::common::{interp1, quantity};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// Playback: `y(t)` by linear interpolation in the table (`times`, `values`), held at the
/// first value before `times[0]` and at the last after the end. Equal neighbouring times
/// make a jump (the later value applies from that time).
///
/// Each jump declares an event function `t - t_jump`, so a solver stops on it.
pub struct Playback {
    times: Vec<f64>,
    values: Vec<f64>,
    jumps: Vec<f64>,
}

impl Block for Playback {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = interp1(&self.times, &self.values, io.t);
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        for (g, t_jump) in g.iter_mut().zip(&self.jumps) {
            *g = io.t - t_jump;
        }
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the output")?;
    let times = p.list(
        "times",
        &[0.0, 1.0],
        "s",
        "breakpoint times, non-decreasing",
    )?;
    let values = p.list("values", &[0.0, 1.0], q.si_unit(), "value at each time")?;
    if times.is_empty() {
        return Err(ParamError::new("times", "needs at least one entry"));
    }
    if values.len() != times.len() {
        return Err(ParamError::new(
            "values",
            format!(
                "needs one value per time: {} times, {} values",
                times.len(),
                values.len()
            ),
        ));
    }
    if let Some(i) = (1..times.len()).find(|&i| times[i] < times[i - 1]) {
        return Err(ParamError::new(
            "times",
            format!(
                "must be non-decreasing, but entry {i} ({}) is below the one before",
                times[i]
            ),
        ));
    }
    if let Some(i) =
        (2..times.len()).find(|&i| times[i] == times[i - 1] && times[i - 1] == times[i - 2])
    {
        return Err(ParamError::new(
            "times",
            format!("at most two entries may share a time (entry {i})"),
        ));
    }
    let jumps: Vec<f64> = (1..times.len())
        .filter(|&i| times[i] == times[i - 1] && values[i] != values[i - 1])
        .map(|i| times[i])
        .collect();
    Ok(Built::new(
        BlockSpec::new()
            .output("y", q, "the interpolated value")
            .zero_crossings(jumps.len()),
        Playback {
            times,
            values,
            jumps,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit;
    use servoscope_engine::{BlockKind, ParamValue};

    #[test]
    fn interpolates_and_holds() {
        let kind = BlockKind {
            name: "playback",
            category: "sources",
            summary: "",
            build,
        };
        let b = testkit::build(
            &kind,
            &[
                ("times", ParamValue::List(vec![1.0, 2.0, 4.0])),
                ("values", ParamValue::List(vec![10.0, 20.0, 0.0])),
            ],
        )
        .unwrap();
        let at = |t: f64| {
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
            y[0]
        };
        assert_eq!(at(0.0), 10.0);
        assert_eq!(at(1.5), 15.0);
        assert_eq!(at(3.0), 10.0);
        assert_eq!(at(9.0), 0.0);
        assert!(testkit::build(&kind, &[("values", ParamValue::List(vec![1.0]))]).is_err());
        assert_eq!(b.spec.zero_crossings, 0, "no jump, no event");
    }

    #[test]
    fn a_jump_is_an_event_at_its_time() {
        let b = testkit::build(
            &crate::registry().get("playback").copied().unwrap(),
            &[
                (
                    "times",
                    ParamValue::List(vec![0.0, 0.5, 0.5, 0.7, 0.7, 1.0]),
                ),
                (
                    "values",
                    ParamValue::List(vec![0.0, 0.0, 1.0, 1.0, 1.0, 2.0]),
                ),
            ],
        )
        .unwrap();
        // 0.5 jumps; 0.7 repeats a value (a kink, not a jump).
        assert_eq!(b.spec.zero_crossings, 1);
        let g = |t: f64| {
            let mut g = [0.0];
            let io = Io {
                t,
                u: &[],
                x: &[],
                d: &[],
            };
            b.block.zero_crossings(&io, &mut g);
            g[0]
        };
        assert!(g(0.5 - 1e-9) < 0.0 && g(0.5) == 0.0 && g(0.5 + 1e-9) > 0.0);
    }
}
