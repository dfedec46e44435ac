//! The reference actuator against the reference document's derived numbers and
//! against the independent reference data (when ../shared is present).

mod common;

use common::{ddv, nrmse, shared};
use servoscope_analysis::experiment::{run_experiment, Experiment};
use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, Inputs, RunSpec, Series};

/// Step response of x to a command step of `amp` at t = 0.
fn step(amp: f64, t_end: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let model = ddv();
    let mut c = model
        .compile(&servoscope_blocks::registry(), &Scope::new())
        .unwrap();
    let mut inputs = Inputs::none(&c);
    inputs.series[0] = Some(Series::new(vec![0.0, 1e-6], vec![0.0, amp]));
    let spec = RunSpec {
        t_start: 0.0,
        t_end,
        breakpoints: vec![1e-6],
        probes: vec!["piston.v".into()],
        ..RunSpec::default()
    };
    let tr = simulate(
        &mut c,
        &model.diagram.simulation,
        &mut inputs,
        &spec,
        &mut |_| true,
    )
    .unwrap();
    (
        tr.time.clone(),
        tr.channel("x").unwrap().to_vec(),
        tr.channel("piston.v").unwrap().to_vec(),
    )
}

#[test]
fn one_millimetre_step_overshoots_4_3_percent_and_rises_in_43_ms() {
    let (t, x, _) = step(1e-3, 0.3);
    let peak = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let overshoot = (peak - 1e-3) / 1e-3 * 100.0;
    let t90 = t
        .iter()
        .zip(&x)
        .find(|(_, &v)| v >= 0.9e-3)
        .map(|(t, _)| *t)
        .unwrap();
    eprintln!("overshoot {overshoot:.2} %, 90 % at {:.1} ms", t90 * 1e3);
    assert!((overshoot - 4.3).abs() < 0.4, "overshoot {overshoot:.2} %");
    assert!((t90 - 0.043).abs() < 0.002, "90 % at {:.1} ms", t90 * 1e3);
}

#[test]
fn no_load_rate_at_saturation_is_0_093_m_per_s() {
    let (_, _, v) = step(40e-3, 0.3);
    let vmax = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    eprintln!("rate at saturation {vmax:.4} m/s");
    assert!((vmax - 0.093).abs() < 0.003, "rate {vmax:.4} m/s");
}

#[test]
fn matches_the_independent_reference_data_on_every_channel() {
    let Some(dir) = shared("cases/p0_nominal/clean") else {
        return;
    };
    let model = ddv();
    let reg = servoscope_blocks::registry();
    for name in [
        "step_small",
        "step_large",
        "sine_low",
        "sweep_small",
        "sweep_large",
        "load_hold",
    ] {
        let exp = Experiment::from_file(&dir.join(format!("{name}.csv")), &[]).unwrap();
        let tr =
            run_experiment(&model, &reg, &Scope::new(), &exp, &model.diagram.simulation).unwrap();
        for ch in ["x", "xv", "pa", "pb"] {
            let e = nrmse(exp.table.column(ch).unwrap(), tr.channel(ch).unwrap());
            assert!(e < 0.005, "{name} {ch}: NRMSE {:.4} %", 100.0 * e);
            assert!(
                e < 1e-4,
                "{name} {ch}: NRMSE {:.5} % (observed below 0.006 %)",
                100.0 * e
            );
        }
    }
}
