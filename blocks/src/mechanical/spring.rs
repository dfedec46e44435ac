//! Linear spring and damper between two points.

use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Linear spring: `f = k (x1 - x2) + f0` (tension positive: the force pulling point 1
/// back towards point 2, i.e. to be subtracted on 1 and added on 2).
pub struct Spring {
    k: f64,
    f0: f64,
}

impl Block for Spring {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (x1, x2) = (io.u[0], io.u[1]);
        y[0] = self.k * (x1 - x2) + self.f0;
    }
}

fn build_spring(p: &Params) -> ParamResult<Built> {
    let k = p.non_negative("k", 1e5, "N/m", "spring rate")?;
    let f0 = p.number("f0", 0.0, "N", "preload")?;
    let spec = BlockSpec::new()
        .input("x1", Quantity::Position, "position of point 1")
        .input("x2", Quantity::Position, "position of point 2")
        .output(
            "f",
            Quantity::Force,
            "tension, pulling point 1 towards point 2",
        );
    Ok(Built::new(spec, Spring { k, f0 }))
}

pub const SPRING: BlockKind = BlockKind {
    name: "spring",
    category: "mechanical",
    summary: "Linear spring f = k (x1 - x2) + f0",
    build: build_spring,
};

/// Linear viscous damper: `f = c (v1 - v2)` (same sign convention as [`Spring`]).
pub struct Damper {
    c: f64,
}

impl Block for Damper {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (v1, v2) = (io.u[0], io.u[1]);
        y[0] = self.c * (v1 - v2);
    }
}

fn build_damper(p: &Params) -> ParamResult<Built> {
    let c = p.non_negative("c", 1e3, "N s/m", "damping coefficient")?;
    let spec = BlockSpec::new()
        .input("v1", Quantity::Velocity, "velocity of point 1")
        .input("v2", Quantity::Velocity, "velocity of point 2")
        .output(
            "f",
            Quantity::Force,
            "damping force on point 1 (subtract), point 2 (add)",
        );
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
