//! `servoscope bode MODEL --from x_cmd --to x`: the model linearised at an operating
//! point (at rest, settled), and its frequency response.

use super::common::{load_model, overrides, registry};
use crate::args::BodeArgs;
use servoscope_analysis::linearize::{linearize, log_frequencies};
use servoscope_engine::{simulate, Error, Inputs, Result, RunSpec};

pub fn bode(a: &BodeArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let reg = registry();
    let sets = overrides(&a.sim.set)?;
    let mut compiled = model.compile(&reg, &sets)?;
    let mut u0: Vec<f64> = compiled.inputs().iter().map(|i| i.default).collect();
    for at in &a.at {
        let (k, v) = at
            .split_once('=')
            .ok_or_else(|| Error::Usage(format!("--at {at}: expected NAME=VALUE")))?;
        let i = compiled
            .inputs()
            .iter()
            .position(|p| p.name == k.trim())
            .ok_or_else(|| Error::Usage(format!("--at {at}: no inport '{k}'")))?;
        u0[i] = servoscope_engine::expr::eval(v, &Default::default())
            .map_err(|e| Error::Usage(format!("--at {at}: {e}")))?;
    }
    // Settle at the operating point (1 s of constant inputs), then linearise there.
    let sim = super::common::settings(&model, &a.sim);
    let mut inputs = Inputs {
        series: u0
            .iter()
            .map(|v| Some(servoscope_engine::Series::new(vec![0.0, 1.0], vec![*v, *v])))
            .collect(),
    };
    let spec = RunSpec {
        t_start: 0.0,
        t_end: 1.0,
        output_times: Some(vec![1.0]),
        ..RunSpec::default()
    };
    let x0 = simulate(&mut compiled, &sim, &mut inputs, &spec, &mut |_| true)?.final_state;
    let mut fresh = model.compile(&reg, &sets)?;
    let lin = linearize(&mut fresh, 0.0, &x0, &u0)?;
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
