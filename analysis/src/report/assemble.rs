//! Reports filled from results: a comparison (errors, failure regions, Bode plots) or a
//! diagnosis (ranking, evidence, error ladder). The front ends write what these return.

use super::{FrfCurve, FrfPlot, Ladder, Report, Section, TextTable};
use crate::diagnose::Diagnosis;
use crate::experiment::{first_varying_input, Experiment};
use crate::freq::{frf, FrfSettings};
use crate::metrics::Comparison;
use crate::regions::{comparison_regions, Region, RegionPolicy};

/// A comparison report: the error table, the plots with failure regions shaded, and the
/// Bode plots `frfs`.
pub fn comparison_report(
    title: &str,
    cmp: &Comparison,
    regions: Vec<Region>,
    frfs: Vec<FrfPlot>,
) -> Report {
    Report {
        title: title.to_string(),
        sections: vec![Section {
            heading: format!("Errors (mean NRMSE {:.4} %)", 100.0 * cmp.error),
            paragraphs: regions.iter().map(|r| r.text.clone()).collect(),
            table: Some(error_table(cmp)),
        }],
        fits: cmp.experiments.clone(),
        regions,
        ladders: Vec::new(),
        frfs,
    }
}

/// A diagnosis report: the ranking with its evidence, where the calibrated model fails
/// (the regions of `policy`; `inports` name the experiments' input columns), the error
/// ladder after the model's earlier versions on these data (`history`, as
/// [`Diagnosis::ladder`] takes it), and the fits of the verdict, else of the calibrated
/// model.
pub fn diagnosis_report(
    title: &str,
    d: &Diagnosis,
    exps: &[Experiment],
    inports: &[String],
    history: &[(String, f64)],
    policy: &RegionPolicy,
) -> Report {
    let calibrated = d.calibrated.comparison.as_ref();
    let regions = calibrated
        .map(|c| comparison_regions(c, exps, inports, policy))
        .unwrap_or_default();
    let mut sections = vec![Section {
        heading: "Diagnosis".into(),
        paragraphs: vec![verdict(d)],
        table: Some(ranking(d)),
    }];
    if let Some(c) = calibrated {
        sections.push(Section {
            heading: "Where the calibrated model fails".into(),
            paragraphs: regions.iter().map(|r| r.text.clone()).collect(),
            table: Some(error_table(c)),
        });
    }
    let improved = d.best().and_then(|c| c.comparison.as_ref());
    Report {
        title: title.to_string(),
        sections,
        fits: improved
            .or(calibrated)
            .map(|c| c.experiments.clone())
            .unwrap_or_default(),
        regions,
        ladders: vec![Ladder {
            title: "Error ladder".into(),
            metric: "mean NRMSE (%)".into(),
            steps: d.ladder(history),
        }],
        frfs: Vec::new(),
    }
}

/// Bode comparisons (H1 estimates, measured against model) from the first varying input
/// of each experiment to every measured channel, for the channels whose measured
/// response has enough coherent bins.
pub fn bode_plots(
    cmp: &Comparison,
    exps: &[Experiment],
    inports: &[String],
    settings: &FrfSettings,
) -> Vec<FrfPlot> {
    let mut out = Vec::new();
    for fit in &cmp.experiments {
        let Some(exp) = exps.iter().find(|e| e.name == fit.name) else {
            continue;
        };
        let Some((input, u)) = first_varying_input(exp, inports) else {
            continue;
        };
        let fs = 1.0 / ((fit.time[fit.time.len() - 1] - fit.time[0]) / (fit.time.len() - 1) as f64);
        for (c, ch) in fit.channels.iter().enumerate() {
            let measured = frf(u, &fit.measured[c], fs, settings.segment);
            if measured.gate(settings.min_coherence).len() <= settings.min_coherent_bins {
                continue;
            }
            let model = frf(u, &fit.simulated[c], fs, settings.segment);
            out.push(FrfPlot {
                title: format!("{}: {} / {}", fit.name, ch.channel, input),
                input: input.to_string(),
                output: ch.channel.clone(),
                curves: vec![
                    FrfCurve {
                        label: "measured".into(),
                        frf: measured,
                    },
                    FrfCurve {
                        label: "model".into(),
                        frf: model,
                    },
                ],
                min_coherence: Some(settings.min_coherence),
            });
        }
    }
    out
}

/// Per experiment and channel: NRMSE, largest error, correlation, chi2/N.
pub fn error_table(cmp: &Comparison) -> TextTable {
    TextTable {
        header: strings(&[
            "experiment",
            "channel",
            "NRMSE %",
            "max error",
            "correlation",
            "chi2/N",
        ]),
        rows: cmp
            .experiments
            .iter()
            .flat_map(|e| {
                e.channels.iter().map(move |c| {
                    vec![
                        e.name.clone(),
                        c.channel.clone(),
                        format!("{:.4}", 100.0 * c.nrmse),
                        format!("{:.4e}", c.max_error),
                        format!("{:.4}", c.correlation),
                        format!("{:.3}", c.chi2 / c.n.max(1) as f64),
                    ]
                })
            })
            .collect(),
    }
}

/// The candidates, best first, with their gains and evidence.
fn ranking(d: &Diagnosis) -> TextTable {
    TextTable {
        header: strings(&[
            "rank",
            "effect",
            "block",
            "error %",
            "BIC gain",
            "CV gain",
            "significant",
            "evidence",
        ]),
        rows: d
            .candidates
            .iter()
            .enumerate()
            .map(|(i, c)| {
                vec![
                    (i + 1).to_string(),
                    c.effect.clone(),
                    c.block.clone(),
                    format!("{:.4}", 100.0 * c.error),
                    format!("{:.1}", c.bic_gain),
                    c.cv_gain
                        .map(|g| format!("{g:.1}"))
                        .unwrap_or_else(|| "-".into()),
                    if c.significant { "yes" } else { "no" }.to_string(),
                    c.evidence.clone(),
                ]
            })
            .collect(),
    }
}

fn verdict(d: &Diagnosis) -> String {
    let mut text = match d.best() {
        Some(c) => format!("Verdict: {} on {}. {}", c.effect, c.block, c.evidence),
        None => format!("Verdict: none: {}.", d.summary),
    };
    if !d.unexplained.is_empty() {
        let misses: Vec<String> = d.unexplained.iter().map(|u| u.words()).collect();
        text += &format!(
            " Still unexplained (no effect of the catalog repairs it): {}.",
            misses.join("; ")
        );
    }
    text
}

fn strings(words: &[&str]) -> Vec<String> {
    words.iter().map(|s| s.to_string()).collect()
}
