//! The report page: plain HTML with an embedded style sheet and the SVG plots referenced
//! by relative paths, so that it opens from disk without a server or network.

use crate::report::plot::display_unit;
use crate::report::{Files, Report, TextTable};
use std::fmt::Write;

/// Escapes text for HTML content and attributes.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:sans-serif;max-width:960px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:0.8em 0}th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:left}\
th{background:#eee}td.num{text-align:right;font-variant-numeric:tabular-nums}img{max-width:100%;border:1px solid #ddd;margin:0.4em 0}\
h2{border-bottom:1px solid #ccc;padding-bottom:0.2em;margin-top:1.6em}.note{color:#666;font-size:0.9em}";

fn table(out: &mut String, t: &TextTable) {
    out.push_str("<table>\n<tr>");
    for h in &t.header {
        let _ = write!(out, "<th>{}</th>", escape(h));
    }
    out.push_str("</tr>\n");
    for row in &t.rows {
        out.push_str("<tr>");
        for cell in row {
            let num = cell.trim().parse::<f64>().is_ok();
            let _ = write!(
                out,
                "<td{}>{}</td>",
                if num { " class=\"num\"" } else { "" },
                escape(cell)
            );
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
}

fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

/// The page for `report`, with the plot files named in `files`.
pub fn page(report: &Report, files: &Files) -> String {
    let mut o = String::new();
    let title = if report.title.is_empty() {
        "Servoscope report"
    } else {
        report.title.as_str()
    };
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = escape(title)
    );
    for s in &report.sections {
        let _ = writeln!(o, "<h2>{}</h2>", escape(&s.heading));
        for p in &s.paragraphs {
            let _ = writeln!(o, "<p>{}</p>", escape(p));
        }
        if let Some(t) = &s.table {
            table(&mut o, t);
        }
    }
    if !report.ladders.is_empty() {
        o.push_str("<h2>Error ladder</h2>\n");
        for (l, f) in report.ladders.iter().zip(&files.ladders) {
            let rows = l
                .steps
                .iter()
                .map(|(s, v)| vec![s.clone(), num(*v, 4)])
                .collect();
            table(
                &mut o,
                &TextTable {
                    header: vec!["step".into(), l.metric.clone()],
                    rows,
                },
            );
            let _ = writeln!(
                o,
                "<img src=\"{}\" alt=\"{}\">",
                escape(f),
                escape(&l.title)
            );
        }
    }
    if !report.regions.is_empty() {
        o.push_str("<h2>Where the model fails</h2>\n<p class=\"note\">Regions where the residual concentrates, ranked by the ratio of their RMS residual to that of the rest of the record (shaded on the plots below).</p>\n");
        let rows = report
            .regions
            .iter()
            .map(|r| {
                vec![
                    num(r.ratio, 1),
                    r.experiment.clone(),
                    r.channel.clone(),
                    r.text.clone(),
                ]
            })
            .collect();
        table(
            &mut o,
            &TextTable {
                header: vec![
                    "ratio".into(),
                    "experiment".into(),
                    "channel".into(),
                    "finding".into(),
                ],
                rows,
            },
        );
    }
    for (i, fit) in report.fits.iter().enumerate() {
        let _ = writeln!(o, "<h2>Experiment {}</h2>", escape(&fit.name));
        let rows = fit
            .channels
            .iter()
            .map(|c| {
                let (scale, unit) = display_unit(c.quantity);
                vec![
                    c.channel.clone(),
                    num(100.0 * c.nrmse, 3),
                    format!("{} {unit}", num(c.rms * scale, 4)),
                    format!("{} {unit}", num(c.noise * scale, 4)),
                    num(
                        if c.n > 0 {
                            c.chi2 / c.n as f64
                        } else {
                            f64::NAN
                        },
                        2,
                    ),
                    num(c.correlation, 4),
                ]
            })
            .collect();
        table(
            &mut o,
            &TextTable {
                header: [
                    "channel",
                    "NRMSE (%)",
                    "RMS error",
                    "noise",
                    "chi2 / N",
                    "correlation",
                ]
                .iter()
                .map(|s| s.to_string())
                .collect(),
                rows,
            },
        );
        for (name, ch) in files.fits.get(i).into_iter().flatten().zip(&fit.channels) {
            let _ = writeln!(
                o,
                "<img src=\"{}\" alt=\"{} {}\">",
                escape(name),
                escape(&fit.name),
                escape(&ch.channel)
            );
        }
    }
    if !report.frfs.is_empty() {
        o.push_str("<h2>Frequency responses</h2>\n");
        for (p, f) in report.frfs.iter().zip(&files.frfs) {
            let _ = writeln!(o, "<h3>{}</h3>", escape(&p.title));
            if let Some(g) = p.min_coherence {
                let _ = writeln!(
                    o,
                    "<p class=\"note\">Measured bins with coherence below {g} left out.</p>"
                );
            }
            let rows: Vec<Vec<String>> = p
                .comparisons()
                .into_iter()
                .map(|(label, c)| {
                    vec![
                        label,
                        num(c.rms_mag_db, 2),
                        num(c.rms_phase_deg, 1),
                        format!(
                            "{} at {} Hz",
                            num(c.max_mag_db.0, 2),
                            num(c.max_mag_db.1, 2)
                        ),
                        c.freq.len().to_string(),
                    ]
                })
                .collect();
            if !rows.is_empty() {
                let header = [
                    "curve",
                    "RMS gain error (dB)",
                    "RMS phase error (deg)",
                    "largest gain error (dB)",
                    "bins",
                ];
                table(
                    &mut o,
                    &TextTable {
                        header: header.iter().map(|s| s.to_string()).collect(),
                        rows,
                    },
                );
            }
            let _ = writeln!(
                o,
                "<img src=\"{}\" alt=\"{}\">",
                escape(f),
                escape(&p.title)
            );
        }
    }
    o.push_str("</body>\n</html>\n");
    o
}
