//! `servoscope blocks [KIND]`: the block library as each kind declares itself (ports with
//! quantity and unit, parameters with unit, default and meaning).

use super::common::registry;
use servoscope_engine::suggest::did_you_mean;
use servoscope_engine::{BlockKind, Error, ParamUse, ParamValue, Port, Registry, Result};

pub fn blocks(kind: Option<&str>) -> Result<()> {
    let reg = registry();
    match kind {
        Some(name) => {
            let k = reg.get(name).ok_or_else(|| {
                Error::Usage(format!(
                    "unknown block kind '{name}'{}; `servoscope blocks` lists them all",
                    did_you_mean(name, reg.names())
                ))
            })?;
            print!("{}", describe(&reg, k));
        }
        None => {
            let text: Vec<String> = reg.kinds().map(|k| describe(&reg, k)).collect();
            print!("{}", text.join("\n"));
        }
    }
    Ok(())
}

/// One kind, built with its defaults: its summary, ports and parameters.
fn describe(reg: &Registry, kind: &BlockKind) -> String {
    let mut out = format!("{} ({})\n  {}\n", kind.name, kind.category, kind.summary);
    match reg.describe(kind.name, &Default::default()) {
        Some(Ok((built, params))) => {
            out += &ports("inputs", &built.spec.inputs);
            out += &ports("outputs", &built.spec.outputs);
            out += &parameters(&params);
        }
        Some(Err(e)) => out += &format!("  (does not build with its defaults: {})\n", e.message),
        None => {}
    }
    out
}

fn ports(title: &str, ports: &[Port]) -> String {
    if ports.is_empty() {
        return String::new();
    }
    let rows: Vec<[String; 3]> = ports
        .iter()
        .map(|p| {
            let q = format!("{} [{}]", p.quantity.name(), p.quantity.si_unit());
            [p.name.clone(), q, p.description.clone()]
        })
        .collect();
    format!("  {title}\n{}", table(&rows))
}

fn parameters(params: &[ParamUse]) -> String {
    if params.is_empty() {
        return String::new();
    }
    let rows: Vec<[String; 4]> = params
        .iter()
        .map(|p| {
            let unit = if p.unit.is_empty() { "-" } else { &p.unit };
            [
                p.name.clone(),
                value(&p.default),
                unit.to_string(),
                p.description.clone(),
            ]
        })
        .collect();
    format!("  parameters\n{}", table(&rows))
}

/// A default as a model file would write it; the "no limit" defaults read as such.
fn value(v: &ParamValue) -> String {
    let number = |x: f64| {
        if x.abs() == f64::MAX {
            "none".to_string()
        } else {
            format!("{x}")
        }
    };
    match v {
        ParamValue::Number(x) => number(*x),
        ParamValue::Text(t) => format!("\"{t}\""),
        ParamValue::List(l) => format!(
            "[{}]",
            l.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", ")
        ),
        ParamValue::Table(t) => {
            let rows: Vec<String> = t
                .iter()
                .map(|r| {
                    format!(
                        "[{}]",
                        r.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", ")
                    )
                })
                .collect();
            format!("[{}]", rows.join(", "))
        }
    }
}

/// Rows indented by four spaces, every column but the last padded to its widest cell.
fn table<const N: usize>(rows: &[[String; N]]) -> String {
    let mut width = [0; N];
    for row in rows {
        for (w, cell) in width.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in rows {
        out += "   ";
        for (i, cell) in row.iter().enumerate() {
            if i + 1 == N {
                out += &format!(" {cell}");
            } else {
                out += &format!(" {cell:<w$}", w = width[i]);
            }
        }
        out += "\n";
    }
    out
}
