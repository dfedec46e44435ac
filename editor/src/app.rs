//! The editor's state: open documents, panels, the run in progress, the measurement
//! and the file services. [`App::ui`] draws one frame: the panels read the state and
//! push [`Command`]s, which [`App::run_cmd`] (in `app/command_handling.rs`) applies at
//! the end of the frame. It works in a real window and in the kittest harness alike.

mod command_handling;

use crate::canvas::{self, Canvas};
use crate::command::Command;
use crate::diagnose::{self, DiagnosePanel, Diagnoser};
use crate::document::{Document, Focus};
use crate::edit::{self, Clip};
use crate::files::{self, Autosave, Recent};
use crate::inspector::{self, Inspector};
use crate::measure::{MeasureDialog, Measurement};
use crate::palette::Palette;
use crate::picker::{Picker, Purpose};
use crate::ports::{self, Interfaces};
use crate::prompts::Prompts;
use crate::runner::Runner;
use crate::scopes::{Run, Scopes};
use crate::tuning::{self, Debounce};
use crate::{measurement_page, menus, navigate, status_bar, welcome};
use egui::{Key, Modifiers, Ui};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::Registry;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long after the last change a document's recovery file is written.
const AUTOSAVE_DEFAULT: Duration = Duration::from_secs(2);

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

    /// What the canvas shows of this tab: its view of the document.
    fn shown_key(&self) -> (u64, Vec<String>) {
        (self.id, self.view.clone())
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

/// Tabs waiting to be closed, in order; the first one with unsaved changes is asked
/// about. `quit`: close the window once they are all gone.
#[derive(Debug, Default)]
struct Closing {
    tabs: Vec<u64>,
    quit: bool,
}

/// Blocks that an applied effect changed, marked on the canvas of their tab.
struct Changed {
    tab: u64,
    blocks: Vec<String>,
}

/// The whole editor.
pub struct App {
    registry: Registry,
    tabs: Vec<Tab>,
    active: usize,
    next_id: u64,
    canvas: Canvas,
    palette: Palette,
    inspector: Inspector,
    scopes: Scopes,
    runner: Option<Runner>,
    runs: usize,
    /// What drives the run in progress when there is no data, in words.
    run_note: String,
    /// Loaded experiments; runs use the one at `shown_data`, diagnose uses them all.
    measurements: Vec<Measurement>,
    shown_data: usize,
    /// Experiments still to run, for "Run each".
    run_queue: std::collections::VecDeque<usize>,
    /// The experiment the run in progress is on.
    run_data: Option<usize>,
    measure_dialog: MeasureDialog,
    diagnose: DiagnosePanel,
    diagnoser: Arc<dyn Diagnoser>,
    live_tuning: bool,
    debounce: Debounce,
    status: Option<Status>,
    clip: Clip,
    pastes: usize,
    /// The selected blocks of the shown view, by name (what its canvas reports).
    selected: Vec<String>,
    /// The block the inspector shows.
    inspected: Option<String>,
    /// The tab and view the selection belongs to.
    selection_of: Option<(u64, Vec<String>)>,
    page: Page,
    config: PathBuf,
    recent: Recent,
    autosave: Autosave,
    prompts: Prompts,
    closing: Closing,
    /// The window may close (every tab was saved or discarded).
    may_close: bool,
    changed: Option<Changed>,
    /// Use the system's file dialogs for Open / Save as (off: the in-app ones).
    native_dialogs: bool,
    /// A file dialog asked for since the last frame.
    asked: Option<Purpose>,
    picker: Picker,
    /// Commands sent from outside a frame (start-up arguments, tests).
    queued: Vec<Command>,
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
            run_note: String::new(),
            measurements: Vec::new(),
            shown_data: 0,
            run_queue: Default::default(),
            run_data: None,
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
            selection_of: None,
            page: Page::Inspector,
            recent: Recent::load(&config),
            prompts: Prompts::new(files::list_recoveries(&config)),
            config,
            autosave: Autosave::new(AUTOSAVE_DEFAULT),
            closing: Closing::default(),
            may_close: false,
            changed: None,
            native_dialogs: false,
            asked: None,
            picker: Picker::default(),
            queued: Vec::new(),
            settle: 3,
        }
    }

    // Settings.

    /// How long after a change the recovery file is written (default 2 s).
    pub fn set_autosave_interval(&mut self, interval: Duration) {
        self.autosave = Autosave::new(interval);
    }

    /// Use the system's file dialogs (off, the default: the in-app path prompts).
    pub fn set_native_dialogs(&mut self, on: bool) {
        self.native_dialogs = on;
    }

    /// Rerun while a tuning slider moves (default on).
    pub fn set_live_tuning(&mut self, on: bool) {
        self.live_tuning = on;
    }

    /// The diagnosis the Diagnose page runs (default: the engine's).
    pub fn set_diagnoser(&mut self, diagnoser: Arc<dyn Diagnoser>) {
        self.diagnoser = diagnoser;
    }

    /// Queues a command; it is applied during the next frame.
    pub fn send(&mut self, cmd: Command) {
        self.queued.push(cmd);
    }

    /// Adds a document as a new tab and shows it.
    pub fn add_document(&mut self, doc: Document) {
        self.tabs.push(Tab::new(doc, self.next_id));
        self.next_id += 1;
        self.active = self.tabs.len() - 1;
    }

    // What the editor shows (read by the panels and by tests).

    pub fn tabs(&self) -> &[Tab] {
        &self.tabs
    }

    /// The index of the tab shown.
    pub fn active(&self) -> usize {
        self.active
    }

    pub fn tab(&self) -> Option<&Tab> {
        self.tabs.get(self.active)
    }

    pub fn doc(&self) -> Option<&Document> {
        self.tab().map(|t| &t.doc)
    }

    pub fn status(&self) -> Option<&Status> {
        self.status.as_ref()
    }

    /// The finished runs, oldest first.
    pub fn runs(&self) -> &[Run] {
        &self.scopes.runs
    }

    pub fn runner(&self) -> Option<&Runner> {
        self.runner.as_ref()
    }

    pub fn is_running(&self) -> bool {
        self.runner.is_some()
    }

    pub fn is_diagnosing(&self) -> bool {
        self.diagnose.pending.is_some()
    }

    /// The experiment runs are driven by.
    pub fn measurement(&self) -> Option<&Measurement> {
        self.measurements.get(self.shown_data)
    }

    /// Every loaded experiment.
    pub fn measurements(&self) -> &[Measurement] {
        &self.measurements
    }

    /// Why the measurement page could not read or load its file.
    pub fn measurement_error(&self) -> Option<&str> {
        self.measure_dialog.error.as_deref()
    }

    pub fn selected(&self) -> &[String] {
        &self.selected
    }

    pub fn inspected(&self) -> Option<&str> {
        self.inspected.as_deref()
    }

    pub fn page(&self) -> Page {
        self.page
    }

    pub fn recent(&self) -> &Recent {
        &self.recent
    }

    pub fn native_dialogs(&self) -> bool {
        self.native_dialogs
    }

    pub fn has_clip(&self) -> bool {
        !self.clip.is_empty()
    }

    /// The shown diagram's wires on their routes, and its blocks (canvas coordinates).
    pub fn wire_routes(&self) -> (&[crate::wires::Wire], Vec<egui::Rect>) {
        self.canvas.routes()
    }

    /// Blocks an applied effect changed, on the shown diagram.
    pub fn changed_blocks(&self) -> &[String] {
        match (&self.changed, self.tab()) {
            (Some(c), Some(t)) if c.tab == t.id && t.view.is_empty() => &c.blocks,
            _ => &[],
        }
    }

    /// The window asked to close and nothing unsaved is left in the way.
    pub fn may_close(&self) -> bool {
        self.may_close
    }

    /// A prompt is waiting for an answer about unsaved changes.
    pub fn is_asking_to_save(&self) -> bool {
        self.prompts.unsaved.is_some()
    }

    fn info(&mut self, text: impl Into<String>) {
        self.status = Some(Status {
            text: text.into(),
            error: false,
        });
    }

    fn error(&mut self, text: impl Into<String>) {
        self.status = Some(Status {
            text: text.into(),
            error: true,
        });
    }

    /// Draws one frame and applies what was asked in it.
    pub fn ui(&mut self, ui: &mut Ui) {
        let ctx = ui.ctx().clone();
        self.poll_workers();
        if let Some(tab) = self.tabs.get_mut(self.active) {
            tab.refresh(&self.registry);
        }
        let mut cmds = std::mem::take(&mut self.queued);
        shortcuts(&ctx, &mut cmds);
        if ctx.input(|i| i.viewport().close_requested()) && !self.may_close {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            cmds.push(Command::Quit);
        }
        menus::menu_bar(ui, self, &mut cmds);
        status_bar::show(ui, self, &mut cmds);
        egui::Panel::bottom("scopes")
            .resizable(true)
            .default_size(320.0)
            .show(ui, |ui| {
                let inports = self
                    .tab()
                    .is_some_and(|t| !t.doc.diagram.inports.is_empty());
                let data = self.measurements.get(self.shown_data);
                self.scopes.ui(ui, data, inports)
            });
        egui::Panel::left("palette")
            .resizable(true)
            .default_size(170.0)
            .show(ui, |ui| {
                if let Some(kind) = self.palette.ui(ui, &self.registry) {
                    cmds.push(Command::AddBlock(kind.to_string()));
                }
            });
        egui::Panel::right("side")
            .resizable(true)
            .default_size(400.0)
            .show(ui, |ui| self.side_panel(ui, &mut cmds));
        egui::CentralPanel::default().show(ui, |ui| self.central(ui, &mut cmds));
        self.prompts.show(&ctx, &mut cmds);
        if !cmds.is_empty() {
            ctx.request_repaint();
        }
        for cmd in cmds {
            self.run_cmd(cmd, &ctx);
        }
        self.after_commands(&ctx);
    }

    /// What every frame does once the commands are applied: the selection follows the
    /// view, file dialogs answer, closing goes on, tuning reruns, autosave writes.
    fn after_commands(&mut self, ctx: &egui::Context) {
        let shown = self.tab().map(Tab::shown_key);
        if shown != self.selection_of {
            // The selection belongs to its view (another tab, a subsystem, back): the
            // old one's is dropped, and the canvas reports the new one's (what the user
            // chose there, or nothing) from the next frame on.
            self.selection_of = shown;
            self.selected.clear();
            self.inspected = None;
        }
        self.file_dialogs(ctx);
        self.continue_closing(ctx);
        if self.runner.is_none() {
            if let Some(next) = self.run_queue.pop_front() {
                self.shown_data = next;
                self.start_run(ctx);
            }
        }
        if self.live_tuning && self.debounce.ready(Instant::now()) {
            self.start_run(ctx);
        } else if self.debounce.is_pending() {
            ctx.request_repaint_after(self.debounce.delay);
        }
        self.autosave_tick(ctx);
    }

    /// Takes what the run and the diagnosis threads sent.
    fn poll_workers(&mut self) {
        self.poll_runner();
        self.diagnose.poll();
    }

    fn central(&mut self, ui: &mut Ui, cmds: &mut Vec<Command>) {
        if self.tabs.get(self.active).is_none() {
            welcome::show(ui, self, cmds);
            return;
        }
        navigate::breadcrumb(ui, self, cmds);
        let Some(tab) = self.tabs.get_mut(self.active) else {
            return;
        };
        tab.refresh(&self.registry);
        let key = canvas::Key {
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
        let errors: Vec<String> = tab
            .check
            .as_ref()
            .err()
            .and_then(|e| ports::offending_block(e, tab.shown(), &tab.view))
            .into_iter()
            .collect();
        let changed = match &self.changed {
            Some(c) if c.tab == tab.id && tab.view.is_empty() => c.blocks.clone(),
            _ => Vec::new(),
        };
        let marks = canvas::Marks {
            error: &errors,
            changed: &changed,
        };
        let out = self.canvas.ui(ui, &self.registry, &marks);
        if !out.moved.is_empty() {
            cmds.push(Command::MoveBlocks(out.moved));
        }
        if ui.input(|i| i.pointer.any_released()) {
            tab.doc.end_merge();
        }
        if out.selected != self.selected && out.selected.len() == 1 {
            self.inspected = Some(out.selected[0].clone());
        }
        self.selected = out.selected;
        cmds.extend(out.actions.into_iter().map(Command::Canvas));
    }

    fn side_panel(&mut self, ui: &mut Ui, cmds: &mut Vec<Command>) {
        ui.horizontal(|ui| {
            for (p, label) in [
                (Page::Inspector, "Inspector"),
                (Page::Tuning, "Tuning"),
                (Page::Measurement, "Measurement"),
                (Page::Diagnose, "Diagnose"),
            ] {
                if ui.selectable_label(self.page == p, label).clicked() {
                    cmds.push(Command::ShowPage(p));
                }
            }
        });
        ui.separator();
        match self.page {
            Page::Measurement => {
                let names = self.doc().map(|d| port_names(&d.diagram));
                let loaded = measurement_page::Loaded {
                    all: &self.measurements,
                    shown: self.shown_data,
                    running: self.runner.is_some() || !self.run_queue.is_empty(),
                };
                let names = names.unwrap_or_default();
                measurement_page::show(ui, &mut self.measure_dialog, &loaded, &names, cmds);
            }
            Page::Diagnose => {
                let has_data = !self.measurements.is_empty();
                match self.diagnose.ui(ui, has_data) {
                    Some(diagnose::Request::Run) => cmds.push(Command::RunDiagnosis),
                    Some(diagnose::Request::Apply(d)) => cmds.push(Command::ApplyEffect(d)),
                    None => {}
                }
            }
            Page::Tuning => {
                let Some(tab) = self.tabs.get_mut(self.active) else {
                    ui.label("No model open.");
                    return;
                };
                if tuning::ui(ui, &mut tab.doc, &mut self.live_tuning) {
                    cmds.push(Command::Retune);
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
                    Some(inspector::Request::Rename { from, to }) => {
                        cmds.push(Command::Rename { from, to })
                    }
                    Some(inspector::Request::Open(name)) => cmds.push(Command::OpenSubsystem(name)),
                    None => {}
                }
            }
        }
    }

    /// Called when the window closes: recovery files stay only for unsaved work.
    pub fn on_exit(&mut self) {
        self.write_recoveries();
        for tab in self.tabs.iter().filter(|t| !t.doc.dirty) {
            let _ = std::fs::remove_file(files::recovery_path(&self.config, tab.id));
        }
    }

    /// Writes the recovery files of documents changed since their last one.
    fn write_recoveries(&mut self) {
        for tab in &mut self.tabs {
            if tab.doc.dirty && tab.autosaved != tab.doc.revision {
                let file = files::recovery_path(&self.config, tab.id);
                if files::write_recovery(&file, &tab.doc).is_ok() {
                    tab.autosaved = tab.doc.revision;
                }
            }
        }
    }

    /// Autosave: a changed document's recovery file is rewritten at most once per
    /// autosave interval (2 s), so a crash loses at most that much work.
    fn autosave_tick(&mut self, ctx: &egui::Context) {
        let stale = self
            .tabs
            .iter()
            .any(|t| t.doc.dirty && t.autosaved != t.doc.revision);
        if !stale {
            return;
        }
        if self.autosave.due(Instant::now()) {
            self.write_recoveries();
        } else {
            ctx.request_repaint_after(self.autosave.interval);
        }
    }
}

/// The diagram's inports and outports, as the measurement page offers them.
fn port_names(d: &Diagram) -> Vec<(String, &'static str)> {
    let ins = d.inports.iter().map(|i| (i.name.clone(), "inport"));
    ins.chain(d.outports.iter().map(|o| (o.name.clone(), "outport")))
        .collect()
}

/// Keyboard shortcuts (when no text field has the keyboard).
fn shortcuts(ctx: &egui::Context, cmds: &mut Vec<Command>) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    let cmd = Modifiers::COMMAND;
    let shift_cmd = Modifiers::COMMAND | Modifiers::SHIFT;
    // A real window turns Ctrl+C/X/V into these events (Paste only when the system
    // clipboard holds text); the test harness sends the keys.
    let (copy_event, cut_event, paste_event) = ctx.input(|i| {
        let paste = i.events.iter().find_map(|e| match e {
            egui::Event::Paste(text) => Some(text.clone()),
            _ => None,
        });
        let has = |want: &egui::Event| i.events.iter().any(|e| e == want);
        (has(&egui::Event::Copy), has(&egui::Event::Cut), paste)
    });
    let k = |m: Modifiers, key: Key| ctx.input_mut(|i| i.consume_key(m, key));
    let table = [
        (k(shift_cmd, Key::Z) | k(cmd, Key::Y), Command::Redo),
        (k(cmd, Key::Z), Command::Undo),
        (k(cmd, Key::C) | copy_event, Command::Copy),
        (k(cmd, Key::X) | cut_event, Command::Cut),
        (k(shift_cmd, Key::S), Command::AskSaveAs),
        (k(cmd, Key::S), Command::Save),
        (k(cmd, Key::O), Command::AskOpen),
        (k(cmd, Key::N), Command::NewModel),
        (
            k(Modifiers::NONE, Key::Delete) | k(Modifiers::NONE, Key::Backspace),
            Command::DeleteSelected,
        ),
        (k(Modifiers::NONE, Key::F5), Command::Run),
    ];
    cmds.extend(table.into_iter().filter(|(hit, _)| *hit).map(|(_, c)| c));
    if k(cmd, Key::V) || paste_event.is_some() {
        cmds.push(Command::Paste(paste_event));
    }
    if k(Modifiers::NONE, Key::F2) {
        cmds.push(Command::RenameSelected);
    }
}
