//! The status bar: run progress with Cancel, the compile result and the last message.

use crate::app::App;
use crate::command::Command;
use egui::{Color32, Ui};

pub const RED: Color32 = Color32::from_rgb(255, 90, 90);

pub fn show(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal(|ui| {
            if let Some(r) = app.runner() {
                ui.add(
                    egui::ProgressBar::new(r.progress as f32)
                        .desired_width(140.0)
                        .text(format!("{} {:.0} %", r.label, 100.0 * r.progress)),
                );
                if ui.small_button("cancel").clicked() {
                    cmds.push(Command::CancelRun);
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
            if let Some(s) = app.status() {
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
