//! Diagnose panel. The diagnosis is the engine's; the editor reaches it through
//! [`Diagnoser`] on a worker thread, shows the error ladder and lets the user apply a
//! proposed effect (a new diagram) to the open model.

use egui::Ui;
use egui_plot::{Bar, BarChart, Plot};
use servoscope_analysis::apply::{calibrated_version, candidate_version};
use servoscope_analysis::experiment::{data_key, Experiment};
use servoscope_analysis::regions::RegionPolicy;
use servoscope_analysis::report::{diagnosis_report, write_report, Report};
use servoscope_analysis::{self as analysis, DiagnoseOptions};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::Model;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

/// One proposed change: what it is and the model with it applied.
#[derive(Clone, Debug)]
pub struct Proposal {
    pub label: String,
    pub summary: String,
    pub diagram: Diagram,
    /// The diagnosis's figures for it (none for the calibrated model).
    pub candidate: Option<analysis::Candidate>,
}

/// What a diagnosis found, as the panel shows it: the error after each step, and the
/// changes to try.
#[derive(Clone, Debug, Default)]
pub struct Findings {
    /// `(step label, error)`: e.g. `("nominal", 0.12), ("+ friction", 0.05)`.
    pub ladder: Vec<(String, f64)>,
    pub proposals: Vec<Proposal>,
    /// The verdict in one line (see [`headline`]).
    pub headline: String,
    /// Where the calibrated model fails, in words.
    pub regions: Vec<String>,
    /// The diagnosis report the command line writes, to write on request.
    pub report: Option<Report>,
}

/// The hook the diagnosis fills; runs on a worker thread.
pub trait Diagnoser: Send + Sync {
    /// `progress` takes short status lines.
    fn diagnose(
        &self,
        model: &Diagram,
        experiments: &[Experiment],
        progress: &(dyn Fn(&str) + Sync),
    ) -> Result<Findings, String>;
}

/// The engine's diagnosis with the block library's effect catalog.
pub struct Engine;

impl Diagnoser for Engine {
    fn diagnose(
        &self,
        model: &Diagram,
        experiments: &[Experiment],
        progress: &(dyn Fn(&str) + Sync),
    ) -> Result<Findings, String> {
        let registry = servoscope_blocks::registry();
        let catalog = servoscope_blocks::effects::catalog();
        let m = Model::from_diagram(model.clone());
        let opts = DiagnoseOptions::default();
        let d = analysis::diagnose(
            &m,
            &registry,
            &catalog,
            experiments,
            &model.simulation,
            &opts,
            progress,
        )
        .map_err(|e| e.to_string())?;
        let data = data_key(experiments);
        let title = match model.name.as_str() {
            "" => "Diagnosis".to_string(),
            name => format!("Diagnosis of {name}"),
        };
        let report = diagnosis_report(
            &title,
            &d,
            experiments,
            &model.inport_names(),
            &model.ladder(&data),
            &RegionPolicy::default(),
        );
        Ok(Findings {
            regions: report.regions.iter().map(|r| r.text.clone()).collect(),
            report: Some(report),
            ..from_engine(&d, &data)
        })
    }
}

/// The ladder (the model's earlier versions on `data`, or its baseline; calibrated; best
/// effect) and the effects to try; each proposed diagram records its version and error
/// on `data` (the experiments) in its history, as the command line's `fit` and `apply` do.
pub fn from_engine(d: &analysis::Diagnosis, data: &str) -> Findings {
    let ladder = d
        .ladder(&d.calibrated_diagram.ladder(data))
        .into_iter()
        .map(|(label, percent)| (label, percent / 100.0))
        .collect();
    let mut proposals = vec![Proposal {
        label: "calibrated parameters".into(),
        summary: format!("error {:.3} %", 100.0 * d.calibrated.error),
        diagram: calibrated_version(d, data),
        candidate: None,
    }];
    proposals.extend(d.candidates.iter().take(5).map(|c| Proposal {
        label: format!(
            "{} on {}{}",
            c.effect,
            c.block,
            if c.significant { " (significant)" } else { "" }
        ),
        summary: format!("error {:.3} %; {}", 100.0 * c.error, c.evidence),
        diagram: candidate_version(d, c, data),
        candidate: Some(c.clone()),
    }));
    let headline = headline(d);
    Findings {
        ladder,
        proposals,
        headline,
        regions: Vec::new(),
        report: None,
    }
}

/// A diagnosis running on its worker thread.
pub struct Pending {
    rx: Receiver<Result<Findings, String>>,
    status: Arc<Mutex<String>>,
}

/// The panel's state.
#[derive(Default)]
pub struct DiagnosePanel {
    pub result: Option<Result<Findings, String>>,
    pub pending: Option<Pending>,
    /// The folder the report goes to, as typed.
    pub report_dir: String,
    /// The last report written (its index page) or why not.
    pub report_written: Option<Result<PathBuf, String>>,
}

/// What the user asked for.
pub enum Request {
    Run,
    Apply(Box<Diagram>),
}

impl DiagnosePanel {
    /// Starts `diagnoser` on a worker thread; `wake` asks for a repaint.
    pub fn start(
        &mut self,
        diagnoser: Arc<dyn Diagnoser>,
        model: Diagram,
        experiments: Vec<Experiment>,
        wake: impl Fn() + Send + Sync + 'static,
    ) {
        let (tx, rx) = channel();
        let status = Arc::new(Mutex::new("starting".to_string()));
        let shown = status.clone();
        std::thread::spawn(move || {
            let progress = |msg: &str| {
                if let Ok(mut s) = shown.lock() {
                    *s = msg.trim().to_string();
                }
                wake();
            };
            let r = diagnoser.diagnose(&model, &experiments, &progress);
            let _ = tx.send(r);
            wake();
        });
        self.pending = Some(Pending { rx, status });
        self.result = None;
        self.report_written = None;
    }

    /// Takes the result when the worker is done.
    pub fn poll(&mut self) {
        let Some(p) = &self.pending else { return };
        match p.rx.try_recv() {
            Ok(r) => {
                self.result = Some(r);
                self.pending = None;
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => {
                self.result = Some(Err("the diagnosis stopped unexpectedly".into()));
                self.pending = None;
            }
        }
    }

    pub fn ui(&mut self, ui: &mut Ui, has_data: bool) -> Option<Request> {
        let mut req = None;
        let idle = self.pending.is_none();
        let run = ui.add_enabled(has_data && idle, egui::Button::new("Run diagnosis"));
        if !has_data {
            ui.small("Load a measurement first.");
        }
        if run.clicked() {
            req = Some(Request::Run);
        }
        if let Some(p) = &self.pending {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(p.status.lock().map(|s| s.clone()).unwrap_or_default());
            });
        }
        match &self.result {
            None => {}
            Some(Err(e)) => {
                ui.colored_label(egui::Color32::from_rgb(255, 90, 90), e);
            }
            Some(Ok(d)) => {
                if !d.headline.is_empty() {
                    ui.add(egui::Label::new(egui::RichText::new(&d.headline).strong()).wrap());
                }
                ladder_plot(ui, &d.ladder);
                if let Some(p) = proposals_table(ui, &d.proposals) {
                    req = Some(Request::Apply(Box::new(p.diagram.clone())));
                }
                if !d.regions.is_empty() {
                    ui.separator();
                    ui.label("Where the calibrated model fails:");
                    for r in &d.regions {
                        ui.small(format!("• {r}"));
                    }
                }
                if let Some(report) = &d.report {
                    ui.separator();
                    report_row(ui, report, &mut self.report_dir, &mut self.report_written);
                }
            }
        }
        req
    }
}

/// The report's folder (`dir`, as typed) and the button that writes `report` there;
/// `written` keeps the outcome.
fn report_row(
    ui: &mut Ui,
    report: &Report,
    dir: &mut String,
    written: &mut Option<Result<PathBuf, String>>,
) {
    ui.horizontal(|ui| {
        ui.label("Report folder");
        ui.text_edit_singleline(dir);
        let folder = dir.trim();
        if ui
            .add_enabled(!folder.is_empty(), egui::Button::new("Write report"))
            .clicked()
        {
            *written = Some(write_report(Path::new(folder), report).map_err(|e| e.to_string()));
        }
    });
    match written {
        Some(Ok(index)) => {
            ui.small(format!("report: {}", index.display()));
        }
        Some(Err(e)) => {
            ui.colored_label(egui::Color32::from_rgb(255, 90, 90), e.as_str());
        }
        None => {}
    }
}

/// The error ladder: one bar per step, numbered, and below it each step with its error.
pub fn ladder_plot(ui: &mut Ui, ladder: &[(String, f64)]) {
    let bars = ladder
        .iter()
        .enumerate()
        .map(|(i, (l, e))| Bar::new(i as f64 + 1.0, 100.0 * e).name(l).width(0.6))
        .collect();
    Plot::new("error-ladder")
        .height(140.0)
        .allow_scroll(false)
        .allow_drag(false)
        .include_y(0.0)
        .x_axis_formatter(|m, _| {
            let i = m.value.round();
            let whole = (m.value - i).abs() < 1e-6 && i >= 1.0;
            if whole {
                format!("{i}")
            } else {
                String::new()
            }
        })
        .y_axis_label("error [%]")
        .show(ui, |p| p.bar_chart(BarChart::new("error", bars)));
    egui::Grid::new("ladder-values")
        .striped(true)
        .show(ui, |ui| {
            for (i, (label, e)) in ladder.iter().enumerate() {
                ui.label(format!("{}", i + 1));
                ui.label(label);
                ui.label(format!("{:.3} %", 100.0 * e));
                ui.end_row();
            }
        });
}

/// The proposals with their figures in view; returns the one whose Apply was clicked.
fn proposals_table<'a>(ui: &mut Ui, proposals: &'a [Proposal]) -> Option<&'a Proposal> {
    let mut chosen = None;
    egui::Grid::new("proposals").striped(true).show(ui, |ui| {
        for h in ["change", "error", "gain", "", ""] {
            ui.strong(h);
        }
        ui.end_row();
        for p in proposals {
            ui.label(&p.label).on_hover_text(&p.summary);
            match &p.candidate {
                Some(c) => {
                    ui.label(format!("{:.3} %", 100.0 * c.error));
                    ui.label(format!("{:.1}", c.bic_gain)).on_hover_text(
                        "chi2 decrease over the calibrated model, less ln N per added parameter",
                    );
                    ui.label(if c.significant {
                        "significant"
                    } else {
                        "not significant"
                    });
                }
                None => {
                    ui.label(&p.summary);
                    ui.label("");
                    ui.label("");
                }
            }
            if ui.button("apply effect").clicked() {
                chosen = Some(p);
            }
            ui.end_row();
            if let Some(c) = p.candidate.as_ref().filter(|c| !c.evidence.is_empty()) {
                ui.label("");
                ui.add(egui::Label::new(egui::RichText::new(&c.evidence).small()).wrap());
                ui.end_row();
            }
        }
    });
    chosen
}

/// The verdict in one line: the missing effect with its fitted parameters and the error
/// it leaves, or that no effect of the catalog explains the data better.
pub fn headline(d: &analysis::Diagnosis) -> String {
    let calibrated = 100.0 * d.calibrated.error;
    let Some(c) = d.best() else {
        return format!(
            "nothing is missing: no effect of the catalog explains the data better than \
             the calibrated model (error {calibrated:.3} %)"
        );
    };
    let params: String = c
        .params
        .iter()
        .map(|(n, (v, s))| format!(", {n} = {} ± {}", short(*v), short(*s)))
        .collect();
    format!(
        "missing: {} on {}{params}; the error falls from {calibrated:.3} % to {:.3} %",
        c.effect,
        c.block,
        100.0 * c.error
    )
}

/// A number rounded to a thousandth, or in exponent form far from 1.
fn short(x: f64) -> String {
    if x == 0.0 || (1e-2..1e4).contains(&x.abs()) {
        format!("{}", (x * 1e3).round() / 1e3)
    } else {
        format!("{x:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoscope_analysis::io::ColumnMap;
    use servoscope_engine::diagram::ParamValue;
    use servoscope_engine::load::parse_diagram;

    /// A gain model (k = 1, to fit between 0.5 and 3) and a record of y = 2 u with a little
    /// noise; the folder holds the record's file.
    fn gain_case() -> (Diagram, tempfile::TempDir, Experiment) {
        let model = parse_diagram(
            r#"Model(
                parameters: {"k": (value: 1.0, bounds: (0.5, 3.0))},
                inports: [(name: "u", quantity: signal)],
                outports: [(name: "y", from: "g.y")],
                blocks: {"g": (kind: "gain", params: {"k": "k"})},
                wires: [(from: "u", to: ["g.u"])],
                simulation: (solver: "rk4", dt: 0.01, t_end: 1.0),
            )"#,
            "gain.ron",
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("bench.csv");
        let rows: String = (0..=50)
            .map(|i| {
                let t = i as f64 * 0.02;
                format!("{t},{t},{}\n", 2.0 * t + 1e-3 * ((i * 7) % 5) as f64)
            })
            .collect();
        std::fs::write(&csv, format!("time,u,out\n{rows}")).unwrap();
        let map: ColumnMap = "y=out".parse().unwrap();
        let exp = Experiment::from_file(&csv, &[map]).unwrap();
        (model, dir, exp)
    }

    #[test]
    fn engine_diagnosis_calibrates_and_offers_the_calibrated_model() {
        let (model, _dir, exp) = gain_case();
        let d = Engine
            .diagnose(&model, std::slice::from_ref(&exp), &|_| {})
            .unwrap();
        assert!(d.ladder[1].1 < 0.1 * d.ladder[0].1, "{:?}", d.ladder);
        assert!(
            d.headline.starts_with("nothing is missing"),
            "{}",
            d.headline
        );
        let ParamValue::Number(k) = d.proposals[0].diagram.parameters["k"].value else {
            panic!("k not a number")
        };
        assert!((k - 2.0).abs() < 0.01, "k = {k}");
        // The calibrated model carries its history on this data.
        let history = d.proposals[0].diagram.ladder("bench");
        let labels: Vec<&str> = history.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(labels, ["baseline", "calibrated"]);
        assert!(history[1].1 < 0.1 * history[0].1, "{history:?}");
        // Diagnosing that version again, the ladder starts from its history.
        let again = Engine
            .diagnose(&d.proposals[0].diagram, &[exp], &|_| {})
            .unwrap();
        let labels: Vec<&str> = again.ladder.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(
            labels[..3],
            ["baseline", "calibrated", "calibrated"],
            "{labels:?}"
        );
        assert!((again.ladder[0].1 - d.ladder[0].1).abs() < 1e-12);
    }

    #[test]
    fn engine_findings_carry_the_report_the_command_line_writes() {
        let (model, _dir, exp) = gain_case();
        let f = Engine
            .diagnose(&model, std::slice::from_ref(&exp), &|_| {})
            .unwrap();
        let report = f.report.expect("the engine's findings have a report");
        let steps: Vec<&str> = report.ladders[0]
            .steps
            .iter()
            .map(|(l, _)| l.as_str())
            .collect();
        assert_eq!(steps[..2], ["baseline", "calibrated"], "{steps:?}");
        for ((label, percent), (shown, error)) in report.ladders[0].steps.iter().zip(&f.ladder) {
            assert_eq!(label, shown);
            assert!((percent / 100.0 - error).abs() < 1e-12);
        }
        assert_eq!(f.regions.len(), report.regions.len());
        let out = tempfile::tempdir().unwrap();
        let index = write_report(out.path(), &report).unwrap();
        let page = std::fs::read_to_string(index).unwrap();
        assert!(page.contains("Verdict"), "{page}");
    }
}
