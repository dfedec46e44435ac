//! Reports and "where it fails" for the commands: fills the engine's report writer
//! from comparisons and diagnoses.

use servoscope_analysis::diagnose::Diagnosis;
use servoscope_analysis::experiment::Experiment;
use servoscope_analysis::freq::frf;
use servoscope_analysis::regions::{
    experiment_regions, failure_regions, rank, Region, RegionKind, RegionOptions,
};
use servoscope_analysis::report::{
    write_report, FrfCurve, FrfPlot, Ladder, Report, Section, TextTable,
};
use servoscope_analysis::Comparison;
use servoscope_engine::Result;
use std::path::Path;

/// Where the model fails: regions of every experiment, strongest first, at most a few
/// per kind so that frequency bands do not crowd out the rest.
pub fn regions(cmp: &Comparison, exps: &[Experiment], inports: &[String]) -> Vec<Region> {
    let opts = RegionOptions::default();
    let mut all = Vec::new();
    for fit in &cmp.experiments {
        let Some(exp) = exps.iter().find(|e| e.name == fit.name) else {
            continue;
        };
        let inputs: Vec<(String, Vec<f64>)> = inports
            .iter()
            .filter_map(|n| exp.table.column(n).map(|c| (n.clone(), c.to_vec())))
            .collect();
        all.extend(failure_regions(fit, &inputs, &opts));
    }
    all.extend(experiment_regions(&cmp.experiments, &opts));
    let (bands, rest): (Vec<Region>, Vec<Region>) = all
        .into_iter()
        .partition(|r| matches!(r.kind, RegionKind::Band { .. }));
    let mut out = rank(rest, 8);
    out.extend(rank(bands, 3));
    out
}

pub fn print_regions(regions: &[Region]) {
    if regions.is_empty() {
        println!("where it fails: nowhere above the noise");
        return;
    }
    println!("where it fails:");
    for r in regions {
        println!("  - {}", r.text);
    }
}

fn table(cmp: &Comparison) -> TextTable {
    TextTable {
        header: [
            "experiment",
            "channel",
            "NRMSE %",
            "max error",
            "correlation",
            "chi2/N",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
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

/// Bode comparisons (H1, Welch, coherence gate 0.9) from the first driven input to every
/// measured channel, for experiments rich enough in frequency (more than 8 coherent bins).
pub fn bode_plots(cmp: &Comparison, exps: &[Experiment], inports: &[String]) -> Vec<FrfPlot> {
    let mut out = Vec::new();
    for fit in &cmp.experiments {
        let Some(exp) = exps.iter().find(|e| e.name == fit.name) else {
            continue;
        };
        let Some((input, u)) = inports.iter().find_map(|n| {
            exp.table
                .column(n)
                .filter(|c| c.iter().any(|v| *v != c[0]))
                .map(|c| (n.clone(), c))
        }) else {
            continue;
        };
        let fs = 1.0 / ((fit.time[fit.time.len() - 1] - fit.time[0]) / (fit.time.len() - 1) as f64);
        for (c, ch) in fit.channels.iter().enumerate() {
            let measured = frf(u, &fit.measured[c], fs, 1024);
            if measured.gate(0.9).len() <= 8 {
                continue;
            }
            let model = frf(u, &fit.simulated[c], fs, 1024);
            out.push(FrfPlot {
                title: format!("{}: {} / {}", fit.name, ch.channel, input),
                input: input.clone(),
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
                min_coherence: Some(0.9),
            });
        }
    }
    out
}

/// A comparison report: the table, the plots with failure regions shaded, Bode plots.
pub fn comparison_report(
    dir: &Path,
    title: &str,
    cmp: &Comparison,
    regions: Vec<Region>,
    frfs: Vec<FrfPlot>,
) -> Result<()> {
    let report = Report {
        title: title.to_string(),
        sections: vec![Section {
            heading: format!("Errors (mean NRMSE {:.4} %)", 100.0 * cmp.error),
            paragraphs: regions.iter().map(|r| r.text.clone()).collect(),
            table: Some(table(cmp)),
        }],
        fits: cmp.experiments.clone(),
        regions,
        ladders: Vec::new(),
        frfs,
    };
    let index = write_report(dir, &report)?;
    println!("report: {}", index.display());
    Ok(())
}

/// A diagnosis report: ranking, evidence, the error ladder and the improved fits.
pub fn diagnosis_report(
    dir: &Path,
    title: &str,
    d: &Diagnosis,
    improved: Option<&Comparison>,
    regions: Vec<Region>,
    history: &[(String, f64)],
) -> Result<()> {
    let steps = d.ladder(history);
    let ranking = TextTable {
        header: [
            "rank",
            "effect",
            "block",
            "error %",
            "BIC gain",
            "CV gain",
            "significant",
            "evidence",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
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
    };
    let verdict = match d.best() {
        Some(c) => format!("Verdict: {} on {}. {}", c.effect, c.block, c.evidence),
        None => {
            "Verdict: none. No candidate is significant: calibration explains the data.".to_string()
        }
    };
    let mut sections = vec![Section {
        heading: "Diagnosis".into(),
        paragraphs: vec![verdict],
        table: Some(ranking),
    }];
    if let Some(c) = &d.calibrated.comparison {
        sections.push(Section {
            heading: "Where the calibrated model fails".into(),
            paragraphs: regions.iter().map(|r| r.text.clone()).collect(),
            table: Some(table(c)),
        });
    }
    let report = Report {
        title: title.to_string(),
        sections,
        fits: improved
            .or(d.calibrated.comparison.as_ref())
            .map(|c| c.experiments.clone())
            .unwrap_or_default(),
        regions,
        ladders: vec![Ladder {
            title: "Error ladder".into(),
            metric: "mean NRMSE (%)".into(),
            steps,
        }],
        frfs: Vec::new(),
    };
    let index = write_report(dir, &report)?;
    println!("report: {}", index.display());
    Ok(())
}
