//! `servoscope bode MODEL --from x_cmd --to x`: the model linearised at an operating
//! point (at rest, settled), and its frequency response.

use super::common::{load_model, overrides, registry, settings};
use crate::args::BodeArgs;
use servoscope_analysis::linearize::{linearize_settled, log_frequencies};
use servoscope_engine::{Error, Result};

pub fn bode(a: &BodeArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let lin = linearize_settled(
        &model,
        &registry(),
        &overrides(&a.sim),
        &settings(&model, &a.sim),
        &crate::values::scope(&a.at),
    )?;
    let i = lin.input_index(&a.from).ok_or_else(|| {
        Error::Usage(format!(
            "no inport '{}' (inports: {})",
            a.from,
            lin.input_names.join(", ")
        ))
    })?;
    let o = lin.output_index(&a.to).ok_or_else(|| {
        Error::Usage(format!(
            "no outport '{}' (outports: {})",
            a.to,
            lin.output_names.join(", ")
        ))
    })?;
    let f = log_frequencies(a.f_lo, a.f_hi, a.points.max(2));
    let frf = lin.frf(i, o, &f);
    println!("{:>10} {:>10} {:>10}", "f (Hz)", "gain dB", "phase deg");
    let mut csv = String::from("f,gain_db,phase_deg\n");
    for k in 0..frf.freq.len() {
        let db = 20.0 * frf.mag[k].log10();
        println!("{:>10.3} {:>10.3} {:>10.2}", frf.freq[k], db, frf.phase[k]);
        csv.push_str(&format!("{},{db},{}\n", frf.freq[k], frf.phase[k]));
    }
    let mut poles: Vec<String> = lin
        .poles()
        .iter()
        .filter(|p| p.im >= 0.0)
        .map(|p| format!("{:.1}{:+.1}i", p.re, p.im))
        .collect();
    poles.truncate(12);
    println!("poles (rad/s): {}", poles.join(", "));
    if let Some(out) = &a.out {
        servoscope_analysis::io::atomic_write(out, csv.as_bytes())?;
    }
    Ok(())
}
