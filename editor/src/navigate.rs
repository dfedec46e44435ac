//! Moving between a model and its subsystems: an inline subsystem opens in place (the
//! tab's view; its edits are edits of the model, with the model's undo history), a
//! subsystem file opens as its own tab (saved to its own file). The breadcrumb above
//! the canvas goes back.

use crate::app::App;
use egui::Ui;
use std::path::{Path, PathBuf};

/// Where a breadcrumb click goes.
enum Go {
    Back,
    /// This many levels deep into the tab's view.
    Depth(usize),
    /// The tab (index) a subsystem file was opened from.
    Tab(usize),
}

fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    canon(a) == canon(b)
}

impl App {
    /// Opens subsystem block `name` of the diagram shown in the active tab.
    pub fn open_subsystem(&mut self, name: &str) {
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        let Some(b) = tab.shown().blocks.get(name) else {
            return;
        };
        if b.kind != "subsystem" {
            let kind = b.kind.clone();
            self.error(format!("{name} is a {kind} block, not a subsystem"));
            return;
        }
        let file = match (&b.inline, &b.file) {
            (Some(_), _) => None,
            (None, Some(f)) => Some(f.clone()),
            (None, None) => {
                self.error(format!(
                    "subsystem {name} has neither a file nor an inline model"
                ));
                return;
            }
        };
        self.selected.clear();
        self.inspected = None;
        let Some(file) = file else {
            tab.view.push(name.to_string());
            return;
        };
        let dir = tab.doc.path.as_deref().and_then(Path::parent);
        let path: PathBuf = dir.unwrap_or(Path::new(".")).join(file);
        let parent = Some((tab.id, name.to_string()));
        let open = self
            .tabs
            .iter()
            .position(|t| t.doc.path.as_deref().is_some_and(|p| same_file(p, &path)));
        match open {
            Some(i) => self.active = i,
            None => {
                let before = self.tabs.len();
                self.open_path(&path);
                if self.tabs.len() == before {
                    return;
                }
            }
        }
        self.tabs[self.active].parent = parent;
    }

    /// One level up: out of an inline subsystem, or from a subsystem file to the tab it
    /// was opened from.
    pub fn go_back(&mut self) {
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        if tab.view.pop().is_none() {
            let parent = tab.parent.as_ref().map(|(id, _)| *id);
            match self.tabs.iter().position(|t| Some(t.id) == parent) {
                Some(i) => self.active = i,
                None => return,
            }
        }
        self.selected.clear();
        self.inspected = None;
    }
}

/// The row above the canvas inside a subsystem: Back, and crumbs (`model.ron › valve`)
/// that go to that level. Nothing at a model opened on its own.
pub fn breadcrumb(app: &mut App, ui: &mut Ui) {
    let Some(tab) = app.tabs.get(app.active) else {
        return;
    };
    let parent = tab.parent.as_ref().and_then(|(id, block)| {
        let i = app.tabs.iter().position(|t| t.id == *id)?;
        Some((i, app.tabs[i].doc.title(), block.clone()))
    });
    if tab.view.is_empty() && parent.is_none() {
        return;
    }
    let root = match &parent {
        Some((_, _, block)) => format!("{block} ({})", tab.doc.title()),
        None => tab.doc.title(),
    };
    let view = tab.view.clone();
    let mut go = None;
    ui.horizontal(|ui| {
        if ui.button("⬅ Back").on_hover_text("up one level").clicked() {
            go = Some(Go::Back);
        }
        if let Some((i, title, _)) = &parent {
            if ui.link(title).clicked() {
                go = Some(Go::Tab(*i));
            }
            ui.label("›");
        }
        let crumbs = std::iter::once(root.as_str()).chain(view.iter().map(String::as_str));
        for (depth, name) in crumbs.enumerate() {
            if depth > 0 {
                ui.label("›");
            }
            if depth == view.len() {
                ui.strong(name);
            } else if ui.link(name).clicked() {
                go = Some(Go::Depth(depth));
            }
        }
    });
    match go {
        Some(Go::Back) => app.go_back(),
        Some(Go::Depth(k)) => {
            app.tabs[app.active].view.truncate(k);
            app.selected.clear();
            app.inspected = None;
        }
        Some(Go::Tab(i)) => {
            app.active = i;
            app.selected.clear();
            app.inspected = None;
        }
        None => {}
    }
}
