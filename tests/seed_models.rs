//! The reference models of the published systems (docs/sources.md): every models/*.ron compiles and runs, and one
//! behavioural check per model; the Di Rito test shows the paper's key finding.

mod common;

use common::root;
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;
use servoscope_engine::{simulate, Inputs, RunSpec, Series, Trace};

fn load(name: &str) -> Model {
    let path = root().join("models").join(name);
    Model::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Runs `model` over [0, t_end] with the given parameter overrides and inport series
/// (by inport name; the others keep their defaults), outputs every `dt`.
fn run(
    model: &Model,
    overrides: &[(&str, f64)],
    inputs: &[(&str, Series)],
    t_end: f64,
    dt: f64,
) -> Trace {
    let mut scope = Scope::new();
    for (k, v) in overrides {
        scope.insert(k.to_string(), *v);
    }
    let mut c = model
        .compile(&servoscope_blocks::registry(), &scope)
        .unwrap();
    let mut ins = Inputs::none(&c);
    let mut breakpoints = Vec::new();
    for (name, s) in inputs {
        let k = c
            .inputs()
            .iter()
            .position(|ip| ip.name == *name)
            .unwrap_or_else(|| panic!("no inport {name}"));
        breakpoints.extend(s.kinks());
        ins.series[k] = Some(s.clone());
    }
    let n = (t_end / dt).round() as usize;
    let spec = RunSpec {
        t_start: 0.0,
        t_end,
        output_times: Some((0..=n).map(|i| i as f64 * dt).collect()),
        breakpoints,
        ..RunSpec::default()
    };
    simulate(
        &mut c,
        &model.diagram.simulation,
        &mut ins,
        &spec,
        &mut |_| true,
    )
    .unwrap()
}

fn step(t0: f64, after: f64, t_end: f64) -> Series {
    Series::new(
        vec![0.0, t0, t0 + 1e-6, t_end],
        vec![0.0, 0.0, after, after],
    )
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn every_model_compiles_and_runs() {
    let dir = root().join("models");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ron") && !n.ends_with("_suite.ron"))
        .collect();
    names.sort();
    assert!(names.len() >= 12, "{names:?}");
    for name in &names {
        let model = load(name);
        let t_end = model.diagram.simulation.t_end.min(0.05);
        let tr = run(&model, &[], &[], t_end, 1e-3);
        assert!(!tr.is_empty(), "{name}");
        for (ch, v) in tr.names.iter().zip(&tr.values) {
            assert!(v.iter().all(|x| x.is_finite()), "{name}: {ch} not finite");
        }
    }
}

#[test]
fn hopsan_servo_overshoots_to_0_81_m_and_settles_near_0_7() {
    let tr = run(&load("position_servo_hopsan.ron"), &[], &[], 3.0, 1e-3);
    let (t, x) = (&tr.time, tr.channel("x").unwrap());
    let peak = t
        .iter()
        .zip(x)
        .filter(|(t, _)| **t > 1.0 && **t < 1.3)
        .map(|(_, x)| *x)
        .fold(f64::MIN, f64::max);
    let late: Vec<f64> = t
        .iter()
        .zip(x)
        .filter(|(t, _)| **t > 2.0)
        .map(|(_, x)| *x)
        .collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    eprintln!("Hopsan servo: peak {peak:.4} m, late mean {mean:.4} m");
    assert!((peak - 0.81).abs() < 0.01, "peak {peak}");
    assert!((mean - 0.70).abs() < 0.01, "mean {mean}");
}

/// Amplitude ratio of the ram position to a sine demand of `amp` at `freq`, measured over
/// the last two periods of a run of about four periods.
fn dirito_ratio(re_t: f64, amp: f64, freq: f64) -> f64 {
    let model = load("fbw_tandem_dirito.ron");
    let periods = 4.0;
    let t_end = periods / freq;
    let n = 2000;
    let t: Vec<f64> = (0..=n).map(|i| t_end * i as f64 / n as f64).collect();
    let v: Vec<f64> = t
        .iter()
        .map(|t| amp * (2.0 * std::f64::consts::PI * freq * t).sin())
        .collect();
    let tr = run(
        &model,
        &[("re_t", re_t)],
        &[("x_cmd", Series::new(t, v))],
        t_end,
        2e-4,
    );
    let x = tr.channel("x").unwrap();
    let tail: Vec<f64> = tr
        .time
        .iter()
        .zip(x)
        .filter(|(t, _)| **t >= t_end - 2.0 / freq)
        .map(|(_, x)| *x)
        .collect();
    let hi = tail.iter().cloned().fold(f64::MIN, f64::max);
    let lo = tail.iter().cloned().fold(f64::MAX, f64::min);
    (hi - lo) / (2.0 * amp)
}

/// -3 dB bandwidth from the amplitude ratio on a frequency grid (linear interpolation).
fn dirito_bandwidth(re_t: f64, amp: f64) -> f64 {
    let grid = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let r: Vec<f64> = grid.iter().map(|f| dirito_ratio(re_t, amp, *f)).collect();
    let target = 0.5f64.sqrt();
    for k in 1..grid.len() {
        if r[k] < target {
            let s = (r[k - 1] - target) / (r[k - 1] - r[k]);
            return grid[k - 1] + s * (grid[k] - grid[k - 1]);
        }
    }
    panic!("no -3 dB point below 6 Hz: {r:?}");
}

#[test]
fn dirito_bandwidth_depends_on_amplitude_only_with_reynolds_orifices() {
    // 5 % and 0.5 % of the +-20 mm stroke, as in the paper's frequency responses.
    let (large, small) = (1e-3, 1e-4);
    let off = (dirito_bandwidth(0.0, large), dirito_bandwidth(0.0, small));
    let on = (
        dirito_bandwidth(100.0, large),
        dirito_bandwidth(100.0, small),
    );
    eprintln!(
        "Di Rito bandwidth, turbulent orifices: {:.2} Hz at 5 %, {:.2} Hz at 0.5 %",
        off.0, off.1
    );
    eprintln!(
        "Di Rito bandwidth, Reynolds orifices (Re_t 100): {:.2} Hz at 5 %, {:.2} Hz at 0.5 %",
        on.0, on.1
    );
    // Paper: 4 Hz at 5 %, 2 Hz at 0.5 % (hardware and Model 4); Model 1 misses it.
    assert!(on.1 < 0.7 * on.0, "{on:?}");
    assert!(
        (on.0 - 4.0).abs() < 0.6 && (on.1 - 2.0).abs() < 0.6,
        "{on:?}"
    );
    // Without them the small command is not slower (the underlap even speeds it up).
    assert!(off.1 > 0.95 * off.0, "{off:?}");
    assert!((off.0 - on.0).abs() < 0.5, "{off:?} {on:?}");
}

#[test]
fn dirito_models_2_and_3_change_little_model_4_a_lot() {
    // Amplitude ratio at 4 Hz, 0.5 % of stroke (paper Figs 10-14).
    let ratio = |file: &str| {
        let model = load(file);
        let t_end = 1.0;
        let t: Vec<f64> = (0..=2000).map(|i| i as f64 * 5e-4).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|t| 1e-4 * (2.0 * std::f64::consts::PI * 4.0 * t).sin())
            .collect();
        let tr = run(&model, &[], &[("x_cmd", Series::new(t, v))], t_end, 5e-4);
        let x = tr.channel("x").unwrap();
        let tail: Vec<f64> = x[x.len() / 2..].to_vec();
        max_abs(&tail) / 1e-4
    };
    let r: Vec<f64> = (1..=5)
        .map(|n| ratio(&format!("fbw_tandem_dirito_m{n}.ron")))
        .collect();
    eprintln!("Di Rito Models 1-5, amplitude ratio at 4 Hz, 0.5 %: {r:?}");
    assert!(
        (r[1] - r[0]).abs() < 0.03 && (r[2] - r[0]).abs() < 0.03,
        "{r:?}"
    );
    assert!(r[3] < 0.8 * r[0] && (r[4] - r[3]).abs() < 0.03, "{r:?}");
}

#[test]
fn alaydi_small_step_reaches_10_mm_with_little_overshoot() {
    let tr = run(
        &load("servo_actuator_alaydi.ron"),
        &[],
        &[("u_ref", step(0.01, 2.0, 0.5))],
        0.5,
        1e-3,
    );
    let x = tr.channel("x").unwrap();
    let peak = x.iter().cloned().fold(f64::MIN, f64::max);
    let last = *x.last().unwrap();
    let p_s = tr.channel("p_s").unwrap();
    eprintln!(
        "Alaydi: peak {:.3} mm, final {:.3} mm",
        peak * 1e3,
        last * 1e3
    );
    assert!((last - 0.01).abs() < 2e-4, "final {last}");
    assert!(peak < 0.0112, "peak {peak}");
    // The relief (limited integrator) holds the supply at or below 210 bar.
    assert!(
        p_s.iter().all(|p| *p <= 2.1e7 + 1.0),
        "supply above the relief setting"
    );
}

#[test]
fn eha_reaches_its_position_command() {
    let tr = run(
        &load("eha_hussain.ron"),
        &[],
        &[("x_cmd", step(0.01, 5e-3, 0.4))],
        0.4,
        1e-3,
    );
    let x = tr.channel("x").unwrap();
    let peak = x.iter().cloned().fold(f64::MIN, f64::max);
    let t90 = tr
        .time
        .iter()
        .zip(x)
        .find(|(_, x)| **x >= 4.5e-3)
        .map(|(t, _)| *t - 0.01)
        .unwrap();
    eprintln!(
        "EHA: 90 % in {:.1} ms, overshoot {:.1} %",
        t90 * 1e3,
        (peak / 5e-3 - 1.0) * 100.0
    );
    assert!((x.last().unwrap() - 5e-3).abs() < 5e-5);
    assert!(t90 < 0.1 && peak < 5.5e-3, "t90 {t90}, peak {peak}");
}

#[test]
fn hybrid_supply_stays_inside_the_relay_band() {
    let t: Vec<f64> = (0..=2000).map(|i| i as f64 * 1e-3).collect();
    let v: Vec<f64> = t
        .iter()
        .map(|t| 0.01 * (2.0 * std::f64::consts::PI * 2.0 * t).sin())
        .collect();
    let tr = run(
        &load("hybrid_ddv_eha.ron"),
        &[],
        &[("x_cmd", Series::new(t, v))],
        2.0,
        1e-3,
    );
    let dp = tr.channel("dp").unwrap();
    let omega = tr.channel("omega").unwrap();
    let (lo, hi) = dp
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    // Pump cycles: rising edges of the motor speed through half the on speed.
    let starts = omega
        .windows(2)
        .filter(|w| w[0] < 500.0 && w[1] >= 500.0)
        .count();
    eprintln!(
        "hybrid: dP in [{:.3}, {:.3}] MPa, {starts} pump starts",
        lo / 1e6,
        hi / 1e6
    );
    assert!(starts >= 2, "the pump should cycle: {starts}");
    // Band 6.2-6.9 MPa; the motor's spin-up and spin-down overshoot it a little.
    assert!(lo > 6.1e6 && hi < 7.05e6, "dP in [{lo}, {hi}]");
}

#[test]
fn sea_stroke_stays_below_6_mm_under_the_pulse_train() {
    let model = load("sea_bench.ron");
    let tr = run(&model, &[], &[], 2.0, 1e-3);
    let x = tr.channel("x").unwrap();
    let u = tr.channel("u").unwrap();
    let stroke = max_abs(x);
    // The excitation changes level many times (widths 10-60 ms: 33-200 pulses in 2 s).
    let changes = u.windows(2).filter(|w| w[0] != w[1]).count();
    eprintln!(
        "SEA: max stroke {:.2} mm, {changes} level changes",
        stroke * 1e3
    );
    assert!(stroke < 6e-3 && stroke > 1e-3, "stroke {stroke}");
    assert!((30..=210).contains(&changes), "{changes}");
    // The same seed gives the same record.
    let again = run(&model, &[], &[], 2.0, 1e-3);
    assert_eq!(again.channel("u").unwrap(), u);
}
