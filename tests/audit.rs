//! The data audit on the pump-driven EHA (models/eha_pump.ron): synthetic records that
//! balance, that carry a speed-sensor scale error, and that come from a thicker rod than
//! the model's; then the real bench logs (skipped when ../shared is absent).

mod common;

use common::{pump, root, servoscope, shared};
use servoscope_analysis::audit::{audit, Audit, Check};
use servoscope_analysis::experiment::{load_suite_with, Experiment};
use servoscope_analysis::io::ColumnMap;
use servoscope_engine::expr::Scope;
use std::f64::consts::PI;

/// The model's own record of the cycle, with `truth` set on it, and the speed scaled
/// by `speed_scale` as a miscalibrated sensor would.
fn record(truth: &[(&str, f64)], speed_scale: f64) -> Vec<Experiment> {
    let mut e = pump::record(&pump::model(), &pump::cycle(), truth);
    for w in e.table.columns.get_mut("omega").unwrap() {
        *w *= speed_scale;
    }
    vec![e]
}

/// The model's own records at 0, 4000 and 8000 N, with `truth` set on them.
fn loaded(truth: &[(&str, f64)]) -> Vec<Experiment> {
    pump::loaded(
        &pump::model(),
        &pump::cycle(),
        truth,
        &[0.0, 4000.0, 8000.0],
    )
}

fn audited(exps: &[Experiment]) -> Audit {
    let m = pump::model();
    let sim = m.diagram.simulation.clone();
    audit(
        &m,
        &servoscope_blocks::registry(),
        &Scope::new(),
        exps,
        &sim,
    )
    .unwrap()
}

fn flow_verdict(a: &Audit) -> String {
    let f: Vec<_> = a
        .findings
        .iter()
        .filter(|f| f.check == Check::FlowBalance)
        .collect();
    assert_eq!(f.len(), 3, "{f:?}");
    f[2].text.clone()
}

#[test]
fn the_models_own_record_is_consistent() {
    let a = audited(&record(&[], 1.0));
    let odd: Vec<_> = a.inconsistent().collect();
    assert!(odd.is_empty(), "{odd:#?}");
    assert!(flow_verdict(&a).contains("the data balance as the model's"));
    let x = a.findings.iter().find(|f| f.subject == "x").unwrap();
    assert!(x.text.contains("steps of 2.5000e-5"), "{}", x.text);
}

#[test]
fn a_speed_sensor_reading_high_is_a_scale_error() {
    let a = audited(&record(&[], 1.137));
    let text = flow_verdict(&a);
    assert!(text.contains("a scale error. omega reads 13."), "{text}");
    let pct: f64 = text
        .split("omega reads ")
        .nth(1)
        .and_then(|s| s.split(" %").next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!((pct - 13.7).abs() < 0.5, "{text}");
}

#[test]
fn a_thicker_rod_shows_in_the_retraction_balance_alone() {
    // 50 mm bore; the bench's rod is 26 mm, the model's 20 mm.
    let a_b = PI / 4.0 * (0.05f64.powi(2) - 0.026f64.powi(2));
    let a = audited(&record(&[("A_B", a_b)], 1.0));
    let text = flow_verdict(&a);
    let rod: f64 = text
        .split("the retraction balance fits a ")
        .nth(1)
        .and_then(|s| s.split(" mm").next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no rod in: {text}"));
    assert!((rod - 26.0).abs() < 0.5, "{text}");
    assert!(text.contains("not the model's 20.0 mm"), "{text}");
    let ext = a
        .findings
        .iter()
        .find(|f| f.check == Check::FlowBalance && f.text.starts_with("extension"))
        .unwrap();
    assert!(ext.consistent, "{}", ext.text);
}

#[test]
fn pump_leakage_beyond_the_models_shows_as_a_trend_with_pressure() {
    // The model's pump leaks 1.28e-13 m^3/(s Pa); this one 1.0e-12.
    let leaky = audited(&loaded(&[("K_L", 1.0e-12)]));
    let trend: Vec<_> = leaky
        .findings
        .iter()
        .filter(|f| f.text.contains("per 10 bar"))
        .collect();
    assert_eq!(trend.len(), 1, "{:#?}", leaky.findings);
    let more: f64 = trend[0]
        .text
        .split("about ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no leakage in: {}", trend[0].text));
    let truth = 1.0e-12 - 1.28e-13;
    assert!((more / truth - 1.0).abs() < 0.3, "{}", trend[0].text);
    // The model's own pump: no trend.
    let own = audited(&loaded(&[]));
    assert!(
        own.findings.iter().all(|f| !f.text.contains("per 10 bar")),
        "{:#?}",
        own.findings
    );
}

#[test]
fn a_map_on_the_command_line_binds_a_column_of_every_suite_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("run.csv"),
        "t;pos_mm;speed_rpm\n0;0;0\n0.001;0.5;60\n",
    )
    .unwrap();
    let suite = dir.path().join("suite.ron");
    std::fs::write(
        &suite,
        r#"Suite(experiments: [(name: "r", file: "run.csv", maps: ["x=pos_mm:mm", "omega=pos_mm:mm"])])"#,
    )
    .unwrap();
    let extra: ColumnMap = "omega=speed_rpm:rpm".parse().unwrap();
    let exps = load_suite_with(&suite, &[extra]).unwrap();
    let t = &exps[0].table;
    assert_eq!(t.column("x").unwrap()[1], 0.5e-3);
    // The command line's binding replaces the suite's: 60 rpm is 2 pi rad/s.
    assert!((t.column("omega").unwrap()[1] - 2.0 * PI).abs() < 1e-12);
}

#[test]
fn the_bench_balance_says_what_seed_004_found_by_hand() {
    if shared("data/eha_bench").is_none() {
        return;
    }
    let (ok, out, err) = servoscope(
        &[
            "audit",
            "models/eha_pump.ron",
            "--suite",
            "models/eha_bench_suite.ron",
            "--map",
            "omega=EXP_Velocity:rpm",
        ],
        &root(),
    );
    assert!(ok, "{err}");
    let pct = |dir: &str| -> f64 {
        out.split(&format!("{dir}: omega per unit of x velocity is "))
            .nth(1)
            .and_then(|s| s.split(" %").next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no {dir} balance in:\n{out}"))
    };
    // The logged speed is about 14 % high (16.65 against 14.65 rpm per count and ms),
    // and the retraction plateaus turn below what a 20 mm rod needs.
    assert!((10.0..20.0).contains(&pct("extension")), "{out}");
    assert!((-8.0..-2.0).contains(&pct("retraction")), "{out}");
    let rod: f64 = out
        .split("with omega's scale taken from extension (")
        .nth(1)
        .and_then(|s| s.split("), a ").nth(1))
        .and_then(|s| s.split(" mm").next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no rod in:\n{out}"));
    assert!((25.0..29.0).contains(&rod), "{out}");
}
