//! The measurement page: a CSV file with its column → model name and unit table, or a
//! suite file of several experiments; then the loaded experiments with the error of the
//! latest run on each.

use crate::command::Command;
use crate::measure::{MeasureDialog, Measurement};
use crate::status_bar::RED;
use egui::Ui;
use std::path::PathBuf;

/// What is loaded.
pub struct Loaded<'a> {
    pub all: &'a [Measurement],
    /// The one runs are driven by.
    pub shown: usize,
    /// A run is going on or queued.
    pub running: bool,
}

/// `names`: the model's inports and outports, offered as column names.
pub fn show(
    ui: &mut Ui,
    dlg: &mut MeasureDialog,
    loaded: &Loaded,
    names: &[(String, &'static str)],
    cmds: &mut Vec<Command>,
) {
    ui.horizontal(|ui| {
        let label = ui.strong("CSV or suite file").id;
        ui.add(
            egui::TextEdit::singleline(&mut dlg.path)
                .hint_text("bench.csv or suite.ron")
                .desired_width(220.0),
        )
        .labelled_by(label);
        if dlg.path.trim().ends_with(".ron") {
            if ui.button("Load suite").clicked() {
                cmds.push(Command::LoadSuite(PathBuf::from(dlg.path.trim())));
            }
        } else if ui.button("Read columns").clicked() {
            dlg.read_columns();
        }
    });
    if !dlg.rows.is_empty() {
        ui.label(
            "Map each column to a model inport/outport name (empty: keep its name) and its unit:",
        );
        mapping_table(ui, dlg, names);
        if ui.button("Load measurement").clicked() {
            cmds.push(Command::LoadMeasurement);
        }
    }
    if let Some(e) = &dlg.error {
        ui.colored_label(RED, e);
    }
    ui.separator();
    if loaded.all.is_empty() {
        ui.label("No measurement loaded.");
        return;
    }
    experiments(ui, loaded, cmds);
    ui.small("Runs use the chosen experiment: it drives the inports it names and sets the output times. Diagnose uses them all.");
}

/// The loaded experiments: choose the one runs use, the error of the latest run on each,
/// remove; "Run each" runs them all.
fn experiments(ui: &mut Ui, loaded: &Loaded, cmds: &mut Vec<Command>) {
    egui::Grid::new("experiments").striped(true).show(ui, |ui| {
        for h in ["experiment", "rows", "time [s]", "error", ""] {
            ui.strong(h);
        }
        ui.end_row();
        for (i, m) in loaded.all.iter().enumerate() {
            let t = &m.experiment.table;
            if ui
                .radio(i == loaded.shown, &m.experiment.name)
                .on_hover_text(m.path.display().to_string())
                .clicked()
            {
                cmds.push(Command::ShowMeasurement(i));
            }
            ui.label(t.len().to_string());
            ui.label(format!(
                "{:.3}–{:.3}",
                t.time.first().copied().unwrap_or(0.0),
                t.time.last().copied().unwrap_or(0.0)
            ));
            match m.last_error {
                Some(e) => ui.label(format!("{:.3} %", 100.0 * e)),
                None => ui.label("not run"),
            };
            if ui.small_button("remove").clicked() {
                cmds.push(Command::RemoveMeasurement(i));
            }
            ui.end_row();
        }
    });
    let each = egui::Button::new("Run each experiment");
    if loaded.all.len() > 1 && ui.add_enabled(!loaded.running, each).clicked() {
        cmds.push(Command::RunEach);
    }
}

fn mapping_table(ui: &mut Ui, dlg: &mut MeasureDialog, names: &[(String, &'static str)]) {
    egui::Grid::new("csv-map")
        .num_columns(3)
        .striped(true)
        .show(ui, |ui| {
            ui.strong("column");
            ui.strong("model name");
            ui.strong("unit");
            ui.end_row();
            for (k, row) in dlg.rows.iter_mut().enumerate() {
                let label = ui.label(&row.column).id;
                let shown = if row.name.is_empty() {
                    "(keep)".to_string()
                } else {
                    row.name.clone()
                };
                let r = egui::ComboBox::from_id_salt(("map", k))
                    .selected_text(shown)
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut row.name, String::new(), "(keep)");
                        for (n, what) in names {
                            ui.selectable_value(&mut row.name, n.clone(), format!("{n} ({what})"));
                        }
                    });
                r.response.labelled_by(label);
                ui.add(
                    egui::TextEdit::singleline(&mut row.unit)
                        .hint_text("SI")
                        .desired_width(60.0),
                );
                ui.end_row();
            }
        });
}
