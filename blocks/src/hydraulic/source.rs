//! Ideal pressure boundaries.

use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Ideal pressure boundary: `p = const` (Pa, gauge), whatever flow it delivers.
/// Used as `pressure_source` (supply Ps) and `tank` (return Pr); Hopsan's
/// HydraulicPressureSourceC / HydraulicTankC.
pub struct PressureSource {
    p: f64,
}

impl Block for PressureSource {
    fn outputs(&self, _io: &Io, y: &mut [f64]) {
        y[0] = self.p;
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let value = p.number("p", 0.0, "Pa", "pressure (gauge)")?;
    let spec = BlockSpec::new()
        .output("p", Quantity::Pressure, "the boundary's pressure")
        .constant();
    Ok(Built::new(spec, PressureSource { p: value }))
}

pub const PRESSURE_SOURCE: BlockKind = BlockKind {
    name: "pressure_source",
    category: "hydraulic",
    summary: "Ideal pressure source (supply): constant p",
    build,
};

pub const TANK: BlockKind = BlockKind {
    name: "tank",
    category: "hydraulic",
    summary: "Tank (return line) at constant pressure p, default 0",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn source_and_tank() {
        let h = Harness::new(tk_build(&PRESSURE_SOURCE, &[("p", 6.895e6.into())]).unwrap());
        assert_eq!(h.outputs(&[]), vec![6.895e6]);
        let h = Harness::new(tk_build(&TANK, &[]).unwrap());
        assert_eq!(h.outputs(&[]), vec![0.0]);
    }
}
