//! Lookup tables.

use super::common::{bracket, in_out, increasing, interp1, quantity};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params};

/// 1-D lookup: `y = table(u)` by linear interpolation between `breakpoints` (strictly
/// increasing), held at the end values outside them.
pub struct Lookup1d {
    xs: Vec<f64>,
    ys: Vec<f64>,
}

impl Block for Lookup1d {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = interp1(&self.xs, &self.ys, io.u[0]);
    }
}

pub fn build_1d(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let xs = increasing(
        p,
        "breakpoints",
        &[0.0, 1.0],
        1,
        (q.si_unit(), "input breakpoints, increasing"),
    )?;
    let ys = p.list(
        "values",
        &[0.0, 1.0],
        out.si_unit(),
        "output at each breakpoint",
    )?;
    if ys.len() != xs.len() {
        return Err(ParamError::new(
            "values",
            format!(
                "needs one value per breakpoint: {} breakpoints, {} values",
                xs.len(),
                ys.len()
            ),
        ));
    }
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", out, "interpolated value"),
        Lookup1d { xs, ys },
    ))
}

/// 2-D lookup: `y = table(u1, u2)` by bilinear interpolation; `u1` selects along `rows`,
/// `u2` along `cols` (both strictly increasing, >= 2 entries), clamped at the edges.
/// `table` has one row per entry of `rows`, one column per entry of `cols`.
/// `u1` has the quantity `quantity`, `u2` the quantity `quantity2`.
pub struct Lookup2d {
    rows: Vec<f64>,
    cols: Vec<f64>,
    /// Row-major, rows.len() x cols.len().
    table: Vec<f64>,
}

impl Block for Lookup2d {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (i, s) = bracket(&self.rows, io.u[0]);
        let (j, r) = bracket(&self.cols, io.u[1]);
        let nc = self.cols.len();
        let at = |a: usize, b: usize| self.table[a * nc + b];
        let v0 = at(i, j) + r * (at(i, j + 1) - at(i, j));
        let v1 = at(i + 1, j) + r * (at(i + 1, j + 1) - at(i + 1, j));
        y[0] = v0 + s * (v1 - v0);
    }
}

pub fn build_2d(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let q2 = quantity(
        p,
        "quantity2",
        q.name(),
        "quantity of u2 (default: that of u1)",
    )?;
    let rows = increasing(p, "rows", &[0.0, 1.0], 2, (q.si_unit(), "u1 breakpoints"))?;
    let cols = increasing(p, "cols", &[0.0, 1.0], 2, (q2.si_unit(), "u2 breakpoints"))?;
    let t = p.table(
        "table",
        &[vec![0.0, 0.0], vec![0.0, 1.0]],
        out.si_unit(),
        "output, one row per entry of rows, one column per entry of cols",
    )?;
    if t.len() != rows.len() {
        return Err(ParamError::new(
            "table",
            format!(
                "needs {} rows (one per entry of rows), got {}",
                rows.len(),
                t.len()
            ),
        ));
    }
    let mut table = Vec::with_capacity(rows.len() * cols.len());
    for (i, row) in t.iter().enumerate() {
        if row.len() != cols.len() {
            return Err(ParamError::new(
                "table",
                format!(
                    "row {i} needs {} values (one per entry of cols), got {}",
                    cols.len(),
                    row.len()
                ),
            ));
        }
        table.extend_from_slice(row);
    }

    Ok(Built::new(
        BlockSpec::new()
            .input("u1", q, "row input")
            .input("u2", q2, "column input")
            .output("y", out, "interpolated value"),
        Lookup2d { rows, cols, table },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};

    #[test]
    fn tables_interpolate_and_clamp() {
        let k1 = BlockKind {
            name: "lookup_1d",
            category: "signal",
            summary: "",
            build: build_1d,
        };
        let h = Harness::new(
            testkit::build(
                &k1,
                &[
                    ("breakpoints", ParamValue::List(vec![0.0, 1.0, 3.0])),
                    ("values", ParamValue::List(vec![0.0, 2.0, 0.0])),
                ],
            )
            .unwrap(),
        );
        assert_eq!(h.outputs(&[0.5]), vec![1.0]);
        assert_eq!(h.outputs(&[2.0]), vec![1.0]);
        assert_eq!(h.outputs(&[-5.0]), vec![0.0]);
        assert_eq!(h.outputs(&[5.0]), vec![0.0]);
        assert!(testkit::build(&k1, &[("breakpoints", ParamValue::List(vec![1.0, 0.0]))]).is_err());

        let k2 = BlockKind {
            name: "lookup_2d",
            category: "signal",
            summary: "",
            build: build_2d,
        };
        let h = Harness::new(testkit::build(&k2, &[]).unwrap());
        assert!((h.outputs(&[0.5, 0.5])[0] - 0.25).abs() < 1e-15);
        assert!((h.outputs(&[2.0, 0.5])[0] - 0.5).abs() < 1e-15);
    }
}
