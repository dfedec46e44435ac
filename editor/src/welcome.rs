//! The welcome page, shown when no model is open: new, open, reference models, recent.

use crate::app::App;
use crate::command::Command;
use crate::files;
use crate::menus::file_name;
use egui::Ui;

pub fn show(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    ui.heading("Servoscope");
    ui.label("Open a model to start, or build one: add blocks from the palette on the left.");
    ui.horizontal(|ui| {
        if ui.button("New model").clicked() {
            cmds.push(Command::NewModel);
        }
        if ui.button("Open…").clicked() {
            cmds.push(Command::AskOpen);
        }
    });
    ui.separator();
    ui.strong("Reference models");
    for p in files::reference_models() {
        if ui.link(file_name(&p)).clicked() {
            cmds.push(Command::Open(p));
        }
    }
    if !app.recent().files.is_empty() {
        ui.strong("Recent");
        for p in &app.recent().files {
            if ui.link(p.display().to_string()).clicked() {
                cmds.push(Command::Open(p.clone()));
            }
        }
    }
}
