//! The diagram as an egui-snarl graph: blocks (and root ports) are nodes with typed
//! pins, wires are snarl wires, drawn on routes around the blocks ([`crate::wires`]).
//! The graph follows the diagram when it changes; what the
//! user does on it comes back as [`Action`]s for the document to apply.
//! Each shown diagram (a tab's model or one of its inline subsystems) has its own graph
//! with its own pan, zoom and selection. A block keeps its node id for as long as it
//! exists, so the selection (kept by egui-snarl as node ids) always means the blocks
//! the user chose.

use crate::edit::Target;
use crate::palette::{grouped, ports, PaletteDrag};
use crate::ports::{Interfaces, PortView};
use crate::symbols::symbol;
use crate::wires::{PinEnd, Placement, Recorder, RoutedPin, Wire, Wires};
use egui::emath::TSTransform;
use egui::layers::ShapeIdx;
use egui::{Color32, Id, Modifiers, Painter, PointerButton, Pos2, Rect, Sense, Shape, Stroke, Ui};
use egui_snarl::ui::{BackgroundPattern, PinInfo, SnarlStyle, SnarlViewer, SnarlWidget, WireStyle};
use egui_snarl::{InPin, InPinId, NodeId, OutPin, OutPinId, Snarl};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::{Quantity, Registry};
use std::collections::{HashMap, HashSet};

/// The snarl widget id (selection lives in egui memory under it).
pub const CANVAS_ID: &str = "servoscope-canvas";

/// Size of a block's symbol between its pins.
const SYMBOL_SIZE: egui::Vec2 = egui::vec2(64.0, 36.0);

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
    /// Record an output (`block.port`) as an outport.
    Probe(String),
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

/// What the canvas marks on its blocks.
#[derive(Clone, Copy, Debug, Default)]
pub struct Marks<'a> {
    /// Blocks a compile error names (outlined red).
    pub error: &'a [String],
    /// Blocks an applied effect changed (outlined green).
    pub changed: &'a [String],
}

/// One diagram's graph.
struct Graph {
    snarl: Snarl<NodeView>,
    ids: HashMap<NodeRef, NodeId>,
    /// The document revision the graph shows.
    revision: Option<u64>,
    positions: HashMap<NodeId, Pos2>,
    to_global: TSTransform,
    /// Where the last frame put the blocks and pins.
    placement: Placement,
    wires: Wires,
    wire_menu: Option<WireMenu>,
}

/// The menu of a right-clicked wire: where it opened (screen) and which wire.
struct WireMenu {
    at: Pos2,
    from: OutPinId,
    to: InPinId,
    /// Opened this frame (the click that opened it is not a click elsewhere).
    fresh: bool,
}

impl Graph {
    /// Routes and paints the wires into `slot` (behind the nodes); a right-click on the
    /// wire under `pointer` opens its menu.
    fn draw_wires(
        &mut self,
        slot: Option<(Painter, ShapeIdx)>,
        pointer: Option<Pos2>,
        ctx: &egui::Context,
    ) {
        let connections: Vec<(OutPinId, InPinId)> = self.snarl.wires().collect();
        self.wires.update(&self.placement, &connections);
        let hovered = pointer
            .and_then(|p| self.wires.under(p, self.to_global, &self.placement))
            .map(|w| (w.from, w.to));
        if let Some((painter, idx)) = slot {
            painter.set(idx, self.wires.shapes(hovered));
        }
        if let (Some((from, to)), Some(at)) = (hovered, pointer) {
            if ctx.input(|i| i.pointer.secondary_clicked()) {
                let fresh = true;
                self.wire_menu = Some(WireMenu {
                    at,
                    from,
                    to,
                    fresh,
                });
            }
        }
    }

    /// Shows the open wire menu: probe the wire's signal, or delete the wire.
    fn show_wire_menu(&mut self, ctx: &egui::Context, id: Id) -> Option<Action> {
        let menu = self.wire_menu.as_mut()?;
        let (Some(a), Some(b)) = (
            self.snarl.get_node(menu.from.node),
            self.snarl.get_node(menu.to.node),
        ) else {
            self.wire_menu = None;
            return None;
        };
        let from = a.output_end(menu.from.output);
        let to = b.input_end(menu.to.input);
        let probes = !matches!(a.node, NodeRef::Inport(_));
        let mut action = None;
        let area = egui::Area::new(id.with("wire menu"))
            .order(egui::Order::Foreground)
            .fixed_pos(menu.at)
            .show(ctx, |ui| {
                egui::Frame::menu(ui.style()).show(ui, |ui| {
                    if probe_button(ui, &from, probes) {
                        action = Some(Action::Probe(from.clone()));
                    }
                    if ui.button("Delete wire").clicked() {
                        action = Some(Action::Disconnect { from, to });
                    }
                });
            });
        let escape = ctx.input(|i| i.key_pressed(egui::Key::Escape));
        let elsewhere = !menu.fresh && area.response.clicked_elsewhere();
        menu.fresh = false;
        if action.is_some() || escape || elsewhere {
            self.wire_menu = None;
        }
        action
    }
}

impl Default for Graph {
    fn default() -> Self {
        Graph {
            snarl: Snarl::new(),
            ids: HashMap::new(),
            revision: None,
            positions: HashMap::new(),
            to_global: TSTransform::IDENTITY,
            placement: Placement::default(),
            wires: Wires::default(),
            wire_menu: None,
        }
    }
}

/// The canvas: a graph per shown diagram, built from it.
#[derive(Default)]
pub struct Canvas {
    graphs: HashMap<(u64, Vec<String>), Graph>,
    /// What [`Canvas::ui`] shows.
    shown: Option<Key>,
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

/// The nodes of diagram `d` and where they go (the layout, else a default place).
fn node_views(d: &Diagram, ifs: &Interfaces) -> Vec<(NodeView, Pos2)> {
    let (min_x, max_x) = d
        .layout
        .iter()
        .filter(|(k, _)| d.blocks.contains_key(*k))
        .fold((0.0f32, 0.0f32), |(lo, hi), (_, p)| {
            (lo.min(p.0), hi.max(p.0))
        });
    let mut out = Vec::new();
    let mut add = |view: NodeView, default: (f32, f32)| {
        let (x, y) = d
            .layout
            .get(&view.node.layout_key())
            .copied()
            .unwrap_or(default);
        out.push((view, Pos2::new(x, y)));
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
        add(view, (min_x - 150.0, 40.0 + 80.0 * k as f32));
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
        add(view, (160.0 * (i % 6) as f32, 140.0 * (i / 6) as f32));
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
        add(view, (max_x + 180.0, 40.0 + 70.0 * k as f32));
    }
    out
}

impl Graph {
    /// Makes the graph show `d`: nodes of blocks that are gone are removed, new ones
    /// added, the others keep their id and get the new ports and position; then the
    /// wires are drawn again.
    fn follow(&mut self, d: &Diagram, ifs: &Interfaces) {
        let views = node_views(d, ifs);
        let wanted: HashSet<&NodeRef> = views.iter().map(|(v, _)| &v.node).collect();
        let gone: Vec<NodeRef> = self
            .ids
            .keys()
            .filter(|r| !wanted.contains(r))
            .cloned()
            .collect();
        for r in gone {
            if let Some(id) = self.ids.remove(&r) {
                self.snarl.remove_node(id);
            }
        }
        let wires: Vec<_> = self.snarl.wires().collect();
        for (o, i) in wires {
            self.snarl.disconnect(o, i);
        }
        for (view, pos) in views {
            match self.ids.get(&view.node) {
                Some(&id) => {
                    let node = self.snarl.get_node_info_mut(id).expect("ids name nodes");
                    node.value = view;
                    node.pos = pos;
                }
                None => {
                    let r = view.node.clone();
                    let id = self.snarl.insert_node(pos, view);
                    self.ids.insert(r, id);
                }
            }
        }
        self.positions = self
            .snarl
            .nodes_pos_ids()
            .map(|(id, p, _)| (id, p))
            .collect();
        self.connect_wires(d);
    }

    fn connect_wires(&mut self, d: &Diagram) {
        let out_pin = |g: &Graph, from: &str| -> Option<OutPinId> {
            let (node, idx) = match Diagram::split_port(from) {
                (b, Some(p)) => {
                    let id = *g.ids.get(&NodeRef::Block(b.into()))?;
                    let i = g.snarl[id].outputs.iter().position(|o| o.name == p)?;
                    (id, i)
                }
                (n, None) => (*g.ids.get(&NodeRef::Inport(n.into()))?, 0),
            };
            Some(OutPinId { node, output: idx })
        };
        let in_pin = |g: &Graph, to: &str| -> Option<InPinId> {
            let (b, p) = Diagram::split_port(to);
            let id = *g.ids.get(&NodeRef::Block(b.into()))?;
            let i = g.snarl[id]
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
    }
}

impl Canvas {
    /// Shows `key` from now on, and brings its graph up to the diagram if the revision
    /// moved; true if it did.
    pub fn sync(&mut self, key: &Key, d: &Diagram, ifs: &Interfaces) -> bool {
        self.shown = Some(key.clone());
        let graph = self.graphs.entry((key.tab, key.view.clone())).or_default();
        if graph.revision == Some(key.revision) {
            return false;
        }
        graph.revision = Some(key.revision);
        graph.follow(d, ifs);
        true
    }

    /// True if the graph of this view shows `revision`.
    pub fn is_synced(&self, tab: u64, view: &[String], revision: u64) -> bool {
        let g = self.graphs.get(&(tab, view.to_vec()));
        g.is_some_and(|g| g.revision == Some(revision))
    }

    /// Records that the graph of this view already shows `revision` (after a drag on it).
    pub fn mark_synced(&mut self, tab: u64, view: &[String], revision: u64) {
        if let Some(g) = self.graphs.get_mut(&(tab, view.to_vec())) {
            g.revision = Some(revision);
        }
    }

    /// Forces every graph to follow its diagram again on the next [`Canvas::sync`].
    pub fn invalidate(&mut self) {
        for g in self.graphs.values_mut() {
            g.revision = None;
        }
    }

    /// The wires of the shown graph on their routes, and its blocks (canvas coordinates).
    pub fn routes(&self) -> (&[Wire], Vec<Rect>) {
        let shown = self.shown.as_ref();
        match shown.and_then(|k| self.graphs.get(&(k.tab, k.view.clone()))) {
            Some(g) => (g.wires.routes(), g.placement.blocks().collect()),
            None => (&[], Vec::new()),
        }
    }

    /// Drops the graphs of a closed tab.
    pub fn forget(&mut self, tab: u64) {
        self.graphs.retain(|(t, _), _| *t != tab);
    }

    /// Shows the graph of the last [`Canvas::sync`].
    pub fn ui(&mut self, ui: &mut Ui, registry: &Registry, marks: &Marks) -> Output {
        let Some(key) = self.shown.clone() else {
            return Output::default();
        };
        let graph = self.graphs.entry((key.tab, key.view.clone())).or_default();
        let double_click = ui.input(|i| i.pointer.button_double_clicked(PointerButton::Primary))
            && ui.rect_contains_pointer(ui.max_rect());
        // The pointer on the canvas, under no menu, popup or window.
        let free = |p: &Pos2| {
            ui.max_rect().contains(*p)
                && (ui.ctx().layer_id_at(*p)).is_none_or(|l| l.order == egui::Order::Background)
        };
        let pointer = ui.ctx().pointer_hover_pos().filter(free);
        let recorder = Recorder::default();
        let press = ui.input(|i| i.pointer.primary_down().then(|| i.pointer.press_origin()));
        let press = press.flatten().map(|p| graph.to_global.inverse() * p);
        let mut viewer = Viewer {
            registry,
            marks: *marks,
            actions: Vec::new(),
            to_global: graph.to_global,
            double_click,
            open: None,
            recorder: recorder.clone(),
            press,
            wire_slot: None,
            wire_hovered: pointer
                .and_then(|p| graph.wires.under(p, graph.to_global, &graph.placement))
                .is_some(),
        };
        let id = key.widget_id();
        let style = SnarlStyle {
            collapsible: Some(false),
            pin_placement: Some(egui_snarl::ui::PinPlacement::Edge),
            wire_style: Some(WireStyle::AxisAligned { corner_radius: 0.0 }),
            ..SnarlStyle::new()
        };
        let widget = SnarlWidget::new().id(id).style(style);
        ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Extend);
        // Labels on nodes must not take the drag (text selection): it moves the block.
        ui.style_mut().interaction.selectable_labels = false;
        let held = click_selects(ui.ctx(), ui.max_rect());
        let response = widget.show(&mut graph.snarl, &mut viewer, ui);
        if let Some(modifiers) = held {
            ui.ctx().input_mut(|i| i.modifiers = modifiers);
        }
        graph.to_global = viewer.to_global;
        graph.placement = recorder.take();
        graph.draw_wires(viewer.wire_slot.take(), pointer, ui.ctx());
        let from_menu = graph.show_wire_menu(ui.ctx(), id);
        let mut out = Output {
            actions: viewer.actions,
            ..Default::default()
        };
        out.actions.extend(from_menu);
        out.actions.extend(viewer.open.map(Action::Open));
        if let Some(drag) = response.dnd_release_payload::<PaletteDrag>() {
            if let Some(p) = ui.ctx().pointer_interact_pos() {
                let g = graph.to_global.inverse() * p;
                out.actions.push(Action::Add {
                    kind: drag.0.to_string(),
                    pos: (g.x, g.y),
                });
            }
        }
        for (id, pos, view) in graph.snarl.nodes_pos_ids() {
            if graph.positions.get(&id) != Some(&pos) {
                out.moved.push((view.node.layout_key(), (pos.x, pos.y)));
            }
        }
        graph.positions = graph
            .snarl
            .nodes_pos_ids()
            .map(|(id, p, _)| (id, p))
            .collect();
        out.selected = egui_snarl::ui::get_selected_nodes(id, ui.ctx())
            .into_iter()
            .filter_map(|id| match &graph.snarl.get_node(id)?.node {
                NodeRef::Block(n) => Some(n.clone()),
                _ => None,
            })
            .collect();
        out
    }
}

/// egui-snarl selects with Shift+click only. For the frame of a click in `area`, the
/// modifiers it sees are changed so that a plain click selects just that block (or,
/// on the background, nothing) and Shift+ or Ctrl+click adds to the selection. Returns
/// the real modifiers, to put back once the graph is drawn.
fn click_selects(ctx: &egui::Context, area: Rect) -> Option<Modifiers> {
    ctx.input_mut(|i| {
        let p = &i.pointer;
        let click = p.primary_released() && p.could_any_button_be_click();
        if !click || !p.interact_pos().is_some_and(|pos| area.contains(pos)) {
            return None;
        }
        let held = i.modifiers;
        let add = held.shift || held.command;
        i.modifiers = if add {
            Modifiers::SHIFT
        } else {
            Modifiers::SHIFT | Modifiers::COMMAND
        };
        Some(held)
    })
}

struct Viewer<'a> {
    registry: &'a Registry,
    marks: Marks<'a>,
    actions: Vec<Action>,
    to_global: TSTransform,
    /// The primary button was double-clicked this frame.
    double_click: bool,
    /// The subsystem under that double-click (the topmost node wins).
    open: Option<String>,
    /// Where this frame's blocks and pins go, for the wires.
    recorder: Recorder,
    /// Where the held primary button was pressed (canvas coordinates).
    press: Option<Pos2>,
    /// The place behind the nodes where the wires are painted.
    wire_slot: Option<(Painter, ShapeIdx)>,
    /// The pointer is on a wire: a right-click opens the wire's menu, not the canvas's.
    wire_hovered: bool,
}

/// The menu item that records the signal `from` as an outport; true when clicked.
fn probe_button(ui: &mut Ui, from: &str, enabled: bool) -> bool {
    ui.add_enabled(enabled, egui::Button::new(format!("Probe {from}")))
        .on_hover_text("record it as an outport: every run plots it")
        .clicked()
}

/// A pin's name, with its quantity and unit on hover; right-click for its menu.
fn pin_label(ui: &mut Ui, p: &PortView) -> egui::Response {
    ui.add(egui::Label::new(&p.name).sense(Sense::click()))
        .on_hover_ui(|ui| {
            ui.label(describe(p));
            ui.small("right-click to probe");
        })
}

impl Viewer<'_> {
    /// The menu of a pin's label: record the signal `from` as an outport.
    fn probe_menu(&mut self, label: &egui::Response, from: &str) {
        label.context_menu(|ui| {
            if probe_button(ui, from, true) {
                self.actions.push(Action::Probe(from.to_string()));
                ui.close();
            }
        });
    }

    fn ends(&self, from: &OutPin, to: &InPin, snarl: &Snarl<NodeView>) -> (String, Target) {
        let a = &snarl[from.id.node];
        let b = &snarl[to.id.node];
        (a.output_end(from.id.output), b.input_end(to.id.input))
    }

    fn cut(&mut self, from: &OutPin, to: &InPin, snarl: &Snarl<NodeView>) {
        let (from, to) = self.ends(from, to, snarl);
        self.actions.push(Action::Disconnect { from, to });
    }

    /// The pin of port `p`, reporting where it is drawn.
    fn routed(&self, p: &PortView, end: PinEnd) -> RoutedPin {
        RoutedPin {
            info: pin_info(p),
            colour: quantity_colour(p.quantity),
            end,
            recorder: self.recorder.clone(),
            press: self.press,
        }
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
        let NodeRef::Block(n) = &snarl[node].node else {
            return default;
        };
        if self.marks.error.contains(n) {
            default.stroke(Stroke::new(2.5, Color32::from_rgb(255, 60, 60)))
        } else if self.marks.changed.contains(n) {
            default.stroke(Stroke::new(2.5, Color32::from_rgb(80, 220, 120)))
        } else {
            default
        }
    }

    fn has_body(&mut self, node: &NodeView) -> bool {
        matches!(node.node, NodeRef::Block(_)) && symbol(&node.kind).is_some()
    }

    fn show_body(
        &mut self,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        ui: &mut Ui,
        snarl: &mut Snarl<NodeView>,
    ) {
        if let Some(s) = symbol(&snarl[node].kind) {
            s.show(ui, SYMBOL_SIZE);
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
            let source = pin.remotes.first().map(|r| {
                let from = &snarl[r.node];
                from.output_end(r.output)
            });
            let r = pin_label(ui, p);
            if let Some(from) = source {
                self.probe_menu(&r, &from);
            }
        }
        self.routed(p, PinEnd::In(pin.id))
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
            let r = pin_label(ui, p);
            self.probe_menu(&r, &v.output_end(pin.id.output));
        }
        self.routed(p, PinEnd::Out(pin.id))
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

    /// egui-snarl's right-click on its own wire path, which is not where the wire is
    /// drawn: ignored (a right-click on the drawn route opens the wire's menu).
    fn disconnect(&mut self, _from: &OutPin, _to: &InPin, _snarl: &mut Snarl<NodeView>) {}

    fn drop_inputs(&mut self, pin: &InPin, snarl: &mut Snarl<NodeView>) {
        for r in &pin.remotes {
            self.cut(&snarl.out_pin(*r), pin, snarl);
        }
    }

    fn drop_outputs(&mut self, pin: &OutPin, snarl: &mut Snarl<NodeView>) {
        for r in &pin.remotes {
            self.cut(pin, &snarl.in_pin(*r), snarl);
        }
    }

    fn has_graph_menu(&mut self, _pos: Pos2, _snarl: &mut Snarl<NodeView>) -> bool {
        !self.wire_hovered
    }

    fn draw_background(
        &mut self,
        background: Option<&BackgroundPattern>,
        viewport: &Rect,
        snarl_style: &SnarlStyle,
        style: &egui::Style,
        painter: &Painter,
        _snarl: &Snarl<NodeView>,
    ) {
        if let Some(background) = background {
            background.draw(viewport, snarl_style, style, painter);
        }
        self.wire_slot = Some((painter.clone(), painter.add(Shape::Noop)));
    }

    fn show_graph_menu(&mut self, pos: Pos2, ui: &mut Ui, _snarl: &mut Snarl<NodeView>) {
        ui.label("Add block");
        ui.menu_button("ports", |ui| {
            for (name, summary) in ports("") {
                if ui.button(name).on_hover_text(summary).clicked() {
                    self.actions.push(Action::Add {
                        kind: name.into(),
                        pos: (pos.x, pos.y),
                    });
                    ui.close();
                }
            }
        });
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
        self.recorder.borrow_mut().block(node, rect);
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
        let mut g = Graph::default();
        g.follow(&d, &ifs);
        assert_eq!(g.snarl.nodes().count(), 3, "two blocks and one outport");
        assert_eq!(g.snarl.wires().count(), 1);
        let id = g.ids[&NodeRef::Block("pressure_source1".into())];
        assert_eq!(
            g.snarl.get_node_info(id).unwrap().pos,
            Pos2::new(10.0, 20.0)
        );
    }

    #[test]
    fn blocks_keep_their_node_ids_while_they_exist() {
        let reg = servoscope_blocks::registry();
        let mut d = Diagram::default();
        for _ in 0..3 {
            add_block(&mut d, "gain", (0.0, 0.0));
        }
        let mut g = Graph::default();
        g.follow(&d, &Interfaces::of(&reg, &d, None));
        let before = g.ids.clone();
        crate::edit::delete_blocks(&mut d, &["gain1".into()]);
        g.follow(&d, &Interfaces::of(&reg, &d, None));
        let gain3 = NodeRef::Block("gain3".into());
        assert_eq!(g.ids[&gain3], before[&gain3]);
        assert_eq!(g.snarl.nodes().count(), 2);
        assert!(g
            .snarl
            .get_node(before[&NodeRef::Block("gain1".into())])
            .is_none());
    }
}
