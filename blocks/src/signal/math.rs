//! Static arithmetic blocks.

use super::common::{in_out, quantity, ratio_unit};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// Gain: `y = k u`, possibly changing the quantity (`k` then in out/in units).
pub struct Gain {
    k: f64,
}

impl Block for Gain {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.k * io.u[0];
    }
}

pub fn build_gain(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let k = p.number("k", 1.0, &ratio_unit(out, q), "gain")?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", out, "k u"),
        Gain { k },
    ))
}

/// Sum: `y = s_1 u1 + s_2 u2 + ... + s_N uN` with `s_i` = +1 or -1 from the text `signs`
/// ("+-" is `u1 - u2`; spaces and `|` are ignored).
pub struct Sum {
    signs: Vec<f64>,
}

impl Block for Sum {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let mut s = 0.0;
        for (k, u) in self.signs.iter().zip(io.u) {
            s += k * u;
        }
        y[0] = s;
    }
}

pub fn build_sum(p: &Params) -> ParamResult<Built> {
    let text = p.text("signs", "++", "one sign per input, like \"+-\"")?;
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the inputs and the output",
    )?;
    let mut signs = Vec::new();
    for c in text.chars() {
        match c {
            '+' => signs.push(1.0),
            '-' => signs.push(-1.0),
            ' ' | '|' => {}
            _ => {
                return Err(ParamError::new(
                    "signs",
                    format!("only '+' and '-' are allowed (like \"+-\"), got '{c}' in \"{text}\""),
                ))
            }
        }
    }
    if signs.is_empty() {
        return Err(ParamError::new(
            "signs",
            "needs at least one sign, like \"+-\"",
        ));
    }
    let mut spec = BlockSpec::new();
    for (i, s) in signs.iter().enumerate() {
        let sign = if *s > 0.0 { "added" } else { "subtracted" };
        spec = spec.input(format!("u{}", i + 1), q, format!("input {}, {sign}", i + 1));
    }
    Ok(Built::new(
        spec.output("y", q, "the signed sum"),
        Sum { signs },
    ))
}

/// Product: `y = u1 op2 u2 op3 u3 ...` where each op is `*` or `/` from the text `ops`
/// (its first character applies to u1 and must be `*`; "**" is `u1 u2`, "*/" is `u1 / u2`).
/// Input `u1` has the quantity `quantity`, the others `q2`, `q3`, ... (default
/// `quantity`). A zero divisor gives an infinite value, which the engine reports.
pub struct Product {
    divide: Vec<bool>,
}

impl Block for Product {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let mut v = 1.0;
        for (&div, &u) in self.divide.iter().zip(io.u) {
            if div {
                v /= u;
            } else {
                v *= u;
            }
        }
        y[0] = v;
    }
}

pub fn build_product(p: &Params) -> ParamResult<Built> {
    let text = p.text("ops", "**", "one operator per input, * or /, the first *")?;
    let (q, out) = in_out(p, "signal")?;
    let mut divide = Vec::new();
    for c in text.chars() {
        match c {
            '*' | 'x' => divide.push(false),
            '/' => divide.push(true),
            ' ' => {}
            _ => {
                return Err(ParamError::new(
                    "ops",
                    format!("only '*' and '/' are allowed (like \"**\" or \"*/\"), got '{c}'"),
                ))
            }
        }
    }
    if divide.is_empty() {
        return Err(ParamError::new(
            "ops",
            "needs at least one operation, like \"**\"",
        ));
    }
    let mut spec = BlockSpec::new().input("u1", q, "input 1");
    for (i, &div) in divide.iter().enumerate().skip(1) {
        let qi = quantity(
            p,
            &format!("q{}", i + 1),
            q.name(),
            "quantity of this input",
        )?;
        let op = if div { "divides" } else { "multiplies" };
        spec = spec.input(format!("u{}", i + 1), qi, format!("input {}, {op}", i + 1));
    }
    Ok(Built::new(
        spec.output("y", out, "the product"),
        Product { divide },
    ))
}

/// Absolute value: `y = |u|`.
pub struct Abs;

impl Block for Abs {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.u[0].abs();
    }
}

pub fn build_abs(p: &Params) -> ParamResult<Built> {
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", q, "|u|"),
        Abs,
    ))
}

/// Sign: `y = +1` for `u > dead_band`, `-1` for `u < -dead_band`, 0 in between; with
/// `width` > 0 the smooth sign `y = tanh(u / width)` (dead band then ignored).
pub struct Sign {
    dead_band: f64,
    width: f64,
}

impl Block for Sign {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let u = io.u[0];
        y[0] = if self.width > 0.0 {
            (u / self.width).tanh()
        } else if u > self.dead_band {
            1.0
        } else if u < -self.dead_band {
            -1.0
        } else {
            0.0
        };
    }
}

pub fn build_sign(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal", "quantity of the input")?;
    let out = quantity(p, "out", "signal", "quantity of the output")?;
    let dead_band = p.non_negative("dead_band", 0.0, q.si_unit(), "half-width of the zero band")?;
    let width = p.non_negative(
        "width",
        0.0,
        q.si_unit(),
        "smoothing width, y = tanh(u / width) (0 = sharp)",
    )?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", out, "sign of u"),
        Sign { dead_band, width },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit;
    use servoscope_engine::{BlockKind, ParamValue, Quantity};

    fn kind(build: servoscope_engine::registry::BuildFn) -> BlockKind {
        BlockKind {
            name: "t",
            category: "signal",
            summary: "",
            build,
        }
    }

    #[test]
    fn sum_signs_and_ports() {
        let b = testkit::build(
            &kind(build_sum),
            &[
                ("signs", ParamValue::Text("+-+".into())),
                ("quantity", ParamValue::Text("position".into())),
            ],
        )
        .unwrap();
        assert_eq!(b.spec.inputs.len(), 3);
        assert_eq!(b.spec.inputs[2].name, "u3");
        assert_eq!(b.spec.outputs[0].quantity, Quantity::Position);
        let h = testkit::Harness::new(b);
        assert_eq!(h.outputs(&[1.0, 2.0, 4.0]), vec![3.0]);
        assert!(testkit::build(
            &kind(build_sum),
            &[("signs", ParamValue::Text("+a".into()))]
        )
        .is_err());
        let e = testkit::build(
            &kind(build_gain),
            &[("quantity", ParamValue::Text("postion".into()))],
        )
        .err()
        .unwrap();
        assert!(e.contains("position"), "{e}");
    }

    #[test]
    fn product_and_sign() {
        let b = testkit::build(
            &kind(build_product),
            &[("ops", ParamValue::Text("*/".into()))],
        )
        .unwrap();
        assert_eq!(testkit::Harness::new(b).outputs(&[6.0, 3.0]), vec![2.0]);
        let b =
            testkit::build(&kind(build_sign), &[("dead_band", ParamValue::Number(0.1))]).unwrap();
        let h = testkit::Harness::new(b);
        assert_eq!(h.outputs(&[0.05]), vec![0.0]);
        assert_eq!(h.outputs(&[-0.2]), vec![-1.0]);
    }
}
