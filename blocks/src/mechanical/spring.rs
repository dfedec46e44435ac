//! Linear spring and damper between two points.

use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Linear spring: `f = k (x1 - x2) + f0` (tension positive: the force pulling point 1
/// back towards point 2, i.e. to be subtracted on 1 and added on 2).
///
/// Ports: inputs `x1`, `x2` [m] (direct); output `f` [N].
/// Parameters: `k` 1e5 N/m (>= 0), `f0` 0 N (preload).
pub struct Spring {
    k: f64,
    f0: f64,
}

impl Block for Spring {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.k * (io.u[0] - io.u[1]) + self.f0;
    }
}

fn build_spring(p: &Params) -> ParamResult<Built> {
    let k = p.non_negative("k", 1e5)?;
    let f0 = p.number("f0", 0.0)?;
    let spec = BlockSpec::new()
        .input("x1", Quantity::Position)
        .input("x2", Quantity::Position)
        .output("f", Quantity::Force);
    Ok(Built::new(spec, Spring { k, f0 }))
}

pub const SPRING: BlockKind = BlockKind {
    name: "spring",
    category: "mechanical",
    summary: "Linear spring f = k (x1 - x2) + f0",
    build: build_spring,
};

/// Linear viscous damper: `f = c (v1 - v2)` (same sign convention as [`Spring`]).
///
/// Ports: inputs `v1`, `v2` [m/s] (direct); output `f` [N]. Parameter: `c` 1e3 N s/m (>= 0).
pub struct Damper {
    c: f64,
}

impl Block for Damper {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.c * (io.u[0] - io.u[1]);
    }
}

fn build_damper(p: &Params) -> ParamResult<Built> {
    let c = p.non_negative("c", 1e3)?;
    let spec = BlockSpec::new()
        .input("v1", Quantity::Velocity)
        .input("v2", Quantity::Velocity)
        .output("f", Quantity::Force);
    Ok(Built::new(spec, Damper { c }))
}

pub const DAMPER: BlockKind = BlockKind {
    name: "damper",
    category: "mechanical",
    summary: "Linear viscous damper f = c (v1 - v2)",
    build: build_damper,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn spring_and_damper() {
        let h = Harness::new(tk_build(&SPRING, &[("k", 2e5.into()), ("f0", 10.0.into())]).unwrap());
        assert_eq!(h.outputs(&[0.003, 0.001]), vec![2e5 * 0.002 + 10.0]);
        let h = Harness::new(tk_build(&DAMPER, &[]).unwrap());
        assert_eq!(h.outputs(&[0.5, 0.1]), vec![1e3 * 0.4]);
        assert!(tk_build(&DAMPER, &[("c", (-1.0).into())]).is_err());
    }
}
