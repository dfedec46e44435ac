//! The same model, data and seed give bit-identical results, run to run and with one or
//! two threads.

mod common;

use servoscope_analysis::compare;
use servoscope_analysis::synth::{reference_inputs, synthesize, REFERENCE_NOISE};
use servoscope_engine::expr::Scope;

#[test]
fn comparisons_are_bit_identical_across_runs_and_thread_counts() {
    let model = common::ddv();
    let reg = servoscope_blocks::registry();
    let sim = model.diagram.simulation.clone();
    let make = || -> Vec<_> {
        ["step_small", "load_hold", "sine_low"]
            .iter()
            .enumerate()
            .map(|(k, n)| {
                synthesize(
                    &model,
                    &reg,
                    &Scope::new(),
                    &reference_inputs(n).unwrap(),
                    &REFERENCE_NOISE,
                    5 + k as u64,
                    &sim,
                )
                .unwrap()
            })
            .collect()
    };
    let (a, b) = (make(), make());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            x.table.columns, y.table.columns,
            "seeded data is reproducible"
        );
    }
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| compare(&model, &reg, &Scope::new(), &a, &sim).unwrap())
    };
    let (one, two, again) = (run(1), run(2), run(2));
    for c in [&two, &again] {
        assert_eq!(one.chi2.to_bits(), c.chi2.to_bits());
        for (e1, e2) in one.experiments.iter().zip(&c.experiments) {
            assert_eq!(e1.simulated, e2.simulated, "{}", e1.name);
        }
    }
}
