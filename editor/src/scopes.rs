//! Scopes: traces of the outports (and probes), several runs overlaid, the measured
//! data over them, residuals and the engine's fit figures.

use crate::measure::Measurement;
use crate::runner::NoData;
use egui::{Color32, Ui};
use egui_plot::{Corner, Legend, Line, LineStyle, Plot, PlotPoints};
use servoscope_analysis::metrics::ExperimentFit;
use servoscope_engine::Trace;
use std::collections::BTreeSet;

/// Runs kept for overlay.
const MAX_RUNS: usize = 6;

/// One finished run.
#[derive(Clone, Debug)]
pub struct Run {
    pub label: String,
    pub trace: Trace,
    pub visible: bool,
    /// The engine's comparison with the measurement the run was driven by.
    pub fit: Option<ExperimentFit>,
}

/// The scope panel's state.
#[derive(Debug, Default)]
pub struct Scopes {
    pub runs: Vec<Run>,
    /// Channels shown; empty shows every channel of the latest run.
    pub shown: BTreeSet<String>,
    pub residuals: bool,
    /// Extra signals (`block.port`) recorded by the next runs.
    pub probes: Vec<String>,
    probe_text: String,
    /// What drives the inports of a run without data.
    pub no_data: NoData,
}

fn colour(i: usize) -> Color32 {
    const C: [Color32; 6] = [
        Color32::from_rgb(80, 160, 255),
        Color32::from_rgb(255, 150, 60),
        Color32::from_rgb(120, 210, 110),
        Color32::from_rgb(230, 90, 200),
        Color32::from_rgb(240, 220, 80),
        Color32::from_rgb(160, 160, 160),
    ];
    C[i % C.len()]
}

fn points(t: &[f64], y: &[f64]) -> PlotPoints<'static> {
    t.iter()
        .zip(y)
        .map(|(&t, &y)| [t, y])
        .collect::<Vec<_>>()
        .into()
}

impl Scopes {
    /// Adds a finished run (the oldest goes when too many are kept).
    pub fn push(&mut self, run: Run) {
        self.runs.push(run);
        if self.runs.len() > MAX_RUNS {
            self.runs.remove(0);
        }
    }

    /// Channel names of the latest run.
    pub fn channels(&self) -> Vec<String> {
        self.runs
            .last()
            .map(|r| r.trace.names.clone())
            .unwrap_or_default()
    }

    fn visible_channels(&self) -> Vec<String> {
        let all = self.channels();
        if self.shown.is_empty() {
            all
        } else {
            all.into_iter().filter(|c| self.shown.contains(c)).collect()
        }
    }

    /// The row that chooses what drives the inports when there is no data.
    fn no_data_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            ui.label("Without data, inports:");
            let step = NoData::Step { by: 1.0, at: 0.1 };
            let held = matches!(self.no_data, NoData::Defaults);
            if ui.selectable_label(held, "hold their defaults").clicked() {
                self.no_data = NoData::Defaults;
            }
            if ui.selectable_label(!held, "step them").clicked() && held {
                self.no_data = step;
            }
            if let NoData::Step { by, at } = &mut self.no_data {
                let l = ui.label("by").id;
                ui.add(egui::DragValue::new(by).speed(0.01))
                    .on_hover_text("in the inport's SI unit")
                    .labelled_by(l);
                let l = ui.label("at").id;
                ui.add(
                    egui::DragValue::new(at)
                        .speed(0.01)
                        .range(0.0..=1e6)
                        .suffix(" s"),
                )
                .labelled_by(l);
            }
        });
    }

    /// Shows the run list, channel toggles, fit table and the plots; `inports`: the model
    /// has inports (a run without data then holds or steps them).
    pub fn ui(&mut self, ui: &mut Ui, measurement: Option<&Measurement>, inports: bool) {
        if measurement.is_none() && inports {
            self.no_data_ui(ui);
        }
        ui.horizontal_wrapped(|ui| {
            ui.strong("Runs:");
            for (i, r) in self.runs.iter_mut().enumerate() {
                let text = egui::RichText::new(&r.label).color(colour(i));
                ui.checkbox(&mut r.visible, text);
            }
            if !self.runs.is_empty() && ui.small_button("clear").clicked() {
                self.runs.clear();
            }
            ui.separator();
            ui.strong("Channels:");
            for c in self.channels() {
                let on = self.shown.is_empty() || self.shown.contains(&c);
                if ui.selectable_label(on, &c).clicked() {
                    if self.shown.is_empty() {
                        self.shown = self.channels().into_iter().collect();
                    }
                    if on {
                        self.shown.remove(&c);
                    } else {
                        self.shown.insert(c.clone());
                    }
                }
            }
            ui.separator();
            ui.checkbox(&mut self.residuals, "residuals");
            ui.separator();
            let label = ui.label("probe").id;
            let edit = egui::TextEdit::singleline(&mut self.probe_text)
                .hint_text("block.port")
                .desired_width(110.0);
            ui.add(edit).labelled_by(label);
            let p = self.probe_text.trim().to_string();
            let ok = p.contains('.') && !self.probes.contains(&p);
            if ui.add_enabled(ok, egui::Button::new("add probe")).clicked() {
                self.probes.push(p);
                self.probe_text.clear();
            }
            let mut gone = None;
            for (i, p) in self.probes.iter().enumerate() {
                if ui
                    .small_button(format!("{p} ✕"))
                    .on_hover_text("stop probing")
                    .clicked()
                {
                    gone = Some(i);
                }
            }
            if let Some(i) = gone {
                self.probes.remove(i);
            }
        });
        if self.runs.is_empty() {
            ui.label("No run yet: press Run (F5).");
            ui.allocate_space(ui.available_size());
            return;
        }
        if let Some(fit) = self.runs.last().and_then(|r| r.fit.as_ref()) {
            fit_table(ui, fit);
        }
        let channels = self.visible_channels();
        let rows = channels.len() * if self.residuals { 2 } else { 1 };
        let h = (ui.available_height() / rows.max(1) as f32 - 4.0).max(90.0);
        egui::ScrollArea::vertical()
            .auto_shrink(false)
            .show(ui, |ui| {
                for ch in &channels {
                    self.channel_plot(ui, ch, measurement, h);
                    if self.residuals {
                        self.residual_plot(ui, ch, h);
                    }
                }
            });
    }

    fn channel_plot(&self, ui: &mut Ui, ch: &str, m: Option<&Measurement>, h: f32) {
        let unit = self
            .runs
            .last()
            .and_then(|r| {
                let i = r.trace.names.iter().position(|n| n == ch)?;
                Some(r.trace.quantities[i].si_unit())
            })
            .unwrap_or("");
        let (lo, hi, last) = self.span(ch);
        // A constant trace keeps a readable axis instead of zooming into round-off.
        let pad = if hi - lo > 1e-9 * hi.abs().max(lo.abs()) {
            0.0
        } else {
            (1e-3 * hi.abs()).max(1e-12)
        };
        // The legend goes where the traces are not: below them when they end high.
        let corner = if last > 0.5 * (lo + hi) {
            Corner::RightBottom
        } else {
            Corner::RightTop
        };
        Plot::new(("scope", ch))
            .height(h)
            .legend(Legend::default().position(corner).background_alpha(0.6))
            .link_axis("scopes", [true, false])
            .x_axis_label("t [s]")
            .y_axis_label(format!("{ch} [{unit}]"))
            .include_y(lo - pad)
            .include_y(hi + pad)
            .show(ui, |p| {
                for (i, r) in self.runs.iter().enumerate().filter(|(_, r)| r.visible) {
                    if let Some(y) = r.trace.channel(ch) {
                        p.line(
                            Line::new(format!("{ch} {}", r.label), points(&r.trace.time, y))
                                .color(colour(i)),
                        );
                    }
                }
                if let Some(m) = m {
                    let t = &m.experiment.table;
                    if let Some(y) = t.column(ch) {
                        p.line(
                            Line::new(format!("{ch} measured"), points(&t.time, y))
                                .color(Color32::WHITE)
                                .style(LineStyle::dashed_dense()),
                        );
                    }
                }
            });
    }

    /// The lowest and highest value of channel `ch` over the shown runs, and where the
    /// latest one ends.
    fn span(&self, ch: &str) -> (f64, f64, f64) {
        let shown = self.runs.iter().filter(|r| r.visible);
        let mut values = shown.filter_map(|r| r.trace.channel(ch));
        let (lo, hi) = values
            .clone()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let last = values.next_back().and_then(|v| v.last().copied());
        if lo.is_finite() && hi.is_finite() {
            (lo, hi, last.unwrap_or(hi))
        } else {
            (0.0, 0.0, 0.0)
        }
    }

    fn residual_plot(&self, ui: &mut Ui, ch: &str, h: f32) {
        Plot::new(("residual", ch))
            .height(h)
            .link_axis("scopes", [true, false])
            .x_axis_label("t [s]")
            .y_axis_label(format!("{ch} residual"))
            .show(ui, |p| {
                for (i, r) in self.runs.iter().enumerate().filter(|(_, r)| r.visible) {
                    let Some(fit) = &r.fit else { continue };
                    if let Some(c) = fit.channels.iter().position(|c| c.channel == ch) {
                        p.line(
                            Line::new(
                                format!("{ch} residual {}", r.label),
                                points(&fit.time, &fit.residual(c)),
                            )
                            .color(colour(i)),
                        );
                    }
                }
            });
    }
}

/// The engine's per-channel figures (NRMSE, max error, correlation).
fn fit_table(ui: &mut Ui, fit: &ExperimentFit) {
    if fit.channels.is_empty() {
        ui.label("The measurement has no column named like an outport.");
        return;
    }
    egui::Grid::new("fit").striped(true).show(ui, |ui| {
        for h in ["channel", "NRMSE", "max error", "correlation"] {
            ui.strong(h);
        }
        ui.end_row();
        for c in &fit.channels {
            ui.label(&c.channel);
            ui.label(format!("{:.2} %", 100.0 * c.nrmse));
            ui.label(format!("{:.3e} {}", c.max_error, c.quantity.si_unit()));
            ui.label(format!("{:.4}", c.correlation));
            ui.end_row();
        }
        ui.label("mean");
        ui.label(format!("{:.2} %", 100.0 * fit.error()));
        ui.end_row();
    });
}
