//! The small windows that ask something: the in-app Open and Save as path prompts
//! (used without system dialogs), "save changes before closing?" and the offer to
//! recover autosaved work. Escape answers Cancel.

use crate::command::{CloseAnswer, Command};
use crate::files::Recovery;
use egui::Key;
use std::path::PathBuf;
use std::time::SystemTime;

/// What the prompts show; `None` fields are closed.
#[derive(Debug, Default)]
pub struct Prompts {
    /// The path typed into the Open prompt.
    pub open: Option<String>,
    /// The path typed into the Save as prompt.
    pub save: Option<String>,
    /// The title of the tab whose unsaved changes are asked about.
    pub unsaved: Option<String>,
    /// Autosaved work of earlier sessions.
    pub recoveries: Vec<Recovery>,
}

/// What a path prompt's buttons said this frame.
enum Answer {
    Pending,
    Cancel,
    Accept,
}

impl Prompts {
    pub fn new(recoveries: Vec<Recovery>) -> Self {
        Prompts {
            recoveries,
            ..Default::default()
        }
    }

    pub fn show(&mut self, ctx: &egui::Context, cmds: &mut Vec<Command>) {
        let escape = ctx.input(|i| i.key_pressed(Key::Escape));
        if let Some(mut path) = self.open.take() {
            match path_prompt(ctx, "Open model", "Open", &mut path, escape) {
                Answer::Accept if !path.trim().is_empty() => {
                    cmds.push(Command::Open(PathBuf::from(path.trim())))
                }
                Answer::Cancel => {}
                _ => self.open = Some(path),
            }
        }
        if let Some(mut path) = self.save.take() {
            match path_prompt(ctx, "Save model as", "Save", &mut path, escape) {
                Answer::Accept if !path.trim().is_empty() => {
                    cmds.push(Command::SaveAs(PathBuf::from(path.trim())))
                }
                Answer::Cancel => {}
                _ => self.save = Some(path),
            }
        } else if let Some(title) = &self.unsaved {
            if let Some(answer) = unsaved_prompt(ctx, title, escape) {
                cmds.push(Command::CloseAnswer(answer));
            }
        }
        if !self.recoveries.is_empty() {
            recovery_offer(ctx, &self.recoveries, cmds);
        }
    }
}

/// A small window asking for a model path, with an `action` button and Cancel.
fn path_prompt(
    ctx: &egui::Context,
    title: &str,
    action: &str,
    path: &mut String,
    escape: bool,
) -> Answer {
    let mut answer = if escape {
        Answer::Cancel
    } else {
        Answer::Pending
    };
    egui::Window::new(title).collapsible(false).show(ctx, |ui| {
        let label = ui.label("path").id;
        let r = ui
            .add(
                egui::TextEdit::singleline(path)
                    .hint_text("path/to/model.ron")
                    .desired_width(360.0),
            )
            .labelled_by(label);
        let enter = r.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
        ui.horizontal(|ui| {
            if ui.button(action).clicked() || enter {
                answer = Answer::Accept;
            }
            if ui.button("Cancel").clicked() {
                answer = Answer::Cancel;
            }
        });
    });
    answer
}

/// "Save changes to X before closing?" with Save, Discard and Cancel.
fn unsaved_prompt(ctx: &egui::Context, title: &str, escape: bool) -> Option<CloseAnswer> {
    let mut answer = escape.then_some(CloseAnswer::Cancel);
    egui::Window::new("Unsaved changes")
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
        .show(ctx, |ui| {
            ui.label(format!(
                "{} has unsaved changes. Save them before closing?",
                title.trim_end_matches(" *")
            ));
            ui.horizontal(|ui| {
                for (label, a) in [
                    ("Save", CloseAnswer::Save),
                    ("Discard", CloseAnswer::Discard),
                    ("Cancel", CloseAnswer::Cancel),
                ] {
                    if ui.button(label).clicked() {
                        answer = Some(a);
                    }
                }
            });
        });
    answer
}

/// The autosaved copies an earlier session left, each with Recover and Discard.
fn recovery_offer(ctx: &egui::Context, recoveries: &[Recovery], cmds: &mut Vec<Command>) {
    egui::Window::new("Recover unsaved work")
        .collapsible(false)
        .show(ctx, |ui| {
            ui.label(
                "An earlier session ended with unsaved changes (it crashed, or was closed \
                 without saving). Its latest autosave of each model can be recovered:",
            );
            for (i, r) in recoveries.iter().enumerate() {
                ui.horizontal(|ui| {
                    let what = r
                        .original
                        .as_ref()
                        .map(|p| p.display().to_string())
                        .unwrap_or_else(|| "untitled model".into());
                    ui.label(format!("{what} (autosaved {})", ago(r.saved)));
                    if ui.button("Recover").clicked() {
                        cmds.push(Command::Recover(i));
                    }
                    if ui.button("Discard").clicked() {
                        cmds.push(Command::DiscardRecovery(i));
                    }
                });
            }
        });
}

/// "5 min ago" and the like.
fn ago(t: Option<SystemTime>) -> String {
    let Some(secs) = t
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .map(|d| d.as_secs())
    else {
        return "at an unknown time".into();
    };
    match secs {
        0..60 => "just now".into(),
        60..3600 => format!("{} min ago", secs / 60),
        3600..86400 => format!("{} h ago", secs / 3600),
        _ => format!("{} days ago", secs / 86400),
    }
}
