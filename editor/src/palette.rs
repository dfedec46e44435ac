//! The block palette: the model's ports, then every registry kind grouped by category,
//! searchable; click a kind to add it, or drag it onto the canvas. Hydraulic kinds show
//! their ISO 1219 symbol.

use crate::symbols::symbol;
use egui::Ui;
use indexmap::IndexMap;
use servoscope_engine::{BlockKind, Registry};

/// Room for a kind's symbol before its name (empty for kinds without one).
const ICON_SIZE: egui::Vec2 = egui::vec2(22.0, 16.0);

/// Payload of a palette drag: the kind's name.
#[derive(Clone, Debug)]
pub struct PaletteDrag(pub &'static str);

/// A model port, offered in the palette next to the blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PortKind {
    Inport,
    Outport,
}

/// The palette's "ports" entries: name and what it does.
pub const PORT_KINDS: [(&str, &str); 2] = [
    (
        "inport",
        "a model input: measured data drives it, else its default value",
    ),
    (
        "outport",
        "a model output (a scope): every run records and plots it; saved with the model",
    ),
];

/// The port a palette entry stands for, if it is one.
pub fn port_kind(name: &str) -> Option<PortKind> {
    match name {
        "inport" => Some(PortKind::Inport),
        "outport" => Some(PortKind::Outport),
        _ => None,
    }
}

/// The port entries matching `search`.
pub fn ports(search: &str) -> Vec<(&'static str, &'static str)> {
    let needle = search.trim().to_lowercase();
    PORT_KINDS
        .into_iter()
        .filter(|(n, s)| needle.is_empty() || n.contains(&needle) || s.contains(&needle))
        .collect()
}

/// The palette's state.
#[derive(Debug, Default)]
pub struct Palette {
    pub search: String,
}

/// Kinds matching `search` (name, category or summary), grouped by category in
/// registry order.
pub fn grouped<'a>(
    registry: &'a Registry,
    search: &str,
) -> IndexMap<&'static str, Vec<&'a BlockKind>> {
    let needle = search.trim().to_lowercase();
    let mut out: IndexMap<&'static str, Vec<&BlockKind>> = IndexMap::new();
    for k in registry.kinds() {
        let hit = needle.is_empty()
            || k.name.contains(&needle)
            || k.category.contains(&needle)
            || k.summary.to_lowercase().contains(&needle);
        if hit {
            out.entry(k.category).or_default().push(k);
        }
    }
    out
}

impl Palette {
    /// Shows the palette; returns the kind clicked, if any.
    pub fn ui(&mut self, ui: &mut Ui, registry: &Registry) -> Option<&'static str> {
        let mut clicked = None;
        ui.heading("Blocks");
        ui.add(egui::TextEdit::singleline(&mut self.search).hint_text("search blocks"));
        let searching = !self.search.trim().is_empty();
        let ports = ports(&self.search);
        let groups = grouped(registry, &self.search);
        let entries = |kinds: &[&BlockKind]| -> Vec<(&'static str, &'static str)> {
            kinds.iter().map(|k| (k.name, k.summary)).collect()
        };
        let sections = (!ports.is_empty())
            .then_some(("ports", ports))
            .into_iter()
            .chain(groups.iter().map(|(c, kinds)| (*c, entries(kinds))));
        egui::ScrollArea::vertical().show(ui, |ui| {
            for (category, kinds) in sections {
                egui::CollapsingHeader::new(category)
                    .default_open(true)
                    .open(searching.then_some(true))
                    .show(ui, |ui| {
                        for (name, summary) in kinds {
                            if entry(ui, name, summary) {
                                clicked = Some(name);
                            }
                        }
                    });
            }
        });
        clicked
    }
}

/// One palette button: click to add, drag onto the canvas to place; true if clicked.
fn entry(ui: &mut Ui, name: &'static str, summary: &str) -> bool {
    let button = egui::Button::new(name).sense(egui::Sense::click_and_drag());
    let r = ui
        .horizontal(|ui| {
            match symbol(name) {
                Some(s) => s.show(ui, ICON_SIZE),
                None => ui.add_space(ICON_SIZE.x),
            }
            ui.add(button).on_hover_text(summary)
        })
        .inner;
    r.dnd_set_drag_payload(PaletteDrag(name));
    if r.dragged() {
        egui::Tooltip::always_open(
            ui.ctx().clone(),
            ui.layer_id(),
            r.id.with("drag"),
            egui::PopupAnchor::Pointer,
        )
        .show(|ui| ui.label(format!("add {name}")));
    }
    r.clicked()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn search_filters_and_groups_by_category() {
        let reg = servoscope_blocks::registry();
        let all = grouped(&reg, "");
        assert_eq!(
            all.values().map(Vec::len).sum::<usize>(),
            reg.kinds().count()
        );
        let hits = grouped(&reg, "cylinder");
        assert!(hits["hydraulic"].iter().any(|k| k.name == "cylinder"));
        assert!(!hits.contains_key("sources"));
        assert_eq!(ports("").len(), 2);
        assert_eq!(ports("output"), [PORT_KINDS[1]]);
        assert!(ports("cylinder").is_empty());
    }
}
