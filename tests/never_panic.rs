//! Property tests: the RON loader, the expression evaluator, the compiler, a short
//! simulation and the CSV reader answer every input with a value or an error, never a
//! panic. Inputs are random bytes and random edits of the real models and bench-style
//! CSV files. A longer run: `PROPTEST_CASES=100000 cargo test --test
//! never_panic` (CI runs the default 256 cases per property).

mod common;

use proptest::prelude::*;
use servoscope_analysis::io::csv::{read_table_from, write_table, ReadOptions};
use servoscope_engine::expr::{self, Scope};
use servoscope_engine::load::{parse_diagram, to_ron};
use servoscope_engine::Model;
use servoscope_engine::{simulate, Inputs, RunSpec};
use std::time::{Duration, Instant};

/// Fragments that break RON, expressions and parameter values in interesting ways.
const TOKENS: &[&str] = &[
    "\"",
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ",",
    ":",
    "-",
    "\n",
    "1e400",
    "-1e400",
    "NaN",
    "inf",
    "-1",
    "0",
    "0.0.0",
    "18446744073709551616",
    "\"1 bar bar\"",
    "\"2*pi*\"",
    "\"x/0\"",
    "\"stiff\"",
    "\"rk4\"",
    "kind",
    "\"mass\"",
    "\"subsystem\"",
    "inline: (",
    "file: \"",
    "Some(",
    "None",
    "é",
    "\u{0}",
    "//",
    "/*",
    "1e-300",
    "\"sqrt(-1)\"",
    "dt: Some(0.0)",
];

/// One edit of a text: where (as a fraction of its length), how much to delete, what to
/// insert.
#[derive(Clone, Debug)]
struct Edit {
    at: f64,
    delete: usize,
    insert: String,
}

fn edit() -> impl Strategy<Value = Edit> {
    let insert = prop_oneof![
        proptest::sample::select(TOKENS).prop_map(str::to_string),
        "[ -~]{0,12}",
        any::<u32>().prop_map(|n| n.to_string()),
    ];
    (0.0..1.0f64, 0usize..24, insert).prop_map(|(at, delete, insert)| Edit { at, delete, insert })
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for e in edits {
        let at = ((e.at * bytes.len() as f64) as usize).min(bytes.len());
        let end = (at + e.delete).min(bytes.len());
        bytes.splice(at..end, e.insert.bytes());
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn model_texts() -> Vec<String> {
    [
        "ddv_actuator",
        "position_servo_hopsan",
        "eha_hussain",
        "sea_bench",
    ]
    .iter()
    .map(|m| std::fs::read_to_string(common::root().join(format!("models/{m}.ron"))).unwrap())
    .collect()
}

/// Loads, compiles and briefly runs a model text; any outcome but a panic is fine.
fn exercise_model(text: &str) {
    let Ok(diagram) = parse_diagram(text, "fuzz.ron") else {
        return;
    };
    // What loads must also save.
    let _ = to_ron(&diagram).expect("a loaded diagram saves");
    let model = Model::from_diagram(diagram);
    let Ok(mut compiled) = model.compile(&servoscope_blocks::registry(), &Scope::new()) else {
        return;
    };
    let sim = model.diagram.simulation.clone();
    let spec = RunSpec {
        t_start: 0.0,
        t_end: sim.t_end.min(0.01),
        ..RunSpec::default()
    };
    let mut inputs = Inputs::none(&compiled);
    // Cancel after a short wall time: an edited model may be slow, not wrong.
    let started = Instant::now();
    let _ = simulate(&mut compiled, &sim, &mut inputs, &spec, &mut |_| {
        started.elapsed() < Duration::from_millis(50)
    });
}

fn csv_text() -> impl Strategy<Value = String> {
    let header = proptest::sample::select(
        &[
            "t,x,p_a [bar]",
            "time [ms];x (mm);p_b[psi]",
            "t\tx\ty",
            "\u{feff}\"t\",\"x\"",
        ][..],
    );
    let cell = prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        "-?[0-9]{1,4}([.,][0-9]{0,4})?(e-?[0-9]{1,3})?",
        "[ -~]{0,6}",
    ];
    let row = proptest::collection::vec(cell, 0..5);
    (header, proptest::collection::vec(row, 0..8), any::<bool>()).prop_map(|(h, rows, semi)| {
        let sep = if semi || h.contains(';') { ";" } else { "," };
        let mut text = format!("{h}\n");
        for r in rows {
            text.push_str(&r.join(sep));
            text.push('\n');
        }
        text
    })
}

proptest! {
    #[test]
    fn random_bytes_never_panic_the_loader_or_the_csv_reader(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = parse_diagram(&text, "fuzz.ron");
        let _ = read_table_from(&bytes[..], "fuzz.csv", &ReadOptions::default());
    }

    #[test]
    fn edited_models_load_compile_and_run_or_explain(which in 0usize..4, edits in proptest::collection::vec(edit(), 1..4)) {
        let texts = model_texts();
        exercise_model(&apply(&texts[which], &edits));
    }

    #[test]
    fn expressions_evaluate_or_explain(text in "[-+*/^() 0-9a-z.,e]{0,24}") {
        let mut scope = Scope::new();
        scope.insert("a".into(), 2.0);
        let _ = expr::eval(&text, &scope);
        let _ = expr::names(&text);
    }

    #[test]
    fn bench_style_csv_files_read_or_explain(text in csv_text(), edits in proptest::collection::vec(edit(), 0..3)) {
        let text = apply(&text, &edits);
        let _ = read_table_from(text.as_bytes(), "fuzz.csv", &ReadOptions::default());
    }

    #[test]
    fn written_tables_read_back_bit_identical(
        start in -1e6..1e6f64,
        steps in proptest::collection::vec(1e-6..1e3f64, 0..19),
        column in proptest::collection::vec(prop_oneof![any::<f64>().prop_filter("finite", |v| v.is_finite()), Just(-0.0), Just(5e-324)], 20),
    ) {
        let time: Vec<f64> = std::iter::once(start)
            .chain(steps.iter().scan(start, |t, dt| {
                *t += dt;
                Some(*t)
            }))
            .collect();
        let column = &column[..time.len()];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        write_table(&path, &["y"], &time, &[column]).unwrap();
        let table = servoscope_analysis::io::csv::read_table(&path, &ReadOptions::default()).unwrap();
        prop_assert_eq!(&table.time, &time);
        let back = table.column("y").unwrap();
        prop_assert!(back.iter().zip(column).all(|(a, b)| a.to_bits() == b.to_bits()), "{:?} vs {:?}", back, column);
    }
}
