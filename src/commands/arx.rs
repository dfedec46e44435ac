//! `servoscope arx FIT.csv [VALIDATE.csv] -i x_cmd -o x`: ARX or ARMAX identification.

use crate::args::ArxArgs;
use servoscope_analysis::arx::{arx as fit_arx, els, fit_percent};
use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::whiteness::whiteness;
use servoscope_engine::{Error, Result};

pub fn arx(a: &ArxArgs) -> Result<()> {
    let load = |p: &std::path::Path| -> Result<(Vec<f64>, Vec<f64>)> {
        let e = Experiment::from_file(p, &a.map)?;
        e.table.require(&[&a.input, &a.output])?;
        Ok((
            e.table.column(&a.input).unwrap_or_default().to_vec(),
            e.table.column(&a.output).unwrap_or_default().to_vec(),
        ))
    };
    let (u, y) = load(&a.fit)?;
    let model = if a.nc > 0 {
        els(&y, &u, a.na, a.nb, a.nc, a.nk, 50)?
    } else {
        fit_arx(&y, &u, a.na, a.nb, a.nk)?
    };
    println!(
        "{:?} model, na {} nb {} nc {} nk {}",
        model.method, a.na, a.nb, a.nc, a.nk
    );
    println!("  a = {:?}", model.a);
    println!("  b = {:?}", model.b);
    if !model.c.is_empty() {
        println!("  c = {:?}", model.c);
    }
    println!("  static gain {:.6e}", model.static_gain());
    let (uv, yv) = match &a.validate {
        Some(p) => load(p)?,
        None => (u, y),
    };
    if yv.len() <= a.na.max(a.nb + a.nk) {
        return Err(Error::Data(
            "validation record too short for these orders".into(),
        ));
    }
    let one_step = model.predict(&yv, &uv);
    let sim = model.simulate(&uv, &yv[..a.na.min(yv.len())]);
    println!(
        "validation ({}): fit {:.2} % one step ahead, {:.2} % simulated",
        a.validate
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "fit record".into()),
        fit_percent(&yv, &one_step),
        fit_percent(&yv, &sim)
    );
    if let Some(w) = whiteness(&model.residuals(&yv, &uv), 25) {
        println!(
            "residuals: Ljung-Box Q {:.1} (99 % threshold {:.1}): {}",
            w.q,
            w.q_threshold,
            if w.white {
                "white"
            } else {
                "not white: the model misses dynamics"
            }
        );
    }
    Ok(())
}
