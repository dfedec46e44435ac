//! The menu bar: File, Edit, Run and the document tabs.

use crate::app::{App, Page};
use crate::command::Command;
use crate::files;
use egui::{Button, Ui};

/// The menu bar and the document tabs.
pub fn menu_bar(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| file_menu(ui, app, cmds));
            ui.menu_button("Edit", |ui| edit_menu(ui, app, cmds));
            let run = Button::new("▶ Run").shortcut_text("F5");
            if ui.add_enabled(app.doc().is_some(), run).clicked() {
                cmds.push(Command::Run);
            }
            if app.is_running() && ui.button("■ Cancel").clicked() {
                cmds.push(Command::CancelRun);
            }
            ui.separator();
            tabs(ui, app, cmds);
        });
    });
}

/// One menu entry: pushes `cmd` and closes the menu when clicked.
fn item(
    ui: &mut Ui,
    enabled: bool,
    label: &str,
    keys: &str,
    cmd: Command,
    cmds: &mut Vec<Command>,
) {
    if ui
        .add_enabled(enabled, Button::new(label).shortcut_text(keys))
        .clicked()
    {
        cmds.push(cmd);
        ui.close();
    }
}

fn file_menu(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    let has_doc = app.doc().is_some();
    item(ui, true, "New", "Ctrl+N", Command::NewModel, cmds);
    item(ui, true, "Open…", "Ctrl+O", Command::AskOpen, cmds);
    if app.native_dialogs() {
        item(ui, true, "Open a path…", "", Command::TypeOpenPath, cmds);
    }
    ui.menu_button("Reference models", |ui| {
        for p in files::reference_models() {
            item(ui, true, &file_name(&p), "", Command::Open(p.clone()), cmds);
        }
    });
    ui.menu_button("Recent", |ui| {
        for p in &app.recent().files {
            let label = p.display().to_string();
            item(ui, true, &label, "", Command::Open(p.clone()), cmds);
        }
    });
    ui.separator();
    item(ui, has_doc, "Save", "Ctrl+S", Command::Save, cmds);
    item(
        ui,
        has_doc,
        "Save as…",
        "Ctrl+Shift+S",
        Command::AskSaveAs,
        cmds,
    );
    if app.native_dialogs() {
        item(
            ui,
            has_doc,
            "Save to a path…",
            "",
            Command::TypeSavePath,
            cmds,
        );
    }
    ui.separator();
    let page = Command::ShowPage(Page::Measurement);
    item(ui, true, "Load measurement…", "", page, cmds);
    ui.separator();
    let close = Command::CloseTab(app.active());
    item(ui, has_doc, "Close tab", "", close, cmds);
    item(ui, true, "Quit", "", Command::Quit, cmds);
}

fn edit_menu(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    let (undo, redo) = app
        .doc()
        .map(|d| (d.can_undo(), d.can_redo()))
        .unwrap_or_default();
    let selected = !app.selected().is_empty();
    let can_paste = app.doc().is_some() && app.has_clip();
    item(ui, undo, "Undo", "Ctrl+Z", Command::Undo, cmds);
    item(ui, redo, "Redo", "Ctrl+Shift+Z", Command::Redo, cmds);
    ui.separator();
    item(ui, selected, "Cut", "Ctrl+X", Command::Cut, cmds);
    item(ui, selected, "Copy", "Ctrl+C", Command::Copy, cmds);
    item(ui, can_paste, "Paste", "Ctrl+V", Command::Paste(None), cmds);
    item(ui, selected, "Delete", "Del", Command::DeleteSelected, cmds);
    let one = app.selected().len() == 1;
    item(ui, one, "Rename…", "F2", Command::RenameSelected, cmds);
}

/// The document tabs: click to show one, x to close it (asking about unsaved changes).
fn tabs(ui: &mut Ui, app: &App, cmds: &mut Vec<Command>) {
    for (i, tab) in app.tabs().iter().enumerate() {
        if ui
            .selectable_label(i == app.active(), tab.doc.title())
            .clicked()
        {
            cmds.push(Command::ShowTab(i));
        }
        if ui.small_button("x").on_hover_text("close").clicked() {
            cmds.push(Command::CloseTab(i));
        }
    }
}

/// The last part of a path, for menus and links.
pub fn file_name(p: &std::path::Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_else(|| p.display().to_string())
}
