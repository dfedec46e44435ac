//! One open model: the diagram, its file, a dirty flag and undo/redo of whole-diagram
//! snapshots. Every change goes through [`Document::edit`] so it can be undone;
//! [`Focus`] edits an inline subsystem of it through the same history.

use crate::edit;
use servoscope_engine::diagram::Diagram;
use servoscope_engine::load::{load_diagram, save_diagram};
use std::path::{Path, PathBuf};

/// How many snapshots undo keeps.
const UNDO_DEPTH: usize = 200;

/// An open model.
#[derive(Clone, Debug, Default)]
pub struct Document {
    pub diagram: Diagram,
    pub path: Option<PathBuf>,
    pub dirty: bool,
    undo: Vec<Diagram>,
    redo: Vec<Diagram>,
    /// Tag of the last edit: edits with the same tag in a row merge into one undo step
    /// (a slider drag, a block drag, typing into one field).
    merge_tag: Option<String>,
    /// Bumped on every change; views rebuild from the diagram when it moves.
    pub revision: u64,
    /// Bumped on every change but a layout move: what the engine sees changed.
    pub model_revision: u64,
}

impl Document {
    pub fn new(diagram: Diagram, path: Option<PathBuf>) -> Self {
        Document {
            diagram,
            path,
            ..Default::default()
        }
    }

    /// Opens a model file; the error is one line.
    pub fn open(path: &Path) -> Result<Self, String> {
        let d = load_diagram(path).map_err(|e| e.to_string())?;
        Ok(Document::new(d, Some(path.to_path_buf())))
    }

    /// The tab title: model name or file name, with `*` when unsaved.
    pub fn title(&self) -> String {
        let base = match (&self.path, self.diagram.name.is_empty()) {
            (Some(p), _) => p
                .file_name()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_default(),
            (None, false) => self.diagram.name.clone(),
            (None, true) => "untitled".into(),
        };
        if self.dirty {
            format!("{base} *")
        } else {
            base
        }
    }

    /// Applies a change as one undo step.
    pub fn edit<R>(&mut self, f: impl FnOnce(&mut Diagram) -> R) -> R {
        self.merge_tag = None;
        self.snapshot();
        self.apply(f)
    }

    /// Applies a change that merges with the previous one when it has the same `tag`.
    pub fn edit_merged<R>(&mut self, tag: &str, f: impl FnOnce(&mut Diagram) -> R) -> R {
        if self.merge_tag.as_deref() != Some(tag) {
            self.snapshot();
            self.merge_tag = Some(tag.to_string());
        }
        self.apply(f)
    }

    /// A layout-only change (a block drag), merged like [`Document::edit_merged`] with
    /// tag "move"; it leaves [`Document::model_revision`] alone, so nothing recompiles.
    pub fn edit_layout<R>(&mut self, f: impl FnOnce(&mut Diagram) -> R) -> R {
        let model = self.model_revision;
        let r = self.edit_merged("move", f);
        self.model_revision = model;
        r
    }

    /// Ends a merged edit (the next one with the same tag is a new undo step).
    pub fn end_merge(&mut self) {
        self.merge_tag = None;
    }

    /// Replaces the whole diagram (e.g. an effect applied by diagnose), undoably.
    pub fn replace(&mut self, diagram: Diagram) {
        self.edit(|d| *d = diagram);
    }

    fn snapshot(&mut self) {
        self.undo.push(self.diagram.clone());
        if self.undo.len() > UNDO_DEPTH {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    fn apply<R>(&mut self, f: impl FnOnce(&mut Diagram) -> R) -> R {
        let r = f(&mut self.diagram);
        self.dirty = true;
        self.revision += 1;
        self.model_revision += 1;
        r
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self) -> bool {
        let Some(prev) = self.undo.pop() else {
            return false;
        };
        self.redo.push(std::mem::replace(&mut self.diagram, prev));
        self.after_history();
        true
    }

    pub fn redo(&mut self) -> bool {
        let Some(next) = self.redo.pop() else {
            return false;
        };
        self.undo.push(std::mem::replace(&mut self.diagram, next));
        self.after_history();
        true
    }

    fn after_history(&mut self) {
        self.merge_tag = None;
        self.dirty = true;
        self.revision += 1;
        self.model_revision += 1;
    }

    /// Saves atomically to `path` (layout included) and makes it the document's file.
    pub fn save_as(&mut self, path: &Path) -> Result<(), String> {
        save_diagram(&self.diagram, path).map_err(|e| e.to_string())?;
        self.path = Some(path.to_path_buf());
        self.dirty = false;
        Ok(())
    }

    /// Saves to the document's file.
    pub fn save(&mut self) -> Result<(), String> {
        match self.path.clone() {
            Some(p) => self.save_as(&p),
            None => Err("no file yet: use Save as".into()),
        }
    }
}

/// A document seen inside one of its inline subsystems (`path`: block names from the
/// root inwards): reads and edits go to that diagram, the undo history stays the
/// document's. A path that no longer resolves shows the root.
pub struct Focus<'a> {
    pub doc: &'a mut Document,
    pub path: &'a [String],
}

impl<'a> Focus<'a> {
    pub fn new(doc: &'a mut Document, path: &'a [String]) -> Self {
        Focus { doc, path }
    }

    /// True at the model itself.
    pub fn is_root(&self) -> bool {
        self.path.is_empty()
    }

    pub fn diagram(&self) -> &Diagram {
        edit::inner(&self.doc.diagram, self.path).unwrap_or(&self.doc.diagram)
    }

    pub fn edit<R>(&mut self, f: impl FnOnce(&mut Diagram) -> R) -> R {
        let path = self.path;
        self.doc.edit(|d| f(at(d, path)))
    }

    pub fn edit_merged<R>(&mut self, tag: &str, f: impl FnOnce(&mut Diagram) -> R) -> R {
        let path = self.path;
        self.doc.edit_merged(tag, |d| f(at(d, path)))
    }

    pub fn edit_layout<R>(&mut self, f: impl FnOnce(&mut Diagram) -> R) -> R {
        let path = self.path;
        self.doc.edit_layout(|d| f(at(d, path)))
    }
}

fn at<'d>(d: &'d mut Diagram, path: &[String]) -> &'d mut Diagram {
    if edit::inner(d, path).is_none() {
        return d;
    }
    edit::inner_mut(d, path).expect("the path resolves")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::{add_block, move_block};

    #[test]
    fn undo_redo_walk_the_snapshots() {
        let mut doc = Document::default();
        doc.edit(|d| add_block(d, "gain", (0.0, 0.0)));
        doc.edit(|d| add_block(d, "gain", (50.0, 0.0)));
        assert_eq!(doc.diagram.blocks.len(), 2);
        assert!(doc.undo());
        assert_eq!(doc.diagram.blocks.len(), 1);
        assert!(doc.redo());
        assert_eq!(doc.diagram.blocks.len(), 2);
        doc.undo();
        doc.undo();
        assert!(!doc.undo(), "nothing left to undo");
        assert!(doc.diagram.blocks.is_empty());
        doc.redo();
        doc.edit(|d| add_block(d, "sum", (0.0, 0.0)));
        assert!(!doc.can_redo(), "a new edit clears redo");
    }

    #[test]
    fn merged_edits_are_one_undo_step() {
        let mut doc = Document::default();
        doc.edit(|d| add_block(d, "gain", (0.0, 0.0)));
        for i in 0..10 {
            doc.edit_merged("drag gain1", |d| move_block(d, "gain1", (i as f32, 0.0)));
        }
        doc.end_merge();
        assert_eq!(doc.diagram.layout["gain1"], (9.0, 0.0));
        doc.undo();
        assert_eq!(doc.diagram.layout["gain1"], (0.0, 0.0));
    }

    #[test]
    fn save_is_atomic_and_keeps_layout() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.ron");
        let mut doc = Document::default();
        doc.edit(|d| add_block(d, "gain", (12.5, 7.0)));
        assert!(doc.save().is_err(), "no path yet");
        doc.save_as(&path).unwrap();
        assert!(!doc.dirty);
        let again = Document::open(&path).unwrap();
        assert_eq!(again.diagram.layout["gain1"], (12.5, 7.0));
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "no temporary file left behind");
        std::fs::write(&path, "Model(blocks: {").unwrap();
        let e = Document::open(&path).unwrap_err();
        assert!(!e.contains('\n') && e.contains("m.ron"), "{e}");
    }
    #[test]
    fn focus_edits_an_inline_subsystem_with_one_history() {
        let mut inner = Diagram::default();
        add_block(&mut inner, "gain", (0.0, 0.0));
        let mut sub = servoscope_engine::BlockDef::new("subsystem");
        sub.inline = Some(Box::new(inner));
        let mut doc = Document::default();
        doc.diagram.blocks.insert("valve".into(), sub);
        let path = vec!["valve".to_string()];
        let mut f = Focus::new(&mut doc, &path);
        assert!(f.diagram().blocks.contains_key("gain1"));
        f.edit(|d| add_block(d, "sum", (5.0, 5.0)));
        f.edit_layout(|d| move_block(d, "sum1", (7.0, 7.0)));
        let inline = |doc: &Document| doc.diagram.blocks["valve"].inline.clone().unwrap();
        assert_eq!(inline(&doc).layout["sum1"], (7.0, 7.0));
        assert_eq!(doc.diagram.blocks.len(), 1, "the root is unchanged");
        let model = doc.model_revision;
        doc.edit_layout(|d| move_block(d, "valve", (1.0, 1.0)));
        assert_eq!(doc.model_revision, model, "a move does not recompile");
        doc.undo();
        doc.undo();
        assert!(
            !inline(&doc).blocks.contains_key("sum1"),
            "undo reaches inside"
        );
    }
}
