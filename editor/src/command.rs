//! What the user asked for. Panels, menus and shortcuts only read the editor's state and
//! push [`Command`]s; [`crate::App`] applies them in one place at the end of the frame
//! (`app/command_handling.rs`), so a rule such as "the selection belongs to the view
//! shown" is written once.

use crate::app::Page;
use crate::canvas::Action;
use servoscope_engine::diagram::Diagram;
use std::path::PathBuf;

/// One request to the editor.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    // Files and tabs.
    NewModel,
    /// Ask for a model file (the system dialog, or the in-app path prompt).
    AskOpen,
    /// The in-app path prompt for opening, whatever dialogs are in use.
    TypeOpenPath,
    Open(PathBuf),
    Save,
    AskSaveAs,
    /// The in-app path prompt for saving, whatever dialogs are in use.
    TypeSavePath,
    SaveAs(PathBuf),
    ShowTab(usize),
    /// Close a tab, asking first when it has unsaved changes.
    CloseTab(usize),
    /// Close the window, asking first about every tab with unsaved changes.
    Quit,
    /// The answer to "save changes before closing?" for the tab being closed.
    CloseAnswer(CloseAnswer),
    /// Open the autosaved copy `i` of the recovery list as an unsaved document.
    Recover(usize),
    DiscardRecovery(usize),

    // Editing the shown diagram.
    Canvas(Action),
    /// Add a block of this kind (or a port: see [`crate::palette::PORT_KINDS`]).
    AddBlock(String),
    /// Blocks dragged on the canvas: layout key and new position (one merged undo step).
    MoveBlocks(Vec<(String, (f32, f32))>),
    Undo,
    Redo,
    Copy,
    Cut,
    /// Paste the editor's clipboard (or blocks copied as text from another window).
    Paste(Option<String>),
    DeleteSelected,
    /// Show a block in the inspector with the cursor in its name field.
    StartRename(String),
    /// [`Command::StartRename`] for the one selected block (or the inspected one).
    RenameSelected,
    Rename {
        from: String,
        to: String,
    },

    // Moving between a model and its subsystems.
    OpenSubsystem(String),
    Back,
    /// This many levels deep into the active tab's inline subsystems.
    ShowDepth(usize),

    // Runs, data and diagnosis.
    Run,
    CancelRun,
    /// Parameters moved on the tuning page: rerun once they rest.
    Retune,
    ShowPage(Page),
    /// Load the CSV the measurement page describes, next to those already loaded.
    LoadMeasurement,
    /// Read a CSV's columns and load it with its own column names.
    LoadCsv(PathBuf),
    /// Load every experiment of a suite file (in place of what was loaded).
    LoadSuite(PathBuf),
    /// Drive the runs with loaded experiment `i`.
    ShowMeasurement(usize),
    RemoveMeasurement(usize),
    /// Run the model on every loaded experiment, one after the other.
    RunEach,
    RunDiagnosis,
    /// Replace the model by a version diagnose proposes (undoable), and rerun it.
    ApplyEffect(Box<Diagram>),
}

/// The buttons of the unsaved-changes prompt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloseAnswer {
    Save,
    Discard,
    Cancel,
}
