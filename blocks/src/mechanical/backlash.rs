//! Backlash (play) in a mechanical link.

use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Backlash link (hinge play, Di Rito et al.; docs/effects.md `backlash`): the driven side
/// `x_out` stays put while the driver `x_in` moves inside the play `+-play`, and is
/// dragged along once the gap closes. Regularised as a fast first-order follower of the
/// dead-zone deflection, so it stays continuous for a stiff solver:
///
/// `dx_out/dt = dz(x_in - x_out) / tau`,
/// `dz(e) = e - play (e > play), 0 (|e| <= play), e + play (e < -play)`
pub struct BacklashLink {
    play: f64,
    tau: f64,
    x0: f64,
}

/// Dead zone of half-width `b`.
#[inline]
pub fn dead_zone(e: f64, b: f64) -> f64 {
    if e > b {
        e - b
    } else if e < -b {
        e + b
    } else {
        0.0
    }
}

impl Block for BacklashLink {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.x0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0];
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (x_in, x_out) = (io.u[0], io.x[0]);
        dx[0] = dead_zone(x_in - x_out, self.play) / self.tau;
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let play = p.non_negative("play", 1e-4, "m", "half-width of the gap")?;
    let tau = p.positive("tau", 1e-4, "s", "following time constant")?;
    let x0 = p.number("x0", 0.0, "m", "initial driven position")?;
    let spec = BlockSpec::new()
        .input_lagged("x_in", Quantity::Position, "driver position")
        .output("x_out", Quantity::Position, "driven position")
        .state("x_out", Quantity::Position);
    Ok(Built::new(spec, BacklashLink { play, tau, x0 }))
}

pub const BACKLASH_LINK: BlockKind = BlockKind {
    name: "backlash_link",
    category: "mechanical",
    summary: "Backlash (play) between driver x_in and driven x_out",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn dead_band_with_memory() {
        let mut h = Harness::new(tk_build(&BACKLASH_LINK, &[]).unwrap());
        // Inside the play: nothing moves.
        h.run(0.01, 1e-5, &|_| vec![8e-5]);
        assert_eq!(h.outputs(&[0.0])[0], 0.0);
        // Drive to 1 mm: output lags by the play.
        h.run(0.02, 1e-5, &|_| vec![1e-3]);
        assert!((h.outputs(&[0.0])[0] - 0.9e-3).abs() < 1e-9);
        // Reverse by less than twice the play: output holds.
        h.run(0.03, 1e-5, &|_| vec![0.85e-3]);
        assert!((h.outputs(&[0.0])[0] - 0.9e-3).abs() < 1e-9);
        // Reverse further: dragged back, leading by the play.
        h.run(0.04, 1e-5, &|_| vec![0.0]);
        assert!((h.outputs(&[0.0])[0] - 1e-4).abs() < 1e-9);
    }
}
