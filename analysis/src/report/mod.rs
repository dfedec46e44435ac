//! The report: a self-contained HTML page (index.html) with SVG plots beside it and a
//! machine-readable summary.json, written atomically into one directory. [`assemble`]
//! fills a [`Report`] from comparisons and diagnoses; this module lays it out.

pub mod assemble;
pub mod html;
pub mod plot;

use crate::freq::{compare_frf, Frf, FrfComparison};
use crate::io::atomic_write;
use crate::metrics::ExperimentFit;
use crate::regions::{Region, RegionKind};
use serde::Serialize;
use servoscope_engine::error::{Error, Result};
use std::path::{Path, PathBuf};

pub use assemble::{bode_plots, comparison_report, diagnosis_report, error_table};

/// A plain table of text cells.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TextTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// A text section: a heading, paragraphs and an optional table.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Section {
    pub heading: String,
    pub paragraphs: Vec<String>,
    pub table: Option<TextTable>,
}

/// An error ladder: how the error falls step by step (baseline, calibrated, + effect 1,
/// + effect 2 ...).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Ladder {
    pub title: String,
    /// What the values are, with unit, e.g. "mean NRMSE (%)" or "chi2 / N".
    pub metric: String,
    /// (label, error) per step, in order.
    pub steps: Vec<(String, f64)>,
}

/// One curve of a Bode plot.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrfCurve {
    pub label: String,
    pub frf: Frf,
}

/// A Bode comparison: the first curve is the reference (usually the measurement), the
/// others are compared with it.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrfPlot {
    pub title: String,
    /// Input and output names with units, e.g. "x_cmd (m)".
    pub input: String,
    pub output: String,
    pub curves: Vec<FrfCurve>,
    /// Coherence gate applied to measured curves (e.g. 0.9).
    pub min_coherence: Option<f64>,
}

impl FrfPlot {
    /// Every curve after the first against the first (gated by `min_coherence`).
    pub fn comparisons(&self) -> Vec<(String, FrfComparison)> {
        let Some(reference) = self.curves.first() else {
            return Vec::new();
        };
        let reference = match self.min_coherence {
            Some(g) => reference.frf.gate(g),
            None => reference.frf.clone(),
        };
        self.curves[1..]
            .iter()
            .map(|c| (c.label.clone(), compare_frf(&c.frf, &reference)))
            .collect()
    }
}

/// Everything a report shows.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    pub title: String,
    /// Free text and tables, shown first.
    pub sections: Vec<Section>,
    /// Measured against model, per experiment (plots use the series).
    pub fits: Vec<ExperimentFit>,
    /// Failure regions (shaded on the plots of their experiment and channel).
    pub regions: Vec<Region>,
    pub ladders: Vec<Ladder>,
    pub frfs: Vec<FrfPlot>,
}

/// A file name part from a free name: letters, digits, '-' and '_' kept.
pub(crate) fn file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "unnamed".into()
    } else {
        s
    }
}

/// The files of a report, by role (names relative to the report directory).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Files {
    /// Per experiment, per channel.
    pub fits: Vec<Vec<String>>,
    pub ladders: Vec<String>,
    pub frfs: Vec<String>,
}

/// The regions to shade on the plot of (experiment, channel): time windows and
/// conditions of that channel.
fn regions_for<'a>(regions: &'a [Region], exp: &str, channel: &str) -> Vec<&'a Region> {
    regions
        .iter()
        .filter(|r| {
            r.experiment == exp
                && r.channel == channel
                && !matches!(r.kind, RegionKind::Band { .. } | RegionKind::Experiment)
        })
        .collect()
}

/// Writes `index.html`, one SVG per plot and `summary.json` into `dir` (created if
/// missing), each file atomically. Returns the path of index.html.
pub fn write_report(dir: &Path, report: &Report) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::Load(format!(
            "{}: cannot create the report directory: {e}",
            dir.display()
        ))
    })?;
    let mut files = Files::default();
    for (i, fit) in report.fits.iter().enumerate() {
        let mut names = Vec::new();
        for (c, ch) in fit.channels.iter().enumerate() {
            let name = format!(
                "fit_{i:02}_{}_{}.svg",
                file_stem(&fit.name),
                file_stem(&ch.channel)
            );
            let svg = plot::fit_plot(
                fit,
                c,
                &regions_for(&report.regions, &fit.name, &ch.channel),
            )?;
            atomic_write(&dir.join(&name), svg.as_bytes())?;
            names.push(name);
        }
        files.fits.push(names);
    }
    for (i, ladder) in report.ladders.iter().enumerate() {
        let name = format!("ladder_{i:02}.svg");
        atomic_write(&dir.join(&name), plot::ladder_plot(ladder)?.as_bytes())?;
        files.ladders.push(name);
    }
    for (i, frf) in report.frfs.iter().enumerate() {
        let name = format!("bode_{i:02}.svg");
        atomic_write(&dir.join(&name), plot::bode_plot(frf)?.as_bytes())?;
        files.frfs.push(name);
    }
    let summary = serde_json::json!({
        "title": report.title,
        "sections": report.sections,
        "experiments": report.fits,
        "regions": report.regions,
        "ladders": report.ladders,
        "frf_comparisons": report.frfs.iter().map(|p| serde_json::json!({
            "title": p.title,
            "input": p.input,
            "output": p.output,
            "min_coherence": p.min_coherence,
            "comparisons": p.comparisons().into_iter().map(|(label, c)| serde_json::json!({
                "label": label,
                "rms_mag_db": finite(c.rms_mag_db),
                "rms_phase_deg": finite(c.rms_phase_deg),
                "max_mag_db": [finite(c.max_mag_db.0), finite(c.max_mag_db.1)],
                "max_phase_deg": [finite(c.max_phase_deg.0), finite(c.max_phase_deg.1)],
                "bins": c.freq.len(),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "files": files,
    });
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| Error::Data(format!("summary.json: {e}")))?;
    atomic_write(&dir.join("summary.json"), json.as_bytes())?;
    let index = dir.join("index.html");
    atomic_write(&index, html::page(report, &files).as_bytes())?;
    Ok(index)
}

/// NaN and infinities as JSON null.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freq::frf;
    use crate::regions::{failure_regions, tests::synthetic_fit, RegionOptions};

    #[test]
    fn a_report_of_a_synthetic_fit_has_its_files() {
        let (fit, inputs) = synthetic_fit();
        let regions = failure_regions(&fit, &inputs, &RegionOptions::default());
        assert!(!regions.is_empty());
        // a broadband test: first-order lag, measured with output noise
        let u = crate::freq::tests::gauss(8192, 4);
        let e = crate::freq::tests::gauss(8192, 5);
        let mut y = vec![0.0; u.len()];
        for k in 1..u.len() {
            y[k] = 0.9 * y[k - 1] + 0.1 * u[k - 1];
        }
        let y_meas: Vec<f64> = y.iter().zip(&e).map(|(y, e)| y + 0.01 * e).collect();
        let y_model: Vec<f64> = y.iter().map(|y| 1.1 * y).collect();
        let measured = frf(&u, &y_meas, 1000.0, 512);
        let model = frf(&u, &y_model, 1000.0, 512);
        let report = Report {
            title: "ddv <test> & co".into(),
            sections: vec![Section {
                heading: "Summary".into(),
                paragraphs: vec!["A synthetic fit.".into()],
                table: Some(TextTable {
                    header: vec!["a".into(), "b".into()],
                    rows: vec![vec!["1".into(), "2".into()]],
                }),
            }],
            fits: vec![fit],
            regions,
            ladders: vec![Ladder {
                title: "Error ladder".into(),
                metric: "mean NRMSE (%)".into(),
                steps: vec![
                    ("baseline".into(), 4.0),
                    ("calibrated".into(), 2.1),
                    ("+ friction".into(), 0.9),
                ],
            }],
            frfs: vec![FrfPlot {
                title: "sine_low".into(),
                input: "x_cmd (m)".into(),
                output: "x (m)".into(),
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
            }],
        };
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("report");
        let index = write_report(&out, &report).unwrap();
        let html = std::fs::read_to_string(&index).unwrap();
        assert!(html.contains("ddv &lt;test&gt; &amp; co"));
        for f in [
            "fit_00_sine_low_x.svg",
            "fit_00_sine_low_pa.svg",
            "ladder_00.svg",
            "bode_00.svg",
        ] {
            assert!(html.contains(f), "{f} not referenced");
            let svg = std::fs::read_to_string(out.join(f)).unwrap();
            assert!(svg.starts_with("<svg") || svg.contains("<svg"), "{f}");
        }
        let x = std::fs::read_to_string(out.join("fit_00_sine_low_x.svg")).unwrap();
        assert!(
            x.contains("time (s)")
                && x.contains("x (mm)")
                && x.contains("measured")
                && x.contains("model")
        );
        let pa = std::fs::read_to_string(out.join("fit_00_sine_low_pa.svg")).unwrap();
        assert!(pa.contains("pa (bar)"));
        let bode = std::fs::read_to_string(out.join("bode_00.svg")).unwrap();
        assert!(bode.contains("frequency (Hz)") && bode.contains("gain (dB)"));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(json["experiments"][0]["name"], "sine_low");
        assert!(json["regions"].as_array().unwrap().len() == report.regions.len());
        assert_eq!(json["ladders"][0]["steps"][2][0], "+ friction");
    }

    #[test]
    fn an_empty_report_is_still_a_page() {
        let dir = tempfile::tempdir().unwrap();
        let index = write_report(dir.path(), &Report::default()).unwrap();
        assert!(std::fs::read_to_string(index).unwrap().contains("</html>"));
        let empty_ladder = Ladder::default();
        assert!(plot::ladder_plot(&empty_ladder).is_ok());
        assert!(plot::bode_plot(&FrfPlot::default()).is_ok());
    }
}
