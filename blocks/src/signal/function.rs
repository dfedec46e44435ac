//! Math function: the output as an expression of the inputs.

use super::common::in_out;
use servoscope_engine::expr::Expr;
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamResult, Params};

/// Math function: `y = f(u1, ..., un)`, an expression of the inputs and the model's
/// parameters, parsed once when the model is compiled: `sqrt(abs(u1))`,
/// `sign(u1) * min(u1^2, u2)`, `exp(-u1 / tau)`. Functions: sqrt, exp, ln, log10, sin,
/// cos, tan, abs, sign, min, max, pow.
pub struct MathFunction {
    f: Expr,
}

impl Block for MathFunction {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.f.eval(io.u);
    }
}

pub fn build(p: &Params) -> ParamResult<Built> {
    let n = p.count("inputs", 1, 1, "number of inputs, u1 ... un")?;
    let (q, out) = in_out(p, "signal")?;
    let names: Vec<String> = (1..=n).map(|i| format!("u{i}")).collect();
    let vars: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let f = p.expression(
        "expr",
        "u1",
        &vars,
        "y as an expression of u1 ... un and the model's parameters",
    )?;
    let mut spec = BlockSpec::new();
    for name in &names {
        spec = spec.input(name.clone(), q, "input");
    }
    Ok(Built::new(
        spec.output("y", out, "the expression's value"),
        MathFunction { f },
    ))
}

#[cfg(test)]
mod tests {
    use crate::testkit::{self, Harness};
    use servoscope_engine::ParamValue;

    #[test]
    fn evaluates_its_expression_of_the_inputs() {
        let kind = *crate::registry().get("math").unwrap();
        let params = [
            ("inputs", ParamValue::Number(2.0)),
            (
                "expr",
                ParamValue::Text("sign(u1) * sqrt(abs(u1)) + max(u2, 0)".into()),
            ),
        ];
        let h = Harness::new(testkit::build(&kind, &params).unwrap());
        assert_eq!(h.outputs(&[-9.0, 2.0]), vec![-3.0 + 2.0]);
        assert_eq!(h.outputs(&[16.0, -1.0]), vec![4.0]);
        let bad = [("expr", ParamValue::Text("u2".into()))];
        let e = testkit::build(&kind, &bad).err().unwrap();
        assert!(e.contains("unknown parameter 'u2'"), "{e:?}");
    }
}
