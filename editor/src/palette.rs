//! The block palette: every registry kind grouped by category, searchable; click a
//! kind to add it, or drag it onto the canvas.

use egui::Ui;
use indexmap::IndexMap;
use servoscope_engine::{BlockKind, Registry};

/// Payload of a palette drag: the kind's name.
#[derive(Clone, Debug)]
pub struct PaletteDrag(pub &'static str);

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
        egui::ScrollArea::vertical().show(ui, |ui| {
            for (category, kinds) in grouped(registry, &self.search) {
                egui::CollapsingHeader::new(category)
                    .default_open(true)
                    .open(searching.then_some(true))
                    .show(ui, |ui| {
                        for k in kinds {
                            let button =
                                egui::Button::new(k.name).sense(egui::Sense::click_and_drag());
                            let r = ui.add(button).on_hover_text(k.summary);
                            r.dnd_set_drag_payload(PaletteDrag(k.name));
                            if r.dragged() {
                                egui::Tooltip::always_open(
                                    ui.ctx().clone(),
                                    ui.layer_id(),
                                    r.id.with("drag"),
                                    egui::PopupAnchor::Pointer,
                                )
                                .show(|ui| ui.label(format!("add {}", k.name)));
                            }
                            if r.clicked() {
                                clicked = Some(k.name);
                            }
                        }
                    });
            }
        });
        clicked
    }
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
    }
}
