//! Hopsan's Hydrostatic Transmission (models/hydrostatic_transmission.ron), rebuilt from the
//! library alone: its physics against closed forms (Hopsan's own results are not at hand).

mod common;

use common::root;
use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, Inputs, Model, RunSpec, Trace};

const TAU: f64 = std::f64::consts::TAU;

/// Hopsan's run ends at 10 s, while the speed loop's slow integral (ki 0.02) is still
/// settling (20.28 rad/s there); the steady state is checked at 60 s.
const T_END: f64 = 60.0;

fn run() -> (Model, Trace) {
    let model = Model::load(&root().join("models/hydrostatic_transmission.ron")).unwrap();
    let mut c = model
        .compile(&servoscope_blocks::registry(), &Scope::new())
        .unwrap();
    let sim = model.diagram.simulation.clone();
    assert_eq!(sim.t_end, 10.0, "Hopsan's span");
    let spec = RunSpec {
        t_start: 0.0,
        t_end: T_END,
        output_times: Some((0..=60_000).map(|i| i as f64 * 1e-3).collect()),
        ..RunSpec::default()
    };
    let mut inputs = Inputs::none(&c);
    let tr = simulate(&mut c, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
    (model, tr)
}

fn param(m: &Model, name: &str) -> f64 {
    match &m.diagram.parameters[name].value {
        servoscope_engine::ParamValue::Number(v) => *v,
        other => panic!("{name}: {other:?}"),
    }
}

#[test]
fn motor_speed_follows_the_displacement_ratio_and_relief_caps_the_pressure() {
    let (m, tr) = run();
    let ch = |n: &str| tr.channel(n).unwrap();
    let (omega, eps, p_high, p_low) = (ch("omega"), ch("eps"), ch("p_high"), ch("p_low"));
    let last = tr.time.len() - 1;
    let (d_p, d_m, omega_p) = (param(&m, "D_p"), param(&m, "D_m"), param(&m, "omega_p"));
    let leak = param(&m, "K_cp") + param(&m, "C_im");

    // At rest until the step: no displacement, no motion, the initial pressures.
    let before = tr.time.iter().position(|t| *t >= 4.99).unwrap();
    assert!(omega[before].abs() < 1e-9 && eps[before].abs() < 1e-9);
    assert!((p_high[before] - 1e7).abs() < 1.0 && (p_low[before] - 1e7).abs() < 1.0);

    // Steady: the speed loop holds the reference, and the motor turns at the
    // displacement ratio times the pump speed, less what leaks across pump and motor.
    let dp = p_high[last] - p_low[last];
    let w = omega[last];
    let want = (eps[last] * d_p * omega_p - TAU * leak * dp) / d_m;
    println!(
        "steady omega {w}, eps {}, dp {dp}, p_low {}",
        eps[last], p_low[last]
    );
    assert!((w - 20.0).abs() < 1e-3, "omega {w}");
    assert!((w - want).abs() < 1e-4 * want, "omega {w} vs {want}");

    // The relief valves cap the pressure. At the step the pump (eps = 1) delivers 0.08
    // m^3/s, several times what a relief passes near p_max, so the peak lies between
    // p_max and the full opening's bound. Once the pump's net flow is within the relief's
    // steady capacity at 1.1 p_max, q = x sqrt(dp) with x = min(x0max, (p - p_max) /
    // (Cs + dp Cf)) (Hopsan's law), the high side is under 1.1 p_max within five relief
    // time constants, and stays there while the motor comes up to speed.
    let p_max = param(&m, "p_max");
    let peak = p_high.iter().cloned().fold(f64::MIN, f64::max);
    let q_max = d_p / TAU * omega_p; // the pump's flow at full displacement
    let sqrt_p_nom = 7e6_f64.sqrt();
    let x0max = param(&m, "q_nom") / sqrt_p_nom;
    let bound = (q_max / x0max).powi(2);
    println!("peak p_high {peak}, bound {bound}");
    assert!(peak > p_max && peak < bound, "{peak}");
    let (cs, cf) = (
        sqrt_p_nom / param(&m, "k_cs"),
        1.0 / (param(&m, "k_cf") * sqrt_p_nom),
    );
    let dp_cap = 1.1 * p_max - param(&m, "p_tank");
    let capacity = x0max.min(0.1 * p_max / (cs + dp_cap * cf)) * dp_cap.sqrt();
    let (q_pump, q_motor) = (ch("q_pump"), ch("q_motor"));
    let step = before + 20;
    let within = (step..last)
        .find(|&i| q_pump[i] - q_motor[i] <= capacity)
        .unwrap();
    let settled = tr
        .time
        .iter()
        .position(|t| *t >= tr.time[within] + 5.0 * param(&m, "tau_r"))
        .unwrap();
    let accel_end = omega.iter().position(|w| *w >= 20.0).unwrap();
    println!("capacity {capacity} m^3/s reached at {} s", tr.time[within]);
    assert!(accel_end > settled + 10);
    for (t, p) in tr.time[settled..accel_end]
        .iter()
        .zip(&p_high[settled..accel_end])
    {
        assert!(*p < 1.1 * p_max, "t {t}: {p}");
    }
    // While the relief holds the high side, J domega/dt = D_m/(2 pi) (p_high - p_low).
    let i = (settled + accel_end) / 2;
    let accel = (omega[i + 1] - omega[i - 1]) / (tr.time[i + 1] - tr.time[i - 1]);
    let torque = d_m / TAU * (p_high[i] - p_low[i]);
    let j = param(&m, "J_m");
    println!("accel {accel} vs {}", torque / j);
    assert!(
        (accel - torque / j).abs() < 1e-3 * accel.abs(),
        "{accel} vs {}",
        torque / j
    );
}
