//! Switch: route one of several inputs to the output.

use super::common::quantity;
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity};

/// Multiport switch: `y = u_k`. The input `k` (1 ... n) is the parameter `select`, or,
/// with `control = 1`, the control input `k` rounded to the nearest input (below 1 the
/// first, above n the last, as Simulink's multiport switch). A controlled switch declares
/// an event function `k - (j + 1/2)` at each boundary, so a solver stops where it
/// switches.
pub struct Switch {
    n: usize,
    fixed: Option<usize>,
}

impl Switch {
    /// The 0-based input routed to the output.
    fn selected(&self, io: &Io) -> usize {
        match self.fixed {
            Some(k) => k,
            None => {
                let k = io.u[self.n].round();
                (k.clamp(1.0, self.n as f64) as usize) - 1
            }
        }
    }
}

impl Block for Switch {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.u[self.selected(io)];
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        for (j, g) in g.iter_mut().enumerate() {
            *g = io.u[self.n] - (j as f64 + 1.5);
        }
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let n = p.count("inputs", 2, 2, "number of inputs, u1 ... un")?;
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the inputs and the output",
    )?;
    let control = p.flag("control", false, "1: the input k selects (0: select does)")?;
    let select = p.count(
        "select",
        1,
        1,
        "the input routed to the output (control = 0)",
    )?;
    if select > n {
        return Err(ParamError::new(
            "select",
            format!("must be one of the {n} inputs (1 ... {n}), got {select}"),
        ));
    }
    if control && p.has("select") {
        return Err(ParamError::new(
            "select",
            "a switch with control = 1 is set by its input k, not by select",
        ));
    }
    let mut spec = BlockSpec::new();
    for i in 1..=n {
        spec = spec.input(format!("u{i}"), q, format!("input {i}"));
    }
    if control {
        spec = spec
            .input("k", Quantity::Signal, "which input (rounded)")
            .zero_crossings(n - 1);
    }
    Ok(Built::new(
        spec.output("y", q, "the selected input"),
        Switch {
            n,
            fixed: (!control).then_some(select - 1),
        },
    ))
}

#[cfg(test)]
mod tests {
    use crate::testkit::{self, Harness};
    use servoscope_engine::ParamValue;

    fn kind() -> servoscope_engine::BlockKind {
        *crate::registry().get("switch").unwrap()
    }

    #[test]
    fn routes_the_selected_input() {
        let three = ("inputs", ParamValue::Number(3.0));
        let fixed = Harness::new(
            testkit::build(&kind(), &[three.clone(), ("select", 2.0.into())]).unwrap(),
        );
        assert_eq!(fixed.outputs(&[1.0, 2.0, 3.0]), vec![2.0]);
        let built = testkit::build(&kind(), &[three, ("control", 1.0.into())]).unwrap();
        assert_eq!(built.spec.zero_crossings, 2);
        let h = Harness::new(built);
        for (k, want) in [(-4.0, 1.0), (1.4, 1.0), (1.6, 2.0), (2.5, 3.0), (9.0, 3.0)] {
            assert_eq!(h.outputs(&[1.0, 2.0, 3.0, k]), vec![want], "k = {k}");
        }
    }

    #[test]
    fn a_selection_outside_the_inputs_is_refused() {
        let e = testkit::build(&kind(), &[("select", 3.0.into())])
            .err()
            .unwrap();
        assert!(e.contains("one of the 2 inputs"), "{e:?}");
        let both = [("control", 1.0.into()), ("select", 1.0.into())];
        assert!(testkit::build(&kind(), &both).is_err());
    }
}
