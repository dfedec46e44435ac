//! The breadcrumb above the canvas inside a subsystem. An inline subsystem opens in
//! place (the tab's view: its edits are edits of the model, with the model's undo
//! history); a subsystem file opens as its own tab. Back and the crumbs go up again.

use crate::app::App;
use crate::command::Command;
use egui::Ui;

/// Back, and crumbs (`model.ron › valve`) that go to that level. Nothing at a model
/// opened on its own.
pub fn breadcrumb(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    let Some(tab) = app.tab() else {
        return;
    };
    let tabs = app.tabs();
    let parent = tab.parent.as_ref().and_then(|(id, block)| {
        let i = tabs.iter().position(|t| t.id == *id)?;
        Some((i, tabs[i].doc.title(), block.clone()))
    });
    if tab.view.is_empty() && parent.is_none() {
        return;
    }
    let root = match &parent {
        Some((_, _, block)) => format!("{block} ({})", tab.doc.title()),
        None => tab.doc.title(),
    };
    ui.horizontal(|ui| {
        if ui.button("⬅ Back").on_hover_text("up one level").clicked() {
            cmds.push(Command::Back);
        }
        if let Some((i, title, _)) = &parent {
            if ui.link(title).clicked() {
                cmds.push(Command::ShowTab(*i));
            }
            ui.label("›");
        }
        let crumbs = std::iter::once(root.as_str()).chain(tab.view.iter().map(String::as_str));
        for (depth, name) in crumbs.enumerate() {
            if depth > 0 {
                ui.label("›");
            }
            if depth == tab.view.len() {
                ui.strong(name);
            } else if ui.link(name).clicked() {
                cmds.push(Command::ShowDepth(depth));
            }
        }
    });
}
