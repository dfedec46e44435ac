//! The profile of a one-parameter effect over its whole range. A refit can stop in a
//! local minimum of a rugged chi-square: a delay moves switching events across a
//! controller's sample steps, so its chi-square ripples at the scale of a step. The
//! profile, with the other parameters held, finds the basin the refit missed.

use crate::fit::{best_start_scored, FitParam, Objective};
use servoscope_engine::expr::Scope;

/// Points per level of the grid, in the parameter's normalised coordinate.
const POINTS: usize = 9;
/// Levels: each zooms onto the two grid steps around the best point so far.
const LEVELS: usize = 3;

/// The best point of parameter `j`'s profile, the others held at `values`, with its
/// chi-square; None when no point simulates.
pub fn best_on_profile(
    obj: &Objective,
    params: &[FitParam],
    values: &[f64],
    j: usize,
) -> Option<(Vec<f64>, f64)> {
    let p = &params[j];
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let mut seen: Vec<f64> = Vec::new();
    let mut best: Option<(f64, Vec<f64>, f64)> = None;
    for _ in 0..LEVELS {
        let step = (hi - lo) / (POINTS - 1) as f64;
        let grid: Vec<f64> = (0..POINTS)
            .map(|k| lo + k as f64 * step)
            .filter(|z| !seen.iter().any(|s| (s - z).abs() < 1e-12))
            .collect();
        let starts: Vec<Scope> = grid
            .iter()
            .map(|&z| [(p.name.clone(), p.value(z))].into_iter().collect())
            .collect();
        if let Some((v, chi2)) = best_start_scored(obj, params, values, &starts) {
            if best.as_ref().is_none_or(|b| chi2 < b.2) {
                best = Some((p.coordinate(v[j]), v, chi2));
            }
        }
        seen.extend(grid);
        let z = best.as_ref()?.0;
        (lo, hi) = ((z - step).max(0.0), (z + step).min(1.0));
    }
    best.map(|(_, v, chi2)| (v, chi2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::{fit, noise_map, FitOptions, Misfit};
    use crate::io::Table;
    use crate::synth::synthesize;
    use servoscope_engine::Model;

    const TONE: &str = r#"Model(
        name: "tone",
        parameters: {"f": (value: 105.0, unit: "Hz", bounds: (100.0, 140.0), doc: "frequency")},
        blocks: {"tone": (kind: "sine", params: {"amplitude": 1.0, "freq": "f"})},
        outports: [(name: "y", from: "tone.y")],
    )"#;

    /// A 0.1 s tone at 127.3 Hz: the fit from 105 Hz, 2.2 cycles out of phase over the
    /// record, stops in a side lobe; the profile lands in the main lobe.
    #[test]
    fn the_profile_finds_the_basin_a_local_fit_misses() {
        let model = Model::from_text(TONE, "tone.ron").unwrap();
        let reg = servoscope_blocks::registry();
        let sim = model.diagram.simulation.clone();
        let time: Vec<f64> = (0..=100).map(|k| k as f64 * 1e-3).collect();
        let inputs = Table::from_si("tone.csv", time, Default::default());
        let truth: Scope = [("f".to_string(), 127.3)].into_iter().collect();
        let exps = [synthesize(&model, &reg, &truth, &inputs, &[("y", 0.05)], 5, &sim).unwrap()];
        let params = crate::fit::uncertain_params(&model, None).unwrap();
        let obj = Objective {
            model: &model,
            registry: &reg,
            base: Scope::new(),
            exps: &exps,
            sim: &sim,
            noise: noise_map(&exps, &["y".to_string()]),
            misfit: Misfit::Time,
        };
        let local = fit(&obj, &params, &[105.0], &FitOptions::default(), &|_, _| {}).unwrap();
        assert!((local.values[0] - 127.3).abs() > 5.0, "{}", local.values[0]);

        let (best, chi2) = best_on_profile(&obj, &params, &local.values, 0).unwrap();
        // The last level's grid step is 40 Hz / 128.
        assert!((best[0] - 127.3).abs() < 0.4, "{}", best[0]);
        assert!(chi2 < local.chi2_after);
        assert_eq!(obj.chi2_at(&params, &best), Some(chi2));
    }
}
