//! The pump-controlled EHA of Ivliev et al. (models/eha_pump.ron, the authors' structure) against
//! their real bench logs (../shared/data/eha_bench, never copied into the repository).
//! Skips with a message when the logs are absent.

mod common;

use common::{nrmse, root, shared};
use servoscope_analysis::experiment::{load_suite, run_experiment, Experiment};
use servoscope_engine::expr::Scope;
use servoscope_engine::Model;

/// Calibration of the authors' structure on four 0 N and 4000 N runs (`servoscope fit
/// models/eha_pump.ron` on L1_P1, L1_P4, L2_P1, L2_P4 of models/eha_bench_suite.ron;
/// mean NRMSE 12.60 % -> 11.87 %), SI values.
const CALIBRATED: &[(&str, f64)] = &[
    ("R_a", 0.3190401),
    ("K_m", 0.08595294),
    ("D_p", 1.591310e-6),
    ("K_L", 1.108863e-13),
    ("k_TP", 5.940518e-7),
    ("beta", 1.194897e9),
    ("p_acc0", 5.961739e5),
    ("B_v", 1.757687e4),
];

fn model() -> Model {
    Model::load(&root().join("models/eha_pump.ron")).expect("models/eha_pump.ron loads")
}

fn suite() -> Option<Vec<Experiment>> {
    shared("data/eha_bench")?;
    Some(load_suite(&root().join("models/eha_bench_suite.ron")).expect("suite loads"))
}

fn calibrated() -> Scope {
    CALIBRATED
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect()
}

/// Position NRMSE (of the measured range) and the simulated pressure extremes.
fn run(model: &Model, scope: &Scope, exp: &Experiment) -> (f64, f64, f64) {
    let reg = servoscope_blocks::registry();
    let tr = run_experiment(model, &reg, scope, exp, &model.diagram.simulation).unwrap();
    let x = nrmse(exp.table.column("x").unwrap(), tr.channel("x").unwrap());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for ch in ["pa", "pb"] {
        for &p in tr.channel(ch).unwrap() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    (x, lo, hi)
}

#[test]
fn suite_lists_the_twelve_bench_logs_with_their_load_levels() {
    let Some(exps) = suite() else { return };
    assert_eq!(exps.len(), 12);
    for e in &exps {
        let level = &e.name[1..2];
        let f = e.overrides["F_load"];
        let want = match level {
            "1" => 0.0,
            "2" => 4000.0,
            _ => 8000.0,
        };
        assert_eq!(f, want, "{}", e.name);
        for ch in ["x_ref", "x", "pa", "pb"] {
            assert!(e.table.column(ch).is_some(), "{}: no {ch}", e.name);
        }
        assert!(e.table.time.len() > 30_000, "{}: 31 s at 1 kHz", e.name);
    }
}

#[test]
fn calibrated_authors_model_tracks_the_bench_position() {
    let Some(exps) = suite() else { return };
    let model = model();
    let scope = calibrated();
    // one run per load level, the short and the long cycle: within the 20 s budget
    for name in ["L1_P1", "L2_P4", "L4_P1", "L4_P4"] {
        let exp = exps.iter().find(|e| e.name == name).unwrap();
        let t0 = std::time::Instant::now();
        let (x, lo, hi) = run(&model, &scope, exp);
        eprintln!(
            "{name}: position NRMSE {:.2} %, pressures {:.1} .. {:.1} bar, {:.2} s",
            100.0 * x,
            lo / 1e5,
            hi / 1e5,
            t0.elapsed().as_secs_f64()
        );
        assert!(x < X_BOUND, "{name}: position NRMSE {:.2} %", 100.0 * x);
        // gauge pressures, nothing beyond the 300 W / 24 V capability. The authors'
        // structure has no cavitation limit: it draws a chamber to about -1 bar (vacuum)
        // when the load is released (measured -1.0 bar at most), so the floor is loose.
        assert!(lo > -1.2e5, "{name}: pressure {:.1} bar", lo / 1e5);
        assert!(hi < 80.0e5, "{name}: pressure {:.1} bar", hi / 1e5);
    }
}

/// Bound on the position NRMSE of the calibrated model. Measured: L1_P1 1.96 %,
/// L2_P4 0.65 %, L4_P1 3.23 %, L4_P4 0.95 % (L4 not fitted); bound with margin.
const X_BOUND: f64 = 0.045;
