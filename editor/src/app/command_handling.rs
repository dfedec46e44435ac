//! The one place where commands change the editor.

use super::{App, Changed, Page, Tab};
use crate::canvas::Action;
use crate::command::{CloseAnswer, Command};
use crate::document::{Document, Focus};
use crate::edit;
use crate::files;
use crate::palette::{self, PortKind};
use crate::picker::Purpose;
use crate::runner::{Poll, RunRequest, Runner};
use crate::scopes::Run;
use servoscope_engine::diagram::Diagram;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

impl App {
    /// Applies one command.
    pub(super) fn run_cmd(&mut self, cmd: Command, ctx: &egui::Context) {
        match cmd {
            Command::NewModel => self.add_document(Document::default()),
            Command::AskOpen => self.asked = Some(Purpose::Open),
            Command::TypeOpenPath => self.prompts.open = Some(String::new()),
            Command::Open(path) => self.open_path(&path),
            Command::Save => self.save(),
            Command::AskSaveAs => self.ask_save_as(),
            Command::TypeSavePath => self.prompts.save = self.doc().map(current_path_text),
            Command::SaveAs(path) => self.save_as(&path),
            Command::ShowTab(i) if i < self.tabs.len() => self.active = i,
            Command::ShowTab(_) => {}
            Command::CloseTab(i) => {
                if let Some(t) = self.tabs.get(i) {
                    self.closing.tabs.push(t.id);
                }
            }
            Command::Quit => {
                self.closing.tabs = self.tabs.iter().map(|t| t.id).collect();
                self.closing.quit = true;
            }
            Command::CloseAnswer(answer) => self.answer_close(answer),
            Command::Recover(i) => self.recover(i, true),
            Command::DiscardRecovery(i) => self.recover(i, false),
            Command::Canvas(action) => self.apply_action(action),
            Command::AddBlock(kind) => self.add_block(&kind),
            Command::MoveBlocks(moved) => self.move_blocks(&moved),
            Command::Undo => self.history(Document::undo),
            Command::Redo => self.history(Document::redo),
            Command::Copy => self.copy(&self.selected.clone(), ctx),
            Command::Cut => {
                self.copy(&self.selected.clone(), ctx);
                self.delete_selected();
            }
            Command::Paste(text) => self.paste(text.as_deref()),
            Command::DeleteSelected => self.delete_selected(),
            Command::StartRename(name) => self.start_rename(name),
            Command::RenameSelected => {
                let one = match self.selected.as_slice() {
                    [one] => Some(one.clone()),
                    _ => self.inspected.clone(),
                };
                if let Some(name) = one {
                    self.start_rename(name);
                }
            }
            Command::Rename { from, to } => self.rename_block(&from, &to),
            Command::OpenSubsystem(name) => self.open_subsystem(&name),
            Command::Back => self.go_back(),
            Command::ShowDepth(k) => {
                if let Some(tab) = self.tabs.get_mut(self.active) {
                    tab.view.truncate(k);
                }
            }
            Command::Run => self.start_run(ctx),
            Command::CancelRun => {
                if let Some(r) = &self.runner {
                    r.cancel();
                }
            }
            Command::Retune => self.debounce.mark(Instant::now()),
            Command::ShowPage(p) => self.page = p,
            Command::LoadMeasurement => self.load_measurement(),
            Command::LoadCsv(path) => {
                self.measure_dialog.path = path.display().to_string();
                self.measure_dialog.read_columns();
                self.load_measurement();
            }
            Command::LoadSuite(path) => self.load_suite(&path),
            Command::ShowMeasurement(i) if i < self.measurements.len() => self.shown_data = i,
            Command::ShowMeasurement(_) => {}
            Command::RemoveMeasurement(i) if i < self.measurements.len() => {
                self.measurements.remove(i);
                if self.shown_data > i || self.shown_data >= self.measurements.len() {
                    self.shown_data = self.shown_data.saturating_sub(1);
                }
                self.run_queue.clear();
            }
            Command::RemoveMeasurement(_) => {}
            Command::RunEach => self.run_queue = (0..self.measurements.len()).collect(),
            Command::RunDiagnosis => self.start_diagnosis(ctx),
            Command::ApplyEffect(d) => self.apply_effect(*d, ctx),
        }
    }

    // Files and tabs.

    /// Opens a model file (errors go to the status bar).
    fn open_path(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => {
                self.recent.push(&self.config, path);
                self.info(format!("opened {}", path.display()));
                self.add_document(doc);
            }
            Err(e) => self.error(e),
        }
    }

    /// Saves the active document to its file (or asks for one).
    fn save(&mut self) {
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

    fn ask_save_as(&mut self) {
        if self.doc().is_some() {
            self.asked = Some(Purpose::SaveAs);
        }
    }

    /// Saves the active document as `path`.
    fn save_as(&mut self, path: &Path) {
        if let Some(tab) = self.tabs.get_mut(self.active) {
            tab.doc.path = Some(path.to_path_buf());
            self.save();
        }
    }

    /// Shows the file dialog asked for, and acts on the one that answered. Where the
    /// system has no file dialog (it answers at once, with nothing), the in-app path
    /// prompts take over.
    pub(super) fn file_dialogs(&mut self, ctx: &egui::Context) {
        if let Some(purpose) = self.asked.take() {
            if !self.native_dialogs {
                self.in_app_dialog(purpose);
            } else if !self.picker.is_pending() {
                let current = self.doc().and_then(|d| d.path.clone());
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
            Some((purpose, Some(p), _)) => match purpose {
                Purpose::Open => self.open_path(&p),
                Purpose::SaveAs => self.save_as(&p),
            },
            Some((purpose, None, answered_at_once)) if answered_at_once => {
                self.native_dialogs = false;
                self.info("no system file dialog here: type the path");
                self.in_app_dialog(purpose);
            }
            Some((Purpose::Open, None, _)) => self.info("nothing opened: no file chosen"),
            Some((Purpose::SaveAs, None, _)) => self.info("not saved: no file chosen"),
            None => {}
        }
    }

    fn in_app_dialog(&mut self, purpose: Purpose) {
        match purpose {
            Purpose::Open => self.prompts.open = Some(String::new()),
            Purpose::SaveAs => self.prompts.save = self.doc().map(current_path_text),
        }
    }

    /// Closes the tabs waiting to close, until one has unsaved changes: that one is
    /// asked about (Save / Discard / Cancel). When the window asked to close and every
    /// tab is gone, it closes.
    pub(super) fn continue_closing(&mut self, ctx: &egui::Context) {
        while let Some(&id) = self.closing.tabs.first() {
            let Some(i) = self.tabs.iter().position(|t| t.id == id) else {
                self.closing.tabs.remove(0);
                continue;
            };
            if self.tabs[i].doc.dirty {
                let saving = self.prompts.save.is_some() || self.picker.is_pending();
                if self.prompts.unsaved.is_none() && !saving {
                    self.active = i;
                    self.prompts.unsaved = Some(self.tabs[i].doc.title());
                }
                return;
            }
            self.closing.tabs.remove(0);
            self.close_tab(i);
        }
        if std::mem::take(&mut self.closing.quit) {
            self.may_close = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn answer_close(&mut self, answer: CloseAnswer) {
        self.prompts.unsaved = None;
        let Some(&id) = self.closing.tabs.first() else {
            return;
        };
        let Some(i) = self.tabs.iter().position(|t| t.id == id) else {
            return;
        };
        match answer {
            CloseAnswer::Save => {
                self.active = i;
                self.save();
            }
            CloseAnswer::Discard => {
                self.closing.tabs.remove(0);
                self.close_tab(i);
            }
            CloseAnswer::Cancel => self.closing = Default::default(),
        }
    }

    /// Removes tab `i`; its recovery file goes with it (what it held was saved or
    /// thrown away on purpose).
    fn close_tab(&mut self, i: usize) {
        let tab = self.tabs.remove(i);
        let _ = std::fs::remove_file(files::recovery_path(&self.config, tab.id));
        self.canvas.forget(tab.id);
        if self.active > i || self.active >= self.tabs.len() {
            self.active = self.active.saturating_sub(1);
        }
    }

    fn recover(&mut self, i: usize, open: bool) {
        if i >= self.prompts.recoveries.len() {
            return;
        }
        let r = self.prompts.recoveries.remove(i);
        if !open {
            files::discard(&r);
            return;
        }
        match files::recover(&r) {
            Ok(doc) => self.add_document(doc),
            Err(e) => self.error(e),
        }
    }

    // Editing.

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
                let name = match palette::port_kind(&kind) {
                    Some(PortKind::Inport) => doc.edit(|d| edit::add_inport(d, pos)),
                    Some(PortKind::Outport) => doc.edit(|d| edit::add_outport(d, pos, "")),
                    None => {
                        let name = doc.edit(|d| edit::add_block(d, &kind, pos));
                        self.inspected = Some(name.clone());
                        name
                    }
                };
                self.info(format!("added {name}"));
            }
            Action::Probe(from) => {
                let name = doc.edit(|d| edit::probe(d, &from));
                self.info(format!("{from} is recorded as outport {name}"));
            }
            Action::Delete(names) => doc.edit(|d| edit::delete_blocks(d, &names)),
            Action::Copy(names) => {
                let clip = edit::copy_blocks(doc.diagram(), &names);
                self.take_clip(clip, None);
            }
            Action::Open(name) => self.open_subsystem(&name),
            Action::Rename(name) => self.start_rename(name),
            Action::Refused(why) => self.error(why),
        }
    }

    /// Adds a block (or a port) of `kind` next to the others.
    fn add_block(&mut self, kind: &str) {
        let Some(tab) = self.tab() else {
            self.error("open or create a model first");
            return;
        };
        let d = tab.shown();
        let n = (d.blocks.len() + d.inports.len() + d.outports.len()) as f32;
        let pos = (40.0 + 30.0 * (n % 8.0), 340.0 + 20.0 * (n % 5.0));
        self.apply_action(Action::Add {
            kind: kind.to_string(),
            pos,
        });
    }

    fn move_blocks(&mut self, moved: &[(String, (f32, f32))]) {
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        let synced = tab.doc.revision;
        tab.focus().edit_layout(|d| {
            for (k, p) in moved {
                edit::move_block(d, k, *p);
            }
        });
        // The graph already shows the new positions: no rebuild needed.
        if self.canvas.is_synced(tab.id, &tab.view, synced) {
            self.canvas.mark_synced(tab.id, &tab.view, tab.doc.revision);
        }
    }

    fn history(&mut self, step: fn(&mut Document) -> bool) {
        if let Some(tab) = self.tabs.get_mut(self.active) {
            step(&mut tab.doc);
        }
    }

    /// Shows `name` in the inspector with the cursor in its name field.
    fn start_rename(&mut self, name: String) {
        self.page = Page::Inspector;
        self.inspected = Some(name);
        self.inspector.focus_rename = true;
    }

    /// Renames a block of the shown diagram as one undo step; a refused name is an
    /// error in the status bar. Selection, probes and subsystem tabs follow the name.
    fn rename_block(&mut self, old: &str, new: &str) {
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

    fn copy(&mut self, names: &[String], ctx: &egui::Context) {
        if let Some(tab) = self.tab() {
            let clip = edit::copy_blocks(tab.shown(), names);
            self.take_clip(clip, Some(ctx));
        }
    }

    /// Keeps a copy in the editor's clipboard and, as text, in the system's (so that a
    /// real window's Ctrl+V reaches the editor, and other windows can paste it).
    fn take_clip(&mut self, clip: edit::Clip, ctx: Option<&egui::Context>) {
        if clip.is_empty() {
            self.info("nothing to copy: select blocks first");
            return;
        }
        if let (Some(ctx), Ok(text)) = (ctx, clip.to_text()) {
            ctx.copy_text(text);
        }
        self.info(format!("copied {} block(s)", clip.blocks.len()));
        self.clip = clip;
        self.pastes = 0;
    }

    /// Pastes blocks copied as `text` (from any Servoscope window), else the editor's
    /// own clipboard; each paste lands a little further down and right.
    fn paste(&mut self, text: Option<&str>) {
        if let Some(clip) = text.and_then(edit::Clip::from_text) {
            if clip != self.clip {
                self.clip = clip;
                self.pastes = 0;
            }
        }
        if self.clip.is_empty() {
            self.info("nothing to paste: copy blocks first");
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

    // Moving between a model and its subsystems.

    /// Opens subsystem block `name` of the diagram shown in the active tab: an inline
    /// one in place (the tab's view), a file as its own tab.
    fn open_subsystem(&mut self, name: &str) {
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
    fn go_back(&mut self) {
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        if tab.view.pop().is_none() {
            let parent = tab.parent.as_ref().map(|(id, _)| *id);
            if let Some(i) = self.tabs.iter().position(|t| Some(t.id) == parent) {
                self.active = i;
            }
        }
    }

    // Runs, data and diagnosis.

    /// Starts a run of the active document (cancelling one in progress).
    pub(super) fn start_run(&mut self, ctx: &egui::Context) {
        let Some(tab) = self.tabs.get(self.active) else {
            return;
        };
        if let Some(r) = self.runner.take() {
            r.cancel();
        }
        self.runs += 1;
        let data = self.measurements.get(self.shown_data);
        let label = match data {
            Some(m) if self.measurements.len() > 1 => {
                format!("run {} ({})", self.runs, m.experiment.name)
            }
            _ => format!("run {}", self.runs),
        };
        self.run_data = data.map(|_| self.shown_data);
        let req = RunRequest {
            label,
            diagram: tab.doc.diagram.clone(),
            path: tab.doc.path.clone(),
            saved: !tab.doc.dirty,
            table: data.map(|m| Arc::new(m.experiment.table.clone())),
            overrides: data
                .map(|m| m.experiment.overrides.clone())
                .unwrap_or_default(),
            no_data: self.scopes.no_data,
            probes: self.scopes.probes.clone(),
        };
        self.run_note = match &req.table {
            Some(_) => String::new(),
            None => req.no_data.describe(&req.diagram),
        };
        let ctx = ctx.clone();
        self.runner = Some(Runner::start(req, self.registry.clone(), move || {
            ctx.request_repaint()
        }));
    }

    /// Takes a finished run into the scopes.
    pub(super) fn poll_runner(&mut self) {
        let Some(r) = &mut self.runner else { return };
        let Poll::Finished(result) = r.poll() else {
            return;
        };
        let (label, on_data) = (r.label.clone(), r.on_data);
        self.runner = None;
        match result {
            Ok(trace) => {
                let data = self.run_data.take().filter(|_| on_data);
                let fit = match data.and_then(|i| self.measurements.get_mut(i)) {
                    Some(m) => {
                        let fit = crate::measure::fit(m, &trace);
                        m.last_error = Some(fit.error());
                        Some(fit)
                    }
                    None => None,
                };
                let note = std::mem::take(&mut self.run_note);
                let flat = trace.values.iter().all(|v| v.iter().all(|x| *x == v[0]));
                match (flat && !trace.values.is_empty(), note.is_empty()) {
                    (true, _) => self.error(format!(
                        "{label}: every output is constant: nothing drives the model \
                         ({}; load a measurement or step the inports)",
                        if note.is_empty() {
                            "no data"
                        } else {
                            note.as_str()
                        }
                    )),
                    (false, true) => self.info(format!("{label}: {} samples", trace.len())),
                    (false, false) => {
                        self.info(format!("{label}: {} samples; {note}", trace.len()))
                    }
                }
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

    /// Loads the CSV the dialog describes, next to the experiments already loaded (in
    /// place of one from the same file), and drives the runs with it.
    fn load_measurement(&mut self) {
        let path = PathBuf::from(self.measure_dialog.path.trim());
        match crate::measure::load(&path, &self.measure_dialog.rows) {
            Ok(m) => {
                self.info(format!(
                    "measurement {}: {} rows",
                    path.display(),
                    m.experiment.table.len()
                ));
                self.measurements.retain(|old| old.path != m.path);
                self.measurements.push(m);
                self.shown_data = self.measurements.len() - 1;
                self.measure_dialog.open = false;
                self.measure_dialog.error = None;
            }
            Err(e) => self.measure_dialog.error = Some(e),
        }
    }

    /// Loads every experiment of a suite file in place of what was loaded.
    fn load_suite(&mut self, path: &Path) {
        match crate::measure::load_suite(path) {
            Ok(all) => {
                self.info(format!(
                    "suite {}: {} experiments",
                    path.display(),
                    all.len()
                ));
                self.measurements = all;
                self.shown_data = 0;
                self.run_queue.clear();
                self.measure_dialog.error = None;
            }
            Err(e) => self.measure_dialog.error = Some(e),
        }
    }

    fn start_diagnosis(&mut self, ctx: &egui::Context) {
        let exps: Vec<_> = self
            .measurements
            .iter()
            .map(|m| m.experiment.clone())
            .collect();
        if let Some(doc) = self.doc() {
            let (model, ctx) = (doc.diagram.clone(), ctx.clone());
            let d = self.diagnoser.clone();
            self.diagnose
                .start(d, model, exps, move || ctx.request_repaint());
        }
    }

    /// Shows a diagram proposed by diagnose in place of the open one (undoable), marks
    /// the blocks it changed and runs it.
    fn apply_effect(&mut self, d: Diagram, ctx: &egui::Context) {
        let blocks = match self.doc() {
            Some(doc) => edit::changed_blocks(&doc.diagram, &d),
            None => Vec::new(),
        };
        match self.tabs.get_mut(self.active) {
            Some(tab) => tab.doc.replace(d),
            None => self.add_document(Document::new(d, None)),
        }
        if let Some(tab) = self.tab() {
            self.changed = Some(Changed {
                tab: tab.id,
                blocks: blocks.clone(),
            });
        }
        let what = if blocks.is_empty() {
            "parameters".to_string()
        } else {
            blocks.join(", ")
        };
        self.info(format!(
            "effect applied to {what}: running it (undo to go back)"
        ));
        self.start_run(ctx);
    }
}

fn current_path_text(doc: &Document) -> String {
    doc.path
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    canon(a) == canon(b)
}
