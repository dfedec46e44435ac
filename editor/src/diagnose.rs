//! Diagnose panel. The diagnosis itself is the engine's (being built); the editor
//! talks to it through [`Diagnoser`], shows the error ladder and lets the user apply
//! a proposed effect (a new diagram) to the open model.

use egui::Ui;
use egui_plot::{Bar, BarChart, Plot};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::experiment::Experiment;

/// One proposed change: what it is and the model with it applied.
#[derive(Clone, Debug)]
pub struct Effect {
    pub label: String,
    pub summary: String,
    pub diagram: Diagram,
}

/// What a diagnosis found: the error after each step, and the effects to try.
#[derive(Clone, Debug, Default)]
pub struct Diagnosis {
    /// `(step label, error)`: e.g. `("nominal", 0.12), ("+ friction", 0.05)`.
    pub ladder: Vec<(String, f64)>,
    pub effects: Vec<Effect>,
}

/// The hook the engine-level diagnose fills.
pub trait Diagnoser {
    fn diagnose(&self, model: &Diagram, experiments: &[Experiment]) -> Result<Diagnosis, String>;
}

/// Stands in until the engine's diagnose arrives.
pub struct Unavailable;

impl Diagnoser for Unavailable {
    fn diagnose(&self, _: &Diagram, _: &[Experiment]) -> Result<Diagnosis, String> {
        Err("diagnose is not available in this build yet".into())
    }
}

/// The panel's state.
#[derive(Debug, Default)]
pub struct DiagnosePanel {
    pub result: Option<Result<Diagnosis, String>>,
}

/// What the user asked for.
pub enum Request {
    Run,
    Apply(Box<Diagram>),
}

impl DiagnosePanel {
    pub fn ui(&mut self, ui: &mut Ui, has_data: bool) -> Option<Request> {
        let mut req = None;
        let run = ui.add_enabled(has_data, egui::Button::new("Run diagnosis"));
        if !has_data {
            ui.small("Load a measurement first.");
        }
        if run.clicked() {
            req = Some(Request::Run);
        }
        match &self.result {
            None => {}
            Some(Err(e)) => {
                ui.colored_label(egui::Color32::from_rgb(255, 90, 90), e);
            }
            Some(Ok(d)) => {
                ladder_plot(ui, &d.ladder);
                for e in &d.effects {
                    ui.horizontal(|ui| {
                        ui.label(&e.label).on_hover_text(&e.summary);
                        if ui.button("apply effect").clicked() {
                            req = Some(Request::Apply(Box::new(e.diagram.clone())));
                        }
                    });
                }
            }
        }
        req
    }
}

/// The error ladder: one bar per step.
pub fn ladder_plot(ui: &mut Ui, ladder: &[(String, f64)]) {
    let labels: Vec<String> = ladder.iter().map(|(l, _)| l.clone()).collect();
    let bars = ladder
        .iter()
        .enumerate()
        .map(|(i, (l, e))| Bar::new(i as f64, *e).name(l).width(0.6))
        .collect();
    Plot::new("error-ladder")
        .height(160.0)
        .allow_scroll(false)
        .x_axis_formatter(move |m, _| {
            let i = m.value.round();
            if (m.value - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_axis_label("error")
        .show(ui, |p| p.bar_chart(BarChart::new("error", bars)));
}
