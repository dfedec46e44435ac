//! Static arithmetic blocks.

use super::common::{in_out, quantity};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// Gain: `y = k u`. Input `u` [`quantity`], output `y` [`out`]. Params: `k` = 1,
/// `quantity` = "signal", `out` = quantity.
pub struct Gain {
    k: f64,
}

impl Block for Gain {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.k * io.u[0];
    }
}

pub fn build_gain(p: &Params) -> ParamResult<Built> {
    let k = p.number("k", 1.0)?;
    let (q, out) = in_out(p, "signal")?;
    Ok(Built::new(
        BlockSpec::new().input("u", q).output("y", out),
        Gain { k },
    ))
}

/// Sum: `y = s_1 u1 + s_2 u2 + ... + s_N uN` with `s_i` = +1 or -1 from the text `signs`
/// ("+-" is `u1 - u2`; spaces and `|` are ignored). Inputs `u1`..`uN` and output `y`, all
/// [`quantity`]. Params: `signs` = "++", `quantity` = "signal".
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
    let text = p.text("signs", "++")?;
    let q = quantity(p, "quantity", "signal")?;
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
    for i in 0..signs.len() {
        spec = spec.input(format!("u{}", i + 1), q);
    }
    Ok(Built::new(spec.output("y", q), Sum { signs }))
}

/// Product: `y = u1 op2 u2 op3 u3 ...` where each op is `*` or `/` from the text `ops`
/// (its first character applies to u1 and must be `*`; "**" is `u1 u2`, "*/" is `u1 / u2`).
/// Inputs `u1`..`uN`: `u1` [`quantity`], the others [`q2`, `q3`, ...] (default `quantity`);
/// output `y` [`out`]. A zero divisor gives an infinite value, which the engine reports.
/// Params: `ops` = "**", `quantity` = "signal", `q2`.. , `out` = quantity.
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
    let text = p.text("ops", "**")?;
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
    let mut spec = BlockSpec::new().input("u1", q);
    for i in 1..divide.len() {
        let qi = quantity(p, &format!("q{}", i + 1), q.name())?;
        spec = spec.input(format!("u{}", i + 1), qi);
    }
    Ok(Built::new(spec.output("y", out), Product { divide }))
}

/// Absolute value: `y = |u|`. Input `u`, output `y`, both [`quantity`] (default "signal").
pub struct Abs;

impl Block for Abs {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.u[0].abs();
    }
}

pub fn build_abs(p: &Params) -> ParamResult<Built> {
    let q = quantity(p, "quantity", "signal")?;
    Ok(Built::new(
        BlockSpec::new().input("u", q).output("y", q),
        Abs,
    ))
}

/// Sign: `y = +1` for `u > dead_band`, `-1` for `u < -dead_band`, 0 in between; with
/// `width` > 0 the smooth sign `y = tanh(u / width)` (dead band then ignored).
/// Input `u` [`quantity`, default "signal"], output `y` [`out`, default "signal"].
/// Params: `dead_band` = 0 (>= 0), `width` = 0 (>= 0).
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
    let dead_band = p.non_negative("dead_band", 0.0)?;
    let width = p.non_negative("width", 0.0)?;
    let q = quantity(p, "quantity", "signal")?;
    let out = quantity(p, "out", "signal")?;
    Ok(Built::new(
        BlockSpec::new().input("u", q).output("y", out),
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
