//! The inspector: the selected block's name (rename), parameters (the kind's defaults
//! from the registry, the values from the diagram) and input sources, and the
//! model-level parameters with units and bounds ("uncertain"), plus the simulation
//! settings. It edits the diagram shown (the model or an inline subsystem).

use crate::document::Focus;
use crate::edit::{self, Target};
use crate::ports::Interfaces;
use egui::Ui;
use indexmap::IndexMap;
use servoscope_engine::diagram::{ParamValue, Parameter};
use servoscope_engine::{ParamUse, Registry};

/// The inspector's state: the text of the field being typed into.
#[derive(Debug, Default)]
pub struct Inspector {
    editing: Option<(String, String)>,
    new_param: String,
    /// The block being renamed and the name typed so far.
    rename: Option<(String, String)>,
    /// Put the cursor into the name field on the next frame (F2, "Rename…").
    pub focus_rename: bool,
}

/// What the inspector asks the editor to do (the editor checks and applies it).
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    Rename { from: String, to: String },
    Open(String),
}

/// A parameter value as the user types it.
pub fn value_text(v: &ParamValue) -> String {
    match v {
        ParamValue::Number(x) => format!("{x}"),
        ParamValue::Text(t) => t.clone(),
        ParamValue::List(l) => ron::to_string(l).unwrap_or_default(),
        ParamValue::Table(t) => ron::to_string(t).unwrap_or_default(),
    }
}

/// Parses typed text: empty removes the value, numbers and `[..]` lists are numbers,
/// anything else is an expression for the engine to evaluate.
pub fn parse_value(text: &str) -> Option<ParamValue> {
    let t = text.trim();
    if t.is_empty() {
        return None;
    }
    if let Ok(x) = t.parse::<f64>() {
        return Some(ParamValue::Number(x));
    }
    if t.starts_with('[') {
        if let Ok(l) = ron::from_str::<Vec<f64>>(t) {
            return Some(ParamValue::List(l));
        }
        if let Ok(m) = ron::from_str::<Vec<Vec<f64>>>(t) {
            return Some(ParamValue::Table(m));
        }
    }
    Some(ParamValue::Text(t.to_string()))
}

impl Inspector {
    /// A text field that keeps what is typed while it has focus; `label` names it for
    /// screen readers (and tests).
    fn field(
        &mut self,
        ui: &mut Ui,
        label: egui::Id,
        key: &str,
        current: String,
        hint: &str,
    ) -> Option<String> {
        let mut text = match &self.editing {
            Some((k, buf)) if k == key => buf.clone(),
            _ => current,
        };
        let edit = egui::TextEdit::singleline(&mut text)
            .hint_text(hint)
            .id_salt(key);
        let r = ui.add_sized([96.0, 20.0], edit).labelled_by(label);
        if r.has_focus() || r.changed() {
            self.editing = Some((key.to_string(), text.clone()));
        } else if matches!(&self.editing, Some((k, _)) if k == key) {
            self.editing = None;
        }
        r.changed().then_some(text)
    }

    /// Shows the selected block, or the model when none is selected.
    pub fn ui(
        &mut self,
        ui: &mut Ui,
        doc: &mut Focus,
        registry: &Registry,
        ifs: &Interfaces,
        inspected: &mut Option<String>,
        compile_error: Option<&str>,
    ) -> Option<Request> {
        let mut request = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            let label = ui.label("block");
            let shown = inspected
                .as_ref()
                .filter(|n| doc.diagram().blocks.contains_key(*n))
                .cloned();
            let r = egui::ComboBox::from_id_salt("inspect")
                .selected_text(shown.clone().unwrap_or_else(|| "(model)".into()))
                .show_ui(ui, |ui| {
                    ui.selectable_value(inspected, None, "(model)");
                    for (n, b) in &doc.diagram().blocks {
                        ui.selectable_value(
                            inspected,
                            Some(n.clone()),
                            format!("{n} ({})", b.kind),
                        );
                    }
                });
            r.response.labelled_by(label.id);
            if let Some(name) = shown.as_deref() {
                let renamed = self.name_ui(ui, name);
                let asked = self.block_ui(ui, doc, registry, ifs, name, compile_error);
                request = asked.or(renamed);
                ui.separator();
            }
            self.model_ui(ui, doc, ifs);
        });
        request
    }

    /// The block's name as an editable field: Enter or "Rename" asks for the rename,
    /// Escape forgets what was typed.
    fn name_ui(&mut self, ui: &mut Ui, name: &str) -> Option<Request> {
        if self.rename.as_ref().is_some_and(|(b, _)| b != name) {
            self.rename = None;
        }
        let mut text = match &self.rename {
            Some((_, t)) => t.clone(),
            None => name.to_string(),
        };
        let mut request = None;
        ui.horizontal(|ui| {
            let label = ui.label("block name").id;
            let id = ui.make_persistent_id("rename-field");
            let out = egui::TextEdit::singleline(&mut text)
                .id(id)
                .desired_width(160.0)
                .show(ui);
            let r = out.response.response.clone().labelled_by(label);
            if std::mem::take(&mut self.focus_rename) {
                r.request_focus();
                let mut state = out.state;
                let all = egui::text::CCursorRange::two(
                    egui::text::CCursor::new(0),
                    egui::text::CCursor::new(text.chars().count()),
                );
                state.cursor.set_char_range(Some(all));
                state.store(ui.ctx(), id);
            }
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            let escape = ui.input(|i| i.key_pressed(egui::Key::Escape));
            let changed = text.trim() != name;
            let button = ui.add_enabled(changed, egui::Button::new("Rename"));
            if changed && (enter || button.clicked()) {
                request = Some(Request::Rename {
                    from: name.to_string(),
                    to: text.trim().to_string(),
                });
                self.rename = None;
            } else if escape && !r.has_focus() {
                self.rename = None;
            } else if r.changed() || (self.rename.is_some() && changed) {
                self.rename = Some((name.to_string(), text.clone()));
            } else {
                self.rename = None;
            }
        });
        request
    }

    fn block_ui(
        &mut self,
        ui: &mut Ui,
        doc: &mut Focus,
        registry: &Registry,
        ifs: &Interfaces,
        name: &str,
        compile_error: Option<&str>,
    ) -> Option<Request> {
        let block = doc.diagram().blocks[name].clone();
        let mut request = None;
        if block.kind == "subsystem" {
            let what = match (&block.inline, &block.file) {
                (Some(d), _) => format!("subsystem — inline model of {} blocks", d.blocks.len()),
                (None, Some(f)) => format!("subsystem — model file {f}"),
                (None, None) => "subsystem — needs a file or an inline model".into(),
            };
            ui.label(what);
            let can_open = block.inline.is_some() || block.file.is_some();
            if ui
                .add_enabled(can_open, egui::Button::new("Open subsystem"))
                .on_hover_text("or double-click it on the canvas")
                .clicked()
            {
                request = Some(Request::Open(name.to_string()));
            }
        } else {
            let kind = registry.get(&block.kind);
            ui.label(format!(
                "{} — {}",
                block.kind,
                kind.map(|k| k.summary)
                    .unwrap_or("not in the block library")
            ));
        }
        let ports = ifs.blocks.get(name).cloned().unwrap_or_default();
        if let Some(e) = &ports.error {
            ui.colored_label(egui::Color32::from_rgb(255, 90, 90), e);
        } else if let Some(e) = compile_error.filter(|e| e.contains(&format!("'{name}'"))) {
            ui.colored_label(egui::Color32::from_rgb(255, 90, 90), e);
        }
        let declared = declared_params(registry, &block.kind, &block.params);
        let mut names: Vec<String> = declared.keys().cloned().collect();
        names.extend(
            block
                .params
                .keys()
                .filter(|k| !declared.contains_key(*k))
                .cloned(),
        );
        ui.strong("Parameters");
        egui::Grid::new("block-params")
            .num_columns(3)
            .show(ui, |ui| {
                for p in &names {
                    let decl = declared.get(p);
                    let label = match decl {
                        Some(d) => ui.label(p).on_hover_text(&d.description).id,
                        None => ui.label(p).id,
                    };
                    let current = block.params.get(p).map(value_text).unwrap_or_default();
                    let hint = decl.map(|d| value_text(&d.default)).unwrap_or_default();
                    let key = format!("{name}.{p}");
                    if let Some(text) = self.field(ui, label, &key, current, &hint) {
                        let v = parse_value(&text);
                        doc.edit_merged(&format!("param {key}"), |d| {
                            edit::set_block_param(d, name, p, v)
                        });
                    }
                    match decl {
                        None => ui.small("not read by this kind"),
                        Some(d) => ui.small(&d.unit).on_hover_text(&d.description),
                    };
                    ui.end_row();
                }
            });
        if !ports.inputs.is_empty() {
            ui.strong("Inputs");
            egui::Grid::new("block-inputs")
                .num_columns(2)
                .show(ui, |ui| {
                    for port in &ports.inputs {
                        let end = format!("{name}.{}", port.name);
                        let q = port.quantity.map(|q| q.name()).unwrap_or("?");
                        let label = ui.label(format!("{} ({q})", port.name)).id;
                        let current = edit::source_of(doc.diagram(), &end);
                        let mut chosen = current.clone();
                        let r = egui::ComboBox::from_id_salt(("source", &end))
                            .selected_text(current.clone().unwrap_or_else(|| "(none)".into()))
                            .show_ui(ui, |ui| {
                                ui.selectable_value(&mut chosen, None, "(none)");
                                for s in sources(doc.diagram(), ifs, port.quantity) {
                                    ui.selectable_value(&mut chosen, Some(s.clone()), s);
                                }
                            });
                        r.response.labelled_by(label);
                        if chosen != current {
                            doc.edit(|d| match &chosen {
                                Some(from) => edit::connect(d, from, &Target::Input(end.clone())),
                                None => edit::detach_input(d, &end),
                            });
                        }
                        ui.end_row();
                    }
                });
        }
        request
    }

    fn model_ui(&mut self, ui: &mut Ui, doc: &mut Focus, ifs: &Interfaces) {
        ui.heading(if doc.is_root() { "Model" } else { "Subsystem" });
        let params = doc.diagram().parameters.clone();
        egui::Grid::new("model-params")
            .num_columns(4)
            .striped(true)
            .show(ui, |ui| {
                for h in ["parameter", "value", "unit", "uncertain (bounds)"] {
                    ui.strong(h);
                }
                ui.end_row();
                for (pname, p) in &params {
                    let label = ui.label(pname).on_hover_text(&p.doc).id;
                    let key = format!("model.{pname}");
                    if let Some(text) = self.field(ui, label, &key, value_text(&p.value), "") {
                        if let Some(v) = parse_value(&text) {
                            doc.edit_merged(&format!("param {key}"), |d| {
                                d.parameters[pname].value = v
                            });
                        }
                    }
                    ui.label(&p.unit);
                    ui.horizontal(|ui| {
                        let mut uncertain = p.bounds.is_some();
                        if ui.checkbox(&mut uncertain, "").changed() {
                            let b = uncertain.then(|| default_bounds(p, doc.diagram()));
                            doc.edit(|d| d.parameters[pname].bounds = b);
                        }
                        if let Some((mut lo, mut hi)) = p.bounds {
                            let (slo, shi) = (lo.abs().max(1e-9) * 0.01, hi.abs().max(1e-9) * 0.01);
                            let a = ui.add(
                                egui::DragValue::new(&mut lo)
                                    .speed(slo)
                                    .custom_formatter(short),
                            );
                            let b = ui.add(
                                egui::DragValue::new(&mut hi)
                                    .speed(shi)
                                    .custom_formatter(short),
                            );
                            if a.changed() || b.changed() {
                                doc.edit_merged(&format!("bounds {pname}"), |d| {
                                    d.parameters[pname].bounds = Some((lo, hi))
                                });
                            }
                        }
                    });
                    ui.end_row();
                }
            });
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.new_param)
                    .hint_text("new parameter")
                    .desired_width(110.0),
            );
            let name = self.new_param.trim().to_string();
            let ok = !name.is_empty() && !doc.diagram().parameters.contains_key(&name);
            if ui.add_enabled(ok, egui::Button::new("add")).clicked() {
                doc.edit(|d| d.parameters.insert(name, Parameter::new(0.0, "", None, "")));
                self.new_param.clear();
            }
        });
        ports_ui(ui, doc, ifs);
        if !doc.is_root() {
            return;
        }
        ui.separator();
        ui.strong("Simulation");
        let mut sim = doc.diagram().simulation.clone();
        egui::Grid::new("sim").num_columns(2).show(ui, |ui| {
            ui.label("solver");
            egui::ComboBox::from_id_salt("solver")
                .selected_text(sim.solver.clone())
                .show_ui(ui, |ui| {
                    for s in ["stiff", "dopri5", "rk4", "bs3", "heun", "euler"] {
                        ui.selectable_value(&mut sim.solver, s.to_string(), s);
                    }
                });
            ui.end_row();
            ui.label("end time [s]");
            ui.add(
                egui::DragValue::new(&mut sim.t_end)
                    .speed(0.01)
                    .range(1e-6..=1e6),
            );
            ui.end_row();
            ui.label("output step [s]");
            ui.add(
                egui::DragValue::new(&mut sim.output_dt)
                    .speed(1e-4)
                    .range(1e-9..=10.0),
            );
            ui.end_row();
            ui.label("rtol");
            ui.add(
                egui::DragValue::new(&mut sim.rtol)
                    .speed(1e-7)
                    .range(1e-12..=1e-1),
            );
            ui.end_row();
        });
        if sim != doc.diagram().simulation {
            doc.edit_merged("simulation", |d| d.simulation = sim);
        }
    }
}

/// A number in at most 4 significant digits, e-notation when large or small.
fn short(v: f64, _: std::ops::RangeInclusive<usize>) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        format!("{}", (v * 1e4).round() / 1e4)
    }
}

/// Outputs that can feed an input of quantity `q`: inports and block outputs.
fn sources(
    d: &servoscope_engine::Diagram,
    ifs: &Interfaces,
    q: Option<servoscope_engine::Quantity>,
) -> Vec<String> {
    let fits = |x: Option<servoscope_engine::Quantity>| q.is_none() || x.is_none() || x == q;
    let mut out: Vec<String> = d
        .inports
        .iter()
        .filter(|i| fits(Some(i.quantity)))
        .map(|i| i.name.clone())
        .collect();
    for (b, ports) in &ifs.blocks {
        for o in ports.outputs.iter().filter(|o| fits(o.quantity)) {
            out.push(format!("{b}.{}", o.name));
        }
    }
    out
}

/// The diagram's inports (quantity, value without data) and outports (what they read).
fn ports_ui(ui: &mut Ui, doc: &mut Focus, ifs: &Interfaces) {
    let d = doc.diagram().clone();
    if d.inports.is_empty() && d.outports.is_empty() {
        return;
    }
    ui.separator();
    ui.strong("Ports");
    egui::Grid::new("ports").num_columns(3).show(ui, |ui| {
        for (k, ip) in d.inports.iter().enumerate() {
            let label = ui.label(format!("inport {}", ip.name)).id;
            let mut q = ip.quantity;
            egui::ComboBox::from_id_salt(("inport-quantity", k))
                .selected_text(q.name())
                .show_ui(ui, |ui| {
                    for x in servoscope_engine::Quantity::ALL {
                        ui.selectable_value(&mut q, x, x.name());
                    }
                })
                .response
                .labelled_by(label);
            let mut v = ip.default;
            let r = ui
                .add(
                    egui::DragValue::new(&mut v)
                        .speed(0.01)
                        .suffix(format!(" {}", q.si_unit())),
                )
                .on_hover_text("its value when no data drives it");
            if q != ip.quantity || r.changed() {
                doc.edit_merged(&format!("inport {k}"), |d| {
                    d.inports[k].quantity = q;
                    d.inports[k].default = v;
                });
            }
            ui.end_row();
        }
        for (k, op) in d.outports.iter().enumerate() {
            let label = ui.label(format!("outport {}", op.name)).id;
            let mut from = op.from.clone();
            let shown = if from.is_empty() {
                "(none)"
            } else {
                from.as_str()
            }
            .to_string();
            egui::ComboBox::from_id_salt(("outport-source", k))
                .selected_text(shown)
                .show_ui(ui, |ui| {
                    for s in sources(&d, ifs, None) {
                        ui.selectable_value(&mut from, s.clone(), s);
                    }
                })
                .response
                .labelled_by(label);
            if from != op.from {
                doc.edit(|d| d.outports[k].from = from);
            }
            ui.end_row();
        }
    });
}

/// The parameters a kind declares (unit, default, meaning), read with the block's own
/// values where they build (so a `quantity` parameter sets the units of the others),
/// else with the defaults.
fn declared_params(
    registry: &Registry,
    kind: &str,
    values: &IndexMap<String, ParamValue>,
) -> IndexMap<String, ParamUse> {
    let uses = match registry.describe(kind, values) {
        Some(Ok((_, uses))) => uses,
        _ => match registry.describe(kind, &IndexMap::new()) {
            Some(Ok((_, uses))) => uses,
            _ => Vec::new(),
        },
    };
    uses.into_iter().map(|u| (u.name.clone(), u)).collect()
}

/// ±20 % around the current value (in its unit).
fn default_bounds(p: &Parameter, d: &servoscope_engine::Diagram) -> (f64, f64) {
    let v = match &p.value {
        ParamValue::Number(x) => *x,
        ParamValue::Text(t) => {
            servoscope_engine::expr::eval(t, &crate::ports::model_scope(d)).unwrap_or(1.0)
        }
        _ => 1.0,
    };
    let (a, b) = (0.8 * v, 1.2 * v);
    (a.min(b), a.max(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_text_becomes_numbers_lists_or_expressions() {
        assert_eq!(parse_value(" 2.5 "), Some(ParamValue::Number(2.5)));
        assert_eq!(
            parse_value("[1, 2]"),
            Some(ParamValue::List(vec![1.0, 2.0]))
        );
        assert_eq!(parse_value("2*pi"), Some(ParamValue::Text("2*pi".into())));
        assert_eq!(parse_value(""), None);
        assert_eq!(value_text(&ParamValue::Number(0.5)), "0.5");
    }
}
