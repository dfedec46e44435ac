//! The editor's state: open documents, panels, the run in progress, the measurement
//! and the file services. [`App::ui`] draws one frame; it works in a real window and
//! in the kittest harness alike.

use crate::canvas::{self, Action, Canvas};
use crate::diagnose::{self, DiagnosePanel, Diagnoser};
use crate::document::{Document, Focus};
use crate::edit::{self, Clip};
use crate::files::{self, Autosave, Recent, Recovery};
use crate::inspector::{self, Inspector};
use crate::measure::{MeasureDialog, Measurement};
use crate::palette::Palette;
use crate::picker::{Picker, Purpose};
use crate::ports::{self, Interfaces};
use crate::runner::{Poll, RunRequest, Runner};
use crate::scopes::{Run, Scopes};
use crate::tuning::{self, Debounce};
use egui::{Key, Modifiers, Ui};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::Registry;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// An open document with what the engine said about its current revision.
pub struct Tab {
    pub doc: Document,
    pub id: u64,
    /// The inline subsystem shown and edited: block names from the root inwards
    /// (empty: the model itself).
    pub view: Vec<String>,
    /// For a subsystem file: the tab and block it was opened from (Back returns there).
    pub parent: Option<(u64, String)>,
    /// Ports of the blocks of the shown diagram.
    pub interfaces: Interfaces,
    /// The compile result of the whole model at its current revision.
    pub check: Result<(), String>,
    checked: Option<(u64, Vec<String>)>,
    autosaved: u64,
}

impl Tab {
    fn new(doc: Document, id: u64) -> Self {
        Tab {
            doc,
            id,
            view: Vec::new(),
            parent: None,
            interfaces: Interfaces::default(),
            check: Ok(()),
            checked: None,
            autosaved: 0,
        }
    }

    /// The diagram shown: the model or the inline subsystem at `view`.
    pub fn shown(&self) -> &Diagram {
        edit::inner(&self.doc.diagram, &self.view).unwrap_or(&self.doc.diagram)
    }

    /// The document as seen at `view`, for editing.
    pub fn focus(&mut self) -> Focus<'_> {
        Focus::new(&mut self.doc, &self.view)
    }

    /// Rebuilds interfaces and the compile check when the model or the view changed (a
    /// view whose subsystem is gone, e.g. after undo, falls back to what is left).
    fn refresh(&mut self, registry: &Registry) {
        let depth = edit::valid_depth(&self.doc.diagram, &self.view);
        self.view.truncate(depth);
        let rev = self.doc.model_revision;
        if matches!(&self.checked, Some((r, v)) if *r == rev && *v == self.view) {
            return;
        }
        self.checked = Some((rev, self.view.clone()));
        let path = self.doc.path.as_deref();
        self.interfaces = Interfaces::of(registry, self.shown(), path.and_then(Path::parent));
        let source = ports::source(path, !self.doc.dirty);
        self.check = ports::check(registry, &self.doc.diagram, &source);
    }
}

/// The right-hand panel's pages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Page {
    Inspector,
    Tuning,
    Measurement,
    Diagnose,
}

/// A one-line message for the status bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    pub text: String,
    pub error: bool,
}

/// The whole editor.
pub struct App {
    pub registry: Registry,
    pub tabs: Vec<Tab>,
    pub active: usize,
    next_id: u64,
    canvas: Canvas,
    palette: Palette,
    inspector: Inspector,
    pub scopes: Scopes,
    pub runner: Option<Runner>,
    runs: usize,
    pub measurement: Option<Measurement>,
    pub measure_dialog: MeasureDialog,
    pub diagnose: DiagnosePanel,
    pub diagnoser: Arc<dyn Diagnoser>,
    pub live_tuning: bool,
    debounce: Debounce,
    pub status: Option<Status>,
    clip: Clip,
    pastes: usize,
    pub selected: Vec<String>,
    /// The block the inspector shows.
    pub inspected: Option<String>,
    pub page: Page,
    pub config: PathBuf,
    pub recent: Recent,
    autosave: Autosave,
    pub recoveries: Vec<Recovery>,
    /// The path typed into the in-app Open / Save as dialogs, when one is shown.
    pub open_dialog: Option<String>,
    pub save_dialog: Option<String>,
    /// Use the system's file dialogs for Open / Save as (off: the in-app ones).
    pub native_dialogs: bool,
    /// A file dialog asked for since the last frame.
    asked: Option<Purpose>,
    picker: Picker,
    /// Frames left to draw without input, so node sizes settle after a rebuild.
    settle: u8,
}

impl App {
    /// A new editor using `config` for recent files and recovery files.
    pub fn new(registry: Registry, config: PathBuf) -> Self {
        App {
            registry,
            tabs: Vec::new(),
            active: 0,
            next_id: 1,
            canvas: Canvas::default(),
            palette: Palette::default(),
            inspector: Inspector::default(),
            scopes: Scopes::default(),
            runner: None,
            runs: 0,
            measurement: None,
            measure_dialog: MeasureDialog::default(),
            diagnose: DiagnosePanel::default(),
            diagnoser: Arc::new(diagnose::Engine),
            live_tuning: true,
            debounce: Debounce::new(Duration::from_millis(250)),
            status: None,
            clip: Clip::default(),
            pastes: 0,
            selected: Vec::new(),
            inspected: None,
            page: Page::Inspector,
            recent: Recent::load(&config),
            recoveries: files::list_recoveries(&config),
            config,
            autosave: Autosave::new(Duration::from_secs(30)),
            open_dialog: None,
            save_dialog: None,
            native_dialogs: false,
            asked: None,
            picker: Picker::default(),
            settle: 3,
        }
    }

    pub fn set_autosave_interval(&mut self, interval: Duration) {
        self.autosave = Autosave::new(interval);
    }

    pub fn info(&mut self, text: impl Into<String>) {
        self.status = Some(Status {
            text: text.into(),
            error: false,
        });
    }

    pub fn error(&mut self, text: impl Into<String>) {
        self.status = Some(Status {
            text: text.into(),
            error: true,
        });
    }

    /// Adds a document as a new tab and shows it.
    pub fn add_document(&mut self, doc: Document) {
        self.tabs.push(Tab::new(doc, self.next_id));
        self.next_id += 1;
        self.active = self.tabs.len() - 1;
        self.selected.clear();
    }

    /// Opens a model file (errors go to the status bar).
    pub fn open_path(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => {
                self.recent.push(&self.config, path);
                self.info(format!("opened {}", path.display()));
                self.add_document(doc);
            }
            Err(e) => self.error(e),
        }
    }

    pub fn tab(&self) -> Option<&Tab> {
        self.tabs.get(self.active)
    }

    pub fn doc(&self) -> Option<&Document> {
        self.tab().map(|t| &t.doc)
    }

    pub fn doc_mut(&mut self) -> Option<&mut Document> {
        self.tabs.get_mut(self.active).map(|t| &mut t.doc)
    }

    /// Saves the active document to its file (or asks for one).
    pub fn save(&mut self) {
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        if tab.doc.path.is_none() {
            self.ask_save_as();
            return;
        }
        match tab.doc.save() {
            Ok(()) => {
                let _ = std::fs::remove_file(files::recovery_path(&self.config, tab.id));
                let p = tab.doc.path.clone().unwrap_or_default();
                // Other models may use this file as a subsystem: check them all again.
                for t in &mut self.tabs {
                    t.checked = None;
                }
                self.canvas.invalidate();
                self.recent.push(&self.config, &p);
                self.info(format!("saved {}", p.display()));
            }
            Err(e) => self.error(e),
        }
    }

    /// Asks for a model file to open (system dialog, or the in-app one).
    pub fn ask_open(&mut self) {
        self.asked = Some(Purpose::Open);
    }

    /// Asks for a file to save the active document as.
    pub fn ask_save_as(&mut self) {
        if self.doc().is_some() {
            self.asked = Some(Purpose::SaveAs);
        }
    }

    /// Shows the file dialog asked for, and acts on the one that answered.
    fn file_dialogs(&mut self, ctx: &egui::Context) {
        if let Some(purpose) = self.asked.take() {
            let current = self.doc().and_then(|d| d.path.clone());
            if !self.native_dialogs {
                let text = match purpose {
                    Purpose::Open => String::new(),
                    Purpose::SaveAs => current.map(|p| p.display().to_string()).unwrap_or_default(),
                };
                match purpose {
                    Purpose::Open => self.open_dialog = Some(text),
                    Purpose::SaveAs => self.save_dialog = Some(text),
                }
            } else if !self.picker.is_pending() {
                let name = self
                    .doc()
                    .map(|d| d.title().trim_end_matches(" *").to_string());
                let dir = current
                    .as_deref()
                    .and_then(Path::parent)
                    .map(Path::to_path_buf)
                    .or_else(files::models_dir);
                self.picker
                    .start(purpose, dir.as_deref(), name.as_deref(), ctx);
            }
        }
        match self.picker.poll() {
            Some((Purpose::Open, Some(p))) => self.open_path(&p),
            Some((Purpose::SaveAs, Some(p))) => self.save_as(&p),
            Some((_, None)) => self.info("no file chosen (File › Type a path… opens by path)"),
            None => {}
        }
    }

    /// Saves the active document as `path`.
    pub fn save_as(&mut self, path: &Path) {
        if let Some(doc) = self.doc_mut() {
            doc.path = Some(path.to_path_buf());
            self.save();
        }
    }

    /// Starts a run of the active document (cancelling one in progress).
    pub fn start_run(&mut self, ctx: &egui::Context) {
        let Some(tab) = self.tabs.get(self.active) else {
            return;
        };
        if let Some(r) = self.runner.take() {
            r.cancel();
        }
        self.runs += 1;
        let req = RunRequest {
            label: format!("run {}", self.runs),
            diagram: tab.doc.diagram.clone(),
            path: tab.doc.path.clone(),
            saved: !tab.doc.dirty,
            table: self
                .measurement
                .as_ref()
                .map(|m| Arc::new(m.experiment.table.clone())),
            probes: self.scopes.probes.clone(),
        };
        let ctx = ctx.clone();
        self.runner = Some(Runner::start(req, self.registry.clone(), move || {
            ctx.request_repaint()
        }));
    }

    /// Takes a finished run into the scopes.
    fn poll_runner(&mut self) {
        let Some(r) = &mut self.runner else { return };
        let Poll::Finished(result) = r.poll() else {
            return;
        };
        let (label, on_data) = (r.label.clone(), r.on_data);
        self.runner = None;
        match result {
            Ok(trace) => {
                let fit = match (&self.measurement, on_data) {
                    (Some(m), true) => Some(crate::measure::fit(m, &trace)),
                    _ => None,
                };
                self.info(format!("{label}: {} samples", trace.len()));
                self.scopes.push(Run {
                    label,
                    trace,
                    visible: true,
                    fit,
                });
            }
            Err(e) => self.error(format!("{label}: {e}")),
        }
    }

    /// The active document as seen at its tab's view, for editing.
    fn focus_mut(&mut self) -> Option<Focus<'_>> {
        self.tabs.get_mut(self.active).map(Tab::focus)
    }

    fn apply_action(&mut self, action: Action) {
        let Some(mut doc) = self.focus_mut() else {
            return;
        };
        match action {
            Action::Connect { from, to } => doc.edit(|d| edit::connect(d, &from, &to)),
            Action::Disconnect { from, to } => doc.edit(|d| edit::disconnect(d, &from, &to)),
            Action::Add { kind, pos } => {
                let name = doc.edit(|d| edit::add_block(d, &kind, pos));
                self.info(format!("added {name}"));
                self.inspected = Some(name);
            }
            Action::Delete(names) => doc.edit(|d| edit::delete_blocks(d, &names)),
            Action::Copy(names) => self.copy(&names),
            Action::Open(name) => self.open_subsystem(&name),
            Action::Rename(name) => self.start_rename(name),
            Action::Refused(why) => self.error(why),
        }
    }

    /// Shows `name` in the inspector with the cursor in its name field.
    pub fn start_rename(&mut self, name: String) {
        self.page = Page::Inspector;
        self.inspected = Some(name);
        self.inspector.focus_rename = true;
    }

    /// Renames a block of the shown diagram as one undo step; a refused name is an
    /// error in the status bar. Selection, probes and subsystem tabs follow the name.
    pub fn rename_block(&mut self, old: &str, new: &str) {
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        if let Some(e) = edit::rename_error(tab.shown(), old, new) {
            self.error(format!("cannot rename {old}: {e}"));
            return;
        }
        if old == new {
            return;
        }
        let _ = tab.focus().edit(|d| edit::rename_block(d, old, new));
        let prefix: String = tab.view.iter().map(|v| format!("{v}/")).collect();
        let (id, old_probe) = (tab.id, format!("{prefix}{old}."));
        for p in &mut self.scopes.probes {
            if let Some(port) = p.strip_prefix(old_probe.as_str()) {
                *p = format!("{prefix}{new}.{port}");
            }
        }
        for t in &mut self.tabs {
            if let Some((pid, block)) = &mut t.parent {
                if *pid == id && block == old {
                    *block = new.to_string();
                }
            }
        }
        for n in self.selected.iter_mut().chain(self.inspected.as_mut()) {
            if n == old {
                *n = new.to_string();
            }
        }
        self.info(format!("renamed {old} to {new}"));
    }

    /// Adds a block of `kind` next to the others.
    pub fn add_block(&mut self, kind: &str) {
        let Some(tab) = self.tab() else {
            self.error("open or create a model first");
            return;
        };
        let n = tab.shown().blocks.len() as f32;
        let pos = (40.0 + 30.0 * (n % 8.0), 340.0 + 20.0 * (n % 5.0));
        self.apply_action(Action::Add {
            kind: kind.to_string(),
            pos,
        });
    }

    fn copy(&mut self, names: &[String]) {
        if let Some(tab) = self.tab() {
            self.clip = edit::copy_blocks(tab.shown(), names);
            self.pastes = 0;
            let n = self.clip.blocks.len();
            self.info(format!("copied {n} block(s)"));
        }
    }

    fn paste(&mut self) {
        if self.clip.is_empty() {
            return;
        }
        self.pastes += 1;
        let off = 30.0 * self.pastes as f32;
        let clip = self.clip.clone();
        if let Some(mut doc) = self.focus_mut() {
            let names = doc.edit(|d| edit::paste(d, &clip, (off, off)));
            self.info(format!("pasted {}", names.join(", ")));
        }
    }

    fn delete_selected(&mut self) {
        let names = std::mem::take(&mut self.selected);
        if !names.is_empty() {
            self.apply_action(Action::Delete(names));
        }
    }

    pub fn undo(&mut self) {
        if let Some(d) = self.doc_mut() {
            d.undo();
        }
    }

    pub fn redo(&mut self) {
        if let Some(d) = self.doc_mut() {
            d.redo();
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let cmd = Modifiers::COMMAND;
        let shift_cmd = Modifiers::COMMAND | Modifiers::SHIFT;
        let (copy_event, paste_event) = ctx.input(|i| {
            (
                i.events.iter().any(|e| matches!(e, egui::Event::Copy)),
                i.events.iter().any(|e| matches!(e, egui::Event::Paste(_))),
            )
        });
        let k = |m: Modifiers, key: Key| ctx.input_mut(|i| i.consume_key(m, key));
        let redo = k(shift_cmd, Key::Z) | k(cmd, Key::Y);
        let undo = k(cmd, Key::Z);
        let copy = k(cmd, Key::C) | copy_event;
        let cut = k(cmd, Key::X);
        let paste = k(cmd, Key::V) | paste_event;
        let save_as = k(shift_cmd, Key::S);
        let save = k(cmd, Key::S);
        let open = k(cmd, Key::O);
        let delete = k(Modifiers::NONE, Key::Delete) | k(Modifiers::NONE, Key::Backspace);
        let run = k(Modifiers::NONE, Key::F5);
        let rename = k(Modifiers::NONE, Key::F2);
        if redo {
            self.redo();
        } else if undo {
            self.undo();
        }
        if copy || cut {
            let sel = self.selected.clone();
            self.copy(&sel);
        }
        if cut || delete {
            self.delete_selected();
        }
        if paste {
            self.paste();
        }
        if save_as {
            self.ask_save_as();
        } else if save {
            self.save();
        }
        if open {
            self.ask_open();
        }
        if run {
            self.start_run(ctx);
        }
        if rename {
            let one = match self.selected.as_slice() {
                [one] => Some(one.clone()),
                _ => self.inspected.clone(),
            };
            if let Some(name) = one {
                self.start_rename(name);
            }
        }
    }

    /// Writes recovery files of changed documents, once per autosave interval.
    fn autosave_tick(&mut self) {
        if !self.autosave.due(Instant::now()) {
            return;
        }
        for tab in &mut self.tabs {
            if tab.doc.dirty && tab.autosaved != tab.doc.revision {
                let file = files::recovery_path(&self.config, tab.id);
                if files::write_recovery(&file, &tab.doc).is_ok() {
                    tab.autosaved = tab.doc.revision;
                }
            }
        }
    }

    /// Called when the window closes: recovery files stay only for unsaved work.
    pub fn on_exit(&mut self) {
        self.autosave = Autosave::new(Duration::ZERO);
        self.autosave_tick();
        for tab in self.tabs.iter().filter(|t| !t.doc.dirty) {
            let _ = std::fs::remove_file(files::recovery_path(&self.config, tab.id));
        }
    }

    /// Draws one frame.
    pub fn ui(&mut self, ui: &mut Ui) {
        let ctx = ui.ctx().clone();
        self.poll_runner();
        self.diagnose.poll();
        if let Some(tab) = self.tabs.get_mut(self.active) {
            tab.refresh(&self.registry);
        }
        self.shortcuts(&ctx);
        crate::dialogs::menu_bar(self, ui);
        crate::dialogs::status_bar(self, ui);
        egui::Panel::bottom("scopes")
            .resizable(true)
            .default_size(320.0)
            .show(ui, |ui| self.scopes.ui(ui, self.measurement.as_ref()));
        egui::Panel::left("palette")
            .resizable(true)
            .default_size(170.0)
            .show(ui, |ui| {
                if let Some(kind) = self.palette.ui(ui, &self.registry) {
                    self.add_block(kind);
                }
            });
        egui::Panel::right("side")
            .resizable(true)
            .default_size(400.0)
            .show(ui, |ui| self.side_panel(ui));
        egui::CentralPanel::default().show(ui, |ui| self.central(ui));
        crate::dialogs::windows(self, &ctx);
        self.file_dialogs(&ctx);
        if self.live_tuning && self.debounce.ready(Instant::now()) {
            self.start_run(&ctx);
        } else if self.debounce.is_pending() {
            ctx.request_repaint_after(self.debounce.delay);
        }
        self.autosave_tick();
    }

    fn central(&mut self, ui: &mut Ui) {
        if self.tabs.get(self.active).is_none() {
            crate::dialogs::welcome(self, ui);
            return;
        }
        crate::navigate::breadcrumb(self, ui);
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        tab.refresh(&self.registry);
        let mut key = canvas::Key {
            tab: tab.id,
            view: tab.view.clone(),
            revision: tab.doc.revision,
        };
        if self.canvas.sync(&key, tab.shown(), &tab.interfaces) {
            self.settle = 3;
        }
        if self.settle > 0 {
            self.settle -= 1;
            ui.ctx().request_repaint();
        }
        let highlight = tab
            .check
            .as_ref()
            .err()
            .and_then(|e| ports::offending_block(e, tab.shown(), &tab.view));
        let out = self.canvas.ui(ui, &self.registry, highlight.as_deref());
        if !out.moved.is_empty() {
            tab.focus().edit_layout(|d| {
                for (k, p) in &out.moved {
                    edit::move_block(d, k, *p);
                }
            });
            // The graph already shows the new positions: no rebuild needed.
            key.revision = tab.doc.revision;
            self.canvas.mark_synced(key);
        }
        if ui.input(|i| i.pointer.any_released()) {
            tab.doc.end_merge();
        }
        if out.selected != self.selected && out.selected.len() == 1 {
            self.inspected = Some(out.selected[0].clone());
        }
        self.selected = out.selected;
        for a in out.actions {
            self.apply_action(a);
        }
    }

    fn side_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            for (p, label) in [
                (Page::Inspector, "Inspector"),
                (Page::Tuning, "Tuning"),
                (Page::Measurement, "Measurement"),
                (Page::Diagnose, "Diagnose"),
            ] {
                ui.selectable_value(&mut self.page, p, label);
            }
        });
        ui.separator();
        match self.page {
            Page::Measurement => crate::dialogs::measurement_page(self, ui),
            Page::Diagnose => {
                let has_data = self.measurement.is_some();
                match self.diagnose.ui(ui, has_data) {
                    Some(diagnose::Request::Run) => {
                        let exps: Vec<_> = self
                            .measurement
                            .iter()
                            .map(|m| m.experiment.clone())
                            .collect();
                        if let Some(doc) = self.doc() {
                            let (model, ctx) = (doc.diagram.clone(), ui.ctx().clone());
                            let d = self.diagnoser.clone();
                            self.diagnose
                                .start(d, model, exps, move || ctx.request_repaint());
                        }
                    }
                    Some(diagnose::Request::Apply(d)) => self.apply_effect(*d),
                    None => {}
                }
            }
            Page::Tuning => {
                let Some(tab) = self.tabs.get_mut(self.active) else {
                    return;
                };
                if tuning::ui(ui, &mut tab.doc, &mut self.live_tuning) {
                    self.debounce.mark(Instant::now());
                }
            }
            Page::Inspector => {
                let Some(tab) = self.tabs.get_mut(self.active) else {
                    ui.label("No model open.");
                    return;
                };
                let err = tab.check.as_ref().err().cloned();
                let request = self.inspector.ui(
                    ui,
                    &mut Focus::new(&mut tab.doc, &tab.view),
                    &self.registry,
                    &tab.interfaces,
                    &mut self.inspected,
                    err.as_deref(),
                );
                match request {
                    Some(inspector::Request::Rename { from, to }) => self.rename_block(&from, &to),
                    Some(inspector::Request::Open(name)) => self.open_subsystem(&name),
                    None => {}
                }
            }
        }
    }

    /// Shows a diagram proposed by diagnose in place of the open one (undoable).
    pub fn apply_effect(&mut self, d: servoscope_engine::Diagram) {
        match self.doc_mut() {
            Some(doc) => doc.replace(d),
            None => self.add_document(Document::new(d, None)),
        }
        self.info("effect applied (undo to go back)");
    }

    /// Loads the measurement the dialog describes.
    pub fn load_measurement(&mut self) {
        let path = PathBuf::from(self.measure_dialog.path.trim());
        match crate::measure::load(&path, &self.measure_dialog.rows) {
            Ok(m) => {
                self.info(format!(
                    "measurement {}: {} rows",
                    path.display(),
                    m.experiment.table.len()
                ));
                self.measurement = Some(m);
                self.measure_dialog.open = false;
                self.measure_dialog.error = None;
            }
            Err(e) => self.measure_dialog.error = Some(e),
        }
    }
}
