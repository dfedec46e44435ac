//! The diagram as an egui-snarl graph: blocks (and root ports) are nodes with typed
//! pins, wires are snarl wires. The graph is rebuilt from the diagram when it changes;
//! what the user does on it comes back as [`Action`]s for the document to apply.
//! Each shown diagram (a tab's model or one of its inline subsystems) has its own
//! pan, zoom and selection.

use crate::edit::Target;
use crate::palette::{grouped, PaletteDrag};
use crate::ports::{Interfaces, PortView};
use egui::emath::TSTransform;
use egui::{Color32, Id, PointerButton, Pos2, Rect, Stroke, Ui};
use egui_snarl::ui::{PinInfo, SnarlStyle, SnarlViewer, SnarlWidget};
use egui_snarl::{InPin, InPinId, NodeId, OutPin, OutPinId, Snarl};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::{Quantity, Registry};
use std::collections::HashMap;

/// The snarl widget id (selection lives in egui memory under it).
pub const CANVAS_ID: &str = "servoscope-canvas";

/// What a node stands for.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum NodeRef {
    Block(String),
    Inport(String),
    Outport(String),
}

impl NodeRef {
    /// Key in `diagram.layout` (root ports get a prefix).
    pub fn layout_key(&self) -> String {
        match self {
            NodeRef::Block(n) => n.clone(),
            NodeRef::Inport(n) => format!("in:{n}"),
            NodeRef::Outport(n) => format!("out:{n}"),
        }
    }
}

/// One node of the graph.
#[derive(Clone, Debug)]
pub struct NodeView {
    pub node: NodeRef,
    /// The kind as the header shows it (for a subsystem: where its model is).
    pub kind: String,
    pub inputs: Vec<PortView>,
    pub outputs: Vec<PortView>,
    /// A subsystem with a model to open.
    pub opens: bool,
}

impl NodeView {
    fn output_end(&self, i: usize) -> String {
        match &self.node {
            NodeRef::Block(b) => format!("{b}.{}", self.outputs[i].name),
            NodeRef::Inport(n) | NodeRef::Outport(n) => n.clone(),
        }
    }
    fn input_end(&self, i: usize) -> Target {
        match &self.node {
            NodeRef::Outport(n) => Target::Outport(n.clone()),
            NodeRef::Block(b) | NodeRef::Inport(b) => {
                Target::Input(format!("{b}.{}", self.inputs[i].name))
            }
        }
    }
}

/// A user action on the canvas.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Connect {
        from: String,
        to: Target,
    },
    Disconnect {
        from: String,
        to: Target,
    },
    Add {
        kind: String,
        pos: (f32, f32),
    },
    Delete(Vec<String>),
    Copy(Vec<String>),
    /// Open a subsystem block (double-click, "Open").
    Open(String),
    /// Start renaming a block ("Rename…").
    Rename(String),
    /// A refused edit, with the reason.
    Refused(String),
}

/// What a graph shows: a tab's diagram (`view`: the inline subsystem path) at a revision.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Key {
    pub tab: u64,
    pub view: Vec<String>,
    pub revision: u64,
}

impl Key {
    /// The snarl widget id of this diagram (its pan, zoom and selection).
    pub fn widget_id(&self) -> Id {
        Id::new(CANVAS_ID).with(self.tab).with(&self.view)
    }

    /// The layer its nodes are drawn in (zoomed and panned).
    pub fn layer(&self) -> egui::LayerId {
        egui::LayerId::new(egui::Order::Background, self.widget_id())
    }
}

/// Colour of a quantity's pins and wires.
pub fn quantity_colour(q: Option<Quantity>) -> Color32 {
    match q {
        None => Color32::GRAY,
        Some(q) => match q {
            Quantity::Signal => Color32::from_rgb(200, 200, 200),
            Quantity::Pressure => Color32::from_rgb(230, 70, 70),
            Quantity::Flow => Color32::from_rgb(70, 140, 240),
            Quantity::Position => Color32::from_rgb(90, 200, 90),
            Quantity::Velocity => Color32::from_rgb(40, 170, 150),
            Quantity::Acceleration => Color32::from_rgb(20, 130, 110),
            Quantity::Force => Color32::from_rgb(240, 160, 40),
            Quantity::Mass => Color32::from_rgb(160, 110, 60),
            Quantity::Angle => Color32::from_rgb(170, 220, 60),
            Quantity::AngularSpeed => Color32::from_rgb(120, 200, 200),
            Quantity::Torque => Color32::from_rgb(240, 120, 20),
            Quantity::Voltage => Color32::from_rgb(240, 230, 60),
            Quantity::Current => Color32::from_rgb(200, 100, 230),
            Quantity::Volume => Color32::from_rgb(100, 100, 230),
            Quantity::Time => Color32::from_rgb(150, 150, 250),
            Quantity::Frequency => Color32::from_rgb(250, 150, 200),
        },
    }
}

fn describe(p: &PortView) -> String {
    match p.quantity {
        Some(q) => format!("{}: {} [{}]", p.name, q.name(), q.si_unit()),
        None => format!("{}: quantity unknown", p.name),
    }
}

fn pin_info(p: &PortView) -> PinInfo {
    let info = match p.quantity {
        Some(_) => PinInfo::circle(),
        None => PinInfo::square(),
    };
    info.with_fill(quantity_colour(p.quantity))
}

/// Refuses a wire between different quantities (an outport takes any quantity).
pub fn check_connection(
    from: &str,
    qa: Option<Quantity>,
    to: &Target,
    qb: Option<Quantity>,
) -> Result<(), String> {
    match (to, qa, qb) {
        (Target::Input(to), Some(qa), Some(qb)) if qa != qb => Err(format!(
            "cannot connect {from} ({}) to {to} ({}): the quantities differ",
            qa.name(),
            qb.name()
        )),
        _ => Ok(()),
    }
}

/// The canvas: the snarl graph built from the diagram.
pub struct Canvas {
    snarl: Snarl<NodeView>,
    ids: HashMap<NodeRef, NodeId>,
    built: Option<Key>,
    positions: HashMap<NodeId, Pos2>,
    to_global: TSTransform,
}

impl Default for Canvas {
    fn default() -> Self {
        Canvas {
            snarl: Snarl::new(),
            ids: HashMap::new(),
            built: None,
            positions: HashMap::new(),
            to_global: TSTransform::IDENTITY,
        }
    }
}

/// What one frame of the canvas produced.
#[derive(Default)]
pub struct Output {
    pub actions: Vec<Action>,
    /// Nodes the user moved: layout key and new position.
    pub moved: Vec<(String, (f32, f32))>,
    /// Selected blocks.
    pub selected: Vec<String>,
}

impl Canvas {
    /// Rebuilds the graph if what it shows (`key`) changed; true if it did.
    pub fn sync(&mut self, key: &Key, d: &Diagram, ifs: &Interfaces) -> bool {
        if self.built.as_ref() == Some(key) {
            return false;
        }
        self.built = Some(key.clone());
        self.snarl = Snarl::new();
        self.ids.clear();
        self.positions.clear();
        let (min_x, max_x) = d
            .layout
            .iter()
            .filter(|(k, _)| d.blocks.contains_key(*k))
            .fold((0.0f32, 0.0f32), |(lo, hi), (_, p)| {
                (lo.min(p.0), hi.max(p.0))
            });
        let add = |canvas: &mut Canvas, view: NodeView, default: (f32, f32)| {
            let (x, y) = d
                .layout
                .get(&view.node.layout_key())
                .copied()
                .unwrap_or(default);
            let node = view.node.clone();
            let id = canvas.snarl.insert_node(Pos2::new(x, y), view);
            canvas.positions.insert(id, Pos2::new(x, y));
            canvas.ids.insert(node, id);
        };
        for (k, ip) in d.inports.iter().enumerate() {
            let view = NodeView {
                node: NodeRef::Inport(ip.name.clone()),
                kind: "inport".into(),
                inputs: Vec::new(),
                outputs: vec![PortView {
                    name: ip.name.clone(),
                    quantity: Some(ip.quantity),
                }],
                opens: false,
            };
            add(self, view, (min_x - 150.0, 40.0 + 80.0 * k as f32));
        }
        for (i, (name, b)) in d.blocks.iter().enumerate() {
            let ports = ifs.blocks.get(name).cloned().unwrap_or_default();
            let kind = match (b.kind.as_str(), &b.inline, &b.file) {
                ("subsystem", Some(_), _) => "subsystem (inline)".to_string(),
                ("subsystem", None, Some(f)) => format!("subsystem ({f})"),
                _ => b.kind.clone(),
            };
            let view = NodeView {
                node: NodeRef::Block(name.clone()),
                kind,
                inputs: ports.inputs,
                outputs: ports.outputs,
                opens: b.kind == "subsystem" && (b.inline.is_some() || b.file.is_some()),
            };
            add(self, view, (160.0 * (i % 6) as f32, 140.0 * (i / 6) as f32));
        }
        for (k, op) in d.outports.iter().enumerate() {
            let quantity = ifs.source_quantity(d, &op.from);
            let view = NodeView {
                node: NodeRef::Outport(op.name.clone()),
                kind: "outport".into(),
                inputs: vec![PortView {
                    name: op.name.clone(),
                    quantity,
                }],
                outputs: Vec::new(),
                opens: false,
            };
            add(self, view, (max_x + 180.0, 40.0 + 70.0 * k as f32));
        }
        let out_pin = |c: &Canvas, from: &str| -> Option<OutPinId> {
            let (node, idx) = match Diagram::split_port(from) {
                (b, Some(p)) => {
                    let id = *c.ids.get(&NodeRef::Block(b.into()))?;
                    let i = c.snarl[id].outputs.iter().position(|o| o.name == p)?;
                    (id, i)
                }
                (n, None) => (*c.ids.get(&NodeRef::Inport(n.into()))?, 0),
            };
            Some(OutPinId { node, output: idx })
        };
        let in_pin = |c: &Canvas, to: &str| -> Option<InPinId> {
            let (b, p) = Diagram::split_port(to);
            let id = *c.ids.get(&NodeRef::Block(b.into()))?;
            let i = c.snarl[id]
                .inputs
                .iter()
                .position(|o| Some(o.name.as_str()) == p)?;
            Some(InPinId { node: id, input: i })
        };
        for w in &d.wires {
            for t in &w.to {
                if let (Some(o), Some(i)) = (out_pin(self, &w.from), in_pin(self, t)) {
                    self.snarl.connect(o, i);
                }
            }
        }
        for op in &d.outports {
            let target = self.ids.get(&NodeRef::Outport(op.name.clone())).copied();
            if let (Some(o), Some(node)) = (out_pin(self, &op.from), target) {
                self.snarl.connect(o, InPinId { node, input: 0 });
            }
        }
        true
    }

    /// Records that the graph already shows `key` (after a drag on it).
    pub fn mark_synced(&mut self, key: Key) {
        self.built = Some(key);
    }

    /// Forces a rebuild on the next [`Canvas::sync`].
    pub fn invalidate(&mut self) {
        self.built = None;
    }

    /// Shows the graph; `highlight` is the block a compile error names.
    pub fn ui(&mut self, ui: &mut Ui, registry: &Registry, highlight: Option<&str>) -> Output {
        let double_click = ui.input(|i| i.pointer.button_double_clicked(PointerButton::Primary))
            && ui.rect_contains_pointer(ui.max_rect());
        let mut viewer = Viewer {
            registry,
            highlight,
            actions: Vec::new(),
            to_global: self.to_global,
            double_click,
            open: None,
        };
        let id = self
            .built
            .as_ref()
            .map(Key::widget_id)
            .unwrap_or(Id::new(CANVAS_ID));
        let style = SnarlStyle {
            collapsible: Some(false),
            pin_placement: Some(egui_snarl::ui::PinPlacement::Edge),
            ..SnarlStyle::new()
        };
        let widget = SnarlWidget::new().id(id).style(style);
        ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Extend);
        // Labels on nodes must not take the drag (text selection): it moves the block.
        ui.style_mut().interaction.selectable_labels = false;
        let response = widget.show(&mut self.snarl, &mut viewer, ui);
        self.to_global = viewer.to_global;
        let mut out = Output {
            actions: viewer.actions,
            ..Default::default()
        };
        out.actions.extend(viewer.open.map(Action::Open));
        if let Some(drag) = response.dnd_release_payload::<PaletteDrag>() {
            if let Some(p) = ui.ctx().pointer_interact_pos() {
                let g = self.to_global.inverse() * p;
                out.actions.push(Action::Add {
                    kind: drag.0.to_string(),
                    pos: (g.x, g.y),
                });
            }
        }
        for (id, pos, view) in self.snarl.nodes_pos_ids() {
            if self.positions.get(&id) != Some(&pos) {
                out.moved.push((view.node.layout_key(), (pos.x, pos.y)));
            }
        }
        self.positions = self
            .snarl
            .nodes_pos_ids()
            .map(|(id, p, _)| (id, p))
            .collect();
        out.selected = egui_snarl::ui::get_selected_nodes(id, ui.ctx())
            .into_iter()
            .filter_map(|id| match &self.snarl.get_node(id)?.node {
                NodeRef::Block(n) => Some(n.clone()),
                _ => None,
            })
            .collect();
        out
    }
}

struct Viewer<'a> {
    registry: &'a Registry,
    highlight: Option<&'a str>,
    actions: Vec<Action>,
    to_global: TSTransform,
    /// The primary button was double-clicked this frame.
    double_click: bool,
    /// The subsystem under that double-click (the topmost node wins).
    open: Option<String>,
}

impl Viewer<'_> {
    fn ends(&self, from: &OutPin, to: &InPin, snarl: &Snarl<NodeView>) -> (String, Target) {
        let a = &snarl[from.id.node];
        let b = &snarl[to.id.node];
        (a.output_end(from.id.output), b.input_end(to.id.input))
    }
}

impl SnarlViewer<NodeView> for Viewer<'_> {
    fn title(&mut self, node: &NodeView) -> String {
        match &node.node {
            NodeRef::Block(n) => n.clone(),
            NodeRef::Inport(n) => format!("▶ {n}"),
            NodeRef::Outport(n) => format!("{n} ▶"),
        }
    }

    fn show_header(
        &mut self,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        ui: &mut Ui,
        snarl: &mut Snarl<NodeView>,
    ) {
        let v = &snarl[node];
        let title = self.title(v);
        ui.vertical(|ui| {
            ui.strong(title);
            if let NodeRef::Block(_) = v.node {
                ui.small(&v.kind);
            }
        });
    }

    fn node_frame(
        &mut self,
        default: egui::Frame,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        snarl: &Snarl<NodeView>,
    ) -> egui::Frame {
        match (&snarl[node].node, self.highlight) {
            (NodeRef::Block(n), Some(h)) if n == h => {
                default.stroke(Stroke::new(2.5, Color32::from_rgb(255, 60, 60)))
            }
            _ => default,
        }
    }

    fn inputs(&mut self, node: &NodeView) -> usize {
        node.inputs.len()
    }

    fn outputs(&mut self, node: &NodeView) -> usize {
        node.outputs.len()
    }

    fn show_input(
        &mut self,
        pin: &InPin,
        ui: &mut Ui,
        snarl: &mut Snarl<NodeView>,
    ) -> impl egui_snarl::ui::SnarlPin + 'static {
        let v = &snarl[pin.id.node];
        let p = &v.inputs[pin.id.input];
        if !matches!(v.node, NodeRef::Outport(_)) {
            ui.label(&p.name).on_hover_ui(|ui| {
                ui.label(describe(p));
            });
        }
        pin_info(p)
    }

    fn show_output(
        &mut self,
        pin: &OutPin,
        ui: &mut Ui,
        snarl: &mut Snarl<NodeView>,
    ) -> impl egui_snarl::ui::SnarlPin + 'static {
        let v = &snarl[pin.id.node];
        let p = &v.outputs[pin.id.output];
        if !matches!(v.node, NodeRef::Inport(_)) {
            ui.label(&p.name).on_hover_ui(|ui| {
                ui.label(describe(p));
            });
        }
        pin_info(p)
    }

    fn connect(&mut self, from: &OutPin, to: &InPin, snarl: &mut Snarl<NodeView>) {
        let qa = snarl[from.id.node].outputs[from.id.output].quantity;
        let qb = snarl[to.id.node].inputs[to.id.input].quantity;
        let (a, b) = self.ends(from, to, snarl);
        match check_connection(&a, qa, &b, qb) {
            Ok(()) => self.actions.push(Action::Connect { from: a, to: b }),
            Err(why) => self.actions.push(Action::Refused(why)),
        }
    }

    fn disconnect(&mut self, from: &OutPin, to: &InPin, snarl: &mut Snarl<NodeView>) {
        let (from, to) = self.ends(from, to, snarl);
        self.actions.push(Action::Disconnect { from, to });
    }

    fn drop_inputs(&mut self, pin: &InPin, snarl: &mut Snarl<NodeView>) {
        for r in &pin.remotes {
            let from = snarl.out_pin(*r);
            self.disconnect(&from, pin, snarl);
        }
    }

    fn drop_outputs(&mut self, pin: &OutPin, snarl: &mut Snarl<NodeView>) {
        for r in &pin.remotes {
            let to = snarl.in_pin(*r);
            self.disconnect(pin, &to, snarl);
        }
    }

    fn has_graph_menu(&mut self, _pos: Pos2, _snarl: &mut Snarl<NodeView>) -> bool {
        true
    }

    fn show_graph_menu(&mut self, pos: Pos2, ui: &mut Ui, _snarl: &mut Snarl<NodeView>) {
        ui.label("Add block");
        for (category, kinds) in grouped(self.registry, "") {
            ui.menu_button(category, |ui| {
                for k in kinds {
                    if ui.button(k.name).on_hover_text(k.summary).clicked() {
                        self.actions.push(Action::Add {
                            kind: k.name.into(),
                            pos: (pos.x, pos.y),
                        });
                        ui.close();
                    }
                }
            });
        }
    }

    fn has_node_menu(&mut self, node: &NodeView) -> bool {
        matches!(node.node, NodeRef::Block(_))
    }

    fn show_node_menu(
        &mut self,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        ui: &mut Ui,
        snarl: &mut Snarl<NodeView>,
    ) {
        let NodeRef::Block(name) = snarl[node].node.clone() else {
            return;
        };
        if snarl[node].opens && ui.button("Open").clicked() {
            self.actions.push(Action::Open(name.clone()));
            ui.close();
        }
        if ui.button("Rename…").on_hover_text("F2").clicked() {
            self.actions.push(Action::Rename(name.clone()));
            ui.close();
        }
        if ui.button("Copy").clicked() {
            self.actions.push(Action::Copy(vec![name.clone()]));
            ui.close();
        }
        if ui.button("Delete").clicked() {
            self.actions.push(Action::Delete(vec![name]));
            ui.close();
        }
    }

    fn current_transform(&mut self, to_global: &mut TSTransform, _snarl: &mut Snarl<NodeView>) {
        self.to_global = *to_global;
    }

    fn final_node_rect(
        &mut self,
        node: NodeId,
        rect: Rect,
        ui: &mut Ui,
        snarl: &mut Snarl<NodeView>,
    ) {
        if !self.double_click {
            return;
        }
        // The node's layer is zoomed and panned: compare in screen coordinates.
        let to_global = ui.ctx().layer_transform_to_global(ui.layer_id());
        let screen = to_global.unwrap_or_default() * rect;
        if ui
            .ctx()
            .pointer_interact_pos()
            .is_some_and(|p| screen.contains(p))
        {
            let v = &snarl[node];
            self.open = match (&v.node, v.opens) {
                (NodeRef::Block(n), true) => Some(n.clone()),
                _ => None,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::{add_block, connect};

    #[test]
    fn mismatched_quantities_are_refused() {
        let to = Target::Input("mass1.f".into());
        let e = check_connection(
            "src.p",
            Some(Quantity::Pressure),
            &to,
            Some(Quantity::Force),
        );
        assert!(e.unwrap_err().contains("pressure"));
        assert!(check_connection("a.f", Some(Quantity::Force), &to, Some(Quantity::Force)).is_ok());
        let out = Target::Outport("y".into());
        assert!(check_connection("src.p", Some(Quantity::Pressure), &out, None).is_ok());
    }

    #[test]
    fn graph_mirrors_blocks_ports_and_wires() {
        let reg = servoscope_blocks::registry();
        let mut d = Diagram::default();
        add_block(&mut d, "pressure_source", (10.0, 20.0));
        add_block(&mut d, "tank", (0.0, 0.0));
        connect(&mut d, "pressure_source1.p", &Target::Outport("p".into()));
        let ifs = Interfaces::of(&reg, &d, None);
        let mut c = Canvas::default();
        c.sync(&Key::default(), &d, &ifs);
        assert_eq!(c.snarl.nodes().count(), 3, "two blocks and one outport");
        assert_eq!(c.snarl.wires().count(), 1);
        let id = c.ids[&NodeRef::Block("pressure_source1".into())];
        assert_eq!(
            c.snarl.get_node_info(id).unwrap().pos,
            Pos2::new(10.0, 20.0)
        );
    }
}
