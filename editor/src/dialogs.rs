//! Menus, the status bar and the small windows: the in-app open and save as dialogs
//! (used without system dialogs, and by "Type a path…"), recovery, and the measurement
//! page with its CSV mapping table.

use crate::app::App;
use crate::document::Document;
use crate::files;
use egui::{Color32, Ui};
use std::path::PathBuf;

const RED: Color32 = Color32::from_rgb(255, 90, 90);

/// The menu bar and the document tabs.
pub fn menu_bar(app: &mut App, ui: &mut Ui) {
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("New").clicked() {
                    app.add_document(Document::default());
                    ui.close();
                }
                if ui.button("Open…").on_hover_text("Ctrl+O").clicked() {
                    app.ask_open();
                    ui.close();
                }
                if app.native_dialogs
                    && ui
                        .button("Type a path…")
                        .on_hover_text("open a model by its path")
                        .clicked()
                {
                    app.open_dialog = Some(String::new());
                    ui.close();
                }
                ui.menu_button("Reference models", |ui| {
                    for p in files::reference_models() {
                        if ui.button(file_name(&p)).clicked() {
                            app.open_path(&p);
                            ui.close();
                        }
                    }
                });
                ui.menu_button("Recent", |ui| {
                    for p in app.recent.files.clone() {
                        if ui.button(p.display().to_string()).clicked() {
                            app.open_path(&p);
                            ui.close();
                        }
                    }
                });
                ui.separator();
                let has_doc = app.doc().is_some();
                if ui.add_enabled(has_doc, egui::Button::new("Save")).clicked() {
                    app.save();
                    ui.close();
                }
                if ui
                    .add_enabled(has_doc, egui::Button::new("Save as…"))
                    .clicked()
                {
                    app.ask_save_as();
                    ui.close();
                }
                if ui.button("Load measurement…").clicked() {
                    app.page = crate::app::Page::Measurement;
                    ui.close();
                }
            });
            ui.menu_button("Edit", |ui| {
                let (u, r) = app
                    .doc()
                    .map(|d| (d.can_undo(), d.can_redo()))
                    .unwrap_or_default();
                if ui.add_enabled(u, egui::Button::new("Undo")).clicked() {
                    app.undo();
                    ui.close();
                }
                if ui.add_enabled(r, egui::Button::new("Redo")).clicked() {
                    app.redo();
                    ui.close();
                }
            });
            let running = app.runner.is_some();
            if ui
                .add_enabled(app.doc().is_some(), egui::Button::new("▶ Run"))
                .on_hover_text("F5")
                .clicked()
            {
                app.start_run(ui.ctx());
            }
            if running && ui.button("■ Cancel").clicked() {
                if let Some(r) = &app.runner {
                    r.cancel();
                }
            }
            ui.separator();
            let mut close = None;
            for (i, tab) in app.tabs.iter().enumerate() {
                if ui
                    .selectable_label(i == app.active, tab.doc.title())
                    .clicked()
                {
                    app.active = i;
                }
                if ui.small_button("x").on_hover_text("close").clicked() {
                    close = Some(i);
                }
            }
            if let Some(i) = close {
                app.tabs.remove(i);
                app.active = app.active.min(app.tabs.len().saturating_sub(1));
            }
        });
    });
}

/// The status bar: last message, compile result and run progress.
pub fn status_bar(app: &mut App, ui: &mut Ui) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal(|ui| {
            if let Some(r) = &app.runner {
                ui.add(
                    egui::ProgressBar::new(r.progress as f32)
                        .desired_width(140.0)
                        .text(format!("{} {:.0} %", r.label, 100.0 * r.progress)),
                );
                if ui.small_button("cancel").clicked() {
                    r.cancel();
                }
            }
            match app.tab().map(|t| &t.check) {
                Some(Err(e)) => {
                    ui.colored_label(RED, format!("⚠ {e}"));
                }
                Some(Ok(())) => {
                    ui.label("✔ compiles");
                }
                None => {}
            }
            if let Some(s) = &app.status {
                ui.separator();
                if s.error {
                    ui.colored_label(RED, &s.text);
                } else {
                    ui.label(&s.text);
                }
            }
        });
    });
}

fn file_name(p: &std::path::Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_else(|| p.display().to_string())
}

/// Shown when no model is open: reference models, recent files, recovery.
pub fn welcome(app: &mut App, ui: &mut Ui) {
    ui.heading("Servoscope");
    ui.label("Open a model to start.");
    ui.horizontal(|ui| {
        if ui.button("New model").clicked() {
            app.add_document(Document::default());
        }
        if ui.button("Open…").clicked() {
            app.ask_open();
        }
    });
    ui.separator();
    ui.strong("Reference models");
    for p in files::reference_models() {
        if ui.link(file_name(&p)).clicked() {
            app.open_path(&p);
        }
    }
    if !app.recent.files.is_empty() {
        ui.strong("Recent");
        for p in app.recent.files.clone() {
            if ui.link(p.display().to_string()).clicked() {
                app.open_path(&p);
            }
        }
    }
}

/// What a path prompt's buttons said this frame.
enum PathAnswer {
    Pending,
    Cancel,
    Accept,
}

/// A small window asking for a model path, with an `action` button and Cancel.
fn path_prompt(ctx: &egui::Context, title: &str, action: &str, path: &mut String) -> PathAnswer {
    let mut answer = PathAnswer::Pending;
    egui::Window::new(title).collapsible(false).show(ctx, |ui| {
        ui.add(
            egui::TextEdit::singleline(path)
                .hint_text("path/to/model.ron")
                .desired_width(360.0),
        );
        ui.horizontal(|ui| {
            if ui.button(action).clicked() {
                answer = PathAnswer::Accept;
            }
            if ui.button("Cancel").clicked() {
                answer = PathAnswer::Cancel;
            }
        });
    });
    answer
}

/// The small windows: open, save as, recovery offer.
pub fn windows(app: &mut App, ctx: &egui::Context) {
    if let Some(mut path) = app.open_dialog.take() {
        match path_prompt(ctx, "Open model", "Open", &mut path) {
            PathAnswer::Accept => app.open_path(&PathBuf::from(path.trim())),
            PathAnswer::Cancel => {}
            PathAnswer::Pending => app.open_dialog = Some(path),
        }
    }
    if let Some(mut path) = app.save_dialog.take() {
        match path_prompt(ctx, "Save model as", "Save", &mut path) {
            PathAnswer::Accept if !path.trim().is_empty() => {
                app.save_as(&PathBuf::from(path.trim()))
            }
            PathAnswer::Cancel => {}
            _ => app.save_dialog = Some(path),
        }
    }
    if !app.recoveries.is_empty() {
        egui::Window::new("Recover unsaved work")
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label(
                    "The editor did not close cleanly. These autosaved models can be recovered:",
                );
                let mut done = Vec::new();
                for (i, r) in app.recoveries.iter().enumerate() {
                    ui.horizontal(|ui| {
                        let what = r
                            .original
                            .as_ref()
                            .map(|p| p.display().to_string())
                            .unwrap_or_else(|| "untitled model".into());
                        ui.label(what);
                        if ui.button("Recover").clicked() {
                            done.push((i, true));
                        }
                        if ui.button("Discard").clicked() {
                            done.push((i, false));
                        }
                    });
                }
                for (i, recover) in done.into_iter().rev() {
                    let r = app.recoveries.remove(i);
                    if recover {
                        match files::recover(&r) {
                            Ok(doc) => app.add_document(doc),
                            Err(e) => app.error(e),
                        }
                    } else {
                        files::discard(&r);
                    }
                }
            });
    }
}

/// The measurement page: file, column mapping, load; the loaded data's summary.
pub fn measurement_page(app: &mut App, ui: &mut Ui) {
    let names: Vec<(String, &str)> = app
        .doc()
        .map(|d| {
            let d = &d.diagram;
            let ins = d.inports.iter().map(|i| (i.name.clone(), "inport"));
            ins.chain(d.outports.iter().map(|o| (o.name.clone(), "outport")))
                .collect()
        })
        .unwrap_or_default();
    let dlg = &mut app.measure_dialog;
    ui.horizontal(|ui| {
        let label = ui.strong("CSV file").id;
        ui.add(
            egui::TextEdit::singleline(&mut dlg.path)
                .hint_text("path/to/bench.csv")
                .desired_width(220.0),
        )
        .labelled_by(label);
        if ui.button("Read columns").clicked() {
            dlg.read_columns();
        }
    });
    if !dlg.rows.is_empty() {
        ui.label(
            "Map each column to a model inport/outport name (empty: keep its name) and its unit:",
        );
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
                    let r = egui::ComboBox::from_id_salt(("map", k))
                        .selected_text(if row.name.is_empty() {
                            "(keep)".to_string()
                        } else {
                            row.name.clone()
                        })
                        .show_ui(ui, |ui| {
                            ui.selectable_value(&mut row.name, String::new(), "(keep)");
                            for (n, what) in &names {
                                ui.selectable_value(
                                    &mut row.name,
                                    n.clone(),
                                    format!("{n} ({what})"),
                                );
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
        if ui.button("Load measurement").clicked() {
            app.load_measurement();
        }
    }
    if let Some(e) = &app.measure_dialog.error {
        ui.colored_label(RED, e);
    }
    ui.separator();
    match &app.measurement {
        Some(m) => {
            let t = &m.experiment.table;
            ui.label(format!(
                "Loaded {}: {} rows, {:.3}–{:.3} s",
                m.path.display(),
                t.len(),
                t.time.first().copied().unwrap_or(0.0),
                t.time.last().copied().unwrap_or(0.0)
            ));
            ui.label(format!(
                "columns: {}",
                t.columns.keys().cloned().collect::<Vec<_>>().join(", ")
            ));
            ui.small(
                "Runs now use the data: it drives the inports it names and sets the output times.",
            );
            if ui.button("Remove measurement").clicked() {
                app.measurement = None;
            }
        }
        None => {
            ui.label("No measurement loaded.");
        }
    }
}
